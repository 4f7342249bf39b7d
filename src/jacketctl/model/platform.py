"""Platform model: the jacket's first N modes plus one active TMD, eqs. (1), (3), (4).

State vector (length 2 N + 2)::

    x = [z1, z1', z2, z2', ..., zN, zN', zT, zT']

``z_i`` are mass-normalised modal coordinates, ``zT`` is the TMD displacement (m).
The actuator force ``u`` (N) acts between the TMD and the structure; the external
(wave) force ``f`` has one entry per mode and enters the modal acceleration rows
(units of ``f``: modal force per unit modal mass, i.e. m/s^2 per unit modal
coordinate, as in eq. (3)).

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


@dataclass(frozen=True)
class Platform:
    """Physical parameters of the jacket + TMD (SI units, frequencies in rad/s).

    Attributes
    ----------
    w, xi, phi : tuple of N floats
        Modal natural frequencies (rad/s), damping ratios (-) and mode-shape values
        at the TMD location (-), eq. (1).
    wT, xiT : float
        TMD natural frequency (rad/s) and damping ratio (-): the TMD row of eq. (1).
    mT : float
        TMD mass (kg).
    KT, CT : float
        TMD stiffness (N/m) and damping (N s/m) as they enter the structure rows of
        eq. (1). Kept independent of wT, xiT (the source's values are only
        approximately consistent); :meth:`consistency` reports the mismatch.
    floors : tuple of tuples, shape (n_out, N)
        Output map: floor j's displacement is ``sum_i floors[j][i] * z_i`` (m).
        Defaults to one output, the structure at the TMD (``phi``).
    floor_names : tuple of str
        One name per output.

    Raises ``ParameterError`` naming the flat key (``w1``, ``mT``, ...) for values that are
    not physical or that the float64 model cannot carry (:data:`MAX_EXPONENT`,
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

        floors = self.floors if len(self.floors) else (phi,)
        floors = tuple(_vector(f"floors[{j}]", row) for j, row in enumerate(floors))
        for j, row in enumerate(floors):
            if len(row) != n:
                raise ParameterError(f"floors[{j}]: expected {n} mode-shape values, got {len(row)}")
        names = tuple(self.floor_names)
        if not names:
            default = floors == (phi,)
            names = ("tmd",) if default else tuple(f"floor{j + 1}" for j in range(len(floors)))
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
            vals[f"phi{i + 1}"] = self.phi[i]
        vals.update(wT=self.wT, xiT=self.xiT, mT=self.mT, KT=self.KT, CT=self.CT)
        units = {"w": "rad/s", "wT": "rad/s", "mT": "kg", "KT": "N/m", "CT": "N s/m"}

        def say(key: str) -> str:
            unit = units.get(key, units.get(key.rstrip("0123456789"), ""))
            return f"{key} = {vals[key]:.3g}" + (f" {unit}" if unit else "")

        # (coefficient, exponent of each factor): every entry of A, B of eqs. (3)-(4),
        # and the consistency references.
        terms: list[tuple[str, dict[str, float]]] = []
        for i in range(1, self.n_modes + 1):
            terms.append((f"w{i}^2", {f"w{i}": 2.0}))
            terms.append((f"2 xi{i} w{i}", {f"xi{i}": 1.0, f"w{i}": 1.0}))
            terms.append((f"phi{i}", {f"phi{i}": 1.0}))
            for c in ("KT", "CT"):
                terms.append((f"{c} phi{i}", {c: 1.0, f"phi{i}": 1.0}))
                for j in range(1, self.n_modes + 1):
                    fac = {c: 1.0, f"phi{i}": 1.0}
                    fac[f"phi{j}"] = fac.get(f"phi{j}", 0.0) + 1.0
                    terms.append((f"{c} phi{i} phi{j}", fac))
            terms.append((f"wT^2 phi{i}", {"wT": 2.0, f"phi{i}": 1.0}))
            terms.append((f"2 xiT wT phi{i}", {"xiT": 1.0, "wT": 1.0, f"phi{i}": 1.0}))
        terms += [("wT^2", {"wT": 2.0}), ("2 xiT wT", {"xiT": 1.0, "wT": 1.0}),
                  ("1/mT", {"mT": -1.0}), ("KT", {"KT": 1.0}), ("CT", {"CT": 1.0}),
                  ("mT wT^2", {"mT": 1.0, "wT": 2.0}),
                  ("2 xiT wT mT", {"xiT": 1.0, "wT": 1.0, "mT": 1.0})]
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
        # when overdamped, else w): mode i with the TMD's spring and damper on it
        # (w^2 = w_i^2 + KT phi_i^2, 2 xi w = 2 xi_i w_i + CT phi_i^2, the diagonal of
        # eq. (1)), mode i alone (w_i, xi_i), and the TMD (wT, xiT). Exponents
        # throughout: nothing can overflow.
        def far(*keys: str) -> str:  # the factor farthest from 1 in magnitude
            return max(keys, key=lambda k: abs(_lg(vals[k])) if vals[k] else 0.0)

        osc = []  # (lg w, lg xi, key owning the stiffness, key owning the damping)
        for i in range(1, self.n_modes + 1):
            w, xi, ph = f"w{i}", f"xi{i}", f"phi{i}"
            k_own, k_tmd = 2.0 * _lg(vals[w]), _lg(vals["KT"]) + 2.0 * _lg(vals[ph])
            c_own = math.log10(2.0) + _lg(vals[xi]) + _lg(vals[w])
            c_tmd = _lg(vals["CT"]) + 2.0 * _lg(vals[ph])
            lg_w = 0.5 * _lg_add(k_own, k_tmd)
            lg_xi = _lg_add(c_own, c_tmd) - math.log10(2.0) - lg_w
            osc.append((lg_w, lg_xi, w if k_own >= k_tmd else far("KT", ph),
                        xi if c_own >= c_tmd else far("CT", ph)))
            # and on its own: with the TMD free, its spring does not hold the mode, so
            # a tiny w_i is a slow (near rigid-body) motion of structure and TMD together
            osc.append((_lg(vals[w]), _lg(vals[xi]), w, xi))
        osc.append((_lg(vals["wT"]), _lg(vals["xiT"]), "wT", "xiT"))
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
        return 2 * len(self.w) + 2

    # ------------------------------------------------------------ consistency
    def consistency(self) -> dict[str, float]:
        """Relative mismatch of KT vs mT wT^2 and CT vs 2 xiT wT mT."""
        k_ref = self.mT * self.wT**2
        c_ref = 2.0 * self.xiT * self.wT * self.mT
        inf = math.inf
        return {
            "KT": abs(self.KT - k_ref) / k_ref,
            "CT": abs(self.CT - c_ref) / c_ref if c_ref > 0 else (0.0 if self.CT == 0 else inf),
        }

    def check_consistency(self, rtol: float = _CONSISTENCY_RTOL) -> list[str]:
        """Warn (``ConsistencyWarning``) for each of KT, CT off by more than ``rtol``.

        Returns the warning messages (empty when consistent).
        """
        msgs = []
        mism = self.consistency()
        if mism["KT"] > rtol:
            msgs.append(
                f"KT = {self.KT:g} N/m differs from mT wT^2 = {self.mT * self.wT**2:g} N/m "
                f"by {_percent(mism['KT'])}"
            )
        if mism["CT"] > rtol:
            msgs.append(
                f"CT = {self.CT:g} N s/m differs from 2 xiT wT mT = "
                f"{2 * self.xiT * self.wT * self.mT:g} N s/m by {_percent(mism['CT'])}"
            )
        for m in msgs:
            warnings.warn(m, ConsistencyWarning, stacklevel=2)
        return msgs

    # --------------------------------------------------------------- matrices
    def matrices(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """A (n x n), B (n,), D (n x N) of eqs. (3)-(4), n = 2 N + 2."""
        n_modes = self.n_modes
        n = self.n_states
        phi = np.asarray(self.phi)
        w = np.asarray(self.w)
        xi = np.asarray(self.xi)
        A = np.zeros((n, n))
        B = np.zeros(n)
        D = np.zeros((n, n_modes))
        iT = 2 * n_modes  # index of zT
        for i in range(n_modes):
            r = 2 * i
            A[r, r + 1] = 1.0
            # Structure rows: modal stiffness/damping plus the TMD's KT, CT acting on
            # the relative motion zT - xd, xd = sum_j phi_j z_j, projected on mode i.
            for j in range(n_modes):
                A[r + 1, 2 * j] = -self.KT * phi[i] * phi[j]
                A[r + 1, 2 * j + 1] = -self.CT * phi[i] * phi[j]
            A[r + 1, r] -= w[i] ** 2
            A[r + 1, r + 1] -= 2.0 * xi[i] * w[i]
            A[r + 1, iT] = self.KT * phi[i]
            A[r + 1, iT + 1] = self.CT * phi[i]
            B[r + 1] = -phi[i]
            D[r + 1, i] = 1.0
        A[iT, iT + 1] = 1.0
        wT2 = self.wT**2
        cT = 2.0 * self.xiT * self.wT
        for j in range(n_modes):
            A[iT + 1, 2 * j] = wT2 * phi[j]
            A[iT + 1, 2 * j + 1] = cT * phi[j]
        A[iT + 1, iT] = -wT2
        A[iT + 1, iT + 1] = -cT
        B[iT + 1] = 1.0 / self.mT
        return A, B, D

    def output_matrix(self) -> np.ndarray:
        """C (n_out x n): floor displacements y = C x (m)."""
        C = np.zeros((len(self.floors), self.n_states))
        for j, row in enumerate(self.floors):
            C[j, 0 : 2 * self.n_modes : 2] = row
        return C

    def stroke_vector(self) -> np.ndarray:
        """s (n,): TMD stroke zT - xd = s @ x (m)."""
        s = np.zeros(self.n_states)
        s[0 : 2 * self.n_modes : 2] = -np.asarray(self.phi)
        s[2 * self.n_modes] = 1.0
        return s

    def stroke_velocity_vector(self) -> np.ndarray:
        """v (n,): relative TMD velocity zT' - xd' = v @ x (m/s), the actuator's speed."""
        v = np.zeros(self.n_states)
        v[1 : 2 * self.n_modes : 2] = -np.asarray(self.phi)
        v[2 * self.n_modes + 1] = 1.0
        return v

    def statespace(self):
        """The plant as a ``control.StateSpace``: input u (N), outputs the floors (m).

        Only the control input is an input here; use :meth:`matrices` for D.
        """
        import control  # lazy: python-control is heavy and optional for most commands

        A, B, _ = self.matrices()
        C = self.output_matrix()
        return control.ss(A, B.reshape(-1, 1), C, np.zeros((C.shape[0], 1)))

    # ------------------------------------------------------------ flat form
    def to_flat(self) -> dict[str, Any]:
        """Flat dictionary: ``w1.., xi1.., phi1.., wT, xiT, mT, KT, CT`` (+ floors)."""
        out: dict[str, Any] = {}
        for i, v in enumerate(self.w):
            out[f"w{i + 1}"] = v
        for i, v in enumerate(self.xi):
            out[f"xi{i + 1}"] = v
        out.update(wT=self.wT, xiT=self.xiT, mT=self.mT, KT=self.KT, CT=self.CT)
        for i, v in enumerate(self.phi):
            out[f"phi{i + 1}"] = v
        if self.floors != (self.phi,) or self.floor_names != ("tmd",):
            # Only non-default output maps are spelled out, so that overriding phi1
            # in a config file moves the default "structure at the TMD" output too.
            out["floors"] = [list(r) for r in self.floors]
            out["floor_names"] = list(self.floor_names)
        return out

    @classmethod
    def from_flat(cls, values: Mapping[str, Any]) -> Platform:
        """Build from the flat spelling (``w1, w2, ..., phi1, ...``); unknown keys fail."""
        values = dict(values)
        n = 0
        while f"w{n + 1}" in values:
            n += 1
        if n == 0:
            raise ParameterError("w1: missing")
        known = {f"{p}{i + 1}" for p in ("w", "xi", "phi") for i in range(n)}
        known |= {"wT", "xiT", "mT", "KT", "CT", "floors", "floor_names"}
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
        )

    def replace(self, **changes: Any) -> Platform:
        """A copy with some fields (dataclass names) changed, validated again."""
        kw = {f.name: getattr(self, f.name) for f in fields(self)}
        if "phi" in changes and "floors" not in changes and self.floors == (self.phi,):
            kw["floors"] = ()
            kw["floor_names"] = ()
        kw.update(changes)
        return Platform(**kw)
