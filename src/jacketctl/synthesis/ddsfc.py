"""Delay-dependent state feedback (DDSFC), Propositions 2 and 3 of the source.

For a given delay ``tau`` (s) and force bound ``mu`` (eq. (5)) find ``K`` (u = K x) with a
certificate of (22): P, Q, R > 0 such that the left side of (22) is negative definite.

Method (spec section 2):

1. Cone complementarity linearisation (CCL) of Proposition 3. The LMIs (26), (27), (30) in
   (Pb, Qb, Rb, Kb, S, Sbar, Lbar, Mbar) are one cvxpy problem, built once; the objective (29)
   ``Tr(Sbar_k S + S_k Sbar + Lbar_k Pb + Pb_k Lbar + Mbar_k Rb + Rb_k Mbar)`` has its
   linearisation point as ``cp.Parameter`` values (DPP), so each iteration only re-solves.
   Iteration 0 is a feasible point of the convex relaxation (linearisation point = I).
2. After each iteration the candidate K = Kb Pb^-1 is tested: (13) pointwise at the iterate
   (numpy) and feasibility of the LMI (22) in (P, Q, R) with K fixed (a second DPP problem,
   K a parameter: P B K is parameter-affine times variable). The first that proves it stops.
3. Before the CCL (``warm_start=True``), the convex sufficient condition
   ``-Pb Rb^-1 Pb <= eps^2 Rb - 2 eps Pb`` (from (Pb - eps Rb) Rb^-1 (Pb - eps Rb) >= 0) is
   tried for a few eps: one solve each, and its K goes through the same (22) test. It
   certifies small delays at once (not tau = 0.08 s on the paper's platform).

Conditioning: the problems are solved in scaled coordinates x = T xs (T diagonal, powers of two
from ``scipy.linalg.matrix_balance``, so exact) with the input scaled by a power of two beta
(u = beta us). Then (22) becomes, with G = T in place of the identity in the mu blocks (the
bound (5) is ||f|| <= mu ||T xs||), an exact congruence of (22): P = T^-1 Ps T^-1 (same for
Q, R), K = beta Ks T^-1. The certificate is mapped back and checked in the original
coordinates by :func:`~jacketctl.synthesis.certificates.check_ddsfc`; ``certified`` is that
check's verdict, whatever the solver's status.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

from ..delay import NotStabilisingError, delay_margin
from .certificates import CertificateCheck, check_ddsfc, check_ddsfc_barred
from .errors import DesignError, InfeasibleError, NotConvergedError

__all__ = [
    "DDSFCDesign",
    "MaxDelayResult",
    "design_ddsfc",
    "max_certified_delay",
    "DesignError",
    "InfeasibleError",
    "NotConvergedError",
]

SOLVERS = ("CLARABEL", "SCS", "MOSEK")
_DELTA = 1e-6  # strictness margin of the LMIs in scaled coordinates
_EPS_GRID = (0.1, 0.178, 0.0562, 0.316, 0.0316)  # eps for the warm start, likeliest first


@dataclass(frozen=True)
class DDSFCDesign:
    """A DDSFC gain with its certificate of (22) in the original variables.

    Attributes
    ----------
    gain : ndarray (n,)
        K (N per unit state), u = K x.
    tau, mu : float
        Design delay (s) and force bound of (5).
    P, Q, R : ndarray (n, n)
        Certificate of (22) for ``gain``.
    check : CertificateCheck
        Independent numpy check of (22) at (P, Q, R, K).
    certified, lmi_max_eig :
        ``check.certified`` and ``check.lmi_max_eig``.
    iterations : int
        CCL iterations after the relaxation's feasible point (0: proved before any).
    proved_by : str
        Which test proved it, e.g. ``"(22) fixed-K LMI"``, ``"(13) at iterate"``,
        ``"(22) fixed-K LMI, eps warm start"``.
    solver : str
    delay_margin_s : float or None
        Exact delay margin (s) of ``gain`` (None: stable for every delay).
    solve_s : float
        Wall time (s) from problem set-up to the certificate verified.
    history : tuple of (iteration, objective, residual)
        CCL objective (29) (linearised) and residual Tr(Sbar S + Lbar Pb + Mbar Rb) - 3 n.
    """

    gain: np.ndarray
    tau: float
    mu: float
    P: np.ndarray
    Q: np.ndarray
    R: np.ndarray
    check: CertificateCheck
    certified: bool
    lmi_max_eig: float
    iterations: int
    proved_by: str
    solver: str
    delay_margin_s: float | None
    solve_s: float
    history: tuple[tuple[int, float, float], ...]


@dataclass(frozen=True)
class MaxDelayResult:
    """Largest design delay (s) certified by :func:`design_ddsfc`, by bisection.

    ``bracket = (lo, hi)``: lo certified (``design`` is its design), hi not (or the upper
    end searched); ``designs`` lists every attempt as (tau, certified, iterations).
    """

    max_certified_tau: float
    bracket: tuple[float, float]
    design: DDSFCDesign | None
    designs: tuple[tuple[float, bool, int], ...]
    tol: float


# ------------------------------------------------------------------ validation
def _validate(A, B, D, tau, mu, max_iter, solver) -> tuple[np.ndarray, ...]:
    try:
        A = np.asarray(A, dtype=float)
        B = np.asarray(B, dtype=float)
        D = np.asarray(D, dtype=float)
    except (TypeError, ValueError):
        raise ValueError("A, B, D must be real numeric arrays") from None
    if A.ndim != 2 or A.shape[0] != A.shape[1] or A.shape[0] == 0:
        raise ValueError(f"A must be a square n x n matrix, got shape {A.shape}")
    n = A.shape[0]
    if B.shape not in ((n,), (n, 1)):
        raise ValueError(f"B must have shape ({n},) or ({n}, 1), got {B.shape}")
    if D.ndim != 2 or D.shape[0] != n:
        raise ValueError(f"D must have shape ({n}, N), got {D.shape}")
    for name, M in (("A", A), ("B", B), ("D", D)):
        if not np.all(np.isfinite(M)):
            raise ValueError(f"{name} must contain only finite numbers")
    for name, v in (("tau", tau), ("mu", mu)):
        if isinstance(v, bool) or not isinstance(v, (int, float, np.floating, np.integer)):
            raise ValueError(f"{name} must be a number, got {v!r}")
        if not math.isfinite(v) or v <= 0:
            raise ValueError(f"{name} must be finite and > 0, got {v!r}")
    if isinstance(max_iter, bool) or not isinstance(max_iter, (int, np.integer)) or max_iter < 1:
        raise ValueError(f"max_iter must be an integer >= 1, got {max_iter!r}")
    if not isinstance(solver, str) or solver.upper() not in SOLVERS:
        raise ValueError(f"solver must be one of {', '.join(SOLVERS)}, got {solver!r}")
    return A, B.ravel(), D


# ------------------------------------------------------------------ scaling
@dataclass(frozen=True)
class _Scaled:
    """x = T xs, u = beta us: As = T^-1 A T, Bs = T^-1 B beta, Ds = T^-1 D, G = T."""

    t: np.ndarray  # diagonal of T (powers of two)
    beta: float
    A: np.ndarray
    B: np.ndarray  # (n, 1)
    D: np.ndarray
    G: np.ndarray

    @classmethod
    def of(cls, A, B, D) -> _Scaled:
        _, (t, _) = sla.matrix_balance(A, permute=False, separate=True)
        t = np.asarray(t, dtype=float)
        Bs = B / t
        # A power of two makes ||Bs|| ~ 1 and is undone without rounding.
        beta = 2.0 ** -round(math.log2(np.linalg.norm(Bs))) if np.any(Bs) else 1.0
        return cls(t, beta, A * t[None, :] / t[:, None], (Bs * beta).reshape(-1, 1),
                   D / t[:, None], np.diag(t))

    def gain(self, Ks: np.ndarray) -> np.ndarray:  # K = beta Ks T^-1
        return self.beta * np.ravel(Ks) / self.t

    def gain_s(self, K: np.ndarray) -> np.ndarray:
        return np.ravel(K) * self.t / self.beta

    def primal(self, Xs: np.ndarray) -> np.ndarray:  # P = T^-1 Ps T^-1
        return Xs / np.outer(self.t, self.t)

    def barred(self, Xs: np.ndarray) -> np.ndarray:  # Pb = P^-1 = T Pbs T
        return Xs * np.outer(self.t, self.t)


def _sym(M):
    return 0.5 * (M + M.T)


def _lmi13_expr(cp, s: _Scaled, Pb, Qb, Rb, Kb, tau, mu: float, S44):
    """(13) (or (26)) in scaled barred variables, with ``S44`` in the (4, 4) block."""
    n, N = s.D.shape
    Z = np.zeros
    BK = s.B @ Kb
    return cp.bmat([
        [s.A @ Pb + Pb @ s.A.T + Qb - Rb, BK + Rb, s.D, tau * Pb @ s.A.T, mu * Pb @ s.G.T],
        [(BK + Rb).T, -Qb - Rb, Z((n, N)), tau * BK.T, Z((n, n))],
        [s.D.T, Z((N, n)), -np.eye(N), tau * s.D.T, Z((N, n))],
        [tau * s.A @ Pb, tau * BK, tau * s.D, S44, Z((n, n))],
        [mu * s.G @ Pb, Z((n, n)), Z((n, N)), Z((n, n)), -np.eye(n)],
    ])


def _solve(cp, prob, solver: str) -> bool:
    """Solve; True if the solver returned a point (its status is not trusted further)."""
    try:
        prob.solve(solver=solver)
    except cp.SolverError:
        return False
    return prob.status in ("optimal", "optimal_inaccurate")


class _FixedKTest:
    """Feasibility of (22) in (P, Q, R) for a fixed K (scaled coordinates), built once."""

    def __init__(self, cp, s: _Scaled, tau: float, mu: float, solver: str) -> None:
        n, N = s.D.shape
        I, Z = np.eye(n), np.zeros
        self.cp, self.s, self.solver = cp, s, solver
        self.P, self.Q, self.R = (cp.Variable((n, n), symmetric=True) for _ in range(3))
        self.K = cp.Parameter((1, n))
        P, Q, R = self.P, self.Q, self.R
        BK = s.B @ self.K
        M = cp.bmat([
            [P @ s.A + s.A.T @ P + Q - R, P @ BK + R, P @ s.D, tau * s.A.T @ R, mu * s.G.T],
            [(P @ BK + R).T, -Q - R, Z((n, N)), tau * BK.T @ R, Z((n, n))],
            [(P @ s.D).T, Z((N, n)), -np.eye(N), tau * s.D.T @ R, Z((N, n))],
            [tau * R @ s.A, tau * R @ BK, tau * R @ s.D, -R, Z((n, n))],
            [mu * s.G, Z((n, n)), Z((n, N)), Z((n, n)), -I],
        ])
        m = M.shape[0]
        self.problem = cp.Problem(cp.Minimize(0), [
            _sym(M) << -_DELTA * np.eye(m), P >> _DELTA * I, Q >> _DELTA * I, R >> _DELTA * I,
        ])

    def __call__(self, Ks: np.ndarray):
        """(P, Q, R) in original coordinates, or None if the solver found no point."""
        self.K.value = np.ravel(Ks).reshape(1, -1)
        if not _solve(self.cp, self.problem, self.solver) or self.P.value is None:
            return None
        return tuple(self.s.primal(_sym(X.value)) for X in (self.P, self.Q, self.R))


class _CCL:
    """The CCL problem of Proposition 3: (26), (27), (30), objective (29) linearised; DPP."""

    def __init__(self, cp, s: _Scaled, tau: float, mu: float, solver: str) -> None:
        n = s.A.shape[0]
        I = np.eye(n)
        self.cp, self.solver, self.n = cp, solver, n
        V = [cp.Variable((n, n), symmetric=True) for _ in range(7)]
        self.Pb, self.Qb, self.Rb, self.S, self.Sbar, self.Lbar, self.Mbar = V
        self.Kb = cp.Variable((1, n))
        M26 = _lmi13_expr(cp, s, self.Pb, self.Qb, self.Rb, self.Kb, tau, mu, -self.S)
        cons = [
            _sym(M26) << -_DELTA * np.eye(M26.shape[0]),                      # (26)
            self.Qb >> _DELTA * I, self.Rb >> _DELTA * I, self.S >> _DELTA * I,
            cp.bmat([[self.Sbar, self.Lbar], [self.Lbar, self.Mbar]]) >> 0,  # (27)
            cp.bmat([[self.Sbar, I], [I, self.S]]) >> 0,                     # (30)
            cp.bmat([[self.Lbar, I], [I, self.Pb]]) >> 0,
            cp.bmat([[self.Mbar, I], [I, self.Rb]]) >> 0,
        ]
        # Linearisation point (S_k, Sbar_k, Pb_k, Lbar_k, Rb_k, Mbar_k) of (29).
        self.lin = [cp.Parameter((n, n), symmetric=True) for _ in range(6)]
        pS, pSbar, pPb, pLbar, pRb, pMbar = self.lin
        obj = cp.sum(
            cp.multiply(pSbar, self.S) + cp.multiply(pS, self.Sbar)
            + cp.multiply(pLbar, self.Pb) + cp.multiply(pPb, self.Lbar)
            + cp.multiply(pMbar, self.Rb) + cp.multiply(pRb, self.Mbar)
        )
        self.problem = cp.Problem(cp.Minimize(obj), cons)
        for p in self.lin:  # iteration 0: Tr(S + Sbar + ...), a point of the relaxation
            p.value = I.copy()

    def step(self) -> bool:
        return _solve(self.cp, self.problem, self.solver) and self.Pb.value is not None

    def relinearise(self) -> None:
        vals = (self.S, self.Sbar, self.Pb, self.Lbar, self.Rb, self.Mbar)
        for p, v in zip(self.lin, vals, strict=True):
            p.value = _sym(v.value)

    def residual(self) -> float:
        return float(
            np.trace(self.Sbar.value @ self.S.value) + np.trace(self.Lbar.value @ self.Pb.value)
            + np.trace(self.Mbar.value @ self.Rb.value) - 3 * self.n
        )

    def gain_s(self) -> np.ndarray:  # Ks = Kbs Pbs^-1 (row)
        return np.linalg.solve(self.Pb.value.T, self.Kb.value.ravel())


class _EpsWarmStart:
    """(13) with -Pb Rb^-1 Pb replaced by its upper bound eps^2 Rb - 2 eps Pb; DPP in eps."""

    def __init__(self, cp, s: _Scaled, tau: float, mu: float, solver: str) -> None:
        n = s.A.shape[0]
        I = np.eye(n)
        self.cp, self.solver = cp, solver
        self.Pb, self.Qb, self.Rb = (cp.Variable((n, n), symmetric=True) for _ in range(3))
        self.Kb = cp.Variable((1, n))
        self.eps = cp.Parameter(nonneg=True)
        self.eps2 = cp.Parameter(nonneg=True)  # eps^2 as its own parameter keeps DPP
        M = _lmi13_expr(cp, s, self.Pb, self.Qb, self.Rb, self.Kb, tau, mu,
                        self.eps2 * self.Rb - 2 * self.eps * self.Pb)
        self.problem = cp.Problem(cp.Minimize(0), [
            _sym(M) << -_DELTA * np.eye(M.shape[0]),
            self.Pb >> _DELTA * I, self.Qb >> _DELTA * I, self.Rb >> _DELTA * I,
        ])

    def __call__(self, eps: float) -> np.ndarray | None:
        self.eps.value, self.eps2.value = eps, eps * eps
        if not _solve(self.cp, self.problem, self.solver) or self.Pb.value is None:
            return None
        return np.linalg.solve(self.Pb.value.T, self.Kb.value.ravel())


# ------------------------------------------------------------------ design
def design_ddsfc(
    A,
    B,
    D,
    tau: float,
    mu: float = 0.8,
    *,
    max_iter: int = 500,
    solver: str = "CLARABEL",
    progress: Callable[[int, float, float], None] | None = None,
    warm_start: bool = True,
) -> DDSFCDesign:
    """DDSFC gain for delay ``tau`` (s) by the CCL of Proposition 3, certified by (22).

    Parameters
    ----------
    A, B, D : arrays (n, n), (n,), (n, N)
        Plant of eq. (3).
    tau : float
        Design delay (s), > 0.
    mu : float
        Bound of eq. (5), > 0.
    max_iter : int
        Maximum CCL iterations after the relaxation's feasible point.
    solver : str
        ``"CLARABEL"`` (default), ``"SCS"`` or ``"MOSEK"``; used for every convex problem.
    progress : callable (iteration, objective, residual) or None
        Called after each CCL iteration (for a progress bar).
    warm_start : bool
        First try the convex sufficient condition (eps^2 Rb - 2 eps Pb) for a few eps.

    Raises
    ------
    ValueError
        Invalid arguments.
    InfeasibleError
        The convex relaxation (26), (27), (30) has no point (no design exists in this class).
    NotConvergedError
        No certificate after ``max_iter`` iterations (carries the best residual).
    """
    A, B, D = _validate(A, B, D, tau, mu, max_iter, solver)
    tau, mu, solver = float(tau), float(mu), solver.upper()
    import cvxpy as cp  # heavy: imported only when a design is asked for

    t0 = time.perf_counter()
    s = _Scaled.of(A, B, D)
    test22 = _FixedKTest(cp, s, tau, mu, solver)

    def certify(K: np.ndarray) -> tuple | None:
        if not np.all(np.isfinite(K)):
            return None
        PQR = test22(s.gain_s(K))
        if PQR is None:
            return None
        chk = check_ddsfc(A, B, D, K, *PQR, tau, mu)
        return (PQR, chk) if chk.certified else None

    def finish(K, PQR, chk, iterations, proved_by, history) -> DDSFCDesign:
        solve_s = time.perf_counter() - t0
        try:
            dm = delay_margin(A, B, K)
        except NotStabilisingError:  # cannot happen for a certified K (Hurwitz is checked)
            dm = 0.0
        return DDSFCDesign(
            gain=np.asarray(K, dtype=float), tau=tau, mu=mu, P=PQR[0], Q=PQR[1], R=PQR[2],
            check=chk, certified=chk.certified, lmi_max_eig=chk.lmi_max_eig,
            iterations=iterations, proved_by=proved_by, solver=solver, delay_margin_s=dm,
            solve_s=solve_s, history=tuple(history),
        )

    if warm_start:
        warm = _EpsWarmStart(cp, s, tau, mu, solver)
        for eps in _EPS_GRID:
            Ks = warm(eps)
            if Ks is None:
                continue
            K = s.gain(Ks)
            got = certify(K)
            if got is not None:
                return finish(K, *got, 0, "(22) fixed-K LMI, eps warm start", [])

    ccl = _CCL(cp, s, tau, mu, solver)
    if not ccl.step():
        raise InfeasibleError(
            f"convex relaxation (26), (27), (30) has no solution at tau = {tau:g} s, "
            f"mu = {mu:g} ({ccl.problem.status})"
        )
    history: list[tuple[int, float, float]] = []
    best = math.inf
    for it in range(max_iter + 1):
        res = ccl.residual()
        best = min(best, res)
        history.append((it, float(ccl.problem.value), res))
        if progress is not None:
            progress(it, float(ccl.problem.value), res)
        Ks = ccl.gain_s()
        K = s.gain(Ks)
        if np.all(np.isfinite(K)):
            # (13) at the iterate: cheap numpy test, in original barred variables.
            Pb = s.barred(_sym(ccl.Pb.value))
            Kb = K @ Pb
            chk13 = check_ddsfc_barred(A, B, D, Pb, s.barred(_sym(ccl.Qb.value)),
                                       s.barred(_sym(ccl.Rb.value)), Kb, tau, mu)
            got = certify(K)  # (22) is still needed: the returned certificate is (22)'s
            if got is not None:
                how = "(13) at iterate" if chk13.certified else "(22) fixed-K LMI"
                return finish(K, *got, it, how, history)
        if it == max_iter:
            break
        ccl.relinearise()
        if not ccl.step():
            break
    raise NotConvergedError(
        f"DDSFC not certified at tau = {tau:g} s after {len(history) - 1} CCL iterations "
        f"(best residual {best:.3g}, {solver})",
        best_residual=best, iterations=len(history) - 1,
    )


def max_certified_delay(
    A,
    B,
    D,
    mu: float = 0.8,
    *,
    tol: float = 1e-3,
    tau_hi: float | None = None,
    max_iter: int = 500,
    solver: str = "CLARABEL",
) -> MaxDelayResult:
    """Largest design delay tau (s) for which :func:`design_ddsfc` certifies, to ``tol`` (s).

    Bisection on [0, tau_hi]. Without ``tau_hi`` the upper end is found first: 0.1 s, doubled
    while it certifies (up to 10 s). A failed design (not certified, not converged,
    infeasible) counts as "no", so each failing attempt costs up to ``max_iter`` CCL
    iterations. The result is only as good as the method: a tau that fails here may still
    admit a certificate.
    """
    A, B, D = _validate(A, B, D, 1.0, mu, max_iter, solver)
    if isinstance(tol, bool) or not isinstance(tol, (int, float)) or not (
        math.isfinite(tol) and tol > 0
    ):
        raise ValueError(f"tol must be a finite number > 0 (s), got {tol!r}")
    if tau_hi is not None and (
        isinstance(tau_hi, bool) or not isinstance(tau_hi, (int, float))
        or not math.isfinite(tau_hi) or tau_hi <= 0
    ):
        raise ValueError(f"tau_hi must be a finite number > 0 (s) or None, got {tau_hi!r}")
    attempts: list[tuple[float, bool, int]] = []

    def attempt(tau: float) -> DDSFCDesign | None:
        try:
            d = design_ddsfc(A, B, D, tau, mu, max_iter=max_iter, solver=solver)
        except NotConvergedError as e:
            attempts.append((tau, False, e.iterations))
            return None
        except DesignError:
            attempts.append((tau, False, 0))
            return None
        attempts.append((tau, d.certified, d.iterations))
        return d if d.certified else None

    lo, best = 0.0, None
    if tau_hi is None:
        hi = 0.1
        while (d := attempt(hi)) is not None and hi < 10.0:
            lo, best, hi = hi, d, 2.0 * hi
    else:
        hi = float(tau_hi)
    while hi - lo > tol:
        mid = 0.5 * (lo + hi)
        d = attempt(mid)
        if d is not None:
            lo, best = mid, d
        else:
            hi = mid
    return MaxDelayResult(max_certified_tau=lo, bracket=(lo, hi), design=best,
                          designs=tuple(attempts), tol=float(tol))
