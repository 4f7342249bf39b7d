"""Platform model: the jacket's first N modes plus m active TMDs, eqs. (1), (3), (4).

State vector (length 2 N + 2 m; m = 1 is the paper's model, length 2 N + 2)::

    x = [z1, z1', z2, z2', ..., zN, zN', zT1, zT1', ..., zTm, zTm']

``z_i`` are mass-normalised modal coordinates, ``zTj`` is TMD j's displacement (m).
Actuator j's force ``u_j`` (N) acts between TMD j and the structure at TMD j's attachment
(mode-shape values ``phi_j``); the external (wave) force ``f`` has one entry per mode and
enters the modal acceleration rows (units of ``f``: modal force per unit modal mass, i.e.
m/s^2 per unit modal coordinate, as in eq. (3)). With m TMDs eq. (1) reads::

    z_i'' + 2 xi_i w_i z_i' + w_i^2 z_i = sum_j phi_ji [KT_j (zTj - xd_j) + CT_j (zTj' - xd_j')]
                                          - sum_j phi_ji u_j + f_i
    zTj'' + 2 xiT_j wT_j (zTj' - xd_j') + wT_j^2 (zTj - xd_j) = u_j / mT_j

with ``xd_j = sum_i phi_ji z_i`` the structure's displacement at TMD j.

TMD 1 is given by the scalar fields (``wT, xiT, mT, KT, CT, phi``: the m = 1 spelling,
unchanged); TMDs 2..m by :attr:`Platform.extra_tmds` (:class:`Tmd`), or build the platform
with :meth:`Platform.from_tmds`. Shapes: for m = 1 every array keeps the paper model's shape
(``B`` (n,), :meth:`Platform.stroke_vector` (n,)); for m > 1 ``B`` is (n, m) and the strokes
are the rows of :meth:`Platform.stroke_matrix` (m, n) (:meth:`Platform.stroke_vector` then
refuses, pointing there).

Everything here imports only numpy; python-control is imported on demand by
:meth:`Platform.statespace`.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from typing import Any

import numpy as np

__all__ = [
    "Platform",
    "Tmd",
    "ConsistencyWarning",
    "ParameterError",
    "FLAT_KEYS_N2",
    "MAX_EXPONENT",
    "MAX_SCALE_SPREAD",
]


class ParameterError(ValueError):
    """A parameter set that is not physical or not well formed (names the field)."""


class ConsistencyWarning(UserWarning):
    """KT/CT disagree with mT wT^2 / 2 xiT wT mT by more than the tolerance."""


#: Flat (TOML) spelling of the parameters for the paper's N = 2 modes.
FLAT_KEYS_N2 = ("w1", "w2", "xi1", "xi2", "wT", "xiT", "mT", "KT", "CT", "phi1", "phi2")

_CONSISTENCY_RTOL = 0.01

#: Largest magnitude (decimal exponent) of a model coefficient: entries of A, B and the
#: consistency references mT wT^2, 2 xiT wT mT. Products of two such numbers (B K, A^2,
#: vector norms in the eigen-solvers) then stay far from float64 overflow (1.8e308).
MAX_EXPONENT = 150.0
#: Largest spread (decimal exponent) of the model's time scales, fastest rate over
#: slowest. Beyond it double precision (eps 2.2e-16) cannot resolve the slow modes next
#: to the fast ones and a fixed-step simulation cannot follow the fast ones.
MAX_SCALE_SPREAD = 8.0


def _finite(name: str, value: Any) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ParameterError(f"{name}: expected a number, got {value!r}") from None
    if isinstance(value, bool) or not math.isfinite(v):
        raise ParameterError(f"{name}: must be a finite number, got {value!r}")
    return v


def _positive(name: str, value: Any) -> float:
    v = _finite(name, value)
    if v <= 0.0:
        raise ParameterError(f"{name}: must be > 0, got {v:g}")
    return v


def _nonnegative(name: str, value: Any) -> float:
    v = _finite(name, value)
    if v < 0.0:
        raise ParameterError(f"{name}: must be >= 0 (damping cannot be negative), got {v:g}")
    return v


def _vector(name: str, value: Any, flat: bool = False) -> tuple[float, ...]:
    """Finite floats; ``flat``: entries are named like the flat keys (w1, w2, ...)."""
    if isinstance(value, (str, bytes)) or not hasattr(value, "__len__"):
        raise ParameterError(f"{name}: expected a list of numbers, got {value!r}")
    return tuple(_finite(f"{name}{i + 1}" if flat else f"{name}[{i}]", v)
                 for i, v in enumerate(value))


def _percent(r: float) -> str:
    """A relative mismatch as a short percentage: 2 decimals, 3 digits when large."""
    return f"{100 * r:.2f} %" if 100 * r < 1e4 else f"{100 * r:.3g} %"


def _lg(v: float) -> float:
    """log10 |v| (-inf for 0): magnitudes of products without computing them."""
    return math.log10(abs(v)) if v != 0.0 else -math.inf


def _lg_add(a: float, b: float) -> float:
    """log10(10^a + 10^b) without forming the powers."""
    if a == -math.inf or b == -math.inf:
        return max(a, b)
    hi, lo = max(a, b), min(a, b)
    return hi + math.log10(1.0 + 10.0 ** (lo - hi))


def _rate_spread(lg_xi: float) -> float:
    """log10 of r = xi + sqrt(xi^2 - 1) (0 if xi <= 1), from lg_xi = log10 xi: an
    overdamped oscillator's rates are w r and w / r, so its time scales are r^2 apart."""
    if lg_xi <= 0.0:
        return 0.0
    if lg_xi > 150.0:  # xi^2 would overflow; r = 2 xi to double precision
        return math.log10(2.0) + lg_xi
    xi = 10.0**lg_xi
    return math.log10(xi + math.sqrt((xi - 1.0) * (xi + 1.0)))


def _tmd_scalars(values: Mapping[str, Any], suffix: str) -> dict[str, float]:
    """The five scalars of a TMD, validated; errors name ``key + suffix`` (``mT@2``)."""
    return {
        "wT": _positive(f"wT{suffix}", values["wT"]),
        "xiT": _nonnegative(f"xiT{suffix}", values["xiT"]),
        "mT": _positive(f"mT{suffix}", values["mT"]),
        "KT": _positive(f"KT{suffix}", values["KT"]),
        "CT": _nonnegative(f"CT{suffix}", values["CT"]),
    }


def _tmd_phi(value: Any, suffix: str) -> tuple[float, ...]:
    """Attachment mode-shape values; entry i named ``phi<i+1><suffix>`` (``phi1@2``)."""
    if isinstance(value, (str, bytes)) or not hasattr(value, "__len__"):
        raise ParameterError(f"phi{suffix}: expected a list of numbers, got {value!r}")
    return tuple(_finite(f"phi{i + 1}{suffix}", v) for i, v in enumerate(value))


@dataclass(frozen=True)
class Tmd:
    """One tuned mass damper and its actuator (SI units, frequencies in rad/s).

    The parameters of TMD j in eq. (1) (module docstring); a :class:`Platform` holds TMD 1 in
    its scalar fields and TMDs 2..m as ``Tmd`` in :attr:`Platform.extra_tmds`.

    Attributes
    ----------
    phi : tuple of N floats
        Mode-shape values (-) of the N modes at the TMD's attachment point.
    wT, xiT : float
        Natural frequency (rad/s, > 0) and damping ratio (-, >= 0): the TMD row of eq. (1).
    mT : float
        Mass (kg, > 0); actuator j's force enters the TMD row as ``u_j / mT``.
    KT, CT : float
        Stiffness (N/m, > 0) and damping (N s/m, >= 0) as they enter the structure rows,
        independent of wT, xiT as for TMD 1 (:meth:`tuned` makes them consistent).

    Raises ``ParameterError`` (one line naming the field) for values that are not physical.
    """

    phi: tuple[float, ...]
    wT: float
    xiT: float
    mT: float
    KT: float
    CT: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "phi", _tmd_phi(self.phi, ""))
        for k, v in _tmd_scalars({f.name: getattr(self, f.name) for f in fields(self)},
                                 "").items():
            object.__setattr__(self, k, v)

    @classmethod
    def tuned(cls, phi: Any, mT: float, wT: float, xiT: float) -> Tmd:
        """A TMD of mass mT (kg), frequency wT (rad/s) and damping ratio xiT with the
        consistent KT = mT wT^2 (N/m) and CT = 2 xiT wT mT (N s/m)."""
        return cls(phi=phi, wT=wT, xiT=xiT, mT=mT, KT=mT * wT**2, CT=2.0 * xiT * wT * mT)


def _tmd_from(values: Mapping[str, Any], suffix: str) -> Tmd:
    """A :class:`Tmd` from the keys ``phi, wT, xiT, mT, KT, CT``, errors naming
    ``key + suffix`` (``mT@2``, ``phi1@2``)."""
    return Tmd(phi=_tmd_phi(values["phi"], suffix), **_tmd_scalars(values, suffix))


@dataclass(frozen=True)
class Platform:
    """Physical parameters of the jacket + m TMDs (SI units, frequencies in rad/s).

    Attributes
    ----------
    w, xi, phi : tuple of N floats
        Modal natural frequencies (rad/s), damping ratios (-) and mode-shape values
        at TMD 1's location (-), eq. (1).
    wT, xiT : float
        TMD 1's natural frequency (rad/s) and damping ratio (-): the TMD row of eq. (1).
    mT : float
        TMD 1's mass (kg).
    KT, CT : float
        TMD 1's stiffness (N/m) and damping (N s/m) as they enter the structure rows of
        eq. (1). Kept independent of wT, xiT (the source's values are only
        approximately consistent); :meth:`consistency` reports the mismatch.
    floors : tuple of tuples, shape (n_out, N)
        Output map: floor j's displacement is ``sum_i floors[j][i] * z_i`` (m).
        Defaults to one output per TMD, the structure at the TMD (``phi``; m = 1: one
        output named ``tmd``; m > 1: ``tmd1, ..., tmdm``).
    floor_names : tuple of str
        One name per output.
    extra_tmds : tuple of Tmd
        TMDs 2..m (default none: m = 1, the paper's model). Their flat keys carry the
        suffix ``@j`` (``mT@2``, ``phi1@2``, :meth:`to_flat`).

    Raises ``ParameterError`` naming the flat key (``w1``, ``mT``, ``mT@2``, ...) for values
    that are not physical or that the float64 model cannot carry (:data:`MAX_EXPONENT`,
    :data:`MAX_SCALE_SPREAD`).
    """

    w: tuple[float, ...]
    xi: tuple[float, ...]
    phi: tuple[float, ...]
    wT: float
    xiT: float
    mT: float
    KT: float
    CT: float
    floors: tuple[tuple[float, ...], ...] = field(default=())
    floor_names: tuple[str, ...] = field(default=())
    extra_tmds: tuple[Tmd, ...] = field(default=())

    def __post_init__(self) -> None:
        w = _vector("w", self.w, flat=True)
        xi = _vector("xi", self.xi, flat=True)
        phi = _vector("phi", self.phi, flat=True)
        n = len(w)
        if n == 0:
            raise ParameterError("w: at least one structural mode is required")
        for name, vec in (("xi", xi), ("phi", phi)):
            if len(vec) != n:
                raise ParameterError(f"{name}: expected {n} values (one per mode), got {len(vec)}")
        for i in range(n):
            _positive(f"w{i + 1}", w[i])
            _nonnegative(f"xi{i + 1}", xi[i])
        object.__setattr__(self, "w", w)
        object.__setattr__(self, "xi", xi)
        object.__setattr__(self, "phi", phi)
        object.__setattr__(self, "wT", _positive("wT", self.wT))
        object.__setattr__(self, "xiT", _nonnegative("xiT", self.xiT))
        object.__setattr__(self, "mT", _positive("mT", self.mT))
        object.__setattr__(self, "KT", _positive("KT", self.KT))
        object.__setattr__(self, "CT", _nonnegative("CT", self.CT))
        if isinstance(self.extra_tmds, (str, bytes, Tmd)) or not hasattr(self.extra_tmds,
                                                                          "__len__"):
            raise ParameterError(f"extra_tmds: expected a sequence of Tmd, got "
                                 f"{self.extra_tmds!r}")
        extra = tuple(self.extra_tmds)
        for j, t in enumerate(extra):
            if not isinstance(t, Tmd):
                raise ParameterError(f"extra_tmds[{j}]: expected a Tmd, got {type(t).__name__}")
            if len(t.phi) != n:
                raise ParameterError(f"phi@{j + 2}: expected {n} values (one per mode), got "
                                     f"{len(t.phi)}")
        object.__setattr__(self, "extra_tmds", extra)

        default_floors = (phi,) + tuple(t.phi for t in extra)
        floors = self.floors if len(self.floors) else default_floors
        floors = tuple(_vector(f"floors[{j}]", row) for j, row in enumerate(floors))
        for j, row in enumerate(floors):
            if len(row) != n:
                raise ParameterError(f"floors[{j}]: expected {n} mode-shape values, got {len(row)}")
        names = tuple(self.floor_names)
        if not names:
            if floors != default_floors:
                names = tuple(f"floor{j + 1}" for j in range(len(floors)))
            else:
                names = self._default_floor_names()
        if len(names) != len(floors):
            raise ParameterError(f"floor_names: expected {len(floors)} names, got {len(names)}")
        object.__setattr__(self, "floors", floors)
        object.__setattr__(self, "floor_names", tuple(str(s) for s in names))
        self._check_scales()

    def _check_scales(self) -> None:
        """Reject values the float64 model cannot carry, naming the flat key to blame.

        Works on decimal exponents (sums of log10 of the factors), so the check itself
        never overflows. See :data:`MAX_EXPONENT` and :data:`MAX_SCALE_SPREAD`.
        """
        vals: dict[str, float] = {}
        for i in range(self.n_modes):
            vals[f"w{i + 1}"], vals[f"xi{i + 1}"] = self.w[i], self.xi[i]
        sfx = [self._suffix(t) for t in range(self.n_tmds)]  # "" for TMD 1, "@j" for j >= 2
        for t, tmd in enumerate(self.tmds):
            for i in range(self.n_modes):
                vals[f"phi{i + 1}{sfx[t]}"] = tmd.phi[i]
            for k in ("wT", "xiT", "mT", "KT", "CT"):
                vals[k + sfx[t]] = getattr(tmd, k)
        units = {"w": "rad/s", "wT": "rad/s", "mT": "kg", "KT": "N/m", "CT": "N s/m"}

        def say(key: str) -> str:
            base = key.split("@")[0]
            unit = units.get(base, units.get(base.rstrip("0123456789"), ""))
            return f"{key} = {vals[key]:.3g}" + (f" {unit}" if unit else "")

        # (coefficient, exponent of each factor): every entry of A, B of eqs. (3)-(4),
        # and the consistency references.
        terms: list[tuple[str, dict[str, float]]] = []
        for i in range(1, self.n_modes + 1):
            terms.append((f"w{i}^2", {f"w{i}": 2.0}))
            terms.append((f"2 xi{i} w{i}", {f"xi{i}": 1.0, f"w{i}": 1.0}))
            for s in sfx:  # each TMD's terms (m = 1: s = "", the paper model's list)
                p_i = f"phi{i}{s}"
                terms.append((p_i, {p_i: 1.0}))
                for c in ("KT" + s, "CT" + s):
                    terms.append((f"{c} {p_i}", {c: 1.0, p_i: 1.0}))
                    for j in range(1, self.n_modes + 1):
                        fac = {c: 1.0, p_i: 1.0}
                        fac[f"phi{j}{s}"] = fac.get(f"phi{j}{s}", 0.0) + 1.0
                        terms.append((f"{c} {p_i} phi{j}{s}", fac))
                terms.append((f"wT{s}^2 {p_i}", {"wT" + s: 2.0, p_i: 1.0}))
                terms.append((f"2 xiT{s} wT{s} {p_i}",
                              {"xiT" + s: 1.0, "wT" + s: 1.0, p_i: 1.0}))
        for s in sfx:
            wT, xiT, mT, KT, CT = (k + s for k in ("wT", "xiT", "mT", "KT", "CT"))
            terms += [(f"{wT}^2", {wT: 2.0}), (f"2 {xiT} {wT}", {xiT: 1.0, wT: 1.0}),
                      (f"1/{mT}", {mT: -1.0}), (KT, {KT: 1.0}), (CT, {CT: 1.0}),
                      (f"{mT} {wT}^2", {mT: 1.0, wT: 2.0}),
                      (f"2 {xiT} {wT} {mT}", {xiT: 1.0, wT: 1.0, mT: 1.0})]
        for label, fac in terms:
            e = sum(p * _lg(vals[k]) for k, p in fac.items())
            if e > MAX_EXPONENT:  # -inf (a zero factor) passes
                # blame the factor farthest from 1 in magnitude
                key = max(fac, key=lambda k: abs(_lg(vals[k])) if vals[k] else 0.0)
                raise ParameterError(
                    f"{key}: out of range ({say(key)} makes {label} ~ 1e{e:+.0f} in the "
                    f"model; coefficients must stay below 1e{MAX_EXPONENT:.0f})"
                )
        # Time scales. Each oscillator has rates w r and w / r (r = xi + sqrt(xi^2 - 1)
        # when overdamped, else w): mode i with the TMDs' springs and dampers on it
        # (w^2 = w_i^2 + sum_j KT_j phi_ji^2, 2 xi w = 2 xi_i w_i + sum_j CT_j phi_ji^2, the
        # diagonal of eq. (1)), mode i alone (w_i, xi_i), and each TMD (wT, xiT).
        # Exponents throughout: nothing can overflow.
        def far(*keys: str) -> str:  # the factor farthest from 1 in magnitude
            return max(keys, key=lambda k: abs(_lg(vals[k])) if vals[k] else 0.0)

        osc = []  # (lg w, lg xi, key owning the stiffness, key owning the damping)
        for i in range(1, self.n_modes + 1):
            w, xi = f"w{i}", f"xi{i}"
            k_own = 2.0 * _lg(vals[w])
            c_own = math.log10(2.0) + _lg(vals[xi]) + _lg(vals[w])
            k_tmd = c_tmd = -math.inf
            k_big = c_big = (-math.inf, "")  # the TMD contributing most (to blame)
            for s in sfx:
                ph = f"phi{i}{s}"
                k_j = _lg(vals["KT" + s]) + 2.0 * _lg(vals[ph])
                c_j = _lg(vals["CT" + s]) + 2.0 * _lg(vals[ph])
                k_tmd, c_tmd = _lg_add(k_tmd, k_j), _lg_add(c_tmd, c_j)
                k_big = max(k_big, (k_j, s), key=lambda t: t[0])
                c_big = max(c_big, (c_j, s), key=lambda t: t[0])
            lg_w = 0.5 * _lg_add(k_own, k_tmd)
            lg_xi = _lg_add(c_own, c_tmd) - math.log10(2.0) - lg_w
            ks, cs = k_big[1], c_big[1]
            osc.append((lg_w, lg_xi, w if k_own >= k_tmd else far("KT" + ks, f"phi{i}{ks}"),
                        xi if c_own >= c_tmd else far("CT" + cs, f"phi{i}{cs}")))
            # and on its own: with the TMD free, its spring does not hold the mode, so
            # a tiny w_i is a slow (near rigid-body) motion of structure and TMD together
            osc.append((_lg(vals[w]), _lg(vals[xi]), w, xi))
        for s in sfx:
            osc.append((_lg(vals["wT" + s]), _lg(vals["xiT" + s]), "wT" + s, "xiT" + s))
        rates = []
        for lg_w, lg_xi, wk, xk in osc:
            r = _rate_spread(lg_xi)
            if 2.0 * r > MAX_SCALE_SPREAD:
                raise ParameterError(
                    f"{xk}: out of range ({say(xk)}: an overdamped oscillator with time "
                    f"scales ~1e{2 * r:.0f} apart; at most 1e{MAX_SCALE_SPREAD:.0f})"
                )
            rates.append((wk, lg_w - r, lg_w + r))
        slow = min(rates, key=lambda t: t[1])
        fast = max(rates, key=lambda t: t[2])
        if fast[2] - slow[1] > MAX_SCALE_SPREAD:
            # blame the parameter farther from 1 in magnitude
            key = far(slow[0], fast[0])
            other = fast[0] if key == slow[0] else slow[0]
            raise ParameterError(
                f"{key}: out of range ({say(key)} next to {say(other)}: time scales "
                f"~1e{fast[2] - slow[1]:.0f} apart; at most 1e{MAX_SCALE_SPREAD:.0f})"
            )

    # ------------------------------------------------------------------ sizes
    @property
    def n_modes(self) -> int:
        return len(self.w)

    @property
    def n_states(self) -> int:
        """n = 2 N + 2 m."""
        return 2 * len(self.w) + 2 * self.n_tmds

    @property
    def n_tmds(self) -> int:
        """m, the number of TMDs (1 + len(extra_tmds))."""
        return 1 + len(self.extra_tmds)

    @property
    def n_actuators(self) -> int:
        """m, the number of actuators (one per TMD): the columns of B, the rows of a gain."""
        return self.n_tmds

    @property
    def tmds(self) -> tuple[Tmd, ...]:
        """All m TMDs in state order: TMD 1 (the scalar fields), then :attr:`extra_tmds`."""
        first = Tmd(phi=self.phi, wT=self.wT, xiT=self.xiT, mT=self.mT, KT=self.KT, CT=self.CT)
        return (first, *self.extra_tmds)

    @staticmethod
    def _suffix(t: int) -> str:
        """Flat-key suffix of TMD t (0-based): "" for TMD 1, "@j" (j = t + 1) after it."""
        return "" if t == 0 else f"@{t + 1}"

    def _default_floor_names(self) -> tuple[str, ...]:
        return ("tmd",) if self.n_tmds == 1 else tuple(f"tmd{j + 1}"
                                                       for j in range(self.n_tmds))

    def _default_floors(self) -> tuple[tuple[float, ...], ...]:
        return tuple(t.phi for t in self.tmds)

    @classmethod
    def from_tmds(cls, w: Any, xi: Any, tmds: Any, floors: Any = (),
                  floor_names: Any = ()) -> Platform:
        """A platform of N modes (``w`` rad/s, ``xi`` -) carrying the TMDs ``tmds`` (a
        non-empty sequence of :class:`Tmd`, in state order); floors as for the class."""
        tmds = tuple(tmds) if hasattr(tmds, "__len__") and not isinstance(tmds, Tmd) else None
        if not tmds or not all(isinstance(t, Tmd) for t in tmds):
            raise ParameterError("tmds: expected a non-empty sequence of Tmd")
        t1 = tmds[0]
        return cls(w=w, xi=xi, phi=t1.phi, wT=t1.wT, xiT=t1.xiT, mT=t1.mT, KT=t1.KT,
                   CT=t1.CT, floors=floors, floor_names=floor_names, extra_tmds=tmds[1:])

    # ------------------------------------------------------------ consistency
    def consistency(self) -> dict[str, float]:
        """Relative mismatch of KT vs mT wT^2 and CT vs 2 xiT wT mT, per TMD: keys ``KT``,
        ``CT`` (TMD 1), ``KT@j``, ``CT@j`` (TMD j >= 2)."""
        inf = math.inf
        out = {}
        for t, tmd in enumerate(self.tmds):
            s = self._suffix(t)
            k_ref = tmd.mT * tmd.wT**2
            c_ref = 2.0 * tmd.xiT * tmd.wT * tmd.mT
            out["KT" + s] = abs(tmd.KT - k_ref) / k_ref
            out["CT" + s] = (abs(tmd.CT - c_ref) / c_ref if c_ref > 0
                             else (0.0 if tmd.CT == 0 else inf))
        return out

    def check_consistency(self, rtol: float = _CONSISTENCY_RTOL) -> list[str]:
        """Warn (``ConsistencyWarning``) for each of KT, CT (per TMD) off by more than
        ``rtol``.

        Returns the warning messages (empty when consistent).
        """
        msgs = []
        mism = self.consistency()
        for t, tmd in enumerate(self.tmds):
            s = self._suffix(t)
            if mism["KT" + s] > rtol:
                msgs.append(
                    f"KT{s} = {tmd.KT:g} N/m differs from mT{s} wT{s}^2 = "
                    f"{tmd.mT * tmd.wT**2:g} N/m by {_percent(mism['KT' + s])}"
                )
            if mism["CT" + s] > rtol:
                msgs.append(
                    f"CT{s} = {tmd.CT:g} N s/m differs from 2 xiT{s} wT{s} mT{s} = "
                    f"{2 * tmd.xiT * tmd.wT * tmd.mT:g} N s/m by {_percent(mism['CT' + s])}"
                )
        for m in msgs:
            warnings.warn(m, ConsistencyWarning, stacklevel=2)
        return msgs

    # --------------------------------------------------------------- matrices
    def matrices(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """A (n x n), B, D (n x N) of eqs. (3)-(4), n = 2 N + 2 m.

        B is (n,) for m = 1 (the paper model's shape) and (n, m) for m > 1, column j the
        input of actuator j: ``-phi_j`` on the modal velocity rows, ``1/mT_j`` on TMD j's
        velocity row (index 2 N + 2 j + 1, j from 0).
        """
        n_modes = self.n_modes
        n = self.n_states
        m = self.n_tmds
        w = np.asarray(self.w)
        xi = np.asarray(self.xi)
        A = np.zeros((n, n))
        B = np.zeros((n, m))
        D = np.zeros((n, n_modes))
        tmds = self.tmds
        phis = [np.asarray(t.phi) for t in tmds]
        for i in range(n_modes):
            r = 2 * i
            A[r, r + 1] = 1.0
            # Structure rows: modal stiffness/damping plus each TMD's KT, CT acting on
            # the relative motion zT - xd, xd = sum_j phi_j z_j, projected on mode i.
            # TMD 1 assigns, later TMDs add: m = 1 keeps the paper model's operation
            # order (bit-identical A).
            for t, tmd in enumerate(tmds):
                phi = phis[t]
                for j in range(n_modes):
                    if t == 0:
                        A[r + 1, 2 * j] = -tmd.KT * phi[i] * phi[j]
                        A[r + 1, 2 * j + 1] = -tmd.CT * phi[i] * phi[j]
                    else:
                        A[r + 1, 2 * j] += -tmd.KT * phi[i] * phi[j]
                        A[r + 1, 2 * j + 1] += -tmd.CT * phi[i] * phi[j]
            A[r + 1, r] -= w[i] ** 2
            A[r + 1, r + 1] -= 2.0 * xi[i] * w[i]
            for t, tmd in enumerate(tmds):
                iT = 2 * n_modes + 2 * t  # index of zT of TMD t
                A[r + 1, iT] = tmd.KT * phis[t][i]
                A[r + 1, iT + 1] = tmd.CT * phis[t][i]
                B[r + 1, t] = -phis[t][i]
            D[r + 1, i] = 1.0
        for t, tmd in enumerate(tmds):
            iT = 2 * n_modes + 2 * t
            phi = phis[t]
            A[iT, iT + 1] = 1.0
            wT2 = tmd.wT**2
            cT = 2.0 * tmd.xiT * tmd.wT
            for j in range(n_modes):
                A[iT + 1, 2 * j] = wT2 * phi[j]
                A[iT + 1, 2 * j + 1] = cT * phi[j]
            A[iT + 1, iT] = -wT2
            A[iT + 1, iT + 1] = -cT
            B[iT + 1, t] = 1.0 / tmd.mT
        return A, (B[:, 0].copy() if m == 1 else B), D

    def output_matrix(self) -> np.ndarray:
        """C (n_out x n): floor displacements y = C x (m)."""
        C = np.zeros((len(self.floors), self.n_states))
        for j, row in enumerate(self.floors):
            C[j, 0 : 2 * self.n_modes : 2] = row
        return C

    def _single(self, what: str, matrix: str) -> None:
        if self.n_tmds != 1:
            raise ValueError(f"{what}: the platform has {self.n_tmds} TMDs; use {matrix}() "
                             f"(one row per TMD, shape ({self.n_tmds}, {self.n_states}))")

    def stroke_matrix(self) -> np.ndarray:
        """S (m, n): TMD strokes zTj - xd_j = (S @ x)[j] (m), one row per TMD (any m)."""
        S = np.zeros((self.n_tmds, self.n_states))
        for t, tmd in enumerate(self.tmds):
            S[t, 0 : 2 * self.n_modes : 2] = -np.asarray(tmd.phi)
            S[t, 2 * self.n_modes + 2 * t] = 1.0
        return S

    def stroke_velocity_matrix(self) -> np.ndarray:
        """V (m, n): relative TMD velocities zTj' - xd_j' = (V @ x)[j] (m/s), the actuators'
        speeds, one row per TMD (any m)."""
        V = np.zeros((self.n_tmds, self.n_states))
        for t, tmd in enumerate(self.tmds):
            V[t, 1 : 2 * self.n_modes : 2] = -np.asarray(tmd.phi)
            V[t, 2 * self.n_modes + 2 * t + 1] = 1.0
        return V

    def stroke_vector(self) -> np.ndarray:
        """s (n,): TMD stroke zT - xd = s @ x (m). Only for m = 1 (a ``ValueError``
        pointing to :meth:`stroke_matrix` otherwise)."""
        self._single("stroke_vector", "stroke_matrix")
        s = np.zeros(self.n_states)
        s[0 : 2 * self.n_modes : 2] = -np.asarray(self.phi)
        s[2 * self.n_modes] = 1.0
        return s

    def stroke_velocity_vector(self) -> np.ndarray:
        """v (n,): relative TMD velocity zT' - xd' = v @ x (m/s), the actuator's speed. Only
        for m = 1 (a ``ValueError`` pointing to :meth:`stroke_velocity_matrix` otherwise)."""
        self._single("stroke_velocity_vector", "stroke_velocity_matrix")
        v = np.zeros(self.n_states)
        v[1 : 2 * self.n_modes : 2] = -np.asarray(self.phi)
        v[2 * self.n_modes + 1] = 1.0
        return v

    def statespace(self):
        """The plant as a ``control.StateSpace``: inputs the m actuator forces u (N),
        outputs the floors (m).

        Only the control inputs are inputs here; use :meth:`matrices` for D.
        """
        import control  # lazy: python-control is heavy and optional for most commands

        A, B, _ = self.matrices()
        C = self.output_matrix()
        m = self.n_tmds
        return control.ss(A, B.reshape(-1, m), C, np.zeros((C.shape[0], m)))

    # ------------------------------------------------------------ flat form
    def to_flat(self) -> dict[str, Any]:
        """Flat dictionary: ``w1.., xi1.., wT, xiT, mT, KT, CT, phi1..`` (+ for TMD j >= 2
        ``wT@j, xiT@j, mT@j, KT@j, CT@j, phi1@j..``) (+ floors)."""
        out: dict[str, Any] = {}
        for i, v in enumerate(self.w):
            out[f"w{i + 1}"] = v
        for i, v in enumerate(self.xi):
            out[f"xi{i + 1}"] = v
        out.update(wT=self.wT, xiT=self.xiT, mT=self.mT, KT=self.KT, CT=self.CT)
        for i, v in enumerate(self.phi):
            out[f"phi{i + 1}"] = v
        for t, tmd in enumerate(self.extra_tmds, start=1):
            s = self._suffix(t)
            for k in ("wT", "xiT", "mT", "KT", "CT"):
                out[k + s] = getattr(tmd, k)
            for i, v in enumerate(tmd.phi):
                out[f"phi{i + 1}{s}"] = v
        if (self.floors != self._default_floors()
                or self.floor_names != self._default_floor_names()):
            # Only non-default output maps are spelled out, so that overriding phi1
            # in a config file moves the default "structure at the TMD" output too.
            out["floors"] = [list(r) for r in self.floors]
            out["floor_names"] = list(self.floor_names)
        return out

    @classmethod
    def from_flat(cls, values: Mapping[str, Any]) -> Platform:
        """Build from the flat spelling (``w1, w2, ..., phi1, ...``; TMD j >= 2 with the
        suffix ``@j``: ``mT@2, phi1@2, ...``, every TMD 2..m complete); unknown keys fail."""
        values = dict(values)
        n = 0
        while f"w{n + 1}" in values:
            n += 1
        if n == 0:
            raise ParameterError("w1: missing")
        m = 1
        for k in values:
            head, at, j = str(k).partition("@")
            if at and j.isdigit() and not j.startswith("0") and int(j) >= 2:
                m = max(m, int(j))
        tmd_keys = ("wT", "xiT", "mT", "KT", "CT")
        known = {f"{p}{i + 1}" for p in ("w", "xi", "phi") for i in range(n)}
        known |= {"wT", "xiT", "mT", "KT", "CT", "floors", "floor_names"}
        for j in range(2, m + 1):
            known |= {f"{k}@{j}" for k in tmd_keys}
            known |= {f"phi{i + 1}@{j}" for i in range(n)}
        for k in values:
            if k not in known:
                raise ParameterError(f"{k}: unknown parameter (known: {', '.join(sorted(known))})")
        for k in sorted(known - {"floors", "floor_names"}):
            if k not in values:
                raise ParameterError(f"{k}: missing")
        return cls(
            w=tuple(values[f"w{i + 1}"] for i in range(n)),
            xi=tuple(values[f"xi{i + 1}"] for i in range(n)),
            phi=tuple(values[f"phi{i + 1}"] for i in range(n)),
            wT=values["wT"],
            xiT=values["xiT"],
            mT=values["mT"],
            KT=values["KT"],
            CT=values["CT"],
            floors=tuple(values.get("floors", ())),
            floor_names=tuple(values.get("floor_names", ())),
            extra_tmds=tuple(
                _tmd_from({**{k: values[f"{k}@{j}"] for k in tmd_keys},
                           "phi": [values[f"phi{i + 1}@{j}"] for i in range(n)]}, f"@{j}")
                for j in range(2, m + 1)),
        )

    def replace(self, **changes: Any) -> Platform:
        """A copy with some fields (dataclass names) changed, validated again."""
        kw = {f.name: getattr(self, f.name) for f in fields(self)}
        if (("phi" in changes or "extra_tmds" in changes) and "floors" not in changes
                and self.floors == self._default_floors()):
            kw["floors"] = ()
            kw["floor_names"] = ()
        kw.update(changes)
        return Platform(**kw)
