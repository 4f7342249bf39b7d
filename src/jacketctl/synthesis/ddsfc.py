"""Delay-dependent state feedback (DDSFC), Propositions 2 and 3 of the source.

For a given delay ``tau`` (s) and force bound ``mu`` (eq. (5)) find ``K`` (u = K x) with a
certificate of (22): P, Q, R > 0 such that the left side of (22) is negative definite.

Method (spec section 2):

1. Cone complementarity linearisation (CCL) of Proposition 3. The LMIs (26), (27), (30) in
   (Pb, Qb, Rb, Kb, S, Sbar, Lbar, Mbar) are fixed for a given tau; only the objective (29)
   ``Tr(Sbar_k S + S_k Sbar + Lbar_k Pb + Pb_k Lbar + Mbar_k Rb + Rb_k Mbar)`` changes. By
   default (``ccl_solver="SCS"``) the cone program is compiled once into one SCS workspace and
   each iteration only updates c and re-solves warm-started (no refactorisation, ~7 ms);
   ``ccl_solver="CLARABEL"`` solves the same problem built once in cvxpy (DPP parameters).
   Iteration 0 is a feasible point of the convex relaxation (linearisation point = I). The
   linearisation point is over-relaxed, x_k + w (x_k - x_{k-1}) (``relax``, w = 0.6), kept
   only while every matrix stays positive definite and damped when it stops helping.
2. Stopping tests on the candidate K = Kb Pb^-1: (13) pointwise at the iterate (numpy, every
   iteration; the congruence then gives a (22) certificate without a solve), and (22) in
   (P, Q, R) with K fixed, as the phase-I problem min t s.t. (22) <= t I solved by the
   accurate ``solver`` (Clarabel). t* < 0 iff (22) is feasible, and t* falls smoothly along
   the CCL, so the (22) test runs where the trend of t* predicts it turns negative (a handful
   of solves instead of one per iteration; ``test_every=1`` tests every iteration).
3. Optionally (``warm_start=True``), before the CCL, the convex sufficient condition
   ``-Pb Rb^-1 Pb <= eps^2 Rb - 2 eps Pb`` (from (Pb - eps Rb) Rb^-1 (Pb - eps Rb) >= 0) is
   tried for a few eps. Off by default: on the paper's platform the relaxation's point already
   certifies the delays it certifies (0.03, 0.05 s), and at 0.08 s it costs 5 solves for
   nothing.

Whatever proposes K, ``certified`` is the verdict of the numpy check of (22).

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
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sps
import scs

from ..analysis.margin import NotStabilisingError, delay_margin
from ..io.quiet import solver_output_to_stderr
from ..io.shapes import gain_array, gain_from_barred
from ..model.platform import Platform
from ._bisect import bisect_largest
from ._inputs import plant_arrays, plant_of
from .certificates import CertificateCheck, check_ddsfc, check_ddsfc_barred
from .designs import LoopDesign
from .errors import DesignError, InfeasibleError, NotConvergedError, SoundnessError
from .lmi import pow2_input_scale

__all__ = [
    "DDSFCDesign",
    "METHODS",
    "MaxDelayResult",
    "design_ddsfc",
    "max_certified_delay",
    "DesignError",
    "InfeasibleError",
    "NotConvergedError",
]

SOLVERS = ("CLARABEL", "SCS", "MOSEK")
#: Design methods of :func:`design_ddsfc`: "ccl" the paper's CCL from the convex relaxation
#: (the default, what ``reproduce`` uses); "eps-start" first the convex eps condition (one
#: solve per eps, certified by the numpy check of (22)), then the same CCL if none certifies.
METHODS = ("ccl", "eps-start")
_DELTA = 1e-6  # strictness margin of the LMIs in scaled coordinates
_EPS_GRID = (0.1, 0.178, 0.0562, 0.316, 0.0316)  # eps for the warm start, likeliest first


@dataclass(frozen=True)
class DDSFCDesign(LoopDesign):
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
    ccl_solver : str
        Solver of the CCL steps (``solver`` is the one of the (22) certificate).
    method : str
        Design method (one of ``METHODS``), as asked.
    platform : Platform or None
        The platform designed for (``design_ddsfc(platform, tau=...)``); None for bare
        matrices.

    ``design.loop()`` is the :class:`jacketctl.ClosedLoop` of ``gain`` at the design delay
    (``design.loop(tau)`` at another delay, s).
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
    ccl_solver: str = ""
    method: str = "ccl"
    platform: Platform | None = field(default=None, repr=False, compare=False)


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
    A, B, D = plant_arrays(A, B, D, actuators=True)
    for name, v in (("tau", tau), ("mu", mu)):
        if isinstance(v, bool) or not isinstance(v, (int, float, np.floating, np.integer)):
            raise ValueError(f"{name} must be a number, got {v!r}")
        if not math.isfinite(v) or v <= 0:
            raise ValueError(f"{name} must be finite and > 0, got {v!r}")
    if isinstance(max_iter, bool) or not isinstance(max_iter, (int, np.integer)) or max_iter < 1:
        raise ValueError(f"max_iter must be an integer >= 1, got {max_iter!r}")
    if not isinstance(solver, str) or solver.upper() not in SOLVERS:
        raise ValueError(f"solver must be one of {', '.join(SOLVERS)}, got {solver!r}")
    return A, B, D


# ------------------------------------------------------------------ scaling
@dataclass(frozen=True)
class _Scaled:
    """x = T xs, u = beta us: As = T^-1 A T, Bs = T^-1 B beta, Ds = T^-1 D, G = T (m
    actuators: u_j = beta_j us_j, one power of two per actuator)."""

    t: np.ndarray  # diagonal of T (powers of two)
    beta: float | np.ndarray  # (m,) for m actuators
    A: np.ndarray
    B: np.ndarray  # (n, m); (n, 1) for one actuator
    D: np.ndarray
    G: np.ndarray

    @classmethod
    def of(cls, A, B, D) -> _Scaled:
        _, (t, _) = sla.matrix_balance(A, permute=False, separate=True)
        t = np.asarray(t, dtype=float)
        As, Ds = A * t[None, :] / t[:, None], D / t[:, None]
        if B.ndim == 2:  # m actuators: each column scaled alone
            Bs = B / t[:, None]
            beta = pow2_input_scale(Bs)
            return cls(t, beta, As, Bs * beta[None, :], Ds, np.diag(t))
        Bs = B / t
        beta = pow2_input_scale(Bs)  # ||Bs beta|| ~ 1, undone without rounding
        return cls(t, beta, As, (Bs * beta).reshape(-1, 1), Ds, np.diag(t))

    @property
    def m(self) -> int:
        """Actuators."""
        return self.B.shape[1]

    def gain(self, Ks: np.ndarray) -> np.ndarray:  # K = beta Ks T^-1
        if self.m > 1:
            return np.reshape(self.beta, (-1, 1)) * np.reshape(Ks, (self.m, -1)) / self.t
        return self.beta * np.ravel(Ks) / self.t

    def gain_s(self, K: np.ndarray) -> np.ndarray:
        if self.m > 1:
            return np.reshape(K, (self.m, -1)) * self.t / np.reshape(self.beta, (-1, 1))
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
        with solver_output_to_stderr():
            prob.solve(solver=solver)
    except cp.SolverError:
        return False
    return prob.status in ("optimal", "optimal_inaccurate")


_LIN_ORDER = ("S", "Sbar", "Pb", "Lbar", "Rb", "Mbar")  # linearisation point of (29)


class _Phase22:
    """(22) in (P, Q, R) for a fixed K (scaled coordinates) as a phase-I problem, built once.

    min t s.t. sym(M22) <= t I, P, Q, R >= delta I. It is always feasible (so the solver never
    has to detect infeasibility, which costs Clarabel 2-3x a solve and ends in NumericalError),
    bounded (the -I blocks of (22) give t >= -1), and t* < 0 iff (22) is feasible: t* is both
    the test and a smooth measure of how far K is from certifiable, used to schedule tests.
    """

    def __init__(self, cp, s: _Scaled, tau: float, mu: float, solver: str) -> None:
        n, N = s.D.shape
        I, Z = np.eye(n), np.zeros
        self.cp, self.s, self.solver = cp, s, solver
        self.P, self.Q, self.R = (cp.Variable((n, n), symmetric=True) for _ in range(3))
        self.t = cp.Variable()
        self.K = cp.Parameter((s.m, n))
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
        self.problem = cp.Problem(cp.Minimize(self.t), [
            _sym(M) << self.t * np.eye(m), P >> _DELTA * I, Q >> _DELTA * I, R >> _DELTA * I,
        ])

    def __call__(self, Ks: np.ndarray):
        """(t*, (P, Q, R) in original coordinates), or None if the solver found no point."""
        self.K.value = np.ravel(Ks).reshape(self.s.m, -1)
        if not _solve(self.cp, self.problem, self.solver) or self.P.value is None:
            return None
        return float(self.t.value), tuple(self.s.primal(_sym(X.value))
                                          for X in (self.P, self.Q, self.R))


class _CCL:
    """The CCL problem of Proposition 3: (26), (27), (30), objective (29) linearised; DPP.

    Solved through cvxpy by an accurate solver (Clarabel, MOSEK); see :class:`_SCSCCL` for
    the fast path.
    """

    def __init__(self, cp, s: _Scaled, tau: float, mu: float, solver: str) -> None:
        n = s.A.shape[0]
        I = np.eye(n)
        self.cp, self.solver, self.n = cp, solver, n
        V = [cp.Variable((n, n), symmetric=True) for _ in range(7)]
        self.Pb, self.Qb, self.Rb, self.S, self.Sbar, self.Lbar, self.Mbar = V
        self.Kb = cp.Variable((s.m, n))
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
        self.status = ""

    def step(self) -> bool:
        ok = _solve(self.cp, self.problem, self.solver) and self.Pb.value is not None
        self.status = str(self.problem.status)
        return ok

    def set_lin(self, lin) -> None:
        for p, v in zip(self.lin, lin, strict=True):
            p.value = v

    def values(self) -> dict:
        names = ("Pb", "Qb", "Rb", "S", "Sbar", "Lbar", "Mbar")
        out = {k: _sym(getattr(self, k).value) for k in names}
        out["Kb"] = gain_array(self.Kb.value)
        out["objective"] = float(self.problem.value)
        return out


def _svec_index(m: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """SCS's PSD vectorisation: lower triangle column by column, off-diagonals x sqrt 2."""
    cols, rows = np.triu_indices(m)  # (j, i) with i >= j, j-major: column-wise lower part
    w = np.where(rows == cols, 1.0, math.sqrt(2.0))
    return rows, cols, w


class _SCSCCL:
    """The same CCL problem as :class:`_CCL`, compiled once into one SCS workspace.

    Between CCL iterations only the objective's c changes (constraints (26), (27), (30) are
    fixed for a given tau), so ``scs.SCS(...).update(c=...)`` re-solves without a new
    factorisation, warm-started from the previous (x, y, s). Through cvxpy each solve would
    rebuild the workspace (measured ~90 ms/iteration; this ~7 ms). The iterates are only
    approximate (eps 1e-3): they merely propose K, which is certified separately.

    Variables x: the upper triangles of Pb, Qb, Rb, S, Sbar, Lbar, Mbar, then Kb. The cone
    data are the exact affine maps of the LMIs, built by evaluating them at the unit vectors.
    """

    _NAMES = ("Pb", "Qb", "Rb", "S", "Sbar", "Lbar", "Mbar")

    def __init__(self, s: _Scaled, tau: float, mu: float, *, eps: float = 1e-3,
                 max_iters: int = 5000) -> None:
        n, N = s.D.shape
        self.n, self.ntri, self.m = n, n * (n + 1) // 2, s.m
        self.iu = np.triu_indices(n)
        nv = 7 * self.ntri + s.m * n
        I, Z = np.eye(n), np.zeros

        def lmis(x: np.ndarray) -> list[np.ndarray]:  # each must be PSD (affine in x)
            X = self._unpack(x)
            Pb, Qb, Rb, S, Sb, Lb, Mb = (X[k] for k in self._NAMES)
            BK = s.B @ X["Kb"].reshape(s.m, n)
            M = np.block([
                [s.A @ Pb + Pb @ s.A.T + Qb - Rb, BK + Rb, s.D, tau * Pb @ s.A.T,
                 mu * Pb @ s.G.T],
                [(BK + Rb).T, -Qb - Rb, Z((n, N)), tau * BK.T, Z((n, n))],
                [s.D.T, Z((N, n)), -np.eye(N), tau * s.D.T, Z((N, n))],
                [tau * s.A @ Pb, tau * BK, tau * s.D, -S, Z((n, n))],
                [mu * s.G @ Pb, Z((n, n)), Z((n, N)), Z((n, n)), -np.eye(n)],
            ])
            return [-_sym(M), Qb, Rb, S,                                      # (26)
                    np.block([[Sb, Lb], [Lb, Mb]]),                           # (27)
                    np.block([[Sb, I], [I, S]]), np.block([[Lb, I], [I, Pb]]),  # (30)
                    np.block([[Mb, I], [I, Rb]])]

        shift = (_DELTA, _DELTA, _DELTA, _DELTA, 0.0, 0.0, 0.0, 0.0)  # strict ones
        idx = [_svec_index(F.shape[0]) for F in lmis(np.zeros(nv))]

        def vec(x: np.ndarray) -> np.ndarray:
            return np.concatenate([F[r, c] * w for F, (r, c, w) in zip(lmis(x), idx, strict=True)])

        F0 = lmis(np.zeros(nv))
        b = np.concatenate([(F - d * np.eye(F.shape[0]))[r, c] * w
                            for F, d, (r, c, w) in zip(F0, shift, idx, strict=True)])
        v0 = vec(np.zeros(nv))
        cols = [vec(e) - v0 for e in np.eye(nv)]
        # s = b - A x lies in the PSD cones: A = -(linear part).
        Amat = sps.csc_matrix(-np.column_stack(cols))
        Amat.eliminate_zeros()
        cone = {"s": [F.shape[0] for F in F0]}
        # Off-diagonal entries count twice in <C, X>.
        self._w = (2.0 * np.ones((n, n)) - I)[self.iu]
        self.lin = [I.copy() for _ in range(6)]
        # acceleration_lookback=0: Anderson acceleration made the warm-started sequence
        # slower here (154 vs 137 iterations to a certificate, plain CCL).
        self._solver = scs.SCS({"A": Amat, "b": b, "c": self._c()}, cone, eps_abs=eps,
                               eps_rel=eps, max_iters=max_iters, verbose=False,
                               acceleration_lookback=0)
        self._sol = None
        self.status = ""

    def _unpack(self, x: np.ndarray) -> dict:
        n, m = self.n, self.ntri
        out = {}
        for k, name in enumerate(self._NAMES):
            M = np.zeros((n, n))
            M[self.iu] = x[k * m:(k + 1) * m]
            out[name] = M + M.T - np.diag(np.diag(M))
        out["Kb"] = gain_array(np.array(x[7 * m:], dtype=float).reshape(self.m, n))
        return out

    def _c(self) -> np.ndarray:
        L = dict(zip(_LIN_ORDER, self.lin, strict=True))
        # Objective (29) linearised: coefficient of each variable.
        coef = {"Pb": L["Lbar"], "Rb": L["Mbar"], "S": L["Sbar"], "Sbar": L["S"],
                "Lbar": L["Pb"], "Mbar": L["Rb"]}
        m = self.ntri
        c = np.zeros(7 * m + self.m * self.n)
        for k, name in enumerate(self._NAMES):
            if name in coef:
                c[k * m:(k + 1) * m] = _sym(coef[name])[self.iu] * self._w
        return c

    def set_lin(self, lin) -> None:
        self.lin = [np.asarray(v, dtype=float) for v in lin]
        self._solver.update(c=self._c())

    def step(self) -> bool:
        with solver_output_to_stderr():
            if self._sol is None:
                sol = self._solver.solve()
            else:
                p = self._sol
                sol = self._solver.solve(warm_start=True, x=p["x"], y=p["y"], s=p["s"])
        self.status = str(sol["info"]["status"])
        # "solved (inaccurate)" or an iteration cap still gives a usable candidate; only a
        # certificate of infeasibility/unboundedness means there is no point.
        if "infeasible" in self.status or "unbounded" in self.status or not np.all(
                np.isfinite(sol["x"])):
            return False
        if self._sol is None and not self.status.startswith("solved"):
            return False  # the relaxation's first point must be a real solution
        self._sol = sol
        return True

    def values(self) -> dict:
        out = self._unpack(self._sol["x"])
        out["objective"] = float(self._sol["info"]["pobj"])
        return out


def _residual(v: dict) -> float:
    """CCL residual Tr(Sbar S + Lbar Pb + Mbar Rb) - 3 n (zero exactly when (28) holds)."""
    n = v["Pb"].shape[0]
    return float(np.sum(v["Sbar"] * v["S"]) + np.sum(v["Lbar"] * v["Pb"])
                 + np.sum(v["Mbar"] * v["Rb"]) - 3 * n)


def _is_pd(M: np.ndarray) -> bool:
    try:
        np.linalg.cholesky(M)
    except np.linalg.LinAlgError:
        return False
    return True


class _EpsWarmStart:
    """(13) with -Pb Rb^-1 Pb replaced by its upper bound eps^2 Rb - 2 eps Pb; DPP in eps."""

    def __init__(self, cp, s: _Scaled, tau: float, mu: float, solver: str) -> None:
        n = s.A.shape[0]
        I = np.eye(n)
        self.cp, self.solver = cp, solver
        self.Pb, self.Qb, self.Rb = (cp.Variable((n, n), symmetric=True) for _ in range(3))
        self.Kb = cp.Variable((s.m, n))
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
        return gain_from_barred(self.Pb.value, gain_array(self.Kb.value))


# ------------------------------------------------------------------ design
_TEST_GAP0 = 5     # CCL iterations before the second (22) test
_TEST_GAP_MAX = 20  # longest wait between (22) tests
_TEST_OVERSHOOT = 1.5  # aim past the linear prediction: a late test costs ~1 CCL step, an
#                        early one a whole (22) solve (and t*(k) is convex, so it predicts early)


def design_ddsfc(
    A,
    B=None,
    D=None,
    tau: float | None = None,
    mu: float = 0.8,
    *,
    max_iter: int = 500,
    solver: str = "CLARABEL",
    progress: Callable[[int, float, float], None] | None = None,
    warm_start: bool = False,
    ccl_solver: str | None = "SCS",
    relax: float = 0.6,
    test_every: int | None = None,
    method: str = "ccl",
) -> DDSFCDesign:
    """DDSFC gain for delay ``tau`` (s) by the CCL of Proposition 3, certified by (22).

    Parameters
    ----------
    A, B, D : arrays (n, n), (n,), (n, N)
        Plant of eq. (3); or A a :class:`~jacketctl.model.platform.Platform` with B, D
        omitted (the other arguments by keyword): its matrices, and the design remembers
        it (``design.loop()``).
    tau : float
        Design delay (s), > 0 (required).
    mu : float
        Bound of eq. (5), > 0.
    max_iter : int
        Maximum CCL iterations after the relaxation's feasible point.
    solver : str
        ``"CLARABEL"`` (default), ``"SCS"`` or ``"MOSEK"``: the solver of the (22) certificate
        and of the eps warm start (through cvxpy).
    progress : callable (iteration, objective, residual) or None
        Called after each CCL iteration (for a progress bar).
    warm_start : bool
        First try the convex sufficient condition (eps^2 Rb - 2 eps Pb) for a few eps.
    ccl_solver : str or None
        Solver of the CCL steps. ``"SCS"`` (default): one SCS workspace, only c updated, warm
        started (fast, approximate iterates). ``"CLARABEL"``/``"MOSEK"``: the cvxpy DPP
        problem solved by that solver. ``None``: the cvxpy problem with ``solver``.
    relax : float
        Over-relaxation w of the linearisation point, x_k + w (x_k - x_{k-1}), kept only when
        every matrix stays positive definite; halved whenever a (22) test finds K farther
        from certifiable than the previous one. 0: the plain CCL.
    test_every : int or None
        Run the (22) test every this many iterations. ``None`` (default): adaptively, at the
        iteration where the trend of the test's phase-I value t* predicts it turns negative.
    method : str
        ``"ccl"`` (default): the CCL of Proposition 3 from the relaxation's point.
        ``"eps-start"``: first the convex eps condition for a few eps (as ``warm_start=True``),
        then the same CCL. Whichever proposes K, it is returned only if the numpy check of
        (22) certifies it and its exact delay margin exceeds ``tau``.

    Raises
    ------
    ValueError
        Invalid arguments.
    InfeasibleError
        The convex relaxation (26), (27), (30) has no point (no design exists in this class).
    NotConvergedError
        No certificate after ``max_iter`` iterations (carries the best residual). With the
        adaptive test schedule only the tested iterates (and the last) went through (22).
    """
    A, B, D, platform = plant_of(A, B, D, actuators=True)
    if tau is None:
        raise ValueError("tau: the design delay (s) is required")
    A, B, D = _validate(A, B, D, tau, mu, max_iter, solver)
    tau, mu, solver = float(tau), float(mu), solver.upper()
    if not isinstance(method, str) or method not in METHODS:
        raise ValueError(f"method must be one of {', '.join(METHODS)}, got {method!r}")
    warm_start = warm_start or method == "eps-start"
    if ccl_solver is not None and (not isinstance(ccl_solver, str)
                                   or ccl_solver.upper() not in SOLVERS):
        raise ValueError(f"ccl_solver must be one of {', '.join(SOLVERS)} or None, "
                         f"got {ccl_solver!r}")
    ccl_solver = solver if ccl_solver is None else ccl_solver.upper()
    if isinstance(relax, bool) or not isinstance(relax, (int, float)) or not (
            math.isfinite(relax) and 0 <= relax < 2):
        raise ValueError(f"relax must be a number in [0, 2), got {relax!r}")
    if test_every is not None and (isinstance(test_every, bool)
                                   or not isinstance(test_every, (int, np.integer))
                                   or test_every < 1):
        raise ValueError(f"test_every must be an integer >= 1 or None, got {test_every!r}")
    import cvxpy as cp  # heavy: imported only when a design is asked for

    t0 = time.perf_counter()
    s = _Scaled.of(A, B, D)
    test22 = _Phase22(cp, s, tau, mu, solver)

    def certify(K: np.ndarray) -> tuple[float, tuple | None]:
        """(t*, (PQR, check) or None): the solver proposes, the numpy check decides."""
        if not np.all(np.isfinite(K)):
            return math.inf, None
        got = test22(s.gain_s(K))
        if got is None:
            return math.inf, None
        tstar, PQR = got
        if not tstar < 0:  # (22) infeasible for this K (to the solver's accuracy)
            return tstar, None
        chk = check_ddsfc(A, B, D, K, *PQR, tau, mu)
        return tstar, ((PQR, chk) if chk.certified else None)

    def finish(K, PQR, chk, iterations, proved_by, history) -> DDSFCDesign:
        solve_s = time.perf_counter() - t0
        try:
            dm = delay_margin(A, B, K)
        except NotStabilisingError:  # cannot happen for a certified K (Hurwitz is checked)
            dm = 0.0
        except ValueError as e:  # several actuators without the MIMO margin: no design
            # goes out unchecked against the exact margin
            raise DesignError(f"DDSFC for {np.shape(B)[1]} actuators: its exact delay "
                              f"margin could not be computed ({e})") from None
        if dm is not None and not dm > tau:  # (22) is sufficient: this is a bug, not a design
            raise SoundnessError(
                f"DDSFC certified K at tau = {tau:.6g} s by {proved_by} but its exact delay "
                f"margin is {dm:.6g} s: (22) or its check is unsound (a bug)",
                tau=tau, delay_margin=dm)
        return DDSFCDesign(
            gain=np.asarray(K, dtype=float), tau=tau, mu=mu, P=PQR[0], Q=PQR[1], R=PQR[2],
            check=chk, certified=chk.certified, lmi_max_eig=chk.lmi_max_eig,
            iterations=iterations, proved_by=proved_by, solver=solver, delay_margin_s=dm,
            solve_s=solve_s, history=tuple(history), ccl_solver=ccl_solver,
            method=method, platform=platform,
        )

    if warm_start:
        warm = _EpsWarmStart(cp, s, tau, mu, solver)
        for eps in _EPS_GRID:
            Ks = warm(eps)
            if Ks is None:
                continue
            K = s.gain(Ks)
            _, got = certify(K)
            if got is not None:
                return finish(K, *got, 0, "(22) fixed-K LMI, eps warm start", [])

    ccl = _SCSCCL(s, tau, mu) if ccl_solver == "SCS" else _CCL(cp, s, tau, mu, ccl_solver)
    if not ccl.step():
        raise InfeasibleError(
            f"convex relaxation (26), (27), (30) has no solution at tau = {tau:g} s, "
            f"mu = {mu:g} ({ccl.status})"
        )
    history: list[tuple[int, float, float]] = []
    best = math.inf
    tests: list[tuple[int, float]] = []  # (iteration, t*) of each (22) test
    next_test, w, prev = 0, float(relax), None  # w is fixed: damping it on
    # test outcomes made the CCL sequence depend on the test schedule (measured: 72 vs 149)
    for it in range(max_iter + 1):
        v = ccl.values()
        res = _residual(v)
        best = min(best, res)
        history.append((it, v["objective"], res))
        if progress is not None:
            progress(it, v["objective"], res)
        with np.errstate(all="ignore"):
            Ks = gain_from_barred(v["Pb"], v["Kb"]) if np.all(np.isfinite(v["Pb"])) else None
        K = None if Ks is None else s.gain(Ks)
        if K is not None and np.all(np.isfinite(K)):
            # (13) at the iterate (numpy, every iteration): if it holds, the congruence
            # P = Pb^-1, Q = P Qb P, R = P Rb P is a certificate of (22) without a solve.
            Pb, Qb, Rb = (s.barred(v[k]) for k in ("Pb", "Qb", "Rb"))
            chk13 = check_ddsfc_barred(A, B, D, Pb, Qb, Rb, K @ Pb, tau, mu)
            if chk13.certified:
                P = np.linalg.inv(Pb)
                PQR = (_sym(P), _sym(P @ Qb @ P), _sym(P @ Rb @ P))
                chk = check_ddsfc(A, B, D, K, *PQR, tau, mu)
                if chk.certified:
                    return finish(K, PQR, chk, it, "(13) at iterate", history)
            if it >= next_test or it == max_iter:
                tstar, got = certify(K)
                if got is not None:
                    return finish(K, *got, it, "(22) fixed-K LMI", history)
                next_test = it + _next_gap(tests, it, tstar, test_every)
                tests.append((it, tstar))
        if it == max_iter:
            break
        cur = [v[k] for k in _LIN_ORDER]
        lin = cur
        if w > 0 and prev is not None:
            ext = [c + w * (c - p) for c, p in zip(cur, prev, strict=True)]
            # A linearisation point that is not PD makes (29) unbounded below in that block.
            if all(_is_pd(X) for X in ext):
                lin = ext
        prev = cur
        ccl.set_lin(lin)
        if not ccl.step():
            break
    raise NotConvergedError(
        f"DDSFC not certified at tau = {tau:g} s after {len(history) - 1} CCL iterations "
        f"(best residual {best:.3g}, CCL {ccl_solver}, (22) {solver})",
        best_residual=best, iterations=len(history) - 1,
    )


def _next_gap(tests: list[tuple[int, float]], it: int, tstar: float,
              test_every: int | None) -> int:
    """Iterations until the next (22) test."""
    if test_every is not None:
        return test_every
    if not tests or not math.isfinite(tstar) or not math.isfinite(tests[-1][1]):
        return _TEST_GAP0
    k0, t0 = tests[-1]
    slope = (tstar - t0) / (it - k0)
    if not slope < 0:
        return _TEST_GAP0
    return int(min(_TEST_GAP_MAX, max(1, math.ceil(_TEST_OVERSHOOT * tstar / -slope))))


def max_certified_delay(
    A,
    B,
    D,
    mu: float = 0.8,
    *,
    tol: float = 1e-3,
    tau_hi: float | None = None,
    max_iter: int = 200,
    solver: str = "CLARABEL",
    ccl_solver: str | None = "SCS",
    relax: float = 0.6,
    progress: Callable[[float, bool, int], None] | None = None,
    method: str = "ccl",
) -> MaxDelayResult:
    """Largest design delay tau (s) for which :func:`design_ddsfc` certifies, to ``tol`` (s).

    Bisection on [0, tau_hi]. Without ``tau_hi`` the upper end is found first: 0.1 s, doubled
    while it certifies (up to 10 s). A failed design (not certified, not converged,
    infeasible) counts as "no": "no certificate found within ``max_iter`` CCL iterations".
    Each failing attempt costs all ``max_iter`` iterations, hence the default of 200 here
    (tau = 0.08 s needs ~70). The result is only as good as the method: a tau that fails
    here may still admit a certificate. ``progress(tau, certified, iterations)`` is called
    after each attempt (one bisection step). ``method``: as in :func:`design_ddsfc`.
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
        d = _attempt(tau)
        if progress is not None:
            progress(*attempts[-1])
        return d

    def _attempt(tau: float) -> DDSFCDesign | None:
        try:
            d = design_ddsfc(A, B, D, tau, mu, max_iter=max_iter, solver=solver,
                             ccl_solver=ccl_solver, relax=relax, method=method)
        except NotConvergedError as e:
            attempts.append((tau, False, e.iterations))
            return None
        except DesignError:
            attempts.append((tau, False, 0))
            return None
        attempts.append((tau, d.certified, d.iterations))
        return d if d.certified else None

    lo, hi, best = bisect_largest(attempt, None if tau_hi is None else float(tau_hi), tol,
                                  start=0.1, cap=10.0)
    return MaxDelayResult(max_certified_tau=lo, bracket=(lo, hi), design=best,
                          designs=tuple(attempts), tol=float(tol))
