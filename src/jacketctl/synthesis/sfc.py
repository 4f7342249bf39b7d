"""Delay-free state-feedback design (SFC), Proposition 1: the LMI (8), solved with cvxpy.

Find Pb = Pb^T > 0 (n x n) and a row Kb (n,) with

    [ A Pb + Pb A^T + B Kb + Kb^T B^T   D     mu Pb ]
    [ *                                 -I     0    ]  < 0                                (8)
    [ *                                 *     -I    ]

and return K = Kb Pb^-1 (``u = K x``, N per unit state). (8) is a feasibility problem, and
a feasibility problem leaves the point to the solver; each objective below makes the point
definite (the same for Clarabel and SCS up to their tolerances):

``"feasp"`` (default), the problem MATLAB's ``feasp`` solves: every LMI of the system,
    (8) *and* Pb > 0 written as -Pb < 0, is relaxed by the same t,

        minimise t  subject to  LHS(8) <= t I,  -Pb <= t I,  ||x||_2 <= R,

    with x the decision vector (the entries Pb_ij, i <= j, and Kb, in the original
    units) and the feasibility radius R = :data:`FEASP_RADIUS` = 1e4 (feasp's
    ``options(3)``). The radius is needed: t keeps decreasing slowly as (Pb, Kb) grow
    (measured: t = -0.019, -0.048, -0.067 at R = 1e3, 1e4, 1e5 for the paper's model),
    so without it the optimum is at infinity and the point returned depends on where
    the solver gives up. The relaxed Pb > 0 matters just as much: with t on (8) only,
    Pb becomes singular and K ~ 1e11. Unlike feasp, which stops at the first t < 0, t is
    minimised to optimality (a definite point). t* >= 0 means (8) has no solution of norm
    <= R: :class:`InfeasibleError`.

``"min-gain"``: the smallest ||Kb||_2 for a fixed margin eps = :data:`MIN_GAIN_EPS` = 0.01,

        minimise ||Kb||_2  subject to  LHS(8) <= -eps I,  Pb >= eps I.

    The margin on Pb keeps Pb away from singular, so ||K|| <= ||Kb||_2 / eps (without it
    Pb -> 0 and K blows up, measured). eps < 1 is required (LHS(8) contains -I blocks).
    A feasp solve runs first and decides feasibility (a point with this margin and norm
    <= R exists iff its t* <= -eps): given an infeasible min-gain problem directly,
    Clarabel can fail instead of proving it infeasible (measured at mu = 1.5).

Numerics. B ~ 3e-3 N^-1 while a stabilising Kb is ~ 1e3..1e4, so the solver works with
Ks = Kb / c, c = 2^round(-log2 max|B_i|) (256 for the paper's model): B c ~ 1. c is a power
of two, so Kb = c Ks is exact; the norm bound and the objective are stated in the original
units and transformed exactly. Measured without it (R = 1e4): Clarabel stops at a
suboptimal point (t = -0.04784 against -0.04789) and SCS is 4x slower. SCS is a first-order
method: it is run with eps_abs = eps_rel = 1e-9 (:data:`SCS_OPTIONS`), far below the margins
(|t*| ~ 0.05, eps = 0.01), so its point is strictly feasible and agrees with Clarabel's.

Every result is checked in numpy by :func:`jacketctl.synthesis.certificates.check_sfc`
in the original coordinates, whatever the solver's status says.

A cheap necessary condition (:func:`mu_bound`) proves infeasibility for large mu before
any solver runs (for mu = 1e6 the SDP itself takes ~40 s and is badly conditioned): for v
with B^T v = 0 (so B Kb drops out) the quadratic form of (8) at [v; D^T v; mu Pb v] is
2 v^T A Pb v + |D^T v|^2 + mu^2 |Pb v|^2 >= |D^T v|^2 - |A^T v|^2 / mu^2 (Cauchy-Schwarz,
then minimised over |Pb v|), and it must be negative: mu < |A^T v| / |D^T v| for every
such v. For the paper's model the bound is 3.305; the SDP itself finds (8) infeasible
within the radius already at mu = 1.5.

cvxpy is imported here (this module backs only the ``design`` command), never by
:mod:`.certificates`.
"""

from __future__ import annotations

import math
import time
import warnings
from dataclasses import dataclass, field

import cvxpy as cp
import numpy as np
import scipy.linalg as sla

from ..analysis.margin import delay_margin
from ..io.quiet import solver_output_to_stderr
from ..io.shapes import gain_from_barred
from ..model.platform import Platform
from ._inputs import plant_arrays, plant_of
from .certificates import CertificateCheck, check_sfc
from .designs import LoopDesign
from .errors import DesignError, InfeasibleError

__all__ = [
    "DesignError",
    "InfeasibleError",
    "SFCDesign",
    "design_sfc",
    "mu_bound",
    "OBJECTIVES",
    "SOLVERS",
    "FEASP_RADIUS",
    "MIN_GAIN_EPS",
    "SCS_OPTIONS",
]

OBJECTIVES = ("feasp", "min-gain")
SOLVERS = ("CLARABEL", "SCS", "MOSEK")
#: feasp's feasibility radius R: ||(Pb_ij (i <= j), Kb)||_2 <= R, original units.
FEASP_RADIUS = 1e4
#: Margin eps of the min-gain objective: LHS(8) <= -eps I and Pb >= eps I.
MIN_GAIN_EPS = 1e-2
#: SCS is first order: tight tolerances so that its point is strictly feasible.
SCS_OPTIONS = {"eps_abs": 1e-9, "eps_rel": 1e-9, "max_iters": 200_000}
# Fallback order when the requested solver is missing or fails (never silent).
_FALLBACK = ("CLARABEL", "SCS")


@dataclass(frozen=True)
class SFCDesign(LoopDesign):
    """An SFC gain with its certificate of (8).

    Attributes
    ----------
    gain : ndarray (n,), or (m, n) for m actuators
        K = Kb Pb^-1; u = K x (N per unit state; one row per actuator).
    Pb : ndarray (n, n)
        Certificate of (8) (Pb = P^-1 of the Lyapunov function V = x^T P x), original units.
    Kb : ndarray (n,), or (m, n)
        Certificate of (8), Kb = K Pb.
    mu : float
        Bound of the motion-dependent force, eq. (5).
    objective : str
        ``"feasp"`` or ``"min-gain"`` (module docstring).
    solver : str
        The solver actually used.
    solver_status : str
        cvxpy's status for it (informative only; ``certified`` does not trust it).
    fallback_from : str or None
        The requested solver when another one had to be used, else None.
    messages : tuple of str
        What happened (scaling, objective value, fallbacks).
    check : CertificateCheck
        The independent numpy check of (8) at (Pb, Kb) and of A + B K Hurwitz.
    certified : bool
        ``check.certified``.
    lmi_max_eig : float
        Largest eigenvalue of the symmetrised left side of (8) at (Pb, Kb).
    delay_margin_s : float or None
        Exact delay margin (s) of K (:func:`jacketctl.analysis.margin.delay_margin`); None if stable
        for every delay (or, with a message, when it cannot be computed), 0.0 if
        A + B K is not Hurwitz.
    solve_s : float
        Wall time (s) from problem set-up to the certificate verified.
    platform : Platform or None
        The platform designed for (``design_sfc(platform)``); None for bare matrices.

    ``design.loop(tau)`` is the :class:`jacketctl.ClosedLoop` of ``gain`` at delay tau (s)
    (:class:`~jacketctl.synthesis.designs.LoopDesign`).
    """

    gain: np.ndarray
    Pb: np.ndarray
    Kb: np.ndarray
    mu: float
    objective: str
    solver: str
    solver_status: str
    fallback_from: str | None
    messages: tuple[str, ...]
    check: CertificateCheck
    certified: bool
    lmi_max_eig: float
    delay_margin_s: float | None
    solve_s: float
    platform: Platform | None = field(default=None, repr=False, compare=False)


# ------------------------------------------------------------------------ validation
def _validate(A, B, D, mu) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    A, B, D = plant_arrays(A, B, D, actuators=True)
    if isinstance(mu, bool):
        raise ValueError(f"mu must be a finite number > 0, got {mu!r}")
    try:
        m = float(mu)
    except (TypeError, ValueError):
        raise ValueError(f"mu must be a finite number > 0, got {mu!r}") from None
    if not math.isfinite(m) or m <= 0.0:
        raise ValueError(f"mu must be a finite number > 0, got {mu!r}")
    return A, B, D, m


def _positive(name: str, value, upper: float = math.inf) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number, got {value!r}") from None
    if isinstance(value, bool) or not (0.0 < v < upper) or not math.isfinite(v):
        raise ValueError(f"{name} must be finite, > 0 and < {upper:g}, got {value!r}")
    return v


# ------------------------------------------------------------------ necessary condition
def mu_bound(A, B, D) -> float:
    """Upper bound on the mu for which (8) can be feasible: min |A^T v| / |D^T v|, B^T v = 0.

    Necessary, not sufficient (module docstring): (8) is infeasible for mu >= mu_bound.
    Shapes: A (n, n), B (n,), D (n, N). Returns ``inf`` when the bound is not informative
    (no v with B^T v = 0, D^T v != 0) or not computable reliably (A^T v = 0 for such v:
    the solver then decides). For the paper's model it is 3.305.
    """
    A, B, D, _ = _validate(A, B, D, 1.0)
    # orthonormal basis of {v : B^T v = 0} (every actuator's column for m > 1)
    V = sla.null_space(B.reshape(1, -1) if B.ndim == 1 else B.T)
    if V.size == 0:
        return math.inf
    M = V.T @ A @ A.T @ V
    G = V.T @ D @ D.T @ V
    em = np.linalg.eigvalsh(M)
    if em[0] <= 1e-12 * max(em[-1], np.finfo(float).tiny):
        return math.inf
    # 1 / bound^2 = max_w (w^T G w) / (w^T M w): the largest generalised eigenvalue.
    g = float(sla.eigh(G, M, eigvals_only=True)[-1])
    return math.inf if g <= 0.0 else 1.0 / math.sqrt(g)


# --------------------------------------------------------------------------- problem
def _input_scale(B: np.ndarray):
    """Power of two c with max|B_i| c ~ 1 (exact to undo); for B (n, m) one per actuator
    (an array (m,)): each column scaled alone."""
    if B.ndim == 2:
        return np.array([_input_scale(B[:, j]) for j in range(B.shape[1])])
    b = float(np.max(np.abs(B)))
    return 1.0 if b == 0.0 else 2.0 ** round(-math.log2(b))


def _build(A, B, D, mu, objective, c, radius, eps):
    """cvxpy problem for (8) in (Pb, Ks = Kb / c); returns (problem, Pb, Ks, t or None)."""
    n, N = D.shape
    Bs = (B * c).reshape(n, -1)  # (n, m): column j scaled by c_j
    P = cp.Variable((n, n), symmetric=True, name="Pb")
    Ks = cp.Variable((Bs.shape[1], n), name="Ks")
    top = A @ P + P @ A.T + Bs @ Ks + Ks.T @ Bs.T
    L = cp.bmat(
        [
            [top, D, mu * P],
            [D.T, -np.eye(N), np.zeros((N, n))],
            [mu * P, np.zeros((n, N)), -np.eye(n)],
        ]
    )
    L = 0.5 * (L + L.T)  # symmetric by construction; say so to cvxpy
    m = 2 * n + N
    if objective == "feasp":
        t = cp.Variable(name="t")
        iu = np.triu_indices(n)
        # ||(Pb_ij (i <= j), c Ks)|| <= R, divided by c so both parts are O(1) in the solver
        # (m actuators: by the largest c_j, the others' rows scaled to match, exactly)
        cm = float(np.max(c))
        Kn = Ks if np.ndim(c) == 0 else cp.multiply(np.reshape(c / cm, (-1, 1)), Ks)
        x = cp.hstack([cp.vec(P[iu] / cm, order="F"), cp.vec(Kn, order="F")])
        cons = [L << t * np.eye(m), -P << t * np.eye(n), cp.norm(x, 2) <= radius / cm]
        return cp.Problem(cp.Minimize(t), cons), P, Ks, t
    cons = [L << -eps * np.eye(m), P >> eps * np.eye(n)]
    return cp.Problem(cp.Minimize(cp.norm(Ks, 2)), cons), P, Ks, None


def _solve(prob: cp.Problem, name: str) -> None:
    """Solve in place; cvxpy's 'may be inaccurate' warning is dropped (the status is kept
    and the numpy check decides)."""
    with warnings.catch_warnings(), solver_output_to_stderr():
        warnings.filterwarnings("ignore", message="Solution may be inaccurate")
        if name == "SCS":
            prob.solve(solver=cp.SCS, **SCS_OPTIONS)
        else:
            prob.solve(solver=name)


class _NoPoint(Exception):
    """The solver ended without a point (try the next solver)."""


def _infeasible(prob: cp.Problem) -> bool:
    return prob.status in (cp.INFEASIBLE, cp.INFEASIBLE_INACCURATE)


def _run(A, B, D, mu, objective, c, radius, eps, name):
    """Solve the design problem with one solver: (status, Pb, Ks, t*, messages).

    feasp: one solve. min-gain: a feasp solve first, which decides feasibility exactly
    (a point with LHS(8) <= -eps I and Pb >= eps I within the radius exists iff t* <= -eps)
    and quickly; an interior-point solver given the infeasible min-gain problem directly
    can fail instead of proving infeasibility (measured: Clarabel at mu = 1.5).
    """
    prob, P, Ks, t = _build(A, B, D, mu, "feasp", c, radius, eps)
    _solve(prob, name)
    if _infeasible(prob):  # cannot happen in exact arithmetic (t is free)
        raise InfeasibleError(f"LMI (8) is infeasible for mu = {mu:g}: {name} status {prob.status}")
    if t.value is None or P.value is None or Ks.value is None:
        raise _NoPoint(f"solver {name} returned no point (status {prob.status})")
    tv = float(t.value)
    msgs = [f"feasp: min t = {tv:.6g} (radius {radius:g}, {name} status {prob.status})"]
    if objective == "feasp":
        return prob.status, P.value, Ks.value, tv, msgs
    if tv >= 0.0:
        raise InfeasibleError(
            f"LMI (8) is infeasible for mu = {mu:g}: feasp's min t = {tv:.3g} >= 0 "
            f"within radius {radius:g}"
        )
    if tv > -eps:
        raise InfeasibleError(
            f"LMI (8) at mu = {mu:g} has no point with margin eps = {eps:g} within radius "
            f"{radius:g} (feasp's min t = {tv:.3g}); use objective feasp or a smaller eps"
        )
    prob, P, Ks, _ = _build(A, B, D, mu, "min-gain", c, radius, eps)
    _solve(prob, name)
    if _infeasible(prob):
        raise InfeasibleError(
            f"LMI (8) at mu = {mu:g} has no point with margin eps = {eps:g}: "
            f"{name} status {prob.status}"
        )
    if P.value is None or Ks.value is None:
        raise _NoPoint(f"solver {name} returned no point (status {prob.status})")
    return prob.status, P.value, Ks.value, tv, msgs


# ---------------------------------------------------------------------------- design
def design_sfc(
    A,
    B=None,
    D=None,
    mu: float = 0.8,
    *,
    objective: str = "feasp",
    solver: str = "CLARABEL",
    radius: float = FEASP_RADIUS,
    eps: float = MIN_GAIN_EPS,
) -> SFCDesign:
    """Solve LMI (8) (Proposition 1) for an SFC gain K = Kb Pb^-1 and certify it.

    Parameters
    ----------
    A : array (n, n) or Platform
        State matrix (1/s), eq. (4); or a :class:`~jacketctl.model.platform.Platform`
        (B, D omitted, the other arguments by keyword): its matrices, and the design
        remembers it (``design.loop(tau)``).
    B : array (n,)
        Input vector (state units per N s), eq. (4).
    D : array (n, N)
        Force input matrix, eq. (4).
    mu : float
        Bound of the motion-dependent force, eq. (5), > 0 (paper: 0.8).
    objective : {"feasp", "min-gain"}
        Which point of (8) to return (module docstring).
    solver : {"CLARABEL", "SCS", "MOSEK"}
        Requested solver (case-insensitive). If it is not installed or fails, the others
        of CLARABEL, SCS are tried in turn and the result records it (``fallback_from``,
        ``messages``).
    radius : float
        feasp's feasibility radius R (original units), > 0.
    eps : float
        min-gain margin, 0 < eps < 1.

    Returns
    -------
    SFCDesign
        ``certified`` is the independent numpy check only; an uncertified point (e.g. an
        inaccurate solve) is returned with ``certified = False`` and the reasons in
        ``check.reasons``.

    Raises
    ------
    ValueError
        mu <= 0 or non-finite, unknown objective or solver, bad shapes, bad radius/eps.
    InfeasibleError
        (8) has no solution: mu violates :func:`mu_bound`, feasp's t* >= 0 (none within
        the radius), or the solver proves min-gain's problem infeasible.
    DesignError
        Every solver failed.
    """
    A, B, D, platform = plant_of(A, B, D, actuators=True)
    A, B, D, mu = _validate(A, B, D, mu)
    if objective not in OBJECTIVES:
        raise ValueError(
            f"unknown objective {objective!r}; expected one of {', '.join(OBJECTIVES)}"
        )
    name = solver.upper() if isinstance(solver, str) else solver
    if name not in SOLVERS:
        raise ValueError(f"unknown solver {solver!r}; expected one of {', '.join(SOLVERS)}")
    radius = _positive("radius", radius)
    eps = _positive("eps", eps, upper=1.0)

    t_start = time.perf_counter()
    bound = mu_bound(A, B, D)
    if mu > bound * (1.0 + 1e-9):  # the margin keeps rounding of the bound out of the proof
        raise InfeasibleError(
            f"LMI (8) is infeasible for mu = {mu:g}: it needs mu < min over B^T v = 0 of "
            f"|A^T v| / |D^T v| = {bound:.6g}"
        )
    c = _input_scale(B)
    cs = f"{c:g}" if np.ndim(c) == 0 else ", ".join(f"{v:g}" for v in c)
    messages = [f"input scaled by c = {cs} (Kb = c Ks, exact); certificate in original units"]

    installed = set(cp.installed_solvers())
    order = [name] + [s for s in _FALLBACK if s != name]
    used = None
    for cand in order:
        if cand not in installed:
            messages.append(f"solver {cand} is not installed")
            continue
        try:
            status, Pv, Kv, tv, msgs = _run(A, B, D, mu, objective, c, radius, eps, cand)
        except cp.error.SolverError as e:
            messages.append(f"solver {cand} failed: {str(e).splitlines()[0]}")
            continue
        except _NoPoint as e:
            messages.append(str(e))
            continue
        used = cand
        break
    if used is None:
        raise DesignError(f"SFC design failed: {'; '.join(messages[1:])}")
    fallback_from = None if used == name else name
    if fallback_from:
        messages.append(f"fell back from {name} to {used}")
    messages.extend(msgs)

    Pb = np.array(Pv, dtype=float)
    Pb = 0.5 * (Pb + Pb.T)
    if np.ndim(c) == 0:
        Kb = c * np.asarray(Kv, dtype=float).ravel()  # exact: c is a power of two
    else:  # m actuators: row j scaled back by its c_j (exact)
        Kb = np.reshape(c, (-1, 1)) * np.asarray(Kv, dtype=float)
    chk = check_sfc(A, B, D, Pb, Kb, mu)
    if objective == "feasp" and tv >= 0.0 and not chk.certified:
        raise InfeasibleError(
            f"LMI (8) is infeasible for mu = {mu:g}: feasp's min t = {tv:.3g} >= 0 "
            f"within radius {radius:g}"
        )
    if objective == "min-gain":
        messages.append(f"min-gain: ||Kb||_2 = {np.linalg.norm(Kb):.6g} (eps = {eps:g})")
    # K = Kb Pb^-1 (a row; (m, n) for m actuators), as check_sfc computes it
    gain = gain_from_barred(Pb, Kb)
    solve_s = time.perf_counter() - t_start
    if not chk.certified:
        messages.append("not certified: " + "; ".join(chk.reasons))

    dm: float | None
    if chk.closed_loop_abscissa < 0.0:
        try:
            dm = delay_margin(A, B, gain)
        except ValueError as e:  # e.g. A with an eigenvalue on the imaginary axis
            dm = None
            messages.append(f"delay margin not computed: {e}")
    else:
        dm = 0.0  # A + B K not Hurwitz: no margin (delay.DelayAnalysis convention)
    return SFCDesign(
        gain=gain,
        Pb=Pb,
        Kb=Kb,
        mu=mu,
        objective=objective,
        solver=used,
        solver_status=str(status),
        fallback_from=fallback_from,
        messages=tuple(messages),
        check=chk,
        certified=bool(chk.certified),
        lmi_max_eig=float(chk.lmi_max_eig),
        delay_margin_s=None if dm is None else float(dm),
        solve_s=solve_s,
        platform=platform,
    )
