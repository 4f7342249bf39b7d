"""controllers.seastate (the spectral statistics) for m > 1 actuators.

Oracles: two identical half TMDs sharing a gain are the one-TMD platform (the m = 1 path,
computed independently): same floors, half the force per actuator, the same stroke per TMD,
half the power each and the same total; the statistics from the loop's exact FRFs
(analysis.frequency, its own per-channel delay factors) with an asymmetric gain and distinct
delays; the nonlinear time-domain model (two seeds) for the floors and the forces.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from jacketctl.controllers.loop import ClosedLoop
from jacketctl.controllers.seastate import frequency_grid, spectral_response
from jacketctl.io.gains import parse_gain
from jacketctl.model.forces import IrregularWave
from jacketctl.model.platform import Platform, Tmd
from jacketctl.model.presets import get_preset, resolve_platform
from jacketctl.model.seas import SeaState
from jacketctl.simulation.kernel import simulate
from jacketctl.studies.spectral import spectral_analysis

PLAT = resolve_platform("paper")
BASE = get_preset("paper").wave_force(PLAT)
K = parse_gain("paper-sfc", 6)
SEA = SeaState("jonswap", 4.0, 9.0)
NM = PLAT.n_modes


def split_platform() -> Platform:
    half = Tmd(phi=PLAT.phi, wT=PLAT.wT, xiT=PLAT.xiT, mT=PLAT.mT / 2, KT=PLAT.KT / 2,
               CT=PLAT.CT / 2)
    return Platform.from_tmds(PLAT.w, PLAT.xi, [half, half], floors=PLAT.floors,
                              floor_names=PLAT.floor_names)


def split_gain(k, a: float = 0.5) -> np.ndarray:
    """Rows u_1 = a k x, u_2 = (1 - a) k x on the split state (each TMD coordinate half)."""
    row = np.concatenate([k[:2 * NM], k[2 * NM:] / 2, k[2 * NM:] / 2])
    return np.vstack([a * row, (1 - a) * row])


P2 = split_platform()


def test_two_half_actuators_are_the_one_actuator_statistics():
    r1 = spectral_analysis(PLAT, K, 0.03, SEA, BASE)
    for tau in (0.03, (0.03, 0.03)):
        r2 = spectral_analysis(P2, split_gain(K), tau, SEA, BASE)
        for key in ("mean", "std", "expected_max", "zero_crossing_hz"):
            np.testing.assert_allclose(getattr(r2, key)["floors"], getattr(r1, key)["floors"],
                                       rtol=1e-9)
        assert len(r2.actuators) == 2
        for a in r2.actuators:
            assert a["std"]["control"] == pytest.approx(r1.std["control"] / 2, rel=1e-9)
            assert a["mean"]["control"] == pytest.approx(r1.mean["control"] / 2, rel=1e-9)
            assert a["std"]["stroke"] == pytest.approx(r1.std["stroke"], rel=1e-9)
            assert a["mean"]["stroke"] == pytest.approx(r1.mean["stroke"], rel=1e-9)
            assert a["significant"]["stroke_sig_pp"] == pytest.approx(
                r1.significant["stroke_sig_pp"], rel=1e-9)
            assert a["power_mean_w"] == pytest.approx(r1.power_mean_w / 2, rel=1e-9)
        assert r2.power_mean_w == pytest.approx(r1.power_mean_w, rel=1e-9)
        # the m = 1 keys: the largest over the actuators
        assert r2.std["control"] == pytest.approx(r1.std["control"] / 2, rel=1e-9)
        d = r2.to_dict()
        assert d["actuators"][1]["std"]["stroke"] == pytest.approx(r1.std["stroke"], rel=1e-9)
        assert "actuators" not in r1.to_dict()


R1 = spectral_analysis(PLAT, K, 0.03, SEA, BASE)


@given(st.floats(0.05, 0.95))
@settings(max_examples=6, deadline=None)
def test_any_split_of_one_gain_is_the_one_actuator_loop(a):
    """u_1 = a k x, u_2 = (1 - a) k x on two identical half TMDs, same delay: the structure
    and the TMDs' mean motion are the one-actuator loop (the gain reads the mean only), so
    the floors are its floors and the forces a and 1 - a of its force. (The TMDs' difference
    mode is driven by u_1 - u_2, so the strokes and powers differ unless a = 1/2.)"""
    r = spectral_analysis(P2, split_gain(K, a), 0.03, SEA, BASE)
    np.testing.assert_allclose(r.std["floors"], R1.std["floors"], rtol=1e-8)
    a0, a1 = r.actuators
    assert a0["std"]["control"] == pytest.approx(a * R1.std["control"], rel=1e-8)
    assert a1["std"]["control"] == pytest.approx((1 - a) * R1.std["control"], rel=1e-8)
    assert r.std["control"] == pytest.approx(max(a, 1 - a) * R1.std["control"], rel=1e-8)


def _trapz(y, w):
    return np.trapezoid(y, w, axis=0)


def test_statistics_are_the_loop_frf_with_per_channel_delays():
    """Asymmetric shares (0.7 / 0.3) and delays (0, 0.04 s): every per-actuator statistic
    from the FRFs of ClosedLoop.frequency_response at the same linearisation."""
    K2 = split_gain(K, 0.7)
    taus = (0.0, 0.04)
    r = spectral_response(P2, K2, taus, SEA, BASE)
    assert r.tau == taus
    w = frequency_grid(SEA, P2.w, P2.xi)
    S = SEA.density(w)
    fr = ClosedLoop(P2, K2, taus).frequency_response(w, inputs=["eta"], sea=SEA, base=BASE)
    U = fr.groups["control"][:, :, 0]  # (M, 2)
    St = fr.groups["stroke"][:, :, 0]
    Y = fr.groups["floors"][:, :, 0]
    np.testing.assert_allclose(r.std["floors"], np.sqrt(_trapz(np.abs(Y) ** 2 * S[:, None],
                                                               w)), rtol=1e-9)
    std_u = np.sqrt(_trapz(np.abs(U) ** 2 * S[:, None], w))
    std_s = np.sqrt(_trapz(np.abs(St) ** 2 * S[:, None], w))
    power = _trapz(np.real(U * np.conj(1j * w[:, None] * St)) * S[:, None], w)
    for i, a in enumerate(r.actuators):
        assert a["tau_s"] == taus[i]
        assert a["std"]["control"] == pytest.approx(std_u[i], rel=1e-9)
        assert a["std"]["stroke"] == pytest.approx(std_s[i], rel=1e-9)
        assert a["power_mean_w"] == pytest.approx(power[i], rel=1e-7)
    assert r.power_mean_w == pytest.approx(power.sum(), rel=1e-7)
    assert r.std["control"] == pytest.approx(std_u.max(), rel=1e-12)
    # distinct actuators really differ (the oracle would not see a swapped row otherwise)
    assert std_u[0] > 2 * std_u[1]
    assert abs(std_s[0] - std_s[1]) > 1e-3 * std_s[0]


def test_time_domain_two_actuators_distinct_delays():
    """Nonlinear time-domain model, one fixed seed (scripts/validate_spectral.py's method,
    shortened): floor 1 and each actuator's force std within 10 %, each power within 20 %;
    the ratios between the actuators (common sampling error) within 1 % and 2 %."""
    K2 = split_gain(K, 0.7)
    taus = (0.0, 0.03)
    r = spectral_analysis(P2, K2, taus, SEA, BASE)
    A, B, D = P2.matrices()
    s = SeaState("jonswap", 4.0, 9.0, seed=0).resolving([1.818], [0.02], 250.0)
    run = simulate(A, B, D, K2, np.array(taus), duration=300.0, force=IrregularWave(s, BASE))
    sel = run.t > 50.0
    sy = (run.x[sel] @ P2.output_matrix()[0]).std()
    su = run.u[sel].std(axis=0)
    pw = np.mean(run.u[sel] * (run.x[sel] @ P2.stroke_velocity_matrix().T), axis=0)
    assert sy == pytest.approx(r.std["floors"][0], rel=0.10)
    a0, a1 = r.actuators
    for i, a in enumerate(r.actuators):
        assert su[i] == pytest.approx(a["std"]["control"], rel=0.10)
        assert pw[i] == pytest.approx(a["power_mean_w"], rel=0.20)
    assert su[0] / su[1] == pytest.approx(a0["std"]["control"] / a1["std"]["control"],
                                          rel=0.01)
    assert pw[0] / pw[1] == pytest.approx(a0["power_mean_w"] / a1["power_mean_w"], rel=0.02)


def test_bad_delays_and_gains():
    with pytest.raises(ValueError, match="tau"):
        spectral_response(P2, split_gain(K), (0.01, 0.02, 0.03), SEA, BASE)
    with pytest.raises(ValueError, match="gain"):
        spectral_response(P2, K, 0.01, SEA, BASE)
    with pytest.raises(ValueError, match="tau"):
        spectral_response(PLAT, K, (0.01, 0.02), SEA, BASE)


def test_closed_loop_spectral_is_the_function():
    K2 = split_gain(K, 0.7)
    r = ClosedLoop(P2, K2, (0.0, 0.02)).spectral(SEA, base=BASE)
    ref = spectral_response(P2, K2, (0.0, 0.02), SEA, BASE)
    assert r.actuators == ref.actuators and r.std == ref.std
