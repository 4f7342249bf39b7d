"""Tests of the delayed closed-loop simulator (eq. (3) with u = K x, u = 0 before t = 0)."""

from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from jacketctl.io.gains import NAMED_GAINS
from jacketctl.model.forces import Harmonic
from jacketctl.model.presets import PRESETS
from jacketctl.simulation.kernel import DEFAULT_DT, SimulationResult, simulate, simulate_batch

P = PRESETS["paper"].platform
A, B, D = P.matrices()
K = np.array(NAMED_GAINS["paper-sfc"])
X0 = np.array([0.1, 0.0, 0.02, 0.0, 0.05, 0.0])
WAVE = Harmonic(0.5, 1.8, 1)


def rel_err(res: SimulationResult, ref: SimulationResult) -> float:
    """Worst state's max |x - x_ref| / max |x_ref|, on the reference mesh."""
    e = np.max(np.abs(res.dense(ref.t) - ref.x), axis=0)
    scale = np.max(np.abs(ref.x), axis=0)
    return float(np.max(e / np.where(scale > 0, scale, 1.0)))


# ------------------------------------------------------------------ accuracy / order
def test_observed_order_is_four():
    # tau not a multiple of any dt used, K x0 != 0 (u jumps at tau), harmonic force.
    tau = 0.0237
    kw = dict(duration=20.0, x0=X0, force=WAVE)
    ref = simulate(A, B, D, K, tau, dt=0.0005, **kw)
    errs = [rel_err(simulate(A, B, D, K, tau, dt=dt, **kw), ref) for dt in (0.02, 0.01, 0.005)]
    ratios = [errs[0] / errs[1], errs[1] / errs[2]]
    orders = [math.log2(r) for r in ratios]
    assert all(3.6 < p < 4.4 for p in orders), (errs, orders)
    assert abs(ref.u[np.searchsorted(ref.t, tau) - 1]) == 0.0  # zero past before tau
    assert ref.u[np.searchsorted(ref.t, tau)] == pytest.approx(K @ X0, rel=1e-14)


def test_default_dt_accuracy():
    # The documented choice of DEFAULT_DT: 1e-6 on the paper model over 200 s, with
    # the delay close to (below) the margin, where errors grow most.
    kw = dict(duration=200.0, x0=X0, force=WAVE)
    res = simulate(A, B, D, K, 0.04, **kw)
    ref = simulate(A, B, D, K, 0.04, dt=DEFAULT_DT / 8, **kw)
    assert not res.diverged
    assert res.dt == DEFAULT_DT
    assert rel_err(res, ref) < 1e-6


def test_tau_zero_matches_solve_ivp():
    from scipy.integrate import solve_ivp

    Acl = A + np.outer(B, K)

    def rhs(t, x):
        return Acl @ x + D @ WAVE(x, t)

    T = 20.0
    res = simulate(A, B, D, K, 0.0, duration=T, x0=X0, force=WAVE, dt=0.001)
    sol = solve_ivp(rhs, (0, T), X0, method="DOP853", rtol=1e-12, atol=1e-14,
                    t_eval=res.t[::100])
    err = np.max(np.abs(sol.y.T - res.x[::100])) / np.max(np.abs(sol.y))
    assert err < 1e-9  # RK4 error at dt = 1 ms (solve_ivp is ~1e-12)
    np.testing.assert_allclose(res.u, res.x @ K, rtol=1e-13, atol=1e-12)


def test_tau_smaller_than_step():
    # 0 < tau < dt: the delayed argument lies inside the current step (fixed point).
    tau = 0.0013
    kw = dict(duration=20.0, x0=X0, force=WAVE)
    ref = simulate(A, B, D, K, tau, dt=0.0005, **kw)  # h < tau: no in-step iteration
    coarse = simulate(A, B, D, K, tau, dt=0.01, **kw)
    finer = simulate(A, B, D, K, tau, dt=0.005, **kw)
    assert np.max(np.diff(coarse.t)) > 5 * tau
    e1, e2 = rel_err(coarse, ref), rel_err(finer, ref)
    assert e1 < 1e-5 and e2 < 1e-6
    assert 3.5 < math.log2(e1 / e2) < 4.5
    # Breakpoints tau..4 tau are mesh points.
    for k in range(1, 5):
        assert np.min(np.abs(coarse.t - k * tau)) < 1e-15


def test_mesh_contains_breakpoints_without_tiny_steps():
    tau, dt = 0.0237, 0.01
    res = simulate(A, B, D, K, tau, duration=1.0, x0=X0, dt=dt)
    for k in range(1, 5):
        assert np.any(res.t == k * tau)
    steps = np.diff(res.t)
    assert steps.min() > 0.05 * dt and steps.max() < 1.2 * dt
    assert res.t[0] == 0.0 and res.t[-1] == 1.0


def test_method_of_steps_closed_form():
    # x1' = b x1(t - tau), x1(0) = 1, u = 0 before 0: x1 = sum_k b^k (t - k tau)_+^k / k!.
    # On [0, 5 tau] the pieces are polynomials of degree <= 4 whose delayed parts are
    # cubic at most, which RK4 + cubic Hermite reproduce to rounding.
    bval, tau = -1.7, 0.3
    A2 = np.zeros((2, 2))
    B2 = np.array([bval, 0.0])
    D2 = np.zeros((2, 1))
    K2 = np.array([1.0, 0.0])
    res = simulate(A2, B2, D2, K2, tau, duration=5 * tau, x0=[1.0, 0.0], dt=0.07)
    tt = res.t

    def exact(t):
        return sum(
            bval**k * np.clip(t - k * tau, 0, None) ** k / math.factorial(k) for k in range(6)
        )

    np.testing.assert_allclose(res.x[:, 0], exact(tt), rtol=0, atol=2e-15)
    tq = np.linspace(0, 4 * tau, 777)  # x is quartic on [4 tau, 5 tau]: not cubic
    np.testing.assert_allclose(res.dense(tq)[:, 0], exact(tq), rtol=0, atol=3e-15)
    assert np.all(res.x[:, 1] == 0.0)
    before = tt < tau
    assert np.all(res.u[before] == 0.0) and res.u[np.searchsorted(tt, tau)] == 1.0


# ------------------------------------------------------------------ peer oracle
def test_agrees_with_jitcdde():
    jitcdde = pytest.importorskip("jitcdde")
    import symengine

    tau, T = 0.0234, 20.0
    y, t = jitcdde.y, jitcdde.t
    # The delay as a control parameter (numeric delays need sympy in jitcdde).
    tau_s = symengine.Symbol("tau")
    u = sum(K[k] * y(k, t - tau_s) for k in range(6))
    f = [
        sum(A[i, j] * y(j) for j in range(6) if A[i, j] != 0)
        + B[i] * u
        + D[i, 0] * WAVE.amp * symengine.sin(WAVE.freq * t)
        for i in range(6)
    ]
    dde = jitcdde.jitcdde(f, control_pars=[tau_s], max_delay=tau, verbose=False)
    dde.compile_C(simplify=False)
    dde.set_integration_parameters(atol=1e-11, rtol=1e-11, first_step=1e-3, max_step=0.05)
    # x0 = 0 and f(0) = 0: the zero past is consistent with u = 0 for t < 0 and its
    # derivative (0) complies with the DDE at t = 0.
    dde.constant_past(np.zeros(6), time=0.0)
    dde.set_parameters(tau)
    dde.initial_discontinuities_handled = True
    times = np.linspace(0.05, T, 400)
    X = np.array([dde.integrate(tt) for tt in times])
    res = simulate(A, B, D, K, tau, duration=T, force=WAVE)
    R = res.dense(times)
    err = np.max(np.abs(R - X), axis=0) / np.max(np.abs(X), axis=0)
    assert np.max(err) < 1e-6


# ------------------------------------------------------------------ divergence
def test_divergence_exponential_growth():
    # x' = x (tau = 0, via B K): crosses 1e6 * max(|x0|, 1) = 1e6 at t = ln(1e6).
    A2 = np.zeros((2, 2))
    res = simulate(A2, [1.0, 0.0], np.zeros((2, 1)), [1.0, 0.0], 0.0, duration=30.0,
                   x0=[1.0, 0.0], dt=0.01)
    assert res.diverged
    assert res.diverged_at == pytest.approx(math.log(1e6), abs=0.011)
    assert res.t[-1] == res.diverged_at and np.all(np.isfinite(res.x))
    assert abs(res.x[-1, 0]) > 1e6 and np.all(np.abs(res.x[:-1, 0]) <= 1e6)


def test_divergence_delay_beyond_margin():
    res = simulate(A, B, D, K, 0.08, duration=200.0, x0=X0)
    assert res.diverged and 0 < res.diverged_at < 200.0
    assert res.x.shape[0] == res.t.size == res.u.size == res.f.shape[0]
    stable = simulate(A, B, D, K, 0.02, duration=50.0, x0=X0)
    assert not stable.diverged and stable.diverged_at is None


def test_nonfinite_state_stops():
    A2 = np.array([[0.0, 0.0], [0.0, 0.0]])
    # Huge growth rate: overflows to inf within a step or two.
    res = simulate(A2, [1e300, 0.0], np.zeros((2, 1)), [1e300, 0.0], 0.0, duration=1.0,
                   x0=[1.0, 0.0], dt=0.1)
    assert res.diverged and np.all(np.isfinite(res.x))


# ------------------------------------------------------------------ batch / determinism
def test_batch_equals_serial_and_is_deterministic():
    cases = [(K, 0.0), (K, 0.0013), (K, 0.0237), (0.5 * K, 0.03), (K, 0.08)]
    kw = dict(duration=30.0, x0=X0, force=WAVE, dt=0.005)
    batch = simulate_batch(A, B, D, cases, n_jobs=-1, **kw)
    again = simulate_batch(A, B, D, cases, n_jobs=2, **kw)
    serial = [simulate(A, B, D, k, tau, **kw) for k, tau in cases]
    assert [r.tau for r in batch] == [c[1] for c in cases]
    for r1, r2, r3 in zip(batch, again, serial, strict=True):
        for name in ("t", "x", "u", "f", "dx_left", "dx_right"):
            np.testing.assert_array_equal(getattr(r1, name), getattr(r3, name))
            np.testing.assert_array_equal(getattr(r2, name), getattr(r3, name))
        assert r1.diverged == r3.diverged and r1.diverged_at == r3.diverged_at
    assert simulate_batch(A, B, D, [], **kw) == []


# ------------------------------------------------------------------ results / API
def test_result_fields_and_dense():
    res = simulate(A, B, D, K, 0.0237, duration=5.0, x0=X0, force="harmonic:0.5:1.8:1")
    m = res.t.size
    assert res.x.shape == (m, 6) and res.u.shape == (m,) and res.f.shape == (m, 2)
    assert res.dx_left.shape == res.dx_right.shape == (m - 1, 6)
    np.testing.assert_allclose(res.f[:, 0], 0.5 * np.sin(1.8 * res.t), rtol=0, atol=1e-15)
    assert np.all(res.f[:, 1] == 0.0)
    np.testing.assert_array_equal(res.dense(res.t), res.x)
    assert res.dense(1.234).shape == (6,)
    with pytest.raises(ValueError):
        res.dense(5.1)
    assert res.wall_s > 0 and res.duration == 5.0 and res.tau == 0.0237
    # u(t) = K x(t - tau) after tau.
    late = res.t > 1.0
    np.testing.assert_allclose(res.u[late], res.dense(res.t[late] - 0.0237) @ K,
                               rtol=1e-9, atol=1e-9 * np.max(np.abs(res.u)))


def test_zero_input_stays_zero():
    res = simulate(A, B, D, K, 0.01, duration=2.0)
    assert np.all(res.x == 0.0) and np.all(res.u == 0.0)


def test_tau_at_or_beyond_duration_means_open_loop():
    res = simulate(A, B, D, K, 5.0, duration=2.0, x0=X0)
    assert np.all(res.u == 0.0)
    open_loop = simulate(A, B, D, np.zeros(6), 0.0, duration=2.0, x0=X0)
    np.testing.assert_allclose(res.x, open_loop.x, rtol=0, atol=1e-15)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(A=np.zeros((6, 5))), "A"),
        (dict(A=np.full((6, 6), np.nan)), "A"),
        (dict(B=np.zeros(5)), "B"),
        (dict(D=np.zeros((5, 2))), "D"),
        (dict(K=np.zeros(5)), "K"),
        (dict(K=[np.inf] * 6), "K"),
        (dict(tau=-0.1), "tau"),
        (dict(tau=np.nan), "tau"),
        (dict(duration=0.0), "duration"),
        (dict(duration=np.inf), "duration"),
        (dict(dt=0.0), "dt"),
        (dict(dt=-1e-3), "dt"),
        (dict(x0=np.zeros(5)), "x0"),
        (dict(x0=[np.nan] * 6), "x0"),
        (dict(force="harmonic:1:1:3"), "MODE"),
        (dict(force=Harmonic(1, 1, 3)), "mode"),
        (dict(force=42), "force"),
    ],
)
def test_validation(kwargs, match):
    args = dict(A=A, B=B, D=D, K=K, tau=0.01, duration=1.0)
    args.update(kwargs)
    extra = {k: args.pop(k) for k in ("x0", "force", "dt") if k in args}
    with pytest.raises(ValueError, match=match):
        simulate(args["A"], args["B"], args["D"], args["K"], args["tau"],
                 duration=args["duration"], **extra)


def test_batch_validation():
    with pytest.raises(ValueError, match="cases"):
        simulate_batch(A, B, D, [K], duration=1.0)
    with pytest.raises(ValueError, match="n_jobs"):
        simulate_batch(A, B, D, [(K, 0.0)], duration=1.0, n_jobs=0)
    with pytest.raises(ValueError, match="tau"):
        simulate_batch(A, B, D, [(K, -1.0)], duration=1.0)


def test_forces_module_does_not_import_numba():
    code = "import sys, jacketctl.model.forces as f; f.parse_force('none', 2); " \
           "sys.exit('numba' in sys.modules)"
    assert subprocess.run([sys.executable, "-c", code]).returncode == 0


# ------------------------------------------------------------------ properties
@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    c=st.floats(-50, 50).filter(lambda v: abs(v) > 1e-3),
    tau=st.one_of(st.just(0.0), st.floats(1e-4, 0.05)),
)
def test_linearity_in_x0_and_force(c, tau):
    # x depends linearly on (x0, f) for a linear force; the in-step fixed point stops
    # on a relative test, so the scaling holds to near rounding.
    kw = dict(duration=3.0, dt=0.01)
    r1 = simulate(A, B, D, K, tau, x0=X0, force=WAVE, **kw)
    rc = simulate(A, B, D, K, tau, x0=c * X0, force=Harmonic(c * WAVE.amp, 1.8, 1), **kw)
    np.testing.assert_array_equal(r1.t, rc.t)
    scale = np.max(np.abs(rc.x))
    assert np.max(np.abs(rc.x - c * r1.x)) <= 1e-11 * scale


@settings(max_examples=15, deadline=None)
@given(tau=st.floats(1e-4, 0.05), dt=st.floats(0.002, 0.02))
def test_superposition(tau, dt):
    kw = dict(duration=2.0, dt=dt)
    both = simulate(A, B, D, K, tau, x0=X0, force=WAVE, **kw)
    free = simulate(A, B, D, K, tau, x0=X0, **kw)
    forced = simulate(A, B, D, K, tau, force=WAVE, **kw)
    scale = np.max(np.abs(both.x))
    assert np.max(np.abs(both.x - free.x - forced.x)) <= 1e-11 * scale


def test_large_bounded_forced_response_is_not_divergence():
    # Uncontrolled platform, near-resonant force of amplitude 1e7: the steady response
    # exceeds 1e6 in modal units, but it is bounded, so not "diverged".
    r = simulate(A, B, D, np.zeros(6), 0.0, duration=60.0, force=Harmonic(1e7, 1.8, 1))
    assert np.abs(r.x).max() > 1e6
    assert not r.diverged


def test_kernel_public_names_are_definitions():
    """The kernel's shared entry points are defined under their public names (no private
    original with a public alias), and the old private spellings are gone."""
    import jacketctl.simulation.kernel as k

    names = ("check_system", "check_tau", "check_common", "run_kernel", "compiled_kernel",
             "force_eval")
    for name in names:
        obj = getattr(k, name)
        assert getattr(obj, "py_func", obj).__name__ == name
    for old in ("_check_system", "_check_tau", "_check_common", "_run", "_kernel",
                "_force_eval"):
        assert not hasattr(k, old), old
