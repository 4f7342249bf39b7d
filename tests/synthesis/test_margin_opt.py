"""Delay-margin-optimal design: constraints, exact margin, characteristic roots, simulation."""

from __future__ import annotations

import numpy as np
import pytest

from jacketctl.analysis.margin import delay_margin, spectral_abscissa
from jacketctl.model.presets import get_preset
from jacketctl.simulation.kernel import simulate_batch
from jacketctl.synthesis.lkf import max_certified_delay_fixed_gain
from jacketctl.synthesis.margin_opt import WaveProxy, design_margin_optimal
from jacketctl.synthesis.sfc import design_sfc

pytestmark = pytest.mark.filterwarnings("ignore:Solution may be inaccurate")


@pytest.fixture(scope="module")
def setup():
    pr = get_preset("paper-calibrated")
    A, B, D = pr.platform.matrices()
    force = pr.wave_force()
    proxy = WaveProxy.from_force(force, pr.platform.output_matrix(), force.wave.frequency)
    K_sfc = design_sfc(A, B, D, pr.mu).gain
    # A short, deterministic run (one start, few evaluations): enough to beat the SFC.
    res = design_margin_optimal(A, B, D, K_sfc, proxy, n_random=0, max_evals=300)
    return A, B, D, K_sfc, proxy, res


def test_constraints_hold_and_margin_improves(setup):
    A, B, D, K_sfc, proxy, r = setup
    assert r.feasible
    assert r.abscissa <= r.abscissa_ref + 1e-12
    assert np.all(r.amplitudes_m <= r.factor * r.amplitudes_ref_m * (1 + 1e-12))
    assert r.delay_margin_s == pytest.approx(delay_margin(A, B, r.gain), rel=1e-12)
    assert r.delay_margin_s > 1.5 * delay_margin(A, B, K_sfc)


def test_deterministic(setup):
    A, B, D, K_sfc, proxy, r = setup
    again = design_margin_optimal(A, B, D, K_sfc, proxy, n_random=0, max_evals=300)
    np.testing.assert_array_equal(again.gain, r.gain)


def test_margin_against_roots_and_simulation(setup):
    A, B, D, _, _, r = setup
    tm = r.delay_margin_s
    # Independent root computation (collocation + Newton) on both sides.
    assert spectral_abscissa(A, B, r.gain, 0.98 * tm) < 0 < spectral_abscissa(A, B, r.gain,
                                                                                1.02 * tm)
    # Simulation without force from a small initial state: decays below, grows above.
    x0 = np.array([0.01, 0.0, 0.01, 0.0, 0.0, 0.0])
    lo, hi = simulate_batch(A, B, D, [(r.gain, 0.97 * tm), (r.gain, 1.03 * tm)],
                            duration=150.0, x0=x0)
    for run, grows in ((lo, False), (hi, True)):
        amp = np.abs(run.x).max(axis=1)
        m = amp.size
        early, late = amp[m // 10: m // 4].max(), amp[-m // 4:].max()
        assert (late > 10 * early) if grows else (late < 0.1 * early)


def test_certified_by_best_condition(setup):
    A, B, D, _, _, r = setup
    bl = max_certified_delay_fixed_gain("bessel-legendre", A, B, D, r.gain, 0.0, tol=1e-3)
    assert bl.certificate is not None and bl.certificate.certified
    assert 0.95 * r.delay_margin_s <= bl.max_certified_tau <= r.delay_margin_s


def test_invalid_arguments(setup):
    A, B, D, K_sfc, proxy, _ = setup
    with pytest.raises(ValueError):
        design_margin_optimal(A, B, D, K_sfc, proxy, factor=0.9)
    with pytest.raises(ValueError):
        design_margin_optimal(A, B, D, K_sfc[:5], proxy)
    with pytest.raises(ValueError):
        design_margin_optimal(A, B, D, K_sfc, proxy, max_evals=-1)
    with pytest.raises(ValueError, match="does not stabilise"):  # positive TMD-velocity feedback
        design_margin_optimal(A, B, D, np.array([0, 0, 0, 0, 0, 1e7]), proxy)
