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


# ------------------------------------------------------------ the one compiled kernel
def _reference_loop(A, B, D, ctrl, tau_of, t_on, step, m, x0, force):
    """Pure-numpy re-implementation of the implemented predictor loop (module docstring of
    jacketctl.simulation.kernel, "Predictor law"), written from its description: RK4 on
    t_k = k step, delayed input by cubic Lagrange interpolation of the u history at
    t - tau(t), u_k from (P) with the implicit W[L, 0] term solved for, the onset step
    split at t_on, the in-step fixed point when a step reads its own u_{k+1}.
    Returns (x (m, n), u history (m,))."""
    _, W = ctrl.weights(step)
    N = W.shape[0] - 1
    Kp = ctrl.prediction_gain
    n = A.shape[0]
    x = np.zeros((m, n))
    uc = np.zeros(m)

    def out(k, xk):  # (P)
        L = min(k, N)
        hist = uc[k - L:k][::-1]  # u_{k-1}, ..., u_{k-L}
        return (Kp @ xk + W[L, 1:L + 1] @ hist) / (1.0 - W[L, 0])

    def delayed(ts, k, on):
        if not on:
            return 0.0
        r = max((ts - tau_of(ts)) / step, 0.0)
        kmax = k if r <= k + 1e-12 else k + 1
        if kmax <= 0:
            return uc[0]
        p = min(max(math.floor(r), 0), kmax - 1)
        lo = max(min(p - 1, kmax - 3), 0)
        nodes = range(lo, min(lo + 3, kmax) + 1)
        return sum(math.prod((r - q) / (i - q) for q in nodes if q != i) * uc[i]
                   for i in nodes)

    def rk4(xa, ta, hs, k, on):
        ks = []
        for c in (0.0, 0.5, 0.5, 1.0):
            xs = xa + c * hs * (ks[-1] if ks else 0.0)
            ts = ta + c * hs
            ks.append(A @ xs + B * delayed(ts, k, on) + D @ force(xs, ts))
        return xa + hs / 6.0 * (ks[0] + 2 * ks[1] + 2 * ks[2] + ks[3])

    r_on = t_on / step
    if t_on == 0.0:
        k_on, k_split = 0, -1
    elif abs(r_on - round(r_on)) <= 1e-9 * max(1.0, r_on):
        k_on, k_split = round(r_on), -1
    else:
        k_split = math.floor(r_on)
        k_on = k_split + 1
    x[0] = x0
    uc[0] = out(0, x0)
    for k in range(m - 1):
        t0, t1 = k * step, (k + 1) * step
        on, split = k >= k_on, k == k_split
        fp = (on or split) and (t1 - tau_of(t1)) / step > k + 1e-12
        if fp:
            uc[k + 1] = 4 * uc[k] - 6 * uc[k - 1] + 4 * uc[k - 2] - uc[k - 3] if k >= 3 else uc[k]
        for _ in range(60):
            if split:
                xe = rk4(rk4(x[k], t0, t_on - t0, k, False), t_on, t1 - t_on, k, True)
            else:
                xe = rk4(x[k], t0, step, k, on)
            if not fp:
                break
            new = out(k + 1, xe)
            err = abs(new - uc[k + 1])
            uc[k + 1] = new
            if err <= 1e-13 * (abs(new) + np.sum(np.abs(Kp * xe))):
                break
        x[k + 1] = xe
        uc[k + 1] = out(k + 1, xe)
    return x, uc


@pytest.mark.parametrize("h, tau", [
    (0.05, 0.05),  # matched, onset on the mesh
    (0.05, 0.0437),  # onset inside a step: split
    (0.05, 0.001),  # tau < step: in-step fixed point
    (0.05, 0.0),  # no delay: the fixed point at every step
    (0.05, "sin:0.045:0.01:3"),  # time-varying true delay
])
def test_kernel_matches_numpy_reference(plant, h, tau):
    """The predictor law of the one compiled kernel equals an independent pure-numpy
    implementation of the same discretisation to rounding (forced, x0 != 0, 1 s)."""
    from scipy.optimize import brentq

    from jacketctl.model.forces import parse_force
    from jacketctl.simulation.delay_profiles import parse_tau_profile

    _, A, B, D, K = plant
    force = parse_force("harmonic:0.5:1.8:1", 2)
    ctrl = PredictorController(K, h, A, B)
    if isinstance(tau, str):
        prof = parse_tau_profile(tau)
        tau0, amp, w = prof.params

        def tau_of(t):
            return tau0 + amp * math.sin(w * t)

        t_on = brentq(lambda t: t - tau_of(t), 0.0, 1.0, xtol=1e-15)  # t* = tau(t*)
        tau = prof
    else:
        def tau_of(t):
            return tau

        t_on = tau
    r = simulate_predictor(A, B, D, ctrl, tau, duration=1.0, x0=X0, force=force, dt=0.01)
    x, uc = _reference_loop(A, B, D, ctrl, tau_of, t_on, r.dt, r.t.size, X0,
                            lambda x, t: force(x, t))
    assert r.t.size == 101 and not r.diverged
    scale = np.max(np.abs(x), axis=0)
    assert np.max(np.abs(r.x - x) / scale) < 1e-11
    assert np.max(np.abs(r.uc - uc)) < 1e-11 * np.max(np.abs(uc))


def test_steady_state_is_the_discrete_loop_matrix(plant):
    """Past the start-up, the simulated loop (no force) is Z_{k+1} = M Z_k with M the exact
    one-step map of :func:`discrete_loop_matrix`, derived independently (state-space form
    of RK4 + Lagrange + quadrature): 300 steps propagated by M match the simulation."""
    from jacketctl.controllers.predictor import discrete_loop_matrix

    _, A, B, D, K = plant
    for h, tau in ((0.1, 0.1), (0.1, 0.0937), (0.05, 0.001)):
        ctrl = PredictorController(K, h, A, B)
        M, step = discrete_loop_matrix(A, B, ctrl, tau)
        r = simulate_predictor(A, B, D, ctrl, tau, duration=1.5, x0=X0)
        assert r.dt == step
        n = A.shape[0]
        nm = M.shape[0] - n
        k0 = nm + math.ceil(tau / step) + 4  # past the start-up window
        Z = np.concatenate([r.x[k0], r.uc[k0 - nm + 1:k0 + 1][::-1]])
        xs, us = [], []
        for _ in range(300):
            Z = M @ Z
            xs.append(Z[:n])
            us.append(Z[n])
        xs, us = np.array(xs), np.array(us)
        sim_x, sim_u = r.x[k0 + 1:k0 + 301], r.uc[k0 + 1:k0 + 301]
        assert np.max(np.abs(sim_x - xs)) < 1e-10 * np.max(np.abs(sim_x))
        assert np.max(np.abs(sim_u - us)) < 1e-10 * np.max(np.abs(sim_u))


def test_actuator_limits_act_on_the_predictor(plant):
    """The kernel's actuator limits serve the predictor law too: a force limit clips the
    delayed command (u_k = clip(uc_{k - tau/step}) on the mesh, tau a mesh multiple), a rate
    limit bounds du/dt; a limit never reached leaves the run unchanged."""
    from jacketctl.controllers import ActuatorLimits

    _, A, B, D, K = plant
    ctrl = PredictorController(K, 0.08, A, B)
    kw = dict(duration=4.0, x0=X0, force="harmonic:0.5:1.8:1")
    free = simulate_predictor(A, B, D, ctrl, 0.08, **kw)
    umax = 0.3 * np.max(np.abs(free.u))
    sat = simulate_predictor(A, B, D, ctrl, 0.08, limits=ActuatorLimits(force_max=umax), **kw)
    lag = round(0.08 / sat.dt)
    assert lag * sat.dt == pytest.approx(0.08, rel=1e-12)
    assert np.max(np.abs(sat.u)) <= umax * (1 + 1e-12)
    np.testing.assert_allclose(sat.u[lag:], np.clip(sat.uc[:-lag], -umax, umax), rtol=0,
                               atol=1e-9 * umax)
    assert np.max(np.abs(sat.x - free.x)) > 1e-3 * np.max(np.abs(free.x))
    P = get_preset("paper-calibrated").platform
    m = measure_predictor(sat, P.output_matrix(), P.stroke_vector())
    assert 0.0 < m.saturated_fraction < 0.5  # the start-up transient hits the limit
    big = simulate_predictor(A, B, D, ctrl, 0.08, limits=ActuatorLimits(force_max=1e12), **kw)
    np.testing.assert_allclose(big.x, free.x, rtol=0, atol=1e-14 * np.max(np.abs(free.x)))
    rmax = 0.3 * np.max(np.abs(np.diff(free.u) / free.dt))
    rl = simulate_predictor(A, B, D, ctrl, 0.08, limits=ActuatorLimits(rate_max=rmax), **kw)
    assert rl.x.shape == (rl.t.size, 6) and rl.dt <= 1.0 / 400.0
    assert np.max(np.abs(np.diff(rl.u) / rl.dt)) <= rmax * (1 + 1e-9)
    assert np.max(np.abs(rl.x - free.x)) > 1e-3 * np.max(np.abs(free.x))


def test_matched_predictor_floor_accelerations(plant):
    """h = tau, no force: after tau the floors accelerate as Cv (A + B K) x_ref(t), x_ref the
    delay-free loop from the predicted state (closed form by expm, sampled finely)."""
    from jacketctl.controllers.predictor import measure_predictor

    P, A, B, D, K = plant
    h = 0.05
    C = P.output_matrix()
    Cv = np.zeros_like(C)
    Cv[:, 1 : 2 * P.n_modes : 2] = C[:, 0 : 2 * P.n_modes : 2]
    r = simulate_predictor(A, B, D, PredictorController(K, h, A, B), h, duration=6.0, x0=X0,
                           dt=0.0025)
    m = measure_predictor(r, C, P.stroke_vector(), (h, 6.0))
    Acl = A + np.outer(B, K)
    tf = np.linspace(h, 6.0, 20001)
    xp = sla.expm(A * h) @ X0
    E = sla.expm(Acl * (tf[1] - tf[0]))
    xs = [xp]
    for _ in tf[1:]:
        xs.append(E @ xs[-1])
    acc = np.array(xs) @ Acl.T @ Cv.T
    np.testing.assert_allclose(m.floors_accel_peak, np.max(np.abs(acc), axis=0), rtol=1e-6)
    rms = np.sqrt(np.trapezoid(acc ** 2, tf, axis=0) / (6.0 - h))
    np.testing.assert_allclose(m.floors_accel_rms, rms, rtol=1e-4)
