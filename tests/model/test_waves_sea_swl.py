"""Free-surface kinematics above the still-water level under an irregular sea (numpy reference
``waves.irregular_modal_force`` with ``kinematics_above_swl``): hand formulas."""

from __future__ import annotations

import functools
import math

import numpy as np
import pytest
from scipy.integrate import quad

from jacketctl.model import waves as W
from jacketctl.model.forces import KIND_SURFACE, ForceError, IrregularWave, MorisonWave
from jacketctl.model.seas import SeaState
from jacketctl.model.waves import Jacket, Member, ModeShape, WaveSpec

H_DEPTH, RHO = 76.2, 1025.6
SEA = SeaState("jonswap", hs=6.0, tp=9.0, seed=4, components=24)
CONST = (ModeShape("table", s=(0.0, 100.0), values=(1.0, 1.0)),)


def water(current: float = 0.0) -> WaveSpec:
    # only depth, current, rho and g are read for a sea
    return WaveSpec(height=1.0, depth=H_DEPTH, frequency=1.0, current=current, rho=RHO)


def jac(method: str, members, q: int = 24) -> Jacket:
    return Jacket(members=tuple(members), tmd_elevation=91.44, modes=CONST, phi=(1.0,),
                  kinematics_above_swl=method, quadrature_points=q)


@functools.cache
def components():
    return W.sea_components(SEA, water())


def eta_hand(t: float, x: float) -> float:
    w, a, ph, k = components()
    return float(np.sum(a * np.cos(w * t - k * x + ph)))


def u_hand(s: float, t: float, x: float) -> tuple[float, float]:
    """Water velocity and acceleration at height s <= h, summed component by component."""
    w, a, ph, k = components()
    r = np.array([math.cosh(ki * s) / math.sinh(ki * H_DEPTH) for ki in k])
    th = w * t - k * x + ph
    return float(np.sum(a * w * r * np.cos(th))), float(-np.sum(a * w * w * r * np.sin(th)))


LEG = Member(x=12.0, diameter=1.2, cd=1.0, cm=2.0, count=3)


def test_wheeler_stretches_the_whole_profile():
    # constant mode shape, structure at rest: Wheeler reads at s the kinematics of
    # s h / (h + eta), so int_0^{h + eta} F = (h + eta) / h int_0^h F (drag and inertia)
    grid = np.linspace(0.0, 60.0, 2401)
    e = np.array([eta_hand(ti, LEG.x) for ti in grid])
    t = np.array([grid[np.argmax(e)], grid[np.argmin(e)], 3.0, 11.5])  # crest, trough, any
    z = np.zeros((t.size, 1))
    none = W.irregular_modal_force(SEA, water(), jac("none", [LEG]), t, z)[:, 0]
    whe = W.irregular_modal_force(SEA, water(), jac("wheeler", [LEG]), t, z)[:, 0]
    eta = np.array([eta_hand(ti, LEG.x) for ti in t])
    assert eta[0] > 2.0 and eta[1] < -2.0
    np.testing.assert_allclose(whe, (H_DEPTH + eta) / H_DEPTH * none, rtol=1e-11)


def test_extrapolation_adds_the_surface_load_above_the_mean_level():
    # zero current, drag and inertia, at a crest: the load over [h, h + eta] is that at h
    t0 = float(np.linspace(0.0, 60.0, 6001)[np.argmax([eta_hand(t, LEG.x)
                                                       for t in np.linspace(0.0, 60.0, 6001)])])
    eta = eta_hand(t0, LEG.x)
    assert eta > 2.0
    z = np.zeros((1, 1))
    none = W.irregular_modal_force(SEA, water(), jac("none", [LEG], 48), [t0], z)[0, 0]
    ext = W.irregular_modal_force(SEA, water(), jac("extrapolation", [LEG], 48), [t0], z)[0, 0]
    u, acc = u_hand(H_DEPTH, t0, LEG.x)
    F_top = 0.5 * RHO * 1.0 * 1.2 * abs(u) * u + RHO * 2.0 * math.pi * 0.36 * acc
    assert ext == pytest.approx(none + 3 * eta * F_top, rel=2e-3)  # Gauss over the kink at h


def test_trough_wets_to_h_plus_eta_against_adaptive_quadrature():
    # inertia only (smooth integrand), at a trough: int_0^{h + eta} F(s) ds, unstretched
    # below the mean level for extrapolation
    ts = np.linspace(0.0, 60.0, 6001)
    t0 = float(ts[np.argmin([eta_hand(t, 0.0) for t in ts])])
    eta = eta_hand(t0, 0.0)
    assert eta < -2.0
    m = Member(x=0.0, diameter=1.0, cd=0.0, cm=1.8, marine_growth=0.1)
    ext = W.irregular_modal_force(SEA, water(), jac("extrapolation", [m]), [t0],
                                  np.zeros((1, 1)))[0, 0]
    ref, _ = quad(lambda s: u_hand(s, t0, 0.0)[1], 0.0, H_DEPTH + eta, epsabs=0.0,
                  epsrel=1e-12)
    assert ext == pytest.approx(RHO * 1.8 * math.pi * 1.2**2 / 4 * ref, rel=1e-10)
    # Wheeler at the trough: stretched, the same integral in s' over [0, h]
    whe = W.irregular_modal_force(SEA, water(), jac("wheeler", [m]), [t0], np.zeros((1, 1)))
    ref_w, _ = quad(lambda sp: u_hand(sp, t0, 0.0)[1], 0.0, H_DEPTH, epsabs=0.0, epsrel=1e-12)
    assert whe[0, 0] == pytest.approx(
        RHO * 1.8 * math.pi * 1.2**2 / 4 * (H_DEPTH + eta) / H_DEPTH * ref_w, rel=1e-10)


def test_member_below_the_surface_under_extrapolation_is_unchanged():
    deep = Member(x=3.0, bottom=5.0, top=50.0, diameter=0.8, cd=1.1, cm=1.7, count=2)
    t = np.linspace(0.0, 30.0, 7)
    z = np.full((t.size, 1), 0.3)
    np.testing.assert_allclose(
        W.irregular_modal_force(SEA, water(0.1), jac("extrapolation", [deep]), t, z),
        W.irregular_modal_force(SEA, water(0.1), jac("none", [deep]), t, z), rtol=1e-13)


def test_the_kernel_takes_loading_above_the_mean_level_as_its_own_kind():
    base = MorisonWave(water(), jac("wheeler", [LEG]))
    assert IrregularWave(SEA, base).KIND == KIND_SURFACE
    IrregularWave(SeaState("jonswap", hs=20.0, tp=9.0, seed=4, components=24),
                  base).check_run(600.0)
    # before the run, one line: a crest above the shapes (top 100 m), a trough at the seabed
    with pytest.raises(ForceError, match="crest rises above the mode shapes' height") as exc:
        IrregularWave(SeaState("jonswap", hs=40.0, tp=9.0, seed=4, components=24),
                      base).check_run(600.0)
    assert "\n" not in str(exc.value)
    tall = MorisonWave(water(), Jacket(
        members=(LEG,), tmd_elevation=91.44, phi=(1.0,), kinematics_above_swl="wheeler",
        modes=(ModeShape("table", s=(0.0, 400.0), values=(1.0, 1.0)),)))
    with pytest.raises(ForceError, match="trough reaches the seabed") as exc:
        IrregularWave(SeaState("jonswap", hs=150.0, tp=9.0, seed=4, components=24),
                      tall).check_run(600.0)
    assert "\n" not in str(exc.value)
