"""Irregular seas: wave spectra, random-phase sea surfaces, and random-response statistics.

Spectra (one-sided, in circular frequency: S(w) in m^2 s / rad, w in rad/s, so that the
variance of the surface elevation is m0 = int_0^inf S(w) dw = Hs^2 / 16)
-------------------------------------------------------------------------------------------
Pierson-Moskowitz (fully developed sea), with the peak frequency wp = 2 pi / Tp::

    S_PM(w) = (5/16) Hs^2 wp^4 w^-5 exp(-5/4 (wp / w)^4)          (m0 = Hs^2/16 exactly)

JONSWAP (developing sea), peak enhancement gamma >= 1 (gamma = 1 is PM)::

    S_J(w) = C(gamma) S_PM(w) gamma^r,   r = exp(-(w - wp)^2 / (2 sigma^2 wp^2)),
    sigma = 0.07 for w <= wp, 0.09 for w > wp,

with the normalisation C(gamma) computed (not approximated) so that m0 = Hs^2/16 exactly:
since int S_PM = Hs^2/16, C = 1 / (1 + int s_PM (gamma^r - 1) dw) (s_PM = S_PM / m0), and the
excess integrand is confined to the peak, so a Gauss-Legendre rule on [0.3 wp, 3 wp] split at
wp (sigma jumps there) gives C to machine precision. The common closed-form approximation
C ~ 1 - 0.287 ln(gamma) (DNV-RP-C205, sec. 3.5.5) agrees to ~1 %; tests/model/test_seas.py checks
C against it and the whole spectrum against ``wavespectra`` (an independent implementation,
a test oracle only: it pulls xarray and pandas, too heavy for a 5-line formula).

Sea surface (unidirectional, along the jacket's wave direction x)
-----------------------------------------------------------------
Deterministic-amplitude random-phase superposition of N Airy components::

    eta(x, t) = sum_n a_n cos(w_n t - k_n x + phi_n),   phi_n ~ U[0, 2 pi) from ``seed``,

discretised by **equal energy**: component n carries m0 / N (a_n = sqrt(2 m0 / N)) at the
frequency w_n = F^-1((n + 1/2) / N), F the normalised cumulative spectrum. Equal energy puts
the components where the variance is, and its frequencies are incommensurate, so the record
does not repeat with period 2 pi / dw as an equal-spacing one does (with 64 components over
the energetic band that period would be ~250 s, the length of one run). Default N = 64.

Equal energy leaves the spectrum's flanks sparse: for Tp = 9 s (wp = 0.70 rad/s) the 64
components are 0.54 rad/s apart near 1.8 rad/s, so no component falls within +-5 % of the
paper's mode 1 (1.818 rad/s) and the resonant response is lost. ``discretisation =
"equal-frequency"`` resolves the structure instead: N components on bins of equal width dw
over the band [F^-1(0.001), max(F^-1(0.999), band_max)] (``band_max``, rad/s, extends the band
to the structural modes), the frequency of each drawn uniformly inside its bin (from the
seed; the jitter keeps the record from repeating with period 2 pi / dw) and
a_n = sqrt(2 S(w_n) dw). :meth:`SeaState.resolving` chooses N from the modes and the run:
dw <= min(xi_i w_i / 2, 2 pi / T) (four components per half-power bandwidth 2 xi_i w_i, and a
record that does not repeat within the run T).
k_n comes from the linear dispersion relation w^2 = g k tanh(k h): each component is a
proper Airy wave, so both kinematics forms of :mod:`jacketctl.model.waves` agree (the regular
wave's off-dispersion choice does not arise).

Random-response statistics
--------------------------
:func:`response_statistics`: over a window of a simulation, for each floor the RMS about
the mean, the significant peak-to-peak (mean of the highest third of the zero-up-crossing
cycle heights, "H1/3" of the response), the maximum |y| and the overall max - min; for the
applied control force u(t - tau) its RMS and range (max - min).

Numpy only (no scipy): the sweep's workers import it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .waves import G_STANDARD, dispersion_k

__all__ = [
    "SPECTRA",
    "SeaError",
    "SeaState",
    "jonswap",
    "pierson_moskowitz",
    "jonswap_normalisation",
    "ResponseStatistics",
    "response_statistics",
    "significant_peak_to_peak",
    "DISCRETISATIONS",
]

SPECTRA = ("jonswap", "pm")
DEFAULT_COMPONENTS = 64
#: Discretisations of :class:`SeaState` (module docstring): the first is the default.
DISCRETISATIONS = ("equal-energy", "equal-frequency")
#: Spectrum quantiles bounding the equal-frequency band.
BAND_QUANTILES = (0.001, 0.999)
_SIGMA_A, _SIGMA_B = 0.07, 0.09  # JONSWAP peak widths below / above wp
_GL_X, _GL_W = np.polynomial.legendre.leggauss(96)


class SeaError(ValueError):
    """A sea-state description that is not valid (the message names the field)."""


# --------------------------------------------------------------------------- spectra
def _check_w(w) -> np.ndarray:
    w = np.asarray(w, dtype=float)
    if np.any(~np.isfinite(w)) or np.any(w < 0.0):
        raise SeaError("omega: frequencies must be finite and >= 0 rad/s")
    return w


def pierson_moskowitz(w, hs: float, tp: float) -> np.ndarray:
    """S_PM(w), m^2 s/rad, at circular frequencies w (rad/s); Hs (m), Tp (s). S(0) = 0."""
    w = _check_w(w)
    wp = 2.0 * math.pi / tp
    out = np.zeros_like(w)
    pos = w > 0.0
    r = wp / w[pos]
    out[pos] = 5.0 / 16.0 * hs**2 * wp**4 / w[pos] ** 5 * np.exp(-1.25 * r**4)
    return out


def _enhancement(w: np.ndarray, wp: float, gamma: float) -> np.ndarray:
    sigma = np.where(w <= wp, _SIGMA_A, _SIGMA_B)
    return gamma ** np.exp(-((w - wp) ** 2) / (2.0 * sigma**2 * wp**2))


def jonswap_normalisation(gamma: float) -> float:
    """C(gamma) with int C S_PM gamma^r dw = Hs^2/16 (independent of Hs and Tp)."""
    if not (math.isfinite(gamma) and gamma >= 1.0):
        raise SeaError(f"gamma: must be >= 1, got {gamma!r}")
    # In units wp = 1, m0 = 1: s_PM(w) = 5 w^-5 exp(-5/4 w^-4). The excess (gamma^r - 1) is
    # below 1e-16 outside [0.3, 3] (r < e^-37 there).
    excess = 0.0
    for lo, hi in ((0.3, 1.0), (1.0, 3.0)):
        x = 0.5 * (hi - lo) * (_GL_X + 1.0) + lo
        s = 5.0 * x**-5 * np.exp(-1.25 * x**-4)
        excess += 0.5 * (hi - lo) * float(np.sum(_GL_W * s * (_enhancement(x, 1.0, gamma) - 1.0)))
    return 1.0 / (1.0 + excess)


def jonswap(w, hs: float, tp: float, gamma: float = 3.3) -> np.ndarray:
    """S_J(w), m^2 s/rad, at circular frequencies w (rad/s); Hs (m), Tp (s), gamma >= 1."""
    w = _check_w(w)
    wp = 2.0 * math.pi / tp
    return jonswap_normalisation(gamma) * pierson_moskowitz(w, hs, tp) * _enhancement(w, wp, gamma)


# --------------------------------------------------------------------------- sea state
def _pos(name: str, v, unit: str) -> float:
    if isinstance(v, bool):
        raise SeaError(f"{name}: expected a number, got {v!r}")
    try:
        f = float(v)
    except (TypeError, ValueError):
        raise SeaError(f"{name}: expected a number, got {v!r}") from None
    if not (math.isfinite(f) and f > 0.0):
        raise SeaError(f"{name}: must be a finite number > 0 {unit}, got {v!r}")
    return f


def _int(name: str, v, lo: int) -> int:
    if isinstance(v, bool) or not isinstance(v, (int, np.integer, float)) or int(v) != v:
        raise SeaError(f"{name}: expected an integer, got {v!r}")
    if int(v) < lo:
        raise SeaError(f"{name}: must be >= {lo}, got {int(v)}")
    return int(v)


@dataclass(frozen=True)
class SeaState:
    """A unidirectional irregular sea (SI units).

    Attributes
    ----------
    spectrum : ``"jonswap"`` or ``"pm"`` (Pierson-Moskowitz)
    hs : significant wave height Hs = 4 sqrt(m0), m (> 0)
    tp : peak period Tp = 2 pi / wp, s (> 0)
    gamma : JONSWAP peak enhancement (>= 1; must be 1 for ``pm``); default 3.3
    seed : seed of the random phases (integer >= 0; numpy PCG64)
    components : number of Airy components N (>= 1)
    discretisation : ``"equal-energy"`` (default) or ``"equal-frequency"`` (module docstring)
    band_max : upper band edge at least this, rad/s (equal-frequency only; None: the
        spectrum's 0.999 quantile)
    """

    spectrum: str
    hs: float
    tp: float
    gamma: float = 3.3
    seed: int = 0
    components: int = DEFAULT_COMPONENTS
    discretisation: str = "equal-energy"
    band_max: float | None = None

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        if self.spectrum not in SPECTRA:
            raise SeaError(f"sea.spectrum: expected one of {', '.join(SPECTRA)}, "
                           f"got {self.spectrum!r}")
        set_(self, "hs", _pos("sea.hs", self.hs, "m"))
        set_(self, "tp", _pos("sea.tp", self.tp, "s"))
        if self.spectrum == "pm" and self.gamma == 3.3:
            set_(self, "gamma", 1.0)  # the default gamma belongs to JONSWAP
        g = _pos("sea.gamma", self.gamma, "")
        if g < 1.0:
            raise SeaError(f"sea.gamma: must be >= 1, got {g:g}")
        if self.spectrum == "pm" and g != 1.0:
            raise SeaError(f"sea.gamma: Pierson-Moskowitz has no peak enhancement (gamma = 1), "
                           f"got {g:g}")
        set_(self, "gamma", g)
        set_(self, "seed", _int("sea.seed", self.seed, 0))
        set_(self, "components", _int("sea.components", self.components, 1))
        if self.discretisation not in DISCRETISATIONS:
            raise SeaError(f"sea.discretisation: expected one of {', '.join(DISCRETISATIONS)}, "
                           f"got {self.discretisation!r}")
        if self.band_max is not None:
            if self.discretisation != "equal-frequency":
                raise SeaError("sea.band_max: only with discretisation = equal-frequency")
            set_(self, "band_max", _pos("sea.band_max", self.band_max, "rad/s"))

    @property
    def wp(self) -> float:
        """Peak frequency 2 pi / Tp, rad/s."""
        return 2.0 * math.pi / self.tp

    @property
    def m0(self) -> float:
        """Variance of the surface elevation Hs^2 / 16, m^2."""
        return self.hs**2 / 16.0

    def density(self, w) -> np.ndarray:
        """S(w), m^2 s/rad, at circular frequencies w (rad/s)."""
        if self.spectrum == "pm":
            return pierson_moskowitz(w, self.hs, self.tp)
        return jonswap(w, self.hs, self.tp, self.gamma)

    def _quantiles(self, q: np.ndarray) -> np.ndarray:
        """Frequencies (rad/s) at which the normalised cumulative spectrum equals q."""
        wp = self.wp
        # F on a fine grid (units of wp) from where S is nil; beyond 20 wp the analytic
        # tail of C S_PM ~ C (5/16) Hs^2 wp^4 w^-5: 1 - F = 1.25 C (wp/w)^4.
        c = 1.0 if self.spectrum == "pm" else jonswap_normalisation(self.gamma)
        x = np.concatenate([np.linspace(0.25, 3.0, 12001)[:-1], np.geomspace(3.0, 20.0, 4000)])
        s = self.density(x * wp) * wp / self.m0  # density per unit x, integrates to 1
        cdf = np.concatenate([[0.0], np.cumsum(0.5 * (s[1:] + s[:-1]) * np.diff(x))])
        cdf *= (1.0 - 1.25 * c / 20.0**4) / cdf[-1]  # close the trapezoid error against the tail
        out = np.interp(q, cdf, x)
        tail = q > cdf[-1]
        out[tail] = (1.25 * c / (1.0 - q[tail])) ** 0.25
        return out * wp

    def quantiles(self, q) -> np.ndarray:
        """Frequencies (rad/s) where the normalised cumulative spectrum equals q (in [0, 1))."""
        return self._quantiles(np.atleast_1d(np.asarray(q, dtype=float)))

    def band(self) -> tuple[float, float]:
        """(w_lo, w_hi), rad/s: the equal-frequency band (module docstring)."""
        lo, hi = self._quantiles(np.array(BAND_QUANTILES))
        if self.band_max is not None:
            hi = max(hi, self.band_max)
        return float(lo), float(hi)

    def discretise(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(w_n rad/s, a_n m, phi_n rad), each (N,): the random-phase components."""
        n = self.components
        rng = np.random.default_rng(self.seed)
        phase = rng.uniform(0.0, 2.0 * math.pi, n)  # drawn first: the same for both kinds
        if self.discretisation == "equal-energy":
            q = (np.arange(n) + 0.5) / n
            w = self._quantiles(q)
            a = np.full(n, math.sqrt(2.0 * self.m0 / n))
            return w, a, phase
        lo, hi = self.band()
        dw = (hi - lo) / n
        w = lo + dw * (np.arange(n) + rng.uniform(0.0, 1.0, n))
        a = np.sqrt(2.0 * self.density(w) * dw)
        return w, a, phase

    def resolving(self, omegas, xis, duration: float, *, max_components: int = 20000
                  ) -> SeaState:
        """This sea, equal-frequency, with N chosen to resolve modes at ``omegas`` (rad/s)
        with damping ratios ``xis`` over a run of ``duration`` (s).

        dw = min(min_i xi_i w_i / 2, 2 pi / duration) over the band up to
        max(F^-1(0.999), 1.1 max w_i) for the modes below 4 wp (the sea has no energy to
        speak of above), N = ceil(band / dw) (at most ``max_components``).
        """
        om = np.atleast_1d(np.asarray(omegas, dtype=float))
        xi = np.atleast_1d(np.asarray(xis, dtype=float))
        duration = _pos("duration", duration, "s")
        if om.shape != xi.shape or np.any(om <= 0.0) or np.any(xi <= 0.0):
            raise SeaError("resolving: omegas and xis must be positive, of one length")
        near = om < 4.0 * self.wp
        top = 1.1 * float(np.max(om[near])) if np.any(near) else None
        dw = 2.0 * math.pi / duration
        if np.any(near):
            dw = min(dw, float(np.min(xi[near] * om[near])) / 2.0)
        probe = SeaState(self.spectrum, self.hs, self.tp, self.gamma, self.seed, 1,
                         "equal-frequency", top)
        lo, hi = probe.band()
        n = min(max_components, max(1, math.ceil((hi - lo) / dw)))
        return SeaState(self.spectrum, self.hs, self.tp, self.gamma, self.seed, n,
                        "equal-frequency", top)

    def elevation(self, t, x: float = 0.0, *, depth: float | None = None,
                  g: float = G_STANDARD) -> np.ndarray:
        """eta(x, t), m, at times t (s); x (m) along the wave direction needs ``depth`` (m)."""
        w, a, ph = self.discretise()
        t = np.asarray(t, dtype=float)
        k = np.zeros_like(w)
        if x != 0.0:
            if depth is None:
                raise SeaError("elevation: give the water depth for x != 0")
            k = np.array([dispersion_k(wi, depth, g) for wi in w])
        th = w * t[..., None] - k * x + ph
        return np.cos(th) @ a

    @property
    def label(self) -> str:
        g = f", gamma {self.gamma:g}" if self.spectrum == "jonswap" else ""
        d = "" if self.discretisation == "equal-energy" else f" ({self.discretisation})"
        return (f"{self.spectrum.upper()} Hs {self.hs:g} m, Tp {self.tp:g} s{g}, seed "
                f"{self.seed}, {self.components} components{d}")


# --------------------------------------------------------------------------- statistics
def significant_peak_to_peak(y: np.ndarray) -> float:
    """Mean of the highest third of the zero-up-crossing cycle heights (max - min) of y.

    Cycles are cut at the up-crossings of the mean; fewer than one full cycle gives the
    overall max - min (a steady or diverging signal has no cycles to rank).
    """
    y = np.asarray(y, dtype=float)
    if y.size < 3:
        return float(np.ptp(y)) if y.size else math.nan
    z = y - y.mean()
    up = np.flatnonzero((z[:-1] < 0.0) & (z[1:] >= 0.0)) + 1
    if up.size < 2:
        return float(np.ptp(y))
    hmax = np.maximum.reduceat(y[up[0] : up[-1]], up[:-1] - up[0])
    hmin = np.minimum.reduceat(y[up[0] : up[-1]], up[:-1] - up[0])
    heights = np.sort(hmax - hmin)[::-1]
    top = heights[: max(1, heights.size // 3)]
    return float(top.mean())


@dataclass(frozen=True)
class ResponseStatistics:
    """Random-response statistics over ``window`` (s) (mesh samples of the run).

    floors_rms : (n_out,) RMS about the mean of each floor's displacement, m
    floors_sig_pp : (n_out,) significant peak-to-peak (mean of the highest third), m
    floors_max : (n_out,) max |y|, m
    floors_pp : (n_out,) max - min, m
    control_rms : RMS of the applied force u(t - tau), N
    control_range : max - min of u(t - tau), N
    n_cycles : (n_out,) zero-up-crossing cycles found per floor
    """

    window: tuple[float, float]
    floors_rms: np.ndarray
    floors_sig_pp: np.ndarray
    floors_max: np.ndarray
    floors_pp: np.ndarray
    control_rms: float
    control_range: float
    n_cycles: np.ndarray


def response_statistics(result, C, window: tuple[float, float] | None = None
                        ) -> ResponseStatistics:
    """Statistics of the floors y = C x and the applied force u over ``window`` (s).

    Uses the mesh samples (the default step 0.0025 s resolves the response's ~3.5 s cycles
    to ~1e-6 of their height); ``jacketctl.simulation.metrics.measure`` gives the exact interpolant
    extremes for the regular-wave measures. This numpy version is the reference;
    ``jacketctl.simulation.metrics.window_statistics`` computes the same statistics (to
    rounding) together with ``measure`` in one compiled pass (what the sweep's workers use).
    """
    t = result.t
    a, b = (0.0, float(t[-1])) if window is None else (float(window[0]), float(window[1]))
    sel = (t >= a) & (t <= b)
    if np.count_nonzero(sel) < 2:
        raise ValueError(f"window: fewer than two samples in [{a:g}, {b:g}] s")
    y = result.x[sel] @ np.atleast_2d(np.asarray(C, dtype=float)).T
    u = result.u[sel]
    sig, cyc = [], []
    for j in range(y.shape[1]):
        sig.append(significant_peak_to_peak(y[:, j]))
        z = y[:, j] - y[:, j].mean()
        cyc.append(int(np.count_nonzero((z[:-1] < 0.0) & (z[1:] >= 0.0))) - 1)
    return ResponseStatistics(
        window=(a, b),
        floors_rms=y.std(axis=0),
        floors_sig_pp=np.array(sig),
        floors_max=np.max(np.abs(y), axis=0),
        floors_pp=np.ptp(y, axis=0),
        control_rms=float(np.sqrt(np.mean(u * u))),
        control_range=float(np.ptp(u)),
        n_cycles=np.maximum(np.array(cyc), 0),
    )
