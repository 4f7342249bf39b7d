"""ISMC: integral sliding-mode control with a boundary layer, for the unmatched wave force.

One actuator only (a platform with several TMDs is refused with a one-line ValueError: the
scalar sliding variable and G = B^+ are single-input here).

Representative of the family of Zhang, Han, Zhang & Yu (J. Sound Vib. 331 (2012)), not a
copy (the source does not restate that design). Plant eq. (3) with tau = 0:
x' = A x + B u + D f. The wave force enters through D, whose columns are not in span(B):
it is **unmatched**. Split it with the projection G = B^+ = B^T / (B^T B) (1 x n, G B = 1):

    D f = B (G D f) + (I - B G) D f        (matched part | unmatched part)

Law (Utkin & Shi 1996 integral sliding mode; Castanos & Fridman, IEEE TAC 51 (2006)
853-858 for the choice G = B^+, which minimises the unmatched part seen in sliding)::

    sigma = G x(t) - xc(t),      xc' = G (A + B K) x,      xc(0) = G x(0)   (so sigma(0) = 0)
    u     = K x - rho sat(sigma / phi)

* The **switching term** handles the matched part: sigma' = G B (u - K x) + G D f =
  -rho sat(sigma / phi) + G D f, so with rho > sup |G D f| sigma never leaves the boundary
  layer |sigma| <= phi (it starts at 0) and the equivalent control is -G D f: the matched
  wave component B G D f is cancelled, to within the layer's low-pass (bandwidth
  rho / phi, rad/s).
* The **nominal gain K** handles the rest: in the layer the motion obeys
  x' = (A + B K) x + (I - B G) D f (+ the layer residual). K is the H-infinity state
  feedback (LMI, :func:`jacketctl.controllers.linear.design_hinf_sf`) designed for the
  unmatched input (I - B G) D, from it to the floors and the force.

Delay: the switching loop is a high-gain loop of bandwidth rho/phi, so a delay tau with
tau * rho / phi of order 1 destroys the sliding mode; that is measured, not hidden.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..synthesis.designs import LoopDesign
from .base import ControllerLaw, require_one_actuator
from .linear import design_hinf_sf, performance_output

__all__ = ["ISMCDesign", "design_ismc", "matched_projection", "matched_force_peak"]


def matched_projection(B) -> np.ndarray:
    """G = B^+ = B^T / (B^T B), (n,): G B = 1 (Castanos & Fridman 2006). B (n,): one
    actuator (ValueError for several)."""
    require_one_actuator("matched_projection", B=B)
    B = np.asarray(B, dtype=float).reshape(-1)
    return B / float(B @ B)


def matched_force_peak(B, D, f_samples) -> float:
    """max_t |G D f(t)| (N) over force samples (m, N): the switching gain must exceed it."""
    G = matched_projection(B)
    return float(np.max(np.abs(np.asarray(f_samples) @ (G @ np.asarray(D)))))


@dataclass(frozen=True, eq=False)
class ISMCDesign(LoopDesign):
    """controller: the law; nominal: the H-infinity design of K; G: the projection;
    rho (N), phi (units of sigma, N per N... = N/N * m: G x units), bandwidth rho/phi (rad/s);
    platform: the platform designed for. ``design.loop(tau)``: the
    :class:`jacketctl.ClosedLoop` of the (switching) law at delay tau (s)."""

    controller: ControllerLaw
    nominal: object
    G: np.ndarray
    rho: float
    phi: float
    bandwidth: float
    platform: Any = field(default=None, repr=False, compare=False)


def design_ismc(platform, rho: float, bandwidth: float = 20.0, u_ref: float = 5e4,
                y_ref: float = 0.1, name: str = "ISMC") -> ISMCDesign:
    """ISMC of the module docstring. rho (N) > sup |G D f| (e.g. 1.2 x
    :func:`matched_force_peak` of a nominal run); bandwidth (rad/s) = rho / phi sets the
    boundary layer phi; u_ref, y_ref: weights of the nominal H-infinity design."""
    rho = float(rho)
    bandwidth = float(bandwidth)
    if not (np.isfinite(rho) and rho > 0 and np.isfinite(bandwidth) and bandwidth > 0):
        raise ValueError("rho (N) and bandwidth (rad/s) must be finite and > 0")
    require_one_actuator("ISMC", platform=platform)
    A, B, D = platform.matrices()
    G = matched_projection(B)
    Du = D - np.outer(B, G @ D)  # unmatched input (I - B G) D
    nom = design_hinf_sf(A, B, Du, performance_output(platform, y_ref), u_ref=u_ref,
                         name=f"{name} nominal")
    K = nom.gain
    n = A.shape[0]
    phi = rho / bandwidth
    ctrl = ControllerLaw(
        name=name, measures=tuple(nom.controller.measures), Cy=np.eye(n), Ac=np.zeros((1, 1)),
        Bc=(G @ (A + np.outer(B, K)))[None, :], Cc=np.zeros(1), Dc=K,
        switch_gain=-rho, switch_y=G, switch_c=np.array([-1.0]), boundary=phi,
        reset_gain=G[None, :],
        reference="integral sliding mode (Utkin & Shi 1996; G = B^+, Castanos & Fridman 2006) "
        "with H-infinity nominal gain, family of Zhang, Han, Zhang & Yu, J. Sound Vib. 331 (2012)",
        info={"rho": rho, "phi": phi, "bandwidth": bandwidth, "nominal_gain": K.tolist(),
              "nominal_gamma": nom.gamma, "nominal_certified": nom.certified},
    )
    return ISMCDesign(controller=ctrl, nominal=nom, G=G, rho=rho, phi=phi, bandwidth=bandwidth,
                      platform=platform)
