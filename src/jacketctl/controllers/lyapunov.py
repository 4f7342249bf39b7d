"""NLC: a Lyapunov-based nonlinear controller, in the spirit of Zribi et al. (2004).

One actuator only (a platform with several TMDs is refused with a one-line ValueError).

Representative of Zribi, Almutairi, Abdel-Rohman & Terro, "Nonlinear and robust control
schemes for offshore steel jacket platforms", Nonlinear Dyn. 35 (2004) 61-80: a
Lyapunov-redesign law, not a copy of theirs (the source does not restate it).

V = x^T P0 x with P0 > 0 from the open-loop Lyapunov equation A^T P0 + P0 A = -Q (A is
Hurwitz: the structure with the passive TMD is stable), and w = B^T P0 x::

    u = -k w - rho sat(w / phi)

gives, along x' = A x + B u + D f,

    V' = -x^T Q x - 2 k w^2 - 2 rho w sat(w / phi) + 2 x^T P0 D f.

Split D f = B (G D f) + (I - B G) D f with G = B^+ (:mod:`.sliding`): the matched part
contributes 2 w (G D f), which the switching term dominates outside the layer when
rho > sup |G D f|; the **unmatched** part 2 x^T P0 (I - B G) D f is not dominated by any
choice of u: it is only absorbed by -x^T Q x, so the result is ultimate boundedness, not
rejection. The linear part -k w is a damping injection (Jurdjevic-Quinn): stable for any
k >= 0 and any sector nonlinearity, hence the delay is the only threat. Q is the Bryson
weight of :func:`jacketctl.controllers.linear.bryson_weights`. P0 is large (the modes
are 0.5 % damped, P0 ~ Q / (2 xi w)), so k = 1/R would be a needlessly high gain (measured:
delay margin 1 ms); k is instead the one scalar minimising the H-infinity norm from f to
[floors / y_ref; u / u_ref] over a log grid refined by golden section, with u = -k w
(layer_gain = 0). phi = rho / (layer_gain k): inside the layer the switching term adds
layer_gain times the linear gain.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg as sla

from .base import ControllerLaw, require_one_actuator, state_labels
from .linear import bryson_weights, hinf_norm
from .sliding import matched_projection

__all__ = ["design_nlc"]


def design_nlc(platform, rho: float, y_ref: float = 0.1, u_ref: float = 5e4,
               layer_gain: float = 1.0, name: str = "NLC") -> ControllerLaw:
    """NLC of the module docstring; rho (N) > sup |G D f|; y_ref (m), u_ref (N): Bryson Q, R.
    One actuator only (ValueError for a platform with several TMDs)."""
    require_one_actuator("NLC", platform=platform)
    A, B, D = platform.matrices()
    rho = float(rho)
    if not (np.isfinite(rho) and rho > 0 and layer_gain > 0):
        raise ValueError("rho (N) and layer_gain must be finite and > 0")
    if np.max(np.linalg.eigvals(A).real) >= 0:
        raise ValueError("NLC: the open loop A must be Hurwitz (P0 from its Lyapunov equation)")
    Q, R = bryson_weights(platform, y_ref, u_ref)
    P0 = sla.solve_continuous_lyapunov(A.T, -Q)
    P0 = 0.5 * (P0 + P0.T)
    g = B @ P0  # w = g x
    k = _best_gain(A, B, D, g, platform.output_matrix() / y_ref, 1.0 / u_ref, 1.0 / R)
    phi = rho / (layer_gain * k)
    n = A.shape[0]
    G = matched_projection(B)
    return ControllerLaw(
        name=name, measures=state_labels(n), Cy=np.eye(n), Ac=np.zeros((0, 0)),
        Bc=np.zeros((0, n)), Cc=np.zeros(0), Dc=-k * g, switch_gain=-rho, switch_y=g,
        boundary=phi,
        reference="Lyapunov redesign (damping injection + saturated switching), in the spirit "
        "of Zribi et al., Nonlinear Dyn. 35 (2004)",
        info={"rho": rho, "phi": phi, "k": k, "R": R, "P0": P0, "layer_gain": layer_gain,
              "matched_projection": G.tolist()},
    )


def _best_gain(A, B, D, g, Cz, du, k0) -> float:
    """argmin over k > 0 of ||f -> [Cz x; du u]||_inf with u = -k g x (log grid + golden)."""
    def cost(lk):
        K = -(10.0**lk) * g
        return hinf_norm(A + np.outer(B, K), D, np.vstack([Cz, du * K[None, :]]), rtol=1e-6)

    grid = np.log10(k0) + np.linspace(-8.0, 2.0, 41)
    vals = [cost(v) for v in grid]
    i = int(np.argmin(vals))
    lo, hi = grid[max(i - 1, 0)], grid[min(i + 1, grid.size - 1)]
    r = 0.5 * (np.sqrt(5.0) - 1.0)
    for _ in range(40):  # golden section on [lo, hi]
        a, b = hi - r * (hi - lo), lo + r * (hi - lo)
        if cost(a) < cost(b):
            hi = b
        else:
            lo = a
    return float(10.0 ** (0.5 * (lo + hi)))
