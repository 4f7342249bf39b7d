"""Time-varying delay: DelayProfile, the simulator's tau(t) path, and the time-varying-delay
analysis LMI (jacketctl.synthesis.tvd)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from jacketctl.io.gains import NAMED_GAINS
from jacketctl.model.presets import PRESETS
from jacketctl.simulation.delay_profiles import DelayProfile, parse_tau_profile
from jacketctl.simulation.kernel import SimulationResult, simulate, simulate_batch
from jacketctl.synthesis import tvd
from jacketctl.synthesis.lkf import max_certified_delay_fixed_gain

A, B, D = PRESETS["paper"].platform.matrices()
MU = PRESETS["paper"].mu
K = np.array(NAMED_GAINS["paper-sfc"])
X0 = np.array([0.1, 0.0, 0.02, 0.0, 0.05, 0.0])


def rel_err(res: SimulationResult, ref: SimulationResult, t_from: float = 0.0) -> float:
    tt = ref.t[ref.t >= t_from]
    xr = ref.dense(tt)
    e = np.max(np.abs(res.dense(tt) - xr), axis=0)
    return float(np.max(e / np.max(np.abs(xr), axis=0)))


# ------------------------------------------------------------------ profiles
def test_profiles_validate_and_parse():
    with pytest.raises(ValueError, match="< 1"):
        DelayProfile.sinusoidal(0.5, 0.4, 3.0)  # rate 1.2
    with pytest.raises(ValueError, match="< 1"):
        DelayProfile.random(0.0, 0.1, 1.0, 0)
    with pytest.raises(ValueError, match="amp"):
        DelayProfile.sinusoidal(0.01, 0.02, 1.0)
    with pytest.raises(ValueError):
        DelayProfile.random(0.05, 0.01, 0.5, 0)
    with pytest.raises(ValueError):
        parse_tau_profile("sin:0.04:0.01")
    p = parse_tau_profile("sin:0.04:0.01:3")
    assert p == DelayProfile.sinusoidal(0.04, 0.01, 3.0)
    assert p.rate_bound == pytest.approx(0.03) and p.bounds == (0.03, 0.05)
    q = parse_tau_profile("random:0.01:0.05:0.5:7")
    assert q == DelayProfile.random(0.01, 0.05, 0.5, 7) and parse_tau_profile(q.spec) == q


def test_random_walk_bounded_rate_limited_deterministic():
    p = DelayProfile.random(0.01, 0.05, 0.5, 3)
    t = np.linspace(0.0, 50.0, 200001)
    v = p.value(t)
    assert v.min() >= 0.01 and v.max() <= 0.05
    assert np.max(np.abs(np.diff(v) / np.diff(t))) <= 0.5 * (1 + 1e-9)
    assert np.array_equal(v, p.value(t))  # same seed, same walk
    assert np.array_equal(p.value(t[:1000]), v[:1000])  # independent of the run length
    assert not np.allclose(v, DelayProfile.random(0.01, 0.05, 0.5, 4).value(t))
    assert v.max() - v.min() > 0.02  # it does wander


def test_breakpoints_satisfy_their_equations():
    p = DelayProfile.sinusoidal(0.03, 0.01, 3.0)
    bp = p.breakpoints(1.0)
    prev = 0.0
    for b in bp:
        assert b - float(p.value(b)) == pytest.approx(prev, abs=1e-14)
        prev = b
    c = DelayProfile.constant(0.02).breakpoints(1.0)
    assert np.allclose(c, [0.02, 0.04, 0.06, 0.08])


# ------------------------------------------------------------------ simulation
def test_constant_profile_is_bit_identical_to_float():
    kw = dict(duration=5.0, x0=X0, force="harmonic:0.5:1.8:1")
    a = simulate(A, B, D, K, 0.0237, **kw)
    b = simulate(A, B, D, K, DelayProfile.constant(0.0237), **kw)
    assert np.array_equal(a.x, b.x) and np.array_equal(a.t, b.t) and b.profile is None


def test_zero_amplitude_sinusoid_agrees_with_constant_path():
    kw = dict(duration=10.0, x0=X0, force="harmonic:0.5:1.8:1")
    c = simulate(A, B, D, K, 0.03, **kw)
    s = simulate(A, B, D, K, DelayProfile.sinusoidal(0.03, 0.0, 3.0), **kw)
    assert s.profile is not None and s.tau == 0.03
    assert rel_err(s, c) < 1e-12


@pytest.mark.parametrize("prof", [DelayProfile.sinusoidal(0.03, 0.01, 3.0),
                                  DelayProfile.sinusoidal(0.004, 0.002, 5.0)])
def test_observed_order_smooth_profile(prof):
    # Second case: the delay is below the step (in-step fixed point). Errors measured on
    # t >= 1 s, away from start-up (the start-up chain is on the mesh anyway).
    kw = dict(duration=10.0, x0=X0)
    ref = simulate(A, B, D, K, prof, dt=0.000625, **kw)
    errs = [rel_err(simulate(A, B, D, K, prof, dt=dt, **kw), ref, 1.0)
            for dt in (0.02, 0.01, 0.005)]
    orders = [math.log2(errs[i] / errs[i + 1]) for i in range(2)]
    assert all(3.6 < p < 4.5 for p in orders), (errs, orders)


def test_startup_and_random_delay_run():
    prof = DelayProfile.random(0.01, 0.04, 0.3, 1, knot_dt=0.05)
    kw = dict(duration=10.0, x0=X0)
    r = simulate(A, B, D, K, prof, **kw)
    ts = prof.breakpoints(10.0)[0]  # t* = tau(t*)
    i = int(np.searchsorted(r.t, ts))
    assert r.t[i] == ts and np.all(r.u[:i] == 0.0)
    assert r.u[i] == pytest.approx(K @ X0, rel=1e-14)
    ref = simulate(A, B, D, K, prof, dt=0.0003125, **kw)
    assert rel_err(r, ref) < 1e-5
    again = simulate_batch(A, B, D, [(K, prof)], **kw)[0]
    assert np.array_equal(again.x, r.x)  # deterministic given the seed


def test_delay_beyond_the_constant_margin_part_of_the_time():
    # paper-sfc's exact (constant) margin is 0.0444 s: a constant 0.06 s delay grows, but a
    # delay oscillating in [0.03, 0.06] s (2 rad/s, rate 0.03) still decays on this run. The
    # constant-delay margin is neither a bound for time-varying delays nor implied by them.
    kw = dict(duration=40.0, x0=X0)
    grow = simulate(A, B, D, K, 0.06, **kw)
    assert grow.diverged or np.max(np.abs(grow.x[-2000:, 0])) > 0.1
    r = simulate(A, B, D, K, DelayProfile.sinusoidal(0.045, 0.015, 2.0), **kw)
    assert not r.diverged and np.max(np.abs(r.x[-2000:, 0])) < 1e-6


def test_simulate_controller_accepts_profile():
    from jacketctl.controllers import simulate_controller, state_feedback

    prof = DelayProfile.sinusoidal(0.03, 0.01, 3.0)
    run = simulate_controller(A, B, D, state_feedback(K), prof, duration=5.0, x0=X0)
    ref = simulate(A, B, D, K, prof, duration=5.0, x0=X0)
    assert np.allclose(run.result.x[:, :6], ref.x, rtol=1e-12, atol=1e-15)


# ------------------------------------------------------------------ conditions
@pytest.fixture(scope="module")
def tv_paper():
    return {d: tvd.max_certified_delay_tv(A, B, D, K, MU, d, tol=2e-4) for d in (0.0, 0.5, None)}


def test_tv_certified_below_margin_and_monotone_in_d(tv_paper):
    const = max_certified_delay_fixed_gain("jensen", A, B, D, K, MU, tol=2e-4)
    r0, r5, rn = tv_paper[0.0], tv_paper[0.5], tv_paper[None]
    assert 0.03 < rn.max_certified_tau <= r5.max_certified_tau <= r0.max_certified_tau
    assert r0.max_certified_tau <= r0.delay_margin_s
    # d = 0 covers every constant delay up to tau_max, with more freedom (Q2, S) than (22).
    assert r0.max_certified_tau >= const.max_certified_tau - 2e-4
    for r in tv_paper.values():
        assert r.certificate is not None and r.certificate.certified


def test_tv_certificate_verified_independently_and_tampered_fails(tv_paper):
    c = tv_paper[0.5].certificate
    chk = tvd.check_tvd("jensen", A, B, D, K, c.P, c.Q1, c.Q2, c.R, c.S, c.tau_max, 0.5, MU)
    assert chk.certified
    # The same certificate does not prove a larger delay or a larger rate (x 3 tau_max).
    assert not tvd.check_tvd("jensen", A, B, D, K, c.P, c.Q1, c.Q2, c.R, c.S,
                             3 * c.tau_max, 0.5, MU).certified
    assert not tvd.check_tvd("jensen", A, B, D, K, c.P, c.Q1, c.Q2, c.R, 0 * c.S - c.R,
                             c.tau_max, 0.5, MU).certified  # RCA matrix not PD
    assert not tvd.check_tvd("jensen", A, B, D, K, c.P[:3], c.Q1, c.Q2, c.R, c.S,
                             c.tau_max, 0.5, MU).certified


def test_wirtinger_and_jensen_certify_a_small_delay():
    # Both solved in scaled coordinates by cvxpy, checked by the numpy builder.
    cert = tvd.certify_delay_tv(A, B, D, K, 0.02, MU, 0.3, condition="wirtinger")
    assert cert is not None and cert.certified
    j = tvd.certify_delay_tv(A, B, D, K, 0.02, MU, 0.3)
    assert j is not None and j.certified


def test_invalid_arguments():
    with pytest.raises(ValueError):
        tvd.max_certified_delay_tv(A, B, D, K, MU, -0.1)
    with pytest.raises(ValueError):
        tvd.certify_delay_tv(A, B, D, K, 0.01, MU, 0.1, condition="bessel")
    with pytest.raises(ValueError):
        tvd.certify_delay_tv(A, B, D, K[:3], 0.01, MU, 0.1)
