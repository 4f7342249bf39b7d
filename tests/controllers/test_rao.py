"""The wave-elevation input (the RAO) of the loop object and ClosedLoop.spectral, against
independent oracles: time-domain runs of the Morison force (jacketctl.simulation.kernel), the
spectral analysis's variance, the exact stability of the loop."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from jacketctl.analysis.margin import spectral_abscissa
from jacketctl.controllers.base import ControllerLaw
from jacketctl.controllers.loop import ClosedLoop
from jacketctl.controllers.predictor import PredictorController
from jacketctl.controllers.seastate import SMALL_AMPLITUDE, SpectralError
from jacketctl.io.gains import NAMED_GAINS
from jacketctl.model.forces import MorisonWave
from jacketctl.model.presets import resolve_platform
from jacketctl.model.seas import SeaState
from jacketctl.simulation.kernel import simulate
from jacketctl.studies.spectral import spectral_analysis

K = np.asarray(NAMED_GAINS["paper-sfc"])
TAU = 0.03
_P = resolve_platform("paper")
BASE = MorisonWave.for_platform(_P)
# the platform's outputs are the jacket's floors (floor 1 = "floor1"), as in the spectral
# analysis, so that "floor 1" means the same in both
PLAT = _P.replace(floors=tuple(tuple(r) for r in BASE.jacket.floor_matrix()),
                  floor_names=BASE.jacket.floor_names)
A, B, D = PLAT.matrices()
C1 = PLAT.output_matrix()[0]
SPREAD = (-20.0, -20.0, 25.0, 25.0)  # legs at two positions: the wave's phase k X matters


def _regular(w, height, **jacket):
    wave = dataclasses.replace(BASE.wave, height=height, wavenumber=None, frequency=w,
                               **{k: v for k, v in jacket.items() if k == "current"})
    jac = dataclasses.replace(BASE.jacket, leg_x=SPREAD,
                              **{k: v for k, v in jacket.items() if k != "current"})
    return MorisonWave(wave, jac)


def _amplitude(t, y, w, periods=5):
    m = t >= t[-1] - periods * 2 * math.pi / w
    return 0.5 * (y[m].max() - y[m].min())


def test_the_loop_decays_fast_enough_for_the_oracle():
    assert -spectral_abscissa(A, B, K, TAU) >= 0.05


@pytest.mark.parametrize("w", [0.6, 1.818])
def test_inertia_only_rao_equals_a_time_domain_run(w):
    """Cd = 0: the Morison force is exactly linear in the wave; the steady floor-1 amplitude
    of the nonlinear-model kernel is |RAO(w)| H / 2 (within 1 %; measured ~1e-6)."""
    H = 0.02
    frc = _regular(w, H, cd=0.0)
    loop = ClosedLoop(PLAT, K, TAU)
    rao = loop.frequency_response([w], outputs=["floors"], inputs=["eta"], base=frc)
    assert rao.linearisation == SMALL_AMPLITUDE and rao.input_names == ("eta",)
    g = abs(rao.channels()["floors[0]<-eta"][0])
    run = simulate(A, B, D, K, TAU, duration=60.0 + 10 * math.pi / w, force=frc, dt=1e-2)
    amp = _amplitude(run.t, run.x @ C1, w)
    assert amp == pytest.approx(g * H / 2, rel=0.01)
    assert amp == pytest.approx(g * H / 2, rel=1e-4)  # what is measured


def test_small_amplitude_rao_with_drag_and_current_equals_a_time_domain_run():
    """Cd = 1, current 1 m/s, a 2 mm wave: the drag linearised about the current
    (c_q = 2 |U|, its equivalent damping in the loop) is the time domain's small-signal
    response."""
    w, H = 1.5, 0.002
    frc = _regular(w, H, current=1.0)
    loop = ClosedLoop(PLAT, K, TAU)
    g = abs(loop.frequency_response([w], outputs=["floors"], inputs=["eta"], base=frc)
            .channels()["floors[0]<-eta"][0])
    run = simulate(A, B, D, K, TAU, duration=60.0 + 10 * math.pi / w, force=frc, dt=1e-2)
    amp = _amplitude(run.t, run.x @ C1, w)
    assert amp == pytest.approx(g * H / 2, rel=0.01)
    # without the equivalent damping the RAO is measurably different (the test can fail)
    el = loop.elevation_input(base=frc)
    assert np.max(np.abs(el.damping)) > 0.0



def test_predictor_rao_with_drag_keeps_the_nominal_prediction_model():
    """The predictor's plant carries the drag's damping, its prediction model (A, B) does
    not: at 9.5 rad/s the two choices differ by ~5 %; the time domain decides."""
    w, H = 9.5, 0.002
    frc = _regular(w, H, current=1.0)
    pl = ClosedLoop(PLAT, PredictorController(K, 0.1, A, B), 0.08)
    r = pl.frequency_response([w], outputs=["floors"], inputs=["eta"], base=frc)
    res = pl.simulate(40.0 + 20 * math.pi / w, force=frc, dt=1e-3)
    assert _amplitude(res.t, res.floors[:, 0], w) == pytest.approx(
        abs(r.channels()["floors[0]<-eta"][0]) * H / 2, rel=0.01)


def test_rao_of_a_dynamic_law_and_of_the_predictor_equal_time_domain_runs():
    w, H = 1.2, 0.02
    frc = _regular(w, H, cd=0.0)
    law = ControllerLaw(name="LP-SFC", measures=tuple(f"x{i}" for i in range(6)),
                        Cy=np.eye(6), Ac=np.array([[-150.0]]), Bc=(150.0 * K)[None, :],
                        Cc=np.array([1.0]), Dc=np.zeros(6))
    for ctrl, tau in ((law, 0.02), (PredictorController(K, 0.1, A, B), 0.08)):
        loop = ClosedLoop(PLAT, ctrl, tau)
        r = loop.frequency_response([w], outputs=["floors", "control"], inputs=["f1", "eta"],
                                    base=frc)
        assert r.input_names == ("f1", "eta")
        res = loop.simulate(60.0 + 10 * math.pi / w, force=frc, dt=1e-3)
        assert _amplitude(res.t, res.floors[:, 0], w) == pytest.approx(
            abs(r.channels()["floors[0]<-eta"][0]) * H / 2, rel=0.01), ctrl.name
        assert _amplitude(res.t, res.u, w) == pytest.approx(
            abs(r.channels()["control<-eta"][0]) * H / 2, rel=0.01), ctrl.name
        nrm = loop.hinf_norm(outputs=["floors"], inputs=["eta"], base=frc, points=400)
        assert nrm.rao_stable is True and nrm.linearisation == SMALL_AMPLITUDE
        assert nrm.peaks["floors[0]<-eta"].peak_gain >= abs(r.channels()["floors[0]<-eta"][0])


def test_sea_linearised_rao_integrates_to_the_spectral_variance():
    """(b) consistency: int |RAO_floor1|^2 S_eta dw on the spectral grid is the spectral
    analysis's floor-1 variance (the same fixed point, its damping in the loop)."""
    sea = SeaState("jonswap", 4.0, 9.0)
    res = spectral_analysis(PLAT, K, TAU, sea, BASE)
    loop = ClosedLoop(PLAT, K, TAU)
    r = loop.frequency_response(res.omega, outputs=["floors", "control"], inputs=["eta"],
                                sea=sea, base=BASE)
    assert r.linearisation == "sea jonswap:hs=4:tp=9:gamma=3.3"
    S = sea.density(res.omega)
    for name, ref in (("floors[0]", res.std["floors"][0]), ("control", res.std["control"])):
        var = np.trapezoid(np.abs(r.channels()[f"{name}<-eta"]) ** 2 * S, res.omega)
        assert var == pytest.approx(ref**2, rel=1e-9), name
    # the sea's RAO is not the small-amplitude one (the Borgman damping is larger)
    r0 = loop.frequency_response([1.818], outputs=["floors"], inputs=["eta"], base=BASE)
    r1 = loop.frequency_response([1.818], outputs=["floors"], inputs=["eta"], sea=sea,
                                 base=BASE)
    assert abs(r1.channels()["floors[0]<-eta"][0]) < 0.95 * abs(
        r0.channels()["floors[0]<-eta"][0])


def test_hinf_of_eta_channels_and_the_force_channels_unchanged():
    loop = ClosedLoop(PLAT, K, TAU)
    both = loop.hinf_norm(outputs=["floors"], inputs=["f1", "eta"], points=800)
    only_f = loop.hinf_norm(outputs=["floors"], inputs=["f1"], points=800)
    for k, v in only_f.peaks.items():
        assert both.peaks[k] == v
    assert {"floors[0]<-eta", "floors<-eta", "floors<-f"} <= set(both.peaks)
    assert both.linearisation == SMALL_AMPLITUDE and both.rao_stable is True
    assert only_f.linearisation is None and only_f.rao_stable is None
    # no finer grid point exceeds the reported peak
    pk = both.peaks["floors[0]<-eta"]
    w = np.concatenate([np.geomspace(*both.band, 8000),
                        np.linspace(0.9 * pk.peak_omega, 1.1 * pk.peak_omega, 4001)])
    g = np.abs(loop.frequency_response(w, outputs=["floors"], inputs=["eta"])
               .channels()["floors[0]<-eta"])
    assert g.max() <= pk.peak_gain * (1 + 1e-6)
    # unstable at 0.06 s: no norm for any channel
    bad = loop.with_delay(0.06).hinf_norm(outputs=["floors"], inputs=["eta"], points=200)
    assert bad.rao_stable is False
    assert all(v.peak_gain is None for v in bad.peaks.values())


def test_spectral_method_of_the_loop_is_spectral_analysis():
    sea = SeaState("jonswap", 4.0, 9.0)
    loop = ClosedLoop(PLAT, K, TAU)
    a = loop.spectral(sea, base=BASE, duration=7200.0)
    b = spectral_analysis(PLAT, K, TAU, sea, BASE, duration=7200.0)
    assert a.to_dict() == b.to_dict()
    np.testing.assert_array_equal(a.damping, b.damping)
    np.testing.assert_array_equal(a.spectra["floors"], b.spectra["floors"])
    # a preset loop takes the preset's wave force
    c = ClosedLoop("paper", K, TAU).spectral(sea)
    assert c.to_dict()["std"] == spectral_analysis(_P, K, TAU, sea, BASE).to_dict()["std"]
    with pytest.raises(SpectralError, match="unstable"):
        loop.with_delay(0.06).spectral(sea)


def test_sea_linearisation_of_other_loop_kinds():
    """The fixed point with a controller law equal to the gain, and with a predictor of
    assumed delay 0, is the static gain's; a dynamic law's is a fixed point of its own."""
    from jacketctl.controllers.base import state_feedback
    from jacketctl.controllers.seastate import linearise_sea
    from jacketctl.model import linear_morison as lm

    sea = SeaState("jonswap", 4.0, 9.0)
    ref = linearise_sea(PLAT, K, TAU, sea, BASE)
    w = np.array([0.8, 1.3, 1.818])
    r_ref = ClosedLoop(PLAT, K, TAU).frequency_response(w, inputs=["eta"], sea=sea,
                                                        base=BASE)
    for ctrl in (state_feedback(K), PredictorController(K, 0.0, A, B)):
        lin = linearise_sea(PLAT, ctrl, TAU, sea, BASE)
        np.testing.assert_allclose(lin.c, ref.c, rtol=1e-10)
        np.testing.assert_allclose(lin.damping, ref.damping, rtol=1e-10)
        r = ClosedLoop(PLAT, ctrl, TAU).frequency_response(w, inputs=["eta"], sea=sea,
                                                           base=BASE)
        for g in r.groups:
            np.testing.assert_allclose(r.groups[g], r_ref.groups[g], rtol=1e-8)
    law = ControllerLaw(name="LP-SFC", measures=tuple(f"x{i}" for i in range(6)),
                        Cy=np.eye(6), Ac=np.array([[-150.0]]), Bc=(150.0 * K)[None, :],
                        Cc=np.array([1.0]), Dc=np.zeros(6))
    lin = linearise_sea(PLAT, law, 0.02, sea, BASE)
    assert lin.converged and lin.stable and lin.gain is law
    # its c is Borgman's coefficient of its own relative-velocity std (within tol)
    vs = lin.X[:, 1:4:2] @ lin.nodes.phi
    sig = np.sqrt(np.trapezoid(np.abs(lin.T - vs) ** 2 * lin.S[:, None], lin.omega, axis=0))
    np.testing.assert_allclose(lm.gaussian_drag(lin.nodes.current, sig)[1], lin.c, rtol=1e-5)
    nrm = ClosedLoop(PLAT, law, 0.02).hinf_norm(outputs=["floors"], inputs=["eta"], sea=sea,
                                                base=BASE, points=400)
    assert nrm.rao_stable is True and nrm.linearisation.startswith("sea jonswap")
    with pytest.raises(ValueError, match="static gains"):
        from jacketctl.controllers.seastate import spectral_statistics
        spectral_statistics(PLAT, lin)


def test_bad_inputs_are_one_line_value_errors():
    loop = ClosedLoop(PLAT, K, TAU)
    pred = ClosedLoop(PLAT, PredictorController(K, 0.1, A, B), 0.08)
    for call, match in (
        (lambda: loop.frequency_response([1.0], inputs=["f3"]), "inputs"),
        (lambda: loop.frequency_response([1.0], inputs=["eta", "eta"]), "inputs"),
        (lambda: loop.frequency_response([1.0], inputs=["wave"]), "inputs"),
        (lambda: loop.frequency_response([1.0], inputs=[True]), "inputs"),
        (lambda: loop.frequency_response([1.0], inputs=["eta"], sea="jonswap"), "SeaState"),
        (lambda: loop.frequency_response([1.0], inputs=["eta"], base="wave"), "MorisonWave"),
        (lambda: pred.spectral(SeaState("jonswap", 4.0, 9.0)), "static gains"),
        (lambda: loop.frequency_response([1.0], sea=SeaState("jonswap", 4.0, 9.0)), "eta"),
        (lambda: loop.hinf_norm(inputs=["f1"], base=BASE), "eta"),
    ):
        with pytest.raises(ValueError, match=match) as e:
            call()
        assert "\n" not in str(e.value)
    # old forms keep working: 1-based integers
    r = loop.frequency_response([1.0], inputs=[2])
    assert r.input_names == ("f2",) and r.linearisation is None
    assert loop.frequency_response([1.0], inputs=["2", "eta"]).input_names == ("f2", "eta")
    with pytest.raises(ValueError, match="inputs"):
        loop.frequency_response([1.0], inputs=1.5)


@pytest.mark.parametrize("option", ["wheeler", "extrapolation"])
def test_surface_kinematics_are_refused_not_ignored(option):
    # the linearisations are about the mean water level: a jacket wetted to the
    # instantaneous surface is refused in one line by the spectral method and the RAO
    from jacketctl.io.gains import parse_gain
    from jacketctl.model.forces import MorisonWave
    from jacketctl.model.presets import get_preset
    from jacketctl.model.seas import SeaState

    pre = get_preset("paper")
    base = pre.wave_force(pre.platform)
    surf = MorisonWave(base.wave, dataclasses.replace(base.jacket, kinematics_above_swl=option))
    loop = ClosedLoop(pre.platform, parse_gain("paper-sfc", pre.platform.n_states), 0.02)
    with pytest.raises(ValueError, match="kinematics_above_swl"):
        loop.spectral(SeaState("jonswap", 4.0, 9.0), base=surf)
    with pytest.raises(ValueError, match="kinematics_above_swl"):
        loop.frequency_response([1.0, 2.0], inputs=["eta"], base=surf)
