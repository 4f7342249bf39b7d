"""The simulated delay bound (jacketctl.studies.simbound): the scan rule on synthetic runs, and on
real short runs against the exact analysis (lower: the exact margin; upper: the delay at
which the rightmost root grows by 10 % over the run)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from jacketctl.studies.simbound import (
    SCAN_CAP_FACTOR,
    bound_from_rows,
    scan_cap,
    scan_simulated_bound,
    still_working,
)


def _fake(threshold: float, calls: list):
    """Runs that stay at the reference up to ``threshold`` (s), then 1.5x."""
    def run(taus):
        calls.extend(taus)
        return [{"diverged": False, "floors_pp_m": [1.0, 1.0, 1.5 if t > threshold else 1.0]}
                for t in taus]
    return run


@settings(max_examples=40, deadline=None)
@given(st.floats(0.0012, 0.29))
def test_scan_finds_the_last_grid_delay_below_the_threshold(threshold):
    calls: list = []
    sb = scan_simulated_bound(_fake(threshold, calls), [1.0] * 3, grid_step_s=0.001, cap_s=0.3)
    # the largest grid delay (as the scan rounds it) not above the threshold
    expect = max(round(k * 0.001, 9) for k in range(1, 301) if round(k * 0.001, 9) <= threshold)
    assert not sb.beyond_scan
    assert sb.bound_s == pytest.approx(expect, abs=1e-9)
    assert sb.first_failure_s == pytest.approx(expect + 0.001, abs=1e-9)
    assert max(calls) <= 0.3 + 1e-12  # never past the cap


def test_nothing_fails_is_beyond_the_scan():
    calls: list = []
    sb = scan_simulated_bound(_fake(1.0, calls), [1.0] * 3, grid_step_s=0.001, cap_s=0.1)
    assert sb.beyond_scan and sb.first_failure_s is None
    assert sb.bound_s == pytest.approx(0.1) and max(calls) == pytest.approx(0.1)
    assert "beyond the scan" in sb.describe()


def test_first_delay_failing_gives_none():
    sb = scan_simulated_bound(_fake(0.0, []), [1.0] * 3, grid_step_s=0.001, cap_s=0.1)
    assert sb.bound_s is None and sb.first_failure_s == pytest.approx(0.001)


def test_rule_and_cap():
    assert still_working({"diverged": False, "floors_pp_m": [1.09, 0.91, 1.0]}, [1, 1, 1])
    assert not still_working({"diverged": False, "floors_pp_m": [1.11, 1, 1]}, [1, 1, 1])
    assert not still_working({"diverged": True, "floors_pp_m": [1, 1, 1]}, [1, 1, 1])
    rows = [{"tau_s": t, "diverged": False, "floors_pp_m": [a] * 3}
            for t, a in ((0.01, 1.0), (0.02, 1.2), (0.03, 1.0))]
    assert bound_from_rows(rows, [1.0] * 3) == 0.01
    assert scan_cap(0.05) == pytest.approx(SCAN_CAP_FACTOR * 0.05)
    assert scan_cap(None) > 0
    with pytest.raises(ValueError):
        scan_simulated_bound(_fake(1, []), [1] * 3, grid_step_s=0.0, cap_s=0.1)


@pytest.fixture(scope="module")
def plant():
    from jacketctl.model.presets import get_preset

    pre = get_preset("paper-calibrated")
    return pre, pre.platform.matrices(), pre.wave_force()


def _growth_delay(A, B, K, margin, cap, T):
    """Delay (s) past the margin at which exp(a(tau) T) = 1.1, a = rightmost root's real part
    (exact analysis, bisection)."""
    from jacketctl.analysis.margin import spectral_abscissa

    target = math.log(1.1) / T
    lo, hi = margin, cap
    assert spectral_abscissa(A, B, K, hi) > target
    for _ in range(30):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if spectral_abscissa(A, B, K, mid) < target else (lo, mid)
    return hi


@pytest.mark.parametrize("which", ["paper-sfc", "shipped-ddsfc"])
def test_simulated_bound_between_margin_and_growth_delay(plant, which):
    from jacketctl.analysis.margin import delay_margin
    from jacketctl.io.gains import NAMED_GAINS
    from jacketctl.simulation.kernel import simulate_batch
    from jacketctl.simulation.metrics import measure
    from jacketctl.studies.reproduce import load_shipped_ddsfc

    pre, (A, B, D), force = plant
    P = pre.platform
    K = (np.asarray(NAMED_GAINS["paper-sfc"], float) if which == "paper-sfc"
         else load_shipped_ddsfc(A, B, D, pre.mu)["gain"])
    T, window, step = 60.0, (30.0, 60.0), 0.001  # short runs: fast

    def run(taus):
        out = []
        for r in simulate_batch(A, B, D, [(K, t) for t in taus], duration=T, force=force):
            a, b = window
            if float(r.t[-1]) < b:
                a, b = max(0.0, float(r.t[-1]) - (b - a)), float(r.t[-1])
            m = measure(r, P.output_matrix(), P.stroke_vector(), (a, b))
            out.append({"diverged": bool(r.diverged),
                        "floors_pp_m": [float(v) for v in m.floors_pp]})
        return out

    margin = delay_margin(A, B, K)
    sb = scan_simulated_bound(run, run([0.0])[0]["floors_pp_m"], grid_step_s=step,
                              cap_s=scan_cap(margin), chunk=4)
    upper = _growth_delay(A, B, K, margin, scan_cap(margin), T)
    assert not sb.beyond_scan
    assert sb.bound_s >= margin - step - 1e-12
    assert sb.bound_s <= upper + step + 1e-12, (sb.bound_s, margin, upper)
