"""Computational core of the spectral sea-state analysis: the Borgman fixed point of the
stochastically linearised Morison drag with the delayed closed loop, and the response
statistics (the method: :mod:`jacketctl.studies.spectral`).

Where it lives, and why here: the core needs the linearised Morison force
(:mod:`jacketctl.model.linear_morison`, the model layer) and the delayed loop's state
response and exact stability (:mod:`jacketctl.analysis.frequency`,
:mod:`jacketctl.analysis.margin`, the analysis layer). Model and analysis are independent
layers of equal rank, so neither may hold it; the loop object
(:meth:`jacketctl.controllers.loop.ClosedLoop.spectral`, and its wave-elevation responses at
a sea state) needs it, and the controllers layer cannot import the studies. So the core is
a controllers-layer module next to the loop, built only from the two lower layers' public
functions; :func:`jacketctl.studies.spectral.spectral_analysis` stays the public study entry
point (it calls :func:`spectral_response`) and re-exports these names.

Two steps:

* :func:`linearise_sea`: the fixed point c_q = 2 E|v_r,q|
  (:func:`~jacketctl.model.linear_morison.gaussian_drag`) of the node drag coefficients,
  with v_r's standard deviation sigma_q from the loop's response to the sea through the
  equivalent damping C(c) and the wave force G(w; c) (:class:`SeaLinearisation`);
* :func:`spectral_statistics`: the static offset, the response spectra
  S_y(w) = |c^T X(w)|^2 S_eta(w), the standard deviations, significant values, Davenport
  expected maxima and the mean actuator power (:class:`SpectralResult`).

The statistics (and so :func:`spectral_response`, ``jacketctl spectral``,
:meth:`~jacketctl.controllers.loop.ClosedLoop.spectral`) are for static gains u = K x; the
fixed point itself (the linearisation point of the RAO at a sea state) also takes a linear
:class:`~jacketctl.controllers.base.ControllerLaw` (its augmented realisation, the delay on
the actuator channel) and a :class:`~jacketctl.controllers.predictor.PredictorController`
(its exact transfer with the nominal prediction model; the plant carries the drag's damping).

Several actuators (m > 1 TMDs): a static gain K (m, n) or a linear law with m outputs, tau a
number or one delay per channel (m,); the control force is U(w) = diag(e^{-j w tau_i}) K X(w)
(M, m), the stroke and relative velocity one per TMD (the platform's stroke matrices), the
power per actuator and summed. The m = 1 keys of :meth:`SpectralResult.to_dict` are kept
(``control``/``stroke`` hold the largest over the actuators: std, significant, expected
maximum and zero-crossing rate the largest, the mean the one of largest magnitude;
``power_mean_w`` the total) and an ``actuators`` list holds each actuator's statistics.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..analysis.frequency import (
    augmented_loop,
    predictor_gain_row,
    predictor_loop_stable,
    state_response,
)
from ..analysis.margin import loop_stability, loop_stability_delays
from ..model import linear_morison as lm
from ..model.forces import IrregularWave, MorisonWave, require_mean_level
from ..model.seas import SeaState
from .base import ControllerLaw
from .predictor import PredictorController

__all__ = [
    "EULER_GAMMA",
    "GRID_QUANTILES",
    "SpectralError",
    "SpectralResult",
    "SeaLinearisation",
    "davenport_peak_factor",
    "floor_rows",
    "frequency_grid",
    "linearise_sea",
    "spectral_statistics",
    "spectral_response",
    "SMALL_AMPLITUDE",
    "ElevationInput",
    "sea_label",
    "small_amplitude_input",
    "sea_input",
]

EULER_GAMMA = 0.5772156649015329
#: Spectrum quantiles bounding the integration band.
GRID_QUANTILES = (1e-4, 1.0 - 1e-4)


class SpectralError(RuntimeError):
    """The linearisation did not converge, or the equivalent loop is unstable (exit 3)."""


def davenport_peak_factor(nu_t):
    """sqrt(2 ln(nu T)) + 0.5772 / sqrt(2 ln(nu T)) (0 where nu T <= 1); nu T any shape."""
    x = np.asarray(nu_t, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        r = np.sqrt(2.0 * np.log(np.where(x > 1.0, x, math.e)))
        return np.where(x > 1.0, r + EULER_GAMMA / r, 0.0)


def frequency_grid(sea: SeaState, omegas, xis, *, max_points: int = 20000) -> np.ndarray:
    """The uniform integration grid (M,), rad/s: spacing at most a quarter of the narrowest
    open-loop half-power bandwidth 2 xi_i w_i of the modes below 4 wp, over the spectrum's
    band [F^-1(1e-4), F^-1(1 - 1e-4)] widened to 1.2 times those modes."""
    om = np.atleast_1d(np.asarray(omegas, dtype=float))
    xi = np.atleast_1d(np.asarray(xis, dtype=float))
    lo, hi = (float(v) for v in SeaState(sea.spectrum, sea.hs, sea.tp, sea.gamma)
              .quantiles(np.array(GRID_QUANTILES)))
    near = om < 4.0 * sea.wp
    dw = (hi - lo) / 400.0
    if np.any(near):
        hi = max(hi, 1.2 * float(np.max(om[near])))
        lo = min(lo, 0.8 * float(np.min(om[near])))
        dw = min(dw, float(np.min(2.0 * xi[near] * om[near])) / 4.0)
    n = min(max_points, int(math.ceil((hi - lo) / dw)) + 1)
    return np.linspace(lo, hi, n)


def _trapz(y: np.ndarray, w: np.ndarray) -> np.ndarray:
    return np.trapezoid(y, w, axis=0)


@dataclass(frozen=True)
class SeaLinearisation:
    """The Borgman fixed point of one loop in one sea state (SI units; Q nodes, N modes).

    Attributes
    ----------
    sea : the sea state;  base : the regular-wave force whose jacket and water it loads
    tau : delay, s (a tuple of m delays for a several-actuator loop given one per channel);
    gain : (n,) K ((m, n) for m > 1 actuators), or the controller law / predictor
    nodes : :class:`~jacketctl.model.linear_morison.MorisonNodes`
    c : (Q,) node drag coefficients 2 E|v_r|, m/s;  sigma : (Q,) std of v_r, m/s
    mean_drag : (Q,) E[|v_r| v_r], (m/s)^2
    damping : (N, N) equivalent modal damping C(c), 1/s;  A_eq : (n, n) A - D C S_v
    omega : (M,) integration grid, rad/s;  S : (M,) S_eta(w), m^2 s/rad
    T : (M, Q) water velocity per m of wave amplitude;  G : (M, N) modal wave force per m
    X : (M, n) state per metre of wave amplitude (complex)
    iterations, converged, change : the iteration's count, verdict, last relative change
    stable : the equivalent loop (A_eq, B, K) is exponentially stable at tau (exact)
    """

    sea: SeaState
    base: MorisonWave
    tau: float
    gain: Any
    nodes: lm.MorisonNodes
    c: np.ndarray
    sigma: np.ndarray
    mean_drag: np.ndarray
    damping: np.ndarray
    A_eq: np.ndarray
    omega: np.ndarray = field(repr=False)
    S: np.ndarray = field(repr=False)
    T: np.ndarray = field(repr=False)
    G: np.ndarray = field(repr=False)
    X: np.ndarray = field(repr=False)
    iterations: int = 0
    converged: bool = False
    change: float = math.inf
    stable: bool = False


def _selector(n_modes: int, n_tmds: int) -> np.ndarray:
    """S_v (N, n) of :func:`~jacketctl.model.linear_morison.velocity_selector` (called with
    the one-TMD signature for m = 1, as before)."""
    if n_tmds == 1:
        return lm.velocity_selector(n_modes)
    return lm.velocity_selector(n_modes, n_tmds)


def _validate(tau, max_iter, relax) -> None:
    if not isinstance(tau, (int, float)) and np.ndim(tau) == 1 and len(tau) > 1:
        t = np.asarray(tau, dtype=float)
        if not np.all(np.isfinite(t) & (t >= 0.0)):
            raise ValueError(f"tau: expected finite delays >= 0 s, got {tau!r}")
    elif not (isinstance(tau, (int, float)) and math.isfinite(tau) and tau >= 0.0):
        raise ValueError(f"tau: expected a finite delay >= 0 s, got {tau!r}")
    if isinstance(max_iter, bool) or not isinstance(max_iter, int) or max_iter < 1:
        raise ValueError(f"max_iter: expected an integer >= 1, got {max_iter!r}")
    if not 0.0 < relax <= 1.0:
        raise ValueError(f"relax: must be in (0, 1], got {relax!r}")


def _taus_of(tau, m: int) -> np.ndarray | None:
    """The per-channel delays (m,) of a several-actuator loop, or None for one actuator."""
    if m == 1:
        if np.ndim(tau) != 0:
            raise ValueError(f"tau: one actuator takes one delay, got {tau!r}")
        return None
    t = np.broadcast_to(np.asarray(tau, dtype=float), (m,)) if np.ndim(tau) == 0 else \
        np.asarray(tau, dtype=float)
    if t.shape != (m,):
        raise ValueError(f"tau: expected a delay or {m} delays (one per actuator), got "
                         f"{np.size(tau)}")
    return t.copy()


def _stable_mimo(Aq, Bq, Kq, taus: np.ndarray) -> bool:
    """Stability of the m-channel loop: exact for a common delay, the collocation's
    rightmost root for a delay vector (an unsettled collocation counts as unstable)."""
    if np.all(taus == taus[0]):
        return bool(loop_stability(Aq, Bq, Kq, float(taus[0]), root=False).stable)
    return loop_stability_delays(Aq, Bq, Kq, taus).stable is True


def _loop_of_mimo(controller, A, B, taus: np.ndarray, w: np.ndarray):
    """:func:`_loop_of` for m > 1 actuators: a static gain (m, n) or a linear law."""
    n, m = B.shape
    if isinstance(controller, PredictorController):
        raise ValueError(f"controller {controller.name}: a predictor drives one actuator, the "
                         f"platform has {m}")
    if isinstance(controller, ControllerLaw):
        c = controller
        if not c.is_linear or c.n_plant != n or c.n_inputs != m:
            raise ValueError(f"controller {c.name}: expected a linear law on the {n}-state "
                             f"plant with {m} outputs")

        def respond(A_eq, Bw):
            Aa, Ba, _, Ka, _ = c.augmented(A_eq, B, np.zeros((n, 1)))
            pad = np.zeros((Bw.shape[0], Aa.shape[0] - n, Bw.shape[2]), dtype=complex)
            return state_response(Aa, Ba, Ka, taus, w, np.concatenate([Bw, pad], axis=1))[:, :n]

        def stable(A_eq):
            Aa, Ba, _, Ka, _ = c.augmented(A_eq, B, np.zeros((n, 1)))
            return _stable_mimo(Aa, Ba, Ka, taus)

        return c, respond, stable
    K = np.array(controller, dtype=float)
    if K.shape != (m, n):
        raise ValueError(f"gain: expected shape ({m}, {n}) for {m} actuators, got {K.shape}")
    K.setflags(write=False)
    return (K, lambda A_eq, Bw: state_response(A_eq, B, K, taus, w, Bw),
            lambda A_eq: _stable_mimo(A_eq, B, K, taus))


def _loop_of(controller, A, B, tau: float, w: np.ndarray):
    """(the controller as stored, respond(A_eq, Bw) -> the plant's state (M, n, m) per unit
    input Bw (M, n, m), stable(A_eq) -> exact stability) of the loop kinds."""
    n = A.shape[0]
    if np.ndim(B) == 2 and B.shape[1] > 1:
        return _loop_of_mimo(controller, A, B, _taus_of(tau, B.shape[1]), w)
    _taus_of(tau, 1)  # one actuator: one delay
    if isinstance(controller, ControllerLaw):
        c = controller
        if not c.is_linear:
            raise ValueError(f"{c.name}: a switching/nonlinear law has no linearised sea "
                             "response (use law.linearised())")
        if c.n_plant != n:
            raise ValueError(f"controller {c.name}: measures a {c.n_plant}-state plant, the "
                             f"platform has {n} states")

        def aug(A_eq):
            return augmented_loop(A_eq, B, np.zeros((n, 1)), c.Cy, c.Ac, c.Bc, c.Cc, c.Dc)

        def respond(A_eq, Bw):
            Aa, Ba, _, Ka = aug(A_eq)
            pad = np.zeros((Bw.shape[0], Aa.shape[0] - n, Bw.shape[2]), dtype=complex)
            return state_response(Aa, Ba, Ka, tau, w, np.concatenate([Bw, pad], axis=1))[:, :n]

        def stable(A_eq):
            Aa, Ba, _, Ka = aug(A_eq)
            return bool(loop_stability(Aa, Ba, Ka, tau, root=False).stable)

        return c, respond, stable
    if isinstance(controller, PredictorController):
        p = controller
        if p.gain.size != n:
            raise ValueError(f"controller {p.name}: a {p.gain.size}-state model, the platform "
                             f"has {n} states")
        # the prediction model is the nominal (A, B): its gain rows do not change with A_eq
        row = predictor_gain_row(A, B, p.gain, p.h)
        rows = np.stack([row(float(x)) for x in w]) if w.size else np.zeros((0, n), complex)
        return (p, lambda A_eq, Bw: state_response(A_eq, B, rows, tau, w, Bw),
                lambda A_eq: bool(predictor_loop_stable(A_eq, B, p.gain, p.h, tau,
                                                        model=(A, B))))
    K = np.array(controller, dtype=float).reshape(-1)  # a copy: frozen below
    if K.shape != (n,):
        raise ValueError(f"gain: expected {n} entries, got {K.size}")
    K.setflags(write=False)
    return (K, lambda A_eq, Bw: state_response(A_eq, B, K, tau, w, Bw),
            lambda A_eq: bool(loop_stability(A_eq, B, K, tau, root=False).stable))


def linearise_sea(platform, K, tau: float, sea: SeaState, base: MorisonWave | None = None,
                  *, tol: float = 1e-6, max_iter: int = 100, relax: float = 1.0,
                  require_stable: bool = True) -> SeaLinearisation:
    """The Borgman fixed point of the node drag coefficients for the loop u = K x(t - tau).

    Starting from c_q = 2 E|v| of the water velocity alone, each iteration computes
    C(c) and A_eq = A - D C S_v (:func:`~jacketctl.model.linear_morison.equivalent_damping`),
    G(w; c) (:func:`~jacketctl.model.linear_morison.wave_force_transfer`), the state per unit
    wave amplitude X(w) = (jwI - A_eq - B K e^{-jw tau})^-1 D G(w)
    (:func:`jacketctl.analysis.frequency.state_response`), the relative velocity's
    sigma_q^2 = int |T_q - Phi(s_q)^T X_v|^2 S_eta dw and the new c_q = 2 E|v_r,q|; it stops
    when max |c_new - c| <= tol max |c_new| (relaxed update c + relax (c_new - c)).

    Parameters
    ----------
    platform : :class:`jacketctl.model.platform.Platform` (N modes)
    K : (2 N + 2,) static gain, u = K x (N per unit state), or a linear
        :class:`~jacketctl.controllers.base.ControllerLaw` or a
        :class:`~jacketctl.controllers.predictor.PredictorController` (module docstring);
        (m, 2 N + 2 m) or an m-output linear law for m > 1 TMDs
    tau : delay, s (>= 0); for m > 1 also m delays, one per channel
    sea : :class:`jacketctl.model.seas.SeaState` (the continuous spectrum is integrated)
    base : the regular-wave force whose jacket and water the sea loads (None: the packaged
        description scaled to the platform)
    tol, max_iter, relax : the iteration's tolerance, most iterations, under-relaxation
    require_stable : raise :class:`SpectralError` when the equivalent loop is unstable at
        tau (False: return it with ``stable`` False)

    Raises :class:`SpectralError` when the iteration diverges or does not converge (or the
    loop is unstable, see ``require_stable``); ``ValueError`` for bad input.
    """
    _validate(tau, max_iter, relax)
    if base is None:
        base = MorisonWave.for_platform(platform)
    require_mean_level(base, "spectral")  # no surface term in the linearisation
    force = IrregularWave(sea, base)  # validates the sea against the jacket
    force.validate(platform.n_modes)
    wave = base.wave
    A, B, D = platform.matrices()
    N = platform.n_modes
    w = frequency_grid(sea, platform.w, platform.xi)
    K, respond, is_stable = _loop_of(K, A, B, tau, w)
    S = sea.density(w)
    k = lm.dispersion_k_array(w, wave.depth, wave.g)
    nodes = lm.morison_nodes(wave, base.jacket, k_max=float(np.max(k)))
    T = lm.water_velocity_transfer(nodes, w, k)  # (M, Q)
    m = nodes.current
    Sv = _selector(N, platform.n_tmds)

    def solve(c: np.ndarray):
        Cmat = lm.equivalent_damping(nodes, c)
        A_eq = A - D @ Cmat @ Sv
        G = lm.wave_force_transfer(nodes, w, c, T)  # (M, N)
        X = respond(A_eq, D[None] @ G[:, :, None])[:, :, 0]
        vs = X[:, 1 : 2 * N : 2] @ nodes.phi  # structure velocity at the nodes, (M, Q)
        sig = np.sqrt(_trapz(np.abs(T - vs) ** 2 * S[:, None], w))
        return Cmat, A_eq, G, X, sig

    c = lm.gaussian_drag(m, np.sqrt(_trapz(np.abs(T) ** 2 * S[:, None], w)))[1]
    converged, it, change = False, 0, math.inf
    while it < max_iter:
        it += 1
        *_, sig = solve(c)
        c_new = lm.gaussian_drag(m, sig)[1]
        if not np.all(np.isfinite(c_new)):
            raise SpectralError("the stochastic linearisation diverged (non-finite relative "
                                "velocity)")
        change = float(np.max(np.abs(c_new - c)) / max(float(np.max(np.abs(c_new))), 1e-300))
        c = c + relax * (c_new - c)
        if change <= tol:
            converged = True
            break
    Cmat, A_eq, G, X, sig = solve(c)
    stable = is_stable(A_eq)
    if require_stable and not stable:
        tau_txt = f"{tau:g}" if np.ndim(tau) == 0 else \
            "(" + ", ".join(f"{float(t):g}" for t in tau) + ")"
        raise SpectralError(f"the equivalent linear loop (Borgman damping) is unstable at "
                            f"tau = {tau_txt} s: no stationary response")
    if not converged:
        raise SpectralError(f"the stochastic linearisation did not converge in {max_iter} "
                            f"iterations (last relative change {change:.3g})")
    return SeaLinearisation(
        sea=sea, base=base, tau=float(tau) if np.ndim(tau) == 0 else tuple(
            float(t) for t in tau), gain=K, nodes=nodes, c=c, sigma=sig,
        mean_drag=lm.gaussian_drag(m, sig)[0], damping=Cmat, A_eq=A_eq, omega=w, S=S, T=T,
        G=G, X=X, iterations=it, converged=converged, change=change, stable=stable)


@dataclass(frozen=True)
class SpectralResult:
    """What :func:`jacketctl.studies.spectral.spectral_analysis` computes (SI units; floors
    as :func:`floor_rows` chose them, by default the platform's).

    Attributes
    ----------
    sea : the sea state analysed
    tau : delay, s;  duration : storm duration T of the expected maxima, s
    iterations : fixed-point iterations done;  converged : bool
    mean, std, significant, expected_max : dicts of output name -> float or list
        (``floors`` m, ``accel`` m/s^2, ``control`` N, ``stroke`` m)
    zero_crossing_hz : output name -> mean zero-up-crossing rate nu, Hz
    power_mean_w : mean actuator power E[u(t - tau) (zT' - xd')], W (m > 1: the sum over
        the actuators)
    damping : (N, N) equivalent modal damping matrix C (1/s)
    omega : (M,) grid, rad/s;  spectra : output name -> (M,) or (M, n_floors) S_y(w)
        ((M, m) for ``control`` and ``stroke`` with m > 1 actuators)
    floor_names : names of the floors
    actuators : () for one actuator; for m > 1 one dict per actuator (its ``mean``,
        ``std``, ``significant``, ``expected_max``, ``zero_crossing_hz`` of ``control`` (N)
        and ``stroke`` (m), and ``power_mean_w``); the scalar ``control``/``stroke`` entries
        of the dicts above are then the largest over the actuators (module docstring)
    """

    sea: SeaState
    tau: float
    duration: float
    iterations: int
    converged: bool
    mean: dict[str, Any]
    std: dict[str, Any]
    significant: dict[str, Any]
    expected_max: dict[str, Any]
    zero_crossing_hz: dict[str, Any]
    power_mean_w: float
    damping: np.ndarray
    omega: np.ndarray = field(repr=False)
    spectra: dict[str, np.ndarray] = field(repr=False)
    floor_names: tuple[str, ...] = ()
    actuators: tuple[dict[str, Any], ...] = ()

    def to_dict(self) -> dict[str, Any]:
        """The JSON form (the ``jacketctl spectral`` keys; ``actuators`` added for m > 1)."""
        s = self.sea
        extra = {"actuators": [dict(a) for a in self.actuators]} if self.actuators else {}
        tau = self.tau if isinstance(self.tau, float) else list(self.tau)
        return {**{
            "sea": {"spectrum": s.spectrum, "hs_m": s.hs, "tp_s": s.tp, "gamma": s.gamma},
            "tau_s": tau, "duration_s": self.duration,
            "iterations": self.iterations, "converged": self.converged,
            "floor_names": list(self.floor_names),
            "mean": self.mean, "std": self.std, "significant": self.significant,
            "expected_max": self.expected_max, "zero_crossing_hz": self.zero_crossing_hz,
            "power_mean_w": self.power_mean_w,
            "peak_factor": "davenport",
        }, **extra}


def floor_rows(platform, base: MorisonWave | None, floors: Any = None
               ) -> tuple[np.ndarray, tuple[str, ...]]:
    """The floors a spectral analysis reports: (rows (n_f, N) of mode-shape values, y_j =
    rows[j] @ z in m, and their names).

    ``floors``: None or ``"platform"`` (the platform's floors, the outputs ``simulate``,
    ``freq`` and the sweeps measure: :meth:`~jacketctl.model.platform.Platform.output_matrix`),
    ``"jacket"`` (the wave force's jacket description's floors), or ``(rows, names)``.
    """
    if floors is None or floors == "platform":
        return (np.atleast_2d(np.asarray(platform.floors, dtype=float)),
                tuple(platform.floor_names))
    if isinstance(floors, str) and floors == "jacket":
        if base is None:
            raise ValueError("floors='jacket': needs the wave force's jacket description")
        return base.jacket.floor_matrix(), tuple(base.jacket.floor_names)
    try:
        rows, names = floors
        rows = np.atleast_2d(np.asarray(rows, dtype=float))
        names = tuple(str(x) for x in names)
    except (TypeError, ValueError):
        raise ValueError("floors: expected None, 'platform', 'jacket' or (rows, names)") \
            from None
    if rows.ndim != 2 or rows.shape[1] != platform.n_modes or len(names) != rows.shape[0]:
        raise ValueError(f"floors: expected rows (n_f, {platform.n_modes}) and n_f names, got "
                         f"{rows.shape} and {len(names)}")
    return rows, names


def spectral_statistics(platform, lin: SeaLinearisation, *,
                        duration: float = 3 * 3600.0, floors: Any = None) -> SpectralResult:
    """The response statistics of a converged, stable :class:`SeaLinearisation`
    (:mod:`jacketctl.studies.spectral`: means from the static offset
    0 = (A + B K) x0 + D f0, S_y = |c^T X|^2 S_eta, std sqrt(m0), significant 4 std,
    Davenport's expected maximum over ``duration`` s, the mean power from the cross-spectrum).
    ``floors`` as :func:`floor_rows` (default: the platform's floors)."""
    if not (math.isfinite(duration) and duration > 0.0):
        raise ValueError(f"duration: must be > 0 s, got {duration!r}")
    if not isinstance(lin.gain, np.ndarray):
        raise ValueError("spectral statistics: implemented for static gains u = K x")
    if platform.n_tmds > 1:
        return _statistics_mimo(platform, lin, duration, floors)
    A, B, D = platform.matrices()
    K, tau, w, S, Xw = lin.gain, lin.tau, lin.omega, lin.S, lin.X
    rows, floor_names = floor_rows(platform, lin.base, floors)
    n, N = A.shape[0], platform.n_modes
    # static offset: 0 = (A + B K) x0 + D f0 (the damping acts on zero mean velocities)
    f0 = lm.mean_drag_force(lin.nodes, lin.mean_drag)
    x0 = -np.linalg.solve(A + np.outer(B, K), D @ f0)

    Cf = np.zeros((rows.shape[0], n))
    Cf[:, 0 : 2 * N : 2] = rows
    Cvel = np.zeros_like(Cf)
    Cvel[:, 1 : 2 * N : 2] = rows
    e = np.exp(-1j * w * tau)
    resp = {
        "floors": Xw @ Cf.T,
        "accel": (1j * w)[:, None] * (Xw @ Cvel.T),
        "control": (e * (Xw @ K))[:, None],
        "stroke": (Xw @ platform.stroke_vector())[:, None],
    }
    means = {"floors": Cf @ x0, "accel": np.zeros(rows.shape[0]),
             "control": np.array([K @ x0]), "stroke": np.array([platform.stroke_vector() @ x0])}
    vrel = Xw @ platform.stroke_velocity_vector()
    power = float(_trapz(np.real(resp["control"][:, 0] * np.conj(vrel)) * S, w))

    out: dict[str, dict[str, Any]] = {k_: {} for k_ in
                                      ("mean", "std", "significant", "expected_max", "nu")}
    spectra: dict[str, np.ndarray] = {}
    for name, Y in resp.items():
        Sy = np.abs(Y) ** 2 * S[:, None]
        m0 = _trapz(Sy, w)
        m2 = _trapz(Sy * (w * w)[:, None], w)
        std = np.sqrt(m0)
        nu = np.sqrt(m2 / np.where(m0 > 0, m0, 1.0)) / (2.0 * math.pi)
        emax = np.abs(means[name]) + std * davenport_peak_factor(nu * duration)
        vals = {"mean": means[name], "std": std, "significant": 4.0 * std,
                "expected_max": emax, "nu": nu}
        for key, v in vals.items():
            lst = [float(x) for x in np.atleast_1d(v)]
            out[key][name] = lst if name in ("floors", "accel") else lst[0]
        spectra[name] = Sy if name in ("floors", "accel") else Sy[:, 0]
    out["significant"] = {"floors_sig_pp": out["significant"]["floors"],
                          "accel_sig_pp": out["significant"]["accel"],
                          "control_sig_pp": out["significant"]["control"],
                          "stroke_sig_pp": out["significant"]["stroke"]}
    return SpectralResult(sea=lin.sea, tau=float(tau), duration=float(duration),
                          iterations=lin.iterations, converged=lin.converged,
                          mean=out["mean"], std=out["std"], significant=out["significant"],
                          expected_max=out["expected_max"], zero_crossing_hz=out["nu"],
                          power_mean_w=power, damping=lin.damping, omega=w, spectra=spectra,
                          floor_names=floor_names)


def _moments(Y: np.ndarray, S: np.ndarray, w: np.ndarray, mean: np.ndarray,
             duration: float) -> tuple[dict[str, np.ndarray], np.ndarray]:
    """(the statistics per column of the responses Y (M, k) per unit amplitude, S_y (M, k)):
    ``mean``, ``std``, ``significant``, ``expected_max``, ``nu`` (k,) each."""
    Sy = np.abs(Y) ** 2 * S[:, None]
    m0 = _trapz(Sy, w)
    m2 = _trapz(Sy * (w * w)[:, None], w)
    std = np.sqrt(m0)
    nu = np.sqrt(m2 / np.where(m0 > 0, m0, 1.0)) / (2.0 * math.pi)
    emax = np.abs(mean) + std * davenport_peak_factor(nu * duration)
    return {"mean": np.asarray(mean, dtype=float), "std": std, "significant": 4.0 * std,
            "expected_max": emax, "nu": nu}, Sy


def _largest(key: str, v: np.ndarray) -> float:
    """The scalar m = 1 entry of an m-actuator statistic: the largest (the mean: the one of
    largest magnitude, its sign kept)."""
    if key == "mean":
        return float(v[int(np.argmax(np.abs(v)))])
    return float(np.max(v))


def _statistics_mimo(platform, lin: SeaLinearisation, duration: float, floors: Any
                     ) -> SpectralResult:
    """:func:`spectral_statistics` for m > 1 actuators (module docstring)."""
    A, B, D = platform.matrices()
    K, w, S, Xw = lin.gain, lin.omega, lin.S, lin.X
    m = B.shape[1]
    taus = _taus_of(lin.tau, m)
    rows, floor_names = floor_rows(platform, lin.base, floors)
    n, N = A.shape[0], platform.n_modes
    f0 = lm.mean_drag_force(lin.nodes, lin.mean_drag)
    x0 = -np.linalg.solve(A + B @ K, D @ f0)  # static offset: no delay at w = 0
    Cf = np.zeros((rows.shape[0], n))
    Cf[:, 0 : 2 * N : 2] = rows
    Cvel = np.zeros_like(Cf)
    Cvel[:, 1 : 2 * N : 2] = rows
    Sm, Vm = platform.stroke_matrix(), platform.stroke_velocity_matrix()
    E = np.exp(-1j * np.outer(w, taus))  # (M, m): channel i's delay
    U = E * (Xw @ K.T)  # (M, m): each actuator's applied force per unit wave amplitude
    resp = {"floors": Xw @ Cf.T, "accel": (1j * w)[:, None] * (Xw @ Cvel.T),
            "control": U, "stroke": Xw @ Sm.T}
    means = {"floors": Cf @ x0, "accel": np.zeros(rows.shape[0]), "control": K @ x0,
             "stroke": Sm @ x0}
    vrel = Xw @ Vm.T  # (M, m): each TMD's relative velocity
    power_by = _trapz(np.real(U * np.conj(vrel)) * S[:, None], w)  # (m,)

    out: dict[str, dict[str, Any]] = {k_: {} for k_ in
                                      ("mean", "std", "significant", "expected_max", "nu")}
    spectra: dict[str, np.ndarray] = {}
    per: dict[str, dict[str, np.ndarray]] = {}
    for name, Y in resp.items():
        vals, Sy = _moments(Y, S, w, means[name], duration)
        spectra[name] = Sy
        for key, v in vals.items():
            if name in ("floors", "accel"):
                out[key][name] = [float(x) for x in v]
            else:
                out[key][name] = _largest(key, v)
                per.setdefault(name, {})[key] = v
    out["significant"] = {"floors_sig_pp": out["significant"]["floors"],
                          "accel_sig_pp": out["significant"]["accel"],
                          "control_sig_pp": out["significant"]["control"],
                          "stroke_sig_pp": out["significant"]["stroke"]}
    acts = []
    for i in range(m):
        def one(key: str, i: int = i) -> dict[str, float]:
            return {nm: float(per[nm][key][i]) for nm in ("control", "stroke")}
        sig = one("significant")
        acts.append({"index": i, "tau_s": float(taus[i]), "mean": one("mean"),
                     "std": one("std"),
                     "significant": {"control_sig_pp": sig["control"],
                                     "stroke_sig_pp": sig["stroke"]},
                     "expected_max": one("expected_max"), "zero_crossing_hz": one("nu"),
                     "power_mean_w": float(power_by[i])})
    return SpectralResult(sea=lin.sea, tau=lin.tau, duration=float(duration),
                          iterations=lin.iterations, converged=lin.converged,
                          mean=out["mean"], std=out["std"], significant=out["significant"],
                          expected_max=out["expected_max"], zero_crossing_hz=out["nu"],
                          power_mean_w=float(np.sum(power_by)), damping=lin.damping, omega=w,
                          spectra=spectra, floor_names=floor_names, actuators=tuple(acts))


def spectral_response(platform, K, tau: float, sea: SeaState, base: MorisonWave | None = None,
                      *, duration: float = 3 * 3600.0, tol: float = 1e-6,
                      max_iter: int = 100, relax: float = 1.0,
                      floors: Any = None) -> SpectralResult:
    """:func:`linearise_sea` then :func:`spectral_statistics` (the arguments of
    :func:`jacketctl.studies.spectral.spectral_analysis`)."""
    _validate(tau, max_iter, relax)
    if not (math.isfinite(duration) and duration > 0.0):
        raise ValueError(f"duration: must be > 0 s, got {duration!r}")
    if isinstance(K, (ControllerLaw, PredictorController)):
        raise ValueError("spectral: implemented for static gains u = K x")
    lin = linearise_sea(platform, K, tau, sea, base, tol=tol, max_iter=max_iter, relax=relax)
    return spectral_statistics(platform, lin, duration=duration, floors=floors)


# --------------------------------------------------------------------------- the RAO input
#: The ``linearisation`` label of the infinitesimal-wave RAO.
SMALL_AMPLITUDE = "small-amplitude"


@dataclass(frozen=True)
class ElevationInput:
    """The wave elevation eta as an input of the linearised loop (the RAO's input).

    Per metre of wave amplitude (eta(t) = cos(w t) at X = 0) the modal force is G(w)
    (:func:`~jacketctl.model.linear_morison.wave_force_transfer` with the node drag
    coefficients ``c``) and the plant's state equation becomes
    x' = A_eq x + B u(t - tau) + D G(w) e^{j w t}, A_eq = A - D C(c) S_v: the linearised drag's
    equivalent damping belongs to the wave input (the modal-force inputs f_j of eq. (3) are the
    total force, drag included, so their responses use A itself).

    Attributes
    ----------
    linearisation : ``"small-amplitude"`` (drag linearised about the current only,
        c_q = 2 |U|: the infinitesimal-wave RAO; inertia exact) or ``"sea ..."`` (the Borgman
        fixed point of a sea state, :func:`linearise_sea`)
    nodes : the jacket's per-node coefficients;  c : (Q,) node drag coefficients, m/s
    damping : (N, N) equivalent modal damping C(c), 1/s;  A_eq : (n, n);  D : (n, N)
    sea : the sea state of a ``"sea ..."`` linearisation (None: small amplitude)
    """

    linearisation: str
    nodes: lm.MorisonNodes
    c: np.ndarray
    damping: np.ndarray
    A_eq: np.ndarray
    D: np.ndarray
    sea: SeaState | None = None

    def force(self, omega) -> np.ndarray:
        """G (M, N) complex: the modal wave force per metre of wave amplitude at omega (M,)
        rad/s (units of f in eq. (3) per m)."""
        return lm.wave_force_transfer(self.nodes, omega, self.c)

    def columns(self, omega) -> np.ndarray:
        """The input column D G(w), (M, n, 1) complex, at omega (M,) rad/s (the callable
        input of :func:`jacketctl.analysis.frequency.frequency_response`)."""
        G = self.force(omega)
        return (self.D[None] @ G[:, :, None]).astype(complex)


def sea_label(sea: SeaState) -> str:
    """``"sea SPECTRUM:hs=H:tp=T[:gamma=G]"`` (the ``linearisation`` label of a sea state)."""
    g = f":gamma={sea.gamma:g}" if sea.spectrum == "jonswap" else ""
    return f"sea {sea.spectrum}:hs={sea.hs:g}:tp={sea.tp:g}{g}"


def small_amplitude_input(platform, base: MorisonWave) -> ElevationInput:
    """The infinitesimal-wave :class:`ElevationInput` of ``platform`` under the jacket and
    water of ``base``: c_q = 2 |U_current|
    (:func:`~jacketctl.model.linear_morison.small_amplitude_coefficients`); the Gauss nodes
    are the jacket's (``"auto"``: chosen for the base wave's k)."""
    base.validate(platform.n_modes)
    require_mean_level(base, "RAO")  # the linearisation is about the mean water level
    A, _, D = platform.matrices()
    nodes = lm.morison_nodes(base.wave, base.jacket, k_max=base.wave.k)
    c = lm.small_amplitude_coefficients(nodes)
    C = lm.equivalent_damping(nodes, c)
    return ElevationInput(linearisation=SMALL_AMPLITUDE, nodes=nodes, c=c, damping=C,
                          A_eq=A - D @ C @ _selector(platform.n_modes, platform.n_tmds), D=D)


def sea_input(platform, lin: SeaLinearisation) -> ElevationInput:
    """The :class:`ElevationInput` of a sea state's Borgman fixed point ``lin``
    (:func:`linearise_sea`): its c_q, damping and A_eq."""
    _, _, D = platform.matrices()
    return ElevationInput(linearisation=sea_label(lin.sea), nodes=lin.nodes, c=lin.c,
                          damping=lin.damping, A_eq=lin.A_eq, D=D, sea=lin.sea)
