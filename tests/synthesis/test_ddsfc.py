"""DDSFC design (Propositions 2-3): CCL of (26), (27), (30), certificate of (22)."""

from __future__ import annotations

import cvxpy as cp
import numpy as np
import pytest

from jacketctl.analysis.margin import delay_margin
from jacketctl.model.presets import PRESETS
from jacketctl.synthesis import ddsfc
from jacketctl.synthesis.certificates import check_ddsfc
from jacketctl.synthesis.ddsfc import design_ddsfc, max_certified_delay
from jacketctl.synthesis.errors import DesignError, NotConvergedError

pytestmark = pytest.mark.filterwarnings("ignore:Solution may be inaccurate")

MU = PRESETS["paper"].mu


@pytest.fixture(scope="module")
def plant():
    return PRESETS["paper"].platform.matrices()


@pytest.fixture(scope="module")
def design08(plant):
    # Default settings: SCS-driven CCL (~70 iterations, ~1 s), certificate by Clarabel.
    A, B, D = plant
    return design_ddsfc(A, B, D, 0.08, MU)


def test_design_at_80ms_certified(plant, design08):
    A, B, D = plant
    d = design08
    assert d.certified and d.check.certified
    assert d.lmi_max_eig < -1e-8 * d.check.lmi_norm
    assert d.iterations > 0 and d.proved_by in ("(22) fixed-K LMI", "(13) at iterate")
    assert d.gain.shape == (6,) and d.P.shape == d.Q.shape == d.R.shape == (6, 6)
    assert len(d.history) == d.iterations + 1
    # Independent re-check of the returned certificate in the original variables.
    assert check_ddsfc(A, B, D, d.gain, d.P, d.Q, d.R, 0.08, MU).certified
    assert d.solver == "CLARABEL" and d.ccl_solver == "SCS"


def test_design_at_80ms_certified_with_clarabel_ccl(plant):
    # The issue asks for the 0.08 s design to certify with Clarabel: here Clarabel runs
    # every CCL step as well as the (22) certificate (~5 s).
    A, B, D = plant
    d = design_ddsfc(A, B, D, 0.08, MU, ccl_solver="CLARABEL")
    assert d.certified and d.solver == d.ccl_solver == "CLARABEL"
    assert check_ddsfc(A, B, D, d.gain, d.P, d.Q, d.R, 0.08, MU).certified
    assert delay_margin(A, B, d.gain) > 0.08


def test_scs_cone_data_matches_cvxpy_problem(plant):
    # The hand-built SCS cone program is the cvxpy CCL problem: same optimum at iteration 0.
    A, B, D = plant
    s = ddsfc._Scaled.of(A, B, D)
    fast = ddsfc._SCSCCL(s, 0.08, MU, eps=1e-6, max_iters=100_000)
    ref = ddsfc._CCL(cp, s, 0.08, MU, "CLARABEL")
    assert fast.step() and ref.step()
    f, r = fast.values(), ref.values()
    assert f["objective"] == pytest.approx(r["objective"], rel=1e-3)
    # The SCS point satisfies (26) to SCS's accuracy, checked against certificates.lmi13.
    from jacketctl.synthesis.certificates import lmi13

    M = lmi13(s.A, s.B.ravel(), s.D, f["Pb"], f["Qb"], f["Rb"], f["Kb"], 0.08, MU, S=f["S"])
    # (s.G = T only enters the mu block; rebuild it with G for the comparison)
    n = s.A.shape[0]
    M[-n:, :n] = MU * s.G @ f["Pb"]
    M[:n, -n:] = M[-n:, :n].T
    assert np.linalg.eigvalsh(0.5 * (M + M.T))[-1] < 1e-4
    # The linearised objective's c reproduces (29) at the point.
    lin = [f[k] for k in ddsfc._LIN_ORDER]
    fast.set_lin(lin)
    x = fast._sol["x"]
    want = sum(np.sum(a * f[b]) for a, b in zip(
        lin, ("Sbar", "S", "Lbar", "Pb", "Mbar", "Rb"), strict=True))
    assert float(fast._c() @ x) == pytest.approx(want, rel=1e-9)


def test_design_delay_margin_above_design_delay(plant, design08):
    A, B, _ = plant
    dm = delay_margin(A, B, design08.gain)
    assert dm is not None and dm > 0.08
    assert design08.delay_margin_s == pytest.approx(dm)


def test_tampered_certificate_fails(plant, design08):
    A, B, D = plant
    d = design08
    assert not check_ddsfc(A, B, D, d.gain * 3.0, d.P, d.Q, d.R, 0.08, MU).certified
    assert not check_ddsfc(A, B, D, d.gain, -d.P, d.Q, d.R, 0.08, MU).certified
    # The certificate of 0.08 s does not prove a much longer delay.
    assert not check_ddsfc(A, B, D, d.gain, d.P, d.Q, d.R, 0.3, MU).certified


def test_small_delay_certified_by_warm_start(plant):
    A, B, D = plant
    d = design_ddsfc(A, B, D, 0.03, MU, warm_start=True)
    assert d.certified and d.iterations == 0 and "warm start" in d.proved_by
    assert d.delay_margin_s > 0.03


def test_small_delay_certified_at_relaxation_point(plant):
    # Why the eps warm start is off by default: the relaxation's own K already certifies.
    A, B, D = plant
    d = design_ddsfc(A, B, D, 0.03, MU)
    assert d.certified and d.iterations == 0 and "warm start" not in d.proved_by


def test_every_iteration_schedule_certifies(plant, design08):
    # test_every=1 tests (22) at every iterate (the user loop's schedule). The CCL sequence
    # does not depend on the schedule, so it cannot stop later than the adaptive one.
    A, B, D = plant
    d = design_ddsfc(A, B, D, 0.08, MU, test_every=1)
    assert d.certified and d.iterations <= design08.iterations


def test_not_converged_carries_best_residual(plant):
    A, B, D = plant
    seen = []
    with pytest.raises(NotConvergedError) as ei:
        design_ddsfc(A, B, D, 0.08, MU, max_iter=1, warm_start=False,
                     progress=lambda i, o, r: seen.append((i, o, r)))
    e = ei.value
    assert isinstance(e, DesignError) and e.iterations == 1
    assert np.isfinite(e.best_residual) and e.best_residual > 0
    assert "\n" not in str(e) and "best residual" in str(e)
    assert [s[0] for s in seen] == [0, 1]


def test_problems_built_once(plant, monkeypatch):
    A, B, D = plant
    built = []
    orig = cp.Problem

    class Counting(orig):
        def __init__(self, *a, **k):
            super().__init__(*a, **k)
            built.append(self)

    monkeypatch.setattr(cp, "Problem", Counting)
    import scs

    workspaces = []
    orig_scs = scs.SCS

    class CountingSCS(orig_scs):
        def __init__(self, *a, **k):
            super().__init__(*a, **k)
            workspaces.append(self)

    monkeypatch.setattr(scs, "SCS", CountingSCS)
    counts = []
    for ccl_solver in ("SCS", "CLARABEL"):
        for k in (1, 4):
            built.clear()
            workspaces.clear()
            with pytest.raises(NotConvergedError):
                design_ddsfc(A, B, D, 0.08, MU, max_iter=k, ccl_solver=ccl_solver,
                             test_every=1)
            counts.append((len(built), len(workspaces)))
    # SCS CCL: one SCS workspace and the (22) test problem; cvxpy CCL: two DPP problems.
    assert counts == [(1, 1), (1, 1), (2, 0), (2, 0)]
    assert all(p.is_dpp() for p in built)


def test_ccl_problem_is_dpp(plant):
    A, B, D = plant
    s = ddsfc._Scaled.of(A, B, D)
    ccl = ddsfc._CCL(cp, s, 0.08, MU, "CLARABEL")
    assert ccl.problem.is_dpp() and ccl.problem.parameters()
    assert ddsfc._Phase22(cp, s, 0.08, MU, "CLARABEL").problem.is_dpp()


def test_scaling_is_exact(plant):
    A, B, D = plant
    s = ddsfc._Scaled.of(A, B, D)
    K = np.array([-1573.4, -224.9, 212.2, 1688.8, 391.2, -1365.9])
    assert np.array_equal(s.gain(s.gain_s(K)), K)
    T = np.diag(s.t)
    np.testing.assert_array_equal(T @ s.A @ np.linalg.inv(T), A)


def test_max_certified_delay_small(plant):
    A, B, D = plant
    r = max_certified_delay(A, B, D, MU, tol=0.01, tau_hi=0.05, max_iter=2)
    lo, hi = r.bracket
    assert hi - lo <= 0.01 and r.max_certified_tau == lo > 0
    assert r.design is not None and r.design.certified and r.design.tau == lo
    assert all(len(t) == 3 for t in r.designs)


@pytest.mark.parametrize(
    "kw",
    [
        {"tau": 0.0},
        {"tau": -1.0},
        {"tau": float("nan")},
        {"tau": "0.08"},
        {"mu": 0.0},
        {"max_iter": 0},
        {"max_iter": 2.5},
        {"solver": "NOPE"},
        {"ccl_solver": "NOPE"},
        {"relax": -0.1},
        {"relax": float("inf")},
        {"test_every": 0},
    ],
)
def test_invalid_arguments(plant, kw):
    A, B, D = plant
    args = {"tau": 0.08, "mu": MU} | kw
    tau, mu = args.pop("tau"), args.pop("mu")
    with pytest.raises(ValueError) as ei:
        design_ddsfc(A, B, D, tau, mu, **args)
    assert "\n" not in str(ei.value)


def test_invalid_shapes_and_tol(plant):
    A, B, D = plant
    with pytest.raises(ValueError):
        design_ddsfc(A[:5], B, D, 0.08)
    with pytest.raises(ValueError):
        design_ddsfc(A, B[:5], D, 0.08)
    with pytest.raises(ValueError):
        max_certified_delay(A, B, D, tol=0.0)
    with pytest.raises(ValueError):
        max_certified_delay(A, B, D, tau_hi=-1.0)
