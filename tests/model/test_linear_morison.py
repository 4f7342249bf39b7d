"""The linearised Morison force (jacketctl.model.linear_morison) against hand formulas."""

from __future__ import annotations

import cmath
import dataclasses
import math

import numpy as np
import pytest

from jacketctl.model import linear_morison as lm
from jacketctl.model.forces import MorisonWave
from jacketctl.model.presets import resolve_platform
from jacketctl.model.waves import dispersion_k

PLAT = resolve_platform("paper")
BASE = MorisonWave.for_platform(PLAT)


def _jacket(points=1, leg_x=(-15.0, -15.0, 20.0, 20.0)):
    return dataclasses.replace(BASE.jacket, quadrature_points=points, leg_x=leg_x)


def test_nodes_of_the_jacket():
    jac = _jacket(points=16)
    nd = lm.morison_nodes(BASE.wave, jac)
    assert nd.n_nodes == 32 and nd.n_modes == 2  # two leg positions x 16 Gauss nodes
    assert np.sum(nd.weight) == pytest.approx(4 * BASE.wave.depth, rel=1e-13)
    assert sorted(set(nd.x)) == [-15.0, 20.0]
    rho, D = BASE.wave.rho, jac.diameter
    np.testing.assert_allclose(nd.kappa, 0.5 * rho * jac.cd * D, rtol=1e-15)
    np.testing.assert_allclose(nd.inertia, rho * jac.cm * math.pi * D * D / 4, rtol=1e-15)
    np.testing.assert_allclose(nd.phi, jac.mode_shapes(nd.s), rtol=1e-15)


def test_wave_force_at_one_node_by_hand():
    """G(w) of a one-Gauss-point jacket, two leg positions, written out with math.cosh."""
    jac = _jacket(points=1)
    wave = BASE.wave
    nd = lm.morison_nodes(wave, jac)
    w, h, rho, D = 1.3, wave.depth, wave.rho, jac.diameter
    k = dispersion_k(w, h, wave.g)
    c = np.array([0.7, 0.4])
    s_q = h / 2.0  # the single Gauss-Legendre node, weight h per leg
    G = lm.wave_force_transfer(nd, [w], c)[0]
    for i in range(2):
        ref = 0j
        for q, (X, legs) in enumerate(((-15.0, 2), (20.0, 2))):
            phi_i = float(jac.mode_shapes(np.array([s_q]))[i, 0])
            kappa = 0.5 * rho * jac.cd * D
            inertia = rho * jac.cm * math.pi * D**2 / 4
            vel = w * math.cosh(k * s_q) / math.sinh(k * h) * cmath.exp(-1j * k * X)
            ref += legs * h * phi_i * (kappa * c[q] + 1j * w * inertia) * vel
        assert G[i] == pytest.approx(ref, rel=1e-12)


def test_velocity_transfer_is_the_airy_velocity():
    # Re[T e^{jwt}] per metre of amplitude is the regular wave's u(s, t) of height 2 m
    nd = lm.morison_nodes(BASE.wave, _jacket(points=8))
    w = 0.9
    wave = dataclasses.replace(BASE.wave, height=2.0, wavenumber=None, frequency=w,
                               current=0.0)
    T = lm.water_velocity_transfer(nd, [w])[0]
    for t in (0.0, 1.1, 2.7):
        u = np.array([wave.velocity(s, t, x) for s, x in zip(nd.s, nd.x, strict=True)])
        np.testing.assert_allclose(np.real(T * np.exp(1j * w * t)), u, rtol=1e-12,
                                   atol=1e-14)


def test_dispersion_and_the_zero_frequency_limit():
    w = np.array([0.0, 1e-3, 0.3, 1.818, 10.0])
    k = lm.dispersion_k_array(w, 76.2, 9.80665)
    assert k[0] == 0.0
    for wi, ki in zip(w[1:], k[1:], strict=True):
        assert ki == pytest.approx(dispersion_k(float(wi), 76.2, 9.80665), rel=1e-13)
    nd = lm.morison_nodes(BASE.wave, _jacket(points=4))
    T = lm.water_velocity_transfer(nd, [0.0, 1e-5])
    np.testing.assert_allclose(T[0], math.sqrt(BASE.wave.g / BASE.wave.depth), rtol=1e-15)
    np.testing.assert_allclose(T[1], T[0], rtol=1e-4)  # continuous at w = 0


def test_equivalent_damping_and_mean_force_by_hand():
    nd = lm.morison_nodes(BASE.wave, _jacket(points=6))
    rng = np.random.default_rng(1)
    c = rng.uniform(0.1, 1.0, nd.n_nodes)
    C = lm.equivalent_damping(nd, c)
    ref = sum(nd.weight[q] * nd.kappa[q] * c[q] * np.outer(nd.phi[:, q], nd.phi[:, q])
              for q in range(nd.n_nodes))
    np.testing.assert_allclose(C, ref, rtol=1e-13)
    assert np.all(np.linalg.eigvalsh(C) > 0.0)
    md = rng.normal(size=nd.n_nodes)
    np.testing.assert_allclose(lm.mean_drag_force(nd, md),
                               [sum(nd.weight * nd.kappa * md * nd.phi[i]) for i in range(2)],
                               rtol=1e-12)


def test_small_amplitude_limit_of_the_borgman_coefficient():
    nd = lm.morison_nodes(BASE.wave, _jacket(points=2))
    c0 = lm.small_amplitude_coefficients(nd)
    np.testing.assert_allclose(c0, 2 * abs(BASE.wave.current))
    mean, c = lm.gaussian_drag(BASE.wave.current, np.full(nd.n_nodes, 1e-9))
    np.testing.assert_allclose(c, c0, rtol=1e-12)
    np.testing.assert_allclose(mean, BASE.wave.current**2, rtol=1e-12)


def test_velocity_selector():
    S = lm.velocity_selector(3)
    x = np.arange(8.0)
    np.testing.assert_array_equal(S @ x, [1.0, 3.0, 5.0])


def test_member_jackets_linearise_over_their_own_nodes():
    # the spectral method reads the jacket's members (Jacket.nodes): explicit members equal
    # to the legacy legs give the same analysis bit for bit; marine growth on one member
    # raises the response (more drag width and inertia area)
    import dataclasses

    from jacketctl.io.gains import parse_gain
    from jacketctl.model.forces import MorisonWave
    from jacketctl.model.presets import get_preset
    from jacketctl.model.seas import SeaState
    from jacketctl.model.waves import Member
    from jacketctl.studies.spectral import spectral_analysis

    pre = get_preset("paper")
    plat = pre.platform
    base = pre.wave_force(plat)
    jac = base.jacket
    K = parse_gain("paper-sfc", plat.n_states)
    sea = SeaState("jonswap", 4.0, 9.0)
    ref = spectral_analysis(plat, K, 0.02, sea, base)
    xs = sorted(set(jac.leg_x))
    members = [Member(x=x, diameter=jac.diameter, cd=jac.cd, cm=jac.cm,
                      count=jac.leg_x.count(x)) for x in xs]
    explicit = MorisonWave(base.wave, jac.with_members(members))
    same = spectral_analysis(plat, K, 0.02, sea, explicit)
    assert same.std == ref.std and same.expected_max == ref.expected_max
    grown = [dataclasses.replace(members[0], marine_growth=0.1), *members[1:]]
    more = spectral_analysis(plat, K, 0.02, sea, MorisonWave(base.wave, jac.with_members(grown)))
    assert more.std["control"] > 1.001 * ref.std["control"]
