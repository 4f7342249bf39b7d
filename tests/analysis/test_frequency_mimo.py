"""Closed-loop frequency responses with m actuators (B (n, m), K (m, n), a common delay or
one per actuator). Oracles: python-control's delay-free closed loop; a direct solve of
(j w I - A - sum_i b_i k_i e^{-j w tau_i}) X = D written here; two identical actuators
sharing a gain in halves are the one-actuator loop."""

from __future__ import annotations

import numpy as np
import pytest

from jacketctl.analysis.frequency import frequency_response, loop_transfer
from jacketctl.io.gains import parse_gain
from jacketctl.model.presets import get_preset

P = get_preset("paper").platform
A, B, D = P.matrices()
C, s = P.output_matrix(), P.stroke_vector()
K = parse_gain("paper-sfc", 6)
B2 = np.column_stack([B, 0.5 * B + 0.1 * np.roll(B, 2)])
K2 = np.vstack([0.6 * K, 0.3 * np.roll(K, 1)])
W = np.geomspace(0.3, 60.0, 40)


def test_two_halves_are_the_one_actuator_response():
    one = frequency_response(A, B, D, K, 0.02, W, C=C, s=s)
    two = frequency_response(A, np.column_stack([B, B]), D, np.vstack([K / 2, K / 2]), 0.02,
                             W, C=C, s=np.vstack([s, s]))
    for g in ("floors", "accel"):
        np.testing.assert_allclose(two.groups[g], one.groups[g], rtol=1e-10,
                                   atol=1e-12 * np.abs(one.groups[g]).max())
    total = two.groups["control"].sum(axis=1)
    np.testing.assert_allclose(total, one.groups["control"][:, 0], rtol=1e-10,
                               atol=1e-12 * np.abs(total).max())
    assert two.output_names["control"] == ("control[0]", "control[1]")


def test_delay_free_equals_python_control():
    control = pytest.importorskip("control")
    fr = frequency_response(A, B2, D, K2, 0.0, W, C=C, s=np.vstack([s, s]))
    sys = control.ss(A + B2 @ K2, D, C, np.zeros((C.shape[0], D.shape[1])))
    ref = sys(1j * W)  # (p, N, M)
    got = np.moveaxis(fr.groups["floors"], 0, -1)
    np.testing.assert_allclose(got, ref, rtol=1e-9, atol=1e-12 * np.abs(ref).max())


def test_per_channel_delays_direct_solve():
    taus = (0.01, 0.04)
    fr = frequency_response(A, B2, D, K2, taus, W, C=C, s=np.vstack([s, s]))
    n = A.shape[0]
    for i, w in enumerate(W):
        M = 1j * w * np.eye(n) - A - sum(np.outer(B2[:, j], K2[j]) * np.exp(-1j * w * taus[j])
                                         for j in range(2))
        X = np.linalg.solve(M, D)
        np.testing.assert_allclose(fr.groups["floors"][i], C @ X, rtol=1e-10, atol=1e-14)
        u = np.array([np.exp(-1j * w * taus[j]) * (K2[j] @ X) for j in range(2)])
        np.testing.assert_allclose(fr.groups["control"][i], u, rtol=1e-10,
                                   atol=1e-12 * np.abs(u).max())
    with pytest.raises(ValueError, match="one per actuator"):
        frequency_response(A, B2, D, K2, (0.01, 0.02, 0.03), W, C=C, s=s)


def test_loop_transfer_matrices():
    L = loop_transfer(A, B2, K2, W)
    assert L.shape == (W.size, 2, 2)
    n = A.shape[0]
    for i, w in enumerate(W):
        np.testing.assert_allclose(L[i], K2 @ np.linalg.solve(1j * w * np.eye(n) - A, B2),
                                   rtol=1e-12, atol=1e-15)
    # identical actuators, halves: the eigenvalues of L are the one-actuator L and 0
    L1 = loop_transfer(A, B, K, W)
    L2 = loop_transfer(A, np.column_stack([B, B]), np.vstack([K / 2, K / 2]), W)
    ev = np.sort_complex(np.linalg.eigvals(L2))
    big = ev[np.arange(W.size), np.argmax(np.abs(ev), axis=1)]
    np.testing.assert_allclose(big, L1, rtol=1e-9)
