"""Independent numpy checks of the certificates of (8), (13) and (22)."""

import warnings

import numpy as np
import pytest
import scipy.linalg as sla
from hypothesis import given, settings
from hypothesis import strategies as st

from jacketctl.synthesis.certificates import (
    MARGIN_RTOL,
    check_ddsfc,
    check_ddsfc_barred,
    check_sfc,
    lmi8,
    lmi13,
    lmi22,
)


def _pd(rng, n, cond=10.0):
    """Random symmetric positive definite matrix with eigenvalues in [1, cond]."""
    Q, _ = np.linalg.qr(rng.standard_normal((n, n)))
    M = (Q * np.geomspace(1.0, cond, n)) @ Q.T
    return 0.5 * (M + M.T)  # exactly symmetric


def _system(rng, n, N):
    return rng.standard_normal((n, n)), rng.standard_normal(n), rng.standard_normal((n, N))


# ------------------------------------------------------------------------------ (8)
def test_lmi8_blocks():
    rng = np.random.default_rng(1)
    n, N, mu = 4, 2, 0.7
    A, B, D = _system(rng, n, N)
    Pb, Kb = _pd(rng, n), rng.standard_normal(n)
    M = lmi8(A, B, D, Pb, Kb, mu)
    assert M.shape == (2 * n + N, 2 * n + N)
    np.testing.assert_array_equal(M, M.T)
    BK = np.outer(B, Kb)
    np.testing.assert_allclose(M[:n, :n], A @ Pb + Pb @ A.T + BK + BK.T)
    np.testing.assert_array_equal(M[:n, n : n + N], D)
    np.testing.assert_allclose(M[:n, n + N :], mu * Pb)
    np.testing.assert_array_equal(M[n : n + N, n : n + N], -np.eye(N))
    np.testing.assert_array_equal(M[n + N :, n + N :], -np.eye(n))
    np.testing.assert_array_equal(M[n : n + N, n + N :], 0)
    # B as a column and Kb as a row give the same matrix
    np.testing.assert_array_equal(lmi8(A, B[:, None], D, Pb, Kb[None, :], mu), M)


@pytest.mark.parametrize("mu,certified", [(0.5, True), (1.5, False)])
def test_check_sfc_analytic(mu, certified):
    # A = -I, Pb = I, Kb = 0: (8) < 0 iff -2 + |D|^2 + mu^2 < 0 (Schur on the -I blocks)
    A, B, D = -np.eye(2), np.array([0.0, 1.0]), np.array([[0.1], [0.0]])
    chk = check_sfc(A, B, D, np.eye(2), np.zeros(2), mu)
    assert chk.certified is certified
    expected = np.linalg.eigvalsh(lmi8(A, B, D, np.eye(2), np.zeros(2), mu))[-1]
    assert chk.lmi_max_eig == pytest.approx(expected)
    assert chk.closed_loop_abscissa == pytest.approx(-1.0)
    assert chk.min_eigs == {"P": pytest.approx(1.0)}
    if not certified:
        assert "not strict" in chk.reasons[0]


def test_check_sfc_margin_is_relative():
    A, B, D = -np.eye(2), np.array([0.0, 1.0]), np.array([[0.1], [0.0]])
    chk = check_sfc(A, B, D, np.eye(2), np.zeros(2), 0.5)
    ratio = -chk.lmi_max_eig / chk.lmi_norm
    assert check_sfc(A, B, D, np.eye(2), np.zeros(2), 0.5, margin_rtol=0.9 * ratio).certified
    assert not check_sfc(A, B, D, np.eye(2), np.zeros(2), 0.5, margin_rtol=1.1 * ratio).certified
    assert MARGIN_RTOL == 1e-8


def test_check_sfc_not_hurwitz_and_indefinite():
    A, B, D = -np.eye(2), np.array([0.0, 1.0]), np.array([[0.1], [0.0]])
    # Kb pushing the second state unstable: A + B K has eigenvalue -1 + 5 > 0
    chk = check_sfc(A, B, D, np.eye(2), np.array([0.0, 5.0]), 0.5)
    assert not chk.certified and chk.closed_loop_abscissa == pytest.approx(4.0)
    assert any("Hurwitz" in r for r in chk.reasons)
    chk = check_sfc(A, B, D, np.diag([1.0, -1.0]), np.zeros(2), 0.5)
    assert not chk.certified and any("positive definite" in r for r in chk.reasons)


# ---------------------------------------------------------------- (13), (22) congruence
def _barred(seed, n=3, N=2):
    rng = np.random.default_rng(seed)
    A, B, D = _system(rng, n, N)
    Pb, Qb, Rb = (_pd(rng, n, 1.0 + 20.0 * rng.random()) for _ in range(3))
    Kb = rng.standard_normal(n)
    tau, mu = 0.01 + rng.random(), 0.1 + rng.random()
    return A, B, D, Pb, Qb, Rb, Kb, tau, mu


def _original(Pb, Qb, Rb, Kb):
    P = np.linalg.inv(Pb)
    P = 0.5 * (P + P.T)
    return P, P @ Qb @ P, P @ Rb @ P, Kb @ P  # P, Q, R, K


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(1, 4), st.integers(1, 3))
def test_congruence_13_22(seed, n, N):
    """T^T M22 T = M13 with T = diag(Pb, Pb, I, R^-1, I), P = Pb^-1, Q = P Qb P,
    R = P Rb P, K = Kb P (the paper's congruence, Section 2)."""
    A, B, D, Pb, Qb, Rb, Kb, tau, mu = _barred(seed, n, N)
    P, Q, R, K = _original(Pb, Qb, Rb, Kb)
    M22 = lmi22(A, B, D, K, P, Q, R, tau, mu)
    M13 = lmi13(A, B, D, Pb, Qb, Rb, Kb, tau, mu)
    T = sla.block_diag(Pb, Pb, np.eye(N), np.linalg.inv(R), np.eye(n))
    np.testing.assert_allclose(T.T @ M22 @ T, M13, rtol=1e-7, atol=1e-7 * np.abs(M13).max())
    np.testing.assert_allclose(M22, M22.T, atol=1e-12 * np.abs(M22).max())
    np.testing.assert_allclose(M13, M13.T, atol=1e-9 * np.abs(M13).max())
    # inertia is preserved by congruence (Sylvester): the two checks agree in sign
    e22 = np.linalg.eigvalsh(0.5 * (M22 + M22.T))
    e13 = np.linalg.eigvalsh(0.5 * (M13 + M13.T))
    tol = 1e-6
    assert np.sum(e22 > tol * np.abs(e22).max()) == np.sum(e13 > tol * np.abs(e13).max())


def test_lmi13_with_S_is_26():
    A, B, D, Pb, Qb, Rb, Kb, tau, mu = _barred(5)
    S = Pb @ np.linalg.solve(Rb, Pb)
    np.testing.assert_allclose(lmi13(A, B, D, Pb, Qb, Rb, Kb, tau, mu, S=S),
                               lmi13(A, B, D, Pb, Qb, Rb, Kb, tau, mu))
    n, N = 3, 2
    M = lmi13(A, B, D, Pb, Qb, Rb, Kb, tau, mu, S=np.eye(n))
    k = 2 * n + N
    np.testing.assert_array_equal(M[k : k + n, k : k + n], -np.eye(n))


def _feasible_ddsfc():
    """A certified (22) point: a damped plant, small delay, K = 0 (found by hand)."""
    n, N = 2, 1
    A = np.array([[0.0, 1.0], [-4.0, -3.0]])
    B = np.array([0.0, 1.0])
    D = np.array([[0.0], [0.1]])
    K = np.array([-0.5, -0.5])
    P = sla.solve_continuous_lyapunov((A + np.outer(B, K)).T, -np.eye(n))
    return A, B, D, K, P, 0.1 * np.eye(n), 0.1 * np.eye(n), 0.01, 0.1, N


def test_check_ddsfc_certified_and_barred_agree():
    A, B, D, K, P, Q, R, tau, mu, _ = _feasible_ddsfc()
    chk = check_ddsfc(A, B, D, K, P, Q, R, tau, mu)
    assert chk.certified, chk.reasons
    assert set(chk.min_eigs) == {"P", "Q", "R"} and chk.closed_loop_abscissa < 0
    Pb = np.linalg.inv(P)
    bar = check_ddsfc_barred(A, B, D, Pb, Pb @ Q @ Pb, Pb @ R @ Pb, K @ Pb, tau, mu)
    assert bar.certified, bar.reasons
    # a large delay breaks it in both forms
    assert not check_ddsfc(A, B, D, K, P, Q, R, 5.0, mu).certified
    assert not check_ddsfc_barred(A, B, D, Pb, Pb @ Q @ Pb, Pb @ R @ Pb, K @ Pb, 5.0, mu).certified


@pytest.mark.parametrize("which", ["P", "Q", "R"])
def test_check_ddsfc_indefinite_variable(which):
    A, B, D, K, P, Q, R, tau, mu, _ = _feasible_ddsfc()
    args = {"P": P, "Q": Q, "R": R}
    args[which] = -args[which]
    chk = check_ddsfc(A, B, D, K, args["P"], args["Q"], args["R"], tau, mu)
    assert not chk.certified
    assert any(f"{which} is not positive definite" in r for r in chk.reasons)


# ----------------------------------------------------------------- non-finite, singular
def _quiet(fn, *args):
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # failing cleanly means no RuntimeWarning either
        return fn(*args)


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_certificates_fail_cleanly(bad):
    A, B, D, K, P, Q, R, tau, mu, _ = _feasible_ddsfc()
    Pb = np.linalg.inv(P)
    Pbad = P.copy()
    Pbad[0, 0] = bad
    Kbad = K.copy()
    Kbad[1] = bad
    checks = [
        _quiet(check_sfc, A, B, D, Pbad, K, mu),
        _quiet(check_sfc, A, B, D, Pb, Kbad, mu),
        _quiet(check_ddsfc, A, B, D, K, Pbad, Q, R, tau, mu),
        _quiet(check_ddsfc, A, B, D, Kbad, P, Q, R, tau, mu),
        _quiet(check_ddsfc, A, B, D, K, P, Q, Pbad, tau, mu),
        _quiet(check_ddsfc_barred, A, B, D, Pbad, Q, R, K, tau, mu),
        _quiet(check_ddsfc_barred, A, B, D, Pb, Q, R, Kbad, tau, mu),
    ]
    for chk in checks:
        assert not chk.certified
        assert chk.reasons == ("certificate has non-finite entries",)
        assert np.isnan(chk.lmi_max_eig)


def test_singular_certificates_fail_cleanly():
    A, B, D, K, P, Q, R, tau, mu, _ = _feasible_ddsfc()
    Z = np.zeros((2, 2))
    chk = _quiet(check_sfc, A, B, D, Z, K, mu)
    assert not chk.certified and "singular" in chk.reasons[0]
    chk = _quiet(check_ddsfc_barred, A, B, D, Z, Q, R, K, tau, mu)
    assert not chk.certified and "singular" in chk.reasons[0]
    chk = _quiet(check_ddsfc_barred, A, B, D, P, Q, Z, K, tau, mu)
    assert not chk.certified and "singular" in chk.reasons[0]
    chk = _quiet(check_ddsfc, A, B, D, K, P, Q, Z, tau, mu)
    assert not chk.certified and any("R is not positive definite" in r for r in chk.reasons)


# ------------------------------------------------------------------------------ (22) at tau
def _eq22_by_hand(A, B, D, K, P, Q, R, tau, mu):
    """(22) written out from its printed blocks (not through lmi22)."""
    n, N = D.shape
    BK = np.outer(B, K)
    M = np.zeros((4 * n + N, 4 * n + N))
    x, xh, f = slice(0, n), slice(n, 2 * n), slice(2 * n, 2 * n + N)
    r, m = slice(2 * n + N, 3 * n + N), slice(3 * n + N, 4 * n + N)
    M[x, x] = P @ A + A.T @ P + Q - R
    M[x, xh] = P @ BK + R
    M[x, f] = P @ D
    M[x, r] = tau * A.T @ R
    M[x, m] = mu * np.eye(n)
    M[xh, xh] = -Q - R
    M[xh, r] = tau * BK.T @ R
    M[f, f] = -np.eye(N)
    M[f, r] = tau * D.T @ R
    M[r, r] = -R
    M[m, m] = -np.eye(n)
    iu = np.triu_indices_from(M, 1)
    M.T[iu] = M[iu]
    return M


@settings(max_examples=20, deadline=None)
@given(st.integers(0, 2**32 - 1), st.floats(0.001, 2.0), st.floats(0.0, 2.0))
def test_check_ddsfc_builds_22_at_exactly_tau(seed, tau, mu):
    rng = np.random.default_rng(seed)
    n, N = 3, 2
    A, B, D = _system(rng, n, N)
    K = rng.standard_normal(n)
    P, Q, R = _pd(rng, n), _pd(rng, n), _pd(rng, n)
    chk = check_ddsfc(A, B, D, K, P, Q, R, tau, mu)
    want = np.linalg.eigvalsh(_eq22_by_hand(A, B, D, K, P, Q, R, tau, mu))
    assert chk.lmi_max_eig == pytest.approx(want[-1], rel=1e-10, abs=1e-12 * np.abs(want).max())
    assert chk.lmi_norm == pytest.approx(np.abs(want).max(), rel=1e-10)


def test_tight_22_certificate_fails_just_above_its_tau():
    """A certificate from the fixed-K Jensen search (largest delay to 0.1 ms, built by the
    lkf module's own matrices) passes check_ddsfc at its tau and fails 3 % above it."""
    from jacketctl.io.gains import NAMED_GAINS
    from jacketctl.model.presets import PRESETS
    from jacketctl.synthesis.lkf import max_certified_delay_fixed_gain

    A, B, D = PRESETS["paper"].platform.matrices()
    K = np.asarray(NAMED_GAINS["paper-sfc"], dtype=float)
    mu = PRESETS["paper"].mu
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        r = max_certified_delay_fixed_gain("jensen", A, B, D, K, mu, tol=1e-4)
    c = r.certificate
    assert check_ddsfc(A, B, D, K, c.P, c.Q, c.R, c.tau, mu).certified
    assert not check_ddsfc(A, B, D, K, c.P, c.Q, c.R, 1.03 * c.tau, mu).certified
