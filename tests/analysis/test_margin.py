"""Exact delay margin (jacketctl.analysis.margin) against independent computations."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from jacketctl.analysis.margin import (
    Crossing,
    DelayAnalysis,
    NotStabilisingError,
    characteristic_roots,
    delay_analysis,
    delay_crossings,
    delay_margin,
    spectral_abscissa,
)
from jacketctl.io.gains import NAMED_GAINS
from jacketctl.model.presets import PRESETS

A_P, B_P, _ = PRESETS["paper"].platform.matrices()
K_SFC = np.array(NAMED_GAINS["paper-sfc"], dtype=float)


def loop_gain(A, B, K, w):
    """L(j w) by a plain linear solve, for the checks below."""
    return complex(K @ np.linalg.solve(1j * w * np.eye(A.shape[0]) - A, B))


def oscillator(zeta=0.02, k=-0.2, w0=1.0):
    """x'' + 2 zeta w0 x' + w0^2 x = k x(t - tau): position feedback, u = k x."""
    A = np.array([[0.0, 1.0], [-(w0**2), -2.0 * zeta * w0]])
    return A, np.array([0.0, 1.0]), np.array([k, 0.0])


@pytest.fixture(scope="module")
def sfc():
    return delay_analysis(A_P, B_P, K_SFC, tau_max=1.0)


# ------------------------------------------------------------------- paper SFC
def test_sfc_margin_is_a_root_pair_on_the_axis(sfc):
    tm, wc = sfc.delay_margin, sfc.crossover
    assert isinstance(sfc, DelayAnalysis) and sfc.stable_at_zero and not sfc.delay_independent
    assert tm == pytest.approx(0.0444216626224, abs=1e-9)
    assert wc == pytest.approx(29.9603299306, abs=1e-6)
    assert delay_margin(A_P, B_P, K_SFC) == tm
    roots = characteristic_roots(A_P, B_P, K_SFC, tm)
    top = roots[:2]
    assert np.all(np.abs(top.real) < 1e-6)
    assert np.allclose(sorted(top.imag), [-wc, wc], rtol=1e-9)
    # The characteristic equation itself: L(j w) e^{-j w tau} = 1.
    assert abs(loop_gain(A_P, B_P, K_SFC, wc) * np.exp(-1j * wc * tm) - 1.0) < 1e-12
    assert spectral_abscissa(A_P, B_P, K_SFC, tm - 1e-4) < 0.0
    assert spectral_abscissa(A_P, B_P, K_SFC, tm + 1e-4) > 0.0
    # Refined to 1e-9 s: the sign already flips across tm -+ 1e-9 (Re ds/dtau ~ 420 1/s^2).
    assert spectral_abscissa(A_P, B_P, K_SFC, tm - 1e-9) < 0.0
    assert spectral_abscissa(A_P, B_P, K_SFC, tm + 1e-9) > 0.0


def test_sfc_events_and_intervals(sfc):
    assert sfc.stability_intervals == ((0.0, sfc.delay_margin),)
    assert sfc.crossings[0] == Crossing(sfc.crossover, sfc.delay_margin, "destabilising")
    taus = [c.tau for c in sfc.crossings]
    assert taus == sorted(taus) and taus[-1] <= sfc.tau_max
    assert delay_crossings(A_P, B_P, K_SFC, 1.0) == sfc.crossings


def test_hamiltonian_sign_convention():
    """Imaginary eigenvalues of [[A, BB^T], [-K^T K, -A^T]] are where |L| = 1."""
    c = math.sqrt(np.linalg.norm(K_SFC) / np.linalg.norm(B_P))  # L invariant, H balanced
    B, K = B_P * c, K_SFC / c
    for sign, crossing in ((-1.0, True), (1.0, False)):
        H = np.block([[A_P, np.outer(B, B)], [sign * np.outer(K, K), -A_P.T]])
        ev = np.linalg.eigvals(H)
        imag = [z.imag for z in ev if abs(z.real) < 1e-9 * abs(z) and z.imag > 0]
        gains = [abs(loop_gain(A_P, B_P, K_SFC, w)) for w in imag]
        if crossing:
            assert gains and np.allclose(gains, 1.0, rtol=1e-9)
        else:  # the other sign: its axis eigenvalues (if any) are not gain crossings
            assert all(abs(g - 1.0) > 1e-3 for g in gains)


@pytest.mark.parametrize(
    "K", [K_SFC, K_SFC * np.array([1.4, 0.6, 1.2, 0.8, 1.1, 0.9]), K_SFC * 0.5, K_SFC * 1.5]
)
def test_crossings_against_python_control(K):
    control = pytest.importorskip("control")
    res = delay_analysis(A_P, B_P, K, tau_max=0.5)
    sys = control.ss(A_P, B_P.reshape(-1, 1), K.reshape(1, -1), 0)
    freqs = np.array(res.crossing_frequencies)
    if freqs.size:
        mag = np.asarray(control.frequency_response(sys, freqs).magnitude).ravel()
        assert np.allclose(mag, 1.0, rtol=1e-10, atol=0)
    # Dense grid: every sign change of |L| - 1 must bracket a reported frequency.
    grid = np.geomspace(1e-2, 1e4, 20001)
    mag = np.asarray(control.frequency_response(sys, grid).magnitude).ravel()
    changes = np.nonzero(np.sign(mag[:-1] - 1.0) != np.sign(mag[1:] - 1.0))[0]
    for i in changes:
        assert np.any((freqs >= grid[i]) & (freqs <= grid[i + 1])), grid[i]
    assert len(changes) == len(freqs)


def test_collocation_newton_and_tau_zero_agree():
    cl = np.linalg.eigvals(A_P + np.outer(B_P, K_SFC))
    r0 = characteristic_roots(A_P, B_P, K_SFC, 0.0)
    assert np.allclose(np.sort_complex(r0), np.sort_complex(cl), rtol=1e-12)
    # A tiny delay only moves the delay-free roots a little (the new ones are far left).
    r_small = characteristic_roots(A_P, B_P, K_SFC, 1e-7)
    assert np.allclose(np.sort_complex(r_small), np.sort_complex(cl), rtol=1e-4)
    for tau in (0.02, 0.0444, 0.1, 0.7):
        raw = characteristic_roots(A_P, B_P, K_SFC, tau, n_roots=6, refine=False)
        pol = characteristic_roots(A_P, B_P, K_SFC, tau, n_roots=6, refine=True)
        assert np.allclose(raw, pol, rtol=1e-8, atol=1e-8)
        # Refined roots make sI - A - BK e^{-s tau} singular to working precision.
        for s in pol:
            M = s * np.eye(6) - A_P - np.outer(B_P, K_SFC) * np.exp(-s * tau)
            sv = np.linalg.svd(M, compute_uv=False)
            assert sv[-1] < 1e-12 * sv[0]
    fixed = characteristic_roots(A_P, B_P, K_SFC, 0.1, n_nodes=40, refine=False)
    assert np.allclose(fixed, characteristic_roots(A_P, B_P, K_SFC, 0.1), rtol=1e-8)


# ------------------------------------------------------------- analytic cases
@pytest.mark.parametrize("a, b", [(1.0, -2.0), (0.3, -5.0), (2.0, -2.5), (1e-3, -1.0)])
def test_scalar_margin_closed_form(a, b):
    """x' = -a x + b x(t - tau), b < -a < 0: tau_m = arccos(a / b) / sqrt(b^2 - a^2).

    From j w = -a + b e^{-j w tau}: |b| = |a + j w| gives w, cos(w tau) = a / b.
    """
    w = math.sqrt(b * b - a * a)
    tm = math.acos(a / b) / w
    res = delay_analysis([[-a]], [1.0], [b], tau_max=1.0)
    assert res.delay_margin == pytest.approx(tm, abs=1e-9)
    assert res.crossover == pytest.approx(w, rel=1e-12)
    assert all(c.direction == "destabilising" for c in res.crossings)
    assert delay_margin([[-a]], [1.0], [b]) == pytest.approx(tm, abs=1e-9)


def test_pure_delay_integrator_root():
    """x' = -b x(t - tau) (a = 0): roots +-j b at tau = pi / (2 b).

    A = 0 is on the imaginary axis, which the L(s) factorisation excludes, so the
    closed form is checked on the roots and on the a -> 0 limit of the margin.
    """
    b = 3.0
    tm = math.pi / (2 * b)
    r = characteristic_roots([[0.0]], [1.0], [-b], tm, n_roots=2)
    assert np.allclose(r, [3j, -3j], atol=1e-10)
    with pytest.raises(ValueError, match="imaginary axis"):
        delay_analysis([[0.0]], [1.0], [-b])
    assert delay_margin([[-1e-9]], [1.0], [-b]) == pytest.approx(tm, abs=1e-9)


@pytest.mark.parametrize("a, b", [(2.0, 1.0), (2.0, -1.9), (1.0, 0.0)])
def test_scalar_delay_independent(a, b):
    res = delay_analysis([[-a]], [1.0], [b])
    assert res.delay_margin is None and res.crossover is None and res.delay_independent
    assert res.crossing_frequencies == () and res.crossings == ()
    assert res.stability_intervals == ((0.0, 1.0),)
    assert delay_margin([[-a]], [1.0], [b]) is None


def test_scalar_unstable_for_every_delay():
    """b > a: a real root b - a > 0 at tau = 0 that cannot cross s = 0 (L(0) != 1)."""
    res = delay_analysis([[-1.0]], [1.0], [2.0], tau_max=5.0)
    assert not res.stable_at_zero and res.unstable_at_zero == 1
    assert res.delay_margin == 0.0 and res.stability_intervals == ()
    assert res.crossings and all(c.direction == "destabilising" for c in res.crossings)


def test_root_at_zero_for_every_delay():
    """L(0) = 1: s = 0 is a root for every tau, never stable."""
    res = delay_analysis([[-1.0]], [1.0], [1.0])
    assert not res.stable_at_zero and res.stability_intervals == () and res.delay_margin == 0.0


def test_oscillator_stability_switches():
    A, B, K = oscillator(zeta=0.02, k=-0.2)
    res = delay_analysis(A, B, K, tau_max=20.0)
    dirs = {c.direction for c in res.crossings}
    assert dirs == {"destabilising", "stabilising"}
    assert len(res.crossing_frequencies) == 2
    iv = res.stability_intervals
    assert len(iv) == 4 and iv[0][0] == 0.0 and iv[0][1] == res.delay_margin
    # Crossing frequencies in closed form: (w0^2 - w^2)^2 + (2 zeta w)^2 = k^2.
    p = np.roots([1.0, -(2.0 - 4 * 0.02**2), 1.0 - 0.2**2])
    assert np.allclose(sorted(np.sqrt(p.real)), res.crossing_frequencies, rtol=1e-12)
    for a, b in iv:
        assert spectral_abscissa(A, B, K, 0.5 * (a + b)) < 0.0
    gaps = [(iv[i][1], iv[i + 1][0]) for i in range(len(iv) - 1)]
    for a, b in gaps:
        assert spectral_abscissa(A, B, K, 0.5 * (a + b)) > 0.0
    for c in res.crossings[:6]:
        lo = spectral_abscissa(A, B, K, c.tau - 1e-3)
        hi = spectral_abscissa(A, B, K, c.tau + 1e-3)
        if c.direction == "destabilising" and lo < 0:
            assert hi > 0
        if c.direction == "stabilising" and hi < 0:
            assert lo > 0


def test_near_tangential_oscillator():
    """Peak |L| = 1.00125: two close crossings, many short switches, none lost."""
    A, B, K = oscillator(zeta=0.05, k=-0.1)
    res = delay_analysis(A, B, K, tau_max=30.0)
    w = res.crossing_frequencies
    assert len(w) == 2 and w[1] - w[0] < 0.1
    for x in w:
        assert abs(loop_gain(A, B, K, x)) == pytest.approx(1.0, rel=1e-12)
    for a, b in res.stability_intervals:
        assert spectral_abscissa(A, B, K, 0.5 * (a + b)) < 0.0


# ------------------------------------------------------------------- property
@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(st.floats(0.5, 1.5), min_size=6, max_size=6))
def test_random_gains_near_sfc(factors):
    K = K_SFC * np.array(factors)
    assume(np.max(np.linalg.eigvals(A_P + np.outer(B_P, K)).real) < 0)
    res = delay_analysis(A_P, B_P, K, tau_max=0.3)
    tm, wc = res.delay_margin, res.crossover
    if tm is not None:
        # Simple event: one pair crosses near tm, and transversally (|L| has a slope).
        near = [c for c in res.crossings if abs(c.tau - tm) < 2e-3 * tm]
        slope = abs(loop_gain(A_P, B_P, K, wc * (1 + 1e-4))) - abs(
            loop_gain(A_P, B_P, K, wc * (1 - 1e-4))
        )
        if len(near) == 1 and slope < -1e-6:
            assert spectral_abscissa(A_P, B_P, K, tm * (1 - 1e-3)) < 0.0
            assert spectral_abscissa(A_P, B_P, K, tm * (1 + 1e-3)) > 0.0
    for a, b in res.stability_intervals:
        assert spectral_abscissa(A_P, B_P, K, 0.5 * (a + b)) < 0.0


# ---------------------------------------------------------------------- errors
def test_not_stabilising():
    with pytest.raises(NotStabilisingError, match="spectral abscissa") as ei:
        delay_margin(A_P, B_P, -K_SFC)
    assert "\n" not in str(ei.value)
    assert isinstance(ei.value, ValueError)
    res = delay_analysis(A_P, B_P, -K_SFC)
    assert not res.stable_at_zero and res.unstable_at_zero > 0 and res.delay_margin == 0.0


@pytest.mark.parametrize(
    "args",
    [
        (np.zeros((6, 5)), B_P, K_SFC),
        (A_P, B_P[:5], K_SFC),
        (A_P, B_P, K_SFC[:5]),
        (A_P, np.ones((6, 2)), K_SFC),
        (A_P, B_P, np.r_[K_SFC[:5], np.nan]),
        (np.full((6, 6), np.inf), B_P, K_SFC),
        ([["a"]], [1.0], [1.0]),
    ],
)
def test_bad_shapes(args):
    for f in (delay_margin, delay_analysis):
        with pytest.raises(ValueError) as ei:
            f(*args)
        assert "\n" not in str(ei.value)
    with pytest.raises(ValueError):
        characteristic_roots(*args, 0.1)


def test_bad_delays():
    with pytest.raises(ValueError, match="tau"):
        characteristic_roots(A_P, B_P, K_SFC, -0.1)
    with pytest.raises(ValueError, match="tau"):
        spectral_abscissa(A_P, B_P, K_SFC, math.nan)
    with pytest.raises(ValueError, match="tau_max"):
        delay_analysis(A_P, B_P, K_SFC, tau_max=0.0)
    with pytest.raises(ValueError, match="n_roots"):
        characteristic_roots(A_P, B_P, K_SFC, 0.1, n_roots=0)
    with pytest.raises(ValueError, match="n_nodes"):
        characteristic_roots(A_P, B_P, K_SFC, 0.1, n_nodes=1)
    undamped = np.array([[0.0, 1.0], [-1.0, 0.0]])
    with pytest.raises(ValueError, match="imaginary axis"):
        delay_analysis(undamped, [0.0, 1.0], [-0.1, -0.1])


def test_too_many_crossings_to_list_are_counted_not_listed():
    """A gain far too strong for the plant crosses over at ~1e7 rad/s: listing its root
    crossings up to 1 s would take ~4e6 events (a gain for mT = 1e-100 kg: 1e103). They are
    counted in closed form and listed up to MAX_CROSSINGS, promptly."""
    from jacketctl.analysis.margin import (
        MAX_CROSSINGS,
        NotStabilisingError,
        delay_analysis,
        delay_margin,
    )

    K = 1e6 * K_SFC
    res = delay_analysis(A_P, B_P, K, tau_max=1.0)
    assert res.stable_at_zero
    assert len(res.crossings) == MAX_CROSSINGS < res.crossings_total
    assert res.crossings_total > 1e6
    small = delay_analysis(A_P, B_P, K, tau_max=1e-4)  # a window that is listed in full
    assert len(small.crossings) == small.crossings_total
    assert small.crossings == res.crossings[: len(small.crossings)]
    # an unstable delay-free loop has no margin, and says so
    with pytest.raises(NotStabilisingError, match="not Hurwitz"):
        delay_margin(A_P, B_P, np.array([0, 0, 0, 0, 0, 1e9]))


@pytest.mark.parametrize("tau", [1e-300, 1e-50, 1e-12, 1e-9])
def test_roots_at_tiny_delays_are_the_perturbed_eigenvalues(tau):
    """Collocation's generator has entries ~ 1/tau: at tiny delays it gave spurious roots
    (+2.88 1/s at 1e-12 s for a loop whose rightmost root is -1.17). The rightmost roots are
    eig(A + BK) moved by O(tau), and roots of the characteristic equation."""
    from jacketctl.analysis.margin import characteristic_roots, loop_stability

    r = characteristic_roots(A_P, B_P, K_SFC, tau, n_roots=4)
    ev = characteristic_roots(A_P, B_P, K_SFC, 0.0, n_roots=4)
    assert np.allclose(r, ev, rtol=0, atol=1e-6)
    A1 = np.outer(B_P, K_SFC)
    for s in r:
        M = s * np.eye(6) - A_P - A1 * np.exp(-s * tau)
        assert abs(np.linalg.det(M)) <= 1e-9 * abs(np.linalg.det(s * np.eye(6) - A_P)) + 1e-9
    ls = loop_stability(A_P, B_P, K_SFC, tau)
    assert ls.stable and ls.rightmost_root is None or ls.rightmost_root.real < 0
