"""Delay-dependent stability conditions of the Jensen / Wirtinger / Bessel-Legendre hierarchy,
as numpy matrices, with independent certificate checks (numpy only, no cvxpy).

System (eq. (3) with u = K x applied after the constant delay tau, s)::

    x'(t) = A x(t) + Ad x(t - tau) + D f,   Ad = B K,   ||f|| <= mu ||x(t)||     (eq. (5))

Lyapunov-Krasovskii functional of order N = 0, 1, 2 (Seuret & Gouaisbaut, "Hierarchy of LMI
conditions for the stability analysis of time-delay systems", Syst. Control Lett. 81 (2015);
N = 1 is the functional of "Wirtinger-based integral inequality: application to time-delay
systems", Automatica 49 (2013); N = 0 is the functional (15)-(17) of the source)::

    V = xi^T P xi + int_{t-tau}^t x^T Q x ds + tau int_{-tau}^0 int_{t+th}^t x'^T R x' ds dth,
    xi = [x(t); tau v_0; ...; tau v_{N-1}],   v_k = (1/tau) int_{t-tau}^t p_k(s) x(s) ds,

with p_k the shifted Legendre polynomials on [t - tau, t] (p_0 = 1, p_1 = 2 r - 1,
p_2 = 6 r^2 - 6 r + 1, r = (s - t + tau) / tau in [0, 1]). P is (N + 1) n square.

Integral inequality (Bessel's inequality for x' in the Legendre basis; N = 0 is Jensen's (7),
N = 1 the Wirtinger-based one, N = 2 the second-order Bessel-Legendre one)::

    tau int_{t-tau}^t x'^T R x' ds >= sum_{k=0}^{N} (2 k + 1) c_k^T R c_k,
    c_0 = x - x_h,  c_1 = x + x_h - 2 v_0,  c_2 = x - x_h - 6 v_1          (x_h = x(t - tau))

(integration by parts of c_k = int p_k x' ds: p_k(1) = 1, p_k(0) = (-1)^k, p_1' = 2,
p_2' = 6 p_1). The derivatives of the integral states are (tau v_0)' = x - x_h and
(tau v_1)' = x + x_h - 2 v_0. With zeta = [x; x_h; v_0; ...; v_{N-1}; f] and the S-procedure
term mu^2 |x|^2 - |f|^2 >= 0 added with multiplier 1 (exactly as in (22); the LMI is
homogeneous in (P, Q, R), so a free multiplier would add nothing), V' + mu^2 |x|^2 - |f|^2
<= zeta^T Phi zeta with Phi = Psi + tau^2 F0^T R F0 + mu^2 E_x^T E_x and, by two Schur
complements, Phi < 0 iff the matrix M below is negative definite. Blocks of M, in the order
[x, x_h, v_0, ..., v_{N-1}, f, r, m] (r: Schur block of tau^2 x'^T R x', m: of mu^2 |x|^2)::

    Psi = He(S) + diag(Q, -Q, 0, ...) - sum_k (2 k + 1) c_k^T R c_k - E_f^T E_f
    S (row block = part of xi, times P):   (written for N = 2; drop index 2 for N = 1)
        row x   : P00 (A x + Ad x_h + D f) + P01 (x - x_h) + P02 (x + x_h - 2 v_0)
        row v_0 : tau [P10 (A x + Ad x_h + D f) + P11 (x - x_h) + P12 (x + x_h - 2 v_0)]
        row v_1 : tau [P20 (A x + Ad x_h + D f) + P21 (x - x_h) + P22 (x + x_h - 2 v_0)]
    column r : tau [A^T R; Ad^T R; 0; ...; D^T R],  (r, r) = -R
    column m : mu [I; 0; ...],                      (m, m) = -I

For N = 0 this is exactly (22) (:func:`jacketctl.synthesis.certificates.lmi22`, same block
order). Every condition is sufficient; at fixed K the feasible delays grow with N (a point
of order N gives one of order N + 1: pad P with a small multiple of I in the new block,
the new term -(2N + 3) c_{N+1}^T R c_{N+1} is <= 0).

``mu = 0`` means f = 0: the f block row/column is dropped (with it kept, the LMI at mu = 0
certifies the same delays, by scaling (P, Q, R) down, but less well conditioned). It is the
condition to compare with the exact delay margin on the same footing.

Checks (:func:`check_condition`) follow :mod:`.certificates`: P, Q, R positive definite
(smallest eigenvalue above 1e-12 of the largest), max eig of the symmetrised M below
-1e-8 ||M||_2, A + B K Hurwitz; ``certified`` only when all hold.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .certificates import MARGIN_RTOL, PD_RTOL, CertificateCheck

__all__ = [
    "CONDITIONS",
    "ORDER",
    "condition_order",
    "lkf_lmi",
    "check_condition",
    "block_layout",
    "BlockLayout",
]

#: Conditions, weakest first; the value is the order N of the functional and inequality.
ORDER: dict[str, int] = {"jensen": 0, "wirtinger": 1, "bessel-legendre": 2}
CONDITIONS: tuple[str, ...] = tuple(ORDER)

# Coefficients of c_k on the blocks (x, x_h, v_0, v_1): see the module docstring.
_C = ((1.0, -1.0, 0.0, 0.0), (1.0, 1.0, -2.0, 0.0), (1.0, -1.0, 0.0, -6.0))


def condition_order(condition: str) -> int:
    """Order N of ``condition`` ('jensen' 0, 'wirtinger' 1, 'bessel-legendre' 2)."""
    if not isinstance(condition, str) or condition.lower() not in ORDER:
        raise ValueError(f"condition must be one of {', '.join(CONDITIONS)}, got {condition!r}")
    return ORDER[condition.lower()]


@dataclass(frozen=True)
class BlockLayout:
    """Row/column slices of the blocks of M (see the module docstring)."""

    n: int
    order: int
    n_f: int  # columns of D kept (0 when mu = 0)

    def _start(self, name: str) -> int:
        n, N = self.n, self.order
        pos = {"x": 0, "xh": n}
        for k in range(N):
            pos[f"v{k}"] = (2 + k) * n
        pos["f"] = (2 + N) * n
        pos["r"] = (2 + N) * n + self.n_f
        pos["m"] = (3 + N) * n + self.n_f
        return pos[name]

    def sl(self, name: str) -> slice:
        a = self._start(name)
        return slice(a, a + (self.n_f if name == "f" else self.n))

    @property
    def size(self) -> int:
        return (4 + self.order) * self.n + self.n_f

    @property
    def p_size(self) -> int:
        return (1 + self.order) * self.n


def block_layout(condition: str, n: int, n_f: int, mu: float) -> BlockLayout:
    """Block layout of M for ``condition`` with n states and n_f force channels."""
    return BlockLayout(n, condition_order(condition), n_f if mu > 0 else 0)


def _arrays(A, B, D, K):
    """A (n, n), B (n, m), D (n, N), K (m, n) (m = 1: B (n,) and K (n,) as a column/row)."""
    A = np.asarray(A, dtype=float)
    n = A.shape[0]
    B = np.asarray(B, dtype=float)
    B = B.reshape(n, 1) if B.ndim < 2 else B.reshape(n, -1)
    D = np.asarray(D, dtype=float).reshape(n, -1)
    K = np.asarray(K, dtype=float).reshape(B.shape[1], n)
    return A, B, D, K


def lkf_lmi(condition: str, A, B, D, K, P, Q, R, tau: float, mu: float) -> np.ndarray:
    """Left-hand side M of the delay-dependent condition (module docstring), for a fixed K.

    Shapes: A (n, n) 1/s, B (n,), D (n, N), K (n,) (u = K x), P ((order + 1) n square),
    Q, R (n, n); tau (s) >= 0, mu >= 0 (eq. (5); 0 drops the f block). M is symmetric by
    construction; size (4 + order) n + N (N = 0 when mu = 0).
    """
    A, B, D, K = _arrays(A, B, D, K)
    n = A.shape[0]
    L = block_layout(condition, n, D.shape[1], mu)
    N = L.order
    P, Q, R = (np.asarray(X, dtype=float) for X in (P, Q, R))
    if P.shape != (L.p_size, L.p_size):
        raise ValueError(f"P must be {L.p_size} x {L.p_size} for {condition}, got {P.shape}")
    Ad = B @ K
    M = np.zeros((L.size, L.size))
    x, xh, f = L.sl("x"), L.sl("xh"), L.sl("f")
    v = [L.sl(f"v{k}") for k in range(N)]

    def Pb(i: int, j: int) -> np.ndarray:
        return P[i * n:(i + 1) * n, j * n:(j + 1) * n]

    # S: row block i of xi (x for i = 0, tau v_{i-1} otherwise) times P_ij xi'_j, where
    # xi'_0 = A x + Ad x_h + D f, xi'_1 = x - x_h, xi'_2 = x + x_h - 2 v_0.
    S = np.zeros_like(M)
    rows = [x, *v]
    for i, row in enumerate(rows):
        w = 1.0 if i == 0 else tau
        S[row, x] += w * Pb(i, 0) @ A
        S[row, xh] += w * Pb(i, 0) @ Ad
        if L.n_f:
            S[row, f] += w * Pb(i, 0) @ D
        if N >= 1:  # xi'_1 = x - x_h
            S[row, x] += w * Pb(i, 1)
            S[row, xh] -= w * Pb(i, 1)
        if N >= 2:  # xi'_2 = x + x_h - 2 v_0
            S[row, x] += w * Pb(i, 2)
            S[row, xh] += w * Pb(i, 2)
            S[row, v[0]] -= 2.0 * w * Pb(i, 2)
    M += S + S.T
    M[x, x] += Q
    M[xh, xh] -= Q
    # -(2k + 1) c_k^T R c_k, c_k on the blocks (x, x_h, v_0, v_1).
    cols = [x, xh, *v]
    for k in range(N + 1):
        c = _C[k][: 2 + N]
        for a, sa in zip(c, cols, strict=True):
            for b, sb in zip(c, cols, strict=True):
                if a and b:
                    M[sa, sb] -= (2 * k + 1) * a * b * R
    if L.n_f:
        M[f, f] -= np.eye(L.n_f)
    # Schur column of tau^2 x'^T R x', x' = A x + Ad x_h + D f.
    r = L.sl("r")
    M[x, r] = tau * A.T @ R
    M[xh, r] = tau * Ad.T @ R
    if L.n_f:
        M[f, r] = tau * D.T @ R
    M[r, :] = M[:, r].T
    M[r, r] = -R
    # Schur column of mu^2 |x|^2 (S-procedure of (5), multiplier 1 as in (22)).
    m = L.sl("m")
    M[x, m] = mu * np.eye(n)
    M[m, x] = mu * np.eye(n)
    M[m, m] = -np.eye(n)
    return M


def _sym(M: np.ndarray) -> np.ndarray:
    return 0.5 * (M + M.T)


def check_condition(condition: str, A, B, D, K, P, Q, R, tau: float, mu: float, *,
                    margin_rtol: float = MARGIN_RTOL,
                    pd_rtol: float = PD_RTOL) -> CertificateCheck:
    """Independent numpy check of a certificate (P, Q, R) of ``condition`` for the gain K.

    Same tests and tolerances as :func:`jacketctl.synthesis.certificates.check_ddsfc`; for
    ``condition='jensen'`` and mu > 0 the matrix is exactly (22). Never raises on a bad
    certificate (wrong P size, non-finite entries): it reports why it fails.
    """
    condition_order(condition)
    reasons: list[str] = []
    try:
        with np.errstate(all="ignore"):
            M = lkf_lmi(condition, A, B, D, K, P, Q, R, tau, mu)
    except ValueError as e:
        return CertificateCheck(False, float("nan"), float("nan"), {}, float("nan"), (str(e),))
    mats = {"P": np.asarray(P, dtype=float), "Q": np.asarray(Q, dtype=float),
            "R": np.asarray(R, dtype=float)}
    Kv = np.asarray(K, dtype=float)
    Kv = Kv if Kv.ndim == 2 and Kv.shape[0] > 1 else Kv.ravel()
    if not (np.all(np.isfinite(M)) and np.all(np.isfinite(Kv))
            and all(np.all(np.isfinite(X)) for X in mats.values())):
        return CertificateCheck(False, float("nan"), float("nan"), {}, float("nan"),
                                ("certificate has non-finite entries",))
    ev = np.linalg.eigvalsh(_sym(M))
    lmax, norm = float(ev[-1]), float(np.max(np.abs(ev)))
    if not lmax < -margin_rtol * norm:
        reasons.append(f"matrix inequality not strict: max eig {lmax:.3e} >= -{margin_rtol:g} "
                       f"x norm {norm:.3e}")
    mins = {}
    for name, X in mats.items():
        e = np.linalg.eigvalsh(_sym(X))
        mins[name] = float(e[0])
        if not e[0] > pd_rtol * max(abs(e[-1]), np.finfo(float).tiny):
            reasons.append(f"{name} is not positive definite (min eig {e[0]:.3e})")
    A_, B_, _, K_ = _arrays(A, B, np.zeros((np.asarray(A).shape[0], 1)), Kv)
    alpha = float(np.max(np.linalg.eigvals(A_ + B_ @ K_).real))
    if not alpha < 0:
        reasons.append(f"A + B K is not Hurwitz (spectral abscissa {alpha:.3e} 1/s)")
    return CertificateCheck(not reasons, lmi_max_eig=lmax, lmi_norm=norm, min_eigs=mins,
                            closed_loop_abscissa=alpha, reasons=tuple(reasons))
