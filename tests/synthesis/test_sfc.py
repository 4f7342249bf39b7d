"""SFC design, Proposition 1, eq. (8): certified gains with Clarabel and SCS."""

import functools

import cvxpy as cp
import numpy as np
import pytest
import scipy.linalg as sla

from jacketctl.analysis.margin import delay_margin
from jacketctl.io.gains import NAMED_GAINS
from jacketctl.model.presets import PRESETS
from jacketctl.synthesis import sfc
from jacketctl.synthesis.certificates import check_sfc
from jacketctl.synthesis.sfc import DesignError, InfeasibleError, design_sfc, mu_bound

A, B, D = PRESETS["paper"].platform.matrices()
MU = PRESETS["paper"].mu


@functools.cache
def _design(solver: str, objective: str) -> sfc.SFCDesign:
    return design_sfc(A, B, D, MU, objective=objective, solver=solver)


def _closed_loop_form(Pb, Kb, mu=MU):
    """(8) by congruence diag(P, I, I), P = Pb^-1, and a Schur complement on the last block:
    [[P Acl + Acl^T P + mu^2 I, P D], [D^T P, -I]], Acl = A + B K, K = Kb P."""
    P = np.linalg.inv(Pb)
    P = 0.5 * (P + P.T)
    K = np.asarray(Kb) @ P
    Acl = A + np.outer(B, K)
    M = np.block([[P @ Acl + Acl.T @ P + mu**2 * np.eye(6), P @ D], [D.T @ P, -np.eye(2)]])
    return 0.5 * (M + M.T)


@pytest.mark.parametrize("objective", ["feasp", "min-gain"])
@pytest.mark.parametrize("solver", ["CLARABEL", "SCS"])
def test_design_certified(solver, objective):
    d = _design(solver, objective)
    assert d.solver == solver and d.fallback_from is None
    assert d.objective == objective and d.mu == MU
    assert d.certified and d.check.certified and d.check.reasons == ()
    assert d.lmi_max_eig == d.check.lmi_max_eig < 0
    assert d.gain.shape == (6,) and d.Pb.shape == (6, 6) and d.Kb.shape == (6,)
    # K = Kb Pb^-1 and it stabilises A + B K
    np.testing.assert_allclose(d.gain @ d.Pb, d.Kb, rtol=1e-10, atol=1e-8 * np.abs(d.Kb).max())
    assert np.max(np.linalg.eigvals(A + np.outer(B, d.gain)).real) < 0
    # certificate recomputed here, in the original coordinates
    assert check_sfc(A, B, D, d.Pb, d.Kb, MU).certified
    assert np.linalg.eigvalsh(d.Pb)[0] > 0
    assert d.delay_margin_s == pytest.approx(delay_margin(A, B, d.gain), rel=1e-12)
    assert 0 < d.solve_s < 10


def test_feasp_margin_is_t_on_pb_too():
    # feasp relaxes Pb > 0 by the same t: the returned Pb >= |t| I (within solver tolerance)
    d = _design("CLARABEL", "feasp")
    assert np.linalg.eigvalsh(d.Pb)[0] >= -d.lmi_max_eig * (1 - 1e-6)
    # the radius bounds the decision vector (Pb_ij, i <= j; Kb) in original units
    x = np.concatenate([d.Pb[np.triu_indices(6)], d.Kb])
    assert np.linalg.norm(x) <= sfc.FEASP_RADIUS * (1 + 1e-6)


def test_min_gain_margin():
    d = _design("CLARABEL", "min-gain")
    eps = sfc.MIN_GAIN_EPS
    assert d.lmi_max_eig <= -eps * (1 - 1e-6)
    assert np.linalg.eigvalsh(d.Pb)[0] >= eps * (1 - 1e-6)
    # ||K|| <= ||Kb|| / eps, and it is smaller than feasp's gain
    assert np.linalg.norm(d.gain) <= np.linalg.norm(d.Kb) / eps
    assert np.linalg.norm(d.gain) < np.linalg.norm(_design("CLARABEL", "feasp").gain)


@pytest.mark.parametrize("objective", ["feasp", "min-gain"])
def test_solvers_agree(objective):
    # A definite objective: Clarabel and SCS return the same point up to tolerances.
    c, s = _design("CLARABEL", objective), _design("SCS", objective)
    np.testing.assert_allclose(s.gain, c.gain, rtol=0, atol=1e-3 * np.abs(c.gain).max())
    assert s.delay_margin_s == pytest.approx(c.delay_margin_s, rel=1e-3)


def test_check_agrees_with_closed_loop_lyapunov_form():
    d = _design("CLARABEL", "feasp")
    assert np.linalg.eigvalsh(_closed_loop_form(d.Pb, d.Kb))[-1] < 0
    rng = np.random.default_rng(3)
    signs = []
    for scale in np.geomspace(1e-3, 3.0, 40):
        Kb = d.Kb + scale * np.abs(d.Kb).max() * rng.standard_normal(6)
        e8 = check_sfc(A, B, D, d.Pb, Kb, MU).lmi_max_eig
        ecl = np.linalg.eigvalsh(_closed_loop_form(d.Pb, Kb))[-1]
        assert (e8 < 0) == (ecl < 0), (scale, e8, ecl)
        signs.append(e8 < 0)
    assert any(signs) and not all(signs)  # both outcomes were exercised


@pytest.mark.parametrize(
    "tamper",
    [
        lambda Pb, Kb: (Pb, -Kb),
        lambda Pb, Kb: (Pb, np.zeros(6)),
        lambda Pb, Kb: (Pb, 1.5 * Kb),
        lambda Pb, Kb: (-Pb, Kb),
        lambda Pb, Kb: (Pb - 1.01 * np.linalg.eigvalsh(Pb)[0] * np.eye(6), Kb),  # indefinite
        lambda Pb, Kb: (Pb + 5.0 * np.eye(6), Kb),
        lambda Pb, Kb: (np.zeros((6, 6)), Kb),  # singular
    ],
)
def test_tampered_certificate_fails(tamper):
    d = _design("CLARABEL", "feasp")
    Pb, Kb = tamper(d.Pb.copy(), d.Kb.copy())
    chk = check_sfc(A, B, D, Pb, Kb, MU)
    assert not chk.certified and chk.reasons


@pytest.mark.parametrize("objective", ["feasp", "min-gain"])
@pytest.mark.parametrize("mu", [1e6, 2.0])
def test_infeasible(mu, objective):
    # 1e6 violates the necessary condition mu < mu_bound; 2.0 passes it, the solver decides
    with pytest.raises(InfeasibleError, match="infeasible") as ei:
        design_sfc(A, B, D, mu, objective=objective)
    assert "\n" not in str(ei.value)
    assert isinstance(ei.value, DesignError) and isinstance(ei.value, RuntimeError)


def test_mu_bound_screens_without_solver(monkeypatch):
    bound = mu_bound(A, B, D)
    assert 3.0 < bound < 3.5  # 3.305 for the paper's model
    monkeypatch.setattr(sfc, "_solve", lambda *a: pytest.fail("solver called"))
    with pytest.raises(InfeasibleError, match="needs mu <"):
        design_sfc(A, B, D, 1.01 * bound)


def test_mu_bound_is_necessary():
    # the bound's argument: for B^T v = 0, (8)'s form at [v; D^T v; mu Pb v] needs
    # mu < |A^T v| / |D^T v|; the minimiser attains the bound
    rng = np.random.default_rng(0)
    V = sla.null_space(B.reshape(1, -1))
    ratios = []
    for _ in range(2000):
        v = V @ rng.standard_normal(5)
        if np.linalg.norm(D.T @ v) > 1e-12:
            ratios.append(np.linalg.norm(A.T @ v) / np.linalg.norm(D.T @ v))
    assert min(ratios) >= mu_bound(A, B, D) * (1 - 1e-9)


def test_published_gain_is_certifiable():
    """Finding: the source's K = paper-sfc satisfies (8) with some Pb.

    Fixed-K LMI feasibility in P (the closed-loop form of (8)); the resulting (Pb = P^-1,
    Kb = K Pb) passes check_sfc. Cross-check by the bounded-real lemma: the LMI is feasible
    iff ||mu (sI - A - B K)^-1 D||_inf < 1 (0.684 here): the Hamiltonian at gamma = 1 has no
    imaginary-axis eigenvalue.
    """
    K = np.array(NAMED_GAINS["paper-sfc"])
    Acl = A + np.outer(B, K)
    P = cp.Variable((6, 6), symmetric=True)
    M = cp.bmat([[P @ Acl + Acl.T @ P + MU**2 * np.eye(6), P @ D], [D.T @ P, -np.eye(2)]])
    t = cp.Variable()
    # feasp-style (t also on -P, a radius): well posed, Clarabel reports "optimal"
    prob = cp.Problem(
        cp.Minimize(t),
        [0.5 * (M + M.T) << t * np.eye(8), -P << t * np.eye(6), cp.norm(P, "fro") <= 1e3],
    )
    prob.solve(solver="CLARABEL")
    assert prob.status == "optimal" and t.value < -0.1
    Pb = np.linalg.inv(P.value)
    Pb = 0.5 * (Pb + Pb.T)
    chk = check_sfc(A, B, D, Pb, K @ Pb, MU)
    assert chk.certified, chk.reasons
    H = np.block([[Acl, D @ D.T], [-(MU**2) * np.eye(6), -Acl.T]])
    assert np.min(np.abs(np.linalg.eigvals(H).real)) > 1e-3


@pytest.mark.parametrize("solver", ["CLARABEL", "SCS"])
def test_deterministic(solver):
    a = design_sfc(A, B, D, MU, solver=solver)
    b = design_sfc(A, B, D, MU, solver=solver)
    np.testing.assert_array_equal(a.gain, b.gain)
    np.testing.assert_array_equal(a.Pb, b.Pb)


def test_solver_name_case_insensitive():
    d = design_sfc(A, B, D, MU, solver="clarabel")
    np.testing.assert_array_equal(d.gain, _design("CLARABEL", "feasp").gain)


def test_fallback_when_not_installed():
    if "MOSEK" in cp.installed_solvers():
        pytest.skip("MOSEK is installed")
    d = design_sfc(A, B, D, MU, solver="MOSEK")
    assert d.solver == "CLARABEL" and d.fallback_from == "MOSEK" and d.certified
    assert any("MOSEK is not installed" in m for m in d.messages)
    assert any("fell back from MOSEK to CLARABEL" in m for m in d.messages)


def test_fallback_when_solver_fails(monkeypatch):
    real = sfc._solve

    def broken(prob, name):
        if name == "CLARABEL":
            raise cp.error.SolverError("simulated failure")
        real(prob, name)

    monkeypatch.setattr(sfc, "_solve", broken)
    d = design_sfc(A, B, D, MU)
    assert d.solver == "SCS" and d.fallback_from == "CLARABEL" and d.certified
    assert any("CLARABEL failed: simulated failure" in m for m in d.messages)


def test_all_solvers_fail(monkeypatch):
    def broken(prob, name):
        raise cp.error.SolverError("simulated failure")

    monkeypatch.setattr(sfc, "_solve", broken)
    with pytest.raises(DesignError, match="SFC design failed") as ei:
        design_sfc(A, B, D, MU)
    assert not isinstance(ei.value, InfeasibleError) and "\n" not in str(ei.value)


def test_result_is_frozen():
    d = _design("CLARABEL", "feasp")
    with pytest.raises(AttributeError):
        d.gain = None


@pytest.mark.parametrize(
    "kwargs,needle",
    [
        ({"mu": 0.0}, "mu"),
        ({"mu": -0.8}, "mu"),
        ({"mu": float("nan")}, "mu"),
        ({"mu": float("inf")}, "mu"),
        ({"mu": "x"}, "mu"),
        ({"mu": True}, "mu"),
        ({"objective": "bogus"}, "objective"),
        ({"solver": "GUROBI"}, "solver"),
        ({"solver": None}, "solver"),
        ({"A": np.zeros((6, 5))}, "A must"),
        ({"A": np.full((6, 6), np.nan)}, "finite"),
        ({"B": np.zeros(5)}, "B must"),
        ({"D": np.zeros((5, 2))}, "D must"),
        ({"D": np.zeros((6, 0))}, "D must"),
        ({"radius": 0.0}, "radius"),
        ({"eps": 1.0}, "eps"),
    ],
)
def test_invalid_arguments(kwargs, needle):
    args = {"A": A, "B": B, "D": D, "mu": MU}
    args.update(kwargs)
    with pytest.raises(ValueError, match=needle) as ei:
        design_sfc(args.pop("A"), args.pop("B"), args.pop("D"), args.pop("mu"), **args)
    assert "\n" not in str(ei.value)
