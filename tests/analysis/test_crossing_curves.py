"""The exact (tau1, tau2) crossing curves of a 2-channel delayed loop
(jacketctl.analysis.margin.crossing_curves_2) against independent oracles: the common-delay
margin (the Kronecker eigenproblem of delay_analysis), the characteristic equation itself,
collocation roots, loop-at-a-time margins."""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np
import pytest
import scipy.linalg as sla
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from jacketctl.analysis import margin as mg
from jacketctl.analysis.margin import (
    characteristic_roots_delays,
    crossing_curves_2,
    delay_analysis,
    loop_at_a_time_margins,
)
from jacketctl.model.presets import get_preset

DATA = Path(__file__).resolve().parents[1] / "_data" / "ddsfc_four_modes_two_tmds.json"
BOX = 0.06  # s, both axes


@pytest.fixture(scope="module")
def narrow():
    """The DDSFC loop of docs/mimo_example.ipynb: its common margin crosses inside a
    crossing band 0.025 rad/s wide at 60.78 rad/s."""
    doc = json.loads(DATA.read_text())
    A, B, _ = get_preset(doc["preset"]).platform.matrices()
    return A, B, np.array(doc["gain"], dtype=float)


@pytest.fixture(scope="module")
def narrow_curves(narrow):
    t0 = time.perf_counter()
    c = crossing_curves_2(*narrow, BOX, BOX)
    return c, time.perf_counter() - t0


def pieces(c):
    cut = np.nonzero(~np.isfinite(c[:, 0]))[0]
    parts = (q[np.isfinite(q[:, 0])] for q in np.split(c, cut))
    return [q for q in parts if q.shape[0]]


def diagonal_meetings(c):
    """Every tau where a piece crosses tau1 = tau2 (linear interpolation on the segment)."""
    out = []
    for p in pieces(c):
        d = p[:, 0] - p[:, 1]
        out += [float(p[k, 0]) for k in np.nonzero(d == 0.0)[0]]
        for k in np.nonzero(d[:-1] * d[1:] < 0.0)[0]:
            f = d[k] / (d[k] - d[k + 1])
            out.append(float(p[k, 0] + f * (p[k + 1, 0] - p[k, 0])))
    return out


def residuals(A, B, K, c):
    """|det(I - L(j w) Z)| / (1 + |L11| + |L22| + |det L|) at every row (tau1, tau2, w)."""
    pts = c[np.isfinite(c[:, 0])]
    n = A.shape[0]
    M = 1j * pts[:, 2, None, None] * np.eye(n) - A
    L = K @ np.linalg.solve(M, np.broadcast_to(B.astype(complex), (pts.shape[0], *B.shape)))
    z1, z2 = np.exp(-1j * pts[:, 2] * pts[:, 0]), np.exp(-1j * pts[:, 2] * pts[:, 1])
    a, b = L[:, 0, 0], L[:, 1, 1]
    d = a * b - L[:, 0, 1] * L[:, 1, 0]
    return np.abs(1 - z1 * a - z2 * b + z1 * z2 * d) / (1 + abs(a) + abs(b) + abs(d))


def near_a_curve(c, point) -> bool:
    """point (tau1, tau2) is within the local resolution of the curves: its distance to the
    nearest curve point is at most the longer of that point's two segments (twice the last
    segment at a piece's end, where the box clips the piece between two samples)."""
    for p in pieces(c):
        dist = np.hypot(p[:, 0] - point[0], p[:, 1] - point[1])
        k = int(np.argmin(dist))
        seg = np.hypot(*np.diff(p[:, :2], axis=0).T)
        local = max(seg[max(k - 1, 0): k + 1], default=0.0)
        if k in (0, p.shape[0] - 1):
            local *= 2.0
        if dist[k] <= local + 1e-12:
            return True
    return False


def diagonal_meetings_with_resolution(c):
    """(tau, length of the segment it was interpolated on) of every diagonal meeting."""
    out = []
    for p in pieces(c):
        d = p[:, 0] - p[:, 1]
        out += [(float(p[k, 0]), 0.0) for k in np.nonzero(d == 0.0)[0]]
        for k in np.nonzero(d[:-1] * d[1:] < 0.0)[0]:
            f = d[k] / (d[k] - d[k + 1])
            out.append((float(p[k, 0] + f * (p[k + 1, 0] - p[k, 0])),
                        float(np.hypot(*(p[k + 1, :2] - p[k, :2])))))
    return out


def max_segment(c) -> float:
    return max(float(np.max(np.hypot(*np.diff(p[:, :2], axis=0).T), initial=0.0))
               for p in pieces(c))


# ---------------------------------------------------------------- the narrow band
def test_the_narrow_band_is_found_and_meets_the_line_at_the_exact_common_margin(
        narrow, narrow_curves):
    c, seconds = narrow_curves
    res = delay_analysis(*narrow, tau_max=BOX)
    tm = res.delay_margin
    assert 0.030 < tm < 0.031 and 60.7 < res.crossover < 60.8  # the reproducer indeed
    meet = diagonal_meetings(c)
    assert meet, "the curves miss the common margin"
    assert min(meet) == pytest.approx(tm, rel=1e-6)
    # every diagonal meeting of the curves is a common-delay crossing, and vice versa
    exact = [x.tau for x in res.crossings if x.tau <= BOX]
    assert len(meet) == len(exact)
    for t in exact:
        assert min(abs(m - t) for m in meet) <= 1e-6 * t
    # the band's points: w within [60.7602, 60.7851] rad/s
    band = c[np.isfinite(c[:, 0]) & (np.abs(c[:, 2] - 60.77) < 0.05)]
    assert band.shape[0] > 100
    assert 0.0245 < np.ptp(band[:, 2]) < 0.0250
    assert seconds < 5.0


def test_every_point_solves_the_characteristic_equation(narrow, narrow_curves):
    c, _ = narrow_curves
    r = residuals(*narrow, c)
    assert r.size > 300 and np.max(r) < 1e-9


def test_points_of_the_narrow_band_are_collocation_roots(narrow, narrow_curves):
    c, _ = narrow_curves
    A, B, K = narrow
    band = c[np.isfinite(c[:, 0]) & (np.abs(c[:, 2] - 60.77) < 0.05)]
    # the band's two edges (where the two branches meet) and its middle
    picks = [band[np.argmin(band[:, 2])], band[np.argmax(band[:, 2])],
             band[np.argmin(np.abs(band[:, 2] - 60.773))]]
    for row in picks:
        r = characteristic_roots_delays(A, B, K, row[:2], n_roots=8)
        assert np.min(np.abs(r - 1j * row[2])) < 1e-8 * row[2]


def test_the_curves_close_without_gaps(narrow, narrow_curves):
    """Consecutive points are close (the edges are resolved: the two branches meet there)
    and a piece ends only on the box's boundary or where another piece (or itself) goes on."""
    c, _ = narrow_curves
    ps = pieces(c)
    assert max_segment(c) < 0.012 * BOX  # 0.0074 BOX measured; 0.035 BOX unclustered
    ends = [p[i, :2] for p in ps for i in (0, -1)]
    for p in ps:
        for i, j in ((0, 1), (-1, -2)):
            x = p[i, :2]
            # clipped by the box between this sample and the next, at most one segment on
            last = np.hypot(*(p[j, :2] - x)) if p.shape[0] > 1 else 0.0
            on_box = min(x[0], x[1], BOX - x[0], BOX - x[1]) <= last + 1e-12
            others = sum(np.hypot(*(x - e)) <= 1e-6 * BOX for e in ends)
            assert on_box or others >= 2, f"loose end at {x}"


# ---------------------------------------------------------------- random loops
def random_loop(seed: int):
    """A random stabilising 2-channel loop (LQR gain scaled up: short margins)."""
    rng = np.random.default_rng(seed)
    n = int(rng.integers(3, 6))
    while True:
        A = rng.normal(size=(n, n))
        A -= (np.max(np.linalg.eigvals(A).real) - rng.uniform(-0.5, 0.5)) * np.eye(n)
        if np.min(np.abs(np.linalg.eigvals(A).real)) < 1e-2:
            continue
        B = rng.normal(size=(n, 2))
        P = sla.solve_continuous_are(A, B, np.eye(n), np.eye(2))
        K = -rng.uniform(1.0, 3.0) * (B.T @ P)
        if np.max(np.linalg.eigvals(A + B @ K).real) < -1e-3:
            return A, B, K


@settings(max_examples=15, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow])
@given(st.integers(0, 10_000))
def test_random_loops_every_exact_crossing_lies_on_a_curve(seed):
    A, B, K = random_loop(seed)
    lat = loop_at_a_time_margins(A, B, K)
    res = delay_analysis(A, B, K, tau_max=10.0)
    marks = [m for m in (*lat.channel_margins, res.delay_margin) if m is not None]
    assume(marks)
    box = 1.5 * max(marks)
    c = crossing_curves_2(A, B, K, box, box)
    assert np.max(residuals(A, B, K, c)) < 1e-9
    points = [(x.tau, x.tau) for x in res.crossings if x.tau <= box]
    for i, m in enumerate(lat.channel_margins):
        if m is not None:
            points.append((m, 0.0) if i == 0 else (0.0, m))
    assert points
    for pt in points:
        assert near_a_curve(c, pt), f"{pt} is on no curve"
    if res.delay_margin is not None:
        # the first meeting of the line with the curves is the common margin, to the
        # length of the segment it is interpolated on (a fraction of it in fact)
        t, seg = min(diagonal_meetings_with_resolution(c))
        assert abs(t - res.delay_margin) <= 0.1 * seg + 1e-12 * t


@settings(max_examples=3, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow])
@given(st.integers(0, 10_000))
def test_random_loops_curve_points_are_collocation_roots(seed):
    A, B, K = random_loop(seed)
    tm = delay_analysis(A, B, K, tau_max=10.0).delay_margin
    assume(tm is not None)
    c = crossing_curves_2(A, B, K, 1.5 * tm, 1.5 * tm, n_omega=800)
    pts = c[np.isfinite(c[:, 0])]
    # a curve inside the box (the common margin is in it); its length in points depends on
    # the loop (seed 346 has 18 of them in the box), so only ask for the rows checked below
    assert pts.shape[0] >= 3
    for row in pts[:: max(1, pts.shape[0] // 3)]:
        r = characteristic_roots_delays(A, B, K, row[:2], n_roots=10)
        assert np.min(np.abs(r - 1j * row[2])) < 1e-8 * max(1.0, row[2])


def test_no_band_no_curve_and_errors():
    A = np.array([[-1.0, 0.0], [0.0, -2.0]])
    B = np.eye(2)
    K = 0.1 * np.eye(2)  # |L| < 1 at every frequency: no crossing for any delays
    assert crossing_curves_2(A, B, K, 1.0, 1.0).shape == (0, 3)
    with pytest.raises(ValueError, match="m = 2"):
        crossing_curves_2(A, B[:, :1], K[:1], 1.0, 1.0)
    with pytest.raises(ValueError, match="tau1_max"):
        crossing_curves_2(A, B, K, 0.0, 1.0)


# ---------------------------------------------------------------- band edges, grid-free
def test_edge_eigenvalues_are_every_sign_change_of_a_dense_scan(narrow):
    """The eigenvalue characterisation of the band edges (zeros of q q~ - R^2) against a
    brute-force scan of g = |q| - |R| on 400 000 frequencies: the same edges."""
    A, B, K = narrow
    cand = np.sort(mg._edge_frequencies(A, B, K))
    ws = np.geomspace(0.05, 70.0, 400_000)
    g = np.concatenate([mg._band_gap(A, B, K, w) for w in np.array_split(ws, 40)])
    flips = ws[np.nonzero(np.sign(g[:-1]) != np.sign(g[1:]))[0]]
    assert flips.size == 16  # 8 bands
    for w in flips:  # every edge the scan sees is a candidate (to the scan's step)
        assert np.min(np.abs(cand - w)) <= 3e-5 * w
    # the candidates are edges to rounding: g changes sign across each
    for w in cand[(cand > 0.05) & (cand < 70.0)]:
        lo, hi = mg._band_gap(A, B, K, [w * (1 - 1e-9), w * (1 + 1e-9)])
        assert lo * hi < 0.0


@settings(max_examples=10, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow])
@given(st.integers(0, 10_000))
def test_random_loops_edge_eigenvalues_alone_find_every_band(seed):
    """With no scan (its two end points only) and the edge candidates as the only seeds,
    the bisected band edges are every sign change of g on a dense scan (a candidate need
    not be accurate: its ladder brackets the edge, the bisection makes it exact)."""
    A, B, K = random_loop(seed)
    top = mg._gain_hamiltonian_top(A, B, K)
    assume(top is not None)
    lo, hi = 1e-3 * top, top * (1 + 1e-9)
    bands = mg._band_edges(A, B, K, lo, hi, 2, mg._edge_frequencies(A, B, K))
    edges = np.array([e for a, b, ea, eb in bands for e, f in ((a, ea), (b, eb)) if f])
    ws = np.geomspace(lo, hi, 50_000)
    g = mg._band_gap(A, B, K, ws)
    k = np.nonzero(np.sign(g[:-1]) != np.sign(g[1:]))[0]
    assert edges.size == k.size
    for w0, w1 in zip(ws[k], ws[k + 1], strict=True):
        assert np.any((edges >= w0) & (edges <= w1))


def test_the_edge_eigenvalues_alone_resolve_the_narrow_band(narrow, monkeypatch):
    """No in-band seeds and a 100-point scan (its step 10 % of omega, 4 times the band's
    width at 60 rad/s): the grid-free edges still give the curves through the margin."""
    monkeypatch.setattr(mg, "_band_seeds", lambda *a, **k: [])
    c = crossing_curves_2(*narrow, BOX, BOX, n_omega=100)
    tm = delay_analysis(*narrow).delay_margin
    t, seg = min(diagonal_meetings_with_resolution(c))
    assert abs(t - tm) <= min(seg, 1e-4 * tm)  # 1e-6 tm measured, 16 points a branch
    assert np.max(residuals(*narrow, c)) < 1e-9
