"""Analysis (fixed K) and synthesis with the Jensen / Wirtinger / Bessel-Legendre conditions.

The conditions, their block structure and the independent numpy checks are in
:mod:`.conditions`; this module solves them with cvxpy. Every result returned as
``certified`` has passed :func:`.conditions.check_condition` in the original coordinates.

Analysis (K fixed): M(P, Q, R) < 0 of :mod:`.conditions` is an LMI. It is solved in the
homogeneous form with an S-procedure multiplier lam > 0 (the f and m blocks become -lam I,
the m column mu lam I, i.e. lam (mu^2 |x|^2 - |f|^2)), feasp style:

    minimise t  s.t.  M(P, Q, R, lam) <= t I,  -P <= t I,  -Q <= t I,
                      tr P + tr Q + tr R + lam = 1   (normalisation; M is homogeneous),

t* < 0 iff the condition holds. The certificate is (P, Q, R) / lam, for which M with
multiplier 1 is lam^-1 M(P, Q, R, lam): exactly the matrix the numpy check builds. The
problem is built once per (condition, K, mu) with tau as a cvxpy Parameter (DPP: tau
multiplies variables only), so bisection re-solves without rebuilding. The delay certified
for a fixed K can never reach its exact delay margin (f = 0 is one admissible force, and a
strict certificate proves exponential stability). The search therefore does *not* stop at
the margin: it bisects on [0, 2 x margin] (so its first test is the margin itself), and a
certificate at or beyond the margin raises :class:`.errors.SoundnessError` (a bug in the
condition, its solver form or its check), never a clamped result.

Synthesis (K free): the same functional with the descriptor form of x' and Finsler's lemma.
zeta_e = [x; x_h; v_0..; x'; f] and the constraint 0 = A x + B K x_h - x' + D f are
combined with the multiplier M_F = [e1 Z^T; e2 Z^T; 0; ...; Z^T; 0] (rows x, x_h, v_k, x',
f): Phi_e + He(M_F Gamma) < 0, with Phi_e the LKF bound where tau^2 x'^T R x' is now the
(x', x') block. The congruence diag(W, ..., W, I), W = Z^-1, makes it an LMI in
W (n x n, not symmetric), L = K W, Pbar = W_xi^T P W_xi, Qbar = W^T Q W, Rbar = W^T R W for
fixed scalars (e1, e2): the blocks of He(M_F Gamma) become e_i (A W, B L, -W, D) and the
mu^2 W^T W term is a Schur block mu W. (x', x') = tau^2 Rbar - (W + W^T) < 0 makes W
invertible, K = L W^-1. The scalars run over a small grid (:data:`EPS_GRID`); each
candidate K is then certified by the analysis LMI at the same delay ("fixed-K LMI"), which
is at least as good as the Finsler form it came from (by elimination of x' the Finsler
point gives an analysis point with the same K). The scheme is a local method:
``max_certified_delay`` reports what it finds, with no claim of optimality.

Conditioning: both problems are solved in scaled coordinates x = T xs, T diagonal (powers
of two from ``scipy.linalg.matrix_balance``, exact), u = beta us (beta a power of two); the
mu blocks then carry T (||f|| <= mu ||T xs||). This is an exact congruence of the original
LMI; certificates are mapped back (P = T_xi^-T Ps T_xi^-1, ...) and checked there.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg as sla

from ..analysis.margin import NotStabilisingError, delay_analysis, delay_margin
from ..io.shapes import gain_from_barred
from ._bisect import bisect_largest
from .certificates import CertificateCheck
from .conditions import CONDITIONS, BlockLayout, block_layout, check_condition, condition_order
from .designs import LoopDesign
from .errors import InfeasibleError, NotConvergedError, SoundnessError
from .lmi import (
    SOLVERS,
    check_gain,
    check_number,
    check_plant,
    check_solver,
    pow2_balance,
    pow2_input_scale,
    solve,
)

__all__ = [
    "CONDITIONS",
    "ConditionCertificate",
    "FixedGainDelay",
    "ConditionDesign",
    "DesignDelay",
    "certify_delay",
    "lift_certificate",
    "bisect_certified",
    "OUTCOMES",
    "max_certified_delay_fixed_gain",
    "design_condition",
    "max_certified_delay",
    "EPS_GRID",
    "SOLVERS",
]

#: (e1, e2) Finsler multipliers on x and x_h (the one on x' is 1), in scaled coordinates,
#: likeliest first (measured on the paper's platform).
EPS_GRID: tuple[tuple[float, float], ...] = (
    (3.0, 0.0), (10.0, 0.0), (1.0, 0.0), (3.0, 1.0), (0.3, 0.0), (30.0, 0.0), (1.0, 0.5),
)
_SYN_RADIUS = 1e4  # bound on tr(Pbar) + tr(Qbar) + tr(Rbar) in scaled coordinates
#: Outcome of one attempted delay of a search: a certificate that passed the numpy check;
#: a solver point that is not one (t* >= 0: infeasible to the solver); no point at all (the
#: solver failed); a point the solver calls strict (t* < 0) that the numpy check rejects
#: (numerical breakdown); a sound certificate past a stability switch of the exact loop
#: (outside the first stability interval, so not counted).
OUTCOMES = ("certified", "not certified", "solver failed", "check failed",
            "beyond a stability switch")
#: Padding factors e tried by :func:`lift_certificate` (new P blocks e P_xx).
_LIFT_PAD = (1e-6, 1e-4, 1e-3, 1e-2, 1e-1)


# ------------------------------------------------------------------ results
@dataclass(frozen=True)
class ConditionCertificate:
    """A certificate (P, Q, R) of ``condition`` for gain K at delay tau, checked in numpy.

    Attributes
    ----------
    condition : str
        'jensen', 'wirtinger' or 'bessel-legendre'.
    gain : ndarray (n,)
        K (N per unit state), u = K x.
    tau, mu : float
        Delay (s) and bound of eq. (5) covered.
    P, Q, R : ndarray
        P is ((order + 1) n) square, Q and R (n, n), original coordinates, multiplier 1.
    check : CertificateCheck
        :func:`.conditions.check_condition` at this point.
    t_opt : float
        The solver's t* (negative when it found a strict point); informative only.
    proved_by : str
        ``"<condition> analysis LMI"`` (this condition's own solve) or, from
        :func:`lift_certificate`, ``"<weaker> certificate lifted to <condition>"``.
    """

    condition: str
    gain: np.ndarray
    tau: float
    mu: float
    P: np.ndarray
    Q: np.ndarray
    R: np.ndarray
    check: CertificateCheck
    t_opt: float
    proved_by: str = ""

    @property
    def certified(self) -> bool:
        return bool(self.check.certified)

    @property
    def lmi_max_eig(self) -> float:
        return float(self.check.lmi_max_eig)


@dataclass(frozen=True)
class FixedGainDelay:
    """Largest delay (s) a condition certifies for a fixed K (analysis LMI, bisection).

    ``bracket = (lo, hi)``: lo certified (``certificate``, None when lo = 0 was never
    certified), hi not (or the upper end searched, when ``status`` is "capped").
    ``attempts``: every (tau, certified); ``outcomes``: the :data:`OUTCOMES` entry of each.
    ``delay_margin_s``: the exact margin of K (None: delay-independent).
    ``status``: "ok" (bracket closed by clean "not certified" answers), "numerical" (a
    certificate, but some attempt failed in the solver or the check: the bracket's upper end
    may be a breakdown, not infeasibility), "none" (nothing certified, every answer clean),
    "failed" (nothing certified and some attempt failed numerically), "capped" (still
    certified at the upper end searched). ``search_hi``: that upper end (s; None: doubling).
    """

    condition: str
    gain: np.ndarray
    mu: float
    max_certified_tau: float
    bracket: tuple[float, float]
    certificate: ConditionCertificate | None
    delay_margin_s: float | None
    attempts: tuple[tuple[float, bool], ...]
    tol: float
    solve_s: float
    status: str = "ok"
    outcomes: tuple[str, ...] = ()
    search_hi: float | None = None


@dataclass(frozen=True)
class ConditionDesign(LoopDesign):
    """A gain designed with ``condition`` at delay ``tau`` (s), with its certificate.

    ``design.loop(platform=...)`` is the :class:`jacketctl.ClosedLoop` of ``gain`` at the
    design delay (the design is made from matrices: the platform is given there).
    """

    condition: str
    gain: np.ndarray
    tau: float
    mu: float
    certificate: ConditionCertificate
    eps: tuple[float, float]
    proved_by: str
    delay_margin_s: float | None
    solve_s: float

    @property
    def certified(self) -> bool:
        return self.certificate.certified


@dataclass(frozen=True)
class DesignDelay:
    """Largest design delay (s) for which :func:`design_condition` certifies, by bisection."""

    condition: str
    mu: float
    max_certified_tau: float
    bracket: tuple[float, float]
    design: ConditionDesign | None
    attempts: tuple[tuple[float, bool], ...] = field(default=())
    tol: float = 1e-3
    solve_s: float = 0.0


def _sym(M):
    return 0.5 * (M + M.T)


# ------------------------------------------------------------------ G-form (cvxpy)
def _selectors(L: BlockLayout, extra_xdot: bool = False) -> dict[str, np.ndarray]:
    """Selector matrices E_name (block rows of zeta) for the cvxpy form of the LMI.

    zeta = [x; x_h; v_0..v_{N-1}; (x' if extra_xdot); f]: the analysis LMI uses the
    columns of :class:`BlockLayout` before r; the Finsler form inserts x' before f.
    """
    n, N, nf = L.n, L.order, L.n_f
    names = ["x", "xh", *[f"v{k}" for k in range(N)]] + (["xd"] if extra_xdot else [])
    mz = len(names) * n + nf
    E: dict[str, np.ndarray] = {}
    for i, nm in enumerate(names):
        X = np.zeros((n, mz))
        X[:, i * n:(i + 1) * n] = np.eye(n)
        E[nm] = X
    Ef = np.zeros((nf, mz))
    Ef[:, len(names) * n:] = np.eye(nf)
    E["f"] = Ef
    return E


def _c_rows(E: dict[str, np.ndarray], N: int) -> list[np.ndarray]:
    """c_k as maps of zeta: c_0 = x - x_h, c_1 = x + x_h - 2 v_0, c_2 = x - x_h - 6 v_1."""
    c = [E["x"] - E["xh"]]
    if N >= 1:
        c.append(E["x"] + E["xh"] - 2 * E["v0"])
    if N >= 2:
        c.append(E["x"] - E["xh"] - 6 * E["v1"])
    return c


def _analysis_expr(cp, L: BlockLayout, As, Ads, Ds, t, tau, mu: float, P, Q, R, lam):
    """M of :mod:`.conditions` in G-form: He(G0^T P G1) + ... (scaled coordinates).

    ``Ads`` may be a cvxpy expression (K a variable, P and R constants); ``lam`` is the
    S-procedure multiplier (a variable, or 1.0), ``t`` the diagonal of T.
    """
    n, N, nf = L.n, L.order, L.n_f
    E = _selectors(L)
    F0 = As @ E["x"] + Ads @ E["xh"] + (Ds @ E["f"] if nf else 0)
    # xi = G0 zeta = [x; tau v_0; ...], xi' = G1 zeta = [x'; x - x_h; x + x_h - 2 v_0].
    G0a = np.vstack([E["x"]] + [np.zeros((n, E["x"].shape[1]))] * N)
    G0b = np.vstack([np.zeros_like(E["x"])] + [E[f"v{k}"] for k in range(N)])
    G1_rows = [F0]
    if N >= 1:
        G1_rows.append(E["x"] - E["xh"])
    if N >= 2:
        G1_rows.append(E["x"] + E["xh"] - 2 * E["v0"])
    G1 = cp.vstack(G1_rows) if len(G1_rows) > 1 else F0
    S = G0a.T @ P @ G1 + tau * (G0b.T @ P @ G1) if N else G0a.T @ P @ G1
    Psi = S + S.T + E["x"].T @ Q @ E["x"] - E["xh"].T @ Q @ E["xh"]
    for k, c in enumerate(_c_rows(E, N)):
        Psi = Psi - (2 * k + 1) * (c.T @ R @ c)
    if nf:
        Psi = Psi - lam * (E["f"].T @ E["f"])
    colr = tau * (F0.T @ R)
    colm = mu * lam * (E["x"].T @ np.diag(t))
    Z = np.zeros
    return cp.bmat([
        [Psi, colr, colm],
        [colr.T, -R, Z((n, n))],
        [colm.T, Z((n, n)), -lam * np.eye(n)],
    ])


class _Analysis:
    """Analysis LMI for one (condition, K, mu), tau a Parameter (built once)."""

    def __init__(self, condition: str, A, B, D, K, mu: float, solver: str) -> None:
        import cvxpy as cp

        self.cp, self.solver, self.condition, self.mu = cp, solver, condition, mu
        n = A.shape[0]
        Ad = np.outer(B, K) if B.ndim == 1 else B @ K
        self.t = t = pow2_balance(np.abs(A) + np.abs(Ad))
        As, Ads, Ds = A * t[None, :] / t[:, None], Ad * t[None, :] / t[:, None], D / t[:, None]
        self.L = L = block_layout(condition, n, D.shape[1], mu)
        self.tau = cp.Parameter(nonneg=True)
        self.P = cp.Variable((L.p_size, L.p_size), symmetric=True)
        self.Q = cp.Variable((n, n), symmetric=True)
        self.R = cp.Variable((n, n), symmetric=True)
        self.lam = cp.Variable(nonneg=True) if L.n_f else None
        self.tt = cp.Variable()
        lam = self.lam if L.n_f else 1.0
        M = _sym(_analysis_expr(cp, L, As, Ads, Ds, t, self.tau, mu, self.P, self.Q, self.R,
                                lam))
        norm = cp.trace(self.P) + cp.trace(self.Q) + cp.trace(self.R)
        if L.n_f:
            norm = norm + self.lam
        cons = [M << self.tt * np.eye(M.shape[0]), -self.P << self.tt * np.eye(L.p_size),
                -self.Q << self.tt * np.eye(n), self.R >> 0, norm == 1]
        self.problem = cp.Problem(cp.Minimize(self.tt), cons)
        self.A, self.B, self.D, self.K = A, B, D, K

    def __call__(self, tau: float) -> ConditionCertificate | None:
        self.tau.value = tau
        if not solve(self.problem, self.solver) or self.P.value is None:
            return None
        t = self.t
        tx = np.tile(t, self.L.order + 1)
        lam = float(self.lam.value) if self.L.n_f else 1.0
        if not lam > 0:
            return None
        # Original coordinates: P = T_xi^-1 Ps T_xi^-1 (T diagonal), multiplier 1.
        P = _sym(self.P.value) / np.outer(tx, tx) / lam
        Q = _sym(self.Q.value) / np.outer(t, t) / lam
        R = _sym(self.R.value) / np.outer(t, t) / lam
        chk = check_condition(self.condition, self.A, self.B, self.D, self.K, P, Q, R, tau,
                              self.mu)
        return ConditionCertificate(self.condition, self.K.copy(), float(tau), self.mu, P, Q,
                                    R, chk, float(self.tt.value),
                                    f"{self.condition} analysis LMI")


def _common(condition, A, B, D, mu, solver):
    condition = condition.lower() if isinstance(condition, str) else condition
    condition_order(condition)
    A, B, D = check_plant(A, B, D, actuators=True)
    mu = check_number("mu", mu)
    return condition, A, B, D, mu, check_solver(solver)


def _m(B: np.ndarray) -> int:
    """Actuators of B ((n,): one)."""
    return 1 if B.ndim == 1 else B.shape[1]


def certify_delay(condition: str, A, B, D, K, tau: float, mu: float = 0.8, *,
                  solver: str = "CLARABEL", lift: bool = False) -> ConditionCertificate | None:
    """Solve the analysis LMI of ``condition`` for the fixed gain K at delay tau (s).

    Returns the certificate (check it: ``.certified``), or None when the solver returned no
    point. mu >= 0 (0: f = 0). With ``lift``, when the condition's own solve does not
    certify, the weaker conditions are solved at the same tau and a certificate of theirs is
    lifted (:func:`lift_certificate`; ``proved_by`` says so); the own result is returned
    when nothing lifts.

    Raises
    ------
    ValueError
        Invalid arguments.
    SoundnessError
        The certificate is at or beyond the exact delay margin of K and the loop is not
        stable at tau (a bug, not a result).
    """
    condition, A, B, D, mu, solver = _common(condition, A, B, D, mu, solver)
    K = check_gain(K, A.shape[0], _m(B))
    tau = check_number("tau", tau)
    out = _Analysis(condition, A, B, D, K, mu, solver)(tau)
    if lift and (out is None or not out.certified):
        for weak in reversed(CONDITIONS[:condition_order(condition)]):
            c = _Analysis(weak, A, B, D, K, mu, solver)(tau)
            if c is not None and c.certified:
                lifted = lift_certificate(c, condition, A, B, D)
                if lifted is not None:
                    out = lifted
                    break
    if out is not None and out.certified:
        dm = delay_margin(A, B, K)  # A + B K is Hurwitz: the check passed
        if dm is not None and tau >= dm and not _stable_at(A, B, K, tau):
            raise SoundnessError(
                f"{condition} ({out.proved_by}) certified tau = {tau:.6g} s for K = "
                f"{K.tolist()}, beyond its exact delay margin {dm:.6g} s where the loop is "
                f"unstable: the condition, its solver form or its check is unsound (a bug)",
                tau=tau, delay_margin=dm)
    return out


def lift_certificate(cert: ConditionCertificate, condition: str, A, B,
                     D) -> ConditionCertificate | None:
    """A certificate of the stronger ``condition`` from ``cert`` of a weaker one, same (K, tau).

    P is padded with e P_xx in each new block (P_xx: the x block of ``cert.P``), Q and R are
    kept. Valid for e small: at e = 0 the Schur complement of the new v block (-(2k + 1)
    4 R or 36 R, from the new term -(2k + 1) c_k^T R c_k) gives back the weaker matrix
    exactly. e runs over a few values; the first that passes :func:`.conditions.check_condition`
    is returned (``proved_by`` = "<weaker> certificate lifted to <condition>"), else None.
    """
    condition = condition.lower()
    new, old = condition_order(condition), condition_order(cert.condition)
    if new < old:
        raise ValueError(f"cannot lift a {cert.condition} certificate to the weaker {condition}")
    if new == old:
        return cert
    A, B, D = check_plant(A, B, D)
    n = A.shape[0]
    Pxx = cert.P[:n, :n]
    for e in _LIFT_PAD:
        P = sla.block_diag(cert.P, *([e * Pxx] * (new - old)))
        chk = check_condition(condition, A, B, D, cert.gain, P, cert.Q, cert.R, cert.tau,
                              cert.mu)
        if chk.certified:
            return ConditionCertificate(condition, cert.gain.copy(), cert.tau, cert.mu, P,
                                        cert.Q.copy(), cert.R.copy(), chk, cert.t_opt,
                                        f"{cert.condition} certificate lifted to {condition}")
    return None


def max_certified_delay_fixed_gain(condition: str, A, B, D, K, mu: float = 0.8, *,
                                   tol: float = 1e-4, tau_hi: float | None = None,
                                   solver: str = "CLARABEL") -> FixedGainDelay:
    """Largest delay tau (s) that ``condition`` certifies for the fixed gain K, to ``tol``.

    Bisection on [0, hi], hi = 2 x the exact delay margin of K (the first test is the margin
    itself), or ``tau_hi`` if given; a delay-independent stable K starts at 1 s and doubles
    up to 100 s. A tau counts as certified only when the numpy check passes. The search
    reports what the condition certifies, never a value clamped to the margin; see
    :class:`FixedGainDelay` for ``status``.

    Raises
    ------
    ValueError
        Invalid arguments.
    NotStabilisingError
        A + B K is not Hurwitz.
    SoundnessError
        A delay at or beyond the exact margin was certified (a bug, not a result).
    """
    condition, A, B, D, mu, solver = _common(condition, A, B, D, mu, solver)
    K = check_gain(K, A.shape[0], _m(B))
    tol = check_number("tol", tol, positive=True)
    if tau_hi is not None:
        tau_hi = check_number("tau_hi", tau_hi, positive=True)
    t0 = time.perf_counter()
    dm = delay_margin(A, B, K)  # raises NotStabilisingError if A + BK is not Hurwitz
    an = _Analysis(condition, A, B, D, K, mu, solver)
    hi0 = tau_hi if tau_hi is not None else (None if dm is None else 2.0 * dm)
    lo, hi, best, attempts, outcomes, status = bisect_certified(
        an, hi0, tol, delay_margin=dm, stable_at=lambda tau: _stable_at(A, B, K, tau),
        what=f"{condition} (mu = {mu:g}), K = {K.tolist()}")
    return FixedGainDelay(condition, K.copy(), mu, lo, (lo, hi), best, dm, attempts,
                          tol, time.perf_counter() - t0, status, outcomes, hi0)


def _stable_at(A, B, K, tau: float) -> bool:
    """Exact stability of x' = A x + B K x(t - tau) at this tau (s) (stability intervals)."""
    ivs = delay_analysis(A, B, K, tau_max=2.0 * tau).stability_intervals
    return any(a < tau < b for a, b in ivs)


def bisect_certified(analysis, hi: float | None, tol: float, *,
                     delay_margin: float | None = None, stable_at=None,
                     what: str = "the condition"):
    """Largest tau in [0, hi] that ``analysis(tau)`` certifies, by bisection to ``tol`` (s).

    ``analysis(tau)`` returns a certificate with ``.certified`` and ``.t_opt``, or None (no
    solver point); ``hi`` None (a delay-independent stable K) starts at 1 s and doubles up
    to 100 s. A certificate at tau >= ``delay_margin`` (s) raises :class:`SoundnessError`,
    unless ``stable_at(tau)`` (the exact loop is stable again at tau, past a stability
    switch: a sound certificate, outside the first stability interval the search is about;
    outcome "beyond a stability switch", counted as not certified).
    Returns (lo, hi, best certificate or None, attempts ((tau, certified), ...), outcomes
    (one of :data:`OUTCOMES` per attempt), status (see :class:`FixedGainDelay`)).
    """
    attempts: list[tuple[float, bool]] = []
    outcomes: list[str] = []

    def ok(tau: float):
        c = analysis(tau)
        good = c is not None and c.certified
        if good and delay_margin is not None and tau >= delay_margin:
            if stable_at is not None and stable_at(tau):
                attempts.append((tau, False))
                outcomes.append("beyond a stability switch")
                return None
            raise SoundnessError(
                f"{what} certified tau = {tau:.6g} s, at or beyond the exact delay margin "
                f"{delay_margin:.6g} s: the condition, its solver form or its check is "
                f"unsound (a bug)", tau=tau, delay_margin=delay_margin)
        attempts.append((tau, good))
        outcomes.append("certified" if good else "solver failed" if c is None
                        else "check failed" if c.t_opt < 0 else "not certified")
        return c if good else None

    hi0 = hi
    lo, hi, best = bisect_largest(ok, hi, tol)
    failed = any(o in ("solver failed", "check failed") for o in outcomes)
    if best is not None and (lo == hi or (hi0 is not None and hi == hi0)):
        status = "capped"  # never refuted: the upper end searched was too low
    elif best is None:
        status = "failed" if failed else "none"
    else:
        status = "numerical" if failed else "ok"
    return lo, hi, best, tuple(attempts), tuple(outcomes), status


# ------------------------------------------------------------------ synthesis (Finsler)
class _Finsler:
    """Finsler/congruence synthesis LMI at one tau, (e1, e2) Parameters (built once)."""

    def __init__(self, condition: str, A, B, D, tau: float, mu: float, solver: str) -> None:
        import cvxpy as cp

        self.cp, self.solver = cp, solver
        n = A.shape[0]
        self.t = t = pow2_balance(A)
        self.m = m_act = _m(B)
        Bs = B / t[:, None] if m_act > 1 else B / t
        self.beta = beta = pow2_input_scale(Bs)  # one power of two per actuator column
        Bs = Bs * beta[None, :] if m_act > 1 else (Bs * beta).reshape(n, 1)
        As, Ds = A * t[None, :] / t[:, None], D / t[:, None]
        L = block_layout(condition, n, D.shape[1], mu)
        N, nf = L.order, L.n_f
        E = _selectors(L, extra_xdot=True)
        mz = E["x"].shape[1]
        self.W = W = cp.Variable((n, n))
        self.Lg = Lg = cp.Variable((m_act, n))
        Pb = cp.Variable((L.p_size, L.p_size), symmetric=True)
        Qb = cp.Variable((n, n), symmetric=True)
        Rb = cp.Variable((n, n), symmetric=True)
        self.e1, self.e2 = cp.Parameter(), cp.Parameter()
        tt = cp.Variable()
        # xi = [x; tau v_k], xi' = [x'; x - x_h; x + x_h - 2 v_0] (x' now a block of zeta).
        G0 = np.vstack([E["x"]] + [tau * E[f"v{k}"] for k in range(N)])
        G1 = np.vstack([E["xd"]] + ([E["x"] - E["xh"]] if N >= 1 else [])
                       + ([E["x"] + E["xh"] - 2 * E["v0"]] if N >= 2 else []))
        S = G0.T @ Pb @ G1
        Phi = S + S.T + E["x"].T @ Qb @ E["x"] - E["xh"].T @ Qb @ E["xh"]
        for k, c in enumerate(_c_rows(E, N)):
            Phi = Phi - (2 * k + 1) * (c.T @ Rb @ c)
        Phi = Phi + tau ** 2 * (E["xd"].T @ Rb @ E["xd"])
        if nf:
            Phi = Phi - E["f"].T @ E["f"]
        # He(M_F Gamma) after the congruence: rows e1 (x), e2 (x_h), 1 (x'), times
        # Gamma W = A W x + B L x_h - W x' + D f.
        GW = As @ W @ E["x"] + Bs @ Lg @ E["xh"] - W @ E["xd"] + (Ds @ E["f"] if nf else 0)
        H = self.e1 * (E["x"].T @ GW) + self.e2 * (E["xh"].T @ GW) + E["xd"].T @ GW
        Phi = Phi + H + H.T
        colm = mu * (E["x"].T @ W.T @ np.diag(t))  # Schur block of mu^2 |T W x|^2
        Xi = cp.bmat([[Phi, colm], [colm.T, -np.eye(n)]]) if mu > 0 else Phi
        m = mz + (n if mu > 0 else 0)
        cons = [_sym(Xi) << tt * np.eye(m), -Pb << tt * np.eye(L.p_size),
                -Qb << tt * np.eye(n), -Rb << tt * np.eye(n),
                cp.trace(Pb) + cp.trace(Qb) + cp.trace(Rb) <= _SYN_RADIUS]
        self.problem = cp.Problem(cp.Minimize(tt), cons)
        self.tt = tt

    def __call__(self, e1: float, e2: float) -> np.ndarray | None:
        """Candidate K (original coordinates) for the multipliers (e1, e2), or None."""
        self.e1.value, self.e2.value = e1, e2
        if not solve(self.problem, self.solver) or self.W.value is None:
            return None
        if not float(self.tt.value) < 0:
            return None
        try:
            Ks = gain_from_barred(self.W.value, self.Lg.value)  # K W = L
        except np.linalg.LinAlgError:
            return None
        # K = beta Ks T^-1
        K = (self.beta * Ks if self.m == 1 else self.beta[:, None] * Ks) / self.t
        return K if np.all(np.isfinite(K)) else None


def design_condition(condition: str, A, B, D, tau: float, mu: float = 0.8, *,
                     eps_grid: tuple[tuple[float, float], ...] = EPS_GRID,
                     solver: str = "CLARABEL") -> ConditionDesign:
    """Design K for delay tau (s) with ``condition`` (Finsler/congruence LMI + fixed-K LMI).

    For each (e1, e2) of ``eps_grid`` in turn: solve the synthesis LMI (module docstring),
    take K = L W^-1, and certify it with the analysis LMI at tau; the first certified K is
    returned.

    Raises
    ------
    ValueError
        Invalid arguments.
    InfeasibleError
        The synthesis LMI had no strict point for any multiplier of the grid.
    NotConvergedError
        Candidates were found but none passed the fixed-K certification (best_residual is
        the smallest t* of the analysis LMI, > 0 or failing the numpy check).
    """
    condition, A, B, D, mu, solver = _common(condition, A, B, D, mu, solver)
    tau = check_number("tau", tau, positive=True)
    if not eps_grid:
        raise ValueError("eps_grid must contain at least one (e1, e2) pair")
    grid = []
    for pair in eps_grid:
        try:
            e1, e2 = (float(v) for v in pair)
        except (TypeError, ValueError):
            raise ValueError(f"eps_grid: expected (e1, e2) pairs, got {pair!r}") from None
        if not (math.isfinite(e1) and math.isfinite(e2)):
            raise ValueError(f"eps_grid: non-finite pair {pair!r}")
        grid.append((e1, e2))
    t0 = time.perf_counter()
    fin = _Finsler(condition, A, B, D, tau, mu, solver)
    candidates, best = 0, math.inf
    for e1, e2 in grid:
        K = fin(e1, e2)
        if K is None:
            continue
        candidates += 1
        BK = np.outer(B, K) if B.ndim == 1 else B @ K
        if not float(np.max(np.linalg.eigvals(A + BK).real)) < 0:
            continue
        cert = _Analysis(condition, A, B, D, K, mu, solver)(tau)
        if cert is None:
            continue
        best = min(best, cert.t_opt)
        if cert.certified:
            try:
                dm = delay_margin(A, B, K)
            except NotStabilisingError:  # pragma: no cover - Hurwitz is checked
                dm = 0.0
            if dm is not None and not dm > tau:
                raise SoundnessError(
                    f"{condition} design certified K at tau = {tau:.6g} s but its exact delay "
                    f"margin is {dm:.6g} s: the condition or its check is unsound (a bug)",
                    tau=tau, delay_margin=dm)
            return ConditionDesign(condition, K, tau, mu, cert, (e1, e2),
                                   "Finsler/congruence LMI, then fixed-K analysis LMI", dm,
                                   time.perf_counter() - t0)
    if candidates == 0:
        raise InfeasibleError(
            f"{condition} synthesis LMI has no strict point at tau = {tau:g} s, mu = {mu:g} "
            f"for the multipliers {grid}")
    raise NotConvergedError(
        f"{condition}: {candidates} candidate gain(s) at tau = {tau:g} s, none certified by "
        f"the fixed-K LMI (best t* {best:.3g})", best_residual=best, iterations=candidates)


def max_certified_delay(condition: str, A, B, D, mu: float = 0.8, *, tol: float = 1e-3,
                        tau_hi: float | None = None, eps_grid=EPS_GRID,
                        solver: str = "CLARABEL") -> DesignDelay:
    """Largest design delay (s) for which :func:`design_condition` certifies, to ``tol``.

    Bisection on [0, tau_hi]; without ``tau_hi`` the upper end starts at 0.1 s and doubles
    while the design certifies (up to 10 s). A failed design counts as "no"; the result is
    only as good as the (local) method.
    """
    condition, A, B, D, mu, solver = _common(condition, A, B, D, mu, solver)
    tol = check_number("tol", tol, positive=True)
    if tau_hi is not None:
        tau_hi = check_number("tau_hi", tau_hi, positive=True)
    t0 = time.perf_counter()
    attempts: list[tuple[float, bool]] = []

    def attempt(tau: float) -> ConditionDesign | None:
        try:
            d = design_condition(condition, A, B, D, tau, mu, eps_grid=eps_grid,
                                 solver=solver)
        except (InfeasibleError, NotConvergedError):
            attempts.append((tau, False))
            return None
        attempts.append((tau, d.certified))
        return d if d.certified else None

    lo, hi, best = bisect_largest(attempt, tau_hi, tol, start=0.1, cap=10.0)
    return DesignDelay(condition, mu, lo, (lo, hi), best, tuple(attempts), tol,
                       time.perf_counter() - t0)

