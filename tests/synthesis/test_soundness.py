"""Soundness of the delay-dependent conditions, tested so that it can fail.

* an independent oracle for the Jensen / Wirtinger / Bessel-Legendre matrices: the
  Lyapunov-Krasovskii derivative along a polynomial history, computed by quadrature and a
  complex-step derivative of V, against zeta^T Phi zeta (Phi from the numpy builder);
* direct checks: no condition certifies 1.01 x the exact margin, for many gains;
* searches that go past the margin (so a certificate there is seen, and raises);
* property tests (hypothesis) on random stabilising gains and random plants;
* the hierarchy Bessel-Legendre >= Wirtinger >= Jensen on each condition's own solve;
* ``status`` / ``outcomes`` of a search with solver failures; lifted certificates.
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg as sla
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from jacketctl.analysis.margin import delay_margin
from jacketctl.io.gains import NAMED_GAINS
from jacketctl.model.presets import PRESETS
from jacketctl.synthesis import lkf, tvd
from jacketctl.synthesis.certificates import CertificateCheck
from jacketctl.synthesis.conditions import CONDITIONS, block_layout, check_condition, lkf_lmi
from jacketctl.synthesis.errors import SoundnessError

pytestmark = pytest.mark.filterwarnings("ignore:Solution may be inaccurate")

MU = PRESETS["paper"].mu
K_PAPER = np.asarray(NAMED_GAINS["paper-sfc"], dtype=float)
A_P, B_P, D_P = PRESETS["paper"].platform.matrices()


# ------------------------------------------------------------------ random systems
def _random_plant(rng, n: int):
    """Random plant with one unstable mode (so every stabilising K has a finite margin),
    and an LQR gain with random weights that stabilises A + B K."""
    while True:
        A = rng.standard_normal((n, n))
        ev = np.linalg.eigvals(A)
        if ev.real.max() > 0.1:
            break
    B = rng.standard_normal(n)
    D = rng.standard_normal((n, 1))
    return A, B, D, _lqr_gain(rng, A, B)


def _lqr_gain(rng, A, B):
    n = A.shape[0]
    W = rng.standard_normal((n, n))
    Qw = W @ W.T + 0.1 * np.eye(n)
    r = 10.0 ** rng.uniform(-1, 1)
    X = sla.solve_continuous_are(A, B.reshape(n, 1), Qw, np.array([[r]]))
    return -(B @ X) / r


def _paper_gain(rng):
    """A stabilising gain of the paper's model: LQR with random diagonal state weights."""
    n = A_P.shape[0]
    s = 10.0 ** rng.uniform(-1, 1, n)
    X = sla.solve_continuous_are(A_P, B_P.reshape(n, 1), np.diag(s * 1e6), np.array([[1e-3]]))
    return -(B_P @ X) / 1e-3


def _finite_margin(A, B, K):
    if not np.max(np.linalg.eigvals(A + np.outer(B, K)).real) < 0:
        return None
    return delay_margin(A, B, K)


# ------------------------------------------------------------------ oracle
_GL_R, _GL_W = np.polynomial.legendre.leggauss(16)
_GL_R, _GL_W = 0.5 * (_GL_R + 1.0), 0.5 * _GL_W  # nodes and weights on [0, 1]


def _legendre01(k: int, r):
    """Shifted Legendre polynomial p_k on [0, 1] (numpy's Legendre basis at 2 r - 1)."""
    return np.polynomial.legendre.Legendre.basis(k)(2.0 * r - 1.0)


@settings(max_examples=25, deadline=None)
@given(st.integers(0, 2**32 - 1), st.sampled_from(CONDITIONS), st.booleans())
def test_matrices_equal_lkf_derivative_by_quadrature(seed, condition, with_f):
    """zeta^T Phi zeta - (V' + mu^2 |x|^2 - |f|^2) = tau int x'^T R x' - sum (2k+1) c_k^T R c_k.

    History: x(s) a random polynomial (so x' is exact). V(t) is evaluated by Gauss-Legendre
    quadrature (exact here) and V' by a complex-step derivative in t; A is corrected so that
    the polynomial's x'(t) is A x + Ad x_h + D f. The c_k are quadratures of p_k x', not the
    closed forms the builder uses; Phi is M with the r and m Schur blocks eliminated.
    """
    rng = np.random.default_rng(seed)
    n, nf, deg = 3, 2, 5
    N = CONDITIONS.index(condition)
    mu = float(rng.uniform(0.2, 2.0)) if with_f else 0.0
    tau = float(rng.uniform(0.2, 1.5))
    t0 = float(rng.uniform(-1, 1))
    coef = rng.standard_normal((deg + 1, n))  # x(s) = sum_j coef_j s^j

    def x_of(s):
        return sum(np.multiply.outer(s ** j, coef[j]) for j in range(deg + 1))

    def xd_of(s):
        return sum(j * np.multiply.outer(s ** (j - 1), coef[j]) for j in range(1, deg + 1))

    B = rng.standard_normal(n)
    K = rng.standard_normal(n)
    D = rng.standard_normal((n, nf))
    Ad = np.outer(B, K)
    L = block_layout(condition, n, nf, mu)
    Pr = rng.standard_normal((L.p_size, L.p_size))
    P = Pr + Pr.T
    Qr = rng.standard_normal((n, n))
    Q = Qr + Qr.T
    Rr = rng.standard_normal((n, n))
    R = Rr @ Rr.T + 0.5 * np.eye(n)
    f = rng.standard_normal(nf) if with_f else np.zeros(nf)
    x, xh = x_of(np.array(t0)), x_of(np.array(t0 - tau))
    A0 = rng.standard_normal((n, n))
    A = A0 + np.outer(xd_of(np.array(t0)) - A0 @ x - Ad @ xh - D @ f, x) / (x @ x)

    def V(t):
        s = t - tau + tau * _GL_R  # complex for the complex step
        X, Xd = x_of(s), xd_of(s)
        # xi = [x(t); tau v_0; ...], tau v_k = int p_k x ds.
        xi = [x_of(np.array(t))] + [tau * np.sum((_GL_W * _legendre01(k, _GL_R))[:, None] * X,
                                                 axis=0) for k in range(N)]
        xi = np.concatenate(xi)
        quad_Q = tau * np.sum(_GL_W * np.einsum("ij,jk,ik->i", X, Q, X))
        quad_R = tau * tau * np.sum(_GL_W * (tau * _GL_R) * np.einsum("ij,jk,ik->i", Xd, R, Xd))
        return xi @ P @ xi + quad_Q + quad_R

    h = 1e-30
    Vdot = V(t0 + 1j * h).imag / h
    s = t0 - tau + tau * _GL_R
    X, Xd = x_of(s), xd_of(s)
    v = [np.sum((_GL_W * _legendre01(k, _GL_R))[:, None] * X, axis=0) for k in range(N)]
    c = [tau * np.sum((_GL_W * _legendre01(k, _GL_R))[:, None] * Xd, axis=0)
         for k in range(N + 1)]
    int_R = tau * tau * np.sum(_GL_W * np.einsum("ij,jk,ik->i", Xd, R, Xd))
    gap = int_R - sum((2 * k + 1) * (ck @ R @ ck) for k, ck in enumerate(c))
    M = lkf_lmi(condition, A, B, D, K, P, Q, R, tau, mu)
    z = slice(0, L.sl("r").start)
    e = slice(L.sl("r").start, L.size)
    Phi = M[z, z] - M[z, e] @ np.linalg.solve(M[e, e], M[e, z])
    zeta = np.concatenate([x, xh, *v, f if L.n_f else np.zeros(0)])
    lhs = zeta @ Phi @ zeta - (Vdot + mu ** 2 * (x @ x) - f @ f)
    scale = max(abs(zeta @ Phi @ zeta), abs(Vdot), abs(int_R), 1.0)
    assert abs(lhs - gap) <= 1e-9 * scale, (lhs, gap, scale)
    # Bessel's inequality is the only inequality: the gap is >= 0 (up to rounding).
    assert gap >= -1e-9 * scale


# ------------------------------------------------------------------ cvxpy form vs numpy
@settings(max_examples=10, deadline=None)
@given(st.integers(0, 2**32 - 1), st.sampled_from(CONDITIONS), st.sampled_from([0.0, 0.7]))
def test_cvxpy_form_matches_numpy_builder_random(seed, condition, mu):
    """The solver's G-form (lkf._analysis_expr) evaluated at fixed random P, Q, R, tau and a
    random scaling T equals the numpy builder in scaled coordinates."""
    import cvxpy as cp

    rng = np.random.default_rng(seed)
    n, nf = 4, 2
    A, B, D = rng.standard_normal((n, n)), rng.standard_normal(n), rng.standard_normal((n, nf))
    K = rng.standard_normal(n)
    t = 2.0 ** rng.integers(-3, 4, n).astype(float)  # x = T xs
    Ad = np.outer(B, K)
    As, Ads, Ds = A * t[None, :] / t[:, None], Ad * t[None, :] / t[:, None], D / t[:, None]
    L = block_layout(condition, n, nf, mu)
    P, Q, R = (X @ X.T for X in (rng.standard_normal((L.p_size,) * 2),
                                 rng.standard_normal((n, n)), rng.standard_normal((n, n))))
    tau = float(rng.uniform(0.01, 2.0))
    Pv = cp.Variable(P.shape, symmetric=True, value=P)
    Qv = cp.Variable((n, n), symmetric=True, value=Q)
    Rv = cp.Variable((n, n), symmetric=True, value=R)
    expr = lkf._analysis_expr(cp, L, As, Ads, Ds, t, cp.Parameter(nonneg=True, value=tau), mu,
                              Pv, Qv, Rv, 1.0)
    # Numpy builder in scaled coordinates: B K -> Bs Ks with Bs = B / t, Ks = K t, so that
    # the mu block carries T as the solver's form does (||f|| <= mu ||T xs||).
    M = lkf_lmi(condition, As, B / t, Ds, K * t, P, Q, R, tau, mu)
    m = L.sl("m")
    M[m, L.sl("x")] = mu * np.diag(t)
    M[L.sl("x"), m] = mu * np.diag(t)
    np.testing.assert_allclose(expr.value, M, rtol=1e-11, atol=1e-11 * np.abs(M).max())


# ------------------------------------------------------------------ direct soundness
def _gains_paper():
    rng = np.random.default_rng(7)
    return [K_PAPER] + [_paper_gain(rng) for _ in range(3)]


@pytest.mark.parametrize("condition", CONDITIONS)
def test_no_condition_certifies_just_past_the_margin_paper(condition):
    """Own solve at 1.01 x the exact margin, with mu = 0 (closest to the margin) and mu."""
    for K in _gains_paper():
        dm = delay_margin(A_P, B_P, K)
        assert dm is not None and dm > 0
        for mu in (0.0, MU):
            c = lkf.certify_delay(condition, A_P, B_P, D_P, K, 1.01 * dm, mu)
            assert c is None or not c.certified, (condition, K, mu, dm)


@pytest.mark.parametrize("condition", CONDITIONS)
def test_no_condition_certifies_just_past_the_margin_random(condition):
    rng = np.random.default_rng(11)
    for _ in range(8):
        A, B, D, K = _random_plant(rng, int(rng.integers(3, 5)))
        dm = _finite_margin(A, B, K)
        assert dm is not None
        c = lkf.certify_delay(condition, A, B, D, K, 1.01 * dm, 0.0)
        assert c is None or not c.certified, (condition, dm)


@pytest.mark.parametrize("condition", sorted(tvd.TV_CONDITIONS))
def test_no_tv_condition_certifies_just_past_the_constant_margin(condition):
    """A time-varying certificate covers every constant delay below tau_max: none at 1.01 x
    the constant-delay margin (rate bounds 0 and none), published gain and random plants."""
    rng = np.random.default_rng(5)
    cases = [(A_P, B_P, D_P, K_PAPER, MU)] + [(*_random_plant(rng, 3), 0.0) for _ in range(3)]
    for A, B, D, K, mu in cases:
        dm = _finite_margin(A, B, K)
        for d in (0.0, None):
            c = tvd.certify_delay_tv(A, B, D, K, 1.01 * dm, mu, d, condition=condition)
            assert c is None or not c.certified, (condition, d, dm)


# ------------------------------------------------------------------ searches past the margin
def test_search_tests_the_margin_and_beyond():
    """The bisection's upper end is 2 x the margin: the margin itself is attempted."""
    r = lkf.max_certified_delay_fixed_gain("wirtinger", A_P, B_P, D_P, K_PAPER, 0.0, tol=1e-3)
    dm = r.delay_margin_s
    assert r.search_hi == pytest.approx(2 * dm)
    assert max(t for t, _ in r.attempts) >= dm
    assert r.status == "ok" and 0 < r.max_certified_tau < dm
    assert len(r.outcomes) == len(r.attempts)
    assert r.certificate.proved_by == "wirtinger analysis LMI"


class _Unsound:
    """A fake analysis that certifies every delay below ``upto`` (s)."""

    def __init__(self, upto: float, fail_above: float | None = None) -> None:
        self.upto, self.fail_above = upto, fail_above

    def __call__(self, tau):
        if self.fail_above is not None and tau > self.fail_above:
            return None  # solver failure
        ok = tau < self.upto
        chk = CertificateCheck(ok, -1.0 if ok else 1.0, 1.0)
        return lkf.ConditionCertificate("jensen", K_PAPER, tau, 0.0, np.eye(6), np.eye(6),
                                        np.eye(6), chk, -1.0 if ok else 1.0, "fake")


def test_unsound_condition_past_the_margin_raises(monkeypatch):
    dm = delay_margin(A_P, B_P, K_PAPER)
    monkeypatch.setattr(lkf, "_Analysis", lambda *a, **k: _Unsound(1.3 * dm))
    with pytest.raises(SoundnessError, match="exact delay margin") as e:
        lkf.max_certified_delay_fixed_gain("jensen", A_P, B_P, D_P, K_PAPER, MU, tol=1e-3)
    assert e.value.tau >= dm and e.value.delay_margin == pytest.approx(dm)


def test_unsound_tv_condition_past_the_margin_raises(monkeypatch):
    dm = delay_margin(A_P, B_P, K_PAPER)
    monkeypatch.setattr(tvd, "_TVAnalysis", lambda *a, **k: _Unsound(1.2 * dm))
    with pytest.raises(SoundnessError):
        tvd.max_certified_delay_tv(A_P, B_P, D_P, K_PAPER, MU, 0.0, tol=1e-3)


def test_tv_search_goes_past_the_constant_margin():
    r = tvd.max_certified_delay_tv(A_P, B_P, D_P, K_PAPER, MU, 0.3, tol=1e-3)
    dm = r.delay_margin_s
    assert r.search_hi == pytest.approx(2 * dm)
    assert max(t for t, _ in r.attempts) >= dm
    assert 0 < r.max_certified_tau < dm and r.status == "ok"


def test_status_reports_solver_failures(monkeypatch):
    dm = delay_margin(A_P, B_P, K_PAPER)
    # Certifies below 0.5 dm, the solver fails above 0.3 dm: a breakdown, not "infeasible".
    monkeypatch.setattr(lkf, "_Analysis", lambda *a, **k: _Unsound(0.5 * dm, 0.3 * dm))
    r = lkf.max_certified_delay_fixed_gain("jensen", A_P, B_P, D_P, K_PAPER, MU, tol=1e-3)
    assert r.status == "numerical" and "solver failed" in r.outcomes
    assert r.max_certified_tau <= 0.3 * dm
    # Nothing certified because the solver always fails: "failed", never a clean 0 s.
    monkeypatch.setattr(lkf, "_Analysis", lambda *a, **k: _Unsound(0.5 * dm, 0.0))
    r = lkf.max_certified_delay_fixed_gain("jensen", A_P, B_P, D_P, K_PAPER, MU, tol=1e-3)
    assert r.max_certified_tau == 0.0 and r.status == "failed"
    assert set(r.outcomes) == {"solver failed"}
    monkeypatch.setattr(lkf, "_Analysis", lambda *a, **k: _Unsound(0.0))
    r = lkf.max_certified_delay_fixed_gain("jensen", A_P, B_P, D_P, K_PAPER, MU, tol=1e-3)
    assert r.status == "none" and set(r.outcomes) == {"not certified"}


def test_capped_search_says_so():
    r = lkf.max_certified_delay_fixed_gain("jensen", A_P, B_P, D_P, K_PAPER, MU, tol=1e-3,
                                           tau_hi=0.01)
    assert r.status == "capped" and r.bracket[1] == 0.01


# ------------------------------------------------------------------ property tests
@settings(max_examples=6, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.integers(0, 2**32 - 1), st.sampled_from(CONDITIONS), st.sampled_from([0.0, MU]))
def test_property_paper_gains_certified_below_margin(seed, condition, mu):
    K = _paper_gain(np.random.default_rng(seed))
    dm = delay_margin(A_P, B_P, K)
    r = lkf.max_certified_delay_fixed_gain(condition, A_P, B_P, D_P, K, mu, tol=2e-3)
    assert r.max_certified_tau < dm  # strictly; the search itself raises past the margin
    assert max(t for t, _ in r.attempts) >= dm


def _hierarchy_or_flagged(got: dict, tol: float) -> None:
    """Each stronger condition certifies at least the weaker one's delay (to tol), unless its
    own search reports a numerical breakdown (status not "ok", a failed attempt listed)."""
    for weak, strong in zip(CONDITIONS[:-1], CONDITIONS[1:], strict=True):
        w, s = got[weak], got[strong]
        if s.max_certified_tau < w.max_certified_tau - tol:
            assert s.status in ("numerical", "failed"), (weak, strong, w, s)
            assert {"solver failed", "check failed"} & set(s.outcomes)


@settings(max_examples=5, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.integers(0, 2**32 - 1), st.integers(3, 4), st.sampled_from([0.0, 0.1]))
def test_property_random_plants_below_margin_and_hierarchy(seed, n, mu):
    """certified < exact margin for each condition, and BL >= W >= J on the own solves."""
    A, B, D, K = _random_plant(np.random.default_rng(seed), n)
    dm = _finite_margin(A, B, K)
    tol = 3e-3 * dm
    got = {}
    for cond in CONDITIONS:
        r = lkf.max_certified_delay_fixed_gain(cond, A, B, D, K, mu, tol=tol)
        assert r.max_certified_tau < dm
        assert max(t for t, _ in r.attempts) >= dm
        if r.certificate is not None:
            assert r.certificate.proved_by == f"{cond} analysis LMI"
        got[cond] = r
    _hierarchy_or_flagged(got, tol)


def test_hierarchy_paper_lqr_gain_own_solves():
    """Bessel-Legendre >= Wirtinger >= Jensen on each condition's own solve (no lifting), or
    the breakdown is reported. Measured for this LQR gain (margin 9.27 ms, mu = 0.8): J 8.11,
    W 8.69, BL 7.54 ms with status "numerical" (at 8.11 ms the solver's point has t* < 0 but
    max eig / ||M|| = -7.8e-9, short of the check's -1e-8). The published gain's hierarchy is
    test_conditions.test_new_conditions_certify_at_least_jensen."""
    tol = 1e-3
    K = _paper_gain(np.random.default_rng(3))
    got = {c: lkf.max_certified_delay_fixed_gain(c, A_P, B_P, D_P, K, MU, tol=tol)
           for c in CONDITIONS}
    for c, r in got.items():
        assert r.certificate.proved_by == f"{c} analysis LMI"
    _hierarchy_or_flagged(got, tol)


# ------------------------------------------------------------------ lifting
def test_lifted_certificate_is_checked_and_labelled():
    c = lkf.certify_delay("jensen", A_P, B_P, D_P, K_PAPER, 0.03, MU)
    assert c.certified and c.proved_by == "jensen analysis LMI"
    for cond in ("wirtinger", "bessel-legendre"):
        up = lkf.lift_certificate(c, cond, A_P, B_P, D_P)
        assert up is not None and up.proved_by == f"jensen certificate lifted to {cond}"
        assert up.P.shape == (6 * (1 + CONDITIONS.index(cond)),) * 2
        assert check_condition(cond, A_P, B_P, D_P, K_PAPER, up.P, up.Q, up.R, 0.03,
                               MU).certified
    with pytest.raises(ValueError):
        lkf.lift_certificate(up, "jensen", A_P, B_P, D_P)


# ------------------------------------------------------------------ design searches
def test_lkf_design_search_margin_exceeds_its_delay():
    """The design returned by lkf.max_certified_delay has an exact margin above its delay."""
    r = lkf.max_certified_delay("wirtinger", A_P, B_P, D_P, MU, tol=0.04, tau_hi=0.16)
    d = r.design
    assert d is not None and d.certified and d.tau == r.max_certified_tau > 0
    dm = delay_margin(A_P, B_P, d.gain)
    assert dm is not None and dm > d.tau and d.delay_margin_s == pytest.approx(dm)


def test_ddsfc_design_search_margin_exceeds_its_delay():
    from jacketctl.synthesis import ddsfc

    r = ddsfc.max_certified_delay(A_P, B_P, D_P, MU, tol=0.02, tau_hi=0.06, max_iter=2)
    d = r.design
    assert d is not None and d.certified and d.tau == r.max_certified_tau > 0
    dm = delay_margin(A_P, B_P, d.gain)
    assert dm is not None and dm > d.tau and d.delay_margin_s == pytest.approx(dm)


def test_design_certified_past_its_own_margin_raises(monkeypatch):
    """A design whose gain's exact margin does not exceed the design delay is a bug."""
    from jacketctl.synthesis import ddsfc

    monkeypatch.setattr(ddsfc, "delay_margin", lambda A, B, K: 0.02)
    with pytest.raises(SoundnessError, match="exact delay margin"):
        ddsfc.design_ddsfc(A_P, B_P, D_P, 0.03, MU)
    monkeypatch.setattr(lkf, "delay_margin", lambda A, B, K: 0.1)
    with pytest.raises(SoundnessError, match="exact delay margin"):
        lkf.design_condition("wirtinger", A_P, B_P, D_P, 0.12, MU)
