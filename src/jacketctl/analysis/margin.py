"""Exact delay margin of a state-feedback loop with a constant input delay.

The closed loop of eq. (3) without the wave force, with ``u = K x`` applied after a
constant delay ``tau`` (s)::

    x'(t) = A x(t) + B K x(t - tau)                                            (eq. (3))

with A (n x n, 1/s), B (n,) and K (n,) (a row, ``u = K x``). Its characteristic
function is, by the matrix determinant lemma,

    det(sI - A - B K e^{-s tau}) = det(sI - A) (1 - L(s) e^{-s tau}),
    L(s) = K (sI - A)^{-1} B                                (loop transfer function)

so, when A has no eigenvalue on the imaginary axis, a root crosses the axis at
``s = +-j omega`` (omega > 0, rad/s) exactly when

    |L(j omega)| = 1   and   omega tau = arg L(j omega) + 2 pi k,  k = 0, 1, ...

All gain-crossing frequencies are the purely imaginary eigenvalues of the
Hamiltonian matrix ``H = [[A, B B^T], [-K^T K, -A^T]]`` (the zeros of
1 - L(-s) L(s)), each refined by Newton on log|L(j omega)| to machine precision.
A root at s = 0 never moves with tau (``1 - L(0)`` does not depend on it), so real
roots cannot cross the axis unless L(0) = 1, in which case s = 0 is a root for
every tau. The crossing direction follows from

    (ds/dtau)^{-1} = -tau / s + L'(s) / (s L(s)),

whose real part at s = j omega is ``-(d/d omega) log|L(j omega)| / omega``: a crossing
where the loop gain decreases through 1 is destabilising. Starting from the number
of roots of A + BK in Re >= 0 and walking the sorted crossing events gives every
stability interval in delay; the first destabilising event is the delay margin.

:func:`characteristic_roots` computes the rightmost roots directly, by Chebyshev
collocation of the infinitesimal generator (Breda, Maset & Vermiglio, SIAM J. Sci.
Comput. 27 (2005) 482-495) with Newton refinement; it is the independent check.

**Several inputs (m actuators).** With B (n, m) and K (m, n), Sylvester's determinant
identity gives det(sI - A - B K e^{-s tau}) = det(sI - A) det(I_m - L(s) e^{-s tau}),
L(s) = K (sI - A)^{-1} B (m x m), so s = j omega is a root iff an eigenvalue
lambda_i(j omega) of L has |lambda_i| = 1 and e^{-j omega tau} lambda_i = 1, i.e.

    omega tau = arg lambda_i(j omega) + 2 pi k,  k = 0, 1, ...

Each (omega, branch i) is one crossing stream; the direction is the SISO rule on the
branch (destabilising iff d/d omega log|lambda_i| < 0, the derivative by first-order
eigenvalue perturbation), and the interval walk is the same. The candidate frequencies
are the imaginary eigenvalues of the 2nm x 2nm matrix
``[[A (x) I_m, B (x) K], [-K (x) B, -I_m (x) A]]``, the state matrix of
1 / det(I - L(s) (x) L(-s)): exact and grid-free, they are the omega with
lambda_i conj(lambda_j) = 1, a superset of the crossings (i = j) that is filtered by
Newton on log|lambda_i| per branch. This is the generalisation of the m = 1 Hamiltonian
(for m = 1 it is similar to it) and costs an O((2nm)^3) eigenproblem. It was chosen over
the Chen-Gu-Nett pencil (Chen, Gu & Nett, Syst. Control Lett. 26 (1995) 107-117; a
quadratic eigenproblem of size n^2 in z = e^{-j omega tau}, O(n^6)), which does not use
the rank m of B K and becomes slow for the N-mode platforms (n = 2N + 2m); that pencil
is the independent oracle in the tests. One input (B (n,) or (n, 1)) keeps the SISO code
unchanged.

**One delay per channel.** u_i(t) = K_i x(t - tau_i) gives
x' = A x + sum_i B_i K_i x(t - tau_i). :func:`characteristic_roots_delays` collocates
its generator on [-max tau_i, 0], :func:`stability_map` maps the spectral abscissa over
two channels' delays (with the exact m = 2 crossing curves of
:func:`crossing_curves_2`), and :func:`loop_at_a_time_margins` gives each channel's
margin with the others delay-free beside the simultaneous one.

Only numpy and scipy are imported: this module backs a light CLI command.
"""

from __future__ import annotations

import heapq
import itertools
import math
from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

from ..io.tables import frame

__all__ = [
    "NotStabilisingError",
    "Crossing",
    "DelayAnalysis",
    "delay_analysis",
    "delay_analysis_loop",
    "augmented_realisation",
    "delay_margin",
    "delay_crossings",
    "characteristic_roots",
    "spectral_abscissa",
    "SMALL_DELAY",
    "LoopStability",
    "loop_stability",
    "MAX_CROSSINGS",
    "MAX_EVENTS",
    "characteristic_roots_delays",
    "spectral_abscissa_delays",
    "DelayVectorStability",
    "loop_stability_delays",
    "StabilityMap",
    "stability_map",
    "crossing_curves_2",
    "LoopAtATimeMargins",
    "loop_at_a_time_margins",
]

#: Crossing events listed by :func:`delay_analysis` (the first ones by delay); the total
#: count is always given (``DelayAnalysis.crossings_total``).
MAX_CROSSINGS = 1000
#: Most crossing events :func:`delay_analysis` walks to find the stability intervals. Past
#: a delay computed in closed form the loop is unstable for good, so the walk stops there;
#: only a loop whose destabilising and stabilising crossing rates nearly cancel needs more,
#: and is refused (ValueError) rather than walked for minutes.
MAX_EVENTS = 1_000_000

_TWO_PI = 2.0 * math.pi
_EPS = np.finfo(float).eps


class NotStabilisingError(ValueError):
    """The delay-free loop A + BK is not Hurwitz, so there is no delay margin."""


@dataclass(frozen=True)
class Crossing:
    """One crossing of a conjugate root pair through the imaginary axis.

    Attributes
    ----------
    omega : float
        Gain-crossing frequency (rad/s, > 0): the pair is at ``+-j omega``.
    tau : float
        Delay (s) at which the pair is on the axis.
    direction : str
        ``"destabilising"`` (the pair moves into Re > 0 as tau increases) or
        ``"stabilising"`` (it moves into Re < 0).
    """

    omega: float
    tau: float
    direction: str


@dataclass(frozen=True)
class DelayAnalysis:
    """Stability of x' = A x + B K x(t - tau) over the delays 0 <= tau <= tau_max.

    Attributes
    ----------
    delay_margin : float or None
        Largest tau_m (s) with the loop exponentially stable for all 0 <= tau < tau_m;
        ``None`` if it is stable for every delay (no gain crossing), ``0.0`` if A + BK
        is not Hurwitz. Not limited by ``tau_max``.
    crossover : float or None
        Frequency (rad/s) of the root pair that crosses at the margin; ``None`` when
        ``delay_margin`` is ``None`` or 0.
    stable_at_zero : bool
        A + BK is Hurwitz.
    unstable_at_zero : int
        Number of eigenvalues of A + BK with Re >= 0.
    crossing_frequencies : tuple of float
        Every omega > 0 (rad/s) with |L(j omega)| = 1 (m inputs: with an eigenvalue of
        L(j omega) of modulus 1), ascending. Tangential ones (the
        loop gain touches 1 without crossing it) are included once; they make a root
        pair touch the axis and return, so they produce no :class:`Crossing`.
    crossings : tuple of Crossing
        The crossing events with 0 <= tau <= tau_max, sorted by tau: all of them, or the
        first ``max_crossings`` (:data:`MAX_CROSSINGS` by default) when there are more.
    stability_intervals : tuple of (float, float)
        Maximal intervals [a, b] (s) within [0, tau_max] on whose interior all roots
        are in Re < 0; ``b = tau_max`` if stability continues past it.
    tau_max : float
        Upper end (s) of the delay range analysed.
    crossings_total : int
        Number of crossing events with 0 <= tau <= tau_max (counted in closed form, not
        enumerated); ``len(crossings)`` when not truncated.
    crossings_truncated : bool
        ``crossings`` lists fewer than ``crossings_total`` events.
    """

    delay_margin: float | None
    crossover: float | None
    stable_at_zero: bool
    unstable_at_zero: int
    crossing_frequencies: tuple[float, ...]
    crossings: tuple[Crossing, ...]
    stability_intervals: tuple[tuple[float, float], ...]
    tau_max: float
    crossings_total: int = 0
    crossings_truncated: bool = False

    @property
    def delay_independent(self) -> bool:
        """Stable for every delay tau >= 0 (stable at zero, no gain crossing)."""
        return self.stable_at_zero and self.delay_margin is None

    def to_dataframe(self):
        """The stability switches as a ``pandas.DataFrame``, one row per :class:`Crossing`
        (sorted by tau): ``tau_s`` (s), ``omega_rad_s`` (rad/s), ``direction``
        (``"destabilising"`` / ``"stabilising"``). Raises
        :class:`jacketctl.io.tables.PandasMissingError` (an ``ImportError``) without pandas.
        """
        return frame([{"tau_s": c.tau, "omega_rad_s": c.omega, "direction": c.direction}
                      for c in self.crossings], ["tau_s", "omega_rad_s", "direction"])


# --------------------------------------------------------------------- validation
def _system(A, B, K) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A (n x n), B (n,), K (n,) as float arrays; ValueError on shape or non-finite."""
    try:
        A = np.asarray(A, dtype=float)
        B = np.asarray(B, dtype=float)
        K = np.asarray(K, dtype=float)
    except (TypeError, ValueError):
        raise ValueError("A, B, K must be real numeric arrays") from None
    if A.ndim != 2 or A.shape[0] != A.shape[1] or A.shape[0] == 0:
        raise ValueError(f"A must be a square n x n matrix, got shape {A.shape}")
    n = A.shape[0]
    if B.shape not in ((n,), (n, 1)):
        raise ValueError(f"B must have shape ({n},) or ({n}, 1), got {B.shape}")
    if K.shape not in ((n,), (1, n)):
        raise ValueError(f"K must have shape ({n},) or (1, {n}), got {K.shape}")
    for name, M in (("A", A), ("B", B), ("K", K)):
        if not np.all(np.isfinite(M)):
            raise ValueError(f"{name} must contain only finite numbers")
    return A, B.ravel(), K.ravel()


def _mimo_system(A, B, K) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """A (n, n), B (n, m), K (m, n) as float arrays when there are m >= 2 inputs; None for
    one input (B (n,)/(n, 1), K (n,)/(1, n): the m = 1 path, :func:`_system`).

    ValueError on inconsistent shapes or non-finite entries.
    """
    try:
        A = np.asarray(A, dtype=float)
        B = np.asarray(B, dtype=float)
        K = np.asarray(K, dtype=float)
    except (TypeError, ValueError):
        raise ValueError("A, B, K must be real numeric arrays") from None
    wide = (B.ndim == 2 and B.shape[1] >= 2) or (K.ndim == 2 and K.shape[0] >= 2)
    if not wide:
        return None
    if A.ndim != 2 or A.shape[0] != A.shape[1] or A.shape[0] == 0:
        raise ValueError(f"A must be a square n x n matrix, got shape {A.shape}")
    n = A.shape[0]
    if B.ndim != 2 or B.shape[0] != n:
        raise ValueError(f"B must have shape ({n}, m), got {B.shape}")
    m = B.shape[1]
    if K.shape != (m, n):
        raise ValueError(f"K must have shape ({m}, {n}) for B of shape {B.shape}, "
                         f"got {K.shape}")
    for name, M in (("A", A), ("B", B), ("K", K)):
        if not np.all(np.isfinite(M)):
            raise ValueError(f"{name} must contain only finite numbers")
    return A, B, K


def _arrays(A, B, K) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(A, B, K, A1 = B K): one input as :func:`_system` (B, K ravelled, A1 by np.outer,
    the operations of the m = 1 code), m inputs as :func:`_mimo_system` (A1 = B @ K)."""
    mimo = _mimo_system(A, B, K)
    if mimo is None:
        A, B, K = _system(A, B, K)
        return A, B, K, np.outer(B, K)
    A, B, K = mimo
    return A, B, K, B @ K


def _delay(name: str, value, positive: bool = False) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number (s), got {value!r}") from None
    if not math.isfinite(v) or v < 0.0 or (positive and v == 0.0):
        rel = "> 0" if positive else ">= 0"
        raise ValueError(f"{name} must be finite and {rel} (s), got {value!r}")
    return v


# ------------------------------------------------------------- loop transfer function
def _loop(A: np.ndarray, B: np.ndarray, K: np.ndarray, s: complex) -> tuple[complex, complex]:
    """L(s) = K (sI - A)^-1 B and L'(s) = -K (sI - A)^-2 B by one LU factorisation.

    Evaluated through linear solves, not polynomial coefficients (ill-conditioned).
    """
    lu = sla.lu_factor(s * np.eye(A.shape[0]) - A, check_finite=False)
    x = sla.lu_solve(lu, B.astype(complex), check_finite=False)
    y = sla.lu_solve(lu, x, check_finite=False)
    return complex(K @ x), complex(-(K @ y))


def _log_gain(A, B, K, w: float) -> tuple[float, float, float]:
    """g = log|L(j w)|, g' = dg/dw (s), theta = arg L(j w) (rad)."""
    L, dL = _loop(A, B, K, 1j * w)
    if L == 0:
        return -math.inf, 0.0, 0.0
    r = 1j * dL / L  # d/dw log L(j w) = g' + j theta'
    return math.log(abs(L)), r.real, math.atan2(L.imag, L.real)


def _newton_gain(A, B, K, w0: float) -> float | None:
    """Refine a gain crossing |L(j w)| = 1 from w0 (rad/s); None if it does not converge."""
    w = w0
    for _ in range(60):
        g, dg, _ = _log_gain(A, B, K, w)
        if not math.isfinite(g) or dg == 0.0:
            return None
        step = g / dg
        # Damp steps that would make w <= 0 or jump far away (to another crossing).
        if abs(step) > 0.5 * w:
            step = math.copysign(0.5 * w, step)
        w -= step
        if abs(step) <= 4.0 * _EPS * w:
            g, _, _ = _log_gain(A, B, K, w)
            return w if abs(g) < 1e-10 else None
    g, _, _ = _log_gain(A, B, K, w)
    return w if abs(g) < 1e-12 else None


def _tangential(A, B, K, w0: float) -> float | None:
    """A tangential crossing near w0: |L| has a local extremum equal to 1 there.

    Newton on g'(w) with a finite-difference g''; accepted if |g| < 1e-9 at the extremum.
    """
    w = w0
    for _ in range(40):
        h = 1e-6 * w
        _, d0, _ = _log_gain(A, B, K, w)
        _, dp, _ = _log_gain(A, B, K, w + h)
        _, dm, _ = _log_gain(A, B, K, w - h)
        d2 = (dp - dm) / (2 * h)
        if d2 == 0.0 or not math.isfinite(d2):
            return None
        step = d0 / d2
        if abs(step) > 0.1 * w:
            return None
        w -= step
        if abs(step) <= 1e-13 * w:
            break
    g, _, _ = _log_gain(A, B, K, w)
    return w if abs(g) < 1e-9 else None


def _gain_crossings(A, B, K) -> tuple[list[float], list[float]]:
    """All omega > 0 with |L(j omega)| = 1: (simple crossings, tangential ones), rad/s."""
    nb, nk = np.linalg.norm(B), np.linalg.norm(K)
    if nb == 0.0 or nk == 0.0:
        return [], []
    # L is unchanged by B -> c B, K -> K / c; equalising the norms keeps H well scaled.
    c = math.sqrt(nk / nb)
    Bs, Ks = B * c, K / c
    n = A.shape[0]
    # H has j w as an eigenvalue iff |L(j w)| = 1 (gamma = 1, no feedthrough): it is the
    # state matrix of 1 / (1 - L(-s) L(s)). Checked numerically in tests/analysis/test_margin.py.
    H = np.block([[A, np.outer(Bs, Bs)], [-np.outer(Ks, Ks), -A.T]])
    ev = np.linalg.eigvals(H)
    scale = np.linalg.norm(H, 1)
    # Loose: a double (tangential) eigenvalue splits by ~sqrt(eps) off the axis; Newton
    # below is the real test, this only selects starting points.
    cand = sorted(
        float(abs(z.imag))
        for z in ev
        if abs(z.real) <= 1e-6 * (abs(z) + scale) and abs(z.imag) > 1e-12 * scale
    )
    simple: list[float] = []
    tangent: list[float] = []
    for w0 in cand:
        w = _newton_gain(A, B, K, w0)
        if w is None:
            w = _tangential(A, B, K, w0)
            if w is not None:
                tangent.append(w)
            continue
        _, dg, _ = _log_gain(A, B, K, w)
        if abs(dg) * w < 1e-7:
            tangent.append(w)
        else:
            simple.append(w)
    simple = _unique(simple)
    tangent = [t for t in _unique(tangent) if all(abs(t - w) > 1e-9 * w for w in simple)]
    if not _consistent(A, B, K, simple):
        simple = _unique(simple + _scan(A, B, K, ev, n))
    return simple, tangent


def _unique(ws: list[float]) -> list[float]:
    out: list[float] = []
    for w in sorted(ws):
        if not out or w - out[-1] > 1e-9 * w:
            out.append(w)
    return out


def _consistent(A, B, K, simple: list[float]) -> bool:
    """Simple crossings must alternate in slope sign, starting from the sign of g(0).

    L is strictly proper, so g -> -inf as omega -> inf and the last crossing is downward.
    """
    L0 = complex(K @ np.linalg.solve(-A, B))
    sign = 1 if abs(L0) > 1.0 else -1
    for w in simple:
        _, dg, _ = _log_gain(A, B, K, w)
        s = 1 if dg > 0 else -1
        if s == sign:  # a crossing must go against the current sign of g
            return False
        sign = s
    return sign == -1


def _scan(A, B, K, ev: np.ndarray, n: int) -> list[float]:
    """Fallback: bracket sign changes of g on a dense logarithmic grid, then brentq."""
    from scipy.optimize import brentq

    mags = np.abs(np.concatenate([ev, np.linalg.eigvals(A)]))
    mags = mags[mags > 0]
    lo, hi = mags.min() / 100.0, mags.max() * 100.0
    grid = np.geomspace(lo, hi, 4000 + 200 * n)
    g = np.array([_log_gain(A, B, K, w)[0] for w in grid])
    out = []
    for i in np.nonzero(np.sign(g[:-1]) != np.sign(g[1:]))[0]:
        f = lambda w: _log_gain(A, B, K, w)[0]  # noqa: E731
        out.append(brentq(f, grid[i], grid[i + 1], xtol=1e-15, rtol=4 * _EPS))
    return out


# ------------------------------------------------------- m inputs: eigenvalue branches
def _loop_matrix(A, B, K, s: complex) -> tuple[np.ndarray, np.ndarray]:
    """L(s) = K (sI - A)^-1 B and L'(s) = -K (sI - A)^-2 B, both (m, m).

    np.linalg.solve rather than lu_solve: OpenBLAS's threaded multi-right-hand-side
    zgetrs was measured 1000x slower than this on a loaded 2-core machine.
    """
    M = s * np.eye(A.shape[0]) - A
    X = np.linalg.solve(M, B.astype(complex))
    Y = np.linalg.solve(M, X)
    return K @ X, -(K @ Y)


def _branches(A, B, K, w: float) -> tuple[np.ndarray, np.ndarray]:
    """Eigenvalues lambda_i of L(j w) (m,) and r_i = d/dw log lambda_i(j w) (m,, s).

    First-order perturbation of a simple eigenvalue: d lambda / ds = y^H L'(s) x / (y^H x)
    with x, y its right and left eigenvectors, and d/dw = j d/ds on the axis; so
    Re r_i = d/dw log|lambda_i| and Im r_i = d/dw arg lambda_i.
    """
    L, dL = _loop_matrix(A, B, K, 1j * w)
    lam, yl, xr = sla.eig(L, left=True, right=True, check_finite=False)
    num = np.einsum("ij,ik,kj->j", yl.conj(), dL, xr)
    den = np.einsum("ij,ij->j", yl.conj(), xr)
    with np.errstate(divide="ignore", invalid="ignore"):
        r = 1j * num / (den * lam)
    return lam, r


def _newton_branch(A, B, K, w0: float, lam0: complex) -> tuple[float, complex] | None:
    """Refine |lambda(j w)| = 1 on the branch through lambda0 at w0 (rad/s): Newton on
    log|lambda|, the branch followed by its first-order prediction. (w, lambda) or None."""
    w, target = w0, complex(lam0)
    for _ in range(60):
        lam, r = _branches(A, B, K, w)
        i = int(np.argmin(np.abs(lam - target)))
        if lam[i] == 0 or not np.isfinite(r[i]):
            return None
        g, dg = math.log(abs(lam[i])), float(r[i].real)
        if dg == 0.0:
            return None
        step = g / dg
        if abs(step) > 0.5 * w:
            step = math.copysign(0.5 * w, step)
        w -= step
        target = complex(lam[i] * np.exp(-r[i] * step))
        if abs(step) <= 4.0 * _EPS * w:
            lam, _ = _branches(A, B, K, w)
            i = int(np.argmin(np.abs(lam - target)))
            return (w, complex(lam[i])) if abs(math.log(abs(lam[i]))) < 1e-10 else None
    # Steps stuck at the rounding level (never <= 4 eps w): accept a converged gain.
    lam, _ = _branches(A, B, K, w)
    i = int(np.argmin(np.abs(lam - target)))
    return (w, complex(lam[i])) if abs(math.log(abs(lam[i]))) < 1e-12 else None


def _kron_matrix(A, B, K) -> np.ndarray:
    """The 2nm x 2nm real matrix whose imaginary-axis eigenvalues j w are exactly the w
    with lambda_i(j w) conj(lambda_j(j w)) = 1 for some eigenvalues i, j of L(j w).

    conj L(j w) = L(-j w), and the eigenvalues of L(s) (x) L(-s) are the products
    lambda_i(s) lambda_j(-s), so these w are the zeros on the axis of
    det(I - L(s) (x) L(-s)). L(s) (x) L(-s) = (L(s) (x) I_m)(I_m (x) L(-s)) is the series
    connection of (A (x) I_m, B (x) I_m, K (x) I_m) after (-I_m (x) A, -I_m (x) B,
    I_m (x) K); closing det(I - G) gives [[A (x) I, B (x) K], [-K (x) B, -I (x) A]], whose
    characteristic polynomial is det(sI - A (x) I) det(sI + I (x) A) det(I - G(s)). With A
    free of imaginary eigenvalues the axis eigenvalues are thus those w, a superset of the
    crossings (i = j); pairs i != j (equal arguments, reciprocal moduli) are filtered.
    For m = 1 it is a similarity transform of the Hamiltonian of :func:`_gain_crossings`.
    """
    n, m = B.shape
    eye_m = np.eye(m)
    return np.block([[np.kron(A, eye_m), np.kron(B, K)],
                     [-np.kron(K, B), -np.kron(eye_m, A)]])


def _mimo_streams(A, B, K) -> tuple[list, tuple[float, ...]]:
    """Crossing streams [(omega, t0, period, destabilising)], one per (frequency, branch
    with |lambda| = 1), and every crossing frequency (simple and tangential), rad/s.

    A branch that only touches |lambda| = 1 (tangential) is recognised when Newton
    converges to it with a vanishing slope; unlike the m = 1 path there is no separate
    extremum search and no grid fallback. A repeated, semi-simple eigenvalue (identical
    channels) gives one stream per copy; a defective one (a Jordan block of L(j omega)
    on the unit circle: no first-order slope) raises ValueError.
    """
    nb, nk = np.linalg.norm(B), np.linalg.norm(K)
    if nb == 0.0 or nk == 0.0:
        return [], ()
    c = math.sqrt(nk / nb)  # eig L is unchanged by B -> c B, K -> K / c
    Bs, Ks = B * c, K / c
    H = _kron_matrix(A, Bs, Ks)
    ev = np.linalg.eigvals(H)
    scale = np.linalg.norm(H, 1)
    cand = sorted(
        float(abs(z.imag))
        for z in ev
        if abs(z.real) <= 1e-6 * (abs(z) + scale) and abs(z.imag) > 1e-12 * scale
    )
    found: list[float] = []
    for w0 in cand:
        lam, _ = _branches(A, B, K, w0)
        mod = np.abs(np.log(np.abs(lam) + 1e-300))
        # Every branch near unit modulus (the genuine one is within rounding of 1).
        ok = False
        for i in np.nonzero(mod <= max(0.1, 2.0 * float(mod.min())))[0]:
            got = _newton_branch(A, B, K, w0, complex(lam[i]))
            if got is not None:
                found.append(got[0])
                ok = True
        if not ok and float(mod.min()) < 1e-6:
            # A branch is at unit modulus here (a genuine candidate, not an i != j
            # product) and Newton did not refine it: refuse rather than drop a crossing.
            raise ValueError(
                f"delay_analysis: could not refine the gain crossing near w = {w0:.6g} "
                "rad/s (an eigenvalue of L(j w) touching modulus 1?)")
    freqs = _unique(found)
    per_freq = []
    out_freqs: list[float] = []
    for w in freqs:
        lam, r = _branches(A, B, K, w)
        for i in np.nonzero(np.abs(np.log(np.abs(lam) + 1e-300)) < 1e-8)[0]:
            out_freqs.append(w)
            dg = float(r[i].real)
            if not math.isfinite(dg):
                raise ValueError(
                    f"delay_analysis: L(j w) has a defective eigenvalue of modulus 1 at "
                    f"w = {w:.6g} rad/s (no first-order crossing direction)")
            if abs(dg) * w < 1e-7:
                continue  # tangential: the pair touches the axis and returns
            theta = math.atan2(lam[i].imag, lam[i].real)
            # e^{-j w tau} lambda = 1  <=>  w tau = arg lambda + 2 pi k.
            phase = theta % _TWO_PI
            if phase > _TWO_PI * (1.0 - 1e-14):
                phase = 0.0
            per_freq.append((w, phase / w, _TWO_PI / w, dg < 0.0))
    return per_freq, tuple(_unique(out_freqs))


# ------------------------------------------------------------------ delay analysis
def _count_unstable(eigs: np.ndarray) -> int:
    return int(np.count_nonzero(eigs.real >= 0.0))


def delay_analysis(A, B, K, tau_max: float = 1.0,
                   max_crossings: int = MAX_CROSSINGS) -> DelayAnalysis:
    """Exact stability analysis of x' = A x + B K x(t - tau) for 0 <= tau <= tau_max.

    Works for any K (stabilising or not).

    Parameters
    ----------
    A : array (n, n)
        State matrix (1/s), eq. (4); must have no eigenvalue on the imaginary axis.
    B : array (n,) or (n, m)
        Input vector (state units per N s), eq. (4); m columns for m actuators.
    K : array (n,) or (m, n)
        State-feedback gain, u = K x (N per state unit); m rows for m actuators (one
        common delay on every channel; crossings then come from the eigenvalues of
        L(j omega) of unit modulus, one stream per eigenvalue branch).
    tau_max : float
        Largest delay (s) for the lists of crossings and stability intervals. Any finite
        value: the work does not grow with it (the crossings are counted in closed form,
        listed up to ``max_crossings``, and walked only up to the delay past which the
        loop stays unstable, see :func:`_settle_delay`).
    max_crossings : int
        Most crossing events listed in ``crossings`` (the first ones by delay).

    Returns
    -------
    DelayAnalysis
        The delay margin (s, to machine precision, not limited by tau_max), its
        crossover frequency (rad/s), the crossing events and the stability intervals.

    Raises
    ------
    ValueError
        Bad shapes, non-finite entries, tau_max <= 0, or A with an eigenvalue on the
        imaginary axis (the factorisation through L(s) needs det(j w I - A) != 0); or
        more than :data:`MAX_EVENTS` crossing events to walk below tau_max (only when
        the destabilising and stabilising crossing rates nearly cancel); for m inputs
        also a defective eigenvalue of L(j omega) on the unit circle.
    """
    mimo = _mimo_system(A, B, K)
    A, B, K = _system(A, B, K) if mimo is None else mimo
    tau_max = _delay("tau_max", tau_max, positive=True)
    if isinstance(max_crossings, bool) or int(max_crossings) != max_crossings \
            or max_crossings < 0:
        raise ValueError(f"max_crossings must be an integer >= 0, got {max_crossings!r}")
    eig_a = np.linalg.eigvals(A)
    on_axis = np.abs(eig_a.real) <= 1e-10 * np.maximum(1.0, np.abs(eig_a))
    if np.any(on_axis):
        z = eig_a[on_axis][0]
        raise ValueError(
            f"A has an eigenvalue on the imaginary axis ({z.real:.3g}{z.imag:+.3g}j); "
            "the delay analysis needs det(j w I - A) != 0"
        )
    if mimo is not None:
        # m inputs: det(I - L(s) e^{-s tau}) = 0, one crossing stream per eigenvalue branch.
        closed = np.linalg.eigvals(A + B @ K)
        unstable0 = _count_unstable(closed)
        lam0 = np.linalg.eigvals(K @ np.linalg.solve(-A, B))
        # s = 0 is a root for every tau iff det(I - L(0)) = 0.
        root_at_zero = bool(np.any(np.abs(1.0 - lam0) <= 1e-12 * np.maximum(1.0, np.abs(lam0))))
        if root_at_zero:
            unstable0 = max(unstable0, 1)
        per_freq, freqs = _mimo_streams(A, B, K)
        return _walk(per_freq, freqs, unstable0, root_at_zero, tau_max, max_crossings)
    closed = np.linalg.eigvals(A + np.outer(B, K))
    unstable0 = _count_unstable(closed)
    L0 = complex(K @ np.linalg.solve(-A, B))
    root_at_zero = abs(1.0 - L0) <= 1e-12 * max(1.0, abs(L0))
    if root_at_zero:
        # s = 0 is a characteristic root for every tau: never exponentially stable.
        unstable0 = max(unstable0, 1)

    simple, tangent = _gain_crossings(A, B, K)
    freqs = tuple(sorted(simple + tangent))

    # For each simple crossing: theta = arg L(j w) and the slope of log|L| decide the
    # delays tau_k = (theta mod 2 pi + 2 pi k) / w and the direction.
    per_freq = []
    for w in simple:
        _, dg, theta = _log_gain(A, B, K, w)
        phase = theta % _TWO_PI
        if phase > _TWO_PI * (1.0 - 1e-14):
            phase = 0.0  # theta = -0 rounds up to 2 pi: the pair is on the axis at tau = 0
        per_freq.append((w, phase / w, _TWO_PI / w, dg < 0.0))
    return _walk(per_freq, freqs, unstable0, root_at_zero, tau_max, max_crossings)


def _walk(per_freq, freqs, unstable0: int, root_at_zero: bool, tau_max: float,
          max_crossings: int) -> DelayAnalysis:
    """The margin, the listed crossings and the stability intervals from the crossing
    streams ``per_freq`` [(omega, first tau, period, destabilising)], one per frequency
    (m = 1) or per (frequency, eigenvalue branch) (m inputs), by counting unstable roots
    from ``unstable0`` (the roots of A + BK in Re >= 0)."""
    stable0 = unstable0 == 0
    margin: float | None
    crossover: float | None
    if not stable0:
        margin, crossover = 0.0, None
    else:
        destab = [(t0, w) for w, t0, _, d in per_freq if d]
        if destab:
            margin, crossover = min(destab)
        else:
            margin, crossover = None, None

    # Crossings of frequency w are at tau_k = t0 + k 2 pi / w, k = 0..k_max: counted in
    # closed form, merged lazily by (tau, omega) (the order a full sort would give).
    k_maxes = [math.floor((tau_max - t0) / period) if t0 <= tau_max else -1
               for _, t0, period, _ in per_freq]
    total = sum(k + 1 for k in k_maxes)
    listed = tuple(itertools.islice(_event_stream(per_freq, k_maxes), int(max_crossings)))

    intervals: list[tuple[float, float]] = []
    if not root_at_zero:
        # Past tau_stop the count of unstable roots never returns to 0: stop walking there.
        tau_stop = _settle_delay(per_freq, unstable0)
        count = unstable0
        start: float | None = 0.0 if count == 0 else None
        for i, ev in enumerate(_event_stream(per_freq, k_maxes)):
            if ev.tau > tau_stop and count > 0:
                break
            if i >= MAX_EVENTS:
                raise ValueError(
                    f"delay_analysis: more than {MAX_EVENTS} root crossings to walk below "
                    f"tau_max = {tau_max:g} s before the loop stays unstable; give a "
                    "smaller tau_max"
                )
            if ev.direction == "destabilising":
                # A pair on the axis at tau = 0 is already counted (Re >= 0).
                if ev.tau > 0.0:
                    count += 2
            else:
                count = max(count - 2, 0)  # max(): guards against rounding at coincident events
            if count > 0 and start is not None:
                if ev.tau > start:
                    intervals.append((start, ev.tau))
                start = None
            elif count == 0 and start is None:
                start = ev.tau
        if start is not None and tau_max > start:
            intervals.append((start, tau_max))

    return DelayAnalysis(
        delay_margin=margin,
        crossover=crossover,
        stable_at_zero=stable0,
        unstable_at_zero=unstable0,
        crossing_frequencies=freqs,
        crossings=listed,
        stability_intervals=tuple(intervals),
        tau_max=tau_max,
        crossings_total=total,
        crossings_truncated=len(listed) < total,
    )


def _event_stream(per_freq, k_maxes) -> Iterator[Crossing]:
    """Crossing events of every frequency, lazily merged in (tau, omega) order."""
    def one(w: float, t0: float, period: float, d: bool, k_max: int) -> Iterator[Crossing]:
        name = "destabilising" if d else "stabilising"
        return (Crossing(w, t0 + k * period, name) for k in range(k_max + 1))

    streams = [one(*f, k) for f, k in zip(per_freq, k_maxes, strict=True)]
    return heapq.merge(*streams, key=lambda c: (c.tau, c.omega))


def _settle_delay(per_freq, unstable0: int) -> float:
    """A delay (s) past which the loop has unstable roots for good; inf if none is known:
    :func:`_settle_bound` plus one longest period for rounding."""
    safe = _settle_bound(per_freq, unstable0)
    if not math.isfinite(safe):
        return safe
    return safe * (1.0 + 1e-9) + max(p for _, _, p, _ in per_freq)


def _settle_bound(per_freq, unstable0: int) -> float:
    """The closed-form delay (s) past which N(tau) > 0 for good; inf if none is known.

    With x = (tau - t0) / P per frequency (P = 2 pi / w), frequency w has contributed
    floor(x) + 1 events by tau (none while x < 0, and x > -1 since t0 < P), so the count of
    unstable roots obeys

        N(tau) >= N0 + 2 sum_d (x_d - 1) - 2 sum_s (x_s + 1)
               =  N0 + 2 [tau (R_d - R_s) - C],  R = sum 1/P,
        C = sum_d (t0_d / P_d + 1) + sum_s (1 - t0_s / P_s)

    (d: destabilising, s: stabilising frequencies; the rounding guard of the walk only
    raises the count). So N > 0 for tau > (C - N0 / 2) / (R_d - R_s) when R_d > R_s. That
    holds for a strictly proper loop whose crossings alternate in slope (the highest is
    destabilising, and each stabilising one has a higher destabilising partner, with the
    shorter period); it is not assumed: R_d <= R_s gives inf (walk everything).
    """
    rd = sum(1.0 / p for _, _, p, d in per_freq if d)
    rs = sum(1.0 / p for _, _, p, d in per_freq if not d)
    if not per_freq or rd <= rs * (1.0 + 1e-12):
        return math.inf
    c = sum(t0 / p + 1.0 for _, t0, p, d in per_freq if d)
    c += sum(1.0 - t0 / p for _, t0, p, d in per_freq if not d)
    return max(c - 0.5 * unstable0, 0.0) / (rd - rs)


def delay_margin(A, B, K) -> float | None:
    """Delay margin (s) of x' = A x + B K x(t - tau); shapes as in :func:`delay_analysis`.

    The largest tau_m such that the loop is exponentially stable for all delays
    0 <= tau < tau_m, to machine precision (tau_m = theta / omega at the first
    destabilising gain crossing). ``None`` if it is stable for every delay.

    Raises
    ------
    NotStabilisingError
        A + BK is not Hurwitz (there is no margin to speak of).
    """
    A, B, K, A1 = _arrays(A, B, K)
    res = delay_analysis(A, B, K, tau_max=1.0)
    if not res.stable_at_zero:
        alpha = float(np.max(np.linalg.eigvals(A + A1).real))
        raise NotStabilisingError(
            f"A+BK is not Hurwitz (spectral abscissa {alpha:.6g} 1/s >= 0): no delay margin"
        )
    return res.delay_margin


def delay_crossings(A, B, K, tau_max: float = 1.0) -> tuple[Crossing, ...]:
    """Every root crossing of the imaginary axis for 0 <= tau <= tau_max (s), by tau."""
    return delay_analysis(A, B, K, tau_max).crossings


# ------------------------------------------------------------- characteristic roots
def _cheb(N: int) -> tuple[np.ndarray, np.ndarray]:
    """Chebyshev points x_j = cos(j pi / N) on [-1, 1] and the differentiation matrix.

    Trefethen, Spectral Methods in MATLAB (2000), program cheb.m.
    """
    x = np.cos(np.pi * np.arange(N + 1) / N)
    c = np.ones(N + 1)
    c[0] = c[-1] = 2.0
    c *= (-1.0) ** np.arange(N + 1)
    dX = x[:, None] - x[None, :]
    D = np.outer(c, 1.0 / c) / (dX + np.eye(N + 1))
    D -= np.diag(D.sum(axis=1))
    return x, D


def _collocation_eigs(A: np.ndarray, A1: np.ndarray, tau: float, N: int) -> np.ndarray:
    """Eigenvalues of the pseudospectral discretisation of the DDE's generator.

    The state is phi on [-tau, 0] sampled at theta_j = tau (x_j - 1) / 2; rows 1..N
    impose phi' = (2 / tau) D phi, row 0 the splicing condition
    phi'(0) = A phi(0) + A1 phi(-tau) (Breda, Maset & Vermiglio 2005).
    """
    n = A.shape[0]
    _, D = _cheb(N)
    M = np.zeros((n * (N + 1), n * (N + 1)))
    M[:n, :n] = A
    M[:n, N * n :] += A1
    M[n:, :] = np.kron((2.0 / tau) * D[1:, :], np.eye(n))
    return np.linalg.eigvals(M)


def _newton_det(pencil, s0: complex, real: bool) -> complex | None:
    """Newton on f(s) = det(M(s)) with f'/f = tr(M^-1 M') (Jacobi's formula); ``pencil(s)``
    gives (M(s), M'(s)). ``real``: real steps only (a real root). None if it fails."""
    s = complex(s0)
    for _ in range(40):
        M, dM = pencil(s)
        try:
            r = np.trace(np.linalg.solve(M, dM))
        except np.linalg.LinAlgError:
            return s  # M singular: s is a root to working precision
        if r == 0:
            return None
        step = 1.0 / r
        if real:
            step = complex(step.real, 0.0)
        s -= step
        if not np.isfinite(s):
            return None
        if abs(step) <= 1e-14 * (1.0 + abs(s)):
            return s
    return None


def _newton_root(A, A1, tau: float, s0: complex, real: bool) -> complex | None:
    """Newton on f(s) = det(M(s)), M(s) = sI - A - A1 e^{-s tau}; None if it fails.

    f'/f = tr(M^-1 M') with M' = I + tau A1 e^{-s tau} (Jacobi's formula).
    """
    eye = np.eye(A.shape[0])

    def pencil(s):
        e = np.exp(-s * tau)
        return s * eye - A - A1 * e, eye + tau * A1 * e

    return _newton_det(pencil, s0, real)


def _rightmost(ev: np.ndarray, m: int) -> np.ndarray:
    """Representatives (real roots, upper members of pairs) of the m rightmost of ev."""
    upper = ev.imag > -1e-9 * (1.0 + np.abs(ev))
    keep = ev[upper]
    keep = np.where(np.abs(keep.imag) <= 1e-9 * (1.0 + np.abs(keep)), keep.real + 0j, keep)
    keep = keep[np.argsort(-keep.real, kind="stable")]
    # A complex representative stands for two roots.
    counts = np.cumsum(np.where(keep.imag > 0, 2, 1))
    return keep[: int(np.searchsorted(counts, m)) + 1]


def _settled(a: np.ndarray, b: np.ndarray, tol: float, floor: float) -> bool:
    """Every root in a has one in b within tol (relative) or the rounding floor (absolute)."""
    if a.size == 0 or b.size == 0:
        return a.size == b.size
    d = np.abs(a[:, None] - b[None, :]).min(axis=1)
    return bool(np.all(d <= np.maximum(tol * (1.0 + np.abs(a)), floor)))


#: Below this tau x (largest of |eig(A + BK)|, ||BK||), :func:`characteristic_roots` refines
#: the eigenvalues of A + BK instead of collocating (the generator is ill-conditioned there).
SMALL_DELAY = 1e-6


def _small_delay_roots(A, A1, tau: float, m: int, refine: bool) -> np.ndarray | None:
    """The rightmost roots at a tiny delay (tau |loop| < SMALL_DELAY), else None.

    The collocated generator's entries grow like 1/tau, so it loses every digit as tau -> 0
    (spurious roots of 1e36 1/s at 1e-50 s). The roots that matter are then the eigenvalues
    of A + BK moved by O(tau); all others lie beyond Re s ~ -log(1/(tau |BK|)) / tau.
    Newton on the true equation from eig(A + BK).
    """
    ev0 = np.linalg.eigvals(A + A1)
    scale = max(float(np.max(np.abs(ev0))), float(np.linalg.norm(A1, 2)), _EPS)
    if not tau * scale < SMALL_DELAY:
        return None
    cand = _rightmost(ev0, m)
    if refine:
        cand = _refine(A, A1, tau, cand, ev0)
    return _sort_roots(np.concatenate([cand, np.conj(cand[cand.imag > 0])]))


def characteristic_roots(
    A,
    B,
    K,
    tau: float,
    n_roots: int = 6,
    n_nodes: int | None = None,
    refine: bool = True,
) -> np.ndarray:
    """Rightmost roots (1/s) of det(sI - A - B K e^{-s tau}) = 0, by real part descending.

    Chebyshev collocation of the infinitesimal generator of x' = A x + B K x(t - tau)
    on [-tau, 0] (Breda-Maset-Vermiglio), optionally polished by Newton on
    det(sI - A - A1 e^{-s tau}) with A1 = B K and f'/f = tr(M^-1 M').

    Parameters
    ----------
    A, B, K : arrays (n, n), (n,), (n,) or (n, n), (n, m), (m, n)
        As in :func:`delay_analysis` (A1 = B K).
    tau : float
        Delay (s), >= 0. At tau = 0 the result is the eigenvalues of A + BK; below
        :data:`SMALL_DELAY` / (the loop's largest rate) they are Newton-refined on the
        characteristic equation (at most n roots).
    n_roots : int
        How many roots to return (at most n when tau = 0). Conjugate pairs are listed
        with the positive imaginary part first.
    n_nodes : int or None
        Number N of Chebyshev intervals (N + 1 nodes). ``None``: increased from 12 by
        factors of 1.5 until the rightmost roots move by less than 1e-7 (refine) or
        1e-11 (no refine) relative, up to N = 192.
    refine : bool
        Newton-refine each root to machine precision. A refined value is kept only
        if it stays closer to its starting point than to any other collocation root.

    Returns
    -------
    ndarray, complex, shape (min(n_roots, available),)
    """
    A, B, K, A1 = _arrays(A, B, K)
    tau = _delay("tau", tau)
    if isinstance(n_roots, bool) or int(n_roots) != n_roots or n_roots < 1:
        raise ValueError(f"n_roots must be an integer >= 1, got {n_roots!r}")
    n_roots = int(n_roots)
    if n_nodes is not None and (
        isinstance(n_nodes, bool) or int(n_nodes) != n_nodes or n_nodes < 2
    ):
        raise ValueError(f"n_nodes must be an integer >= 2 or None, got {n_nodes!r}")
    if tau == 0.0:
        ev = np.linalg.eigvals(A + A1)
        return _sort_roots(ev)[:n_roots]

    m = n_roots + 4  # a few extra candidates: refinement may reorder the tail
    small = _small_delay_roots(A, A1, tau, m, refine)
    if small is not None:
        return small[:n_roots]
    if n_nodes is not None:
        ev = _collocation_eigs(A, A1, tau, int(n_nodes))
        cand = _rightmost(ev, m)
    else:
        cand, ev, _ = _adaptive_collocation(A, A1, tau, m, n_roots, refine, 192)
    if refine:
        cand = _refine(A, A1, tau, cand, ev)
    roots = np.concatenate([cand, np.conj(cand[cand.imag > 0])])
    return _sort_roots(roots)[:n_roots]


def _adaptive_collocation(A, A1, tau: float, m: int, n_roots: int, refine: bool,
                          max_nodes: int) -> tuple[np.ndarray, np.ndarray, bool]:
    """Collocation of one delay from N = 12 up by factors 1.5 (to ``max_nodes``) until the
    n_roots rightmost settle: (m candidates, last eigenvalues, whether they settled)."""
    norm_a = float(np.linalg.norm(A, 1) + np.linalg.norm(A1, 1))
    return _settle_collocation(lambda N: _collocation_eigs(A, A1, tau, N), tau, norm_a, m,
                               n_roots, refine, max_nodes)


def _settle_collocation(eigs, tau: float, norm_a: float, m: int, n_roots: int, refine: bool,
                        max_nodes: int) -> tuple[np.ndarray, np.ndarray, bool]:
    """Collocation ``eigs(N)`` from N = 12 up by factors 1.5 (to ``max_nodes``) until the
    n_roots rightmost settle (``tau``: the longest delay, ``norm_a``: ||A||_1 + ||A1||_1
    for the rounding floor): (m candidates, last eigenvalues, whether they settled)."""
    tol = 1e-7 if refine else 1e-11
    N = 12
    ev = eigs(N)
    cand = _rightmost(ev, m)
    done = False
    while N < max_nodes:
        N = min(max_nodes, int(math.ceil(1.5 * N)))
        ev = eigs(N)
        new = _rightmost(ev, m)
        k = _rightmost(new, n_roots).size  # representatives of the n_roots wanted
        # Eigenvalues of the discretisation carry rounding errors ~ eps ||M||, with
        # ||M|| ~ 2 N^2 / tau: for tiny tau that floor, not tol, is reachable.
        floor = 1e3 * _EPS * (2.0 * N * N / tau + norm_a)
        # Only the n_roots rightmost need to have settled.
        done = _settled(new[:k], cand, tol, floor) and _settled(cand[:k], new, tol, floor)
        cand = new
        if done:
            break
    return cand, ev, done


def _refine_basin(cand: np.ndarray, ev: np.ndarray, newton) -> np.ndarray:
    """Each candidate root polished by ``newton(s0, real)`` (None when it fails), kept only
    if Newton stayed in s0's basin (closer than half the distance to the other eigenvalues)
    and found a new root; else the unrefined candidate."""
    out: list[complex] = []
    for s0 in cand:
        others = ev[np.abs(ev - s0) > 1e-12 * (1.0 + abs(s0))]
        sep = float(np.abs(others - s0).min()) if others.size else math.inf
        s = newton(s0, s0.imag == 0.0)
        if (
            s is not None
            and abs(s - s0) < 0.5 * sep
            and all(abs(s - t) > 1e-10 * (1.0 + abs(s)) for t in out)
        ):
            if abs(s.imag) <= 1e-12 * (1.0 + abs(s)):
                s = complex(s.real, 0.0)
            out.append(complex(s.real, abs(s.imag)))
        else:
            out.append(complex(s0))
    return np.array(out, dtype=complex)


def _refine(A, A1, tau: float, cand: np.ndarray, ev: np.ndarray) -> np.ndarray:
    return _refine_basin(cand, ev, lambda s0, real: _newton_root(A, A1, tau, s0, real=real))


def _sort_roots(r: np.ndarray) -> np.ndarray:
    r = np.asarray(r, dtype=complex)
    # Real part descending, then the upper member of a pair first; rounding 1e-12
    # keeps exact conjugates together.
    key = np.lexsort((-r.imag, -np.round(r.real, 12)))
    return r[key]


def spectral_abscissa(A, B, K, tau: float) -> float:
    """Largest real part (1/s) of the characteristic roots at delay tau (s).

    Negative means exponentially stable. Computed by :func:`characteristic_roots`
    (collocation plus Newton refinement); shapes as in :func:`delay_analysis`.
    """
    return float(characteristic_roots(A, B, K, tau, n_roots=1)[0].real)


@dataclass(frozen=True)
class LoopStability:
    """Exact stability of the linear loop x' = A x + B K x(t - tau) at one delay.

    Attributes
    ----------
    tau : float
        The delay (s).
    stable : bool
        Exponentially stable at ``tau``: tau lies in one of the stability intervals of
        :func:`delay_analysis` (half-open ``a <= tau < b``); for K = 0, A is Hurwitz.
    delay_margin : float or None
        As :attr:`DelayAnalysis.delay_margin` (s).
    rightmost_root : complex or None
        The rightmost characteristic root (1/s, upper member of a pair) by collocation
        and Newton; ``None`` when not asked for, or when the collocation did not settle
        within its node budget (very long delays: the roots crowd the axis with spacing
        ~ 2 pi / tau).
    """

    tau: float
    stable: bool
    delay_margin: float | None
    rightmost_root: complex | None


def loop_stability(A, B, K, tau: float, *, root: bool = True,
                   max_nodes: int = 96) -> LoopStability:
    """Exact stability of x' = A x + B K x(t - tau) at the delay ``tau`` (s).

    The definition the sweeps record (``stable``, ``delay_margin_s``) and ``simulate``
    reports: from the exact stability intervals of :func:`delay_analysis` (up to
    tau + 0.01 s), not from a finite run. Shapes as in :func:`delay_analysis`; with
    ``root`` also the rightmost characteristic root, by adaptive collocation with at
    most ``max_nodes`` Chebyshev intervals (bounded work: None if it has not settled).
    """
    A, B, K, A1 = _arrays(A, B, K)
    tau = _delay("tau", tau)
    res = None
    if not np.any(K):
        stable = bool(np.max(np.linalg.eigvals(A).real) < 0.0)
        margin = None if stable else 0.0
    else:
        res = delay_analysis(A, B, K, tau_max=tau + 0.01, max_crossings=0)
        stable = any(a <= tau < b for a, b in res.stability_intervals)
        margin = res.delay_margin
    z: complex | None = None
    if root:
        small = None if tau == 0.0 else _small_delay_roots(A, A1, tau, 5, True)
        if tau == 0.0 or not np.any(K):
            ev = np.linalg.eigvals(A + A1)
            z = complex(_sort_roots(ev)[0])
        elif small is not None:
            z = complex(small[0])
        else:
            # N Chebyshev intervals resolve roots with |s| tau up to about N. For long
            # delays the roots crowd the band |Im s| <= w_top (crossings, poles of L) with
            # spacing 2 pi / tau: unless that band is resolved, a "settled" rightmost root
            # may be a low-frequency one with others further right (seen at tau = 1e9).
            w_top = max((*(res.crossing_frequencies if res else ()),
                         *np.abs(np.linalg.eigvals(A).imag)), default=0.0)
            ok = w_top * tau <= max_nodes
            if ok:
                cand, ev, ok = _adaptive_collocation(A, A1, tau, 5, 1, True, int(max_nodes))
            if ok:
                best = _refine(A, A1, tau, cand, ev)
                z = complex(_sort_roots(best)[0])
    return LoopStability(tau=tau, stable=bool(stable), delay_margin=margin,
                         rightmost_root=z)


def augmented_realisation(A, B, Cy, Ac, Bc, Cc, Dc) -> tuple[np.ndarray, np.ndarray,
                                                              np.ndarray]:
    """(Aa, Ba, Ka) of a dynamic output-feedback law in X = [x; xc]: Aa = [[A, 0],
    [Bc Cy, Ac]], Ba = [B; 0], Ka = [Dc Cy, Cc] (:func:`delay_analysis_loop`), so the loop
    with the delay on u is X' = Aa X + Ba Ka X(t - tau). Shapes as there; ValueError for
    inconsistent ones."""
    A = np.asarray(A, dtype=float)
    n = A.shape[0]
    B = np.asarray(B, dtype=float).reshape(-1)
    Cy = np.atleast_2d(np.asarray(Cy, dtype=float))
    p = Cy.shape[0]
    Ac = np.atleast_2d(np.asarray(Ac, dtype=float)) if np.size(Ac) else np.zeros((0, 0))
    nc = Ac.shape[0]
    if Ac.shape != (nc, nc):
        raise ValueError(f"Ac must be square, got shape {Ac.shape}")
    Bc = np.asarray(Bc, dtype=float).reshape(nc, p)
    Cc = np.asarray(Cc, dtype=float).reshape(nc)
    Dc = np.asarray(Dc, dtype=float).reshape(p)
    if Cy.shape[1] != n:
        raise ValueError(f"Cy must have {n} columns, got shape {Cy.shape}")
    Aa = np.zeros((n + nc, n + nc))
    Aa[:n, :n] = A
    Aa[n:, :n] = Bc @ Cy
    Aa[n:, n:] = Ac
    Ba = np.concatenate([B, np.zeros(nc)])
    Ka = np.concatenate([Dc @ Cy, Cc])
    return Aa, Ba, Ka


def delay_analysis_loop(A, B, Cy, Ac, Bc, Cc, Dc, tau_max: float = 1.0) -> DelayAnalysis:
    """Exact delay analysis of a dynamic output-feedback loop with the delay on u.

    Plant x' = A x + B u(t - tau), measurements y = Cy x (Cy (p, n)); controller
    xc' = Ac xc + Bc y, u = Cc xc + Dc y (Ac (nc, nc), Bc (nc, p), Cc (nc,), Dc (p,)).
    The loop transfer L(s) = C(s) G(s), C(s) = Cc (sI - Ac)^-1 Bc + Dc, G(s) =
    Cy (sI - A)^-1 B, equals Ka (sI - Aa)^-1 Ba of the augmented realisation
    X = [x; xc], Aa = [[A, 0], [Bc Cy, Ac]], Ba = [B; 0], Ka = [Dc Cy, Cc], and
    det(sI - Aa - Ba Ka e^{-s tau}) is the closed loop's characteristic function, so
    :func:`delay_analysis` of (Aa, Ba, Ka) is exact (all gain crossings of L, refined).
    Aa must have no eigenvalue on the imaginary axis (plant and controller poles).
    """
    Aa, Ba, Ka = augmented_realisation(A, B, Cy, Ac, Bc, Cc, Dc)
    return delay_analysis(Aa, Ba, Ka, tau_max=tau_max)


# ------------------------------------------------ independent delays, one per channel
def _taus(taus, m: int) -> np.ndarray:
    """The delay vector (m,) (s): a number broadcasts; ValueError otherwise."""
    try:
        t = np.asarray(taus, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"taus must be numbers (s), got {taus!r}") from None
    if t.ndim == 0:
        t = np.full(m, float(t))
    if t.shape != (m,):
        raise ValueError(f"taus must have one delay per input ({m}), got shape {t.shape}")
    if not np.all(np.isfinite(t)) or np.any(t < 0.0):
        raise ValueError(f"taus must be finite and >= 0 (s), got {t.tolist()}")
    return t


def _channels(A, B, K, taus) -> tuple[np.ndarray, list[np.ndarray], np.ndarray]:
    """x' = A0 x + sum_g A_g x(t - tau_g): channels with equal delays summed, zero-delay
    channels folded into A0. Returns (A0, [A_g], tau_g ascending, > 0)."""
    mimo = _mimo_system(A, B, K)
    if mimo is None:
        A, b, k = _system(A, B, K)
        B, K = b[:, None], k[None, :]
    else:
        A, B, K = mimo
    t = _taus(taus, B.shape[1])
    A0 = A.copy()
    groups: dict[float, np.ndarray] = {}
    for i, ti in enumerate(t):
        Ai = np.outer(B[:, i], K[i])
        if ti == 0.0:
            A0 = A0 + Ai
        else:
            groups[float(ti)] = groups.get(float(ti), 0.0) + Ai
    keys = sorted(groups)
    return A0, [groups[k] for k in keys], np.array(keys, dtype=float)


def _bary_row(x: np.ndarray, xi: float) -> np.ndarray:
    """Weights l_j(xi) of the polynomial interpolant through the Chebyshev points x
    (x_j = cos(j pi / N)): barycentric formula of the second kind (Berrut & Trefethen,
    SIAM Rev. 46 (2004) 501-517); a unit vector when xi is a node."""
    N = x.size - 1
    w = (-1.0) ** np.arange(N + 1)
    w[0] *= 0.5
    w[-1] *= 0.5
    d = xi - x
    hit = np.nonzero(np.abs(d) <= 4.0 * _EPS)[0]
    if hit.size:
        row = np.zeros(N + 1)
        row[hit[0]] = 1.0
        return row
    q = w / d
    return q / q.sum()


def _collocation_eigs_multi(A0, A1s, taus: np.ndarray, N: int) -> np.ndarray:
    """Eigenvalues of the collocated generator of x' = A0 x + sum_g A_g x(t - tau_g).

    phi on [-tau_max, 0] at theta_j = tau_max (x_j - 1) / 2; rows 1..N impose
    phi' = (2 / tau_max) D phi, row 0 the splice phi'(0) = A0 phi(0) + sum_g A_g
    phi(-tau_g), each phi(-tau_g) interpolated on the nodes (Breda, Maset & Vermiglio,
    SIAM J. Sci. Comput. 27 (2005) 482-495, several discrete delays).
    """
    n = A0.shape[0]
    tmax = float(taus.max())
    x, D = _cheb(N)
    M = np.zeros((n * (N + 1), n * (N + 1)))
    M[:n, :n] = A0
    for Ag, tg in zip(A1s, taus, strict=True):
        M[:n, :] += np.kron(_bary_row(x, 1.0 - 2.0 * tg / tmax)[None, :], Ag)
    M[n:, :] = np.kron((2.0 / tmax) * D[1:, :], np.eye(n))
    return np.linalg.eigvals(M)


def _newton_root_multi(A0, A1s, taus, s0: complex, real: bool) -> complex | None:
    """Newton on det(M(s)), M(s) = sI - A0 - sum_g A_g e^{-s tau_g}, with
    f'/f = tr(M^-1 M'), M' = I + sum_g tau_g A_g e^{-s tau_g}; None if it fails."""
    eye = np.eye(A0.shape[0])

    def pencil(s):
        M = s * eye - A0
        dM = eye.astype(complex)
        for Ag, tg in zip(A1s, taus, strict=True):
            e = np.exp(-s * tg)
            M = M - Ag * e
            dM = dM + tg * Ag * e
        return M, dM

    return _newton_det(pencil, s0, real)


def _refine_multi(A0, A1s, taus, cand: np.ndarray, ev: np.ndarray) -> np.ndarray:
    """:func:`_refine` for several delays (same basin rule)."""
    return _refine_basin(cand, ev,
                         lambda s0, real: _newton_root_multi(A0, A1s, taus, s0, real=real))


def _roots_multi(A0, A1s, taus, n_roots: int, n_nodes: int | None, refine: bool,
                 max_nodes: int = 192) -> tuple[np.ndarray, bool]:
    """Rightmost roots (real, upper members of pairs and their conjugates, sorted) of the
    multi-delay equation, and whether the collocation settled."""
    if taus.size == 0:
        return _sort_roots(np.linalg.eigvals(A0)), True
    m = n_roots + 4
    A1 = sum(A1s)
    ev0 = np.linalg.eigvals(A0 + A1)
    scale = max(float(np.max(np.abs(ev0))), float(np.linalg.norm(A1, 2)), _EPS)
    if float(taus.max()) * scale < SMALL_DELAY:
        cand = _rightmost(ev0, m)
        if refine:
            cand = _refine_multi(A0, A1s, taus, cand, ev0)
        return _sort_roots(np.concatenate([cand, np.conj(cand[cand.imag > 0])])), True
    tmax = float(taus.max())
    if n_nodes is not None:
        ev = _collocation_eigs_multi(A0, A1s, taus, int(n_nodes))
        cand, done = _rightmost(ev, m), True
    else:
        norm_a = float(np.linalg.norm(A0, 1) + np.linalg.norm(A1, 1))
        cand, ev, done = _settle_collocation(
            lambda N: _collocation_eigs_multi(A0, A1s, taus, N), tmax, norm_a, m, n_roots,
            refine, max_nodes)
    if refine:
        cand = _refine_multi(A0, A1s, taus, cand, ev)
    return _sort_roots(np.concatenate([cand, np.conj(cand[cand.imag > 0])])), done


def characteristic_roots_delays(A, B, K, taus, n_roots: int = 6,
                                n_nodes: int | None = None,
                                refine: bool = True) -> np.ndarray:
    """Rightmost roots (1/s) with one delay per input channel, by real part descending.

    The loop u_i(t) = K_i x(t - tau_i) gives x' = A x + sum_i B_i K_i x(t - tau_i)
    (B_i the i-th column of B, K_i the i-th row of K) and the characteristic equation
    det(sI - A - sum_i B_i K_i e^{-s tau_i}) = 0. Chebyshev collocation of its generator
    on [-max tau_i, 0] (the delayed states interpolated on the nodes), optionally
    polished by Newton with f'/f = tr(M^-1 M'), M' = I + sum_i tau_i B_i K_i
    e^{-s tau_i}.

    Parameters
    ----------
    A, B, K : arrays (n, n), (n, m), (m, n)
        State matrix (1/s), input matrix, gain (m = 1 also as (n,), (n,)).
    taus : float or array (m,)
        Delay of each channel (s), >= 0; a number is a common delay.
    n_roots, n_nodes, refine
        As in :func:`characteristic_roots` (adaptive up to N = 192 when ``n_nodes`` is
        None).

    Returns
    -------
    ndarray, complex, shape (min(n_roots, available),)
    """
    if isinstance(n_roots, bool) or int(n_roots) != n_roots or n_roots < 1:
        raise ValueError(f"n_roots must be an integer >= 1, got {n_roots!r}")
    if n_nodes is not None and (
        isinstance(n_nodes, bool) or int(n_nodes) != n_nodes or n_nodes < 2
    ):
        raise ValueError(f"n_nodes must be an integer >= 2 or None, got {n_nodes!r}")
    A0, A1s, tg = _channels(A, B, K, taus)
    roots, _ = _roots_multi(A0, A1s, tg, int(n_roots), n_nodes, refine)
    return roots[: int(n_roots)]


def spectral_abscissa_delays(A, B, K, taus) -> float:
    """Largest real part (1/s) of the roots with one delay per channel (s); negative
    means exponentially stable. Shapes as in :func:`characteristic_roots_delays`."""
    return float(characteristic_roots_delays(A, B, K, taus, n_roots=1)[0].real)


@dataclass(frozen=True)
class DelayVectorStability:
    """Stability of x' = A x + sum_i B_i K_i x(t - tau_i) at one delay vector.

    Attributes
    ----------
    taus : tuple of float
        The delays (s), one per input channel.
    stable : bool or None
        The rightmost root has Re < 0; ``None`` when the collocation did not settle
        within its node budget (then ``rightmost_root`` is the unsettled estimate).
    spectral_abscissa : float
        Real part (1/s) of the rightmost root.
    rightmost_root : complex
        The rightmost characteristic root (1/s, upper member of a pair).
    settled : bool
        The collocation converged (the rightmost roots moved by < 1e-7 relative).
    """

    taus: tuple[float, ...]
    stable: bool | None
    spectral_abscissa: float
    rightmost_root: complex
    settled: bool


def loop_stability_delays(A, B, K, taus, *, max_nodes: int = 192) -> DelayVectorStability:
    """Stability with one delay per channel, u_i(t) = K_i x(t - tau_i), from the rightmost
    characteristic root by collocation (:func:`characteristic_roots_delays`) with at most
    ``max_nodes`` Chebyshev intervals. No closed form over a delay vector exists in
    general, so this is a root computation, not the interval walk of
    :func:`loop_stability` (which it matches for equal delays)."""
    if isinstance(max_nodes, bool) or int(max_nodes) != max_nodes or max_nodes < 12:
        raise ValueError(f"max_nodes must be an integer >= 12, got {max_nodes!r}")
    A0, A1s, tg = _channels(A, B, K, taus)
    roots, done = _roots_multi(A0, A1s, tg, 1, None, True, int(max_nodes))
    z = complex(roots[0])
    m = _channel_count(B, K)
    t = tuple(float(v) for v in _taus(taus, m))
    return DelayVectorStability(taus=t, stable=bool(z.real < 0.0) if done else None,
                                spectral_abscissa=float(z.real), rightmost_root=z,
                                settled=bool(done))


def _channel_count(B, K) -> int:
    B = np.asarray(B, dtype=float)
    return 1 if B.ndim == 1 else int(B.shape[1])


@dataclass(frozen=True)
class StabilityMap:
    """Rightmost-root map of a loop over two channels' delays (the others fixed).

    Attributes
    ----------
    tau1, tau2 : ndarray (n1,), (n2,)
        Delays (s) of ``channels[0]`` and ``channels[1]``.
    abscissa : ndarray (n2, n1)
        Spectral abscissa (1/s) at (tau1[j], tau2[i]) in row i, column j; < 0 is stable.
    channels : tuple of int
        The two input channels whose delays vary.
    taus : tuple of float
        The delay vector (s) of all m channels, the two varied entries as given (unused).
    common_margin : float or None
        For m = 2: the exact common-delay margin (s) of :func:`delay_analysis` (the point
        (tau_m, tau_m) on the line tau1 = tau2); None for m > 2 or no margin.
    curves : ndarray (p, 3)
        For m = 2: points (tau1, tau2, omega) where a root pair is at +-j omega, inside
        the map's box, rows of NaN between the pieces (for plotting); empty for m > 2.
        Exact on each point (closed form in z1 = e^{-j omega tau1}), sampled in omega.
    """

    tau1: np.ndarray
    tau2: np.ndarray
    abscissa: np.ndarray
    channels: tuple[int, int]
    taus: tuple[float, ...]
    common_margin: float | None
    curves: np.ndarray


def _gain_hamiltonian_top(A, B, K) -> float | None:
    """The largest w (rad/s) with sigma_max(L(j w)) = 1: the imaginary eigenvalues of
    [[A, B B^T], [-K^T K, -A^T]] (unit-level Hamiltonian of the bounded-real lemma); a
    pair of roots on the axis needs sigma_max(L) >= 1. None if there is no such w."""
    H = np.block([[A, B @ B.T], [-K.T @ K, -A.T]])
    ev = np.linalg.eigvals(H)
    scale = np.linalg.norm(H, 1)
    on = [abs(z.imag) for z in ev if abs(z.real) <= 1e-6 * (abs(z) + scale)]
    return max(on) if on else None


def _loop_batch(A, B, K, ws: np.ndarray) -> np.ndarray:
    """L(j w) = K (j w I - A)^-1 B at every w of ``ws`` (p,) rad/s: (p, m, m), by one
    stacked solve (each frequency its own LU, as accurate as :func:`_loop_matrix`)."""
    ws = np.asarray(ws, dtype=float).reshape(-1)
    M = 1j * ws[:, None, None] * np.eye(A.shape[0]) - A
    X = np.linalg.solve(M, np.broadcast_to(B.astype(complex), (ws.size, *B.shape)))
    return K @ X


def _curve_terms(L: np.ndarray) -> tuple[np.ndarray, ...]:
    """For L (p, 2, 2): a = L11, b = L22, c = det L, q = a - c conj(b) and
    R = (1 + |a|^2 - |b|^2 - |c|^2) / 2 (each (p,)); unit-modulus z1, z2 with
    det(I - L Z) = 0 exist iff |R| <= |q| (2 Re(z1 q) = 2 R)."""
    a, b = L[:, 0, 0], L[:, 1, 1]
    c = a * b - L[:, 0, 1] * L[:, 1, 0]
    q = a - c * np.conj(b)
    R = 0.5 * (1.0 + np.abs(a) ** 2 - np.abs(b) ** 2 - np.abs(c) ** 2)
    return a, b, c, q, R


def _band_gap(A, B, K, ws) -> np.ndarray:
    """g(w) = |q(w)| - |R(w)| (:func:`_curve_terms`) at ``ws`` (p,): >= 0 exactly where a
    crossing (tau1, tau2) with frequency w exists (the crossing bands)."""
    _, _, _, q, R = _curve_terms(_loop_batch(A, B, K, ws))
    return np.abs(q) - np.abs(R)


def _ss_mul(G, H) -> tuple:
    """State space of the scalar product G(s) H(s) (series connection); G, H are
    (A (k, k), B (k, 1), C (1, k), D scalar)."""
    A1, B1, C1, D1 = G
    A2, B2, C2, D2 = H
    k1, k2 = A1.shape[0], A2.shape[0]
    A = np.block([[A1, B1 @ C2], [np.zeros((k2, k1)), A2]])
    return A, np.vstack([B1 * D2, B2]), np.hstack([C1, D1 * C2]), D1 * D2


def _ss_add(G, H, g: float = 1.0, h: float = 1.0) -> tuple:
    """State space of g G(s) + h H(s) (parallel connection)."""
    A1, B1, C1, D1 = G
    A2, B2, C2, D2 = H
    return (sla.block_diag(A1, A2), np.vstack([B1, B2]), np.hstack([g * C1, h * C2]),
            g * D1 + h * D2)


def _ss_para(G) -> tuple:
    """State space of G(-s) (real coefficients: G(-j w) = conj G(j w) on the axis)."""
    A, B, C, D = G
    return -A, B, -C, D


def _edge_frequencies(A, B, K) -> list[float]:
    """Candidate band edges (rad/s), without a frequency grid: the imaginary-axis zeros of
    the para-Hermitian rational function f(s) = q(s) q(-s) - R(s)^2, with (real systems)
    q(s) = a(s) - c(s) b(-s), R(s) = (1 + a a~ - b b~ - c c~) / 2, x~(s) = x(-s), a = L11,
    b = L22, c = det L = L11 L22 - L12 L21; on the axis f = |q|^2 - R^2, zero exactly at
    the band edges |R| = |q|. f is realised in state space (series and parallel
    connections, 36 n states, not minimal) with f(infinity) = -1/4, so its zeros are the
    eigenvalues of A_f + 4 B_f C_f. Those near the axis (|Re| <= 1e-4 |s| + 1e-9 ||Z||,
    generous: rounding and the realisation's uncontrollable copies of eig(+-A) perturb
    them) are returned; each is
    only a candidate, the sign of g = |q| - |R| decides (:func:`_band_edges`)."""
    nb, nk = np.linalg.norm(B), np.linalg.norm(K)
    if nb == 0.0 or nk == 0.0:
        return []
    sc = math.sqrt(nk / nb)  # L is unchanged by B -> sc B, K -> K / sc: balance them

    def ch(i: int, j: int) -> tuple:
        return A, sc * B[:, j:j + 1], K[i:i + 1] / sc, 0.0

    a, b = ch(0, 0), ch(1, 1)
    c = _ss_add(_ss_mul(a, b), _ss_mul(ch(0, 1), ch(1, 0)), 1.0, -1.0)
    q = _ss_add(a, _ss_mul(c, _ss_para(b)), 1.0, -1.0)
    one = (np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), 1.0)
    sq = [_ss_mul(x, _ss_para(x)) for x in (a, b, c)]
    R = _ss_add(_ss_add(one, sq[0], 0.5, 0.5), _ss_add(sq[1], sq[2], 1.0, 1.0), 1.0, -0.5)
    Af, Bf, Cf, Df = _ss_add(_ss_mul(q, _ss_para(q)), _ss_mul(R, R), 1.0, -1.0)
    # zeros of Df + Cf (sI - Af)^-1 Bf: eig(Af - Bf Cf / Df), Df = 0 - 1/4
    Z = Af - (Bf @ Cf) / Df
    ev = np.linalg.eigvals(Z)
    # the absolute term: a low-frequency edge is perturbed relative to ||Z||, not to |s|
    tol = 1e-9 * np.linalg.norm(Z, 1)
    return [float(z.imag) for z in ev if z.imag > 0.0 and abs(z.real) <= 1e-4 * abs(z) + tol]


def _band_seeds(A, B, K, n_phase: int = 48) -> list[float]:
    """Frequencies (rad/s) that lie inside crossing bands, found without a frequency grid.

    Channel 2 closed with a unit complex gain z2 = e^{j phi}: det(I - L Z) =
    (1 - z2 L22)(1 - z1 a_phi) with a_phi = K1 (sI - A - z2 B2 K2)^-1 B1, so a unit z1
    exists at w iff |a_phi(j w)| = 1: the imaginary eigenvalues j w of the (complex)
    Hamiltonian [[A_phi, B1 B1^H], [-K1^H K1, -A_phi^H]]. Every w so found, for
    ``n_phase`` phases phi and both channel orders, is inside a band (phi = 0: the
    loop-at-a-time crossovers); so are the common-delay crossing frequencies (z1 = z2,
    the 2nm Kronecker eigenproblem of :func:`delay_analysis`). They back up the band
    edges of :func:`_edge_frequencies` (a band whose phases phi span less than
    2 pi / n_phase and which holds no common-delay crossing can be missed by them).
    """
    seeds: list[float] = []
    for (i, j) in ((0, 1), (1, 0)):
        bi, bj = B[:, i:i + 1].astype(complex), B[:, j:j + 1]
        ki, kj = K[i:i + 1].astype(complex), K[j:j + 1]
        for phi in _TWO_PI * np.arange(n_phase) / n_phase:
            Ap = A + np.exp(1j * phi) * (bj @ kj)
            H = np.block([[Ap, bi @ bi.conj().T], [-ki.conj().T @ ki, -Ap.conj().T]])
            ev = np.linalg.eigvals(H)
            scale = np.linalg.norm(H, 1)
            seeds.extend(float(z.imag) for z in ev
                         if abs(z.real) <= 1e-6 * (abs(z) + scale) and z.imag > 0.0)
    try:
        seeds.extend(_mimo_streams(A, B, K)[1])
    except ValueError:
        pass  # a defective branch: the other seeds and the scan remain
    return seeds


def _band_edges(A, B, K, lo: float, hi: float, n_scan: int,
                seeds: list[float]) -> list[tuple[float, float, bool, bool]]:
    """The crossing bands [a, b] within [lo, hi] (rad/s): maximal intervals with
    g(w) >= 0 (:func:`_band_gap`), each with flags (a is an edge, b is an edge) - False
    where the band runs into ``lo`` or ``hi``. g is sampled on ``n_scan`` log-spaced
    points plus, around every seed, a geometric ladder w (1 +- 1e-9 2^k) (so a band
    holding a seed is bracketed however narrow it is); each sign change is bisected to
    rounding."""
    ladder = 1e-9 * 2.0 ** np.arange(0, 34)
    s = np.array([w for w in seeds if lo < w < hi])
    pts = [np.geomspace(lo, hi, int(n_scan))]
    if s.size:
        pts += [s, (s[:, None] * (1.0 + ladder)).ravel(), (s[:, None] * (1.0 - ladder)).ravel()]
    ws = np.unique(np.clip(np.concatenate(pts), lo, hi))
    g = _band_gap(A, B, K, ws)
    inside = g >= 0.0

    def edge(w0: float, w1: float) -> float:
        # g(w0) >= 0 > g(w1) or the reverse: bisect to the last w with g >= 0
        g0 = _band_gap(A, B, K, [w0])[0] >= 0.0
        for _ in range(200):
            wm = 0.5 * (w0 + w1)
            if not (min(w0, w1) < wm < max(w0, w1)):
                break
            if (_band_gap(A, B, K, [wm])[0] >= 0.0) == g0:
                w0 = wm
            else:
                w1 = wm
        return w0  # on the band's side

    bands = []
    k = 0
    while k < ws.size:
        if not inside[k]:
            k += 1
            continue
        j = k
        while j + 1 < ws.size and inside[j + 1]:
            j += 1
        a = edge(ws[k], ws[k - 1]) if k > 0 else ws[0]
        b = edge(ws[j], ws[j + 1]) if j + 1 < ws.size else ws[-1]
        bands.append((float(a), float(b), k > 0, j + 1 < ws.size))
        k = j + 1
    return bands


def _band_loop(A, B, K, band: tuple[float, float, bool, bool], n: int) -> list[np.ndarray]:
    """The crossings (theta1, theta2, w) of one band, theta_i = -arg z_i unwrapped along
    the path: frequencies w = a (b / a)^((1 - cos t) / 2), t uniform in [0, pi] (log
    spacing, clustered at the edges, where the spread acos(R / |q|) grows like
    sqrt(w - a)); the branch z1 = e^{j(-arg q + spread)} from a to b, then
    z1 = e^{j(-arg q - spread)} from b back to a. At an edge |R| = |q| and the two
    branches coincide (spread 0 or pi), so the path is one closed loop; where the band
    runs into the scan's end (no edge) the two branches are returned as two paths."""
    a, b, ea, eb = band
    t = np.linspace(0.0, math.pi, max(int(n), 2))
    ws = a * (b / a) ** ((1.0 - np.cos(t)) / 2.0)
    ws[0], ws[-1] = a, b
    av, bv, cv, q, R = _curve_terms(_loop_batch(A, B, K, ws))
    aq = np.abs(q)
    with np.errstate(divide="ignore", invalid="ignore"):
        ok = (aq > 0.0) & np.isfinite(aq)
        cosv = np.clip(np.where(ok, R / np.where(ok, aq, 1.0), 0.0), -1.0, 1.0)
    spread = np.arccos(cosv)
    base = -np.angle(q)
    paths = []
    for sgn in (1.0, -1.0):
        z1 = np.exp(1j * (base + sgn * spread))
        den = bv - z1 * cv
        with np.errstate(divide="ignore", invalid="ignore"):
            z2 = (1.0 - z1 * av) / den
        good = ok & (den != 0.0) & np.isfinite(z2)
        paths.append((ws, -np.angle(z1), -np.angle(z2), good))
    (w0, p1, p2, g0), (_, r1, r2, g1) = paths
    if ea and eb:
        segs = [(np.concatenate([w0, w0[::-1]]), np.concatenate([p1, r1[::-1]]),
                 np.concatenate([p2, r2[::-1]]), np.concatenate([g0, g1[::-1]]))]
    else:
        segs = paths
    out = []
    for w, t1, t2, good in segs:
        # split at invalid points, unwrap each run
        idx = np.nonzero(good)[0]
        if idx.size == 0:
            continue
        cuts = np.nonzero(np.diff(idx) > 1)[0]
        for run in np.split(idx, cuts + 1):
            out.append(np.column_stack([np.unwrap(t1[run]), np.unwrap(t2[run]), w[run]]))
    return out


def crossing_curves_2(A, B, K, tau1_max: float, tau2_max: float,
                      n_omega: int = 4000) -> np.ndarray:
    """Delay pairs (tau1, tau2) (s) at which m = 2 channels put a root pair at +-j omega.

    With Z = diag(z1, z2), z_i = e^{-j omega tau_i}, det(sI - A - B Z K) = det(sI - A)
    det(I - L Z) and det(I - L Z) = 1 - z1 L11 - z2 L22 + z1 z2 det L. For each omega,
    z2 = (1 - z1 L11) / (L22 - z1 det L) is a Moebius map of z1, and |z1| = |z2| = 1 gives
    2 Re(z1 q) = 2 R = 1 + |L11|^2 - |L22|^2 - |det L|^2 with q = L11 - det L conj(L22): two
    z1 (one at a band edge) in closed form when |R| <= |q| (Gu, Niculescu & Chen,
    J. Math. Anal. Appl. 311 (2005) 231-253). Then tau_i = (-arg z_i + 2 pi k_i) / omega.

    The frequencies with |R| <= |q| form bands, possibly very narrow (0.025 rad/s wide at
    60 rad/s for a lightly damped loop). Their edges |R| = |q| are computed without a
    frequency grid: they are the imaginary-axis zeros of the para-Hermitian rational
    function q(s) q(-s) - R(s)^2, the eigenvalues of a state-space realisation of it
    (36 n states, :func:`_edge_frequencies`; as the bounded-real Hamiltonian gives
    |L| = 1). These candidates, seeds known to lie inside bands (:func:`_band_seeds`:
    the crossovers of channel 1 with channel 2 closed through a unit gain e^{j phi},
    phi on a grid, and the reverse; the common-delay crossing frequencies) and a log scan
    of ``n_omega`` frequencies from 1e-4 top to top (top: the largest omega with
    sigma_max(L(j omega)) = 1, above which there is no crossing) are where the sign of
    g = |q| - |R| is sampled (each seed and candidate with a geometric ladder
    omega (1 +- 1e-9 2^k) around it, so a band is bracketed however narrow); every sign
    change is bisected to rounding, and g decides (a spurious candidate only adds samples).
    Each band is then sampled on ``max(16, n_omega // 16)`` frequencies clustered at its
    edges (where the spread acos(R / |q|) grows like the square root of the distance), both
    branches of z1, joined at the edges (where they coincide) into one closed path.
    Limits: a band edge that the eigenvalues place farther than 1e-4 |s| from the axis
    (a badly conditioned realisation) and that no seed or scan point brackets is missed;
    bands below 1e-4 top are ignored (det(I - L(0)) != 0 keeps one of the arguments away
    from 0 there, so their delays are far beyond a practical box).

    Parameters
    ----------
    A, B, K : arrays (n, n), (n, 2), (2, n)
        The loop (A without imaginary-axis eigenvalues).
    tau1_max, tau2_max : float
        The box [0, tau1_max] x [0, tau2_max] (s, > 0).
    n_omega : int
        Frequencies of the coarse band scan (log-spaced), and 16 times the frequencies
        per band (at least 16; each gives two points, one per branch, so n_omega / 8
        points per band and copy k1, k2).

    Returns
    -------
    ndarray (p, 3)
        Rows (tau1, tau2, omega) inside [0, tau1_max] x [0, tau2_max], with a row of NaN
        between pieces (each continuous along a band's path, fixed k1, k2).
    """
    mimo = _mimo_system(A, B, K)
    if mimo is None or mimo[1].shape[1] != 2:
        raise ValueError("crossing_curves_2 needs exactly m = 2 input channels")
    A, B, K = mimo
    t1m = _delay("tau1_max", tau1_max, positive=True)
    t2m = _delay("tau2_max", tau2_max, positive=True)
    top = _gain_hamiltonian_top(A, B, K)
    if top is None or top <= 0.0:
        return np.zeros((0, 3))
    n = max(int(n_omega), 16)
    seeds = _edge_frequencies(A, B, K) + _band_seeds(A, B, K)
    bands = _band_edges(A, B, K, top * 1e-4, top * (1.0 + 1e-9), n, seeds)
    nan = np.full((1, 3), math.nan)
    rows: list[np.ndarray] = []
    for band in bands:
        if not band[1] > band[0]:
            continue
        for th in _band_loop(A, B, K, band, max(16, n // 16)):
            t1, t2, w = th[:, 0], th[:, 1], th[:, 2]
            # tau_i = (theta_i + 2 pi k_i) / w, every k_i that reaches the box
            k1s = range(int(math.ceil(np.min(-t1 / _TWO_PI))),
                        int(math.floor(np.max((t1m * w - t1) / _TWO_PI))) + 1)
            k2s = range(int(math.ceil(np.min(-t2 / _TWO_PI))),
                        int(math.floor(np.max((t2m * w - t2) / _TWO_PI))) + 1)
            for k1 in k1s:
                x1 = (t1 + _TWO_PI * k1) / w
                in1 = (x1 >= 0.0) & (x1 <= t1m)
                if not in1.any():
                    continue
                for k2 in k2s:
                    x2 = (t2 + _TWO_PI * k2) / w
                    inb = in1 & (x2 >= 0.0) & (x2 <= t2m)
                    idx = np.nonzero(inb)[0]
                    if idx.size == 0:
                        continue
                    cuts = np.nonzero(np.diff(idx) > 1)[0]
                    for run in np.split(idx, cuts + 1):
                        if rows:
                            rows.append(nan)
                        rows.append(np.column_stack([x1[run], x2[run], w[run]]))
    if not rows:
        return np.zeros((0, 3))
    return np.concatenate(rows, axis=0)


def stability_map(A, B, K, tau1, tau2, *, channels: tuple[int, int] = (0, 1),
                  taus=None, n_nodes: int | None = None,
                  curves: bool = True) -> StabilityMap:
    """Spectral abscissa over a grid of two channels' delays (s), for a stability figure.

    Each grid point is a collocation of the multi-delay equation
    (:func:`characteristic_roots_delays`, Newton-refined); the stable region is
    ``abscissa < 0``. For m = 2 also the exact common-delay margin (the line
    tau1 = tau2) and the crossing curves (:func:`crossing_curves_2`), where the sign of
    the abscissa changes.

    Parameters
    ----------
    A, B, K : arrays (n, n), (n, m), (m, n)
        The loop, m >= 2.
    tau1, tau2 : arrays (n1,), (n2,)
        Delays (s, >= 0) of ``channels[0]`` and ``channels[1]``.
    channels : (int, int)
        The two varied channels (distinct, 0-based).
    taus : array (m,) or None
        Delays (s) of the other channels (zeros if None).
    n_nodes : int or None
        Fixed collocation size per point (faster), or adaptive (None).
    curves : bool
        Compute the exact crossing curves (m = 2).
    """
    mimo = _mimo_system(A, B, K)
    if mimo is None:
        raise ValueError("stability_map needs m >= 2 input channels (B (n, m), K (m, n))")
    A, B, K = mimo
    m = B.shape[1]
    i, j = (int(c) for c in channels)
    if not (0 <= i < m and 0 <= j < m and i != j):
        raise ValueError(f"channels must be two distinct indices in 0..{m - 1}, "
                         f"got {channels!r}")
    t1 = np.atleast_1d(np.asarray(tau1, dtype=float))
    t2 = np.atleast_1d(np.asarray(tau2, dtype=float))
    for name, t in (("tau1", t1), ("tau2", t2)):
        if t.ndim != 1 or t.size == 0 or not np.all(np.isfinite(t)) or np.any(t < 0):
            raise ValueError(f"{name} must be a non-empty 1-D array of delays >= 0 (s)")
    base = _taus(np.zeros(m) if taus is None else taus, m).copy()
    ab = np.empty((t2.size, t1.size))
    for r, b2 in enumerate(t2):
        for c, b1 in enumerate(t1):
            v = base.copy()
            v[i], v[j] = b1, b2
            A0, A1s, tg = _channels(A, B, K, v)
            roots, _ = _roots_multi(A0, A1s, tg, 1, n_nodes, True)
            ab[r, c] = roots[0].real
    common = None
    pts = np.zeros((0, 3))
    if m == 2:
        try:
            common = delay_analysis(A, B, K, tau_max=1.0).delay_margin
        except ValueError:
            common = None
        if curves and float(t1.max()) > 0 and float(t2.max()) > 0:
            Bc, Kc = (B, K) if (i, j) == (0, 1) else (B[:, ::-1], K[::-1])
            pts = crossing_curves_2(A, Bc, Kc, float(t1.max()), float(t2.max()))
    return StabilityMap(tau1=t1, tau2=t2, abscissa=ab, channels=(i, j),
                        taus=tuple(float(x) for x in base), common_margin=common,
                        curves=pts)


@dataclass(frozen=True)
class LoopAtATimeMargins:
    """Loop-at-a-time delay margins beside the true simultaneous (common-delay) one.

    Attributes
    ----------
    channel_margins : tuple of (float or None)
        Margin (s) of channel i delayed alone, the other channels closed delay-free
        (what MATLAB's ``allmargin`` reports for a MIMO loop); None: no crossing.
    channel_crossovers : tuple of (float or None)
        Their crossover frequencies (rad/s).
    simultaneous_margin : float or None
        The margin (s) with the same delay on every channel (:func:`delay_analysis`).
    simultaneous_crossover : float or None
        Its crossover (rad/s).
    difference : float or None
        min_i channel_margins[i] - simultaneous_margin (s): > 0 means the loop-at-a-time
        figure overstates the tolerable common delay. None when a margin is infinite.
        There is no general ordering between the two.
    """

    channel_margins: tuple[float | None, ...]
    channel_crossovers: tuple[float | None, ...]
    simultaneous_margin: float | None
    simultaneous_crossover: float | None
    difference: float | None


def loop_at_a_time_margins(A, B, K) -> LoopAtATimeMargins:
    """Each channel's delay margin with the others delay-free, and the common one.

    Channel i alone: x' = (A + sum_{j != i} B_j K_j) x + B_i K_i x(t - tau), the SISO
    :func:`delay_analysis` of that reduced loop; the simultaneous margin is the m-input
    :func:`delay_analysis`. Shapes (n, n), (n, m), (m, n) (m = 1: both are the same).
    ValueError when a reduced loop's state matrix has an imaginary-axis eigenvalue.
    """
    mimo = _mimo_system(A, B, K)
    if mimo is None:
        A, b, k = _system(A, B, K)
        B, K = b[:, None], k[None, :]
    else:
        A, B, K = mimo
    m = B.shape[1]
    sim = delay_analysis(A, B if m > 1 else B[:, 0], K if m > 1 else K[0], tau_max=1.0)
    ms: list[float | None] = []
    ws: list[float | None] = []
    for i in range(m):
        others = [j for j in range(m) if j != i]
        Ai = A + B[:, others] @ K[others] if others else A
        try:
            r = delay_analysis(Ai, B[:, i], K[i], tau_max=1.0)
        except ValueError as exc:
            raise ValueError(f"channel {i}: {exc}") from None
        ms.append(r.delay_margin)
        ws.append(r.crossover)
    finite = [v for v in ms if v is not None]
    diff = None
    if sim.delay_margin is not None and len(finite) == m:
        diff = float(min(finite) - sim.delay_margin)
    return LoopAtATimeMargins(channel_margins=tuple(ms), channel_crossovers=tuple(ws),
                              simultaneous_margin=sim.delay_margin,
                              simultaneous_crossover=sim.crossover, difference=diff)
