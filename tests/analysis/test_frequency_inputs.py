"""analysis.frequency with frequency-dependent inputs (the wave elevation's column D G(w)),
the one state response, and the predictor loop's exact stability with a plant that differs
from its prediction model (argument principle), against the exact analyses."""

from __future__ import annotations

import numpy as np
import pytest

from jacketctl.analysis import frequency as fr
from jacketctl.analysis.margin import loop_stability
from jacketctl.controllers.predictor import mismatch_analysis
from jacketctl.io.gains import NAMED_GAINS
from jacketctl.model.presets import PRESETS

P = PRESETS["paper"].platform
A, B, D = P.matrices()
C, S = P.output_matrix(), P.stroke_vector()
K = np.asarray(NAMED_GAINS["paper-sfc"])


def test_frequency_dependent_input_equals_the_constant_one_times_its_weight():
    w = np.geomspace(0.05, 50.0, 40)
    g = (1.0 + 2j * w) / (1.0 + 0.3j * w)  # any frequency-dependent weight on f1
    ref = fr.frequency_response(A, B, D, K, 0.03, w, C=C, s=S)
    col = fr.frequency_response(A, B, lambda x: D[None, :, [0]] * ((1.0 + 2j * x) / (
        1.0 + 0.3j * x))[:, None, None], K, 0.03, w, C=C, s=S, input_names=("eta",))
    assert col.input_names == ("eta",)
    for grp in ("floors", "accel", "control", "stroke"):
        np.testing.assert_allclose(col.groups[grp][:, :, 0], ref.groups[grp][:, :, 0]
                                   * g[:, None], rtol=1e-10)
    assert set(col.blocks()) == {"floors<-eta", "accel<-eta"}
    assert set(ref.blocks()) == {f"{grp}<-f" for grp in fr.OUTPUT_GROUPS}


def test_state_response_is_the_resolvent():
    w = np.array([0.0, 0.7, 1.818, 11.0])
    X = fr.state_response(A, B, K, 0.04, w, D)
    for i, x in enumerate(w):
        M = 1j * x * np.eye(6) - A - np.exp(-0.04j * x) * np.outer(B, K)
        np.testing.assert_allclose(X[i], np.linalg.solve(M, D), rtol=1e-12)
    # a callable gain row and a (M, n, m) input give the same
    X2 = fr.state_response(A, B, lambda x: K.astype(complex), 0.04, w,
                           np.broadcast_to(D, (4, 6, 2)))
    np.testing.assert_allclose(X2, X, rtol=1e-13)


@pytest.mark.parametrize("tau", [0.0, 0.03, 0.044, 0.0445, 0.06, 0.3])
def test_argument_principle_with_h0_is_the_static_gain_verdict(tau):
    # h = 0: the predictor is u = K x(t - tau); paper-sfc's margin is 0.04442 s
    assert fr.predictor_loop_stable(A, B, K, 0.0, tau) is \
        loop_stability(A, B, K, tau, root=False).stable


def test_argument_principle_with_the_model_equal_to_the_plant_is_mismatch_analysis():
    res = mismatch_analysis(A, B, K, 0.1, tau_max=1.0)
    for tau in (0.0, 0.02, 0.03, 0.075, 0.1, 0.125, 0.14, 0.4):
        ref = any(a <= tau < b for a, b in res.stable_intervals)
        assert fr.predictor_loop_stable(A, B, K, 0.1, tau) is ref, tau


def test_argument_principle_sees_a_destabilising_plant_change():
    # the model keeps A; the plant loses its damping and more (negative damping on mode 1)
    Ap = A.copy()
    Ap[1, 1] += 0.5
    assert np.max(np.linalg.eigvals(Ap).real) > 0
    stab = [fr.predictor_loop_stable(Ap, B, K, 0.0, t, model=(A, B)) for t in (0.0, 0.03)]
    ref = [loop_stability(Ap, B, K, t, root=False).stable for t in (0.0, 0.03)]
    assert stab == ref


@pytest.mark.parametrize("xi, stable", [(1e-7, True), (-1e-7, False)])
def test_argument_principle_resolves_a_root_next_to_the_axis(xi, stable):
    # an oscillator at 3 rad/s with damping ratio +-1e-7: the phase of chi turns by pi within
    # ~1e-6 rad/s, far finer than the starting grid (the refinement must find it)
    A2 = np.array([[0.0, 1.0], [-9.0, -6.0 * xi]])
    assert fr.predictor_loop_stable(A2, np.array([0.0, 1.0]), np.zeros(2), 0.0, 0.1) is stable


def test_argument_principle_resolves_two_roots_in_one_grid_step():
    # two stable oscillators 1e-6 rad/s apart: 2 pi of phase within one starting grid step,
    # invisible (0 mod 2 pi) without the refinement
    A2 = np.zeros((4, 4))
    for i, w0 in enumerate((3.0, 3.0 + 1e-6)):
        A2[2 * i, 2 * i + 1] = 1.0
        A2[2 * i + 1, 2 * i] = -w0 * w0
        A2[2 * i + 1, 2 * i + 1] = -2e-7 * w0
    assert fr.predictor_loop_stable(A2, np.array([0.0, 1.0, 0.0, 1.0]), np.zeros(4), 0.0,
                                    0.1) is True
