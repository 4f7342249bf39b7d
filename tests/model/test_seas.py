"""Irregular seas: spectra, random-phase surfaces, the ``sea`` force kind and statistics."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from jacketctl.model.forces import IrregularWave, MorisonWave, parse_force
from jacketctl.model.seas import (
    SeaError,
    SeaState,
    jonswap,
    jonswap_normalisation,
    pierson_moskowitz,
    response_statistics,
    significant_peak_to_peak,
)
from jacketctl.simulation.kernel import force_eval, simulate

W = np.linspace(1e-3, 40.0, 400001)  # rad/s: wide and fine enough for the moments


@pytest.mark.parametrize("gamma", [1.0, 2.0, 3.3, 5.0])
def test_jonswap_m0_is_hs2_over_16(gamma):
    hs, tp = 8.0, 10.0
    m0 = np.trapezoid(jonswap(W, hs, tp, gamma), W)
    # the tail beyond 40 rad/s is 1.25 C (wp/40)^4 m0 ~ 1e-7 m0
    assert m0 == pytest.approx(hs**2 / 16, rel=1e-6)


def test_pm_m0_and_peak():
    hs, tp = 5.0, 8.0
    S = pierson_moskowitz(W, hs, tp)
    assert np.trapezoid(S, W) == pytest.approx(hs**2 / 16, rel=1e-6)
    assert W[np.argmax(S)] == pytest.approx(2 * math.pi / tp, rel=1e-4)
    np.testing.assert_array_equal(jonswap(W, hs, tp, 1.0), S)  # gamma = 1 is PM


def test_normalisation_against_dnv_closed_form():
    # DNV-RP-C205 3.5.5: A_gamma = 1 - 0.287 ln(gamma), an approximation good to ~1 %
    for g in (1.0, 2.0, 3.3, 5.0):
        assert jonswap_normalisation(g) == pytest.approx(1 - 0.287 * math.log(g), rel=0.01)


def test_spectra_against_wavespectra():
    wsp = pytest.importorskip("wavespectra.construct.frequency")
    hs, tp = 6.0, 9.0
    w = np.linspace(0.2, 6.0, 2001)
    f = w / (2 * math.pi)  # wavespectra works in Hz: E(f) = 2 pi S(w)
    # its Hs scaling integrates over the frequencies given: give a wide, fine grid
    fw = np.linspace(1e-4, 40.0, 400000) / (2 * math.pi)
    for gamma in (1.0, 3.3):
        ref = wsp.jonswap(fw, fp=1 / tp, gamma=gamma, hs=hs).values / (2 * math.pi)
        ours = jonswap(fw * 2 * math.pi, hs, tp, gamma)
        assert np.max(np.abs(ours - ref)) < 1e-6 * ref.max()
    ref = wsp.pierson_moskowitz(f, fp=1 / tp).values / (2 * math.pi)  # alpha-scaled
    ours = pierson_moskowitz(w, hs, tp)
    ratio = ours / ref  # PM shape: a constant factor (Hs vs alpha scaling)
    assert np.ptp(ratio) < 1e-9 * ratio.mean()


@pytest.mark.parametrize("spectrum, gamma, seed", [("jonswap", 3.3, 1), ("jonswap", 3.3, 7),
                                                    ("pm", 1.0, 3)])
def test_hs_and_tp_recovered_from_the_surface(spectrum, gamma, seed):
    from scipy.signal import welch

    sea = SeaState(spectrum, hs=7.0, tp=9.0, gamma=gamma, seed=seed, components=128)
    dt = 0.25
    t = np.arange(0.0, 6 * 3600.0, dt)  # a 6-hour record
    eta = sea.elevation(t)
    # Hs = 4 sqrt(m0): deterministic amplitudes, so only the finite record's beats remain
    assert 4 * eta.std() == pytest.approx(7.0, rel=0.02)
    f, P = welch(eta, fs=1 / dt, nperseg=4096)  # 0.0015 rad/s bins, ~70 averages
    w = 2 * math.pi * f
    S = P / (2 * math.pi)

    def tp_young(spec):
        # Young (1995)'s robust peak estimator wp = int w S^4 / int S^4: the raw argmax of a
        # broad (PM) peak is ill-conditioned. Its bias on the exact spectrum (-4.6 % for PM,
        # -0.9 % for gamma = 3.3) is separated from the sampling error below.
        return 2 * math.pi * np.sum(spec**4) / np.sum(w * spec**4)

    exact = tp_young(sea.density(w))
    assert exact == pytest.approx(9.0, rel=0.05)
    assert tp_young(S) == pytest.approx(exact, rel=0.03)  # sampling error of a 6-hour record
    # and the estimated spectrum follows the target around the peak (in m0)
    band = (w > 0.7 * sea.wp) & (w < 1.5 * sea.wp)
    assert np.trapezoid(S[band], w[band]) == pytest.approx(
        np.trapezoid(sea.density(w[band]), w[band]), rel=0.1)


def test_discretisation_equal_energy_and_seeded():
    sea = SeaState("jonswap", 8.0, 3.5, seed=4)
    w, a, ph = sea.discretise()
    assert w.size == 64 and np.all(np.diff(w) > 0)
    np.testing.assert_allclose(np.sum(a**2 / 2), sea.m0, rtol=1e-12)  # equal energy, total m0
    w2, _, ph2 = SeaState("jonswap", 8.0, 3.5, seed=4).discretise()
    np.testing.assert_array_equal(ph, ph2)
    np.testing.assert_array_equal(w, w2)
    _, _, ph3 = SeaState("jonswap", 8.0, 3.5, seed=5).discretise()
    assert not np.array_equal(ph, ph3)


@pytest.mark.parametrize("kw, match", [
    ({"spectrum": "bretschneider"}, "sea.spectrum"),
    ({"hs": -1.0}, "sea.hs"),
    ({"tp": 0.0}, "sea.tp"),
    ({"gamma": 0.5}, "sea.gamma"),
    ({"spectrum": "pm", "gamma": 2.0}, "sea.gamma"),
    ({"seed": -1}, "sea.seed"),
    ({"components": 0}, "sea.components"),
])
def test_sea_state_validation(kw, match):
    args = {"spectrum": "jonswap", "hs": 8.0, "tp": 10.0, **kw}
    with pytest.raises(SeaError, match=match) as e:
        SeaState(**args)
    assert "\n" not in str(e.value)


def _force(leg_x=None) -> IrregularWave:
    base = MorisonWave.from_source(None, cd=0.8, cm=1.5)
    if leg_x is not None:
        base = MorisonWave(base.wave, dataclasses.replace(base.jacket, leg_x=leg_x))
    return IrregularWave(SeaState("jonswap", 8.0, 3.5, seed=2, components=48), base)


@pytest.mark.parametrize("leg_x", [None, (0.0, 12.0, 12.0, 30.0)])
def test_kernel_force_equals_reference(leg_x):
    force = _force(leg_x)
    rng = np.random.default_rng(0)
    p = force.params()
    for _ in range(20):
        x = rng.normal(size=6) * np.array([30, 50, 1, 10, 0.5, 1])
        t = rng.uniform(0.0, 500.0)
        out = np.empty(2)
        force_eval(np.int64(force.KIND), p, x, t, out)
        ref = force(x, t)
        np.testing.assert_allclose(out, ref, rtol=1e-11, atol=1e-11 * np.max(np.abs(ref)))


def test_simulation_force_equals_reference_and_is_bounded():
    from jacketctl.io.gains import NAMED_GAINS
    from jacketctl.model.presets import PRESETS

    force = _force()
    A, B, D = PRESETS["paper"].platform.matrices()
    r = simulate(A, B, D, np.array(NAMED_GAINS["paper-sfc"]), 0.02, duration=20.0, force=force)
    ref = force.evaluate(r.t, r.x)
    np.testing.assert_allclose(r.f, ref, rtol=1e-10, atol=1e-10 * np.max(np.abs(ref)))
    zero = force.evaluate(r.t, np.zeros_like(r.x))
    assert np.max(np.abs(zero)) <= force.magnitude()


def test_spec_round_trip():
    force = _force()
    back = parse_force(force.spec, 2)
    assert isinstance(back, IrregularWave) and back == force
    assert back.sea == force.sea
    f2 = parse_force("sea:pm:hs=4:tp=8:seed=3:cd=0.7", 2)
    assert f2.sea == SeaState("pm", 4.0, 8.0, seed=3) and f2.jacket.cd == 0.7
    with pytest.raises(ValueError, match="tp is required"):
        parse_force("sea:jonswap:hs=4", 2)
    with pytest.raises(ValueError, match="sea.gamma"):
        parse_force("sea:jonswap:hs=4:tp=8:gamma=0.1", 2)


def test_significant_peak_to_peak_hand_value():
    # six full sine cycles of amplitudes 1..6: heights 2, 4, ..., 12; highest third: 12, 10
    s = np.linspace(0.0, 2 * math.pi, 401)[:-1]
    y = np.concatenate([[-0.01]] + [A * np.sin(s) for A in (3, 1, 6, 2, 5, 4)] + [[0.0]])
    assert significant_peak_to_peak(y) == pytest.approx(11.0, rel=1e-4)
    assert significant_peak_to_peak(np.linspace(0, 1, 10)) == pytest.approx(1.0)  # no cycles


def test_response_statistics_of_a_sinusoid():
    class Run:  # the attributes response_statistics reads
        t = np.linspace(0.0, 100.0, 100001)
        x = np.zeros((t.size, 6))
        u = 3.0 * np.cos(1.3 * t)

    Run.x[:, 0] = 0.2 * np.sin(1.8 * Run.t)
    C = np.array([[1.0, 0, 0, 0, 0, 0], [2.0, 0, 0, 0, 0, 0]])
    st = response_statistics(Run(), C, (10.0, 90.0))
    np.testing.assert_allclose(st.floors_rms, [0.2 / math.sqrt(2), 0.4 / math.sqrt(2)],
                               rtol=2e-3)
    np.testing.assert_allclose(st.floors_sig_pp, [0.4, 0.8], rtol=1e-5)
    np.testing.assert_allclose(st.floors_max, [0.2, 0.4], rtol=1e-5)
    assert st.control_rms == pytest.approx(3.0 / math.sqrt(2), rel=2e-3)
    assert st.control_range == pytest.approx(6.0, rel=1e-5)


# ----------------------------------------------------------- equal-frequency discretisation
def _sdof_variance(w, a, wn=1.818, xi=0.005):
    """Ensemble variance of a linear oscillator's response to the components (a_n^2/2 |H|^2)."""
    h2 = 1.0 / ((wn**2 - w**2) ** 2 + (2.0 * xi * wn * w) ** 2)
    return float(np.sum(0.5 * a**2 * h2))


def _sdof_exact(sea, wn=1.818, xi=0.005):
    w = np.linspace(1e-3, 12.0, 2_000_001)
    h2 = 1.0 / ((wn**2 - w**2) ** 2 + (2.0 * xi * wn * w) ** 2)
    return float(np.trapezoid(sea.density(w) * h2, w))


def test_equal_energy_misses_mode_1_and_equal_frequency_resolves_it():
    sea = SeaState("jonswap", 4.0, 9.0)
    w, _, _ = sea.discretise()
    assert np.min(np.abs(w - 1.818)) > 0.05 * 1.818  # the finding, kept as the default
    res = sea.resolving([1.818, 10.8683], [0.005, 0.005], 600.0)
    w, a, _ = res.discretise()
    assert res.discretisation == "equal-frequency"
    assert np.min(np.abs(w - 1.818)) < 0.005 * 1.818
    assert np.sum(a**2) / 2 == pytest.approx(sea.m0, rel=3e-3)
    # deterministic given the seed; the phases are those of the equal-energy sea
    w2, a2, p2 = res.discretise()
    assert np.array_equal(w, w2) and np.array_equal(a, a2)
    assert np.array_equal(p2[:64], sea.discretise()[2])
    assert not np.array_equal(w, SeaState("jonswap", 4.0, 9.0, seed=1).resolving(
        [1.818], [0.005], 600.0).discretise()[0])


def test_linear_response_std_converges_in_the_number_of_components():
    sea = SeaState("jonswap", 4.0, 9.0)
    exact = _sdof_exact(sea)
    lo, hi = sea.resolving([1.818], [0.005], 600.0).band()
    errs = []
    for n in (50, 200, 800, 3200):
        e = []
        for seed in range(8):  # the jitter is random: average the error over seeds
            s = SeaState("jonswap", 4.0, 9.0, seed=seed, components=n,
                         discretisation="equal-frequency", band_max=hi)
            e.append(abs(math.sqrt(_sdof_variance(*s.discretise()[:2]) / exact) - 1.0))
        errs.append(float(np.mean(e)))
    assert errs[-1] < 0.01
    assert errs[0] > 3 * errs[-1]
    # the chosen count is converged; 64 equal-energy components are not
    r = sea.resolving([1.818], [0.005], 600.0)
    assert math.sqrt(_sdof_variance(*r.discretise()[:2]) / exact) == pytest.approx(1.0, abs=0.03)
    assert abs(math.sqrt(_sdof_variance(*sea.discretise()[:2]) / exact) - 1.0) > 0.1


def test_equal_frequency_validation_and_spec_round_trip():
    with pytest.raises(SeaError, match="discretisation"):
        SeaState("jonswap", 4.0, 9.0, discretisation="bogus")
    with pytest.raises(SeaError, match="band_max"):
        SeaState("jonswap", 4.0, 9.0, band_max=3.0)
    f = parse_force("sea:jonswap:hs=4:tp=9:components=300:discretisation=equal-frequency"
                    ":band_max=5", 2)
    assert f.sea.band()[1] == 5.0
    assert parse_force(f.spec, 2) == f
    assert "discretisation" not in parse_force("sea:pm:hs=4:tp=9", 2).spec
