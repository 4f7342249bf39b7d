"""The compiled window pass equals the Python reference on random runs and windows.

``measure`` (compiled, :mod:`jacketctl.simulation.window_pass`) against
``measure_reference``, and the statistics half of ``window_statistics`` against
``seas.response_statistics``, every field to 1e-12 relative: on random Hermite data (random
mesh, states and one-sided slopes: many extremes inside steps, jumps of the slope at every
mesh point) and on short simulated runs, with windows whose ends fall on mesh points or
between them.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from jacketctl.io.gains import parse_gain
from jacketctl.model.presets import get_preset
from jacketctl.model.seas import response_statistics
from jacketctl.simulation.kernel import SimulationResult, simulate
from jacketctl.simulation.metrics import (
    floor_velocity_matrix,
    measure,
    measure_reference,
    window_statistics,
)
from jacketctl.simulation.window_pass import pairwise_sum

RTOL = 1e-12
FIELDS = ("window", "floors_pp", "floors_rms", "control_range", "control_rms", "stroke_range",
          "stroke_rms", "power_peak", "floors_accel_peak", "floors_accel_rms")
STATS = ("window", "floors_rms", "floors_sig_pp", "floors_max", "floors_pp", "control_rms",
         "control_range", "n_cycles")


def _close(got, ref, what):
    if ref is None:
        assert got is None, what
        return
    got, ref = np.asarray(got, dtype=float), np.asarray(ref, dtype=float)
    assert got.shape == ref.shape, what
    np.testing.assert_allclose(got, ref, rtol=RTOL, atol=1e-300, err_msg=what)


def _check(r, C, s, window, sv=None, Cv=None):
    got, ref = measure(r, C, s, window, sv=sv, Cv=Cv), measure_reference(r, C, s, window,
                                                                          sv=sv, Cv=Cv)
    for f in FIELDS:
        _close(getattr(got, f), getattr(ref, f), f)
    try:
        sref = response_statistics(r, C, window)
    except ValueError:  # fewer than two mesh samples: the compiled side refuses as well
        with pytest.raises(ValueError, match="fewer than two samples"):
            window_statistics(r, C, s, window, sv=sv, Cv=Cv)
        return
    m, stat = window_statistics(r, C, s, window, sv=sv, Cv=Cv)
    for f in STATS:
        _close(getattr(stat, f), getattr(sref, f), f"statistics {f}")


def _random_result(rng, m, n, tau, gain_scale):
    """A 'run' of random Hermite data on a random mesh (not a solution of anything)."""
    h = rng.uniform(0.2, 1.8, m - 1) * 0.01
    t = np.concatenate([[0.0], np.cumsum(h)])
    x = rng.standard_normal((m, n))
    dxl = rng.standard_normal((m - 1, n)) * 30.0
    dxr = rng.standard_normal((m - 1, n)) * 30.0
    K = rng.standard_normal(n) * gain_scale
    u = np.where(t >= tau, x @ K, 0.0)
    return SimulationResult(t=t, x=x, u=u, f=np.zeros((m, 1)), tau=tau, dt=0.01,
                            duration=float(t[-1]), diverged=False, diverged_at=None,
                            wall_s=0.0, dx_left=dxl, dx_right=dxr, gain=K)


def _window(draw, t):
    """(a, b): each end a mesh point, a point between two, or the run's end."""
    def end(kind, i, f):
        if kind == 0:
            return float(t[i])
        return float(t[i] + f * (t[i + 1] - t[i]))

    m = t.size
    i = draw(st.integers(0, m - 2))
    j = draw(st.integers(i, m - 2))
    a = end(draw(st.integers(0, 1)), i, draw(st.floats(0.0, 0.999)))
    b = end(draw(st.integers(0, 1)), j, draw(st.floats(0.001, 1.0)))
    if draw(st.booleans()):
        b = float(t[-1])
    if not a < b:
        a, b = float(t[i]), float(t[i + 1])
    return a, b


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data(), seed=st.integers(0, 2**32 - 1), m=st.integers(2, 60),
       half=st.integers(1, 3), tau=st.sampled_from([0.0, 0.013, 0.05, 0.3]))
def test_compiled_equals_reference_on_random_hermite_data(data, seed, m, half, tau):
    rng = np.random.default_rng(seed)
    n = 2 * half
    r = _random_result(rng, m, n, tau, 10.0)
    C = np.zeros((2, n))
    C[:, 0::2] = rng.standard_normal((2, half))
    s = rng.standard_normal(n)
    window = None if data.draw(st.booleans()) else _window(data.draw, r.t)
    sv = rng.standard_normal(n) if data.draw(st.booleans()) else None
    _check(r, C, s, window, sv=sv)
    _check(r, C, s, window, Cv=rng.standard_normal((2, n)))
    _check(r, C[:, ::-1].copy(), s, window)  # C reads velocities: no accelerations


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data(), tau=st.sampled_from([0.0, 0.0123, 0.02, 0.037, 0.06]),
       dt=st.floats(0.004, 0.05),
       duration=st.floats(0.5, 4.0), amp=st.floats(0.0, 2.0), scale=st.floats(0.0, 1.5))
def test_compiled_equals_reference_on_short_runs(data, tau, dt, duration, amp, scale):
    pre = get_preset("paper")
    plat = pre.platform
    A, B, D = plat.matrices()
    K = scale * parse_gain("paper-sfc", plat.n_states)
    x0 = np.array([0.01, 0.0, -0.004, 0.0, 0.0, 0.0])
    r = simulate(A, B, D, K, tau, duration=duration, x0=x0, dt=dt,
                 force=f"harmonic:{amp}:1.8:1")
    C = plat.output_matrix()
    _check(r, C, plat.stroke_vector(), _window(data.draw, r.t),
           sv=plat.stroke_velocity_vector(), Cv=floor_velocity_matrix(C))


@given(n=st.integers(0, 700), seed=st.integers(0, 2**32 - 1), step=st.integers(1, 3))
@settings(max_examples=40, deadline=None)
def test_pairwise_sum_is_numpys(n, seed, step):
    a = np.random.default_rng(seed).standard_normal(n * step) * 1e3
    v = a[::step]
    assert pairwise_sum(np.ascontiguousarray(v), 0, v.size) == np.add.reduce(v)
