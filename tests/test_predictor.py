"""Predictor feedback (jacketctl.controllers.predictor): finite spectrum, safe quadrature,
exact mismatch analysis against the implemented loop."""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.linalg as sla

from jacketctl.analysis.margin import delay_margin
from jacketctl.controllers import PredictorController, mismatch_analysis, simulate_predictor
from jacketctl.controllers.predictor import (
    discrete_spectral_abscissa,
    measure_predictor,
    predictor_characteristic,
)
from jacketctl.io.gains import parse_gain
from jacketctl.model.presets import get_preset

X0 = np.array([0.1, 0.0, 0.01, 0.0, 0.05, 0.0])


@pytest.fixture(scope="module")
def plant():
    P = get_preset("paper-calibrated").platform
    A, B, D = P.matrices()
    return P, A, B, D, parse_gain("paper-sfc")


@pytest.mark.parametrize("h", [0.05, 0.2])
def test_matched_delay_equals_delay_free_loop(plant, h):
    """h = tau, no force: x(t) for t >= tau is e^{(A+BK)(t-tau)} e^{A tau} x0 (the delay-free
    loop from the predicted state), up to the 4th-order discretisation error."""
    _, A, B, D, K = plant
    ctrl = PredictorController(K, h, A, B)
    errs = []
    for dt in (0.005, 0.0025):
        r = simulate_predictor(A, B, D, ctrl, h, duration=6.0, x0=X0, dt=dt)
        assert not r.diverged
        sel = r.t >= h - 1e-12
        xp = sla.expm(A * h) @ X0
        Acl = A + np.outer(B, K)
        ref = np.array([sla.expm(Acl * (t - h)) @ xp for t in r.t[sel]])
        errs.append(np.max(np.abs(r.x[sel] - ref) / np.max(np.abs(ref), axis=0)))
        # before tau the plant is open loop (u = 0)
        pre = r.t < h - 1e-12
        assert np.allclose(r.u[pre], 0.0)
    assert errs[1] < 2e-5
    assert errs[0] / errs[1] > 10.0  # 4th order: ratio ~16 when the step is halved


def test_matched_delay_beats_nominal_limit(plant):
    """The nominal loop u = K x(t - tau) fails beyond 0.044 s; the predictor with the known
    delay keeps the spectrum of A + B K at tau = 0.3 s (implemented loop and simulation)."""
    _, A, B, D, K = plant
    dm = delay_margin(A, B, K)
    assert 0.04 < dm < 0.05
    nominal = float(np.max(np.linalg.eigvals(A + np.outer(B, K)).real))
    ctrl = PredictorController(K, 0.3, A, B)
    assert discrete_spectral_abscissa(A, B, ctrl, 0.3) == pytest.approx(nominal, abs=1e-4)
    r = simulate_predictor(A, B, D, ctrl, 0.3, duration=40.0, x0=X0)
    assert not r.diverged and np.max(np.abs(r.x[-200:])) < 1e-12


def test_naive_rectangle_rule_unstable_where_gregory_is_stable(plant):
    """Mondie & Michiels (2003): point delays from a coarse rectangle rule make the loop
    unstable although A + B K is stable and the exact predictor is; the mesh quadrature is
    stable. Checked on the spectrum of the implemented loop and by a long simulation."""
    _, A, B, D, K = plant
    h = 0.1
    th = np.linspace(0.0, h, 2001)
    kb = np.abs([K @ sla.expm(A * t) @ B for t in th])
    assert np.sum(0.5 * (kb[1:] + kb[:-1]) * np.diff(th)) > 1.0  # the dangerous regime
    safe = PredictorController(K, h, A, B)
    naive = PredictorController(K, h, A, B, quadrature="rectangle", rect_nodes=4)
    a_safe = discrete_spectral_abscissa(A, B, safe, h)
    a_naive = discrete_spectral_abscissa(A, B, naive, h)
    assert a_safe < -1.0 and a_naive > 1.0
    # refining the naive grid does not cure it (h = 0.2 s: 4 and 8 nodes both unstable)
    for q in (4, 8):
        c = PredictorController(K, 0.2, A, B, quadrature="rectangle", rect_nodes=q)
        assert discrete_spectral_abscissa(A, B, c, 0.2) > 0.1
    assert discrete_spectral_abscissa(A, B, safe.with_delay(0.2), 0.2) < -1.0
    rs = simulate_predictor(A, B, D, safe, h, duration=30.0, x0=X0)
    rn = simulate_predictor(A, B, D, naive, h, duration=30.0, x0=X0)
    assert not rs.diverged and np.max(np.abs(rs.x[-100:])) < 1e-8
    assert rn.diverged  # grows like exp(2.7 t) to 1e6 x the initial size


def test_mismatch_intervals_match_implemented_loop(plant):
    """The exact stability intervals in the true delay (characteristic function (P2)) agree
    with the sign of the spectral abscissa of the implemented loop on a fine delay grid, and
    each crossing is a root of (P2) on the imaginary axis."""
    _, A, B, D, K = plant
    expect = {0.05: (0.0, 0.0910), 0.1: (0.0711, 0.1299), 0.2: (0.1628, 0.2358)}
    taus = np.linspace(0.0, 0.3, 61)
    for h, (lo, hi) in expect.items():
        ma = mismatch_analysis(A, B, K, h, tau_max=0.3)
        assert ma.stable_range[0] == pytest.approx(lo, abs=1e-4)
        assert ma.stable_range[1] == pytest.approx(hi, abs=1e-4)
        for tc, w, _ in ma.crossings[:4]:
            d = abs(predictor_characteristic(A, B, K, h, tc, 1j * w))
            d_near = abs(predictor_characteristic(A, B, K, h, tc, 1j * w * 1.01))
            assert d < 1e-9 * d_near
        ctrl = PredictorController(K, h, A, B)
        for edge in ma.stable_range:
            if 0.0 < edge < 0.3:
                inside = edge + (1e-3 if edge < h else -1e-3)
                outside = edge - (1e-3 if edge < h else -1e-3)
                assert discrete_spectral_abscissa(A, B, ctrl, inside) < 0
                assert discrete_spectral_abscissa(A, B, ctrl, outside) > 0
        if h == 0.1:  # the small-delay window (0, 0.0228) too
            assert ma.stable_intervals[0] == pytest.approx((0.0, 0.02275), abs=1e-4)
            sa = [discrete_spectral_abscissa(A, B, ctrl, t) for t in taus]
            inside = [any(a < t < b or (t == 0 and a == 0) for a, b in ma.stable_intervals)
                      for t in taus]
            assert [s < 0 for s in sa] == inside


def test_mismatch_growth_rate_by_simulation(plant):
    """Outside the interval the simulated loop grows at the predicted rate."""
    _, A, B, D, K = plant
    ctrl = PredictorController(K, 0.1, A, B)
    rate = discrete_spectral_abscissa(A, B, ctrl, 0.14)
    assert rate > 0.3
    r = simulate_predictor(A, B, D, ctrl, 0.14, duration=30.0, x0=X0)
    n = np.linalg.norm(r.x, axis=1)
    assert r.diverged  # stops at 1e6 x the initial size
    a, b = np.searchsorted(r.t, [4.0, 9.0])
    meas = math.log(np.max(n[b - 400 : b]) / np.max(n[a - 400 : a])) / (r.t[b] - r.t[a])
    assert meas == pytest.approx(rate, rel=0.05)


def test_off_mesh_delay_and_small_delay(plant):
    """tau off the mesh (onset step split) and tau < step (in-step fixed point): the
    simulation converges to a refined one. With a mismatch and x0 != 0 the u history has
    kinks off the mesh (at t = tau), which the quadrature and the interpolation cross: the
    measured order is 1.2 to 3 (4 with h = tau, test above). With h = 0 the predictor is
    state feedback."""
    _, A, B, D, K = plant
    ctrl = PredictorController(K, 0.05, A, B)
    for tau in (0.0437, 0.001, 0.0):
        ref = simulate_predictor(A, B, D, ctrl, tau, duration=3.0, x0=X0, dt=0.05 / 320)
        errs = []
        for f in (16, 8):
            r = simulate_predictor(A, B, D, ctrl, tau, duration=3.0, x0=X0, dt=0.05 / 320 * f)
            assert not r.diverged
            xr = ref.x[::f][: r.t.size]
            errs.append(np.max(np.abs(r.x - xr)) / np.max(np.abs(xr)))
        assert errs[0] < 2e-3 and errs[1] < 0.5 * errs[0]
    sf = PredictorController(K, 0.0, A, B)
    assert np.allclose(sf.prediction_gain, K)


def test_wave_force_and_metrics(plant):
    """The Morison wave force runs in the kernel; h = tau = 0.08 s (beyond the nominal
    limit) keeps the floors near the SFC level; the metrics are finite."""
    P, A, B, D, K = plant
    preset = get_preset("paper-calibrated")
    ctrl = PredictorController(K, 0.08, A, B)
    r = simulate_predictor(A, B, D, ctrl, 0.08, duration=120.0, force=preset.wave_force())
    assert not r.diverged
    m = measure_predictor(r, P.output_matrix(), P.stroke_vector(), (80.0, 120.0))
    assert np.all(np.isfinite(m.floors_pp)) and 0.05 < m.floors_pp[0] < 0.6
    assert 1e3 < m.control_range < 1e6
    assert np.any(r.f != 0.0)


def test_validation(plant):
    _, A, B, _, K = plant
    with pytest.raises(ValueError):
        PredictorController(K, -0.1, A, B)
    with pytest.raises(ValueError):
        PredictorController(K, 0.1, A, B, quadrature="simpson")
    with pytest.raises(ValueError):
        PredictorController(K[:3], 0.1, A, B)
    with pytest.raises(ValueError):
        mismatch_analysis(A, B, np.zeros(6) + 1e5, 0.1)
