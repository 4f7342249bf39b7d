"""DOFC: full-order H-infinity dynamic output feedback measuring displacements only.

One actuator only (a platform with several TMDs is refused with a one-line ValueError).

Representative of the family of Zhang, Han & Han (J. Sound Vib. 330 (2011)): a dynamic
output-feedback controller from LMIs; not a copy of their design (which the source does
not restate). Generalised plant (shapes: n states, N wave inputs, p measurements)::

    x' = A x + B1 w + B2 u,    w = [f (N); v (p)]   (wave force through D; sensor noise v)
    z  = C1 x + D12 u,         z = [floors / y_ref; u / u_ref]
    y  = C2 x + D21 w,         y = [floor displacements; TMD stroke] + noise * v

Measured: the floor displacements and the TMD stroke zT - xd (a displacement across the
actuator); no velocities. Controller (strictly proper, order n)::

    xc' = Ak xc + Bk y,   u = Ck xc.

Synthesis by the change of variables of Scherer, Gahinet & Chilali (IEEE TAC 42 (1997)
896-911) / Gahinet (Automatica 32 (1996)): with X, Y (n x n) symmetric and Ah, Bh, Ch

    [ A Y + Y A^T + B2 Ch + (.)^T  A + Ah^T                     B1             (C1 Y + D12 Ch)^T ]
    [ *                            X A + A^T X + Bh C2 + (.)^T  X B1 + Bh D21  C1^T              ]
    [ *                            *                            -g I           0                 ]
    [ *                            *                            *              -g I              ]

    < 0,

    [[Y, I], [I, X]] > 0,

plus the disk |s| < r for the closed-loop poles (Chilali & Gahinet 1996) in the same
variables. With M = I, N = I - X Y: Ck = Ch, Bk = N^-1 Bh, Ak = N^-1 (Ah - X A Y - Bh C2 Y
- X B2 Ch). The closed-loop Lyapunov matrix is P = [[X, N], [N^T, -N^T Y]].

Verified in numpy (:func:`check_dofc`): the synthesis LMI at the solution, the closed-loop
bounded-real inequality with the reconstructed P, Hurwitz closed loop, and the closed-loop
H-infinity norm by Hamiltonian bisection.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..io.quiet import solver_output_to_stderr
from ..synthesis.designs import LoopDesign
from .base import ControllerLaw, require_one_actuator
from .linear import coordinate_scales, hinf_norm, pole_radius_for

__all__ = ["DOFCDesign", "design_dofc", "check_dofc", "displacement_outputs"]


def displacement_outputs(platform) -> tuple[np.ndarray, tuple[str, ...]]:
    """C2 (p, n) and names: the floor displacements and the TMD stroke (m). One TMD."""
    require_one_actuator("DOFC", platform=platform)
    C = platform.output_matrix()
    C2 = np.vstack([C, platform.stroke_vector()[None, :]])
    names = tuple(f"{nm} displacement" for nm in platform.floor_names) + ("TMD stroke",)
    return C2, names


@dataclass(frozen=True, eq=False)
class DOFCDesign(LoopDesign):
    """controller: the law; gamma: LMI bound; hinf: closed-loop norm w -> z (bisection);
    certified: every numpy check passed; checks: their details; matrices of the scaled
    certificate (X, Y, Ah, Bh, Ch, T, c); platform: the platform designed for.
    ``design.loop(tau)``: the :class:`jacketctl.ClosedLoop` of the law at delay tau (s)."""

    controller: ControllerLaw
    gamma: float
    hinf: float
    certified: bool
    checks: dict
    certificate: dict
    platform: Any = field(default=None, repr=False, compare=False)


def _plant(A, B, D, C2, Cz, u_ref, noise):
    n = A.shape[0]
    p = C2.shape[0]
    nz = Cz.shape[0]
    B1 = np.hstack([D, np.zeros((n, p))])
    D21 = np.hstack([np.zeros((p, D.shape[1])), noise * np.eye(p)])
    C1 = np.vstack([Cz, np.zeros((1, n))])
    D12 = np.zeros((nz + 1, 1))
    D12[-1, 0] = 1.0 / u_ref
    return B1, D21, C1, D12


def _synthesis_lmi(As, B2, B1, C1, D12, C2, D21, X, Y, Ah, Bh, Ch, g, blk):
    """The synthesis LMI (module docstring); ``blk`` is np.block or cvxpy.bmat."""
    n = As.shape[0]
    nw = B1.shape[1]
    nz = C1.shape[0]
    I = np.eye(n)
    a11 = As @ Y + Y @ As.T + B2 @ Ch + (B2 @ Ch).T
    a22 = X @ As + As.T @ X + Bh @ C2 + (Bh @ C2).T
    return blk([
        [a11, As + Ah.T, B1, (C1 @ Y + D12 @ Ch).T],
        [(As + Ah.T).T, a22, X @ B1 + Bh @ D21, C1.T],
        [B1.T, (X @ B1 + Bh @ D21).T, -g * np.eye(nw), np.zeros((nw, nz))],
        [C1 @ Y + D12 @ Ch, C1, np.zeros((nz, nw)), -g * np.eye(nz)],
    ]), I


def design_dofc(platform, u_ref: float = 5e4, y_ref: float = 0.1, noise: float = 1e-5,
                pole_radius: float | str | None = "auto", solver: str = "CLARABEL",
                name: str = "DOFC") -> DOFCDesign:
    """Full-order H-infinity output feedback on the displacements (module docstring).

    u_ref (N), y_ref (m): the force and floor scales of z; noise (m per unit w): sensor
    noise level relative to the wave input (regularises the estimator); pole_radius
    (rad/s): closed-loop poles in |s| < r ("auto":
    :func:`jacketctl.controllers.linear.pole_radius_for`, 30 rad/s for the paper's modes).
    Raises RuntimeError without a certified point.
    """
    import cvxpy as cp

    require_one_actuator("DOFC", platform=platform)
    A, B, D = platform.matrices()
    C2, names = displacement_outputs(platform)
    Cz = platform.output_matrix() / y_ref
    n = A.shape[0]
    T, c = coordinate_scales(A, B, Cz)
    Ti = np.diag(1.0 / np.diag(T))
    B1, D21, C1, D12 = _plant(A, B, D, C2, Cz, u_ref, noise)
    As, B2s, B1s = Ti @ A @ T, (Ti @ B * c).reshape(-1, 1), Ti @ B1
    C1s, D12s, C2s = C1 @ T, D12 * c, C2 @ T
    p = C2.shape[0]
    X = cp.Variable((n, n), symmetric=True)
    Y = cp.Variable((n, n), symmetric=True)
    Ah = cp.Variable((n, n))
    Bh = cp.Variable((n, p))
    Ch = cp.Variable((1, n))
    g = cp.Variable()
    M, I = _synthesis_lmi(As, B2s, B1s, C1s, D12s, C2s, D21, X, Y, Ah, Bh, Ch, g, cp.bmat)
    eps = 1e-6
    XY = cp.bmat([[Y, I], [I, X]])
    cons = [0.5 * (M + M.T) << -eps * np.eye(M.shape[0]), 0.5 * (XY + XY.T) >> eps * np.eye(2 * n)]
    if pole_radius == "auto":
        pole_radius = pole_radius_for(A)
    if pole_radius is not None:
        r = float(pole_radius)
        Phi = cp.bmat([[As @ Y + B2s @ Ch, As], [Ah, X @ As + Bh @ C2s]])
        R = cp.bmat([[-r * XY, Phi], [Phi.T, -r * XY]])
        cons.append(0.5 * (R + R.T) << -eps * np.eye(4 * n))
    # A small trace term keeps X, Y (hence N = I - X Y) moderate: a well-conditioned
    # controller realisation; it moves g by < 1e-3 relative here (measured).
    prob = cp.Problem(cp.Minimize(g + 1e-6 * (cp.trace(X) + cp.trace(Y))), cons)
    with solver_output_to_stderr():
        prob.solve(solver=solver)
    if X.value is None:
        raise RuntimeError(f"{name}: solver returned no point ({prob.status})")
    Xv, Yv, Ahv, Bhv, Chv = X.value, Y.value, Ah.value, Bh.value, Ch.value
    Xv, Yv = 0.5 * (Xv + Xv.T), 0.5 * (Yv + Yv.T)
    N = np.eye(n) - Xv @ Yv
    Ck = Chv  # M = I
    Bk = np.linalg.solve(N, Bhv)
    Ak = np.linalg.solve(N, Ahv - Xv @ As @ Yv - Bhv @ C2s @ Yv - Xv @ B2s @ Chv)
    ctrl = ControllerLaw(
        name=name, measures=names, Cy=C2, Ac=Ak, Bc=Bk, Cc=c * Ck.ravel(), Dc=np.zeros(p),
        reference="H-infinity dynamic output feedback by LMIs (Scherer, Gahinet & Chilali "
        "1997), family of Zhang, Han & Han, J. Sound Vib. 330 (2011); displacements only",
        info={"u_ref": u_ref, "y_ref": y_ref, "noise": noise, "pole_radius": pole_radius},
    )
    cert = {"X": Xv, "Y": Yv, "Ah": Ahv, "Bh": Bhv, "Ch": Chv, "T": T, "c": c,
            "gamma": float(g.value)}
    ok, checks = check_dofc(platform, ctrl, cert, u_ref=u_ref, y_ref=y_ref, noise=noise)
    return DOFCDesign(controller=ctrl, gamma=float(g.value), hinf=checks["hinf"],
                      certified=ok, checks=checks, certificate=cert, platform=platform)


def check_dofc(platform, ctrl: ControllerLaw, cert: dict, *, u_ref: float, y_ref: float,
               noise: float, margin_rtol: float = 1e-10) -> tuple[bool, dict]:
    """Independent numpy checks of a DOFC design; (all passed, details).

    1. the synthesis LMI at the certificate (scaled coordinates) is negative definite and
       [[Y, I], [I, X]] positive definite;
    2. the closed-loop bounded-real inequality with P = [[X, N], [N^T, -N^T Y]] holds;
    3. the closed loop is Hurwitz and its H-infinity norm w -> z is <= gamma.

    margin_rtol: max eig < -margin_rtol ||M||; ||M|| ~ 1e3..1e4 here (X, Y are large in
    the scaled units) and rounding is ~1e-16 ||M||, so 1e-10 still leaves six orders.
    """
    require_one_actuator("DOFC", platform=platform)
    A, B, D = platform.matrices()
    C2 = ctrl.Cy
    Cz = platform.output_matrix() / y_ref
    n = A.shape[0]
    T, c = cert["T"], cert["c"]
    Ti = np.diag(1.0 / np.diag(T))
    B1, D21, C1, D12 = _plant(A, B, D, C2, Cz, u_ref, noise)
    As, B2s, B1s = Ti @ A @ T, (Ti @ B * c).reshape(-1, 1), Ti @ B1
    C1s, D12s, C2s = C1 @ T, D12 * c, C2 @ T
    X, Y, g = cert["X"], cert["Y"], cert["gamma"]
    M, I = _synthesis_lmi(As, B2s, B1s, C1s, D12s, C2s, D21, X, Y, cert["Ah"], cert["Bh"],
                          cert["Ch"], g, np.block)
    M = 0.5 * (M + M.T)
    ev = np.linalg.eigvalsh(M)
    lmi_ok = ev[-1] < -margin_rtol * np.max(np.abs(ev))
    exy = np.linalg.eigvalsh(np.block([[Y, I], [I, X]]))
    xy_ok = exy[0] > 1e-12 * exy[-1]
    # Closed loop in the scaled plant coordinates (xs = T^-1 x) and controller state.
    Ak, Bk, Cks = ctrl.Ac, ctrl.Bc, ctrl.Cc.reshape(1, -1) / c
    Acl = np.block([[As, B2s @ Cks], [Bk @ C2s, Ak]])
    Bcl = np.vstack([B1s, Bk @ D21])
    Ccl = np.hstack([C1s, D12s @ Cks])
    N = np.eye(n) - X @ Y
    P = np.block([[X, N], [N.T, -N.T @ Y]])
    P = 0.5 * (P + P.T)
    nw, nz = Bcl.shape[1], Ccl.shape[0]
    BRL = np.block([[Acl.T @ P + P @ Acl, P @ Bcl, Ccl.T],
                    [Bcl.T @ P, -g * np.eye(nw), np.zeros((nw, nz))],
                    [Ccl, np.zeros((nz, nw)), -g * np.eye(nz)]])
    eb = np.linalg.eigvalsh(0.5 * (BRL + BRL.T))
    ep = np.linalg.eigvalsh(P)
    brl_ok = eb[-1] < 0 and ep[0] > 0
    eig = np.linalg.eigvals(Acl)
    hurwitz = bool(np.max(eig.real) < 0)
    hinf = hinf_norm(Acl, Bcl, Ccl) if hurwitz else float("inf")
    checks = {"synthesis_lmi_max_eig": float(ev[-1]), "synthesis_lmi_ok": bool(lmi_ok),
              "xy_coupling_ok": bool(xy_ok), "closed_loop_brl_max_eig": float(eb[-1]),
              "closed_loop_P_min_eig": float(ep[0]), "closed_loop_brl_ok": bool(brl_ok),
              "hurwitz": hurwitz, "spectral_abscissa": float(np.max(eig.real)),
              "fastest_pole": float(np.max(np.abs(eig))), "hinf": hinf, "gamma": float(g),
              "hinf_le_gamma": bool(hinf <= g * (1 + 1e-6))}
    ok = lmi_ok and xy_ok and brl_ok and hurwitz and checks["hinf_le_gamma"]
    return bool(ok), checks
