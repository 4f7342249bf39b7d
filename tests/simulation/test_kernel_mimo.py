"""The compiled kernel with m > 1 input channels: u_c(t) = K[c] x(t - tau_c), eq. (3).

Synthetic plants: the paper platform with a second input column added by hand. The oracles
are independent of the kernel's m-channel code: the m = 1 run (a channel that does nothing,
a gain split over two equal columns), the observed order of the method, and the growth rate
against the rightmost characteristic root of a multi-delay Chebyshev collocation written
here (Breda, Maset & Vermiglio).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from jacketctl.controllers.base import ActuatorLimits
from jacketctl.io.gains import NAMED_GAINS
from jacketctl.model.forces import Harmonic
from jacketctl.model.presets import PRESETS
from jacketctl.simulation.delay_profiles import parse_tau_profile
from jacketctl.simulation.kernel import (
    auto_step,
    check_common,
    delay_breakpoints,
    run_kernel,
    simulate,
    simulate_batch,
)
from jacketctl.simulation.metrics import measure, measure_reference, window_statistics

P = PRESETS["paper"].platform
A, B, D = P.matrices()
K = np.array(NAMED_GAINS["paper-sfc"])
X0 = np.array([0.1, 0.0, 0.02, 0.0, 0.05, 0.0])
WAVE = Harmonic(0.5, 1.8, 1)
# a second actuator by hand: another force pattern and its own gain row
B2 = np.array([0.0, 0.002, 0.0, 0.003, 0.0, -0.001])
K2 = np.array([3000.0, -500.0, -20000.0, 800.0, 4000.0, 5000.0])  # K2 x0 != 0
BB = np.column_stack([B, B2])
KK = np.vstack([K, K2])


def rel_err(res, ref) -> float:
    """Worst state's max |x - x_ref| / max |x_ref|, on the reference mesh."""
    e = np.max(np.abs(res.dense(ref.t) - ref.x), axis=0)
    scale = np.max(np.abs(ref.x), axis=0)
    return float(np.max(e / np.where(scale > 0, scale, 1.0)))


# ------------------------------------------------------------------ collocation oracle
def _cheb(N: int):
    """Chebyshev points x_j = cos(j pi / N) and the differentiation matrix (Trefethen)."""
    x = np.cos(np.pi * np.arange(N + 1) / N)
    c = np.r_[2.0, np.ones(N - 1), 2.0] * (-1.0) ** np.arange(N + 1)
    X = np.tile(x, (N + 1, 1)).T
    dX = X - X.T
    Dm = np.outer(c, 1.0 / c) / (dX + np.eye(N + 1))
    return Dm - np.diag(Dm.sum(axis=1)), x


def collocation_roots(A, Bs, Ks, taus, N=40):
    """Approximate characteristic roots of x' = A x + sum_i B_i K_i x(t - tau_i), the
    eigenvalues of the collocation of the solution operator's generator on [-max tau, 0]."""
    n = A.shape[0]
    T = max(taus)
    Dm, x = _cheb(N)
    th = (x - 1.0) * T / 2.0  # theta_0 = 0 > theta_1 > ... > theta_N = -T
    M = np.kron(Dm * (2.0 / T), np.eye(n))
    M[:n, :] = 0.0
    M[:n, :n] = A
    w = np.array([1.0 / np.prod([th[j] - th[i] for i in range(N + 1) if i != j])
                  for j in range(N + 1)])  # barycentric weights
    for b, k, t in zip(Bs, Ks, taus, strict=True):
        d = -t - th
        if np.any(d == 0.0):
            lag = (d == 0.0).astype(float)
        else:
            lag = w / d
            lag /= lag.sum()
        M[:n, :] += np.kron(lag[None, :], np.outer(b, k))
    ev = np.linalg.eigvals(M)
    return ev[np.argsort(-ev.real)]


# ------------------------------------------------------------------ m = 1 oracles
@pytest.mark.parametrize("tau", [0.0, 0.0123, 0.0013])
def test_idle_second_channel_is_the_single_input_run(tau):
    one = simulate(A, B, D, K, tau, duration=6.0, x0=X0, force=WAVE, dt=0.01)
    two = simulate(A, np.column_stack([B, np.zeros(6)]), D, KK, [tau, tau], duration=6.0,
                   x0=X0, force=WAVE, dt=0.01)
    assert two.u.shape == (one.t.size, 2) and two.gain.shape == (2, 6)
    np.testing.assert_array_equal(two.t, one.t)
    if 0.0 < tau < 0.01:  # tau = 0.0013 < dt: the in-step fixed point also iterates on the idle
        # channel (one joint test, to 1e-13 relative): equal to that tolerance
        assert np.max(np.abs(two.x - one.x)) <= 1e-12 * np.max(np.abs(one.x))
        np.testing.assert_allclose(two.u[:, 0], one.u, rtol=0,
                                   atol=1e-12 * np.abs(one.u).max())
    else:  # the same arithmetic in the same order: bit for bit
        np.testing.assert_array_equal(two.x, one.x)
        np.testing.assert_array_equal(two.u[:, 0], one.u)
        np.testing.assert_array_equal(two.dx_left, one.dx_left)
    # the idle channel's command is still its delayed K2 x
    i = np.searchsorted(two.t, 3.0)
    ref = K2 @ two.dense(two.t[i] - tau)
    assert two.u[i, 1] == pytest.approx(ref, rel=1e-9, abs=1e-9 * np.abs(two.u[:, 1]).max())


def test_idle_second_channel_with_its_own_delay_changes_only_the_mesh():
    # The idle channel's breakpoints enter the mesh; the state differs by the discretisation.
    kw = dict(duration=6.0, x0=X0, force=WAVE, dt=0.005)
    one = simulate(A, B, D, K, 0.0237, **kw)
    two = simulate(A, np.column_stack([B, np.zeros(6)]), D, KK, [0.0237, 0.0151], **kw)
    assert two.t.size > one.t.size
    assert rel_err(two, one) < 1e-7
    assert two.tau == 0.0237 and list(two.taus) == [0.0237, 0.0151]


@pytest.mark.parametrize("tau", [0.0, 0.02, 0.0013])
def test_gain_split_over_two_equal_columns_is_the_single_input_run(tau):
    one = simulate(A, B, D, K, tau, duration=6.0, x0=X0, force=WAVE, dt=0.01)
    two = simulate(A, np.column_stack([B, B]), D, np.vstack([K / 2, K / 2]), tau,
                   duration=6.0, x0=X0, force=WAVE, dt=0.01)
    np.testing.assert_array_equal(two.t, one.t)
    scale = np.abs(one.x).max(axis=0)
    assert np.all(np.abs(two.x - one.x).max(axis=0) <= 1e-13 * scale)
    np.testing.assert_allclose(two.u.sum(axis=1), one.u, rtol=0,
                               atol=1e-13 * np.abs(one.u).max())


@settings(max_examples=8, deadline=None)
@given(f=st.floats(0.1, 0.9), tau=st.floats(1e-3, 0.05))
def test_unequal_split_over_equal_columns(f, tau):
    # B = [b, b], K = [f k; (1 - f) k] is the m = 1 loop for any split f: to rounding.
    kw = dict(duration=3.0, x0=X0, force=WAVE, dt=0.01)
    one = simulate(A, B, D, K, tau, **kw)
    two = simulate(A, np.column_stack([B, B]), D, np.vstack([f * K, (1 - f) * K]),
                   [tau, tau], **kw)
    assert np.max(np.abs(two.x - one.x)) <= 1e-11 * np.max(np.abs(one.x))


# ------------------------------------------------------------------ breakpoints, order
def test_breakpoints_of_two_delays_are_on_the_mesh():
    t1, t2 = 0.0237, 0.0151
    bps = delay_breakpoints([t1, t2])
    assert bps.size == 14  # C(2 + 4, 4) - 1 sums k1 t1 + k2 t2, 1 <= k1 + k2 <= 4
    want = sorted({k1 * t1 + k2 * t2 for k1 in range(5) for k2 in range(5)
                   if 1 <= k1 + k2 <= 4})
    np.testing.assert_allclose(bps, want, rtol=1e-15)
    np.testing.assert_array_equal(delay_breakpoints([t1, t1]), [k * t1 for k in range(1, 5)])
    np.testing.assert_array_equal(delay_breakpoints([0.0, t1]), [k * t1 for k in range(1, 5)])
    r = simulate(A, BB, D, KK, [t1, t2], duration=1.0, x0=X0, dt=0.01)
    assert np.all(np.isin(bps, r.t))
    steps = np.diff(r.t)
    assert steps.min() > 0 and steps.max() < 1.2 * 0.01
    # each channel switches on at its own delay with K[c] x0
    for c, t in enumerate((t1, t2)):
        i = int(np.searchsorted(r.t, t))
        assert r.t[i] == t
        assert np.all(r.u[:i, c] == 0.0)
        assert abs(KK[c] @ X0) > 50.0  # a jump at the onset
        assert r.u[i, c] == pytest.approx(KK[c] @ X0, rel=1e-14)


def test_observed_order_is_four_with_distinct_delays():
    taus = [0.0237, 0.0151]
    kw = dict(duration=20.0, x0=X0, force=WAVE)
    ref = simulate(A, BB, D, KK, taus, dt=0.0005, **kw)
    errs = [rel_err(simulate(A, BB, D, KK, taus, dt=dt, **kw), ref)
            for dt in (0.02, 0.01, 0.005)]
    orders = [math.log2(errs[0] / errs[1]), math.log2(errs[1] / errs[2])]
    assert all(3.6 < p < 4.4 for p in orders), (errs, orders)


def test_observed_order_is_four_with_delays_shorter_than_the_step():
    # tau_2 < dt: the second channel's delayed arguments fall inside the current step.
    taus = [0.0237, 0.0031]
    kw = dict(duration=10.0, x0=X0, force=WAVE)
    ref = simulate(A, BB, D, KK, taus, dt=0.0005, **kw)
    errs = [rel_err(simulate(A, BB, D, KK, taus, dt=dt, **kw), ref)
            for dt in (0.02, 0.01, 0.005)]
    orders = [math.log2(errs[0] / errs[1]), math.log2(errs[1] / errs[2])]
    assert all(3.5 < p < 4.5 for p in orders), (errs, orders)


# ------------------------------------------------------------------ growth vs roots
def _envelope_rate(r, per: float, t_from: float) -> float:
    """Slope (1/s) of log of the peak ||x|| per oscillation period ``per`` (s), fitted from
    ``t_from`` to the end of the run."""
    amp = np.linalg.norm(r.x, axis=1)
    tp, lp = [], []
    for e in np.arange(t_from, r.t[-1] - per, per):
        sel = (r.t >= e) & (r.t < e + per)
        i = np.argmax(amp[sel])
        tp.append(r.t[sel][i])
        lp.append(math.log(amp[sel][i]))
    return float(np.polyfit(tp, lp, 1)[0])


@pytest.mark.parametrize("taus", [(0.05, 0.03), (0.06, 0.01)])
def test_growth_rate_is_the_rightmost_root(taus):
    roots = collocation_roots(A, [B, B2], [K, K2], taus)
    lead = roots[0]
    assert lead.real > 1.0 and abs(lead.imag) > 10.0  # an oscillatory unstable loop
    # the next root (not the conjugate) is far to the left: the lead pair dominates
    assert roots[2].real < lead.real - 2.0
    r = simulate(A, BB, D, KK, list(taus), duration=4.0,
                 x0=np.array([0.01, 0, 0, 0, 0, 0]), dt=0.001)
    assert not r.diverged
    rate = _envelope_rate(r, 2 * math.pi / abs(lead.imag), 2.0)
    assert rate == pytest.approx(lead.real, rel=0.02), (rate, lead)


@pytest.mark.parametrize("taus", [(0.0237, 0.0151), (0.0151, 0.0237)])
def test_decay_rate_with_distinct_delays_is_the_rightmost_root(taus):
    roots = collocation_roots(A, [B, B2], [K, K2], taus)
    lead = roots[0]
    assert -1.0 < lead.real < 0 and roots[2].real < lead.real - 0.5
    # the delays are told apart: swapped, the rightmost root moves by 5 %
    swapped = collocation_roots(A, [B, B2], [K, K2], taus[::-1])[0]
    assert abs(swapped.real - lead.real) > 0.04 * abs(lead.real)
    r = simulate(A, BB, D, KK, list(taus), duration=30.0, x0=X0, dt=0.005)
    rate = _envelope_rate(r, 2 * math.pi / abs(lead.imag), 12.0)
    assert rate == pytest.approx(lead.real, rel=0.01), (rate, roots[:3])


# ------------------------------------------------------------------ API
def test_zero_delay_channel_is_folded_and_its_force_reported():
    r = simulate(A, BB, D, KK, [0.02, 0.0], duration=3.0, x0=X0, force=WAVE, dt=0.01)
    one = simulate(A + np.outer(B2, K2), B, D, K, 0.02, duration=3.0, x0=X0, force=WAVE,
                   dt=0.01)
    np.testing.assert_array_equal(r.x, one.x)
    np.testing.assert_array_equal(r.u[:, 0], one.u)
    np.testing.assert_allclose(r.u[:, 1], r.x @ K2, rtol=0, atol=1e-12 * np.abs(r.u).max())


def test_batch_of_two_channel_cases_equals_serial():
    cases = [(KK, [0.02, 0.01]), (KK, 0.015), (KK, [0.0, 0.03])]
    kw = dict(duration=2.0, x0=X0, force=WAVE)
    batch = simulate_batch(A, BB, D, cases, n_jobs=2, **kw)
    for (k, t), b in zip(cases, batch, strict=True):
        s = simulate(A, BB, D, k, t, **kw)
        np.testing.assert_array_equal(b.x, s.x)
        np.testing.assert_array_equal(b.u, s.u)


@pytest.mark.parametrize(
    "k, tau, match",
    [
        (K, 0.02, "K"),  # one row for two channels
        (KK.T, 0.02, "K"),
        (KK, [0.02], "tau"),
        (KK, [0.02, 0.01, 0.0], "tau"),
        (KK, [0.02, -0.01], "tau"),
        (KK, [0.02, np.nan], "tau"),
    ],
)
def test_validation(k, tau, match):
    with pytest.raises(ValueError, match=match):
        simulate(A, BB, D, k, tau, duration=1.0)


def test_single_channel_accepts_a_one_element_delay_vector():
    a = simulate(A, B, D, K, [0.02], duration=1.0, x0=X0)
    b = simulate(A, B, D, K, 0.02, duration=1.0, x0=X0)
    np.testing.assert_array_equal(a.x, b.x)
    assert a.u.shape == b.u.shape == (b.t.size,) and a.taus is None


# ------------------------------------------------------------------ metrics per actuator
def _stroke_matrix():
    """(2, n) strokes: TMD stroke zT - xd for actuator 1, a made-up relative displacement
    (mode 1 against mode 2) for actuator 2."""
    s2 = np.zeros(6)
    s2[0], s2[2] = 1.0, -0.5
    return np.vstack([P.stroke_vector(), s2])


def _velocity_matrix():
    sv2 = np.zeros(6)
    sv2[1], sv2[3] = 1.0, -0.5
    return np.vstack([P.stroke_velocity_vector(), sv2])


@pytest.mark.parametrize("window", [None, (0.01, 5.0), (0.02, 0.04), (3.0, 6.0), (0.0, 0.012)])
def test_compiled_metrics_match_the_reference_for_two_actuators(window):
    r = simulate(A, BB, D, KK, [0.0237, 0.0151], duration=6.0, x0=X0, force=WAVE, dt=0.01)
    C = P.output_matrix()
    S, SV = _stroke_matrix(), _velocity_matrix()
    m = measure(r, C, S, window=window, sv=SV)
    ref = measure_reference(r, C, S, window=window, sv=SV)
    for f in ("floors_pp", "floors_rms", "control_range", "control_rms", "stroke_range",
              "stroke_rms", "power_peak", "floors_accel_peak", "floors_accel_rms",
              "control_range_by_actuator", "control_rms_by_actuator",
              "stroke_range_by_actuator", "stroke_rms_by_actuator", "power_peak_by_actuator"):
        got, want = np.asarray(getattr(m, f)), np.asarray(getattr(ref, f))
        assert got.shape == want.shape, f
        np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12 * np.abs(want).max(),
                                   err_msg=f)
    assert m.control_range_by_actuator.shape == (2,)
    assert m.control_range == m.control_range_by_actuator.max()
    # the window pass for channel 2 differs from channel 1's: it is really per actuator
    assert abs(m.stroke_range_by_actuator[0] - m.stroke_range_by_actuator[1]) > 0


def test_metrics_per_actuator_against_dense_sampling():
    # An oracle independent of the window pass: the force u_c(t) = K[c] x(t - tau_c) and the
    # strokes sampled finely on the run's interpolant (error ~ (sample step)^2).
    taus = [0.0237, 0.0151]
    r = simulate(A, BB, D, KK, taus, duration=6.0, x0=X0, force=WAVE, dt=0.01)
    S = _stroke_matrix()
    m = measure(r, P.output_matrix(), S, window=(0.0, 6.0))
    tt = np.linspace(0.0, 6.0, 600_001)
    xs = r.dense(tt)
    for c, tau in enumerate(taus):
        uc = np.where(tt >= tau, r.dense(np.maximum(tt - tau, 0.0)) @ KK[c], 0.0)
        rng = uc.max() - uc.min()
        assert m.control_range_by_actuator[c] == pytest.approx(rng, rel=1e-6)
        assert m.control_rms_by_actuator[c] == pytest.approx(
            math.sqrt(np.trapezoid(uc**2, tt) / 6.0), rel=1e-4)
        sc = xs @ S[c]
        assert m.stroke_range_by_actuator[c] == pytest.approx(sc.max() - sc.min(), rel=1e-8)


def test_metrics_of_an_idle_or_split_channel_are_the_single_actuator_ones():
    C, s, sv = P.output_matrix(), P.stroke_vector(), P.stroke_velocity_vector()
    kw = dict(duration=6.0, x0=X0, force=WAVE, dt=0.01)
    one = measure(simulate(A, B, D, K, 0.0123, **kw), C, s, sv=sv)
    assert one.control_range_by_actuator is None  # one channel: as before
    idle = measure(simulate(A, np.column_stack([B, np.zeros(6)]), D, KK, 0.0123, **kw),
                   C, np.vstack([s, s]), sv=np.vstack([sv, sv]))
    for f in ("floors_pp", "floors_rms", "floors_accel_peak", "floors_accel_rms"):
        np.testing.assert_array_equal(getattr(idle, f), getattr(one, f))
    assert idle.control_range_by_actuator[0] == one.control_range
    assert idle.control_rms_by_actuator[0] == one.control_rms
    assert idle.stroke_range_by_actuator[0] == one.stroke_range
    assert idle.power_peak_by_actuator[0] == one.power_peak
    split = measure(simulate(A, np.column_stack([B, B]), D, np.vstack([K / 2, K / 2]), 0.0123,
                             **kw), C, s, sv=sv)  # (n,) s: the same stroke for both
    np.testing.assert_allclose(split.control_range_by_actuator, one.control_range / 2,
                               rtol=1e-12)
    np.testing.assert_allclose(split.stroke_range_by_actuator, one.stroke_range, rtol=1e-12)
    np.testing.assert_allclose(split.power_peak_by_actuator, one.power_peak / 2, rtol=1e-12)


def test_window_statistics_for_two_actuators():
    r = simulate(A, BB, D, KK, [0.0237, 0.0151], duration=6.0, x0=X0, force=WAVE, dt=0.01)
    C, S = P.output_matrix(), _stroke_matrix()
    m, st = window_statistics(r, C, S, window=(1.0, 6.0))
    m2 = measure(r, C, S, window=(1.0, 6.0))
    np.testing.assert_array_equal(m.control_range_by_actuator, m2.control_range_by_actuator)
    sel = (r.t >= 1.0) & (r.t <= 6.0)
    rng = r.u[sel].max(axis=0) - r.u[sel].min(axis=0)
    assert st.control_range == pytest.approx(rng.max(), rel=1e-14)


@pytest.mark.parametrize("s, match", [(np.zeros(5), "s"), (np.zeros((3, 6)), "s")])
def test_metrics_validation(s, match):
    r = simulate(A, BB, D, KK, [0.02, 0.01], duration=1.0, x0=X0)
    with pytest.raises(ValueError, match=match):
        measure(r, P.output_matrix(), s)
    with pytest.raises(ValueError, match="sv"):
        measure(r, P.output_matrix(), _stroke_matrix(), sv=np.zeros((3, 6)))


# ------------------------------------------------------------------ limits per channel
def _limited_run(Bm, Km, taus, limits, duration=4.0, dt=0.005):
    """run_kernel with per-channel actuator limits (ActuatorLimits' kernel layout)."""
    m = Km.shape[0] if Km.ndim == 2 else 1
    cs = np.zeros_like(Km)
    Aa, Ba, Da, Ka, cs, x0 = limits.with_actuator_state(A, Bm, D, Km, cs, X0)
    ctl = limits.kernel_ctl(m=m)
    tau = np.asarray(taus, dtype=float) if m > 1 else float(taus)
    dur, x0, force, step = check_common(Aa.shape[0], D.shape[1], duration, x0, WAVE, dt)
    return run_kernel(Aa, Ba, Da, Ka, tau, dur, x0, force, limits.step_bound(step), cs=cs,
                      ctl=ctl)


def test_limits_apply_per_channel():
    lim = ActuatorLimits(force_max=(300.0, 40.0), rate_max=(5e4, 2e3))
    r = _limited_run(BB, KK, [0.0237, 0.0151], lim)
    assert not r.diverged and r.x.shape[1] == 8  # one actuator state per channel, in order
    u = r.u
    assert np.abs(u[:, 0]).max() == pytest.approx(300.0, rel=1e-6)  # at its own limit
    assert np.abs(u[:, 1]).max() <= 40.0 * (1 + 1e-12)
    for c, rate in enumerate((5e4, 2e3)):
        # channel c's force is its actuator state, slewing at most its own rate
        np.testing.assert_array_equal(u[:, c], r.x[:, 6 + c])
        assert np.abs(r.dx_left[:, 6 + c]).max() <= rate * (1 + 1e-12)
    assert np.abs(r.dx_left[:, 7]).max() == pytest.approx(2e3)  # the rate limit is active
    assert np.abs(r.dx_left[:, 6]).max() > 2e3  # channel 1 is allowed its faster slew
    # the unlimited loop needs more on both channels
    free = simulate(A, BB, D, KK, [0.0237, 0.0151], duration=4.0, x0=X0, force=WAVE, dt=0.005)
    assert np.abs(free.u[:, 0]).max() > 300.0 and np.abs(free.u[:, 1]).max() > 40.0


def test_limits_on_an_idle_column_reproduce_the_single_actuator_run():
    one = _limited_run(B, K, 0.0123, ActuatorLimits(force_max=300.0, rate_max=2e4))
    two = _limited_run(np.column_stack([B, np.zeros(6)]), KK, [0.0123, 0.0123],
                       ActuatorLimits(force_max=(300.0, None), rate_max=(2e4, None)))
    np.testing.assert_array_equal(two.x, one.x)
    np.testing.assert_array_equal(two.u[:, 0], one.u)


def test_halved_limits_on_a_split_gain_are_the_single_actuator_limits():
    # sat(u / 2, F / 2) = sat(u, F) / 2 and a rate limit R / 2 on each half: the m = 1 loop
    one = _limited_run(B, K, 0.02, ActuatorLimits(force_max=300.0, rate_max=2e4))
    two = _limited_run(np.column_stack([B, B]), np.vstack([K / 2, K / 2]), [0.02, 0.02],
                       ActuatorLimits(force_max=150.0, rate_max=1e4))
    assert two.x.shape[1] == 8
    n = 6
    assert np.max(np.abs(two.x[:, :n] - one.x[:, :n])) <= 1e-12 * np.abs(one.x[:, :n]).max()
    np.testing.assert_allclose(two.u.sum(axis=1), one.u, rtol=0,
                               atol=1e-12 * np.abs(one.u).max())


def test_per_channel_limits_validation():
    with pytest.raises(ValueError, match="force_max"):
        ActuatorLimits(force_max=(1.0, -1.0))
    with pytest.raises(ValueError, match="rate_max"):
        ActuatorLimits(rate_max=(None, None))
    with pytest.raises(ValueError, match="2 limits"):
        ActuatorLimits(force_max=(1.0, 2.0, 3.0)).kernel_ctl(m=2)
    assert ActuatorLimits(force_max=[5.0]).force_max == 5.0  # one: a number
    np.testing.assert_array_equal(ActuatorLimits(force_max=5.0).kernel_ctl(),
                                  [0.0, 1.0, 5.0, 0.0, 400.0, 0.0])


def test_a_common_delay_profile_on_an_idle_column_is_the_single_input_run():
    prof = parse_tau_profile("sin:0.02:0.005:3")
    kw = dict(duration=3.0, x0=X0, force=WAVE, dt=0.01)
    one = simulate(A, B, D, K, prof, **kw)
    two = simulate(A, np.column_stack([B, np.zeros(6)]), D, KK, prof, **kw)
    np.testing.assert_array_equal(two.x, one.x)
    np.testing.assert_array_equal(two.u[:, 0], one.u)


def test_predictor_needs_one_channel_and_auto_step_takes_matrices():
    with pytest.raises(ValueError, match="one input channel"):
        run_kernel(A, BB, D, KK, 0.02, 1.0, X0, WAVE, 0.01, weights=np.zeros((3, 3)))
    h, why = auto_step(A, BB, KK, dt=1.0)
    ev = np.concatenate([np.linalg.eigvals(A), np.linalg.eigvals(A + BB @ KK)])
    assert h == pytest.approx(min(0.5 * 2.6 / np.abs(ev).max(),
                                  2 * math.pi / (32 * np.abs(ev.imag).max())))
    assert auto_step(A, B, K) == auto_step(A, B[:, None], K[None, :])


@settings(max_examples=20, deadline=None)
@given(t1=st.floats(1e-3, 0.3), t2=st.floats(1e-3, 0.3), dt=st.floats(0.005, 0.05))
def test_every_breakpoint_is_on_the_mesh_without_tiny_grid_steps(t1, t2, dt):
    r = simulate(A, BB, D, KK, [t1, t2], duration=1.0, x0=X0, dt=dt)
    bps = delay_breakpoints([t1, t2])
    bps = bps[bps < 1.0 - 1e-9 * dt]
    assert np.all(np.isin(bps, r.t))
    h = 1.0 / math.ceil(1.0 / dt * (1 - 1e-12))  # the grid step
    # a step loses at most one grid point at each end to a breakpoint: <= (1 + 2 * 0.1) h
    assert np.all(np.diff(r.t) > 0) and np.diff(r.t).max() <= 1.2 * h * (1 + 1e-9)
    # an interior grid point is never within the drop distance of a breakpoint (the ends
    # 0 and duration are always kept)
    grid = r.t[1:-1][~np.isin(r.t[1:-1], bps)]
    if bps.size and grid.size:
        d = np.abs(grid[:, None] - bps[None, :]).min(axis=1)
        assert d.min() >= 0.1 * h * (1 - 1e-9)


@settings(max_examples=10, deadline=None)
@given(tau=st.floats(1e-3, 0.05))
def test_a_common_delay_vector_is_the_float(tau):
    kw = dict(duration=2.0, x0=X0, force=WAVE, dt=0.01)
    a = simulate(A, BB, D, KK, tau, **kw)
    b = simulate(A, BB, D, KK, [tau, tau], **kw)
    np.testing.assert_array_equal(a.t, b.t)
    np.testing.assert_array_equal(a.x, b.x)
    np.testing.assert_array_equal(a.u, b.u)
