"""Exact delay analysis with m inputs (jacketctl.analysis.margin) against independent
computations: collocation roots, the Chen-Gu-Nett pencil, SISO reductions."""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.linalg as sla
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from jacketctl.analysis import margin as mg
from jacketctl.analysis.margin import (
    characteristic_roots,
    characteristic_roots_delays,
    crossing_curves_2,
    delay_analysis,
    delay_margin,
    loop_at_a_time_margins,
    loop_stability,
    loop_stability_delays,
    spectral_abscissa,
    spectral_abscissa_delays,
    stability_map,
)

SLOW = settings(max_examples=12, deadline=None, derandomize=True,
                suppress_health_check=[HealthCheck.too_slow])
SLOWER = settings(max_examples=5, deadline=None, derandomize=True,
                  suppress_health_check=[HealthCheck.too_slow])


def oscillator(zeta, k, w0):
    """x'' + 2 zeta w0 x' + w0^2 x = k x(t - tau): one channel with a finite margin."""
    A = np.array([[0.0, 1.0], [-(w0**2), -2.0 * zeta * w0]])
    return A, np.array([0.0, 1.0]), np.array([k, 0.0])


def decoupled(p1=(0.02, -0.2, 1.0), p2=(0.05, -0.5, 1.7)):
    """Block-diagonal 2-channel plant of two oscillators; also the SISO parts."""
    (A1, b1, k1), (A2, b2, k2) = oscillator(*p1), oscillator(*p2)
    A = sla.block_diag(A1, A2)
    B = sla.block_diag(b1[:, None], b2[:, None])
    K = sla.block_diag(k1[None, :], k2[None, :])
    return (A, B, K), ((A1, b1, k1), (A2, b2, k2))


def random_loop(seed: int, n: int | None = None, m: int | None = None):
    """A random stabilising MIMO loop: LQR gain of a random plant, scaled up so that the
    delay margin is short (a few crossings in [0, 3 s])."""
    rng = np.random.default_rng(seed)
    n = n or int(rng.integers(3, 6))
    m = m or int(rng.integers(2, 4))
    while True:
        A = rng.normal(size=(n, n))
        A -= (np.max(np.linalg.eigvals(A).real) - rng.uniform(-0.5, 0.5)) * np.eye(n)
        if np.min(np.abs(np.linalg.eigvals(A).real)) < 1e-2:
            continue
        B = rng.normal(size=(n, m))
        P = sla.solve_continuous_are(A, B, np.eye(n), np.eye(m))
        K = -rng.uniform(1.0, 3.0) * (B.T @ P)
        if np.max(np.linalg.eigvals(A + B @ K).real) < -1e-3:
            return A, B, K


def cgn_crossings(A, A1):
    """(omega, tau mod 2 pi / omega) of every imaginary-axis root, by the Chen-Gu-Nett
    pencil: s = j w is a root at z = e^{-j w tau} iff j w in eig(A + z A1) and -j w in
    eig(A + A1 / z), i.e. det(z^2 (A1 (x) I) + z (A (x) I + I (x) A) + I (x) A1) = 0 with
    |z| = 1 (Chen, Gu & Nett, Syst. Control Lett. 26 (1995) 107-117)."""
    n = A.shape[0]
    eye = np.eye(n)
    C2, C1, C0 = np.kron(A1, eye), np.kron(A, eye) + np.kron(eye, A), np.kron(eye, A1)
    N = n * n
    Lm = np.block([[np.zeros((N, N)), np.eye(N)], [-C0, -C1]])
    Rm = np.block([[np.eye(N), np.zeros((N, N))], [np.zeros((N, N)), C2]])
    zs = sla.eigvals(Lm, Rm)
    out = []
    for z in zs[np.isfinite(zs)]:
        if abs(abs(z) - 1.0) > 1e-6:
            continue
        z = z / abs(z)
        for s in np.linalg.eigvals(A + z * A1):
            if abs(s.real) < 1e-7 * (1 + abs(s)) and s.imag > 1e-9:
                w = s.imag
                out.append((w, ((-np.angle(z)) % (2 * math.pi)) / w))
    return out


def first_events(res):
    """(omega, tau mod period) of each crossing stream of a DelayAnalysis."""
    return [(c.omega, c.tau % (2 * math.pi / c.omega)) for c in res.crossings]


def match(a, b, tol):
    """Every pair in a is within tol (relative) of one in b."""
    return all(any(abs(w - v) <= tol * v and abs(t - u) <= tol * max(u, 1e-3)
                   for v, u in b) for w, t in a)


# ----------------------------------------------------------------- common delay
def test_kron_matrix_is_the_siso_hamiltonian_for_one_input():
    (A, b, k), _ = oscillator(0.02, -0.2, 1.0), None
    ev = np.sort_complex(np.linalg.eigvals(mg._kron_matrix(A, b[:, None], k[None, :])))
    H = np.block([[A, np.outer(b, b)], [-np.outer(k, k), -A.T]])
    assert np.allclose(ev, np.sort_complex(np.linalg.eigvals(H)), atol=1e-10)


@SLOW
@given(st.integers(0, 2**31 - 1))
def test_kron_axis_eigenvalues_are_unit_products_of_branches(seed):
    A, B, K = random_loop(seed)
    ev = np.linalg.eigvals(mg._kron_matrix(A, B, K))
    axis = ev[(np.abs(ev.real) < 1e-8 * (1 + np.abs(ev))) & (ev.imag > 1e-9)]
    for z in axis:
        lam = np.linalg.eigvals(K @ np.linalg.solve(z * np.eye(A.shape[0]) - A, B))
        prods = lam[:, None] * np.conj(lam[None, :])
        assert np.min(np.abs(prods - 1.0)) < 1e-6
    # ... and every unit-modulus branch of a reported crossing is one of them.
    res = delay_analysis(A, B, K, tau_max=3.0)
    for w in res.crossing_frequencies:
        assert np.min(np.abs(axis.imag - w)) < 1e-6 * w if axis.size else False


@SLOWER
@given(st.integers(0, 2**31 - 1))
def test_every_crossing_is_a_collocation_root_and_matches_cgn(seed):
    A, B, K = random_loop(seed)
    res = delay_analysis(A, B, K, tau_max=3.0)
    assert res.stable_at_zero
    if not res.crossing_frequencies:  # delay-independent: the pencil agrees
        assert res.delay_margin is None and cgn_crossings(A, B @ K) == []
        return
    for i, c in enumerate(res.crossings[:5]):
        # At most 2 i roots are in Re > 0 before the i-th event: ask for enough.
        roots = characteristic_roots(A, B, K, c.tau, n_roots=12 + 2 * i)
        assert np.min(np.abs(roots - 1j * c.omega)) < 1e-8 * max(1.0, c.omega)
    # The independent pencil finds the same streams (both directions); tau_max covers
    # one period of every frequency, so each stream has its first event listed.
    full = delay_analysis(A, B, K, tau_max=1.01 * 2 * math.pi / min(res.crossing_frequencies))
    ours = first_events(full)
    cgn = cgn_crossings(A, B @ K)
    assert match(ours, cgn, 1e-6) and match(cgn, ours, 1e-6)


@SLOWER
@given(st.integers(0, 2**31 - 1))
def test_spectral_abscissa_changes_sign_at_the_margin_and_intervals(seed):
    A, B, K = random_loop(seed)
    res = delay_analysis(A, B, K, tau_max=3.0)
    tm = res.delay_margin
    assume(tm is not None)
    assert spectral_abscissa(A, B, K, tm * (1 - 1e-4)) < 0 < \
        spectral_abscissa(A, B, K, tm * (1 + 1e-4))
    # Directions: the root at +-j w moves right iff the crossing is destabilising.
    for i, c in enumerate(res.crossings[:4]):
        r = characteristic_roots(A, B, K, c.tau * (1 + 1e-6), n_roots=12 + 2 * i)
        near = r[np.argmin(np.abs(r - 1j * c.omega))]
        assert (near.real > 0) == (c.direction == "destabilising")
    # Stability intervals: stable inside, unstable between them.
    edges = [0.0] + [x for iv in res.stability_intervals for x in iv] + [3.0]
    for a, b in zip(edges[:-1], edges[1:], strict=True):
        if b - a < 1e-6:
            continue
        mid = 0.5 * (a + b)
        inside = any(lo <= mid < hi for lo, hi in res.stability_intervals)
        assert (spectral_abscissa(A, B, K, mid) < 0) == inside
        assert loop_stability(A, B, K, mid, root=False).stable == inside


def test_block_diagonal_margin_is_the_smaller_siso_margin():
    (A, B, K), siso = decoupled()
    ms = [delay_analysis(*s, tau_max=5.0) for s in siso]
    res = delay_analysis(A, B, K, tau_max=5.0)
    assert res.delay_margin == pytest.approx(min(r.delay_margin for r in ms), rel=1e-12)
    both = sorted(ms[0].crossing_frequencies + ms[1].crossing_frequencies)
    assert np.allclose(res.crossing_frequencies, both, rtol=1e-12)
    siso_events = sorted((c.tau, c.omega, c.direction) for r in ms for c in r.crossings)
    ours = [(c.tau, c.omega, c.direction) for c in res.crossings]
    assert len(ours) == len(siso_events)
    for x, y in zip(ours, siso_events, strict=True):
        assert x[0] == pytest.approx(y[0], rel=1e-10) and x[2] == y[2]
    # Intervals: the intersection of the two SISO stability sets.
    for t in np.linspace(0.01, 5.0, 60):
        both_stable = all(any(a <= t < b for a, b in r.stability_intervals) for r in ms)
        assert any(a <= t < b for a, b in res.stability_intervals) == both_stable


@settings(max_examples=20, deadline=None, derandomize=True)
@given(st.tuples(st.floats(0.01, 0.2), st.floats(-0.9, -0.05), st.floats(0.3, 3.0)),
       st.tuples(st.floats(0.01, 0.2), st.floats(-0.9, -0.05), st.floats(0.3, 3.0)))
def test_block_diagonal_margin_random_channels(p1, p2):
    (A, B, K), siso = decoupled(p1, p2)
    want = [delay_analysis(*s, tau_max=1.0).delay_margin for s in siso]
    got = delay_analysis(A, B, K, tau_max=1.0).delay_margin
    finite = [v for v in want if v is not None]
    if not finite:
        assert got is None
    else:
        assert got == pytest.approx(min(finite), rel=1e-10)


def test_identical_channels_cross_twice():
    """Two identical channels: eig L(j w) is double, each copy is a crossing stream (4
    roots on the axis at once), and the intervals are the SISO ones."""
    p = (0.02, -0.2, 1.0)
    (A, B, K), (s1, _) = decoupled(p, p)
    rng = np.random.default_rng(5)
    S = rng.normal(size=(2, 2)) + 2 * np.eye(2)
    T = rng.normal(size=(4, 4)) + 3 * np.eye(4)
    Ti = np.linalg.inv(T)
    one = delay_analysis(*s1, tau_max=10.0)
    for Ax, Bx, Kx in ((A, B, K), (T @ A @ Ti, T @ B @ S, np.linalg.solve(S, K) @ Ti)):
        res = delay_analysis(Ax, Bx, Kx, tau_max=10.0)
        assert res.crossings_total == 2 * one.crossings_total
        assert np.allclose(res.stability_intervals, one.stability_intervals, rtol=1e-12)
        assert res.delay_margin == pytest.approx(one.delay_margin, rel=1e-12)


@settings(max_examples=15, deadline=None, derandomize=True)
@given(st.integers(0, 2**31 - 1))
def test_margin_invariant_under_state_and_input_coordinates(seed):
    """B -> T B S, K -> S^-1 K T^-1, A -> T A T^-1 keep eig L(s): the coupled loop has
    the decoupled one's margin although L(s) is full."""
    rng = np.random.default_rng(seed)
    (A, B, K), siso = decoupled()
    T = rng.normal(size=(4, 4)) + 3 * np.eye(4)
    S = rng.normal(size=(2, 2)) + 2 * np.eye(2)
    Ti = np.linalg.inv(T)
    A2, B2, K2 = T @ A @ Ti, T @ B @ S, np.linalg.solve(S, K) @ Ti
    want = min(delay_margin(*s) for s in siso)
    assert delay_margin(A2, B2, K2) == pytest.approx(want, rel=1e-9)


def test_root_at_zero_is_never_stable():
    (A, B, K), _ = decoupled()
    # Make det(I - L(0)) = 0: channel 1's static gain -> 1 (k x = w0^2 x cancels).
    K = K.copy()
    K[1, 2] = 1.7**2
    res = delay_analysis(A, B, K, tau_max=1.0)
    assert not res.stable_at_zero and res.stability_intervals == ()
    assert abs(np.linalg.det(A + B @ K)) < 1e-12


def test_shapes_and_errors():
    (A, B, K), ((A1, b1, k1), _) = decoupled()
    with pytest.raises(ValueError, match="K must have shape"):
        delay_analysis(A, B, K.T)
    with pytest.raises(ValueError, match="B must have shape"):
        delay_analysis(A, B[:3], K)
    with pytest.raises(ValueError, match="finite"):
        delay_analysis(A, B, K * np.nan)
    # m = 1 as (n, 1)/(1, n) is the SISO path, bit for bit.
    r1 = delay_analysis(A1, b1, k1)
    r2 = delay_analysis(A1, b1[:, None], k1[None, :])
    assert r1 == r2


# ---------------------------------------------------------- one delay per channel
@SLOW
@given(st.integers(0, 2**31 - 1), st.floats(0.01, 1.5))
def test_equal_delays_reproduce_the_common_delay_roots(seed, tau):
    A, B, K = random_loop(seed)
    r1 = characteristic_roots(A, B, K, tau, n_roots=6)
    r2 = characteristic_roots_delays(A, B, K, np.full(B.shape[1], tau), n_roots=6)
    assert np.allclose(r1[:4], r2[:4], rtol=1e-8, atol=1e-10)


@SLOW
@given(st.integers(0, 2**31 - 1), st.floats(0.01, 1.0), st.floats(0.01, 1.0))
def test_distinct_delays_roots_solve_the_characteristic_equation(seed, t1, t2):
    A, B, K = random_loop(seed, m=2)
    roots = characteristic_roots_delays(A, B, K, [t1, t2], n_roots=6)
    n = A.shape[0]
    for s in roots:
        M = s * np.eye(n) - A - sum(np.outer(B[:, i], K[i]) * np.exp(-s * t)
                                    for i, t in enumerate((t1, t2)))
        smin = np.linalg.svd(M, compute_uv=False)[-1]
        assert smin < 1e-9 * (1 + abs(s) + np.linalg.norm(A) + np.linalg.norm(B @ K))


def test_siso_reductions_of_the_delay_vector():
    (A, B, K), ((A1, b1, k1), (A2, b2, k2)) = decoupled()
    # Decoupled: the roots at (t1, t2) are the union of the two SISO roots.
    t1, t2 = 0.37, 1.1
    r = characteristic_roots_delays(A, B, K, [t1, t2], n_roots=4)
    s1 = characteristic_roots(A1, b1, k1, t1, n_roots=4)
    s2 = characteristic_roots(A2, b2, k2, t2, n_roots=4)
    union = np.concatenate([s1, s2])
    for z in r:
        assert np.min(np.abs(union - z)) < 1e-9
    # One channel split in two halves with equal delays = the SISO loop.
    B2 = np.column_stack([b1, b1])
    K2 = np.vstack([k1 / 2, k1 / 2])
    assert np.allclose(characteristic_roots_delays(A1, B2, K2, [t1, t1], n_roots=4),
                       characteristic_roots(A1, b1, k1, t1, n_roots=4), atol=1e-10)
    # The splice interpolates a delay between nodes: (t1, t1 / 3) differs from (t1, t1).
    d = characteristic_roots_delays(A1, B2, K2, [t1, t1 / 3], n_roots=2)
    assert not np.allclose(d, characteristic_roots(A1, b1, k1, t1, n_roots=2))
    # ... and equals the exact 2-delay scalar root (Newton from it stays put).
    s = d[0]
    f = s * s + 2 * 0.02 * s + 1 + 0.1 * (np.exp(-s * t1) + np.exp(-s * t1 / 3))
    assert abs(f) < 1e-10


def test_loop_stability_delays_flags_the_decoupled_margins():
    (A, B, K), siso = decoupled()
    m1, m2 = (delay_margin(*s) for s in siso)
    assert loop_stability_delays(A, B, K, [m1 * 0.999, m2 * 0.999]).stable is True
    assert loop_stability_delays(A, B, K, [m1 * 1.001, 0.0]).stable is False
    assert loop_stability_delays(A, B, K, [0.0, m2 * 1.001]).stable is False
    assert spectral_abscissa_delays(A, B, K, [m1 * 0.999, m2 * 0.999]) < 0


def test_loop_at_a_time_and_simultaneous():
    (A, B, K), siso = decoupled()
    lat = loop_at_a_time_margins(A, B, K)
    assert lat.channel_margins == pytest.approx([delay_margin(*s) for s in siso], rel=1e-12)
    assert lat.difference == pytest.approx(0.0, abs=1e-12)
    # A coupled loop: the channel margins are where the delay-vector loop loses stability
    # along each axis (others delay-free), checked by collocation.
    A, B, K = random_loop(7, n=4, m=2)
    lat = loop_at_a_time_margins(A, B, K)
    assert lat.simultaneous_margin == pytest.approx(delay_margin(A, B, K), rel=1e-14)
    for i, mi in enumerate(lat.channel_margins):
        for f, sign in ((1 - 1e-4, -1), (1 + 1e-4, 1)):
            t = np.zeros(2)
            t[i] = mi * f
            assert np.sign(spectral_abscissa_delays(A, B, K, t)) == sign
    assert lat.difference == pytest.approx(min(lat.channel_margins)
                                           - lat.simultaneous_margin, rel=1e-12)


def test_stability_map_and_crossing_curves():
    A, B, K = random_loop(3, n=4, m=2)
    tm = delay_margin(A, B, K)
    g = np.linspace(0.0, 1.9 * tm, 5)  # off the margin itself (abscissa 0 there)
    sm = stability_map(A, B, K, g, g, n_nodes=40)
    assert sm.common_margin == pytest.approx(tm, rel=1e-14)
    assert sm.abscissa.shape == (5, 5)
    # The diagonal: stable below the common margin, unstable above it.
    diag = np.diag(sm.abscissa)
    assert np.all((diag < 0) == (g < tm))
    # Every curve point is a root pair at +-j w (collocation, an independent method).
    pts = sm.curves[~np.isnan(sm.curves[:, 0])]
    assert pts.shape[0] > 20
    for row in pts[:: max(1, pts.shape[0] // 12)]:
        r = characteristic_roots_delays(A, B, K, row[:2], n_roots=12)
        assert np.min(np.abs(r - 1j * row[2])) < 1e-8 * max(1.0, row[2])
    # The curves cross the line tau1 = tau2 at the exact common margin.
    d = pts[:, 0] - pts[:, 1]
    i = np.nonzero(np.sign(d[:-1]) != np.sign(d[1:]))[0]
    taus = [pts[j, 0] + (pts[j + 1, 0] - pts[j, 0]) * d[j] / (d[j] - d[j + 1]) for j in i
            if abs(pts[j, 2] - pts[j + 1, 2]) < 0.01 * pts[j, 2]]
    assert min(abs(t - tm) for t in taus) < 1e-3 * tm
    with pytest.raises(ValueError, match="m = 2"):
        crossing_curves_2(A, B[:, :1], K[:1], 1.0, 1.0)


def test_root_at_zero_found_when_rounding_hides_it():
    """det(I - L(0)) = 0 (a root at s = 0 for every tau) although eig(A + BK) rounds the
    zero eigenvalue to Re < 0: the loop is still never stable."""
    (A, B, K), _ = decoupled()
    K = K.copy()
    K[1, 2] = 1.7**2
    for seed in range(200):
        T = np.random.default_rng(seed).normal(size=(4, 4)) + 3 * np.eye(4)
        Ti = np.linalg.inv(T)
        A2, B2, K2 = T @ A @ Ti, T @ B, K @ Ti
        if np.max(np.linalg.eigvals(A2 + B2 @ K2).real) < 0.0:
            break
    else:
        pytest.skip("no rounding to Re < 0 found")
    res = delay_analysis(A2, B2, K2, tau_max=1.0)
    assert not res.stable_at_zero and res.unstable_at_zero >= 1
    assert res.stability_intervals == () and res.delay_margin == 0.0


@settings(max_examples=6, deadline=None, derandomize=True)
@given(st.integers(0, 2**31 - 1), st.floats(0.05, 1.0), st.floats(0.05, 1.0))
def test_multi_delay_collocation_converges_and_newton_polishes(seed, t1, t2):
    A, B, K = random_loop(seed, m=2)
    n = A.shape[0]

    def resid(s):
        M = s * np.eye(n) - A - sum(np.outer(B[:, i], K[i]) * np.exp(-s * t)
                                    for i, t in enumerate((t1, t2)))
        return np.linalg.svd(M, compute_uv=False)[-1] / (1 + abs(s) + np.linalg.norm(A))

    # Unrefined collocation (interpolated splice) converges to the refined roots ...
    raw = characteristic_roots_delays(A, B, K, [t1, t2], n_roots=4, n_nodes=48,
                                      refine=False)
    ref = characteristic_roots_delays(A, B, K, [t1, t2], n_roots=4)
    assert np.allclose(raw, ref, rtol=1e-8, atol=1e-8)
    # ... and Newton polishes a coarse collocation to machine precision.
    polished = characteristic_roots_delays(A, B, K, [t1, t2], n_roots=2, n_nodes=10)
    assert max(resid(s) for s in polished) < 1e-13


def test_loop_stability_mimo_root_and_flag():
    (A, B, K), siso = decoupled()
    tm = min(delay_margin(*s) for s in siso)
    below, above = loop_stability(A, B, K, 0.9 * tm), loop_stability(A, B, K, 1.1 * tm)
    assert below.stable and not above.stable
    assert below.delay_margin == pytest.approx(tm, rel=1e-12)
    assert below.rightmost_root.real < 0 < above.rightmost_root.real
    # The rightmost root is the rightmost of the two SISO loops' (decoupled).
    both = [characteristic_roots(*s, 1.1 * tm, n_roots=1)[0] for s in siso]
    assert above.rightmost_root == pytest.approx(max(both, key=lambda z: z.real), rel=1e-9)


def test_unrefined_genuine_candidate_is_refused(monkeypatch):
    """A candidate with a branch at unit modulus that Newton cannot refine is an error,
    not a silently dropped crossing."""
    (A, B, K), _ = decoupled()
    monkeypatch.setattr(mg, "_newton_branch", lambda *a: None)
    with pytest.raises(ValueError, match="could not refine"):
        delay_analysis(A, B, K)
