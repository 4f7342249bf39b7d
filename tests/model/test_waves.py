"""Tests of the self-excited Morison wave force (jacketctl.model.waves, forces.MorisonWave).

Hand values use the source's wave (spec section 1, "Wave environment"): H = 12.19 m,
h = 76.2 m, lambda = 182.88 m (so k h = 2 pi 250/600 = 5 pi / 6 exactly), w = 1.8 rad/s.
"""

from __future__ import annotations

import math
from dataclasses import replace
from importlib import resources

import numpy as np
import pytest

from jacketctl.io.gains import NAMED_GAINS
from jacketctl.model.forces import KIND_SURFACE, ForceError, MorisonWave, parse_force
from jacketctl.model.presets import PRESETS
from jacketctl.model.waves import (
    Floor,
    Jacket,
    ModeShape,
    WaveError,
    WaveSpec,
    dispersion_k,
    dispersion_w,
    load_description,
    modal_force,
    morison_per_length,
    self_excitation,
)
from jacketctl.simulation.kernel import force_eval, simulate

P = PRESETS["paper"].platform
A, B, D = P.matrices()
K_SFC = np.array(NAMED_GAINS["paper-sfc"])
G = 9.80665
KH = 5.0 * math.pi / 6.0  # k h of the source's wave
K_WAVE = 2.0 * math.pi / 182.88


def source_wave(**kw) -> WaveSpec:
    args = dict(height=12.19, depth=76.2, wavenumber=K_WAVE, frequency=1.8, current=0.122,
                rho=1025.6, g=G)
    args.update(kw)
    return WaveSpec(**args)


def flat_jacket(n_modes: int = 1, **kw) -> Jacket:
    """Legs as in the default file, linear (table) shapes psi = s / 91.44: easy by hand."""
    args = dict(n_legs=4, diameter=1.2, cd=1.0, cm=2.0, tmd_elevation=91.44,
                modes=(ModeShape("table", s=(0.0, 91.44), values=(0.0, 1.0)),) * n_modes,
                phi=(-0.003445, 0.00344628)[:n_modes])
    args.update(kw)
    return Jacket(**args)


# ------------------------------------------------------------------ packaged description
def test_default_description_source_values_and_placeholders():
    wave, jac = load_description()
    assert (wave.height, wave.depth, wave.frequency, wave.current, wave.rho) == (
        12.19, 76.2, 1.8, 0.122, 1025.6)
    assert wave.wavelength == pytest.approx(182.88, rel=1e-14)
    assert wave.kinematics == "engineering"
    assert jac.phi == (-0.003445, 0.00344628)  # Section 5.1
    # every value the source does not give is flagged
    for name in ("jacket.n_legs", "jacket.diameter", "jacket.cd", "jacket.cm",
                 "jacket.tmd_elevation", "modes.shape", "floors.elevation"):
        assert name in jac.uncalibrated
    assert jac.floor_names == ("floor1", "floor2", "floor3")
    # Phi_i(s_TMD) = phi_i (eq. (1)); the floor at the TMD maps to phi
    np.testing.assert_allclose(jac.mode_shapes(jac.tmd_elevation), jac.phi, rtol=1e-15)
    np.testing.assert_allclose(jac.floor_matrix()[2], jac.phi, rtol=1e-15)


# ------------------------------------------------------------------ dispersion
def test_dispersion_known_values():
    # Deep water (tanh(k h) = 1 to 1e-20 at k h ~ 25): k = w^2 / g.
    assert dispersion_k(1.8, 76.2, G) == pytest.approx(1.8**2 / G, rel=1e-14)
    # Spec: lambda = 182.88 m at h = 76.2 m gives 0.5775 rad/s (with g = 9.81).
    assert dispersion_w(K_WAVE, 76.2, 9.81) == pytest.approx(0.5775, abs=5e-5)
    # Shallow and intermediate water: the solve satisfies the relation to rounding.
    for w, h in ((0.3, 5.0), (0.5775, 76.2), (1.0, 20.0), (3.0, 1000.0)):
        k = dispersion_k(w, h, G)
        assert G * k * math.tanh(k * h) == pytest.approx(w * w, rel=1e-13)
        assert dispersion_w(k, h, G) == pytest.approx(w, rel=1e-13)
    assert source_wave(frequency=None).w == pytest.approx(dispersion_w(K_WAVE, 76.2, G))
    assert source_wave(wavenumber=None).k == pytest.approx(1.8**2 / G, rel=1e-14)


# ------------------------------------------------------------------ kinematics
def test_kinematics_engineering_closed_form():
    wv = source_wave()
    # (H/2) w cosh(k s)/sinh(k h): at the surface (H/2) w coth(5 pi / 6), at the bed / sinh
    u_top = 6.095 * 1.8 / math.tanh(KH)
    u_bed = 6.095 * 1.8 / math.sinh(KH)
    assert u_top == pytest.approx(11.08839049, rel=1e-9)  # hand value
    assert u_bed == pytest.approx(1.60921182, rel=1e-8)
    assert wv.velocity_amplitude(76.2) == pytest.approx(u_top, rel=1e-14)
    assert wv.velocity_amplitude(0.0) == pytest.approx(u_bed, rel=1e-14)
    # u = U_ow + U cos(w t - k X), a = -w U sin(w t - k X)
    assert wv.velocity(76.2, 0.0) == pytest.approx(0.122 + u_top, rel=1e-14)
    t = math.pi / (2 * 1.8)  # quarter period: velocity = current, acceleration extreme
    assert wv.velocity(76.2, t) == pytest.approx(0.122, abs=1e-14)
    assert wv.acceleration(76.2, t) == pytest.approx(-1.8 * u_top, rel=1e-14)
    # a leg a quarter wavelength down-wave sees the phase k X = pi / 2 later
    assert wv.velocity(76.2, t, x_leg=182.88 / 4) == pytest.approx(0.122 + u_top, rel=1e-12)
    s = 40.0
    assert wv.velocity_amplitude(s) == pytest.approx(
        6.095 * 1.8 * math.cosh(K_WAVE * s) / math.sinh(KH), rel=1e-14)


def test_kinematics_potential_closed_form_and_ratio():
    wv = source_wave(kinematics="potential")
    u_top = G * K_WAVE * 12.19 / (2 * 1.8)  # g k H / (2 w) at s = h
    assert u_top == pytest.approx(1.14086836, rel=1e-8)
    assert wv.velocity_amplitude(76.2) == pytest.approx(u_top, rel=1e-14)
    assert wv.velocity_amplitude(0.0) == pytest.approx(u_top / math.cosh(KH), rel=1e-14)
    # Off dispersion the two forms differ by w^2 / (g k tanh k h) ~ 9.72 at every height
    eng = source_wave()
    s = np.linspace(0.0, 76.2, 7)
    ratio = eng.velocity_amplitude(s) / wv.velocity_amplitude(s)
    np.testing.assert_allclose(ratio, 9.719254985, rtol=1e-9)
    assert eng.dispersion_ratio == pytest.approx(9.719254985, rel=1e-9)
    # On the dispersion relation they agree
    on = [source_wave(frequency=None, kinematics=kn) for kn in ("engineering", "potential")]
    np.testing.assert_allclose(on[0].velocity_amplitude(s), on[1].velocity_amplitude(s),
                               rtol=1e-13)


# ------------------------------------------------------------------ Morison
def test_morison_per_length_hand_value():
    kw = dict(rho=1025.6, cd=1.0, cm=2.0, diameter=1.2)
    drag = 0.5 * 1025.6 * 1.0 * 1.2  # 615.36 N s^2/m^3
    inert = 1025.6 * 2.0 * math.pi * 1.2**2 / 4  # 2319.8525 kg/m
    assert morison_per_length(2.0, 0.5, **kw) == pytest.approx(2461.44 + 1159.92627, rel=1e-8)
    assert morison_per_length(-2.0, 0.0, **kw) == pytest.approx(-4 * drag, rel=1e-14)
    assert morison_per_length(0.0, -1.0, **kw) == pytest.approx(-inert, rel=1e-14)


def test_modal_force_hand_value_one_node():
    # One Gauss node: s = h/2 with weight h; f_i = n_legs h Phi_i(h/2) F(h/2, t).
    wv = source_wave()
    jac = flat_jacket(2, quadrature_points=1)
    t, zdot = 0.7, np.array([120.0, -40.0])
    s = 38.1
    psi = s / 91.44
    Phi = np.array([-0.003445, 0.00344628]) * psi
    U = 6.095 * 1.8 * math.cosh(K_WAVE * s) / math.sinh(KH)
    v_r = 0.122 + U * math.cos(1.8 * t) - Phi @ zdot
    a = -1.8 * U * math.sin(1.8 * t)
    F = 0.5 * 1025.6 * 1.2 * abs(v_r) * v_r + 1025.6 * 2.0 * math.pi * 0.36 * a
    f_hand = 4 * 76.2 * Phi * F
    np.testing.assert_allclose(modal_force(wv, jac, [t], zdot[None])[0], f_hand, rtol=1e-13)
    force = MorisonWave(wv, jac)
    x = np.array([0.3, zdot[0], -0.1, zdot[1], 0.05, 0.2])
    np.testing.assert_allclose(force(x, t), f_hand, rtol=1e-13)


def test_zero_relative_velocity_gives_zero_drag():
    # At w t = pi/2 the water moves with the current only; a uniform mode shape moving at
    # z' = U_ow / phi then has v_r = 0 along the whole leg: only inertia remains.
    wv = source_wave()
    const = ModeShape("table", s=(0.0, 91.44), values=(1.0, 1.0))
    phi = 0.003
    jac = flat_jacket(1, modes=(const,), phi=(phi,), cm=0.0)
    t = math.pi / (2 * 1.8)
    x = np.array([0.0, 0.122 / phi, 0.0, 0.0])
    f = MorisonWave(wv, jac)
    assert abs(f(x, t)[0]) < 1e-9  # drag alone: rounding of cos(pi/2) only
    with_inertia = MorisonWave(wv, replace(jac, cm=2.0))
    s, wq = with_inertia.jacket.quadrature(76.2)
    inert = 4 * phi * np.sum(wq * morison_per_length(0.0, wv.acceleration(s, t), rho=1025.6,
                                                     cd=1.0, cm=2.0, diameter=1.2))
    assert with_inertia(x, t)[0] == pytest.approx(inert, rel=1e-9)


def test_quadrature_convergence():
    wv, jac = load_description()

    def err(nq, t, zdot):
        f = modal_force(wv, replace(jac, quadrature_points=nq), t, zdot)
        ref = modal_force(wv, replace(jac, quadrature_points=400), t, zdot)
        return float(np.max(np.abs(f - ref)) / np.max(np.abs(ref)))

    # Smooth integrand (v_r > 0 along the leg): exponential convergence.
    e = [err(nq, [0.0], np.zeros((1, 2))) for nq in (2, 4, 8)]
    assert e[0] > e[1] > e[2] and e[2] < 1e-8
    # Phase with a sign change of v_r along the leg (cos(w t) = -0.03: U(s) cos = -U_ow at
    # some s): the |v_r| v_r kink makes it algebraic, still below 1e-5 at the default 16.
    t = [math.acos(-0.03) / 1.8]
    e = [err(nq, t, np.zeros((1, 2))) for nq in (4, 8, 16, 32)]
    assert all(a > b for a, b in zip(e, e[1:], strict=False))
    assert e[2] < 1e-5
    # A moving structure over a period: the default 16 nodes are within 1e-5 everywhere.
    ts = np.linspace(0.0, 2 * math.pi / 1.8, 40)
    assert err(16, ts, np.tile([300.0, 20.0], (40, 1))) < 1e-5
    # Independent reference: adaptive quadrature of the same integrand for mode 1.
    from scipy.integrate import quad

    force = MorisonWave(wv, jac)
    zdot = np.array([300.0, 20.0])

    def integrand(s):
        v = wv.velocity(s, t[0]) - jac.mode_shapes(s) @ zdot
        a = wv.acceleration(s, t[0])
        return 4 * jac.mode_shapes(s)[0] * morison_per_length(
            v, a, rho=wv.rho, cd=jac.cd, cm=jac.cm, diameter=jac.diameter)

    ref, _ = quad(integrand, 0.0, 76.2, limit=200, epsabs=0.0, epsrel=1e-12)
    x = np.array([0.0, zdot[0], 0.0, zdot[1], 0.0, 0.0])
    assert force(x, t[0])[0] == pytest.approx(ref, rel=1e-5)


# ------------------------------------------------------------------ kernel == reference
def test_kernel_force_eval_equals_reference():
    force = parse_force("wave", 2)
    p = force.params()
    rng = np.random.default_rng(4)
    out = np.empty(2)
    for _ in range(20):
        x = rng.normal(size=6) * np.array([100, 300, 10, 50, 1, 1])
        t = float(rng.uniform(0, 50))
        force_eval(np.int64(force.KIND), p, x, t, out)
        np.testing.assert_allclose(out, force(x, t), rtol=1e-12, atol=1e-12 * force.magnitude())
    # legs at different positions (several phase groups) and the potential form
    wv, jac = load_description()
    jac = replace(jac, leg_x=(-20.0, -20.0, 20.0, 20.0), quadrature_points=7)
    other = MorisonWave(replace(wv, kinematics="potential"), jac)
    for _ in range(5):
        x = rng.normal(size=6) * 50
        t = float(rng.uniform(0, 50))
        force_eval(np.int64(other.KIND), other.params(), x, t, out)
        np.testing.assert_allclose(out, other(x, t), rtol=1e-12,
                                   atol=1e-12 * other.magnitude())


@pytest.mark.parametrize("tau", [0.0, 0.02])
def test_simulation_force_equals_reference(tau):
    force = parse_force("wave", 2)
    x0 = np.array([10.0, 0.0, 1.0, 0.0, 0.05, 0.0])
    res = simulate(A, B, D, K_SFC, tau, duration=10.0, x0=x0, force=force)
    assert not res.diverged
    ref = force.evaluate(res.t, res.x)
    np.testing.assert_allclose(res.f, ref, rtol=1e-12, atol=1e-12 * force.magnitude())
    # the motion matters: the same run against the structure at rest differs
    f0 = modal_force(force.wave, force.jacket, res.t, np.zeros((res.t.size, 2)))
    assert np.max(np.abs(res.f - f0)) > 1e-3 * np.max(np.abs(f0))


def test_magnitude_bounds_external_force():
    force = parse_force("wave", 2)
    ts = np.linspace(0.0, 2 * math.pi / 1.8, 2001)
    f0 = modal_force(force.wave, force.jacket, ts, np.zeros((ts.size, 2)))
    peak = float(np.max(np.abs(f0)))
    # drag and inertia peak a quarter period apart: the node-wise bound adds them
    assert peak <= force.magnitude() <= 2.0 * peak


# ------------------------------------------------------------------ specs
def test_parse_force_round_trip(tmp_path):
    f = parse_force("wave", 2)
    assert isinstance(f, MorisonWave) and f.spec == "wave" and f.DEPENDS_ON_STATE
    for spec in ("wave:cd=0.8:kinematics=potential", "wave:frequency=none",
                 "wave:quadrature_points=24:phi=-0.004,0.003", "wave:wavelength=150"):
        g = parse_force(spec, 2)
        assert parse_force(g.spec, 2) == g and g != f, spec
    assert parse_force("wave:cd=0.8", 2).jacket.cd == 0.8
    assert parse_force("wave:frequency=none", 2).wave.w == pytest.approx(0.57737, rel=1e-4)
    assert parse_force("wave:kinematics=potential", 2).magnitude() < f.magnitude() / 5
    # a jacket file, with its own mode shapes, named by path
    path = tmp_path / "j.toml"
    packaged = resources.files("jacketctl") / "data" / "jacket_paper.toml"
    path.write_text(packaged.read_text().replace('"cantilever"', '"shear"'))
    g = parse_force(f"wave:{path}:cd=0.5", 2)
    assert g.jacket.modes[0].shape == "shear" and g.jacket.cd == 0.5
    assert parse_force(g.spec, 2) == g
    # for_platform takes phi from the platform
    h = MorisonWave.for_platform(P.replace(phi=(-0.004, 0.003)))
    assert h.jacket.phi == (-0.004, 0.003) and parse_force(h.spec, 2) == h
    # a jacket built in memory with other mode shapes has no spec; repr still works
    wv, jac = load_description()
    custom = MorisonWave(wv, replace(jac, n_legs=3, leg_x=()))
    with pytest.raises(ForceError, match="TOML file"):
        _ = custom.spec
    assert "custom jacket" in repr(custom)


@pytest.mark.parametrize(
    "spec, match",
    [
        ("wave:foo=1", "unknown wave key"),
        ("wave:cd=abc", "cd is not a number"),
        ("wave:cd=-1", "jacket.cd: must be >= 0"),
        ("wave:kinematics=linear", "wave.kinematics"),
        ("wave:height=0", "wave.height"),
        ("wave:frequency=none:wavenumber=none", "wave.wavenumber"),
        ("wave:quadrature_points=2.5", "quadrature_points is not an integer"),
        ("wave:phi=1.0", "jacket.phi: expected 2 values"),
        ("wave:cd=1:cd=2", "given twice"),
        ("wave:/nonexistent/j.toml", "cannot read jacket file"),
        ("wave:cd=1:/x.toml", "expected wave"),
    ],
)
def test_parse_wave_errors(spec, match):
    with pytest.raises(ForceError, match=match) as exc:
        parse_force(spec, 2)
    assert "\n" not in str(exc.value)


def test_mode_count_must_match():
    with pytest.raises(ForceError, match="2 mode shapes, the platform 3 modes"):
        parse_force("wave", 3)


# ------------------------------------------------------------------ validation
@pytest.mark.parametrize(
    "make, match",
    [
        (lambda: source_wave(height=-1.0), "wave.height: must be > 0"),
        (lambda: source_wave(depth=math.nan), "wave.depth: must be finite"),
        (lambda: source_wave(rho="x"), "wave.rho: expected a number"),
        (lambda: source_wave(kinematics="airy"), "wave.kinematics"),
        (lambda: ModeShape("bessel"), "mode.shape"),
        (lambda: ModeShape("cantilever", order=0, length=10.0), "mode.order: must be >= 1"),
        (lambda: ModeShape("shear", length=-1.0), "mode.length"),
        (lambda: ModeShape("table", s=(0.0, 2.0, 1.0), values=(0, 1, 2)), "mode.s"),
        (lambda: ModeShape("table", s=(0.0, 1.0), values=(0,)), "mode.values"),
        (lambda: Floor("", 3.0), "floor.name"),
        (lambda: Floor("f", -3.0), "floor f.elevation"),
        (lambda: flat_jacket(n_legs=0), "jacket.n_legs"),
        (lambda: flat_jacket(leg_x=(0.0, 1.0)), "jacket.leg_x: expected 4"),
        (lambda: flat_jacket(diameter=0.0), "jacket.diameter"),
        (lambda: flat_jacket(quadrature_points=0), "jacket.quadrature_points"),
        (lambda: flat_jacket(tmd_elevation=100.0), "shape defined up to 91.44 m"),
        (lambda: flat_jacket(modes=(ModeShape("table", s=(0.0, 45.72, 91.44),
                                              values=(0.0, 1.0, 0.0)),)), "zero at the TMD"),
    ],
)
def test_dataclass_validation(make, match):
    with pytest.raises(WaveError, match=match) as exc:
        make()
    assert isinstance(exc.value, ValueError) and "\n" not in str(exc.value)


def test_mode_shapes():
    # Euler-Bernoulli cantilever: clamped (psi = psi' = 0 at s = 0); mode 2's node at
    # s/L = 0.7834 (textbook value).
    m1 = ModeShape("cantilever", order=1, length=100.0)
    m2 = ModeShape("cantilever", order=2, length=100.0)
    assert abs(m1(0.0)) < 1e-12 and abs(m1(1e-4)) < 1e-8
    s = np.linspace(0, 100, 100001)
    psi2 = m2(s)
    node = s[2:][np.diff(np.sign(psi2[1:])) != 0]  # s = 0 is a zero, not a node
    assert node.size == 1 and node[0] == pytest.approx(78.34, abs=0.02)
    assert np.all(np.diff(m1(s)) > 0)  # mode 1 increases with height
    sh = ModeShape("shear", order=2, length=90.0)
    assert sh(90.0) == pytest.approx(-1.0) and sh(60.0) == pytest.approx(0.0, abs=1e-12)


# ------------------------------------------------------------------ diagnostic
def test_self_excitation_diagnostic():
    force = parse_force("wave", 2)
    x0 = np.array([10.0, 0.0, 1.0, 0.0, 0.05, 0.0])
    res = simulate(A, B, D, K_SFC, 0.0, duration=10.0, x0=x0, force=force)
    d = self_excitation(force, res, mu=0.8)
    assert d.n_points == res.t.size and d.mu == 0.8
    assert np.isfinite([d.max_ratio, d.external_max, d.motion_max, d.state_max]).all()
    # by hand from the stored forces: the motion-dependent ratio and the external size
    f0 = modal_force(force.wave, force.jacket, res.t, np.zeros((res.t.size, 2)))
    ratio = np.linalg.norm(res.f - f0, axis=1) / np.linalg.norm(res.x, axis=1)
    assert d.max_ratio == pytest.approx(ratio.max(), rel=1e-10)
    assert d.t_max_ratio == res.t[np.argmax(ratio)]
    assert d.external_max == pytest.approx(np.linalg.norm(f0, axis=1).max(), rel=1e-12)
    assert d.within_mu == (d.max_ratio <= 0.8)
    assert d.external_max > 0.0  # (5) cannot cover f(0, t)
    assert "not covered by (5)" in d.summary()
    # same numbers from (t, x) arrays, in small chunks
    e = self_excitation(force, res.t, res.x, mu=0.8, chunk=77)
    assert e == d
    # a trajectory at rest: no ratio, the external part only
    z = self_excitation(force, res.t[:50], np.zeros((50, 6)))
    assert z.max_ratio == 0.0 and z.external_max > 0 and z.within_mu is None
    with pytest.raises(ValueError, match="stride"):
        self_excitation(force, res, stride=0)


# ------------------------------------------------------------------ issue 12 section 3
from jacketctl.model import waves as W  # noqa: E402
from jacketctl.model.seas import SeaState  # noqa: E402


def test_steepness_hand_values_and_warning_once():
    wave = source_wave()
    st = W.wave_steepness(wave)
    k_deep = 1.8**2 / G  # tanh(k h) = tanh(25.2) = 1 to 1e-21: deep water
    assert st["dispersion"] == pytest.approx(12.19 * k_deep / (2 * math.pi), rel=1e-12)
    assert st["dispersion"] == pytest.approx(0.641, abs=5e-4)
    assert st["given"] == pytest.approx(12.19 / 182.88, rel=1e-12)
    assert st["limit"] == pytest.approx(1.0 / 7.0, rel=1e-12)
    force = MorisonWave(wave, flat_jacket(2))
    with pytest.warns(W.WaveSteepnessWarning, match="0.641"):
        force.params()  # the kernel takes them: warned, never refused
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        force.params()  # once per force object
        gentle = MorisonWave(source_wave(height=1.0, frequency=None), flat_jacket(2))
        gentle.params()  # H/L = 1/182.88: no warning
    assert gentle.steepness_warning is None


def test_sea_steepness_hand_values():
    wave = source_wave()
    sea = SeaState("jonswap", hs=6.0, tp=3.2)
    lp = G * 3.2**2 / (2 * math.pi)  # deep water at Tp = 3.2 s (k h ~ 30)
    assert W.sea_steepness(sea, wave) == pytest.approx(6.0 / lp, rel=1e-9)
    from jacketctl.model.forces import IrregularWave

    f = IrregularWave(sea, MorisonWave(wave, flat_jacket(2)))
    with pytest.warns(W.WaveSteepnessWarning, match="Hs/Lp"):
        f.params()
    assert W.check_sea_steepness(SeaState("jonswap", hs=2.0, tp=10.0), wave) is None


def test_auto_quadrature_rule_and_accuracy_against_256_points():
    # the regular wave (k h = 2.6) keeps today's 16 nodes
    assert W.auto_quadrature_points(K_WAVE, 76.2) == 16
    # the rule: the chosen count meets the tolerance on exp(2 k (s - h)), the one before not
    k, h = 3.356, 76.2
    n = W.auto_quadrature_points(k, h)
    exact = -math.expm1(-2 * k * h) / (2 * k)

    def gauss(m):
        x, w = np.polynomial.legendre.leggauss(m)
        return float(np.sum(0.5 * h * w * np.exp(2 * k * (0.5 * h * (x + 1) - h))))

    lad = W.QUADRATURE_AUTO_LADDER
    assert abs(gauss(n) - exact) <= W.QUADRATURE_AUTO_RTOL * exact
    assert abs(gauss(lad[lad.index(n) - 1]) - exact) > W.QUADRATURE_AUTO_RTOL * exact
    # stated accuracy: peak modal force within 5e-4 of the peak vs a 256-node reference,
    # for a Tp = 3.5 s sea, where 16 nodes are off by > 1 % (mode 2)
    wave, jac = load_description()
    sea = SeaState("jonswap", hs=6.0, tp=3.5)
    t = np.linspace(0.0, 100.0, 1001)
    z = np.zeros((t.size, 2))
    ref = W.irregular_modal_force(sea, wave, replace(jac, quadrature_points=256), t, z)
    peak = np.max(np.abs(ref), axis=0)

    def err(q):
        f = W.irregular_modal_force(sea, wave, replace(jac, quadrature_points=q), t, z)
        return np.max(np.abs(f - ref), axis=0) / peak

    assert np.max(err(16)) > 1e-2
    assert np.max(err("auto")) <= 5e-4
    assert parse_force("wave:quadrature_points=auto", 2).jacket.quadrature_points == "auto"


def test_added_mass_matrix_hand_integral():
    wave, jac = load_description()
    jac = replace(jac, phi=tuple(P.phi))
    ma = W.added_mass_matrix(wave, jac)
    s = np.linspace(0.0, wave.depth, 200001)
    Phi = jac.mode_shapes(s)
    per = 4 * wave.rho * (jac.cm - 1.0) * math.pi * 1.2**2 / 4.0
    for i in range(2):
        for j in range(2):
            hand = per * np.trapezoid(Phi[i] * Phi[j], s)
            assert ma[i, j] == pytest.approx(hand, rel=1e-8)
    with pytest.raises(WaveError, match="Cm >= 1"):
        W.added_mass_matrix(wave, replace(jac, cm=0.88))


def test_wet_model_frequencies_modes_and_force():
    import scipy.linalg

    from jacketctl.model.forces import wet_model

    dry = MorisonWave.for_platform(P)
    ma = W.added_mass_matrix(dry.wave, dry.jacket)
    wet_p, wet_f = wet_model(P, dry)
    # independent generalised eigenproblem: w1 drops by ~21 % with the placeholder legs
    lam = scipy.linalg.eigh(np.diag(np.array(P.w) ** 2), np.eye(2) + ma, eigvals_only=True)
    np.testing.assert_allclose(wet_p.w, np.sqrt(lam), rtol=1e-12)
    drop = 1.0 - wet_p.w[0] / P.w[0]
    assert 0.20 < drop < 0.22
    # undamped coupled system with the TMD, in dry coordinates with the mass I + M_a,
    # has the eigenvalues of the wet platform's A
    und = dict(xi=(0.0, 0.0), xiT=0.0, CT=1e-300)
    Pd, Pw = P.replace(**und), wet_p.replace(**und)
    phi = np.array(P.phi)
    Minv = np.linalg.inv(np.eye(2) + ma)
    Kz = np.diag(np.array(P.w) ** 2) + P.KT * np.outer(phi, phi)
    # state [z1, z2, zT, z1', z2', zT']
    A0 = np.zeros((6, 6))
    A0[0:3, 3:6] = np.eye(3)
    A0[3:5, 0:2] = -Minv @ Kz
    A0[3:5, 2] = Minv @ (P.KT * phi)
    A0[5, 0:2] = Pd.wT**2 * phi
    A0[5, 2] = -Pd.wT**2
    ev_ref = np.sort(np.linalg.eigvals(A0).imag)  # undamped: purely imaginary
    ev_wet = np.sort(np.linalg.eigvals(Pw.matrices()[0]).imag)
    np.testing.assert_allclose(ev_wet, ev_ref, rtol=1e-9, atol=1e-9)
    # the force is projected on the wet modes: f_wet(q') = V^T f_dry(z' = V q')
    _, V = W.wet_modes(P.w, ma)
    t = np.array([0.3, 1.7])
    qdot = np.array([[0.4, -0.2], [-1.0, 0.5]])
    f_dry = modal_force(dry.wave, dry.jacket, t, qdot @ V.T)
    f_wet = modal_force(wet_f.wave, wet_f.jacket, t, qdot)
    np.testing.assert_allclose(f_wet, f_dry @ V, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(wet_f.jacket.mode_shapes(np.array([91.44]))[:, 0], wet_p.phi,
                               rtol=1e-12)
    with pytest.raises(ForceError, match="Cm >= 1"):
        wet_model(P, MorisonWave.for_platform(P, cm=0.88))


def _const_jacket(method):
    return Jacket(n_legs=4, diameter=1.2, cd=1.0, cm=2.0, tmd_elevation=91.44,
                  modes=(ModeShape("table", s=(0.0, 100.0), values=(1.0, 1.0)),), phi=(1.0,),
                  kinematics_above_swl=method, quadrature_points=24)


def test_kinematics_above_swl_hand_formulas():
    h, eta = 76.2, np.array([3.0, -2.0])
    s = np.array([h + 3.0, 0.0])
    sk, wet = W.kinematics_above_swl("wheeler", s, eta, h)
    np.testing.assert_allclose(sk, [h, 0.0])  # the surface reads z' = 0, the seabed -h
    assert wet.tolist() == [True, True]
    # z' = (z - eta) h / (h + eta) in still-water-level coordinates
    z = 40.0 - h
    sk, _ = W.kinematics_above_swl("wheeler", 40.0, 3.0, h)
    assert sk - h == pytest.approx((z - 3.0) * h / (h + 3.0), rel=1e-14)
    sk, wet = W.kinematics_above_swl("extrapolation", np.array([h + 1.0, h + 4.0]), 3.0, h)
    np.testing.assert_allclose(sk, [h, h])
    assert wet.tolist() == [True, False]
    wave = source_wave(current=0.0)
    zd = np.zeros((1, 1))
    # at a crest (t = 0: cos = 1, sin = 0, inertia zero) with a constant mode shape
    none = modal_force(wave, replace(_const_jacket("none"), quadrature_points=24),
                       [0.0], zd)[0, 0]
    whe = modal_force(wave, _const_jacket("wheeler"), [0.0], zd)[0, 0]
    a = 0.5 * wave.height
    assert whe == pytest.approx((h + a) / h * none, rel=1e-12)  # s = s' (h + eta) / h
    ext = modal_force(wave, _const_jacket("extrapolation"), [0.0], zd)[0, 0]
    u_top = float(wave.velocity_amplitude(h))
    hand = none + 4 * a * 0.5 * wave.rho * 1.0 * 1.2 * u_top**2
    assert ext == pytest.approx(hand, rel=1e-3)  # Gauss on [0, h + a] vs the split integral
    # trough (cos = -1): wetted to h - a
    tt = [math.pi / wave.w]
    none_t = modal_force(wave, replace(_const_jacket("none"), quadrature_points=24), tt, zd)
    whe_t = modal_force(wave, _const_jacket("wheeler"), tt, zd)
    assert whe_t[0, 0] == pytest.approx((h - a) / h * none_t[0, 0], rel=1e-9)
    # simulated by its own kernel kind (tests/simulation/test_kernel_surface.py)
    f = MorisonWave(wave, _const_jacket("wheeler"))
    assert f.KIND == KIND_SURFACE and f.params().size > 0
    assert parse_force("wave:kinematics_above_swl=wheeler", 2).jacket.kinematics_above_swl \
        == "wheeler"
