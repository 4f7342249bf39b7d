"""delay: bounded work for long delay ranges (closed-form crossing counts, a walk that stops
where the loop stays unstable) and loop_stability, the exact stability at one delay."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from jacketctl.analysis import margin as delay
from jacketctl.analysis.margin import (
    MAX_CROSSINGS,
    characteristic_roots,
    delay_analysis,
    loop_stability,
)
from jacketctl.io.gains import parse_gain
from jacketctl.model.presets import PRESETS

A_P, B_P, _ = PRESETS["paper"].platform.matrices()
K_SFC = parse_gain("paper-sfc", 6)


def oscillator(zeta: float, k: float):
    """z'' + 2 zeta z' + z = k z(t - tau): A, B, K with A = [[0, 1], [-1, -2 zeta]]."""
    return np.array([[0.0, 1.0], [-1.0, -2.0 * zeta]]), np.array([0.0, 1.0]), np.array([k, 0.0])


def reference(A, B, K, tau_max):
    """Every crossing enumerated and sorted, then walked: the algorithm before the bound.

    Written independently of delay.py's stream and stop rule (only the per-frequency data
    of one delay_analysis call are reused)."""
    res = delay_analysis(A, B, K, tau_max=tau_max, max_crossings=0)
    events = []
    for w in delay._gain_crossings(*delay._system(A, B, K))[0]:
        _, dg, theta = delay._log_gain(*delay._system(A, B, K), w)
        phase = theta % (2 * math.pi)
        if phase > 2 * math.pi * (1.0 - 1e-14):
            phase = 0.0
        t0, period = phase / w, 2 * math.pi / w
        k_max = math.floor((tau_max - t0) / period) if t0 <= tau_max else -1
        name = "destabilising" if dg < 0 else "stabilising"
        events += [delay.Crossing(w, t0 + k * period, name) for k in range(k_max + 1)]
    events.sort(key=lambda c: (c.tau, c.omega))
    count = res.unstable_at_zero
    start = 0.0 if count == 0 else None
    intervals = []
    for ev in events:
        if ev.direction == "destabilising":
            if ev.tau > 0.0:
                count += 2
        else:
            count = max(count - 2, 0)
        if count > 0 and start is not None:
            if ev.tau > start:
                intervals.append((start, ev.tau))
            start = None
        elif count == 0 and start is None:
            start = ev.tau
    if start is not None and tau_max > start:
        intervals.append((start, tau_max))
    return tuple(events), tuple(intervals)


@pytest.mark.parametrize("zeta, k, tau_max", [
    (0.02, -0.2, 20.0), (0.02, -0.2, 400.0),   # 4 stability intervals, then unstable
    (0.05, -0.1, 30.0), (0.05, -0.1, 600.0),   # near-tangential: many short switches
    (0.3, 0.5, 50.0),                          # |L(0)| < 1, one destabilising frequency
])
def test_same_as_full_enumeration(zeta, k, tau_max):
    A, B, K = oscillator(zeta, k)
    events, intervals = reference(A, B, K, tau_max)
    res = delay_analysis(A, B, K, tau_max=tau_max)
    assert res.stability_intervals == intervals
    assert res.crossings_total == len(events)
    n = min(len(events), MAX_CROSSINGS)
    assert res.crossings == events[:n]
    assert res.crossings_truncated == (len(events) > MAX_CROSSINGS)


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.floats(0.005, 0.2), st.floats(-0.6, 0.6), st.floats(1.0, 300.0))
def test_random_oscillators_match_enumeration(zeta, k, tau_max):
    A, B, K = oscillator(zeta, k)
    events, intervals = reference(A, B, K, tau_max)
    res = delay_analysis(A, B, K, tau_max=tau_max)
    assert res.stability_intervals == intervals
    assert res.crossings_total == len(events)


@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(st.floats(0.5, 1.5), min_size=6, max_size=6))
def test_random_platform_gains_match_enumeration(factors):
    K = K_SFC * np.array(factors)
    events, intervals = reference(A_P, B_P, K, 5.0)
    res = delay_analysis(A_P, B_P, K, tau_max=5.0)
    assert res.stability_intervals == intervals
    assert res.crossings == events[:MAX_CROSSINGS] and res.crossings_total == len(events)


class _Counting(delay.Crossing):
    made = 0

    def __init__(self, *a, **kw):
        type(self).made += 1
        super().__init__(*a, **kw)


def test_huge_tau_max_counts_without_enumerating(monkeypatch):
    monkeypatch.setattr(delay, "Crossing", _Counting)
    _Counting.made = 0
    res = delay_analysis(A_P, B_P, K_SFC, tau_max=1e9)
    assert _Counting.made <= 2 * MAX_CROSSINGS + 10  # the listed ones and a short walk
    t0, period = res.delay_margin, 2 * math.pi / res.crossover
    assert res.crossings_total == math.floor((1e9 - t0) / period) + 1  # ~4.8e9
    assert res.crossings_truncated and len(res.crossings) == MAX_CROSSINGS
    assert res.stability_intervals == ((0.0, res.delay_margin),)
    # The listed ones are the first ones, as a moderate tau_max lists them.
    short = delay_analysis(A_P, B_P, K_SFC, tau_max=res.crossings[-1].tau + 1e-9)
    assert [c.tau for c in res.crossings] == [c.tau for c in short.crossings]


def test_huge_tau_max_with_stabilising_switches(monkeypatch):
    A, B, K = oscillator(0.02, -0.2)
    moderate = delay_analysis(A, B, K, tau_max=400.0)
    monkeypatch.setattr(delay, "Crossing", _Counting)
    _Counting.made = 0
    res = delay_analysis(A, B, K, tau_max=1e12, max_crossings=10)
    assert _Counting.made < 200
    assert res.stability_intervals == moderate.stability_intervals
    assert len(moderate.stability_intervals) == 4
    plain = [(c.omega, c.tau, c.direction) for c in res.crossings]
    assert plain == [(c.omega, c.tau, c.direction) for c in moderate.crossings[:10]]
    assert res.crossings_total > 1e11


def test_walk_limit_refuses(monkeypatch):
    """Near-cancelling crossing rates need a long walk: refused past MAX_EVENTS."""
    A, B, K = oscillator(0.05, -0.1)
    monkeypatch.setattr(delay, "MAX_EVENTS", 50)
    with pytest.raises(ValueError, match="more than 50 root crossings"):
        delay_analysis(A, B, K, tau_max=600.0)


def test_max_crossings_validated():
    with pytest.raises(ValueError, match="max_crossings"):
        delay_analysis(A_P, B_P, K_SFC, max_crossings=-1)
    assert delay_analysis(A_P, B_P, K_SFC, max_crossings=0).crossings == ()


# ------------------------------------------------------------------ loop_stability
@pytest.mark.parametrize("tau, stable", [(0.0, True), (0.02, True), (0.044, True),
                                         (0.045, False), (0.1, False), (1.0, False)])
def test_loop_stability_paper_sfc(tau, stable):
    s = loop_stability(A_P, B_P, K_SFC, tau)
    assert s.stable is stable
    assert s.delay_margin == pytest.approx(0.0444216626, abs=1e-9)
    z = s.rightmost_root
    assert z is not None and (z.real < 0) is stable
    if tau > 0:
        assert z == pytest.approx(characteristic_roots(A_P, B_P, K_SFC, tau, n_roots=1)[0],
                                  rel=1e-9)


def test_loop_stability_stabilising_switches():
    """The oscillator is stable again inside later intervals: intervals, not the margin."""
    A, B, K = oscillator(0.02, -0.2)
    iv = delay_analysis(A, B, K, tau_max=20.0).stability_intervals
    for a, b in iv[1:]:
        s = loop_stability(A, B, K, 0.5 * (a + b))
        assert s.stable and s.rightmost_root.real < 0
    for (_, b), (a, _) in zip(iv[:-1], iv[1:], strict=True):
        s = loop_stability(A, B, K, 0.5 * (a + b))
        assert not s.stable and s.rightmost_root.real > 0


def test_loop_stability_long_delay_has_no_root():
    """Past the collocation's resolution the root is None, the exact verdict stays."""
    for tau in (10.0, 1e9):
        s = loop_stability(A_P, B_P, K_SFC, tau)
        assert s.stable is False and s.rightmost_root is None
    assert loop_stability(A_P, B_P, K_SFC, 0.02, root=False).rightmost_root is None


def test_loop_stability_zero_gain():
    s = loop_stability(A_P, B_P, np.zeros(6), 0.3)
    assert s.stable and s.delay_margin is None
    assert s.rightmost_root.real == pytest.approx(np.max(np.linalg.eigvals(A_P).real))


def test_sweep_uses_the_same_definition():
    from jacketctl.studies import sweep

    for tau in (0.0, 0.02, 0.05, 1e9):
        s = loop_stability(A_P, B_P, K_SFC, tau, root=False)
        assert sweep._stability(A_P, B_P, K_SFC, tau) == (s.delay_margin, s.stable)


def _count(per_freq, unstable0: int, tau: float) -> int:
    """Unstable roots at tau from the crossing counts (floor formula, no rounding guard)."""
    n = unstable0
    for _, t0, p, d in per_freq:
        k = math.floor((tau - t0) / p) + 1 if tau >= t0 else 0
        if d and t0 == 0.0:
            k -= 1  # a pair on the axis at tau = 0 is counted in unstable0
        n += 2 * k if d else -2 * k
    return n


@settings(max_examples=300, deadline=None)
@given(st.lists(st.tuples(st.floats(0.2, 5.0), st.floats(0.0, 0.999)), min_size=1, max_size=3),
       st.lists(st.tuples(st.floats(1.0, 3.0), st.floats(0.0, 0.999)), max_size=3),
       st.sampled_from([0, 2, 4]), st.data())
def test_settle_bound_is_sound(destab, stab, unstable0, data):
    """Past _settle_bound the count of unstable roots is > 0 at every delay (the bound the
    walk stops at); each stabilising frequency gets a longer period than some destabilising."""
    per = [(2 * math.pi / p, f * p, p, True) for p, f in destab]
    pmin = min(p for p, _ in destab)
    per += [(2 * math.pi / (pmin * r), f * pmin * r, pmin * r, False)
            for r, f in stab[: len(destab)]]
    safe = delay._settle_bound(per, unstable0)
    if not math.isfinite(safe):
        return
    for _ in range(20):
        tau = safe + data.draw(st.floats(1e-9, 50.0))
        assert _count(per, unstable0, tau) > 0
