"""The controllers layer for m > 1 actuators: ControllerLaw, ClosedLoop, simulation with
per-channel delays, per-actuator metrics, the exact MIMO margin, one-actuator refusals.

Oracles: the functions the objects wrap (ClosedLoop = the functions); simulated growth rate
= the rightmost root at a delay vector (collocation, independent of the kernel); the
stroke/force of each actuator recomputed from the states; the collocation root on the
imaginary axis at the margin of a dynamic law whose realisation is built here by hand.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from jacketctl.analysis.margin import (
    characteristic_roots,
    characteristic_roots_delays,
    delay_analysis,
    delay_margin,
    loop_at_a_time_margins,
)
from jacketctl.controllers import (
    ActuatorLimits,
    ControllerLaw,
    PredictorController,
    controller_delay_analysis,
    measure_controller,
    simulate_controller,
    state_feedback,
)
from jacketctl.controllers.base import state_labels
from jacketctl.controllers.linear import bryson_weights, design_lqr
from jacketctl.controllers.loop import ClosedLoop
from jacketctl.model.presets import get_preset
from jacketctl.simulation.kernel import simulate

TWO = Path(__file__).resolve().parents[1] / "_data" / "platform4_2tmd.toml"


@pytest.fixture(scope="module")
def preset():
    return get_preset(str(TWO))


@pytest.fixture(scope="module")
def plant(preset):
    P = preset.platform
    A, B, D = P.matrices()
    law = design_lqr(A, B, *bryson_weights(P))
    return P, A, B, D, law


def test_state_labels_for_m_tmds():
    assert state_labels(6) == ("z1", "z1'", "z2", "z2'", "zT", "zT'")
    assert state_labels(12, 2)[-4:] == ("zT1", "zT1'", "zT2", "zT2'")
    assert state_labels(12, 2)[:2] == ("z1", "z1'") and len(state_labels(12, 2)) == 12


@given(st.integers(2, 3), st.integers(0, 2**31 - 1))
@settings(max_examples=25, deadline=None)
def test_state_feedback_realisation_is_the_gain(m, seed):
    rng = np.random.default_rng(seed)
    n = 2 * 2 + 2 * m
    A = rng.standard_normal((n, n))
    B = rng.standard_normal((n, m))
    K = rng.standard_normal((m, n))
    law = state_feedback(K)
    assert law.n_inputs == m and law.Dc.shape == (m, n) and law.Cc.shape == (m, 0)
    Aa, Ba, Da, Ka, cs = law.augmented(A, B, np.ones((n, 1)))
    np.testing.assert_array_equal(Ka, K)
    np.testing.assert_array_equal(Ba, B)
    assert cs.shape == (m, n) and not np.any(cs)
    np.testing.assert_allclose(law.closed_loop(A, B), A + B @ K, rtol=0, atol=1e-12)
    x = rng.standard_normal(n)
    np.testing.assert_allclose(law.output(np.zeros(0), x), K @ x, rtol=1e-12)


def test_law_validation():
    K = np.ones((2, 6))
    with pytest.raises(ValueError, match="switching term"):
        ControllerLaw(name="x", measures=state_labels(6, 2), Cy=np.eye(6), Ac=np.zeros((0, 0)),
                      Bc=np.zeros((0, 6)), Cc=np.zeros((2, 0)), Dc=K, switch_gain=1.0)
    with pytest.raises(ValueError, match="Cc"):
        ControllerLaw(name="x", measures=state_labels(6, 2), Cy=np.eye(6), Ac=-np.eye(1),
                      Bc=np.zeros((1, 6)), Cc=np.zeros(1), Dc=K)
    law = state_feedback(K)
    with pytest.raises(ValueError, match="drives 2 actuator"):
        law.augmented(np.eye(6), np.ones(6), np.ones((6, 1)))


def test_closed_loop_is_the_functions(preset, plant):
    P, A, B, D, law = plant
    K = law.Dc
    cl = ClosedLoop(preset, K, 0.01)
    assert cl.gain.shape == (2, 12) and cl.n_actuators == 2 and cl.tau == 0.01
    m = cl.margin()
    assert m == delay_margin(A, B, K)
    assert ClosedLoop(preset, law, 0.01).margin() == pytest.approx(m, rel=1e-12)
    lat = cl.loop_at_a_time()
    assert lat == loop_at_a_time_margins(A, B, K)
    assert lat.simultaneous_margin == m and len(lat.channel_margins) == 2
    cv = ClosedLoop(preset, K, (0.01, 0.03))
    assert cv.tau == (0.01, 0.03) and not cv.common_delay
    np.testing.assert_array_equal(cv.roots(4), characteristic_roots_delays(A, B, K,
                                                                        [0.01, 0.03], 4))
    np.testing.assert_array_equal(cl.roots(4), characteristic_roots(A, B, K, 0.01, 4))
    st_ = cv.stability()
    assert st_.taus == (0.01, 0.03) and st_.stable
    assert cl.stability().stable and cl.stability().delay_margin == m


def test_closed_loop_validation(preset, plant):
    P, A, B, D, law = plant
    with pytest.raises(ValueError, match=r"shape \(2, 12\)"):
        ClosedLoop(preset, law.Dc[0], 0.01)
    with pytest.raises(ValueError, match="2 delays"):
        ClosedLoop(preset, law.Dc, (0.01, 0.02, 0.03))
    with pytest.raises(ValueError, match="tau"):
        ClosedLoop(preset, law.Dc, (0.01, -0.02))
    with pytest.raises(ValueError, match="drives 1 actuator"):
        ClosedLoop(preset, state_feedback(np.zeros(12)), 0.0)


def test_per_channel_delays_reach_the_kernel(preset, plant):
    P, A, B, D, law = plant
    K = law.Dc
    taus = (0.01, 0.03)
    r = ClosedLoop(preset, K, taus).simulate(4.0, force="harmonic:1e4:1.8:1")
    ref = simulate(A, B, D, K, np.array(taus), duration=4.0, force="harmonic:1e4:1.8:1")
    np.testing.assert_array_equal(r.x, ref.x)
    # the law path (augmented realisation, simulate_controller) is the same run
    r2 = ClosedLoop(preset, law, taus).simulate(4.0, force="harmonic:1e4:1.8:1")
    np.testing.assert_array_equal(r2.x, ref.x)
    r1 = ClosedLoop(preset, K, (0.01, 0.01)).simulate(4.0, force="harmonic:1e4:1.8:1")
    assert np.max(np.abs(r1.x - r.x)) > 1e-6 * np.max(np.abs(r.x))
    assert r.u.shape == (r.t.size, 2) and r.stroke.shape == (r.t.size, 2)
    np.testing.assert_allclose(r.stroke, r.x @ P.stroke_matrix().T, rtol=0, atol=0)
    df = r.to_dataframe()
    assert {"u1", "u2", "stroke1", "stroke2", "zT2'"} <= set(df.columns)


def test_growth_rate_is_the_rightmost_root_at_a_delay_vector(preset, plant):
    """Channel 2 delayed past its loop-at-a-time margin, channel 1 not: the loop grows at
    the rate of the collocation root of the delay vector (independent of the kernel)."""
    P, A, B, D, law = plant
    K = law.Dc
    lat = loop_at_a_time_margins(A, B, K)
    taus = (0.002, 1.1 * lat.channel_margins[1])
    root = characteristic_roots_delays(A, B, K, taus, 2)[0]
    assert root.real > 0
    x0 = np.zeros(12)
    x0[0] = 0.01
    r = ClosedLoop(preset, law, taus).simulate(60.0, x0=x0)
    y = (P.output_matrix() @ r.x.T)[1]
    period = 2 * np.pi / root.imag
    edges = np.arange(20.0, 60.0, period)
    t_mid = 0.5 * (edges[:-1] + edges[1:])
    peaks = [np.max(np.abs(y[(r.t >= a) & (r.t < b)])) for a, b in zip(edges[:-1], edges[1:],
                                                                       strict=True)]
    rate = np.polyfit(t_mid, np.log(peaks), 1)[0]
    assert rate == pytest.approx(root.real, rel=0.1)


def test_measure_controller_per_actuator(preset, plant):
    P, A, B, D, law = plant
    free = ClosedLoop(preset, law, (0.01, 0.02)).simulate(6.0, force="harmonic:2e4:1.8:1")
    u = free.u
    f1 = 0.5 * np.max(np.abs(u[:, 0]))
    f2 = 1.5 * np.max(np.abs(u[:, 1]))
    assert f1 > f2  # channel 1 reaches a force that would saturate channel 2
    lim = ActuatorLimits(force_max=(f1, f2))
    run = simulate_controller(A, B, D, law, (0.01, 0.02), duration=6.0,
                              force="harmonic:2e4:1.8:1", limits=lim)
    mt = measure_controller(run, P.output_matrix(), P.stroke_matrix())
    S = P.stroke_matrix()
    stroke = run.x @ S.T
    np.testing.assert_allclose(mt.stroke_peak_by_actuator, np.max(np.abs(stroke), axis=0),
                               rtol=1e-12)
    # the exact (interpolant) range is at least the sampled one, and close to it
    ptp = np.ptp(stroke, axis=0)
    assert np.all(mt.stroke_range_by_actuator >= ptp * (1 - 1e-12))
    np.testing.assert_allclose(mt.stroke_range_by_actuator, ptp, rtol=1e-3)
    assert mt.stroke_range_by_actuator[0] != pytest.approx(mt.stroke_range_by_actuator[1],
                                                           rel=1e-2)
    np.testing.assert_allclose(mt.control_range_by_actuator, np.ptp(run.u, axis=0),
                               rtol=1e-12)
    assert np.max(np.abs(run.u[:, 0])) <= f1 * (1 + 1e-12)
    assert mt.saturated_fraction_by_actuator[0] > 0.05
    for i, fm in enumerate((f1, f2)):
        assert mt.saturated_fraction_by_actuator[i] == np.mean(np.abs(run.u[:, i])
                                                               >= fm * (1 - 1e-12))
    no2 = measure_controller(simulate_controller(A, B, D, law, (0.01, 0.02), duration=6.0,
                                                 force="harmonic:2e4:1.8:1",
                                                 limits=ActuatorLimits(force_max=(f1, None))),
                             P.output_matrix(), S)
    assert no2.saturated_fraction_by_actuator[1] == 0.0
    assert mt.saturated_fraction == np.max(mt.saturated_fraction_by_actuator)
    assert mt.control_range == np.max(mt.control_range_by_actuator)
    # without limits the LoopResult metrics are the kernel's per-actuator metrics
    m2 = free.metrics()
    np.testing.assert_allclose(m2.stroke_range_by_actuator,
                               np.ptp(free.stroke, axis=0), rtol=1e-3)


def test_dynamic_law_margin_by_hand_realisation(plant):
    """A law with a filter state per actuator: the exact MIMO margin of its augmented
    realisation (built here independently) puts a collocation root on the axis."""
    P, A, B, D, law = plant
    K = law.Dc
    n, m = 12, 2
    a = 60.0  # first-order roll-off on each channel: u_i = a / (s + a) K_i x
    Ac = -a * np.eye(m)
    Bc = a * K
    Cc = np.eye(m)
    Dc = np.zeros((m, n))
    dyn = ControllerLaw(name="filtered", measures=state_labels(n, m), Cy=np.eye(n), Ac=Ac,
                        Bc=Bc, Cc=Cc, Dc=Dc)
    res = controller_delay_analysis(A, B, dyn)
    Aa = np.block([[A, np.zeros((n, m))], [Bc, Ac]])
    Ba = np.vstack([B, np.zeros((m, m))])
    Ka = np.hstack([Dc, Cc])
    ref = delay_analysis(Aa, Ba, Ka)
    assert res.delay_margin == pytest.approx(ref.delay_margin, rel=1e-12)
    z = characteristic_roots(Aa, Ba, Ka, res.delay_margin, 2)[0]
    assert abs(z.real) < 1e-6 * abs(z)
    assert z.imag == pytest.approx(res.crossover, rel=1e-6)
    # the filter costs margin against the static gain
    assert res.delay_margin < delay_margin(A, B, K)


def test_one_actuator_designs_refuse_two(preset, plant):
    from jacketctl.controllers.dofc import design_dofc
    from jacketctl.controllers.lyapunov import design_nlc
    from jacketctl.controllers.sliding import design_ismc

    P, A, B, D, law = plant
    for call in (lambda: design_ismc(P, 1e3), lambda: design_nlc(P, 1e3),
                 lambda: design_dofc(P),
                 lambda: PredictorController(A=A, B=B, gain=law.Dc[0], h=0.01)):
        with pytest.raises(ValueError, match="one actuator only") as e:
            call()
        assert "\n" not in str(e.value)


def test_hinf_norm_two_actuators(preset, plant):
    P, A, B, D, law = plant
    cl = ClosedLoop(preset, law.Dc, (0.01, 0.02))
    h = cl.hinf_norm(outputs=["control", "stroke"], inputs=[1])
    w = np.geomspace(0.1, 200, 4000)
    fr = cl.frequency_response(w, outputs=["control", "stroke"], inputs=[1])
    for i in range(2):
        grid = np.max(np.abs(fr.groups["stroke"][:, i, 0]))
        pk = h.peaks[f"stroke[{i}]<-f1"].peak_gain
        assert grid <= pk * (1 + 1e-9)
        assert pk == pytest.approx(grid, rel=1e-2)
    assert h.peaks["stroke[0]<-f1"].peak_gain != pytest.approx(h.peaks["stroke[1]<-f1"].peak_gain,
                                                          rel=1e-2)


def test_design_loop_of_a_two_actuator_design(preset, plant):
    from jacketctl.synthesis.sfc import design_sfc

    P, A, B, D, law = plant
    d = design_sfc(P, mu=0.8)
    loop = d.loop((0.01, 0.02))
    assert loop.gain.shape == (2, 12) and loop.tau == (0.01, 0.02)
    assert loop.margin() == delay_margin(A, B, d.gain)


def test_rate_limit_shares_per_actuator(plant):
    """Each channel's rate-limited share against the applied force's own slope
    (finite differences of run.u, independent of the actuator-state layout)."""
    P, A, B, D, law = plant
    kw = {"duration": 6.0, "force": "harmonic:2e4:1.8:1"}
    free = simulate_controller(A, B, D, law, (0.01, 0.02), **kw)
    top = np.max(np.abs(np.diff(free.u, axis=0) / np.diff(free.t)[:, None]), axis=0)
    r = (0.7 * top[0], 0.8 * top[1])
    for rates in (r, (None, r[1])):
        run = simulate_controller(A, B, D, law, (0.01, 0.02),
                                  limits=ActuatorLimits(rate_max=rates), **kw)
        mt = measure_controller(run, P.output_matrix(), P.stroke_matrix())
        slope = np.abs(np.diff(run.u, axis=0) / np.diff(run.t)[:, None])
        for i, ri in enumerate(rates):
            if ri is None:
                assert mt.rate_limited_fraction_by_actuator[i] == 0.0
                continue
            assert np.max(slope[:, i]) <= ri * (1 + 1e-6)
            share = np.mean(slope[:, i] >= ri * (1 - 1e-6))
            assert 0.05 < share < 0.95
            assert mt.rate_limited_fraction_by_actuator[i] == pytest.approx(share, abs=0.02)


def test_hinf_norm_common_delay_two_paths_agree(preset, plant):
    # a common delay goes through analysis.frequency.hinf_norms, a delay vector through the
    # controllers layer's own sweep: at (t, t (1 + 1e-9)) the two must give the same peaks
    P, A, B, D, law = plant
    h0 = ClosedLoop(preset, law.Dc, 0.015).hinf_norm(outputs=["control", "stroke"],
                                                      inputs=[1])
    h1 = ClosedLoop(preset, law.Dc, (0.015, 0.015 * (1 + 1e-9))).hinf_norm(
        outputs=["control", "stroke"], inputs=[1])
    assert h0.stable and h1.stable
    assert set(h0.peaks) == set(h1.peaks)
    for k in h0.peaks:
        assert h0.peaks[k].peak_gain == pytest.approx(h1.peaks[k].peak_gain, rel=1e-6), k
