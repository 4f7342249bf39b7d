"""simulate_batch's threaded path (per-run work prepared in the caller, only kernel calls on
the threads): bit-identical to serial simulate, in order, for every kind of case."""

from __future__ import annotations

import numpy as np
import pytest

from jacketctl.io.gains import NAMED_GAINS
from jacketctl.model.forces import Harmonic
from jacketctl.model.presets import PRESETS
from jacketctl.simulation import kernel
from jacketctl.simulation.delay_profiles import parse_tau_profile
from jacketctl.simulation.kernel import simulate, simulate_batch

P = PRESETS["paper"].platform
A, B, D = P.matrices()
K = np.array(NAMED_GAINS["paper-sfc"])
X0 = np.array([0.1, 0.0, 0.02, 0.0, 0.05, 0.0])
WAVE = Harmonic(0.5, 1.8, 1)
FIELDS = ("t", "x", "u", "f", "dx_left", "dx_right", "gain")
SCALARS = ("tau", "dt", "duration", "diverged", "diverged_at", "grid_step",
           "fixed_point_halvings")


def assert_same(got, ref):
    for name in FIELDS:
        np.testing.assert_array_equal(getattr(got, name), getattr(ref, name), err_msg=name)
    for name in SCALARS:
        assert getattr(got, name) == getattr(ref, name), name
    assert (got.profile is None) == (ref.profile is None)
    assert got.output is None and ref.output is None


def test_threads_equal_serial_mixed_delays_and_divergence():
    cases = [(K, 0.0), (K, 0.0013), (K, parse_tau_profile("sin:0.02:0.005:0.5")),
             (0.5 * K, 0.03), (K, 0.08),  # 0.08 s: beyond the margin, diverges
             (K, 0.0237), (3.0 * K, 0.0), (K, 0.011)]
    kw = dict(duration=25.0, x0=X0, force=WAVE, dt=0.005)
    serial = [simulate(A, B, D, k, tau, **kw) for k, tau in cases]
    assert any(r.diverged for r in serial) and not all(r.diverged for r in serial)
    for _ in range(2):  # deterministic: the same twice
        batch = simulate_batch(A, B, D, cases, n_jobs=2, **kw)
        assert len(batch) == len(cases)
        for got, ref in zip(batch, serial, strict=True):
            assert_same(got, ref)


def test_threads_rerun_a_case_that_needs_step_halving():
    # tau = 0.02 s < dt = 0.3 s: the in-step fixed point does not converge at 0.3 s.
    cases = [(K, 0.0), (K, 0.02), (K, 0.05)]
    kw = dict(duration=5.0, x0=X0, force=WAVE, dt=0.3)
    serial = [simulate(A, B, D, k, tau, **kw) for k, tau in cases]
    assert serial[1].fixed_point_halvings >= 1
    for got, ref in zip(simulate_batch(A, B, D, cases, n_jobs=2, **kw), serial, strict=True):
        assert_same(got, ref)


def test_force_constants_computed_once_per_batch(monkeypatch):
    calls = []
    real = kernel.force_constants

    def counting(force):
        calls.append(force)
        return real(force)

    monkeypatch.setattr(kernel, "force_constants", counting)
    cases = [(K, t) for t in (0.0, 0.01, 0.02, 0.03)]
    simulate_batch(A, B, D, cases, duration=2.0, x0=X0, force=WAVE, n_jobs=2)
    assert len(calls) == 1


def test_bad_case_raises_a_clear_error():
    # knots every 1e-7 s over 2 s: above MAX_STEPS, refused while the case is prepared
    cases = [(K, 0.01), (K, parse_tau_profile("random:0.001:0.04:0.3:1:1e-7")), (K, 0.02)]
    with pytest.raises(ValueError, match="knot spacing"):
        simulate_batch(A, B, D, cases, duration=2.0, x0=X0, force=WAVE, n_jobs=2)
