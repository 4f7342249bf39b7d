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

(W_q the Gauss weight times the legs at one position X; these pieces are
:mod:`jacketctl.model.linear_morison`, written over per-node coefficient arrays). The modal
force spectral matrix
is S_f(w) = G G^H S_eta(w) (the cross-spectra between the modal forces included: rank one
for a unidirectional sea), and the state responds through the delayed loop's FRF
(:func:`jacketctl.analysis.frequency.state_response`; :func:`closed_loop_frf` is its thin
alias) H(jw) = (jwI - A_eq - B K e^{-jw tau})^-1 D, so each output
y = c^T x has S_y(w) = |c^T H(jw) G(w)|^2 S_eta(w). The sigma_q come from the same
transfer (water velocity minus the structure's), so c_q and the response are iterated to a
fixed point (:func:`spectral_analysis`; its computational core is
:mod:`jacketctl.controllers.seastate`, where the loop object
:meth:`jacketctl.controllers.loop.ClosedLoop.spectral` can reach it: that module's docstring
says why it lives there).

Outputs and statistics
----------------------
floors (by default the platform's floors, as ``simulate`` measures them, m), absolute
floor accelerations (jw times the floor velocity; the platform's coordinates are measured
from the fixed seabed, m/s^2), the applied control force u(t - tau) (N), the TMD stroke (m)
and the mean actuator power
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

from typing import Any

import numpy as np

from ..analysis.frequency import state_response
from ..controllers.seastate import (
    EULER_GAMMA,
    GRID_QUANTILES,
    SpectralError,
    SpectralResult,
    davenport_peak_factor,
    frequency_grid,
    spectral_response,
)
from ..model.forces import MorisonWave
from ..model.linear_morison import gaussian_drag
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
    "GRID_QUANTILES",
]


def closed_loop_frf(A, B, K, tau: float, D, w) -> np.ndarray:
    """H(jw) = (jwI - A - B K e^{-jw tau})^-1 D of x' = A x + B K x(t - tau) + D f.

    A (n, n), B (n,), K (n,), tau (s), D (n, m), w (M,) rad/s -> H (M, n, m) complex
    (the state per unit force input; exact delay, no Pade). A thin alias of
    :func:`jacketctl.analysis.frequency.state_response`. Several actuators: B (n, k),
    K (k, n), tau a delay or k delays (one per channel: B diag(e^{-jw tau_i}) K).
    """
    if np.ndim(B) == 2 and np.shape(B)[1] > 1:
        return state_response(A, B, np.asarray(K, dtype=float), tau, w,
                              np.asarray(D, dtype=float))
    return state_response(A, B, np.asarray(K, dtype=float).reshape(-1), tau, w,
                          np.asarray(D, dtype=float))


def spectral_analysis(platform, K, tau: float, sea: SeaState, base: MorisonWave | None = None,
                      *, duration: float = 3 * 3600.0, tol: float = 1e-6,
                      max_iter: int = 100, relax: float = 1.0,
                      floors: Any = None) -> SpectralResult:
    """Stochastically linearised response of the delayed closed loop to an irregular sea.

    Parameters
    ----------
    platform : :class:`jacketctl.model.platform.Platform` (N modes)
    K : (2 N + 2,) static gain, u = K x (N per unit state); for a platform with m > 1
        TMDs (m, 2 N + 2 m)
    tau : actuator delay, s (>= 0); for m > 1 TMDs a number (common) or m delays, one per
        actuator channel
    sea : :class:`jacketctl.model.seas.SeaState` (its discretisation is not used: the
        analysis integrates the continuous spectrum)
    base : the regular-wave force whose jacket and water the sea loads (None: the packaged
        description; a preset's ``wave_force(platform)`` keeps its calibrated Cd, Cm)
    duration : storm duration T for the expected maxima, s
    tol : relative change of the drag coefficients c_q that ends the iteration
    max_iter : most fixed-point iterations;  relax : under-relaxation in (0, 1]
    floors : the floors reported (``floors``, ``accel``): None or ``"platform"`` (the
        platform's, as ``simulate`` measures them), ``"jacket"`` (the jacket description's)
        or ``(rows (n_f, N), names)`` (:func:`jacketctl.controllers.seastate.floor_rows`)

    Returns a :class:`SpectralResult` (for m > 1 TMDs with per-actuator statistics in
    ``actuators``, :mod:`jacketctl.controllers.seastate`). The computation is
    :func:`jacketctl.controllers.seastate.spectral_response` (the fixed point
    :func:`~jacketctl.controllers.seastate.linearise_sea`, then the statistics); the loop
    object's :meth:`jacketctl.controllers.loop.ClosedLoop.spectral` gives the same result.

    Raises :class:`SpectralError` when the equivalent loop is unstable at ``tau`` or the
    iteration does not converge; ``ValueError`` for bad input.
    """
    return spectral_response(platform, K, tau, sea, base, duration=duration, tol=tol,
                             max_iter=max_iter, relax=relax, floors=floors)
