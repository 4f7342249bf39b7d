"""The exact delay margin agrees with simulation: decay just below it, growth just above."""

import numpy as np
import pytest

from jacketctl.analysis.margin import characteristic_roots, delay_analysis
from jacketctl.io.gains import NAMED_GAINS
from jacketctl.model.presets import PRESETS
from jacketctl.simulation.kernel import simulate

P = PRESETS["paper"].platform
A, B, D = P.matrices()
K = np.asarray(NAMED_GAINS["paper-sfc"])


def _late_envelope_growth(tau: float, duration: float = 120.0) -> float:
    """log of (peak |x| over the last quarter / peak over the second quarter), per second."""
    x0 = np.array([0.1, 0.0, 0.0, 0.0, 0.0, 0.0])
    r = simulate(A, B, D, K, tau, duration=duration, x0=x0)
    assert not r.diverged
    amp = np.abs(r.x).max(axis=1)
    q = duration / 4
    early = amp[(r.t >= q) & (r.t < 2 * q)].max()
    late = amp[r.t >= 3 * q].max()
    return float(np.log(late / early) / (2 * q))


@pytest.fixture(scope="module")
def analysis():
    return delay_analysis(A, B, K, tau_max=0.2)


def test_simulation_brackets_the_exact_margin(analysis):
    tm = analysis.delay_margin
    below = _late_envelope_growth(tm * 0.995)
    above = _late_envelope_growth(tm * 1.005)
    assert below < 0 < above
    # the simulated growth rate matches the rightmost root's real part
    for tau, g in ((tm * 0.995, below), (tm * 1.005, above)):
        re = characteristic_roots(A, B, K, tau, n_roots=2)[0].real
        assert g == pytest.approx(re, rel=0.1, abs=2e-3)


def test_oscillation_at_margin_has_crossover_frequency(analysis):
    tm, wc = analysis.delay_margin, analysis.crossover
    r = simulate(A, B, D, K, tm, duration=200.0, x0=np.array([0.1, 0, 0, 0, 0, 0]))
    y = r.x[:, 0]
    sel = r.t > 100.0
    t, y = r.t[sel], y[sel]
    # zero crossings of the surviving oscillation give its frequency
    s = np.signbit(y)
    idx = np.nonzero(s[1:] != s[:-1])[0]
    tz = t[idx] - y[idx] * (t[idx + 1] - t[idx]) / (y[idx + 1] - y[idx])
    period = 2 * np.mean(np.diff(tz))
    assert 2 * np.pi / period == pytest.approx(wc, rel=2e-3)
