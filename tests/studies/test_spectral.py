"""Spectral sea-state analysis (jacketctl.studies.spectral): its pieces against hand formulas,
and the whole against a Monte Carlo of the nonlinear time-domain model."""

from __future__ import annotations

import math

import numpy as np
import pytest

from jacketctl.io.gains import parse_gain
from jacketctl.model.forces import IrregularWave, MorisonWave
from jacketctl.model.presets import get_preset, resolve_platform
from jacketctl.model.seas import SeaState
from jacketctl.simulation.kernel import simulate
from jacketctl.studies.spectral import (
    SpectralError,
    closed_loop_frf,
    davenport_peak_factor,
    gaussian_drag,
    spectral_analysis,
)

PLAT = resolve_platform("paper")
BASE = get_preset("paper").wave_force(PLAT)
K = parse_gain("paper-sfc", 6)
TAU = 0.03  # 0.68 x the exact delay margin 0.0444 s of paper-sfc


@pytest.mark.parametrize("m", [0.0, 0.3, -0.7, 2.0])
@pytest.mark.parametrize("sigma", [0.2, 1.0])
def test_gaussian_drag_against_quadrature(m, sigma):
    # plain trapezoid on a fine grid (|v| has a kink: Gauss-Hermite converges slowly)
    x = np.linspace(-12.0, 12.0, 400001)
    wts = np.exp(-0.5 * x * x) / math.sqrt(2.0 * math.pi) * (x[1] - x[0])
    v = m + sigma * x
    mean, coef = gaussian_drag(m, np.array([sigma]))
    assert mean[0] == pytest.approx(np.sum(wts * np.abs(v) * v), rel=1e-6, abs=1e-12)
    assert coef[0] == pytest.approx(np.sum(wts * 2.0 * np.abs(v)), rel=1e-6)
    # the least-squares linear fit of |v| v in v (Stein: its slope is E[2|v|])
    slope = np.sum(wts * np.abs(v) * v * (v - m)) / sigma**2
    assert coef[0] == pytest.approx(slope, rel=1e-6)


def test_gaussian_drag_limits():
    assert gaussian_drag(0.0, np.array([1.5]))[1][0] == pytest.approx(math.sqrt(8 / math.pi) * 1.5)
    mean, coef = gaussian_drag(-0.8, np.array([0.0]))
    assert mean[0] == pytest.approx(-0.64) and coef[0] == pytest.approx(1.6)


def test_frf_scalar_closed_form():
    a, b, k, tau = -0.3, 2.0, -1.5, 0.4
    w = np.linspace(0.0, 10.0, 50)
    H = closed_loop_frf([[a]], [b], [k], tau, [[1.0]], w)[:, 0, 0]
    np.testing.assert_allclose(H, 1.0 / (1j * w - a - b * k * np.exp(-1j * w * tau)), rtol=1e-13)


def test_davenport():
    assert davenport_peak_factor(1000.0) == pytest.approx(
        math.sqrt(2 * math.log(1000.0)) + 0.5772156649 / math.sqrt(2 * math.log(1000.0)))
    assert davenport_peak_factor(0.5) == 0.0


def test_result_keys_and_consistency():
    r = spectral_analysis(PLAT, K, TAU, SeaState("jonswap", 4.0, 9.0), BASE, duration=10800.0)
    d = r.to_dict()
    for key in ("sea", "iterations", "converged", "std", "significant", "expected_max"):
        assert key in d
    assert d["converged"] and d["iterations"] >= 2
    assert r.significant["floors_sig_pp"][0] == pytest.approx(4.0 * r.std["floors"][0])
    assert r.expected_max["floors"][0] > 3.0 * r.std["floors"][0]
    # the reported std is the integral of the reported spectrum
    assert math.sqrt(np.trapezoid(r.spectra["floors"][:, 0], r.omega)) == pytest.approx(
        r.std["floors"][0], rel=1e-12)
    # the Borgman damping is a positive-definite drag damping matrix
    assert np.all(np.linalg.eigvalsh(0.5 * (r.damping + r.damping.T)) > 0.0)


def test_unstable_and_non_converging_refused():
    sea = SeaState("jonswap", 4.0, 9.0)
    with pytest.raises(SpectralError, match="unstable"):
        spectral_analysis(PLAT, K, 0.06, sea, BASE)
    with pytest.raises(SpectralError, match="did not converge"):
        spectral_analysis(PLAT, K, TAU, sea, BASE, max_iter=1)


def test_static_offset_of_the_current_against_the_time_domain():
    base = MorisonWave.for_platform(PLAT, current=1.0)
    sea = SeaState("jonswap", 1e-3, 9.0)  # waves negligible: the current's drag remains
    r = spectral_analysis(PLAT, K, TAU, sea, base)
    A, B, D = PLAT.matrices()
    run = simulate(A, B, D, K, TAU, duration=150.0, force=IrregularWave(sea, base))
    Cf = PLAT.output_matrix()  # the platform's floors: what simulate measures
    y = run.x[run.t > 100.0] @ Cf[0]
    assert r.mean["floors"][0] == pytest.approx(float(y.mean()), rel=0.02)
    assert abs(r.mean["floors"][0]) > 10.0 * r.std["floors"][0]
    sel = run.t > 100.0
    assert r.mean["control"] == pytest.approx(float(run.u[sel].mean()), rel=0.02)
    assert r.mean["stroke"] == pytest.approx(
        float((run.x[sel] @ PLAT.stroke_vector()).mean()), rel=0.02)


def test_monte_carlo_of_the_nonlinear_time_domain():
    """One sea state (JONSWAP Hs 4 m, Tp 9 s, the paper preset's current) at tau = 0.68 x
    margin: std of floor 1 and of the control force within 10 % of the spectral method
    (scripts/validate_spectral.py runs the full validation)."""
    sea = SeaState("jonswap", 4.0, 9.0)
    r = spectral_analysis(PLAT, K, TAU, sea, BASE)
    A, B, D = PLAT.matrices()
    Cf = PLAT.output_matrix()
    sy, su, pw = [], [], []
    for seed in range(3):
        s = SeaState("jonswap", 4.0, 9.0, seed=seed).resolving([1.818], [0.02], 300.0)
        run = simulate(A, B, D, K, TAU, duration=400.0, force=IrregularWave(s, BASE))
        sel = run.t > 100.0
        sy.append((run.x[sel] @ Cf[0]).std())
        su.append(run.u[sel].std())
        pw.append(float(np.mean(run.u[sel] * (run.x[sel] @ PLAT.stroke_velocity_vector()))))
    assert np.mean(sy) == pytest.approx(r.std["floors"][0], rel=0.10)
    assert np.mean(su) == pytest.approx(r.std["control"], rel=0.10)
    # the mean actuator power from the force-velocity cross-spectrum
    assert np.mean(pw) == pytest.approx(r.power_mean_w, rel=0.15)
