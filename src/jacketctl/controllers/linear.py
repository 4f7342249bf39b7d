"""Linear state-feedback baselines: passive (u = 0), bare structure, LQR, H-infinity (LMI).

Shapes: A (n, n), B (n,), D (n, N) of eq. (4); gains K (n,) with u = K x (N per state unit).
Several actuators (m > 1 TMDs): B (n, m), gains K (m, n), u (m,); the m = 1 shapes and
results are unchanged.

* :func:`passive`: u = 0 with the TMD attached, the source's "no control" row of Table 1.
* :func:`bare_matrices`: the structure with the TMD removed (KT = CT = 0 in eq. (1), so the
  structure rows no longer see the TMD; the TMD row is left in place but drives nothing).
  A transformation of the platform, simulated with :func:`passive`.
* :func:`design_lqr`: u = K x minimising int x^T Q x + R u^2 dt (continuous ARE,
  scipy); default weights by Bryson's rule on the floor displacements and velocities.
* :func:`design_hinf_sf`: state feedback minimising the H-infinity norm from the wave force
  f (through D) to z = [floor displacements / y_ref; u / u_ref], by the bounded-real-lemma
  LMI (Boyd, El Ghaoui, Feron & Balakrishnan, *LMIs in System and Control Theory*, SIAM
  1994, sec. 7.5): with X > 0, W (1 x n),

      [ A X + X A^T + B W + W^T B^T   D         X Cz^T    W^T du ]
      [ *                             -g I      0         0      ]  < 0,   K = W X^-1,
      [ *                             *         -g I      0      ]
      [ *                             *         *         -g     ]

  which certifies ||T_zf||_inf < g. Checked independently by :func:`hinf_norm`
  (Hamiltonian bisection, Boyd, Balakrishnan & Kabamba, Math. Control Signals Syst. 2
  (1989) 207-219) and by eigenvalues of the LMI at the solution (:func:`check_hinf_sf`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

from ..io.quiet import solver_output_to_stderr
from ..synthesis.designs import LoopDesign
from .base import ControllerLaw, state_feedback

__all__ = [
    "passive",
    "bare_matrices",
    "bryson_weights",
    "coordinate_scales",
    "pole_radius_for",
    "DEFAULT_POLE_RADIUS",
    "design_lqr",
    "hinf_norm",
    "HinfSFDesign",
    "design_hinf_sf",
    "check_hinf_sf",
    "performance_output",
]


def passive(n: int = 6, name: str = "passive", m: int = 1) -> ControllerLaw:
    """u = 0 (the TMDs alone): the source's "no control". n states, m actuators (the gain
    is (n,) zeros for m = 1, (m, n) zeros for m > 1)."""
    m = int(m)
    if m < 1:
        raise ValueError(f"m: expected a number of actuators >= 1, got {m}")
    return state_feedback(np.zeros(n) if m == 1 else np.zeros((m, n)), name=name,
                          reference="Zhang, Hu & Tang (2012), Table 1, 'no control'")


def bare_matrices(platform) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(A, B, D) of the structure with every TMD removed: eq. (1) with KT = CT = 0 for each
    TMD, B = 0 (B (n,) for one TMD, (n, m) for m).

    The state layout is kept (n = 2 N + 2 m) so every tool applies; the TMD coordinates then
    follow the structure without acting on it. The source's modes are mass-normalised
    without the TMD mass, so removing it changes no modal parameter.
    """
    A, B, D = platform.matrices()
    nm = platform.n_modes
    A = A.copy()
    for t, tmd in enumerate(platform.tmds):  # TMD 1 = the scalar fields (m = 1: as before)
        phi = np.asarray(tmd.phi)
        iT = 2 * nm + 2 * t
        for i in range(nm):
            r = 2 * i + 1
            for j in range(nm):  # undo the -KT phi_i phi_j, -CT phi_i phi_j terms
                A[r, 2 * j] += tmd.KT * phi[i] * phi[j]
                A[r, 2 * j + 1] += tmd.CT * phi[i] * phi[j]
            A[r, iT] = 0.0
            A[r, iT + 1] = 0.0
    return A, np.zeros_like(B), D


def performance_output(platform, y_ref: float = 0.1) -> np.ndarray:
    """Cz (n_out, n) = floor displacements / y_ref (1/m scaling)."""
    return platform.output_matrix() / float(y_ref)


def bryson_weights(platform, y_ref: float = 0.1, u_ref: float = 5e4
                   ) -> tuple[np.ndarray, float | np.ndarray]:
    """Q (n, n), R: Bryson's rule, floors within y_ref (m), their velocities within
    w1 y_ref (m/s), each actuator's force within u_ref (N); a 1e-6 identity keeps Q > 0.

    R is the number 1 / u_ref^2 (1/N^2) for one actuator, I_m / u_ref^2 (m, m) for m."""
    C = platform.output_matrix()
    nm = platform.n_modes
    Cv = np.zeros_like(C)
    Cv[:, 1 : 2 * nm : 2] = C[:, 0 : 2 * nm : 2]
    w1 = float(platform.w[0])
    Q = C.T @ C / y_ref**2 + Cv.T @ Cv / (w1 * y_ref) ** 2
    Q = Q + 1e-6 * np.eye(Q.shape[0]) * np.trace(Q) / Q.shape[0]
    m = platform.n_tmds
    if m > 1:
        return Q, np.eye(m) / u_ref**2
    return Q, 1.0 / u_ref**2


def design_lqr(A, B, Q, R, name: str = "LQR") -> ControllerLaw:
    """LQR state feedback u = K x, K = -R^-1 B^T P, P from the continuous ARE.

    Q (n, n) >= 0, R > 0 (1/N^2). B (n,): one actuator, R a number, K (n,). B (n, m),
    m > 1: R a number (R I_m) or a symmetric positive definite (m, m) matrix, K (m, n).
    Raises ValueError for bad weights.
    """
    A = np.asarray(A, dtype=float)
    Bm = np.asarray(B, dtype=float)
    if Bm.ndim == 2 and Bm.shape[1] > 1:
        return _design_lqr_mimo(A, Bm, Q, R, name)
    B = Bm.reshape(-1, 1)
    Q = _check_q(Q, A)
    try:
        R = float(R)
    except (TypeError, ValueError):
        raise ValueError("R: expected a number > 0 for one actuator") from None
    if not (math.isfinite(R) and R > 0):
        raise ValueError("R: expected a number > 0")
    P = sla.solve_continuous_are(A, B, Q, np.array([[R]]))
    K = -(B.T @ P).ravel() / R
    return state_feedback(K, name=name, reference="LQR (continuous ARE), Bryson weights",
                          info={"P": P, "Q": Q, "R": R})


def _check_q(Q, A) -> np.ndarray:
    Q = np.asarray(Q, dtype=float)
    if Q.shape != A.shape or not np.allclose(Q, Q.T) or np.min(np.linalg.eigvalsh(Q)) < 0:
        raise ValueError("Q: expected a symmetric positive semidefinite (n, n) matrix")
    return Q


def _design_lqr_mimo(A, B, Q, R, name: str) -> ControllerLaw:
    """:func:`design_lqr` for B (n, m), m > 1: K = -R^-1 B^T P (m, n)."""
    n, m = B.shape
    if A.shape != (n, n):
        raise ValueError(f"B: expected {A.shape[0]} rows, got shape {B.shape}")
    Q = _check_q(Q, A)
    try:
        Rm = np.asarray(R, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"R: expected a number > 0 or an ({m}, {m}) matrix") from None
    if Rm.ndim == 0:
        Rm = float(Rm) * np.eye(m)
    if Rm.shape != (m, m) or not np.all(np.isfinite(Rm)) or not np.allclose(Rm, Rm.T) \
            or np.min(np.linalg.eigvalsh(Rm)) <= 0:
        raise ValueError(f"R: expected a number > 0 or a symmetric positive definite "
                         f"({m}, {m}) matrix for {m} actuators")
    P = sla.solve_continuous_are(A, B, Q, Rm)
    K = -np.linalg.solve(Rm, B.T @ P)
    return state_feedback(K, name=name, reference="LQR (continuous ARE), Bryson weights",
                          info={"P": P, "Q": Q, "R": Rm})


# ----------------------------------------------------------------- H-infinity norm
def hinf_norm(A, Bw, Cz, rtol: float = 1e-7) -> float:
    """||Cz (sI - A)^-1 Bw||_inf (no feedthrough) by Hamiltonian bisection.

    gamma > ||G||_inf iff H = [[A, Bw Bw^T / gamma^2], [-Cz^T Cz, -A^T]] has no imaginary
    eigenvalue (A Hurwitz). inf if A is not Hurwitz.
    """
    A = np.asarray(A, dtype=float)
    Bw = np.asarray(Bw, dtype=float).reshape(A.shape[0], -1)
    Cz = np.asarray(Cz, dtype=float).reshape(-1, A.shape[0])
    ev = np.linalg.eigvals(A)
    if np.max(ev.real) >= 0:
        return math.inf
    # Lower bound from frequencies at the poles' imaginary parts and 0.
    ws = np.unique(np.concatenate([[0.0], np.abs(ev.imag)]))
    n = A.shape[0]

    def sv(w):
        G = Cz @ np.linalg.solve(1j * w * np.eye(n) - A, Bw)
        return float(np.linalg.svd(G, compute_uv=False)[0])

    lo = max(sv(w) for w in ws)
    if lo == 0.0:
        return 0.0

    def above(g):
        H = np.block([[A, Bw @ Bw.T / g**2], [-Cz.T @ Cz, -A.T]])
        e = np.linalg.eigvals(H)
        im = e[np.abs(e.real) <= 1e-6 * np.maximum(1.0, np.abs(e))]
        # A candidate counts only if sigma_max there really reaches g (then it is a
        # crossing frequency, and it also improves the lower bound).
        best = max((sv(abs(w.imag)) for w in im), default=0.0)
        return best < g * (1.0 - 1e-9), best

    hi = 2.0 * lo
    for _ in range(200):
        ok, better = above(hi)
        if ok:
            break
        lo = max(lo, better)
        hi *= 2.0
    else:  # pragma: no cover - sigma_max unbounded on the candidates
        return math.inf
    while hi - lo > rtol * hi:
        mid = 0.5 * (lo + hi)
        ok, better = above(mid)
        if ok:
            hi = mid
        else:
            lo = max(mid, better) if better > mid else mid
    return hi


# ----------------------------------------------------------------- H-infinity SF
@dataclass(frozen=True, eq=False)
class HinfSFDesign(LoopDesign):
    """H-infinity state feedback. gamma: the LMI's bound (the solver's optimum, or up to
    1e-3 above it when only that bound passes the numpy check); hinf: the closed loop's norm
    by :func:`hinf_norm`; X, W: the certificate (K = W X^-1); controller: the law.
    ``design.loop(tau, platform)``: the :class:`jacketctl.ClosedLoop` of the gain (designed
    from matrices: the platform is given there)."""

    controller: ControllerLaw
    gain: np.ndarray
    gamma: float
    hinf: float
    X: np.ndarray
    W: np.ndarray
    lmi_max_eig: float
    certified: bool
    Cz: np.ndarray
    du: float


def _lmi_hinf_sf(A, B, D, Cz, du, X, W, g):
    """The bounded-real LMI of the module docstring; B (n,) or (n, m), W (n,) or (m, n),
    du a number or (m,) per-input scales (the diagonal of du I_m in z)."""
    n = A.shape[0]
    nw = D.shape[1]
    nz = Cz.shape[0]
    Bc = B.reshape(n, -1)
    m = Bc.shape[1]
    Wr = np.asarray(W).reshape(m, n)
    dW = np.reshape(du, (-1, 1)) * Wr  # row i scaled by du_i
    F = A @ X + X @ A.T + Bc @ Wr + Wr.T @ Bc.T
    return np.block([
        [F, D, X @ Cz.T, dW.T],
        [D.T, -g * np.eye(nw), np.zeros((nw, nz)), np.zeros((nw, m))],
        [Cz @ X, np.zeros((nz, nw)), -g * np.eye(nz), np.zeros((nz, m))],
        [dW, np.zeros((m, nw)), np.zeros((m, nz)), -g * np.eye(m)],
    ])


def check_hinf_sf(A, B, D, Cz, du, X, W, gamma, margin_rtol: float = 1e-8
                  ) -> tuple[bool, float]:
    """numpy check of the LMI at (X, W, gamma): (certified, max eig of the LMI).

    Evaluated after the congruence x = T xs, u = c us of :func:`coordinate_scales` (definiteness is
    invariant under congruence; unscaled, the entries span ~1e10 and the eigenvalue test
    would measure rounding). X (n, n), W (n,) in the original coordinates; m > 1 actuators:
    B (n, m), W (m, n) (one exact power-of-two scale per input, the congruence diag(c)).
    """
    A = np.asarray(A, dtype=float)
    B = _input_matrix(B)
    Cz = np.atleast_2d(np.asarray(Cz, dtype=float))
    T, c = coordinate_scales(A, B, Cz)
    Ti = np.diag(1.0 / np.diag(T))
    Xs = Ti @ np.asarray(X) @ Ti
    if B.ndim == 1:
        Ws = np.asarray(W).reshape(-1) @ Ti / c
        Bs = Ti @ B * c
    else:
        Ws = (np.asarray(W, dtype=float).reshape(B.shape[1], -1) @ Ti) / c[:, None]
        Bs = Ti @ B * c[None, :]
    M = _lmi_hinf_sf(Ti @ A @ T, Bs, Ti @ np.asarray(D), Cz @ T, du * c, Xs, Ws, gamma)
    M = 0.5 * (M + M.T)
    ev = np.linalg.eigvalsh(M)
    evx = np.linalg.eigvalsh(0.5 * (Xs + Xs.T))
    ok = (ev[-1] < -margin_rtol * np.max(np.abs(ev))) and evx[0] > 1e-12 * evx[-1]
    return bool(ok), float(ev[-1])


#: Closed-loop pole radius (rad/s) of the LMI designs for the paper's modes (w2 = 10.9 rad/s).
DEFAULT_POLE_RADIUS = 30.0


def pole_radius_for(A) -> float:
    """The pole-disk radius (rad/s) of the LMI designs for plant ``A`` (n x n):
    :data:`DEFAULT_POLE_RADIUS`, or 1.5 x the fastest open-loop mode |s| when a platform's
    modes reach beyond it (N modes; a disk that excludes an open-loop mode the actuator
    cannot move is infeasible). 30 rad/s for the paper's 2-mode model."""
    fastest = float(np.max(np.abs(np.linalg.eigvals(np.asarray(A, dtype=float)))))
    return max(DEFAULT_POLE_RADIUS, 1.5 * fastest)


def design_hinf_sf(A, B, D, Cz, u_ref: float = 5e4, *,
                   pole_radius: float | str | None = "auto",
                   solver: str = "CLARABEL", name: str = "Hinf-SF") -> HinfSFDesign:
    """H-infinity state feedback from f (through D) to z = [Cz x; u / u_ref] (module doc).

    Cz (nz, n): performance outputs (e.g. :func:`performance_output`); u_ref (N): force
    scale; pole_radius (rad/s): closed-loop poles kept in |s| < pole_radius ("auto":
    :func:`pole_radius_for`; None: no constraint; see the comment in the code). The state
    is rescaled for the solver (x = T xs, T = diag of the inverse row
    norms of Cz's pattern) and the input by a power of two; the certificate is checked in
    the original coordinates. Raises RuntimeError if the solver returns no certified point.

    Several actuators: B (n, m) (m > 1), z = [Cz x; u / u_ref] with u (m,) (each actuator
    weighted by the same u_ref), W (m, n), gain K (m, n); one power-of-two scale per input.
    """
    import cvxpy as cp

    A = np.asarray(A, dtype=float)
    B = _input_matrix(B)
    D = np.asarray(D, dtype=float)
    Cz = np.atleast_2d(np.asarray(Cz, dtype=float))
    n = A.shape[0]
    du = 1.0 / float(u_ref)
    # Scaling: modal coordinates ~ 1e2 when floors ~ 0.1 m; B ~ 3e-3 1/N.
    T, c = coordinate_scales(A, B, Cz)
    Ti = np.diag(1.0 / np.diag(T))
    mimo = B.ndim == 2
    m = B.shape[1] if mimo else 1
    As, Ds, Czs = Ti @ A @ T, Ti @ D, Cz @ T
    Bs = Ti @ B * (c[None, :] if mimo else c)
    X = cp.Variable((n, n), symmetric=True)
    W = cp.Variable((m, n))
    g = cp.Variable()
    Bcol = Bs.reshape(n, m)
    nw, nz = D.shape[1], Cz.shape[0]
    F = As @ X + X @ As.T + Bcol @ W + W.T @ Bcol.T
    dW = np.diag(du * c) @ W if mimo else du * c * W
    M = cp.bmat([
        [F, Ds, X @ Czs.T, dW.T],
        [Ds.T, -g * np.eye(nw), np.zeros((nw, nz)), np.zeros((nw, m))],
        [Czs @ X, np.zeros((nz, nw)), -g * np.eye(nz), np.zeros((nz, m))],
        [dW, np.zeros((m, nw)), np.zeros((m, nz)), -g * np.eye(m)],
    ])
    eps = 1e-6
    m = M.shape[0]
    cons = [0.5 * (M + M.T) << -eps * np.eye(m), X >> eps * np.eye(n)]
    if pole_radius == "auto":
        pole_radius = pole_radius_for(A)
    if pole_radius is not None:
        # Closed-loop poles in the disk |s| < r (Chilali & Gahinet, IEEE TAC 41 (1996)):
        # [[-r X, A X + B W], [*, -r X]] < 0. Without it the optimum is a high-gain, stiff
        # loop (poles ~ 1e4 1/s) that no actuator follows.
        r = float(pole_radius)
        G = As @ X + Bcol @ W
        R = cp.bmat([[-r * X, G], [G.T, -r * X]])
        cons.append(0.5 * (R + R.T) << -eps * np.eye(2 * n))
    prob = cp.Problem(cp.Minimize(g), cons)
    with solver_output_to_stderr():
        prob.solve(solver=solver)
    if X.value is None:
        raise RuntimeError(f"{name}: solver returned no point ({prob.status})")
    Xo = T @ X.value @ T  # back to the original coordinates
    if mimo:
        Wo = (c[:, None] * W.value) @ T
    else:
        Wo = c * W.value.ravel() @ T
    gam = float(g.value)
    ok, lmax = check_hinf_sf(A, B, D, Cz, du, Xo, Wo, gam)
    # The solver's margin (eps, absolute in the scaled coordinates) can be below the check's
    # relative one (1e-8 of the LMI's largest |eigenvalue|): then the same (X, W) certifies
    # a slightly larger bound; report the smallest of these that the numpy check passes.
    for rel in (1e-6, 1e-5, 1e-4, 1e-3):
        if ok:
            break
        ok2, lmax2 = check_hinf_sf(A, B, D, Cz, du, Xo, Wo, gam * (1.0 + rel))
        if ok2:
            ok, lmax, gam = ok2, lmax2, gam * (1.0 + rel)
    K = np.linalg.solve(Xo, Wo.T).T if mimo else np.linalg.solve(Xo, Wo)  # K = W X^-1
    Acl = A + (B @ K if mimo else np.outer(B, K))
    hinf = hinf_norm(Acl, D, np.vstack([Cz, du * np.atleast_2d(K)]))
    ctrl = state_feedback(K, name=name, reference="H-infinity state feedback, bounded-real "
                          "LMI (Boyd et al. 1994, sec. 7.5), f -> [floors/y_ref; u/u_ref]",
                          info={"gamma": gam, "hinf": hinf, "u_ref": float(u_ref)})
    return HinfSFDesign(controller=ctrl, gain=K, gamma=gam, hinf=hinf, X=Xo, W=Wo,
                        lmi_max_eig=lmax, certified=ok and hinf <= gam * (1 + 1e-6), Cz=Cz, du=du)


def _input_matrix(B) -> np.ndarray:
    """B as (n,) for one input ((n,) or (n, 1) given), (n, m) for m > 1 inputs."""
    B = np.asarray(B, dtype=float)
    if B.ndim == 2 and B.shape[1] > 1:
        return B
    return B.reshape(-1)


def coordinate_scales(A, B, Cz) -> tuple[np.ndarray, float | np.ndarray]:
    """State scaling T (diag) and input scale c (power of two) for a well-scaled SDP.

    Displacement-type states (even indices, and the TMD) are scaled so that the largest
    |Cz| entry of their column is 1; velocities by the same factor times the first modal
    frequency estimate sqrt(-A[1, 0]). B (n,): c a float; B (n, m): c (m,), one exact power
    of two per input column (the congruence u = diag(c) us; an all-zero column gets 1).
    """
    n = A.shape[0]
    t = np.ones(n)
    w = math.sqrt(max(abs(A[1, 0]), 1e-6))
    for i in range(0, n, 2):
        col = np.max(np.abs(Cz[:, i])) if Cz.size else 0.0
        if col > 0:
            t[i] = 1.0 / col
    for i in range(1, n, 2):
        t[i] = t[i - 1] * w
    T = np.diag(t)
    B = np.asarray(B, dtype=float)
    if B.ndim == 2:
        Bs = B / t[:, None]
        c = np.array([2.0 ** round(-math.log2(np.max(np.abs(Bs[:, j]))))
                      if np.any(Bs[:, j]) else 1.0 for j in range(B.shape[1])])
        return T, c
    Bs = B / t
    c = 2.0 ** round(-math.log2(np.max(np.abs(Bs))))
    return T, c
