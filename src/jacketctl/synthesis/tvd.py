"""Delay-dependent analysis for a time-varying delay, fixed gain K (Jensen / Wirtinger with the
reciprocally convex combination), with an independent numpy certificate check.

System (eq. (3), u = K x applied after the time-varying delay tau(t), s)::

    x'(t) = A x(t) + Ad x(t - tau(t)) + D f,   Ad = B K,   ||f|| <= mu ||x(t)||   (eq. (5)),
    0 <= tau(t) <= tau_M,   tau'(t) <= d   (d < 1; d = None: no rate bound)

Lyapunov-Krasovskii functional (Park, Ko & Jeong, "Reciprocally convex approach to stability
of systems with time-varying delays", Automatica 47 (2011) 235-238; with the Wirtinger-based
inequality, Seuret & Gouaisbaut, Automatica 49 (2013) 2860-2866, Sec. 4)::

    V = x^T P x + int_{t-tau(t)}^t x^T Q1 x ds + int_{t-tau_M}^t x^T Q2 x ds
        + tau_M int_{-tau_M}^0 int_{t+th}^t x'^T R x' ds dth.

V' <= 2 x^T P x' + x^T (Q1 + Q2) x - (1 - d) x_t^T Q1 x_t - x_M^T Q2 x_M + tau_M^2 x'^T R x'
- tau_M int_{t-tau_M}^t x'^T R x' (x_t = x(t - tau(t)), x_M = x(t - tau_M); the Q1 term uses
Q1 >= 0 and tau' <= d; d = None drops Q1, which covers any rate). The integral is split at
t - tau(t); each piece is bounded by Jensen (N = 0) or Wirtinger (N = 1):

    h int_a^b x'^T R x' >= e^T R e + 3 w^T R w   (h = b - a, e = x(b) - x(a),
                                                  w = x(b) + x(a) - (2/h) int_a^b x),

and with alpha = tau(t)/tau_M the two pieces 1/alpha E1 + 1/(1 - alpha) E2 are bounded below
by the reciprocally convex combination [g1; g2]^T [[Rt, S], [S^T, Rt]] [g1; g2], valid when
[[Rt, S], [S^T, Rt]] >= 0 (Park et al., Lemma 1), Rt = R (Jensen) or diag(R, 3 R)
(Wirtinger), g1 = [e1; w1] on [t - tau(t), t], g2 = [e2; w2] on [t - tau_M, t - tau(t)]:

    e1 = x - x_t,  w1 = x + x_t - 2 v1,  e2 = x_t - x_M,  w2 = x_t + x_M - 2 v2,
    v1, v2 = averages of x over the two pieces (Wirtinger only).

The bound no longer depends on tau(t): one LMI in (P, Q1, Q2, R, S) per tau_M. With the
S-procedure term mu^2 |x|^2 - |f|^2 >= 0 (multiplier 1, as in (22)) and two Schur complements
(of tau_M^2 x'^T R x' and mu^2 |x|^2), V' + mu^2 |x|^2 - |f|^2 < 0 for zeta != 0 iff M < 0,
blocks of M in the order [x, x_t, x_M, (v1, v2), f, r, m]::

    Psi = He(E_x^T P F0) + E_x^T (Q1 + Q2) E_x - (1 - d) E_t^T Q1 E_t - E_M^T Q2 E_M
          - G^T [[Rt, S], [S^T, Rt]] G - E_f^T E_f,      F0 = A E_x + Ad E_t + D E_f,
    column r: tau_M F0^T R, (r, r) = -R;   column m: mu E_x^T, (m, m) = -I.

mu = 0 drops the f block. Certificate check (:func:`check_tvd`, numpy only, same tolerances
as :mod:`.certificates`): P, Q2, R, the RCA matrix [[Rt, S], [S^T, Rt]] and (with a rate
bound) Q1 positive definite, max eig of the symmetrised M below -1e-8 ||M||_2, A + B K Hurwitz.

Every constant delay tau in [0, tau_M] is an admissible tau(t) (rate 0 <= d), so the
certified tau_M can never reach the exact (constant) delay margin of K. The search does not
stop there: it bisects on [0, 2 x margin], and a certificate at or beyond the margin raises
:class:`.errors.SoundnessError` (a bug), never a clamped result.
The converse is false: stability for every constant delay in [0, tau_M] does not
imply stability for a delay varying in that interval (a fast-varying delay can destabilise a
loop that every frozen delay leaves stable), so the true time-varying bound may lie below the
constant-delay margin, and the certified one falls with d. At fixed (tau_M, d) Wirtinger
certifies whenever Jensen does (S = diag(S_J, 0); the extra -3 w^T R w terms are negative
definite in the new directions), and a larger d never certifies more.

Measured (paper model, mu = 0.8): with this functional Wirtinger certifies exactly what
Jensen does (v1, v2 enter only through w1, w2, so the worst case chooses them with
w1 = w2 = 0); a gain from Wirtinger needs the augmented functional of Seuret & Gouaisbaut
(2013), with the integral states in x^T P x, which is not implemented. The "wirtinger" option
is kept as a check of that, at about 4 times the solve time.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from ..analysis.margin import delay_margin
from .certificates import MARGIN_RTOL, PD_RTOL, CertificateCheck
from .lkf import bisect_certified
from .lmi import check_gain, check_number, check_plant, check_solver, pow2_balance, solve

__all__ = [
    "TV_CONDITIONS",
    "TVCertificate",
    "TVDelay",
    "tvd_lmi",
    "check_tvd",
    "certify_delay_tv",
    "max_certified_delay_tv",
]

#: Conditions: name -> order of the integral inequality (0 Jensen, 1 Wirtinger).
TV_CONDITIONS: dict[str, int] = {"jensen": 0, "wirtinger": 1}


def _order(condition: str) -> int:
    if not isinstance(condition, str) or condition.lower() not in TV_CONDITIONS:
        raise ValueError(f"condition must be one of {', '.join(TV_CONDITIONS)}, "
                         f"got {condition!r}")
    return TV_CONDITIONS[condition.lower()]


def _rate(d) -> float | None:
    if d is None:
        return None
    return check_number("d", d)


@dataclass(frozen=True)
class TVCertificate:
    """(P, Q1, Q2, R, S) proving stability for 0 <= tau(t) <= tau_max (s), tau' <= d.

    Original coordinates, S-procedure multiplier 1; ``S`` is n x n (Jensen) or 2n x 2n
    (Wirtinger); ``Q1`` is zero when d is None. ``check``: :func:`check_tvd`.
    """

    condition: str
    gain: np.ndarray
    tau_max: float
    d: float | None
    mu: float
    P: np.ndarray
    Q1: np.ndarray
    Q2: np.ndarray
    R: np.ndarray
    S: np.ndarray
    check: CertificateCheck
    t_opt: float

    @property
    def certified(self) -> bool:
        return bool(self.check.certified)


@dataclass(frozen=True)
class TVDelay:
    """Largest tau_max (s) certified for tau(t) in [0, tau_max], tau' <= d, fixed K.

    ``bracket = (lo, hi)``: lo certified (``certificate``; None if nothing was), hi not (or
    the upper end searched when ``status`` is "capped"). ``status``, ``outcomes``,
    ``search_hi``: as in :class:`jacketctl.synthesis.lkf.FixedGainDelay`.
    """

    condition: str
    gain: np.ndarray
    mu: float
    d: float | None
    max_certified_tau: float
    bracket: tuple[float, float]
    certificate: TVCertificate | None
    delay_margin_s: float | None
    attempts: tuple[tuple[float, bool], ...]
    tol: float
    solve_s: float
    status: str = "ok"
    outcomes: tuple[str, ...] = ()
    search_hi: float | None = None


# ------------------------------------------------------------------ numpy builder / check
def _blocks(n: int, order: int, nf: int) -> dict[str, slice]:
    names = ["x", "xt", "xm"] + (["v1", "v2"] if order else [])
    sl = {nm: slice(i * n, (i + 1) * n) for i, nm in enumerate(names)}
    z = len(names) * n
    sl["f"] = slice(z, z + nf)
    sl["r"] = slice(z + nf, z + nf + n)
    sl["m"] = slice(z + nf + n, z + nf + 2 * n)
    return sl


def tvd_lmi(condition: str, A, B, D, K, P, Q1, Q2, R, S, tau_max: float, d: float | None,
            mu: float) -> np.ndarray:
    """Left-hand side M of the time-varying-delay condition (module docstring), fixed K.

    A (n, n) 1/s, B (n,), D (n, N), K (n,); P, Q1, Q2, R (n, n); S (n, n) Jensen or (2n, 2n)
    Wirtinger; tau_max (s) >= 0; d: rate bound (None: no bound, Q1 ignored); mu >= 0.
    Built block by block (independently of the cvxpy form); symmetric by construction.
    """
    order = _order(condition)
    A = np.asarray(A, dtype=float)
    n = A.shape[0]
    B = np.asarray(B, dtype=float)
    B = B.reshape(n, 1) if B.ndim < 2 else B.reshape(n, -1)  # (n, m)
    D = np.asarray(D, dtype=float).reshape(n, -1)
    K = np.asarray(K, dtype=float).reshape(B.shape[1], n)
    P, Q1, Q2, R, S = (np.asarray(X, dtype=float) for X in (P, Q1, Q2, R, S))
    if S.shape != ((1 + order) * n,) * 2:
        raise ValueError(f"S must be {(1 + order) * n} square for {condition}, got {S.shape}")
    if d is None:
        Q1, d = np.zeros((n, n)), 0.0
    nf = D.shape[1] if mu > 0 else 0
    sl = _blocks(n, order, nf)
    size = sl["m"].stop
    Ad = B @ K
    M = np.zeros((size, size))
    x, xt, xm, f = sl["x"], sl["xt"], sl["xm"], sl["f"]
    # He(P x') with x' = A x + Ad x_t + D f.
    M[x, x] += P @ A + A.T @ P + Q1 + Q2
    M[x, xt] += P @ Ad
    M[xt, x] += Ad.T @ P
    if nf:
        M[x, f] += P @ D
        M[f, x] += D.T @ P
        M[f, f] -= np.eye(nf)
    M[xt, xt] -= (1.0 - d) * Q1
    M[xm, xm] -= Q2
    # -G^T RC G: G rows g1 = [e1; (w1)], g2 = [e2; (w2)], each a list of (block, coef).
    e1 = [(x, 1.0), (xt, -1.0)]
    e2 = [(xt, 1.0), (xm, -1.0)]
    if order:
        w1 = [(x, 1.0), (xt, 1.0), (sl["v1"], -2.0)]
        w2 = [(xt, 1.0), (xm, 1.0), (sl["v2"], -2.0)]
        g = [e1, w1, e2, w2]
        Rt = [R, 3.0 * R]
    else:
        g = [e1, e2]
        Rt = [R]
    k = len(Rt)
    RC = np.zeros((2 * k * n, 2 * k * n))
    for i in range(k):
        RC[i * n:(i + 1) * n, i * n:(i + 1) * n] = Rt[i]
        RC[(k + i) * n:(k + i + 1) * n, (k + i) * n:(k + i + 1) * n] = Rt[i]
    RC[:k * n, k * n:] = S
    RC[k * n:, :k * n] = S.T
    for a, ga in enumerate(g):
        for b, gb in enumerate(g):
            W = RC[a * n:(a + 1) * n, b * n:(b + 1) * n]
            for sa, ca in ga:
                for sb, cb in gb:
                    M[sa, sb] -= ca * cb * W
    r, m = sl["r"], sl["m"]
    M[x, r] = tau_max * A.T @ R
    M[xt, r] = tau_max * Ad.T @ R
    if nf:
        M[f, r] = tau_max * D.T @ R
    M[r, :] = M[:, r].T
    M[r, r] = -R
    M[x, m] = mu * np.eye(n)
    M[m, x] = mu * np.eye(n)
    M[m, m] = -np.eye(n)
    return M


def rca_matrix(R, S, order: int) -> np.ndarray:
    """[[Rt, S], [S^T, Rt]], Rt = R (order 0) or diag(R, 3 R) (order 1)."""
    R = np.asarray(R, dtype=float)
    n = R.shape[0]
    Rt = R if order == 0 else np.block([[R, np.zeros((n, n))], [np.zeros((n, n)), 3.0 * R]])
    S = np.asarray(S, dtype=float)
    return np.block([[Rt, S], [S.T, Rt]])


def _sym(M):
    return 0.5 * (M + M.T)


def check_tvd(condition: str, A, B, D, K, P, Q1, Q2, R, S, tau_max: float, d: float | None,
              mu: float, *, margin_rtol: float = MARGIN_RTOL,
              pd_rtol: float = PD_RTOL) -> CertificateCheck:
    """Independent numpy check of a time-varying-delay certificate (module docstring).

    Never raises on a bad certificate: it reports why it fails.
    """
    order = _order(condition)
    try:
        with np.errstate(all="ignore"):
            M = tvd_lmi(condition, A, B, D, K, P, Q1, Q2, R, S, tau_max, d, mu)
            RC = rca_matrix(R, S, order)
    except ValueError as e:
        return CertificateCheck(False, float("nan"), float("nan"), {}, float("nan"), (str(e),))
    mats = {"P": P, "Q2": Q2, "R": R, "RC": RC}
    if d is not None:
        mats["Q1"] = Q1
    mats = {k: np.asarray(v, dtype=float) for k, v in mats.items()}
    Kv = np.asarray(K, dtype=float)
    if not (np.all(np.isfinite(M)) and np.all(np.isfinite(Kv))
            and all(np.all(np.isfinite(X)) for X in mats.values())):
        return CertificateCheck(False, float("nan"), float("nan"), {}, float("nan"),
                                ("certificate has non-finite entries",))
    reasons: list[str] = []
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
    A_ = np.asarray(A, dtype=float)
    Bm = np.asarray(B, dtype=float)
    BK = np.outer(Bm.ravel(), Kv.ravel()) if Bm.ndim < 2 or Bm.shape[1] == 1 else Bm @ Kv
    alpha = float(np.max(np.linalg.eigvals(A_ + BK).real))
    if not alpha < 0:
        reasons.append(f"A + B K is not Hurwitz (spectral abscissa {alpha:.3e} 1/s)")
    return CertificateCheck(not reasons, lmi_max_eig=lmax, lmi_norm=norm, min_eigs=mins,
                            closed_loop_abscissa=alpha, reasons=tuple(reasons))


# ------------------------------------------------------------------ cvxpy analysis
class _TVAnalysis:
    """Analysis LMI for one (condition, K, mu, d), tau_max a cvxpy Parameter (built once).

    Same scheme as :class:`jacketctl.synthesis.lkf._Analysis`: feasp-style minimisation of t
    with M(.., lam) <= t I, the positivity constraints <= t I, trace normalisation; scaled
    coordinates x = T xs (T diagonal powers of two, exact congruence).
    """

    def __init__(self, condition: str, A, B, D, K, mu: float, d: float | None,
                 solver: str) -> None:
        import cvxpy as cp

        self.condition, self.order = condition, _order(condition)
        self.A, self.B, self.D, self.K, self.mu, self.d, self.solver = A, B, D, K, mu, d, solver
        n = A.shape[0]
        Ad = np.outer(B, K) if B.ndim == 1 else B @ K
        self.t = t = pow2_balance(np.abs(A) + np.abs(Ad))
        As, Ads, Ds = A * t[None, :] / t[:, None], Ad * t[None, :] / t[:, None], D / t[:, None]
        nf = D.shape[1] if mu > 0 else 0
        order = self.order
        names = ["x", "xt", "xm"] + (["v1", "v2"] if order else [])
        nz = len(names) * n + nf
        E = {}
        for i, nm in enumerate(names):
            X = np.zeros((n, nz))
            X[:, i * n:(i + 1) * n] = np.eye(n)
            E[nm] = X
        Ef = np.zeros((nf, nz))
        Ef[:, len(names) * n:] = np.eye(nf)
        self.tau = cp.Parameter(nonneg=True)
        self.P = cp.Variable((n, n), symmetric=True)
        self.Q1 = cp.Variable((n, n), symmetric=True) if d is not None else None
        self.Q2 = cp.Variable((n, n), symmetric=True)
        self.R = cp.Variable((n, n), symmetric=True)
        k = 1 + order
        self.S = cp.Variable((k * n, k * n))
        self.lam = cp.Variable(nonneg=True) if nf else None
        self.tt = cp.Variable()
        lam = self.lam if nf else 1.0
        F0 = As @ E["x"] + Ads @ E["xt"] + (Ds @ Ef if nf else 0)
        G = [E["x"] - E["xt"], E["xt"] - E["xm"]]
        if order:
            G = [G[0], E["x"] + E["xt"] - 2 * E["v1"], G[1], E["xt"] + E["xm"] - 2 * E["v2"]]
        Gm = np.vstack(G)
        Z = np.zeros((n, n))
        Rt = self.R if order == 0 else cp.bmat([[self.R, Z], [Z, 3 * self.R]])
        RC = cp.bmat([[Rt, self.S], [self.S.T, Rt]])
        H = E["x"].T @ self.P @ F0
        Psi = H + H.T + E["x"].T @ self.Q2 @ E["x"] - E["xm"].T @ self.Q2 @ E["xm"]
        if d is not None:
            Psi = Psi + E["x"].T @ self.Q1 @ E["x"] - (1.0 - d) * (E["xt"].T @ self.Q1 @ E["xt"])
        Psi = Psi - Gm.T @ RC @ Gm
        if nf:
            Psi = Psi - lam * (Ef.T @ Ef)
        colr = self.tau * (F0.T @ self.R)
        colm = mu * lam * (E["x"].T @ np.diag(t))
        M = cp.bmat([[Psi, colr, colm], [colr.T, -self.R, Z], [colm.T, Z, -lam * np.eye(n)]])
        M = _sym(M)
        I = np.eye
        cons = [M << self.tt * I(M.shape[0]), -self.P << self.tt * I(n),
                -self.Q2 << self.tt * I(n), -_sym(RC) << self.tt * I(2 * k * n)]
        norm = cp.trace(self.P) + cp.trace(self.Q2) + cp.trace(self.R)
        if d is not None:
            cons.append(-self.Q1 << self.tt * I(n))
            norm = norm + cp.trace(self.Q1)
        if nf:
            norm = norm + self.lam
        cons.append(norm == 1)
        self.problem = cp.Problem(cp.Minimize(self.tt), cons)

    def __call__(self, tau_max: float) -> TVCertificate | None:
        self.tau.value = tau_max
        if not solve(self.problem, self.solver) or self.P.value is None:
            return None
        lam = float(self.lam.value) if self.lam is not None else 1.0
        if not lam > 0:
            return None
        t = self.t
        n = t.size
        Ti = np.outer(1 / t, 1 / t) / lam

        def back(V):
            return _sym(V.value) * Ti

        P, Q2, R = back(self.P), back(self.Q2), back(self.R)
        Q1 = back(self.Q1) if self.Q1 is not None else np.zeros((n, n))
        tk = np.tile(t, 1 + self.order)
        S = self.S.value / np.outer(tk, tk) / lam
        chk = check_tvd(self.condition, self.A, self.B, self.D, self.K, P, Q1, Q2, R, S,
                        tau_max, self.d, self.mu)
        return TVCertificate(self.condition, self.K.copy(), float(tau_max), self.d, self.mu,
                             P, Q1, Q2, R, S, chk, float(self.tt.value))


def _common(condition, A, B, D, K, mu, d, solver):
    condition = condition.lower() if isinstance(condition, str) else condition
    _order(condition)
    A, B, D = check_plant(A, B, D, actuators=True)
    m = 1 if B.ndim == 1 else B.shape[1]
    return (condition, A, B, D, check_gain(K, A.shape[0], m), check_number("mu", mu), _rate(d),
            check_solver(solver))


def certify_delay_tv(A, B, D, K, tau_max: float, mu: float = 0.8, d: float | None = 0.0, *,
                     condition: str = "jensen",
                     solver: str = "CLARABEL") -> TVCertificate | None:
    """Solve the time-varying-delay analysis LMI for 0 <= tau(t) <= tau_max (s), tau' <= d.

    Returns the certificate (check ``.certified``) or None when the solver gave no point.
    d = None: no rate bound. Raises ValueError on invalid arguments.
    """
    condition, A, B, D, K, mu, d, solver = _common(condition, A, B, D, K, mu, d, solver)
    tau_max = check_number("tau_max", tau_max)
    return _TVAnalysis(condition, A, B, D, K, mu, d, solver)(tau_max)


def max_certified_delay_tv(A, B, D, K, mu: float = 0.8, d: float | None = 0.0, *,
                           condition: str = "jensen", tol: float = 1e-4,
                           tau_hi: float | None = None,
                           solver: str = "CLARABEL") -> TVDelay:
    """Largest tau_max (s) certified for every delay 0 <= tau(t) <= tau_max with tau' <= d.

    Bisection on [0, hi] to ``tol`` (s): hi = 2 x the exact constant-delay margin of K (no
    time-varying certificate can reach the margin; the first test is the margin itself), or
    ``tau_hi``, or 1 s doubled up to 100 s when K is delay-independently stable. Counted as
    certified only when :func:`check_tvd` passes.

    Raises ValueError (invalid arguments), NotStabilisingError (A + B K not Hurwitz) or
    :class:`.errors.SoundnessError` (a certificate at or beyond the constant-delay margin:
    a bug, not a result).
    """
    condition, A, B, D, K, mu, d, solver = _common(condition, A, B, D, K, mu, d, solver)
    tol = check_number("tol", tol, positive=True)
    if tau_hi is not None:
        tau_hi = check_number("tau_hi", tau_hi, positive=True)
    t0 = time.perf_counter()
    dm = delay_margin(A, B, K)
    an = _TVAnalysis(condition, A, B, D, K, mu, d, solver)
    hi0 = tau_hi if tau_hi is not None else (None if dm is None else 2.0 * dm)
    lo, hi, best, attempts, outcomes, status = bisect_certified(
        an, hi0, tol, delay_margin=dm,
        what=f"time-varying {condition} (d = {d}, mu = {mu:g}), K = {K.tolist()}")
    return TVDelay(condition, K.copy(), mu, d, lo, (lo, hi), best, dm, attempts, tol,
                   time.perf_counter() - t0, status, outcomes, hi0)
