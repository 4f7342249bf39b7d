"""Jensen / Wirtinger / Bessel-Legendre conditions: numpy builder vs cvxpy form, fixed-K
analysis on the paper's model, synthesis, certificates, argument checks."""

from __future__ import annotations

import cvxpy as cp
import numpy as np
import pytest

from jacketctl.analysis.margin import delay_margin
from jacketctl.io.gains import NAMED_GAINS
from jacketctl.model.presets import PRESETS
from jacketctl.synthesis import lkf
from jacketctl.synthesis.certificates import lmi22
from jacketctl.synthesis.conditions import (
    CONDITIONS,
    block_layout,
    check_condition,
    lkf_lmi,
)

pytestmark = pytest.mark.filterwarnings("ignore:Solution may be inaccurate")

MU = PRESETS["paper"].mu
K_PAPER = np.asarray(NAMED_GAINS["paper-sfc"], dtype=float)


@pytest.fixture(scope="module")
def plant():
    return PRESETS["paper"].platform.matrices()


def _spd(rng, k):
    X = rng.standard_normal((k, k))
    return X @ X.T + np.eye(k)


# ------------------------------------------------------------------ builders
@pytest.mark.parametrize("condition", CONDITIONS)
@pytest.mark.parametrize("mu", [0.8, 0.0])
def test_numpy_builder_matches_cvxpy_expression(plant, condition, mu):
    """The explicit numpy blocks equal the G-form cvxpy expression the solver uses."""
    A, B, D = plant
    rng = np.random.default_rng(1)
    n = A.shape[0]
    K = 300.0 * rng.standard_normal(n)
    L = block_layout(condition, n, D.shape[1], mu)
    P, Q, R = _spd(rng, L.p_size), _spd(rng, n), _spd(rng, n)
    Pv = cp.Variable(P.shape, symmetric=True)
    Qv = cp.Variable((n, n), symmetric=True)
    Rv = cp.Variable((n, n), symmetric=True)
    Pv.value, Qv.value, Rv.value = P, Q, R
    tau = cp.Parameter(nonneg=True, value=0.07)
    expr = lkf._analysis_expr(cp, L, A, np.outer(B, K), D, np.ones(n), tau, mu, Pv, Qv, Rv,
                              1.0)
    M = lkf_lmi(condition, A, B, D, K, P, Q, R, 0.07, mu)
    assert expr.shape == M.shape == (L.size, L.size)
    np.testing.assert_allclose(expr.value, M, rtol=1e-12, atol=1e-9 * np.abs(M).max())


def test_jensen_is_eq22(plant):
    A, B, D = plant
    rng = np.random.default_rng(2)
    P, Q, R = (_spd(rng, 6) for _ in range(3))
    M = lkf_lmi("jensen", A, B, D, K_PAPER, P, Q, R, 0.05, MU)
    np.testing.assert_allclose(M, lmi22(A, B, D, K_PAPER, P, Q, R, 0.05, MU), atol=1e-9)


# ------------------------------------------------------------------ analysis, fixed K
@pytest.fixture(scope="module")
def paper_analysis(plant):
    A, B, D = plant
    return {c: lkf.max_certified_delay_fixed_gain(c, A, B, D, K_PAPER, MU, tol=2e-4)
            for c in CONDITIONS}


def test_new_conditions_certify_at_least_jensen(paper_analysis):
    j = paper_analysis["jensen"].max_certified_tau
    w = paper_analysis["wirtinger"].max_certified_tau
    bl = paper_analysis["bessel-legendre"].max_certified_tau
    assert j > 0.03  # measured 0.0406 s for the published SFC gain (margin 0.0444 s)
    assert w >= j and bl >= j
    assert bl >= w - 2e-4  # the hierarchy, up to the bisection tolerance
    dm = paper_analysis["jensen"].delay_margin_s
    for r in paper_analysis.values():
        assert r.max_certified_tau <= dm  # sufficient conditions never pass the exact margin


def test_certificates_verified_independently_and_tampered_fail(plant, paper_analysis):
    A, B, D = plant
    for c, r in paper_analysis.items():
        cert = r.certificate
        assert cert is not None and cert.certified
        chk = check_condition(c, A, B, D, K_PAPER, cert.P, cert.Q, cert.R, cert.tau, MU)
        assert chk.certified and chk.lmi_max_eig < -1e-8 * chk.lmi_norm
        # Tampered: another gain, a sign flip, a longer delay, a wrong-size P.
        assert not check_condition(c, A, B, D, 3 * K_PAPER, cert.P, cert.Q, cert.R, cert.tau,
                                   MU).certified
        assert not check_condition(c, A, B, D, K_PAPER, -cert.P, cert.Q, cert.R, cert.tau,
                                   MU).certified
        assert not check_condition(c, A, B, D, K_PAPER, cert.P, cert.Q, cert.R, 3 * cert.tau,
                                   MU).certified
        bad = check_condition(c, A, B, D, K_PAPER, np.eye(5), cert.Q, cert.R, cert.tau, MU)
        assert not bad.certified and bad.reasons


def test_mu0_conservatism_below_margin(plant):
    A, B, D = plant
    r = lkf.max_certified_delay_fixed_gain("bessel-legendre", A, B, D, K_PAPER, 0.0, tol=2e-4)
    dm = delay_margin(A, B, K_PAPER)
    assert 0.99 * dm <= r.max_certified_tau <= dm  # measured 0.9980 of the exact margin


# ------------------------------------------------------------------ synthesis
@pytest.mark.parametrize("condition", ["wirtinger", "bessel-legendre"])
def test_synthesis_certifies_beyond_paper_delay(plant, condition):
    A, B, D = plant
    d = lkf.design_condition(condition, A, B, D, 0.12, MU)
    c = d.certificate
    assert d.certified
    assert check_condition(condition, A, B, D, d.gain, c.P, c.Q, c.R, 0.12, MU).certified
    assert d.delay_margin_s is not None and d.delay_margin_s > 0.12


def test_synthesis_infeasible_is_reported(plant):
    A, B, D = plant
    with pytest.raises(lkf.InfeasibleError):
        lkf.design_condition("jensen", A, B, D, 0.3, MU, eps_grid=((3.0, 0.0),))


# ------------------------------------------------------------------ arguments
def test_invalid_arguments(plant):
    A, B, D = plant
    with pytest.raises(ValueError):
        lkf.certify_delay("nope", A, B, D, K_PAPER, 0.01)
    with pytest.raises(ValueError):
        lkf.certify_delay("jensen", A, B, D, K_PAPER, -0.01)
    with pytest.raises(ValueError):
        lkf.certify_delay("jensen", A, B, D, K_PAPER[:5], 0.01)
    with pytest.raises(ValueError):
        lkf.certify_delay("jensen", A, B, D, K_PAPER, 0.01, mu=-1.0)
    with pytest.raises(ValueError):
        lkf.certify_delay("jensen", A, B, D, K_PAPER, 0.01, solver="nope")
    with pytest.raises(ValueError):
        lkf.max_certified_delay_fixed_gain("jensen", A, B, D, K_PAPER, tol=0.0)
    with pytest.raises(ValueError):
        lkf.design_condition("wirtinger", A, B, D, 0.0)
    with pytest.raises(ValueError):
        lkf.design_condition("wirtinger", A, B, D, 0.1, eps_grid=())
    with pytest.raises(ValueError):
        lkf.max_certified_delay("wirtinger", A, B, D, tol=-1.0)
    with pytest.raises(ValueError):
        lkf_lmi("wirtinger", A, B, D, K_PAPER, np.eye(6), np.eye(6), np.eye(6), 0.1, MU)
