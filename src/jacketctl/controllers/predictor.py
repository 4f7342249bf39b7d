"""Predictor feedback for a known actuator delay (Artstein reduction / finite spectrum assignment).

One actuator only: B (n,), K (n,) (several actuators are refused with a one-line
ValueError; a several-channel predictor would need one horizon per channel delay).

Plant, eq. (3): x' = A x + B u(t - tau) + D f(x, t), u(s) = 0 for s < 0. With the
controller's *assumed* delay h (s), the model predicts the state h seconds ahead,

    p(t) = e^{A h} x(t) + int_{t-h}^{t} e^{A (t - s)} B u(s) ds,     u(t) = K p(t)      (P1)

(Manitius & Olbrot, IEEE TAC 24 (1979) 541-553, "finite spectrum assignment"; Artstein,
IEEE TAC 27 (1982) 869-879; Krstic, *Delay Compensation for Nonlinear, Adaptive, and PDE
Systems*, 2009). Without the force and with h = tau, p(t) = x(t + tau) exactly, so for
t >= tau the loop is the delay-free x' = (A + B K) x started from x(tau) = e^{A tau} x0
(the prediction at t = 0): its spectrum is that of A + B K whatever the delay, which removes
the delay limit of the nominal loop u = K x(t - tau) (0.045 s for the source's SFC gain).
The wave force is not predicted (it is unknown to the controller).

Characteristic function with a delay mismatch (derived here; zero initial data, Laplace).
U (1 - int_0^h K e^{A th} B e^{-s th} d th) = K e^{A h} X, X = (sI - A)^{-1} B e^{-s tau} U,
and int_0^h e^{(A - sI) th} d th = (sI - A)^{-1} (I - e^{A h} e^{-s h}), so with
L0(s) = K (sI - A)^{-1} B and L1(s) = K (sI - A)^{-1} e^{A h} B,

    Delta(s; tau) = det(sI - A) [1 - L0(s) + e^{-s h} L1(s) - e^{-s tau} L1(s)]          (P2)

(an entire function: the poles of the bracket are cancelled by det(sI - A)). At tau = h it is
det(sI - A - B K) (finite spectrum). A root crosses the imaginary axis at s = j w exactly
when F(w) = 1 - L0 + e^{-j w h} L1 satisfies |F| = |L1| and e^{-j w tau} = F / L1, i.e.
tau = (-arg(F / L1) mod 2 pi + 2 pi k) / w; s = 0 never moves (Delta(0) does not depend on
tau), and |F| -> 1, |L1| -> 0 as w -> inf, so the crossing frequencies are bounded.
:func:`mismatch_analysis` finds every |F| = |L1| frequency (dense grid + Brent), lists the
crossing delays and returns the stability interval (tau_lo, tau_hi) that contains h.

Implementation of the integral (the safety issue). Replacing the distributed delay in (P1)
by a quadrature with *point delays* on a grid coarser than the loop's dynamics, u(t) = K
e^{Ah} x + sum_j w_j K e^{A th_j} B u(t - th_j), makes the controller contain the difference
equation u(t) = sum_j w_j K e^{A th_j} B u(t - th_j), whose roots can lie in Re s > 0 when
sum_j |w_j K e^{A th_j} B| > 1 (here int_0^h |K e^{A th} B| d th = 1.6, 3.5, 7.3 for h =
0.05, 0.1, 0.2 s): the implemented loop is then unstable although (P1) is stable, and refining
the grid does not cure it reliably (Van Assche, Dambrine, Lafay & Richard, 1999; Engelborghs,
Dambrine & Roose, IEEE TAC 46 (2001) 336-339; Mondie & Michiels, IEEE TAC 48 (2003)
2207-2212, who add a low-pass filter). This module's default ("gregory") is the *exact
discretisation on the integration mesh*: the controller runs at the simulation step dt = h /
N, the integral is evaluated at every mesh point over the stored u history with the 4th-order
Gregory rule (trapezoid with end corrections, weights 3/8, 7/6, 23/24, 1, ..., consistent with
RK4's order; Newton-Cotes for windows of fewer than 5 steps at start-up, when the window is
cut at s = 0), and the implicit own-term u_k is solved for exactly. The quadrature nodes are
the loop's own samples, so the difference operator is a discrete-time recursion whose
frequency response approximates the distributed kernel's uniformly up to the Nyquist rate
pi / dt (no unmatched high-frequency point delays): the implemented loop converges to (P1)
as dt -> 0, and its stability is *checked*, not assumed, by :func:`discrete_spectral_abscissa`
(eigenvalues of the exact one-step map of the implemented RK4 + quadrature loop). The naive
rule (``quadrature="rectangle"``: right-end rectangle rule on ``rect_nodes`` coarse nodes,
point delays h j / rect_nodes) is kept to demonstrate the failure
(tests/controllers/test_predictor.py). No filter is used, so the finite-spectrum property
holds up to the discretisation error.
Accuracy (measured, tests/controllers/test_predictor.py): 4th order with h = tau; with a
mismatch and u(0+) = K e^{Ah} x0 != 0 the u history has kinks off the mesh (t = tau) that
the quadrature
and the Lagrange interpolation cross, and the measured order drops to 1.2-3 (relative error
< 2e-3 at the default step); with x0 = 0 (the wave runs) u starts continuously.
The alternative ODE realisation w' = A w + B u(t) - e^{A h} B u(t - h) of the integral was
not chosen: it is exact but carries the modes of A (unstable for an unstable A).
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg as sla

from ..simulation.delay_profiles import DelayProfile
from .base import ActuatorLimits, ControlMetrics, require_one_actuator, state_labels

__all__ = [
    "PredictorController",
    "PredictorRun",
    "MismatchAnalysis",
    "simulate_predictor",
    "simulate_predictor_batch",
    "measure_predictor",
    "mismatch_analysis",
    "predictor_characteristic",
    "discrete_loop_matrix",
    "discrete_spectral_abscissa",
]

_QUADRATURES = ("gregory", "rectangle")

REFERENCE = ("predictor feedback / finite spectrum assignment (Manitius & Olbrot 1979; Artstein "
             "1982); integral on the simulation mesh with the Gregory rule (safe "
             "implementation, cf. Mondie & Michiels, IEEE TAC 48 (2003))")


def _expm(M: np.ndarray) -> np.ndarray:
    return sla.expm(M)


@dataclass(frozen=True, eq=False)
class PredictorController:
    """u(t) = K [e^{A h} x(t) + int_{t-h}^t e^{A (t - s)} B u(s) ds] (module docstring, (P1)).

    Attributes
    ----------
    gain : (n,) K, N per unit state: a gain that stabilises A + B K (e.g. the source's SFC)
    h : assumed (known) actuator delay, s (>= 0; 0 is plain state feedback)
    A, B : (n, n), (n,) model used for the prediction (eq. (4))
    quadrature : "gregory" (safe, default) or "rectangle" (naive, for demonstration)
    rect_nodes : number of point delays of the rectangle rule
    name, reference, info : labels for reports
    """

    gain: np.ndarray
    h: float
    A: np.ndarray
    B: np.ndarray
    quadrature: str = "gregory"
    rect_nodes: int = 4
    name: str = "Predictor"
    reference: str = REFERENCE
    info: dict = field(default_factory=dict, repr=False)

    def __post_init__(self) -> None:
        A = np.array(self.A, dtype=float)
        n = A.shape[0] if A.ndim == 2 else 0
        if A.ndim != 2 or A.shape != (n, n) or n == 0:
            raise ValueError(f"A: expected a square matrix, got shape {A.shape}")
        require_one_actuator("predictor", B=self.B)
        B = np.array(self.B, dtype=float).reshape(-1)
        K = np.array(self.gain, dtype=float).reshape(-1)
        if B.size != n or K.size != n:
            raise ValueError(f"B and gain: expected {n} entries each")
        if not (np.all(np.isfinite(A)) and np.all(np.isfinite(B)) and np.all(np.isfinite(K))):
            raise ValueError("A, B, gain: entries must be finite")
        h = float(self.h)
        if not (math.isfinite(h) and h >= 0.0):
            raise ValueError(f"h: must be a finite delay >= 0 s, got {self.h!r}")
        if self.quadrature not in _QUADRATURES:
            raise ValueError(f"quadrature: one of {_QUADRATURES}, got {self.quadrature!r}")
        if isinstance(self.rect_nodes, bool) or int(self.rect_nodes) < 1:
            raise ValueError("rect_nodes: an integer >= 1")
        for a in (A, B, K):
            a.setflags(write=False)
        for k, v in (("A", A), ("B", B), ("gain", K), ("h", h),
                     ("rect_nodes", int(self.rect_nodes))):
            object.__setattr__(self, k, v)

    # ---------------------------------------------------- ControllerLaw-like labels
    @property
    def measures(self) -> tuple[str, ...]:
        """Full state (like :func:`jacketctl.controllers.state_feedback`)."""
        return state_labels(self.gain.size)

    @property
    def is_linear(self) -> bool:
        return True

    @property
    def n_states(self) -> None:
        """No finite controller order: the memory is the u history over [t - h, t]."""
        return None

    @property
    def boundary(self) -> float:
        return 1.0

    @property
    def prediction_gain(self) -> np.ndarray:
        """Kp = K e^{A h} (n,), N per unit state."""
        return self.gain @ _expm(self.A * self.h)

    def with_delay(self, h: float, name: str | None = None) -> PredictorController:
        """The same controller for another assumed delay h (s)."""
        return PredictorController(self.gain, h, self.A, self.B, self.quadrature,
                                   self.rect_nodes, name or self.name, self.reference,
                                   dict(self.info))

    # ---------------------------------------------------------------- quadrature
    def mesh_step(self, dt: float) -> tuple[float, int]:
        """(step, N): the controller/integration step h / N <= dt (s) and N (h = N step).

        N >= 4 (Gregory) and a multiple of ``rect_nodes`` (rectangle); h = 0: (dt, 0).
        """
        if self.h == 0.0:
            return float(dt), 0
        N = max(4, math.ceil(self.h / dt * (1.0 - 1e-12)))
        if self.quadrature == "rectangle":
            q = self.rect_nodes
            N = q * math.ceil(N / q)
        return self.h / N, N

    def weights(self, dt: float) -> tuple[float, np.ndarray]:
        """(step, W): W[L, i] (N+1, N+1) weights of (P) in the kernel: the integral over the
        window of L <= N steps (L < N at start-up, the window cut at s = 0) is
        sum_i W[L, i] u_{k-i}, W[L, i] = step w_i^(L) K e^{A i step} B (N per N)."""
        step, N = self.mesh_step(dt)
        W = np.zeros((N + 1, N + 1))
        if N == 0:
            return step, W
        E = _expm(self.A * step)
        kb = np.empty(N + 1)
        v = self.B.copy()
        for i in range(N + 1):
            kb[i] = self.gain @ v
            v = E @ v
        for L in range(1, N + 1):
            if self.quadrature == "gregory":
                w = _gregory(L)
            else:
                q = self.rect_nodes
                w = np.zeros(L + 1)
                stride = N // q
                w[stride::stride] = stride  # point delays h j / q, weight h / q
            W[L, : L + 1] = step * w * kb[: L + 1]
        return step, W


def _gregory(L: int) -> np.ndarray:
    """Weights (L+1,) of a 4th-order rule on L unit intervals (Gregory for L >= 5)."""
    if L == 1:
        return np.array([0.5, 0.5])
    if L == 2:
        return np.array([1.0, 4.0, 1.0]) / 3.0
    if L == 3:
        return np.array([3.0, 9.0, 9.0, 3.0]) / 8.0
    if L == 4:
        return np.array([14.0, 64.0, 24.0, 64.0, 14.0]) / 45.0  # Boole
    w = np.ones(L + 1)
    end = np.array([3.0 / 8.0, 7.0 / 6.0, 23.0 / 24.0])
    w[:3] = end
    w[-3:] = end[::-1]
    return w


# ------------------------------------------------------------------ simulation
@dataclass(frozen=True, eq=False)
class PredictorRun:
    """One predictor run (the attributes :mod:`jacketctl.simulation.metrics` reads, plus ``uc``).

    t (m,) s; x (m, n); u (m,) applied force u(t - tau), N; uc (m,) controller output u(t),
    N (the u history of (P)); f (m, N); dx_left/dx_right (m-1, n): x' at the step ends
    (Hermite dense output); tau: true delay, s (a profile's upper bound); dt: step used, s;
    controller; diverged, diverged_at (s); profile: the time-varying true delay
    (:class:`~jacketctl.simulation.delay_profiles.DelayProfile`) or None; limits: the
    actuator's :class:`~jacketctl.controllers.ActuatorLimits` (``u`` is the force after
    them; ``uc`` the controller's command).
    ``gain`` is zero (the applied force is not K x(t - tau); use ``u``).
    """

    t: np.ndarray
    x: np.ndarray
    u: np.ndarray
    uc: np.ndarray
    f: np.ndarray
    tau: float
    dt: float
    duration: float
    diverged: bool
    diverged_at: float | None
    wall_s: float
    dx_left: np.ndarray = field(repr=False)
    dx_right: np.ndarray = field(repr=False)
    gain: np.ndarray = field(repr=False)
    controller: PredictorController | None = field(default=None, repr=False)
    profile: DelayProfile | None = field(default=None, repr=False)
    limits: ActuatorLimits = field(default_factory=ActuatorLimits, repr=False)

    @property
    def result(self) -> PredictorRun:
        """Itself (the interface of :class:`jacketctl.controllers.ControlledRun`)."""
        return self


def simulate_predictor(A, B, D, controller: PredictorController, tau: float | DelayProfile, *,
                       duration: float, x0=None, force=None, dt: float | None = None,
                       limits: ActuatorLimits | None = None) -> PredictorRun:
    """Simulate eq. (3) with the predictor ``controller`` and true delay ``tau``.

    A (n, n), B (n,), D (n, N): the plant (may differ from the controller's model); tau:
    the true delay, s (>= 0), or a time-varying
    :class:`~jacketctl.simulation.delay_profiles.DelayProfile` (u(t - tau(t)), rate bound
    < 1; the controller still assumes its constant h); duration > 0 s; x0 (n,) (default 0);
    force: ForceModel or spec string; dt: step bound, s (default
    :data:`jacketctl.simulation.kernel.DEFAULT_DT`); the step used is h / N <= dt. The mesh
    is uniform and runs to the first mesh point >= duration. limits: the actuator's
    :class:`~jacketctl.controllers.ActuatorLimits` (saturation and rate limit act on the
    delayed command, as for every law; the prediction (P) integrates the command history,
    which is what the controller knows). The loop runs in the one compiled kernel
    (:func:`jacketctl.simulation.kernel.run_kernel`, predictor law).
    """
    return simulate_predictor_batch(A, B, D, [(controller, tau)], duration=duration, x0=x0,
                                    force=force, dt=dt, n_jobs=1, limits=limits)[0]


def simulate_predictor_batch(A, B, D,
                             cases: Sequence[tuple[PredictorController, float | DelayProfile]], *,
                             duration: float, x0=None, force=None, dt: float | None = None,
                             n_jobs: int = -1, limits: ActuatorLimits | None = None
                             ) -> list[PredictorRun]:
    """:func:`simulate_predictor` for each (controller, tau), on threads (-1: all cores)."""

    from ..simulation import kernel as sim  # heavy (numba): only when simulating

    limits = ActuatorLimits() if limits is None else limits
    if not isinstance(limits, ActuatorLimits):
        raise ValueError(f"limits: expected ActuatorLimits, got {type(limits).__name__}")
    require_one_actuator("predictor", B=B)
    A, B, D = sim.check_system(A, B, D)
    n = A.shape[0]
    duration, x0, force, dtb = sim.check_common(n, D.shape[1], duration, x0, force, dt)
    dtb = limits.step_bound(dtb)
    ctl = limits.kernel_ctl() if limits.any else None  # None: the plain specialisation
    prepared = []
    for i, case in enumerate(cases):
        try:
            ctrl, tau = case
        except (TypeError, ValueError):
            raise ValueError(f"cases[{i}]: expected a (controller, tau) pair") from None
        if not isinstance(ctrl, PredictorController):
            raise ValueError(f"cases[{i}]: expected a PredictorController")
        if ctrl.gain.size != n:
            raise ValueError(f"cases[{i}]: controller for {ctrl.gain.size} states, plant {n}")
        prepared.append((ctrl, sim.check_tau(tau)))

    def one(case):
        ctrl, tau = case
        start = time.perf_counter()
        step, W = ctrl.weights(dtb)
        # a rate limit appends the actuator force as the last state (Kp reads the plant's)
        Aa, Ba, Da, Kp, _, X0 = limits.with_actuator_state(A, B, D, ctrl.prediction_gain,
                                                           np.zeros(n), x0)
        r = sim.run_kernel(Aa, Ba, Da, Kp, tau, duration, X0, force, step, ctl=ctl,
                           weights=W)
        return PredictorRun(t=r.t, x=r.x[:, :n], u=r.u, uc=r.output, f=r.f, tau=r.tau, dt=step,
                            duration=duration, diverged=r.diverged, diverged_at=r.diverged_at,
                            wall_s=time.perf_counter() - start, dx_left=r.dx_left[:, :n],
                            dx_right=r.dx_right[:, :n], gain=np.zeros(n), controller=ctrl,
                            profile=r.profile, limits=limits)

    # The first case alone: the kernel's predictor specialisation compiles (or loads) once.
    return sim.map_on_threads(one, prepared, n_jobs, first_serial=True)


def measure_predictor(run: PredictorRun, C, s, window: tuple[float, float] | None = None):
    """:class:`jacketctl.controllers.ControlMetrics` of a predictor run over ``window`` (s).

    Floors and stroke on the Hermite interpolant (:func:`jacketctl.simulation.metrics.measure`); the
    force range max - min of the applied force sampled at the mesh points (N); with a force
    limit the share of mesh points at it (``saturated_fraction``; ``rate_limited_fraction``
    is not computed for a predictor run: None); floor accelerations from the stored x' (an
    onset t = tau that is not a mesh point lies inside a split step, whose one-sided values
    are not stored: the jump is smoothed over that step). C (n_out, n), s (n,) as for
    :func:`jacketctl.controllers.measure_controller`.
    """
    from ..simulation.metrics import measure  # the kernel's module (numba): only when measuring

    if window is None:
        window = (0.0, float(run.duration))
    a, b = float(window[0]), float(window[1])
    end = float(run.t[-1])
    if end < b:  # diverged: the same window length, ending where the run stopped
        a, b = max(0.0, end - (b - a)), end
    m = measure(run, np.atleast_2d(C), np.asarray(s, dtype=float), (a, b))
    sel = (run.t >= a) & (run.t <= b)
    u = run.u[sel]
    stroke = run.x[sel] @ np.asarray(s, dtype=float)
    fmax = run.limits.force_max
    sat = None if fmax is None else float(np.mean(np.abs(u) >= fmax * (1 - 1e-12)))
    peak = float(np.max(np.abs(stroke), initial=0.0))
    smax = run.limits.stroke_max
    return ControlMetrics(
        window=(a, b), floors_pp=np.asarray(m.floors_pp),
        control_range=float(u.max() - u.min()) if u.size else math.nan,
        stroke_range=float(m.stroke_range), stroke_peak=peak,
        stroke_limit_hit=None if smax is None else bool(peak > smax),
        saturated_fraction=sat, rate_limited_fraction=None, sigma_peak=None,
        floors_accel_peak=m.floors_accel_peak, floors_accel_rms=m.floors_accel_rms,
    )


# ------------------------------------------------------------------ exact analysis
def _modal(A, B, K, h):
    lam, V = np.linalg.eig(A)
    Vi = np.linalg.inv(V)
    kv = K @ V
    a0 = kv * (Vi @ B)  # L0(s) = sum a0_i / (s - lam_i)
    a1 = a0 * np.exp(lam * h)  # L1(s) = K (sI - A)^-1 e^{Ah} B
    return lam, a0, a1


def predictor_characteristic(A, B, K, h: float, tau: float, s) -> np.ndarray:
    """Delta(s; tau) of (P2) (complex, shape of s) for the model (A, B), gain K, assumed h (s)
    and true delay tau (s), computed with linear solves (independent of the modal form)."""
    A = np.asarray(A, float)
    require_one_actuator("predictor", B=B)
    B = np.asarray(B, float).reshape(-1)
    K = np.asarray(K, float).reshape(-1)
    n = A.shape[0]
    eB = _expm(A * h) @ B
    sv = np.atleast_1d(np.asarray(s, dtype=complex))
    out = np.empty(sv.shape, dtype=complex)
    for idx, z in np.ndenumerate(sv):
        M = z * np.eye(n) - A
        r = np.linalg.solve(M, np.column_stack([B, eB]))
        L0, L1 = K @ r[:, 0], K @ r[:, 1]
        out[idx] = np.linalg.det(M) * (1 - L0 + np.exp(-z * h) * L1 - np.exp(-z * tau) * L1)
    return out.reshape(np.shape(s))


@dataclass(frozen=True)
class MismatchAnalysis:
    """Exact stability of the predictor loop against the true delay (module docstring).

    h : assumed delay, s; crossing_frequencies : w (rad/s) with |F(w)| = |L1(w)|;
    crossings : ((tau_s, w, direction), ...) every axis crossing of a root pair +-j w with
    0 <= tau <= tau_max, by tau; direction +1 when the pair enters Re s > 0 as tau grows
    (sign of Re ds/dtau = -Re(d_tau Delta / d_s Delta)), -1 when it leaves;
    stable_range : (tau_lo, tau_hi), s: the open interval of true delays around h in which
    the loop is exponentially stable (tau_lo = 0.0 when stable down to tau = 0, tau_hi = inf
    when no crossing up to tau_max); stable_intervals : every stability interval in
    [0, tau_max] (unstable-root count walked from 0 at tau = h through the crossings);
    nominal_abscissa : max Re eig(A + B K), 1/s.
    """

    h: float
    crossing_frequencies: tuple[float, ...]
    crossings: tuple[tuple[float, float, int], ...]
    stable_range: tuple[float, float]
    stable_intervals: tuple[tuple[float, float], ...]
    nominal_abscissa: float
    tau_max: float

    @property
    def lower_margin(self) -> float:
        """h - tau_lo, s: how much shorter the true delay may be."""
        return self.h - self.stable_range[0]

    @property
    def upper_margin(self) -> float:
        """tau_hi - h, s: how much longer the true delay may be."""
        return self.stable_range[1] - self.h


def mismatch_analysis(A, B, K, h: float, tau_max: float = 1.0, w_max: float | None = None,
                      n_grid: int = 200_000) -> MismatchAnalysis:
    """Stability interval of the true delay tau for the predictor with assumed delay h (s).

    Needs A + B K Hurwitz (the loop at tau = h) and A without imaginary-axis eigenvalues.
    The |F| = |L1| frequencies are bracketed on a grid of ``n_grid`` points (log-spaced in
    w from 1e-4 to ``w_max``, default a bound beyond which |L1| < |F| is guaranteed) and
    refined by Brent's method; a tangency without a sign change would be missed (the grid is
    dense enough for the paper's model; tests check the result against the spectrum of the
    implemented loop).
    """
    from scipy.optimize import brentq

    A = np.asarray(A, float)
    require_one_actuator("predictor", B=B)
    B = np.asarray(B, float).reshape(-1)
    K = np.asarray(K, float).reshape(-1)
    h = float(h)
    lam, a0, a1 = _modal(A, B, K, h)
    nom = float(np.max(np.linalg.eigvals(A + np.outer(B, K)).real))
    if nom >= 0:
        raise ValueError("A + B K is not Hurwitz: the predictor loop is unstable at tau = h")
    if np.any(np.abs(lam.real) < 1e-12):
        raise ValueError("A has an eigenvalue on the imaginary axis")

    def parts(w):
        s = 1j * np.asarray(w, dtype=float)[..., None]
        L0 = np.sum(a0 / (s - lam), axis=-1)
        L1 = np.sum(a1 / (s - lam), axis=-1)
        F = 1.0 - L0 + np.exp(-s[..., 0] * h) * L1
        return F, L1

    def phi(w):
        F, L1 = parts(w)
        return np.abs(F) ** 2 - np.abs(L1) ** 2

    if w_max is None:  # |L0|, |L1| <= sum |a| / (w - max|lam|): then |F| - |L1| > 0
        s0 = float(np.sum(np.abs(a0)))
        s1 = float(np.sum(np.abs(a1)))
        w_max = float(np.max(np.abs(lam))) + 4.0 * (s0 + 2.0 * s1) + 10.0
    w = np.geomspace(1e-4, w_max, int(n_grid))
    v = phi(w)
    roots = []
    for i in np.flatnonzero(np.sign(v[:-1]) * np.sign(v[1:]) < 0):
        roots.append(brentq(lambda q: float(phi(q)), w[i], w[i + 1], xtol=1e-14, rtol=1e-14))
    def direction(wc, tau):
        s = 1j * wc
        L1 = np.sum(a1 / (s - lam))
        d0 = -np.sum(a0 / (s - lam) ** 2)
        d1 = -np.sum(a1 / (s - lam) ** 2)
        eh, et = np.exp(-s * h), np.exp(-s * tau)
        d_s = -d0 + eh * (d1 - h * L1) - et * (d1 - tau * L1)
        d_tau = s * et * L1
        return 1 if (-d_tau / d_s).real > 0 else -1

    crossings = []
    for wc in roots:
        F, L1 = parts(wc)
        theta = float(np.angle(F / L1))
        base = ((-theta) % (2 * math.pi)) / wc
        k = 0
        while base + 2 * math.pi * k / wc <= tau_max:
            tc = base + 2 * math.pi * k / wc
            crossings.append((tc, float(wc), direction(wc, tc)))
            k += 1
    crossings.sort()
    lo = max([c[0] for c in crossings if c[0] < h], default=0.0)
    hi = min([c[0] for c in crossings if c[0] > h], default=math.inf)
    # unstable-root count on each interval between crossings, walked from h (count 0)
    edges = [0.0] + [c[0] for c in crossings] + [float(tau_max)]
    i0 = sum(1 for c in crossings if c[0] < h)  # interval index containing h
    count = {i0: 0}
    for i in range(i0, len(crossings)):
        count[i + 1] = count[i] + 2 * crossings[i][2]
    for i in range(i0 - 1, -1, -1):
        count[i] = count[i + 1] - 2 * crossings[i][2]
    intervals = [(edges[i], edges[i + 1]) for i in range(len(edges) - 1) if count[i] == 0]
    merged: list[tuple[float, float]] = []
    for a, b in intervals:
        if merged and merged[-1][1] == a:
            merged[-1] = (merged[-1][0], b)
        else:
            merged.append((a, b))
    return MismatchAnalysis(h=h, crossing_frequencies=tuple(float(r) for r in roots),
                            crossings=tuple(crossings), stable_range=(lo, hi),
                            stable_intervals=tuple(merged), nominal_abscissa=nom,
                            tau_max=float(tau_max))


# ------------------------------------------------------------------ implemented loop
def discrete_loop_matrix(A, B, controller: PredictorController, tau: float,
                         dt: float | None = None) -> tuple[np.ndarray, float]:
    """(M, step): the exact one-step map Z_{k+1} = M Z_k of the *implemented* linear loop
    (no force, steady state k >= N + tau / step + 3) of :func:`simulate_predictor`: RK4 with
    the Lagrange-interpolated delayed input and the quadrature (P) on the same mesh, on
    Z_k = [x_k; u_k, u_{k-1}, ..., u_{k-M}]."""
    from ..simulation.kernel import DEFAULT_DT

    A = np.asarray(A, float)
    require_one_actuator("predictor", B=B)
    B = np.asarray(B, float).reshape(-1)
    n = A.shape[0]
    step, W = controller.weights(DEFAULT_DT if dt is None else float(dt))
    N = W.shape[0] - 1
    w = W[N] if N else np.zeros(1)
    Kp = controller.prediction_gain
    r_tau = float(tau) / step
    nm = max(N, math.ceil(r_tau) + 4) + 1  # u_k .. u_{k-nm+1} kept
    k = nm + 2  # a representative steady-state index (only offsets matter)

    def interp(c):  # Lagrange weights on offsets (relative to k) of u at t_k + c step - tau
        r = max(k + c - r_tau, 0.0)
        kmax = k if r <= k + 1e-12 else k + 1
        p = min(max(int(math.floor(r)), 0), kmax - 1)
        lo = max(min(p - 1, kmax - 3), 0)
        hi = min(lo + 3, kmax)
        out = {}
        for i in range(lo, hi + 1):
            wi = 1.0
            for q in range(lo, hi + 1):
                if q != i:
                    wi *= (r - q) / (i - q)
            out[i - k] = wi
        return out

    # RK4 for x' = A x + B v(t): x+ = Phi x + sum_s g_s v_s (stages s = 0..3).
    eye = np.eye(n)
    k1x, k1v = A, np.array([B, 0 * B, 0 * B, 0 * B]).T
    k2x = A @ (eye + 0.5 * step * k1x)
    k2v = 0.5 * step * A @ k1v + np.array([0 * B, B, 0 * B, 0 * B]).T
    k3x = A @ (eye + 0.5 * step * k2x)
    k3v = 0.5 * step * A @ k2v + np.array([0 * B, 0 * B, B, 0 * B]).T
    k4x = A @ (eye + step * k3x)
    k4v = step * A @ k3v + np.array([0 * B, 0 * B, 0 * B, B]).T
    Phi = eye + step / 6.0 * (k1x + 2 * k2x + 2 * k3x + k4x)
    Gv = step / 6.0 * (k1v + 2 * k2v + 2 * k3v + k4v)  # (n, 4)
    g: dict[int, np.ndarray] = {}
    for sidx, c in enumerate((0.0, 0.5, 0.5, 1.0)):
        for off, wi in interp(c).items():
            g[off] = g.get(off, np.zeros(n)) + wi * Gv[:, sidx]
    dim = n + nm
    M = np.zeros((dim, dim))
    Xrow = np.zeros((n, dim))  # x_{k+1} without the u_{k+1} term
    Xrow[:, :n] = Phi
    for off, gv in g.items():
        if off <= 0:
            Xrow[:, n - off] += gv
    g1 = g.get(1, np.zeros(n))
    # u_{k+1} (1 - w0 - Kp g1) = Kp Xrow Z + sum_{i>=1} w_i u_{k+1-i}
    urow = Kp @ Xrow
    for i in range(1, N + 1):
        urow[n + i - 1] += w[i]
    urow /= 1.0 - w[0] - Kp @ g1
    M[:n] = Xrow + np.outer(g1, urow)
    M[n] = urow
    M[n + 1 :, n : dim - 1] = np.eye(nm - 1)
    return M, step


def discrete_spectral_abscissa(A, B, controller: PredictorController, tau: float,
                               dt: float | None = None) -> float:
    """ln(spectral radius) / step (1/s) of :func:`discrete_loop_matrix`: the growth rate of
    the implemented loop (negative: stable)."""
    M, step = discrete_loop_matrix(A, B, controller, tau, dt)
    rho = float(np.max(np.abs(np.linalg.eigvals(M))))
    return math.log(rho) / step if rho > 0 else -math.inf
