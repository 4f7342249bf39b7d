"""controllers.linear for m > 1 actuators: LQR, H-infinity state feedback, passive, bare.

Oracles: the ARE residual; a duplicated actuator (B = [b, b]) whose design must equal the
one-actuator design split between the two channels (the one-actuator design is computed
independently, by the m = 1 path); the Hamiltonian-bisection norm of the closed loop; the
numpy LMI check, which must refuse perturbed gains.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from jacketctl.controllers.linear import (
    bare_matrices,
    bryson_weights,
    check_hinf_sf,
    coordinate_scales,
    design_hinf_sf,
    design_lqr,
    hinf_norm,
    passive,
    performance_output,
)
from jacketctl.model.presets import get_preset

TWO = Path(__file__).resolve().parents[1] / "_data" / "platform4_2tmd.toml"


@pytest.fixture(scope="module")
def two():
    return get_preset(str(TWO)).platform


@pytest.fixture(scope="module")
def one():
    return get_preset("paper-calibrated").platform


def test_passive_shapes():
    assert passive(6).Dc.shape == (6,)
    law = passive(12, m=2)
    assert law.Dc.shape == (2, 12) and law.n_inputs == 2 and not np.any(law.Dc)
    with pytest.raises(ValueError, match="m:"):
        passive(6, m=0)


def test_bare_removes_every_tmd(two):
    A, B, D = two.matrices()
    Ab, Bb, Db = bare_matrices(two)
    nm, n = two.n_modes, two.n_states
    assert Bb.shape == B.shape and not np.any(Bb)
    # the structure rows see no TMD state and carry only their own modal dynamics
    for i in range(nm):
        r = 2 * i + 1
        assert not np.any(Ab[r, 2 * nm:])
        expect = np.zeros(2 * nm)
        expect[2 * i] = -two.w[i] ** 2
        expect[2 * i + 1] = -2 * two.xi[i] * two.w[i]
        np.testing.assert_allclose(Ab[r, :2 * nm], expect, rtol=0, atol=1e-9 * two.w[i] ** 2)
    np.testing.assert_array_equal(Ab[2 * nm:], A[2 * nm:])  # the TMD rows are kept
    assert Ab.shape == (n, n) and np.array_equal(Db, D)
    # the structure's poles are the bare modes (independent: eigenvalues)
    ev = np.linalg.eigvals(Ab[:2 * nm, :2 * nm])
    np.testing.assert_allclose(np.sort(np.abs(ev)), np.sort(np.repeat(two.w, 2)), rtol=1e-9)


def test_bryson_r_is_identity_over_uref2(two, one):
    Q, R = bryson_weights(two, u_ref=2e4)
    np.testing.assert_array_equal(R, np.eye(2) / 2e4**2)
    assert isinstance(bryson_weights(one)[1], float)


def test_lqr_two_actuators_are_residual_and_hurwitz(two):
    A, B, D = two.matrices()
    Q, R = bryson_weights(two)
    law = design_lqr(A, B, Q, R)
    K, P = law.Dc, law.info["P"]
    assert K.shape == (2, 12)
    res = A.T @ P + P @ A - P @ B @ np.linalg.solve(R, B.T @ P) + Q
    assert np.max(np.abs(res)) < 1e-6 * np.max(np.abs(Q))
    np.testing.assert_allclose(K, -np.linalg.solve(R, B.T @ P), rtol=1e-12, atol=0)
    assert np.max(np.linalg.eigvals(A + B @ K).real) < 0
    # a non-scalar R weights the channels: a heavier channel 2 gets a smaller gain
    law2 = design_lqr(A, B, Q, np.diag([R[0, 0], 100 * R[1, 1]]))
    assert np.linalg.norm(law2.Dc[1]) < np.linalg.norm(K[1])


def test_lqr_duplicated_actuator_is_the_split_single_design(one):
    """B = [b, b], R = r I: u1 = u2 = v / 2 with v the m = 1 LQR gain for R = r / 2."""
    A, b, D = one.matrices()
    Q, r = bryson_weights(one)
    two = design_lqr(A, np.column_stack([b, b]), Q, r)
    single = design_lqr(A, b, Q, r / 2)
    np.testing.assert_allclose(two.Dc, np.vstack([single.Dc, single.Dc]) / 2, rtol=1e-7)
    np.testing.assert_allclose(two.info["P"], single.info["P"], rtol=1e-7)


def test_lqr_m1_path_unchanged(one):
    A, b, D = one.matrices()
    Q, r = bryson_weights(one)
    K = design_lqr(A, b, Q, r).Dc
    import scipy.linalg as sla

    P = sla.solve_continuous_are(A, b.reshape(-1, 1), Q, np.array([[r]]))
    assert K.shape == (6,)
    np.testing.assert_array_equal(K, -(b.reshape(-1, 1).T @ P).ravel() / r)


@pytest.mark.parametrize("bad", [np.eye(3), -np.eye(2), np.array([[1.0, 2.0], [0.0, 1.0]])])
def test_lqr_bad_r(two, bad):
    A, B, D = two.matrices()
    Q, _ = bryson_weights(two)
    with pytest.raises(ValueError, match="R:"):
        design_lqr(A, B, Q, bad)


@given(st.lists(st.floats(1e-9, 1e9), min_size=1, max_size=4),
       st.integers(0, 3))
@settings(max_examples=40, deadline=None)
def test_coordinate_scales_one_exact_power_of_two_per_column(scales, zero_col):
    rng = np.random.default_rng(len(scales))
    n = 6
    A = -np.eye(n) + 0.1 * rng.standard_normal((n, n))
    Cz = rng.standard_normal((2, n))
    B = rng.standard_normal((n, len(scales))) * np.array(scales)
    if len(scales) > 1 and zero_col < len(scales):
        B[:, zero_col] = 0.0
    T, c = coordinate_scales(A, B if B.shape[1] > 1 else B[:, 0], Cz)
    c = np.atleast_1d(c)
    assert c.shape == (B.shape[1],)
    for j in range(B.shape[1]):
        e = np.log2(c[j])
        assert e == round(e)  # an exact power of two: the congruence adds no rounding
        col = B[:, j] / np.diag(T)
        if np.any(col):
            assert 2**-0.51 <= np.max(np.abs(col)) * c[j] <= 2**0.51
        else:
            assert c[j] == 1.0


@pytest.fixture(scope="module")
def dup(one):
    """The m = 1 design at u_ref sqrt 2 and the m = 2 design of B = [b, b] at u_ref."""
    A, b, D = one.matrices()
    Cz = performance_output(one)
    u_ref = 5e4
    single = design_hinf_sf(A, b, D, Cz, u_ref=u_ref * np.sqrt(2))
    double = design_hinf_sf(A, np.column_stack([b, b]), D, Cz, u_ref=u_ref)
    return A, b, D, Cz, u_ref, single, double


def test_hinf_duplicated_actuator_split_certifies(dup):
    A, b, D, Cz, u_ref, single, double = dup
    assert single.certified
    B2 = np.column_stack([b, b])
    W2 = np.vstack([single.W, single.W]) / 2  # the m = 1 certificate, split in halves
    ok, _ = check_hinf_sf(A, B2, D, Cz, 1 / u_ref, single.X, W2, single.gamma)
    assert ok
    # the m = 2 optimum equals the m = 1 one (the split is optimal by symmetry/convexity)
    assert double.certified
    assert double.gamma == pytest.approx(single.gamma, rel=2e-3)
    # its closed-loop norm, independently by bisection, is below its bound
    K2 = double.gain
    assert K2.shape == (2, 6)
    hn = hinf_norm(A + B2 @ K2, D, np.vstack([Cz, K2 / u_ref]))
    assert hn <= double.gamma * (1 + 1e-6)
    assert hn == pytest.approx(double.hinf, rel=1e-6)


def test_hinf_two_tmds(two):
    A, B, D = two.matrices()
    Cz = performance_output(two)
    d = design_hinf_sf(A, B, D, Cz)
    assert d.certified and d.gain.shape == (2, 12) and d.W.shape == (2, 12)
    ev = np.linalg.eigvals(A + B @ d.gain)
    assert np.max(ev.real) < 0
    hn = hinf_norm(A + B @ d.gain, D, np.vstack([Cz, d.du * d.gain]))
    assert hn <= d.gamma * (1 + 1e-6)
    np.testing.assert_allclose(d.gain, np.linalg.solve(d.X, d.W.T).T, rtol=1e-10)
    ok, _ = check_hinf_sf(A, B, D, Cz, d.du, d.X, d.W, d.gamma)
    assert ok
    # the numpy check refuses perturbed certificates
    for W_bad in (np.vstack([d.W[0], -d.W[1]]), np.vstack([d.W[1], d.W[0]]), 3 * d.W):
        assert not check_hinf_sf(A, B, D, Cz, d.du, d.X, W_bad, d.gamma)[0]
    assert not check_hinf_sf(A, B, D, Cz, d.du, d.X, d.W, 0.9 * d.hinf)[0]


def test_hinf_check_weighs_every_actuator(dup):
    """A one-actuator certificate embedded as channel 2 of B = [0, b]: accepted as it is,
    refused once channel 2's force weight makes the true norm exceed gamma."""
    A, b, D, Cz, u_ref, single, double = dup
    du = 1 / (u_ref * np.sqrt(2))
    B2 = np.column_stack([np.zeros_like(b), b])
    W2 = np.vstack([np.zeros_like(single.W), single.W])
    assert check_hinf_sf(A, B2, D, Cz, du, single.X, W2, single.gamma)[0]
    K = single.gain
    true = hinf_norm(A + np.outer(b, K), D, np.vstack([Cz, 10 * du * K[None, :]]))
    assert true > single.gamma  # so no certificate may pass at gamma with 10 du
    assert not check_hinf_sf(A, B2, D, Cz, 10 * du, single.X, W2, single.gamma)[0]
