"""The mode shapes as piecewise cubics for the compiled kernel (waves.mode_table): the stated
a-priori bound holds, is not vacuous, and tabulated shapes are reproduced exactly."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from jacketctl.model import waves as W
from jacketctl.model.forces import MorisonWave, wet_model
from jacketctl.model.presets import get_preset
from jacketctl.model.waves import Jacket, ModeShape


def cantilevers(n: int, length: float = 91.44) -> Jacket:
    return Jacket(n_legs=4, diameter=1.2, cd=1.0, cm=2.0, tmd_elevation=length,
                  modes=tuple(ModeShape("cantilever", order=i + 1, length=length)
                              for i in range(n)),
                  phi=tuple((-1.0) ** i * 0.003 for i in range(n)))


EPS = np.finfo(float).eps


def noise(jac: Jacket, amp: np.ndarray) -> np.ndarray:
    """Rounding of the shapes themselves: a cantilever's formula cancels terms of size
    cosh(beta_n) (3e4 for mode 4), so psi is only known to ~ eps cosh(beta_n) max |psi|."""
    c = np.array([math.cosh((m.order - 0.5) * math.pi) if m.shape == "cantilever" else 1.0
                  for m in jac.modes])
    return 16 * EPS * amp * c


def worst(tab: W.ModeTable, jacket: Jacket, n: int = 40001) -> np.ndarray:
    s = np.linspace(0.0, tab.top, n)
    return np.max(np.abs(tab(s) - jacket.mode_shapes(s)), axis=1)


def test_fourth_derivative_bounds_by_hand():
    # cantilever: psi'''' = b^4 psi, |psi| <= 2 at the free end (the largest value)
    m = ModeShape("cantilever", order=1, length=50.0)
    b = 1.8751040687119611 / 50.0
    s = np.linspace(0.0, 50.0, 2001)
    true_max = b**4 * float(np.max(np.abs(m(s))))
    assert true_max <= m.fourth_derivative_bound() <= 1.5 * true_max
    # the fourth derivative by finite differences equals b^4 psi (the identity used)
    d = 0.5
    s0 = 31.0
    fd = (m(s0 + 2 * d) - 4 * m(s0 + d) + 6 * m(s0) - 4 * m(s0 - d) + m(s0 - 2 * d)) / d**4
    assert fd == pytest.approx(b**4 * m(s0), rel=1e-3)
    sh = ModeShape("shear", order=2, length=40.0)
    assert sh.fourth_derivative_bound() == pytest.approx((3 * math.pi / 80.0) ** 4, rel=1e-14)
    tab = ModeShape("table", s=(0.0, 30.0, 60.0, 100.0), values=(0.0, 1.0, 3.0, 2.0))
    assert tab.fourth_derivative_bound() == 0.0 and tab.breakpoints() == (30.0, 60.0)
    comb = ModeShape("combination", values=(2.0, -0.5), parts=(m, tab))
    assert comb.fourth_derivative_bound() == pytest.approx(2.0 * m.fourth_derivative_bound())
    assert comb.breakpoints() == (30.0, 60.0)


@pytest.mark.parametrize("n_modes", [2, 4])
def test_default_table_meets_its_bound_and_target(n_modes):
    jac = cantilevers(n_modes)
    tab = W.mode_table(jac)
    amp = np.max(np.abs(jac.mode_shapes(np.linspace(0.0, 91.44, 2001))), axis=1)
    err = worst(tab, jac)
    # the bound plus rounding (a few ulp of max |Phi_i|), and the bound <= the target
    assert np.all(err <= tab.error_bound + noise(jac, amp))
    assert np.all(tab.error_bound <= W.MODE_TABLE_RTOL * amp * (1 + 1e-9))


@pytest.mark.parametrize("rtol", [1e-4, 1e-6, 1e-8])
def test_bound_holds_and_is_not_vacuous_on_coarse_tables(rtol):
    # coarse tables: the interpolation error dominates rounding, so the bound is tested
    jac = cantilevers(3)
    tab = W.mode_table(jac, rtol=rtol)
    err = worst(tab, jac)
    assert np.all(err <= tab.error_bound)
    assert np.all(err >= 0.02 * tab.error_bound)  # tight within a factor 50


def test_tabulated_and_combined_shapes():
    # a table with kinks off the uniform grid is reproduced exactly (its points are grid
    # points); a combination of it with a cantilever (as wet_model builds) keeps the bound
    kinky = ModeShape("table", s=(0.0, 17.3, 44.1, 70.7, 100.0),
                      values=(0.0, 0.4, -0.2, 0.9, 1.3))
    cant = ModeShape("cantilever", order=1, length=100.0)
    comb = ModeShape("combination", values=(0.7, 1.5), parts=(kinky, cant))
    jac = Jacket(n_legs=1, diameter=1.0, cd=1.0, cm=2.0, tmd_elevation=95.0,
                 modes=(kinky, comb), phi=(0.01, -0.02))
    tab = W.mode_table(jac)
    assert {17.3, 44.1, 70.7} <= set(tab.grid.tolist())
    err = worst(tab, jac)
    amp = np.max(np.abs(jac.mode_shapes(np.linspace(0.0, 100.0, 2001))), axis=1)
    assert tab.error_bound[0] == 0.0 and err[0] <= 64 * np.finfo(float).eps * amp[0]
    assert err[1] <= tab.error_bound[1] + 64 * np.finfo(float).eps * amp[1]
    coarse = W.mode_table(jac, rtol=1e-5)
    e2 = worst(coarse, jac)
    assert e2[0] <= 64 * np.finfo(float).eps * amp[0]  # still exact: linear pieces
    assert 0.02 * coarse.error_bound[1] <= e2[1] <= coarse.error_bound[1]


def test_wet_modes_table():
    # the wet modes of the paper model (combinations of the cantilevers)
    pre = get_preset("paper")
    wet_p, wet_f = wet_model(pre.platform, MorisonWave.for_platform(pre.platform))
    tab = W.mode_table(wet_f.jacket)
    err = worst(tab, wet_f.jacket)
    amp = np.max(np.abs(wet_f.jacket.mode_shapes(np.linspace(0.0, 91.44, 2001))), axis=1)
    assert np.all(err <= tab.error_bound + 64 * np.finfo(float).eps * amp)


@settings(max_examples=40, deadline=None)
@given(length=st.floats(20.0, 200.0), order=st.integers(1, 5),
       rtol=st.sampled_from([1e-5, 1e-7, 1e-9]))
def test_bound_holds_for_any_cantilever(length, order, rtol):
    jac = Jacket(n_legs=1, diameter=1.0, cd=1.0, cm=2.0, tmd_elevation=0.9 * length,
                 modes=(ModeShape("cantilever", order=order, length=length),), phi=(1.0,))
    tab = W.mode_table(jac, rtol=rtol)
    amp = float(np.max(np.abs(jac.mode_shapes(np.linspace(0.0, length, 2001)))))
    assert worst(tab, jac, 8001)[0] <= tab.error_bound[0] + 64 * np.finfo(float).eps * amp
