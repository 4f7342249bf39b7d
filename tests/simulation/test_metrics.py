"""Tests of the response measures (peak-to-peak, RMS, control range, stroke)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from jacketctl.io.gains import NAMED_GAINS
from jacketctl.model.presets import PRESETS
from jacketctl.simulation.kernel import SimulationResult, simulate
from jacketctl.simulation.metrics import Metrics, measure


def _result(t, x, dx, gain, duration=None) -> SimulationResult:
    """A tau = 0 'run' from an exact signal: u = gain @ x."""
    m = t.size
    gain = np.asarray(gain, dtype=float)
    return SimulationResult(
        t=t, x=x, u=x @ gain, f=np.zeros((m, 1)), tau=0.0, dt=0.0,
        duration=float(t[-1]) if duration is None else duration, diverged=False,
        diverged_at=None, wall_s=0.0, dx_left=dx[:-1], dx_right=dx[1:], gain=gain,
    )


def _sine_result(amp, w, T, t):
    x = np.column_stack([amp * np.sin(w * t), amp * w * np.cos(w * t)])
    dx = np.column_stack([amp * w * np.cos(w * t), -amp * w * w * np.sin(w * t)])
    return _result(t, x, dx, gain=[3.0, 0.0])  # u = 3 amp sin(w t)


def test_known_sine_nonuniform_mesh():
    amp, w = 0.7, 2 * math.pi / 2.0  # 10 full periods in 20 s
    rng = np.random.default_rng(1)
    # A deliberately non-uniform (random) mesh.
    t = np.sort(np.concatenate(([0.0, 20.0], rng.uniform(0, 20, 3000))))
    res = _sine_result(amp, w, 20.0, t)
    m = measure(res, C=[[1.0, 0.0]], s=[2.0, 0.0])
    assert isinstance(m, Metrics) and m.window == (0.0, 20.0)
    # Hermite error on the widest gaps (~0.03 s) is ~1e-8.
    assert m.floors_pp[0] == pytest.approx(2 * amp, rel=1e-7)  # extremes refined
    assert m.floors_rms[0] == pytest.approx(amp / math.sqrt(2), rel=1e-7)
    assert m.stroke_range == pytest.approx(4 * amp, rel=1e-7)
    assert m.stroke_rms == pytest.approx(2 * amp / math.sqrt(2), rel=1e-7)
    # u = K x is measured on the same interpolant
    assert m.control_rms == pytest.approx(3 * amp / math.sqrt(2), rel=1e-7)
    assert m.control_range == pytest.approx(6 * amp, rel=1e-7)


def test_simulated_oscillator():
    # x'' = -w^2 x from x0 = [amp, 0]: x = amp cos(w t); C picks x.
    w, amp = 3.0, 0.25
    A2 = np.array([[0.0, 1.0], [-w * w, 0.0]])
    period = 2 * math.pi / w
    res = simulate(A2, [0, 0], np.zeros((2, 1)), [0, 0], 0.0, duration=10 * period,
                   x0=[amp, 0.0], dt=0.002)
    m = measure(res, [[1.0, 0.0]], [0.0, 1.0])
    assert m.floors_pp[0] == pytest.approx(2 * amp, rel=1e-9)
    assert m.floors_rms[0] == pytest.approx(amp / math.sqrt(2), rel=1e-9)
    assert m.stroke_range == pytest.approx(2 * amp * w, rel=1e-9)
    assert m.control_range == 0.0 and m.control_rms == 0.0


def test_window_and_partial_steps():
    amp, w = 1.0, 1.0
    t = np.linspace(0.0, 10.0, 1001)
    res = _sine_result(amp, w, 10.0, t)
    # Window inside a quarter period: sin is monotone there, extremes at the ends.
    a, b = 0.1234, 1.3456
    m = measure(res, [[1.0, 0.0]], [1.0, 0.0], window=(a, b))
    assert m.window == (a, b)
    assert m.floors_pp[0] == pytest.approx(math.sin(b) - math.sin(a), rel=1e-10)
    exact = (0.5 * (b - a) - 0.25 * (math.sin(2 * b) - math.sin(2 * a))) / (b - a)
    assert m.floors_rms[0] == pytest.approx(math.sqrt(exact), rel=1e-10)


@pytest.mark.parametrize("window", [(-1.0, 2.0), (2.0, 2.0), (3.0, 1.0), (0.0, 10.5),
                                    (0.0, math.nan), "ab", (1.0,)])
def test_window_validation(window):
    t = np.linspace(0.0, 10.0, 11)
    res = _sine_result(1.0, 1.0, 10.0, t)
    with pytest.raises(ValueError, match="window"):
        measure(res, [[1.0, 0.0]], [1.0, 0.0], window=window)


def test_shape_validation():
    res = _sine_result(1.0, 1.0, 10.0, np.linspace(0, 10, 11))
    with pytest.raises(ValueError, match="C"):
        measure(res, np.ones((1, 3)), [1.0, 0.0])
    with pytest.raises(ValueError, match="s"):
        measure(res, np.ones((1, 2)), [1.0, 0.0, 0.0])


def test_paper_run_and_diverged_run():
    P = PRESETS["paper"].platform
    A, B, D = P.matrices()
    C, s = P.output_matrix(), P.stroke_vector()
    K = np.array(NAMED_GAINS["paper-sfc"])
    ok = simulate(A, B, D, K, 0.02, duration=60.0, force="harmonic:0.5:1.8:1", dt=0.005)
    m = measure(ok, C, s, window=(30.0, 60.0))
    y = ok.x @ C.T
    late = ok.t >= 30.0
    assert m.floors_pp.shape == (C.shape[0],)
    # Refined extremes are at least the mesh extremes and barely beyond them.
    mesh_pp = np.ptp(y[late], axis=0)
    assert np.all(m.floors_pp >= mesh_pp) and np.all(m.floors_pp <= mesh_pp * (1 + 1e-4))
    mesh_u = np.ptp(ok.u[late])
    assert mesh_u <= m.control_range <= mesh_u * (1 + 1e-3)
    assert m.stroke_range == pytest.approx(np.ptp(ok.x[late] @ s), rel=1e-4)
    bad = simulate(A, B, D, K, 0.08, duration=200.0, x0=[0.1, 0, 0, 0, 0, 0])
    assert bad.diverged
    mb = measure(bad, C, s)
    assert mb.window == (0.0, bad.t[-1]) and np.all(np.isfinite(mb.floors_pp))
    with pytest.raises(ValueError, match="after the run stopped"):
        measure(bad, C, s, window=(bad.t[-1] + 1.0, 200.0))


def test_control_force_is_delayed_and_starts_at_zero():
    # x' = 0 from x0 = [1, 0] with K = [2, 0] and tau = 1: u(t) = 0 on [0, 1), 2 after.
    res = simulate(np.zeros((2, 2)), [0.0, 0.0], np.zeros((2, 1)), [2.0, 0.0], 1.0,
                   duration=3.0, x0=[1.0, 0.0], dt=0.1)
    m = measure(res, [[1.0, 0.0]], [1.0, 0.0])
    assert m.control_range == pytest.approx(2.0, rel=1e-14)
    assert m.control_rms == pytest.approx(math.sqrt(4.0 * 2.0 / 3.0), rel=1e-14)
    m_late = measure(res, [[1.0, 0.0]], [1.0, 0.0], window=(1.5, 3.0))
    assert m_late.control_range == pytest.approx(0.0, abs=1e-14)
    assert m_late.control_rms == pytest.approx(2.0, rel=1e-14)
    m_early = measure(res, [[1.0, 0.0]], [1.0, 0.0], window=(0.0, 0.5))
    assert m_early.control_range == 0.0 and m_early.control_rms == 0.0


def test_control_range_delayed_sine():
    # u(t) = K x(t - tau) for a pure sine: range 2 |K| amp once a full period has passed.
    w, amp, tau = 2.0, 0.5, 0.3
    A2 = np.array([[0.0, 1.0], [-w * w, 0.0]])
    res = simulate(A2, [0.0, 0.0], np.zeros((2, 1)), [4.0, 0.0], tau, duration=20.0,
                   x0=[amp, 0.0], dt=0.002)
    m = measure(res, [[1.0, 0.0]], [1.0, 0.0], window=(5.0, 20.0))
    assert m.control_range == pytest.approx(2 * 4.0 * amp, rel=1e-9)
    a, b = 5.0 - tau, 20.0 - tau  # u(t) = 4 amp cos(w (t - tau))
    mean_sq = 0.5 + (math.sin(2 * w * b) - math.sin(2 * w * a)) / (4 * w * (b - a))
    assert m.control_rms == pytest.approx(4.0 * amp * math.sqrt(mean_sq), rel=1e-9)


# ------------------------------------------------------------- floor accelerations
def _free_vibration(w, zeta, amp, t):
    """Closed form of z'' + 2 zeta w z' + w^2 z = 0, z(0) = amp, z'(0) = 0: (z, z', z'')."""
    wd = w * math.sqrt(1.0 - zeta * zeta)
    e = np.exp(-zeta * w * t)
    c, s = np.cos(wd * t), np.sin(wd * t)
    z = amp * e * (c + zeta * w / wd * s)
    v = -amp * e * (w * w / wd) * s
    acc = -2.0 * zeta * w * v - w * w * z
    return z, v, acc


@pytest.mark.parametrize("zeta", [0.0, 0.05])
def test_accel_free_vibration_closed_form(zeta):
    w, amp, weight = 3.0, 0.25, 2.5  # the output y = weight * z (a mode-shape value)
    A2 = np.array([[0.0, 1.0], [-w * w, -2.0 * zeta * w]])
    T = 10 * 2 * math.pi / w
    res = simulate(A2, [0, 0], np.zeros((2, 1)), [0, 0], 0.0, duration=T, x0=[amp, 0.0],
                   dt=0.002)
    win = (1.0, T)  # starts away from t = 0, where |a| is largest when damped
    m = measure(res, [[weight, 0.0]], [0.0, 1.0], window=win)
    tf = np.linspace(*win, 400_001)
    _, _, acc = _free_vibration(w, zeta, amp, tf)
    peak = weight * np.max(np.abs(acc))
    rms = weight * math.sqrt(np.trapezoid(acc * acc, tf) / (win[1] - win[0]))
    assert m.floors_accel_peak.shape == (1,)
    assert m.floors_accel_peak[0] == pytest.approx(peak, rel=1e-7)
    assert m.floors_accel_rms[0] == pytest.approx(rms, rel=1e-7)
    assert m.floors_accel_peak_g[0] == pytest.approx(peak / 9.80665, rel=1e-7)
    assert m.floors_accel_rms_g[0] == pytest.approx(rms / 9.80665, rel=1e-7)
    if zeta == 0.0:  # undamped: |a| peaks at w^2 amp, RMS w^2 amp / sqrt 2 over whole periods
        full = measure(res, [[weight, 0.0]], [0.0, 1.0])
        assert full.floors_accel_peak[0] == pytest.approx(weight * w * w * amp, rel=1e-9)
        assert full.floors_accel_rms[0] == pytest.approx(weight * w * w * amp / math.sqrt(2),
                                                         rel=1e-8)


def test_accel_exact_sine_between_coarse_mesh_points():
    # Exact states and derivatives of amp sin(w t) on a coarse mesh whose points miss the
    # extremes of a: the peak comes from the Hermite derivative's vertex, not the mesh.
    amp, w = 0.7, 2 * math.pi / 2.0
    t = np.linspace(0.0, 20.0, 301)  # h = 1/15 s: no mesh point at an extreme of sin
    res = _sine_result(amp, w, 20.0, t)
    m = measure(res, C=[[1.0, 0.0]], s=[2.0, 0.0])
    mesh_peak = np.max(np.abs(res.dx_left[:, 1]))
    assert mesh_peak < w * w * amp * (1 - 1e-3)  # the mesh alone misses the peak
    assert m.floors_accel_peak[0] == pytest.approx(w * w * amp, rel=1e-4)
    assert m.floors_accel_rms[0] == pytest.approx(w * w * amp / math.sqrt(2), rel=1e-5)


def test_accel_harmonic_steady_state_paper():
    # Steady state under a harmonic force at w_f: every floor moves as y = Y sin(w_f t + p),
    # so its acceleration is -w_f^2 y: peak |a| = w_f^2 (pp / 2), RMS a = w_f^2 RMS y.
    P = PRESETS["paper"].platform
    A, B, D = P.matrices()
    C, s = P.output_matrix(), P.stroke_vector()
    K = np.array(NAMED_GAINS["paper-sfc"])
    wf = 1.3
    res = simulate(A, B, D, K, 0.02, duration=240.0, force=f"harmonic:0.5:{wf}:1", dt=0.005)
    win = (240.0 - 10 * 2 * math.pi / wf, 240.0)  # the last 10 periods
    m = measure(res, C, s, window=win)
    assert m.floors_accel_peak.shape == (C.shape[0],)
    np.testing.assert_allclose(m.floors_accel_peak, wf * wf * m.floors_pp / 2, rtol=2e-5)
    np.testing.assert_allclose(m.floors_accel_rms, wf * wf * m.floors_rms, rtol=2e-5)


def test_accel_matches_finite_differences_of_velocity():
    # Central differences of the floor velocity of a fine run (states only, no x') against
    # the acceleration measured on a default-step run, on a wave-forced paper run.
    P = PRESETS["paper"].platform
    A, B, D = P.matrices()
    C, s = P.output_matrix(), P.stroke_vector()
    Cv = np.zeros_like(C)
    Cv[:, 1 : 2 * P.n_modes : 2] = C[:, 0 : 2 * P.n_modes : 2]
    K = np.array(NAMED_GAINS["paper-sfc"])
    x0 = [0.05, 0.0, 0.01, 0.0, 0.0, 0.0]
    coarse = simulate(A, B, D, K, 0.05, duration=10.0, x0=x0, force="wave")
    # dt = 1e-4: the central differences' own error is ~5e-6 here (the drag's harmonics)
    fine = simulate(A, B, D, K, 0.05, duration=10.0, x0=x0, force="wave", dt=0.0001)
    win = (2.0, 10.0)
    m = measure(coarse, C, s, window=win)
    sel = (fine.t >= win[0]) & (fine.t <= win[1])
    v = fine.x @ Cv.T
    fd = np.zeros_like(v)
    fd[1:-1] = (v[2:] - v[:-2]) / (fine.t[2:] - fine.t[:-2])[:, None]
    sel[[0, -1]] = False
    np.testing.assert_allclose(m.floors_accel_peak, np.max(np.abs(fd[sel]), axis=0), rtol=2e-5)
    tt = fine.t[sel]
    rms_fd = np.sqrt(np.trapezoid(fd[sel] ** 2, tt, axis=0) / (tt[-1] - tt[0]))
    np.testing.assert_allclose(m.floors_accel_rms, rms_fd, rtol=2e-5)


def test_accel_one_sided_values_at_tau():
    # u(t - tau) jumps from 0 to K x0 at t = tau: a(tau+) - a(tau-) = Cv B K x0 (from the
    # model matrices); tiny windows on either side of tau see one side each.
    P = PRESETS["paper"].platform
    A, B, D = P.matrices()
    C, s = P.output_matrix(), P.stroke_vector()
    Cv = np.zeros_like(C)
    Cv[:, 1 : 2 * P.n_modes : 2] = C[:, 0 : 2 * P.n_modes : 2]
    K = 40.0 * np.array(NAMED_GAINS["paper-sfc"])  # a large jump
    tau = 0.1
    x0 = np.array([0.05, 0.0, 0.02, 0.0, 0.0, 0.0])
    res = simulate(A, B, D, K, tau, duration=1.0, x0=x0)
    x_tau = res.dense(tau)
    a_minus = Cv @ (A @ x_tau)  # no force, u = 0 before tau
    a_plus = a_minus + Cv @ B * (K @ x0)
    assert np.min(np.abs(a_plus - a_minus)) > 0.5 * np.max(np.abs(a_minus))  # a real jump
    eps = 1e-10  # |a(tau-)| is small (the modes cancel) while the jerk is not
    before = measure(res, C, s, window=(tau - eps, tau))
    after = measure(res, C, s, window=(tau, tau + eps))
    np.testing.assert_allclose(before.floors_accel_peak, np.abs(a_minus), rtol=1e-7)
    np.testing.assert_allclose(after.floors_accel_peak, np.abs(a_plus), rtol=1e-7)
    both = measure(res, C, s, window=(tau - eps, tau + eps))
    np.testing.assert_allclose(both.floors_accel_peak,
                               np.maximum(np.abs(a_minus), np.abs(a_plus)), rtol=1e-7)


def test_accel_velocity_matrix_and_dataframe():
    from jacketctl.simulation.metrics import floor_velocity_matrix

    P = PRESETS["paper"].platform
    C = P.output_matrix()
    Cv = floor_velocity_matrix(C)
    np.testing.assert_array_equal(Cv[:, 1::2], C[:, 0::2])
    assert not np.any(Cv[:, 0::2])
    assert floor_velocity_matrix(np.eye(6)) is None  # reads velocities: no accelerations
    res = _sine_result(1.0, 1.0, 10.0, np.linspace(0.0, 10.0, 101))
    assert measure(res, np.eye(2), [1.0, 0.0]).floors_accel_peak is None
    m = measure(res, [[1.0, 0.0]], [1.0, 0.0])
    pd = pytest.importorskip("pandas")
    df = m.to_dataframe()
    assert isinstance(df, pd.DataFrame)
    assert list(df.columns) == ["floor", "peak_to_peak_m", "rms_m", "accel_peak_m_s2",
                                "accel_peak_g", "accel_rms_m_s2", "accel_rms_g"]
    assert df["accel_peak_g"][0] == pytest.approx(m.floors_accel_peak[0] / 9.80665)
    with pytest.raises(ValueError, match="Cv"):
        measure(res, [[1.0, 0.0]], [1.0, 0.0], Cv=[[0.0, 1.0, 0.0]])


def test_stroke_matrix_of_one_tmd_is_the_stroke_vector():
    # Platform.stroke_matrix() serves every m: its (1, n) for one TMD measures as the vector
    P = PRESETS["paper"].platform
    A, B, D = P.matrices()
    r = simulate(A, B, D, NAMED_GAINS["paper-sfc"], 0.02, duration=5.0,
                 x0=[0.01, 0, -0.004, 0, 0, 0])
    C = P.output_matrix()
    a = measure(r, C, P.stroke_vector(), sv=P.stroke_velocity_vector())
    b = measure(r, C, P.stroke_matrix(), sv=P.stroke_velocity_matrix())
    for f in dataclasses.fields(a):
        va, vb = getattr(a, f.name), getattr(b, f.name)
        assert (va is None and vb is None) or np.array_equal(va, vb), f.name
    with pytest.raises(ValueError, match=r"\(6,\) or \(1, 6\)"):
        measure(r, C, np.zeros((2, 6)))
