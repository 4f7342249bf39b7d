"""Spectral (stochastic) sea-state analysis of the delayed closed loop.

The nonlinear self-excited Morison force of :class:`jacketctl.model.forces.IrregularWave`
(drag on the relative velocity v_r = u - v_struct, inertia on the water acceleration; the
model of :mod:`jacketctl.model.waves`) is linearised stochastically (Borgman): at each
quadrature node q of the legs v_r is taken Gaussian, mean m (the current U_ow; the static
structure velocity is zero) and standard deviation sigma_q, and |v| v is replaced by the
linear function with the least mean-square error::

    |v| v ~ E[|v| v] + c_q (v - m),       c_q = E[d(|v| v)/dv] = 2 E|v|,
    E|v|    = sigma sqrt(2/pi) exp(-m^2 / (2 sigma^2)) + m erf(m / (sigma sqrt 2)),
    E[|v|v] = (m^2 + sigma^2) erf(m / (sigma sqrt 2)) + m sigma sqrt(2/pi) exp(-m^2/(2 sigma^2)),

(m = 0: c = sqrt(8/pi) sigma, E[|v| v] = 0). With kappa = rho Cd D / 2, the node's drag then
gives three terms projected on the modes as eq. (3)'s f_i = sum int Phi_i F ds:

* a static force f0_i = sum_q W_q Phi_i(s_q) kappa E[|v| v]_q (the current's offset),
* an equivalent modal damping C_ij = sum_q W_q kappa c_q Phi_i(s_q) Phi_j(s_q) on the
  modal velocities (A_eq = A - D C S_v, S_v selecting z_j'),
* a linear excitation by the water velocity, with, per unit wave amplitude at frequency w
  (Airy, k from dispersion, R(w, s) = cosh(k s) / sinh(k h)),
  G_i(w) = sum_q W_q Phi_i(s_q) [kappa c_q + j w rho Cm pi D^2 / 4] w R(w, s_q) e^{-j k X},

(W_q the Gauss weight times the legs at one position X). The modal force spectral matrix
is S_f(w) = G G^H S_eta(w) (the cross-spectra between the modal forces included: rank one
for a unidirectional sea), and the state responds through the delayed loop's FRF
(:func:`closed_loop_frf`) H(jw) = (jwI - A_eq - B K e^{-jw tau})^-1 D, so each output
y = c^T x has S_y(w) = |c^T H(jw) G(w)|^2 S_eta(w). The sigma_q come from the same
transfer (water velocity minus the structure's), so c_q and the response are iterated to a
fixed point (:func:`spectral_analysis`).

Outputs and statistics
----------------------
floors (the jacket description's floors, m), absolute floor accelerations (jw times the
floor velocity; the platform's coordinates are measured from the fixed seabed, m/s^2), the
applied control force u(t - tau) (N), the TMD stroke (m) and the mean actuator power
E[u(t - tau) (zT' - xd')] (W) from the force-velocity cross-spectrum. For each: the mean
(the static offset), the standard deviation sqrt(m0), m_k = int w^k S_y dw, the
*significant peak-to-peak* 4 sigma (the mean of the highest third of the cycle heights,
the measure ``seas.response_statistics`` reports as ``floors_sig_pp``, here for a
narrow-band Gaussian process: Rayleigh cycle amplitudes; broad-band responses measured
from a record come out a few per cent lower) and the expected maximum of |y| over a storm
of duration T by Davenport's peak factor::

    E[max] = |mean| + sigma (sqrt(2 ln(nu T)) + 0.5772 / sqrt(2 ln(nu T))),
    nu = sqrt(m2 / m0) / (2 pi)   (mean zero-up-crossing rate, Hz),

(a peak factor of 0 when nu T <= 1: no crossings to count).

The frequency grid: uniform, spacing at most a quarter of the narrowest open-loop
half-power bandwidth 2 xi_i w_i of the modes below 4 wp (the closed loop only adds
damping there), over the spectrum's band [F^-1(1e-4), F^-1(1 - 1e-4)] widened to 1.2 times
those modes; the energy outside is left out.

The Cd, Cm of a calibrated preset come from a regular-wave fit (``jacketctl calibrate``):
this analysis takes them as given. Where the method degrades: the Gaussian assumption of v_r
fails when the structure's drag response is strongly nonlinear (large Hs: the relative
velocity's drag is of the order of the wave's own), near the delay margin (the equivalent
damping decides stability there), and the static/dynamic split ignores the drag's
higher harmonics (docs/spectral.md).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..analysis.margin import loop_stability
from ..model.forces import IrregularWave, MorisonWave
from ..model.seas import SeaState

__all__ = [
    "SpectralError",
    "SpectralResult",
    "closed_loop_frf",
    "gaussian_drag",
    "davenport_peak_factor",
    "frequency_grid",
    "spectral_analysis",
    "EULER_GAMMA",
]

EULER_GAMMA = 0.5772156649015329
#: Spectrum quantiles bounding the integration band.
GRID_QUANTILES = (1e-4, 1.0 - 1e-4)
_ERF = np.vectorize(math.erf, otypes=[float])  # a few dozen nodes: no need for scipy


class SpectralError(RuntimeError):
    """The linearisation did not converge, or the equivalent loop is unstable (exit 3)."""


def closed_loop_frf(A, B, K, tau: float, D, w) -> np.ndarray:
    """H(jw) = (jwI - A - B K e^{-jw tau})^-1 D of x' = A x + B K x(t - tau) + D f.

    A (n, n), B (n,), K (n,), tau (s), D (n, m), w (M,) rad/s -> H (M, n, m) complex
    (the state per unit force input; exact delay, no Pade).
    """
    A = np.asarray(A, dtype=float)
    B = np.asarray(B, dtype=float).reshape(-1)
    K = np.asarray(K, dtype=float).reshape(-1)
    D = np.asarray(D, dtype=float)
    w = np.atleast_1d(np.asarray(w, dtype=float))
    n = A.shape[0]
    e = np.exp(-1j * w * tau)
    M = (1j * w)[:, None, None] * np.eye(n) - A[None] - e[:, None, None] * np.outer(B, K)[None]
    return np.linalg.solve(M, np.broadcast_to(D.astype(complex), (w.size, *D.shape)))


def gaussian_drag(m: float, sigma) -> tuple[np.ndarray, np.ndarray]:
    """(E[|v| v], 2 E|v|) for v ~ N(m, sigma^2): the mean drag and the equivalent linear
    coefficient (m/s)^2 and m/s (module docstring); sigma (any shape) >= 0, m in m/s."""
    s = np.asarray(sigma, dtype=float)
    sq = np.sqrt(2.0 / math.pi)
    with np.errstate(divide="ignore", invalid="ignore"):
        r = np.where(s > 0.0, m / np.where(s > 0.0, s, 1.0), math.copysign(np.inf, m) if m
                     else 0.0)
    er = _ERF(r / math.sqrt(2.0))
    ex = np.exp(-0.5 * r * r)
    mean_abs = s * sq * ex + m * er
    mean_sq = (m * m + s * s) * er + m * s * sq * ex
    return mean_sq, 2.0 * mean_abs


def davenport_peak_factor(nu_t):
    """sqrt(2 ln(nu T)) + 0.5772 / sqrt(2 ln(nu T)) (0 where nu T <= 1)."""
    x = np.asarray(nu_t, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        r = np.sqrt(2.0 * np.log(np.where(x > 1.0, x, math.e)))
        return np.where(x > 1.0, r + EULER_GAMMA / r, 0.0)


def frequency_grid(sea: SeaState, omegas, xis, *, max_points: int = 20000) -> np.ndarray:
    """The uniform integration grid (rad/s) of the module docstring."""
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


def _dispersion_k(w: np.ndarray, depth: float, g: float) -> np.ndarray:
    # Vectorised Newton of waves.dispersion_k (same start, decreasing iterates).
    k = np.maximum(w * w / g, w / math.sqrt(g * depth))
    for _ in range(100):
        th = np.tanh(k * depth)
        step = (g * k * th - w * w) / (g * th + g * k * depth * (1.0 - th * th))
        k = k - step
        if np.all(np.abs(step) <= 1e-15 * k):
            break
    return k


def _trapz(y: np.ndarray, w: np.ndarray) -> np.ndarray:
    return np.trapezoid(y, w, axis=0)


@dataclass(frozen=True)
class SpectralResult:
    """What :func:`spectral_analysis` computes (SI units; floors per the jacket's floors).

    Attributes
    ----------
    sea : the sea state analysed
    tau : delay, s;  duration : storm duration T of the expected maxima, s
    iterations : fixed-point iterations done;  converged : bool
    mean, std, significant, expected_max : dicts of output name -> float or list
        (``floors`` m, ``accel`` m/s^2, ``control`` N, ``stroke`` m)
    zero_crossing_hz : output name -> mean zero-up-crossing rate nu, Hz
    power_mean_w : mean actuator power E[u(t - tau) (zT' - xd')], W
    damping : (N, N) equivalent modal damping matrix C (1/s)
    omega : (M,) grid, rad/s;  spectra : output name -> (M,) or (M, n_floors) S_y(w)
    floor_names : names of the floors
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

    def to_dict(self) -> dict[str, Any]:
        """The JSON form (the ``jacketctl spectral`` keys)."""
        s = self.sea
        return {
            "sea": {"spectrum": s.spectrum, "hs_m": s.hs, "tp_s": s.tp, "gamma": s.gamma},
            "tau_s": self.tau, "duration_s": self.duration,
            "iterations": self.iterations, "converged": self.converged,
            "floor_names": list(self.floor_names),
            "mean": self.mean, "std": self.std, "significant": self.significant,
            "expected_max": self.expected_max, "zero_crossing_hz": self.zero_crossing_hz,
            "power_mean_w": self.power_mean_w,
            "peak_factor": "davenport",
        }


def spectral_analysis(platform, K, tau: float, sea: SeaState, base: MorisonWave | None = None,
                      *, duration: float = 3 * 3600.0, tol: float = 1e-6,
                      max_iter: int = 100, relax: float = 1.0) -> SpectralResult:
    """Stochastically linearised response of the delayed closed loop to an irregular sea.

    Parameters
    ----------
    platform : :class:`jacketctl.model.platform.Platform` (N modes)
    K : (2 N + 2,) static gain, u = K x (N per unit state)
    tau : actuator delay, s (>= 0)
    sea : :class:`jacketctl.model.seas.SeaState` (its discretisation is not used: the
        analysis integrates the continuous spectrum)
    base : the regular-wave force whose jacket and water the sea loads (None: the packaged
        description; a preset's ``wave_force(platform)`` keeps its calibrated Cd, Cm)
    duration : storm duration T for the expected maxima, s
    tol : relative change of the drag coefficients c_q that ends the iteration
    max_iter : most fixed-point iterations;  relax : under-relaxation in (0, 1]

    Raises :class:`SpectralError` when the equivalent loop is unstable at ``tau`` or the
    iteration does not converge; ``ValueError`` for bad input.
    """
    if not (isinstance(tau, (int, float)) and math.isfinite(tau) and tau >= 0.0):
        raise ValueError(f"tau: expected a finite delay >= 0 s, got {tau!r}")
    if not (math.isfinite(duration) and duration > 0.0):
        raise ValueError(f"duration: must be > 0 s, got {duration!r}")
    if isinstance(max_iter, bool) or not isinstance(max_iter, int) or max_iter < 1:
        raise ValueError(f"max_iter: expected an integer >= 1, got {max_iter!r}")
    if not 0.0 < relax <= 1.0:
        raise ValueError(f"relax: must be in (0, 1], got {relax!r}")
    if base is None:
        base = MorisonWave.for_platform(platform)
    force = IrregularWave(sea, base)  # validates the sea against the jacket
    force.validate(platform.n_modes)
    wave, jac = base.wave, base.jacket
    A, B, D = platform.matrices()
    K = np.asarray(K, dtype=float).reshape(-1)
    n, N = A.shape[0], platform.n_modes
    if K.shape != (n,):
        raise ValueError(f"gain: expected {n} entries, got {K.size}")

    w = frequency_grid(sea, platform.w, platform.xi)
    S = sea.density(w)
    k = _dispersion_k(w, wave.depth, wave.g)
    s, wq = jac.quadrature(wave.depth)
    Phi = jac.mode_shapes(s)  # (N, nq)
    groups: dict[float, int] = {}
    for xl in jac.leg_x:
        groups[xl] = groups.get(xl, 0) + 1
    X = np.array(list(groups))
    W = np.array([groups[x] for x in X])[:, None] * wq[None, :]  # (G, nq)
    ks = k[:, None] * s[None, :]
    R = (np.exp(ks - k[:, None] * wave.depth) + np.exp(-ks - k[:, None] * wave.depth)) / (
        1.0 - np.exp(-2.0 * k * wave.depth))[:, None]  # cosh(k s)/sinh(k h), (M, nq)
    # water velocity per unit amplitude, (M, G, nq)
    Tu = (w[:, None] * R)[:, None, :] * np.exp(-1j * np.outer(k, X))[:, :, None]
    kappa = 0.5 * wave.rho * jac.cd * jac.diameter
    inertia = wave.rho * jac.cm * 0.25 * math.pi * jac.diameter**2
    m = wave.current
    Sv = np.zeros((N, n))
    Sv[np.arange(N), 1 : 2 * N : 2] = 1.0

    def solve(c: np.ndarray):
        Cmat = np.einsum("gq,iq,jq->ij", W * kappa * c, Phi, Phi)
        A_eq = A - D @ Cmat @ Sv
        G = np.einsum("gq,iq,mgq->mi", W, Phi, (kappa * c)[None] * Tu
                      + inertia * 1j * w[:, None, None] * Tu)  # (M, N)
        H = closed_loop_frf(A_eq, B, K, tau, D, w)
        Xw = np.einsum("mnj,mj->mn", H, G)  # state per unit wave amplitude, (M, n)
        vs = Xw[:, 1 : 2 * N : 2] @ Phi  # structure velocity at the nodes, (M, nq)
        sig = np.sqrt(_trapz(np.abs(Tu - vs[:, None, :]) ** 2 * S[:, None, None], w))
        return Cmat, A_eq, Xw, sig

    c = gaussian_drag(m, np.sqrt(_trapz(np.abs(Tu) ** 2 * S[:, None, None], w)))[1]
    converged, it, change = False, 0, math.inf
    while it < max_iter:
        it += 1
        Cmat, A_eq, Xw, sig = solve(c)
        c_new = gaussian_drag(m, sig)[1]
        if not np.all(np.isfinite(c_new)):
            raise SpectralError("the stochastic linearisation diverged (non-finite relative "
                                "velocity)")
        change = float(np.max(np.abs(c_new - c)) / max(float(np.max(np.abs(c_new))), 1e-300))
        c = c + relax * (c_new - c)
        if change <= tol:
            converged = True
            break
    Cmat, A_eq, Xw, sig = solve(c)
    if not loop_stability(A_eq, B, K, tau, root=False).stable:
        raise SpectralError(f"the equivalent linear loop (Borgman damping) is unstable at "
                            f"tau = {tau:g} s: no stationary response")
    if not converged:
        raise SpectralError(f"the stochastic linearisation did not converge in {max_iter} "
                            f"iterations (last relative change {change:.3g})")

    # static offset: 0 = (A + B K) x0 + D f0 (the damping acts on zero mean velocities)
    f0 = np.einsum("gq,iq,gq->i", W, Phi, kappa * gaussian_drag(m, sig)[0])
    x0 = -np.linalg.solve(A + np.outer(B, K), D @ f0)

    Cf = np.zeros((len(jac.floors), n))
    Cf[:, 0 : 2 * N : 2] = jac.floor_matrix()
    Cvel = np.zeros_like(Cf)
    Cvel[:, 1 : 2 * N : 2] = jac.floor_matrix()
    e = np.exp(-1j * w * tau)
    resp = {
        "floors": Xw @ Cf.T,
        "accel": (1j * w)[:, None] * (Xw @ Cvel.T),
        "control": (e * (Xw @ K))[:, None],
        "stroke": (Xw @ platform.stroke_vector())[:, None],
    }
    means = {"floors": Cf @ x0, "accel": np.zeros(len(jac.floors)),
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
    return SpectralResult(sea=sea, tau=float(tau), duration=float(duration), iterations=it,
                          converged=converged, mean=out["mean"], std=out["std"],
                          significant=out["significant"], expected_max=out["expected_max"],
                          zero_crossing_hz=out["nu"], power_mean_w=power, damping=Cmat,
                          omega=w, spectra=spectra, floor_names=jac.floor_names)
