"""The compiled kernel with the members wetted to the instantaneous surface (kind
KIND_SURFACE: Wheeler stretching, vertical extrapolation), regular wave and irregular sea,
against the numpy reference (waves.modal_force, waves.irregular_modal_force), an independent
integration (scipy solve_ivp) and the "none" model as the wave height goes to zero."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from jacketctl.io.gains import parse_gain
from jacketctl.model import waves as W
from jacketctl.model.forces import (
    KIND_MORISON,
    KIND_SURFACE,
    ForceError,
    IrregularWave,
    MorisonWave,
    parse_force,
)
from jacketctl.model.presets import get_preset
from jacketctl.model.seas import SeaState
from jacketctl.model.waves import Member
from jacketctl.simulation.kernel import force_eval, simulate, surface_force_eval

WAVE0, JAC0 = W.load_description()
H_DEPTH = WAVE0.depth
SEA = SeaState("jonswap", hs=5.0, tp=8.0, seed=7, components=32)

#: a member through the surface (2 legs), another with marine growth at another position, a
#: conductor ending below every trough, a member ending between the mean level and the crest,
#: one above the mean level (loaded at crests only)
MEMBERS = (
    Member(name="legs", x=0.0, diameter=1.2, cd=1.0, cm=2.0, count=2),
    Member(name="grown", x=25.0, diameter=1.0, cd=0.8, cm=1.6, marine_growth=0.05),
    Member(name="deep", x=10.0, bottom=5.0, top=50.0, diameter=0.8, cd=1.1, cm=1.7, count=3),
    Member(name="short", x=-15.0, bottom=20.0, top=H_DEPTH + 2.0, diameter=0.9, cd=1.0,
           cm=2.0),
    Member(name="high", x=5.0, bottom=H_DEPTH + 1.5, diameter=0.6, cd=1.2, cm=1.5),
)


def jacket(method: str, members=MEMBERS, q: int = 16):
    return replace(JAC0.with_members(members), kinematics_above_swl=method,
                   quadrature_points=q)


def regular(method: str, height: float = WAVE0.height, **kw) -> MorisonWave:
    return MorisonWave(replace(WAVE0, height=height, **kw), jacket(method))


def irregular(method: str, sea: SeaState = SEA) -> IrregularWave:
    return IrregularWave(sea, MorisonWave(WAVE0, jacket(method)))


def compiled(force, t: np.ndarray, x: np.ndarray) -> np.ndarray:
    p = force.params()
    out = np.empty((t.size, force.jacket.n_modes))
    for i in range(t.size):
        if force.KIND == KIND_SURFACE:
            surface_force_eval(p, x[i], t[i], out[i])
        else:
            force_eval(force.KIND, p, x[i], t[i], out[i])
    return out


def table_term(force, zdot: np.ndarray, eta_max: float) -> np.ndarray:
    """A bound of |f_kernel - f_reference| from the mode table's stated error eps_i
    (waves.ModeTable.error_bound) plus rounding, per point and mode, (m, N).

    f_i = sum_q w_q Phi_i(s_q) F_q(v_r), v_r = u - sum_j Phi_j z_j': an error eps_j in
    Phi_j moves f_i by at most sum_q w_q [eps_i |F_q| + |Phi_i| |dF/dv| sum_j eps_j |z_j'|],
    |dF/dv| = rho Cd D |v_r|; bounded with the largest |F|, |v|, |Phi| over each member's
    longest wetted length. Rounding: 1e-12 of the same sum of |terms|."""
    jac, wave = force.jacket, force.wave
    h = wave.depth
    tab = W.mode_table(jac, rtol=W.MODE_TABLE_RTOL)
    s = np.linspace(0.0, tab.top, 4001)
    phimax = np.max(np.abs(jac.mode_shapes(s)), axis=1)
    amp = np.max(np.abs(jac.mode_shapes(s)), axis=1)
    eps = tab.error_bound + 16 * np.finfo(float).eps * amp * math.cosh(3.5 * math.pi)
    if isinstance(force, IrregularWave):
        w, a, _, k = W.sea_components(force.sea, wave)
    else:
        w, a, k = np.array([wave.w]), np.array([0.5 * wave.height]), np.array([wave.k])
    ratio = 1.0 / np.tanh(k * h)  # cosh(k s)/sinh(k h) at s = h, the largest read
    if isinstance(force, IrregularWave):
        umax, amax = float(np.sum(a * w * ratio)), float(np.sum(a * w * w * ratio))
    else:
        umax = float(wave.velocity_amplitude(h))
        amax = wave.w * umax
    vmax = abs(wave.current) + umax + np.abs(zdot) @ phimax  # (m,)
    se = np.abs(zdot) @ eps  # (m,)
    tab_t = np.zeros((zdot.shape[0], jac.n_modes))
    terms = np.zeros_like(tab_t)
    for m in jac.members:
        top = h + eta_max if m.top is None else min(m.top, h + eta_max)
        L = max(top - m.bottom, 0.0) * m.count
        drag = 0.5 * wave.rho * m.cd * m.diameter_eff
        fmax = drag * vmax**2 + wave.rho * m.cm * 0.25 * math.pi * m.diameter_eff**2 * amax
        tab_t += L * (eps[None, :] * fmax[:, None]
                      + phimax[None, :] * (2 * drag * vmax * se)[:, None])
        terms += L * phimax[None, :] * fmax[:, None]
    return tab_t + 1e-12 * terms


def points(seed: int, m: int = 40, n_modes: int = 2):
    rng = np.random.default_rng(seed)
    t = rng.uniform(0.0, 300.0, m)
    x = np.zeros((m, 2 * n_modes + 2))
    x[:, 1 : 2 * n_modes : 2] = rng.normal(0.0, 150.0, (m, n_modes))  # Phi z' up to ~1 m/s
    x[:, 0::2] = rng.normal(0.0, 1.0, (m, n_modes + 1))  # positions: not read
    return t, x


# ------------------------------------------------------------------ force vs the reference
@pytest.mark.parametrize("method", ["wheeler", "extrapolation"])
@pytest.mark.parametrize("kinematics", ["engineering", "potential"])
def test_regular_wave_kernel_matches_reference(method, kinematics):
    f = regular(method, kinematics=kinematics)
    assert f.KIND == KIND_SURFACE
    t, x = points(1)
    # crests and troughs of each position on the list too
    t = np.concatenate([t, [0.0, math.pi / WAVE0.w, 25.0 * WAVE0.k / WAVE0.w]])
    x = np.concatenate([x, x[:3]])
    got, ref = compiled(f, t, x), f.evaluate(t, x)
    tol = table_term(f, x[:, 1:4:2], 0.5 * WAVE0.height)
    assert np.all(np.abs(got - ref) <= tol), np.max(np.abs(got - ref) / tol)
    assert np.max(np.abs(ref)) > 0.0


@pytest.mark.parametrize("method", ["wheeler", "extrapolation"])
def test_irregular_sea_kernel_matches_reference(method):
    f = irregular(method)
    assert f.KIND == KIND_SURFACE
    t, x = points(2)
    got, ref = compiled(f, t, x), f.evaluate(t, x)
    _, a, _, _ = W.sea_components(SEA, WAVE0)
    tol = table_term(f, x[:, 1:4:2], float(np.sum(a)))
    assert np.all(np.abs(got - ref) <= tol), np.max(np.abs(got - ref) / tol)


def test_every_member_matters():
    # each member changes the force (so clipping or skipping one would be seen), and the
    # 'high' member (above the mean level) carries load only while a crest wets it
    f = regular("wheeler")
    t, x = points(3, 60)
    full = f.evaluate(t, x)
    for i in range(len(MEMBERS)):
        rest = MEMBERS[:i] + MEMBERS[i + 1:]
        g = MorisonWave(f.wave, jacket("wheeler", rest))
        d = np.max(np.abs(compiled(g, t, x) - full), axis=0)
        assert np.all(d > 1e-6 * np.max(np.abs(full), axis=0)), MEMBERS[i].name


def test_coarse_table_error_within_the_propagated_bound(monkeypatch):
    # a coarse table: the kernel's error is the table's (above rounding), within the bound
    monkeypatch.setattr(W, "MODE_TABLE_RTOL", 1e-6)
    f = irregular("wheeler")
    t, x = points(4)
    err = np.abs(compiled(f, t, x) - f.evaluate(t, x))
    _, a, _, _ = W.sea_components(SEA, WAVE0)
    tol = table_term(f, x[:, 1:4:2], float(np.sum(a)))
    assert np.all(err <= tol)
    monkeypatch.setattr(W, "MODE_TABLE_RTOL", 1e-12)
    fine = np.abs(compiled(irregular("wheeler"), t, x) - f.evaluate(t, x))
    assert np.max(err) > 30 * np.max(fine)  # the coarse table is what is measured


def test_a_four_mode_jacket():
    # N = 4 cantilevers (mode 4 tabulated to the same relative accuracy)
    modes = tuple(W.ModeShape("cantilever", order=i + 1, length=91.44) for i in range(4))
    jac = replace(jacket("extrapolation"), modes=modes, phi=(-0.0034, 0.0034, -0.003, 0.003))
    f = IrregularWave(SEA, MorisonWave(WAVE0, jac))
    t, x = points(5, 30, 4)
    got, ref = compiled(f, t, x), f.evaluate(t, x)
    _, a, _, _ = W.sea_components(SEA, WAVE0)
    tol = table_term(f, x[:, 1:8:2], float(np.sum(a)))
    assert np.all(np.abs(got - ref) <= tol)


# ------------------------------------------------------------------ before the run
def test_trough_and_crest_refused_in_one_line():
    # regular wave: h - H/2 <= 0 and a crest above the shapes (top 91.44 m), before a run
    # (check_run, params)
    P = get_preset("paper").platform
    A, B, D = P.matrices()
    with pytest.raises(ForceError, match="trough reaches the seabed") as e1:
        regular("wheeler", height=2.2 * H_DEPTH).check_run(1.0)
    high = regular("extrapolation", height=2 * (91.44 - H_DEPTH) + 0.2)
    with pytest.raises(ForceError, match="crest rises above the mode shapes' height") as e2:
        simulate(A, B, D, parse_gain("paper-sfc"), 0.02, duration=1.0, force=high)
    with pytest.raises(ForceError, match="crest rises above the mode shapes' height"):
        high.params()
    regular("extrapolation", height=2 * (91.44 - H_DEPTH) - 0.2).params()  # just below
    # a member ending below the shapes' top is not refused whatever the crest
    low = replace(jacket("wheeler", MEMBERS[2:4]), kinematics_above_swl="wheeler")
    MorisonWave(replace(WAVE0, height=2 * (91.44 - H_DEPTH) + 5.0), low).params()
    # a sea on that jacket and water is judged by its own elevation, not the regular wave's
    calm = IrregularWave(SeaState("jonswap", hs=3.0, tp=9.0, seed=1, components=16), high)
    calm.check_run(100.0)
    assert calm.params().size > 0
    # irregular sea: over the run's duration, before the kernel starts
    big = irregular("wheeler", SeaState("jonswap", hs=20.0, tp=12.0, seed=1, components=32))
    with pytest.raises(ForceError, match="crest rises above the mode shapes' height") as e3:
        simulate(A, B, D, parse_gain("paper-sfc"), 0.02, duration=600.0, force=big)
    simulate(A, B, D, parse_gain("paper-sfc"), 0.02, duration=1.0, force=big)  # no crest yet
    for e in (e1, e2, e3):
        assert "\n" not in str(e.value)


# ------------------------------------------------------------------ simulation
@pytest.mark.parametrize("kind, method", [("wave", "wheeler"), ("sea", "extrapolation")])
def test_simulation_matches_an_independent_integration(kind, method):
    # tau = 0: x' = (A + B K) x + D f(x, t), with the numpy reference force, by DOP853.
    # The two share the model and its Gauss nodes, so they differ by the integrators'
    # errors: RK4 at dt = 0.005 s (DEFAULT_DT's table: ~3e-7 of max |x| at this step for
    # the paper loop) and DOP853 at rtol 1e-10; the table's 1e-12 is far below. Measured:
    # <= 7.3e-7 (wave) and 4.5e-7 (sea) of each state's largest excursion; 5e-6 leaves a
    # factor ~7, while a wrong surface model is off by > 1e-3 (asserted below).
    P = get_preset("paper").platform
    A, B, D = P.matrices()
    K = parse_gain("paper-sfc")
    f = MorisonWave.for_platform(P, kinematics_above_swl=method)
    if kind == "sea":
        f = IrregularWave(SeaState("jonswap", hs=6.0, tp=8.0, seed=3, components=24), f)
    x0 = np.array([0.05, 0.0, 0.01, 0.0, 0.02, 0.0])
    r = simulate(A, B, D, K, 0.0, duration=4.0, x0=x0, force=f, dt=0.005)
    Acl = A + np.outer(B, K)
    sol = solve_ivp(lambda t, x: Acl @ x + D @ f(x, t), (0.0, 4.0), x0, method="DOP853",
                    rtol=1e-10, atol=1e-13, dense_output=True)
    ref = sol.sol(r.t).T
    scale = np.max(np.abs(ref), axis=0)
    err = np.max(np.abs(r.x - ref), axis=0) / scale
    print("relative error per state:", err)
    assert np.all(err <= 5e-6)
    # not vacuous: the model with nothing above the mean level is far from it
    plain = MorisonWave.for_platform(P)
    if kind == "sea":
        plain = IrregularWave(f.sea, plain)
    none = simulate(A, B, D, K, 0.0, duration=4.0, x0=x0, force=plain, dt=0.005)
    assert np.max(np.abs(none.x - ref) / scale) > 1e-3


@pytest.mark.parametrize("method", ["wheeler", "extrapolation"])
def test_tiny_wave_converges_to_none(method):
    # H -> 0: the wetted length h + eta -> h, the stretched height -> s: f -> f_none, at
    # first order in H (the current's drag over the extra length eta ~ H/2)
    t, x = points(6)
    diffs = []
    for H in (1e-2, 1e-3):
        none = MorisonWave(replace(WAVE0, height=H), jacket("none"))
        surf = regular(method, height=H)
        assert none.KIND == KIND_MORISON and surf.KIND == KIND_SURFACE
        fn = compiled(none, t, x)
        d = np.max(np.abs(compiled(surf, t, x) - fn)) / np.max(np.abs(fn))
        assert d <= 2.0 * H / H_DEPTH
        diffs.append(d)
    assert 5.0 < diffs[0] / diffs[1] < 20.0  # first order in H
    # and the simulations: the same run with and without, H = 1 mm
    P = get_preset("paper").platform
    A, B, D = P.matrices()
    K = parse_gain("paper-sfc")
    x0 = np.array([0.05, 0.0, 0.01, 0.0, 0.02, 0.0])
    runs = [simulate(A, B, D, K, 0.02, duration=5.0, x0=x0, dt=0.005, force=MorisonWave(
        replace(WAVE0, height=1e-3), replace(JAC0, kinematics_above_swl=m, phi=P.phi)))
        for m in ("none", method)]
    scale = np.max(np.abs(runs[0].x), axis=0)
    assert np.max(np.abs(runs[1].x - runs[0].x) / scale) <= 1e-4


def test_sea_spec_simulates():
    P = get_preset("paper").platform
    A, B, D = P.matrices()
    f = parse_force("sea:jonswap:hs=4:tp=9:components=24:kinematics_above_swl=extrapolation",
                    2)
    assert f.KIND == KIND_SURFACE
    r = simulate(A, B, D, parse_gain("paper-sfc"), 0.05, duration=5.0, force=f)
    assert not r.diverged and np.all(np.isfinite(r.x))
    # the forces the kernel stored are the reference's at the computed states
    np.testing.assert_allclose(r.f[::50], f.evaluate(r.t[::50], r.x[::50]), rtol=1e-9,
                               atol=1e-12 * np.max(np.abs(r.f)))
