"""The jacket geometry as vertical members (jacketctl.model.waves.Member, Jacket.nodes): hand
formulas, marine growth, counts, the legacy form, the compiled kernel and the TOML keys.

The source's wave (spec section 1): H = 12.19 m, h = 76.2 m, lambda = 182.88 m, w = 1.8 rad/s.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import replace
from importlib import resources

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import quad

from jacketctl.model import waves as W
from jacketctl.model.forces import ForceError, IrregularWave, MorisonWave, parse_force
from jacketctl.model.seas import SeaState
from jacketctl.model.waves import Jacket, Member, ModeShape, WaveError, WaveSpec
from jacketctl.simulation.kernel import force_eval

G = 9.80665
K_WAVE = 2.0 * math.pi / 182.88
H, DEPTH, OMEGA, RHO = 12.19, 76.2, 1.8, 1025.6
L_SHAPE, S_TMD = 91.44, 91.44
PHI = (-0.003445, 0.00344628)
BL1 = 1.8751040687119611  # first root of cos x cosh x = -1 (textbook)


def wave(**kw) -> WaveSpec:
    args = dict(height=H, depth=DEPTH, wavenumber=K_WAVE, frequency=OMEGA, current=0.122,
                rho=RHO, g=G)
    args.update(kw)
    return WaveSpec(**args)


def cantilever_modes(n: int = 2) -> tuple[ModeShape, ...]:
    return tuple(ModeShape("cantilever", order=i + 1, length=L_SHAPE) for i in range(n))


def jacket(members, n_modes: int = 2, **kw) -> Jacket:
    args = dict(members=tuple(members), tmd_elevation=S_TMD, modes=cantilever_modes(n_modes),
                phi=PHI[:n_modes])
    args.update(kw)
    return Jacket(**args)


def phi1_hand(s: float) -> float:
    """Mode 1 written out independently: Euler-Bernoulli cantilever, scaled to phi1 at the TMD."""
    def psi(z):
        b = BL1 / L_SHAPE
        sig = (math.cosh(BL1) + math.cos(BL1)) / (math.sinh(BL1) + math.sin(BL1))
        return (math.cosh(b * z) - math.cos(b * z)
                - sig * (math.sinh(b * z) - math.sin(b * z)))
    return PHI[0] * psi(s) / psi(S_TMD)


def u_amp(s: float) -> float:
    """Engineering velocity amplitude (H/2) w cosh(k s) / sinh(k h), m/s."""
    return 0.5 * H * OMEGA * math.cosh(K_WAVE * s) / math.sinh(K_WAVE * DEPTH)


#: A jacket of unlike members: two leg pairs at different positions, a short conductor
#: group, a caisson through the surface (clipped at h) and a dry member above the water.
MIXED = (
    Member(name="legs A", x=-20.0, diameter=1.2, cd=1.0, cm=2.0, count=2),
    Member(name="legs B", x=20.0, diameter=1.5, cd=0.7, cm=1.6, marine_growth=0.05, count=2),
    Member(name="conductors", x=5.0, bottom=10.0, top=60.0, diameter=0.6, cd=1.2, cm=1.8,
           marine_growth=0.1, count=3),
    Member(name="caisson", x=0.0, bottom=40.0, top=85.0, diameter=2.0, cd=0.9, cm=2.2),
    Member(name="deck leg", x=0.0, bottom=80.0, top=90.0, diameter=1.0, cd=1.0, cm=2.0),
)


# ------------------------------------------------------------------ hand formulas
@pytest.mark.parametrize("growth", [0.0, 0.08])
def test_short_member_inertia_equals_the_analytic_integral(growth):
    # Cd = 0: f_1 = count rho Cm pi D_eff^2/4 int_a^b a(s, t) Phi_1(s) ds, with
    # a = -w U(s) sin(w t - k X); the integral by adaptive quadrature of hand-coded functions.
    a, b, x, D, cm, count = 22.0, 47.5, 13.0, 0.9, 1.7, 3
    jac = jacket([Member(x=x, bottom=a, top=b, diameter=D, cd=0.0, cm=cm,
                         marine_growth=growth, count=count)], quadrature_points=64)
    t = 0.83
    th = OMEGA * t - K_WAVE * x
    d_eff = D + 2 * growth
    integral, _ = quad(lambda s: -OMEGA * u_amp(s) * math.sin(th) * phi1_hand(s), a, b,
                       epsabs=0.0, epsrel=1e-13)
    hand = count * RHO * cm * math.pi * d_eff**2 / 4 * integral
    f = W.modal_force(wave(), jac, [t], np.array([[3.0, -1.0]]))  # motion: no drag (Cd = 0)
    assert f[0, 0] == pytest.approx(hand, rel=1e-12)
    # the compiled kernel reads the same per-node coefficients
    force = MorisonWave(wave(), jac)
    out = np.empty(2)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", W.WaveSteepnessWarning)
        force_eval(np.int64(force.KIND), force.params(), np.array([0, 3.0, 0, -1.0, 0, 0]),
                   t, out)
    assert out[0] == pytest.approx(hand, rel=1e-12)


def test_member_through_the_surface_is_clipped_at_the_water_level():
    # drag only, structure at rest, wave crest (t = 0, cos = 1): the load of a member from
    # a to above the water is the integral over [a, h], whatever its top
    a = 30.0
    through = [Member(bottom=a, top=None, diameter=1.1, cd=0.9, cm=0.0)]
    high = [Member(bottom=a, top=88.0, diameter=1.1, cd=0.9, cm=0.0)]
    wv = wave()
    f_through = W.modal_force(wv, jacket(through, quadrature_points=48), [0.0], np.zeros((1, 2)))
    f_high = W.modal_force(wv, jacket(high, quadrature_points=48), [0.0], np.zeros((1, 2)))
    np.testing.assert_array_equal(f_high, f_through)
    integral, _ = quad(lambda s: (0.122 + u_amp(s)) ** 2 * phi1_hand(s), a, DEPTH,
                       epsabs=0.0, epsrel=1e-13)
    hand = 0.5 * RHO * 0.9 * 1.1 * integral
    assert f_high[0, 0] == pytest.approx(hand, rel=1e-12)
    # a member entirely above the water carries nothing; a jacket with only such is refused
    dry = Member(bottom=80.0, top=90.0, diameter=1.0, cd=1.0, cm=2.0)
    both = jacket(high + [dry], quadrature_points=48)
    np.testing.assert_array_equal(W.modal_force(wv, both, [0.0], np.zeros((1, 2))), f_high)
    with pytest.raises(WaveError, match="none is below the water level"):
        W.modal_force(wv, jacket([dry]), [0.0], np.zeros((1, 2)))


def test_marine_growth_scales_drag_and_inertia():
    D, t_mg = 1.2, 0.1
    wv = wave()
    t = np.array([0.2, 1.1, 2.9])
    zd = np.array([[120.0, -30.0], [-50.0, 10.0], [0.0, 0.0]])

    def f(cd, cm, growth):
        j = jacket([Member(x=7.0, bottom=5.0, top=70.0, diameter=D, cd=cd, cm=cm,
                           marine_growth=growth, count=2)])
        return W.modal_force(wv, j, t, zd), MorisonWave(wv, j)

    r = (D + 2 * t_mg) / D
    (drag0, _), (drag1, fd) = f(1.0, 0.0, 0.0), f(1.0, 0.0, t_mg)
    (inert0, _), (inert1, fi) = f(0.0, 2.0, 0.0), f(0.0, 2.0, t_mg)
    np.testing.assert_allclose(drag1, r * drag0, rtol=1e-13)
    np.testing.assert_allclose(inert1, r**2 * inert0, rtol=1e-13)
    # the same in the kernel's packed parameters
    out = np.empty(2)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", W.WaveSteepnessWarning)
        for force, ref in ((fd, drag1), (fi, inert1)):
            for i in range(t.size):
                x = np.array([0.0, zd[i, 0], 0.0, zd[i, 1], 0.0, 0.0])
                force_eval(np.int64(force.KIND), force.params(), x, float(t[i]), out)
                np.testing.assert_allclose(out, ref[i], rtol=1e-12)
    # and in the added mass (area): ((D + 2 t) / D)^2
    j0 = jacket([Member(bottom=5.0, top=70.0, diameter=D, cd=1.0, cm=2.0)])
    j1 = jacket([Member(bottom=5.0, top=70.0, diameter=D, cd=1.0, cm=2.0, marine_growth=t_mg)])
    np.testing.assert_allclose(W.added_mass_matrix(wv, j1), r**2 * W.added_mass_matrix(wv, j0),
                               rtol=1e-13)


def test_two_members_at_one_position_equal_one_with_count_two():
    wv = wave()
    m = Member(name="a", x=3.0, bottom=12.0, top=None, diameter=1.3, cd=0.8, cm=1.9,
               marine_growth=0.02)
    two = jacket([m, replace(m, name="b")])
    one = jacket([replace(m, count=2)])
    t = np.linspace(0.0, 4.0, 9)
    zd = np.tile([40.0, -5.0], (t.size, 1))
    np.testing.assert_array_equal(W.modal_force(wv, two, t, zd), W.modal_force(wv, one, t, zd))
    np.testing.assert_array_equal(MorisonWave(wv, two).params(), MorisonWave(wv, one).params())
    sea = SeaState("jonswap", hs=3.0, tp=7.0, seed=1, components=24)
    np.testing.assert_array_equal(W.pack_irregular_params(sea, wv, two),
                                  W.pack_irregular_params(sea, wv, one))
    np.testing.assert_array_equal(W.added_mass_matrix(wv, two), W.added_mass_matrix(wv, one))
    # and twice the single member
    np.testing.assert_allclose(W.modal_force(wv, one, t, zd),
                               2 * W.modal_force(wv, jacket([m]), t, zd), rtol=1e-14)


def test_legacy_legs_equal_explicit_members_bitwise():
    wv, leg = W.load_description()
    assert leg.legacy and leg.members == (
        Member(name="legs at x = 0 m", x=0.0, diameter=1.2, cd=1.0, cm=2.0, count=4),)
    explicit = leg.with_members([Member(x=0.0, diameter=1.2, cd=1.0, cm=2.0, count=4)])
    assert not explicit.legacy and explicit.n_legs is None and explicit.cd is None
    assert explicit.common("cd") == 1.0
    spread = replace(leg, leg_x=(-20.0, -20.0, 20.0, 20.0))
    spread_m = leg.with_members([Member(x=-20.0, diameter=1.2, cd=1.0, cm=2.0, count=2),
                                 Member(x=20.0, diameter=1.2, cd=1.0, cm=2.0, count=2)])
    t = np.linspace(0.0, 5.0, 11)
    zd = np.tile([200.0, -10.0], (t.size, 1))
    sea = SeaState("pm", 4.0, 8.0, seed=3, components=32)
    for a, b in ((leg, explicit), (spread, spread_m)):
        np.testing.assert_array_equal(W.pack_params(wv, a), W.pack_params(wv, b))
        np.testing.assert_array_equal(W.modal_force(wv, a, t, zd), W.modal_force(wv, b, t, zd))
        np.testing.assert_array_equal(W.pack_irregular_params(sea, wv, a),
                                      W.pack_irregular_params(sea, wv, b))
        np.testing.assert_array_equal(W.irregular_modal_force(sea, wv, a, t, zd),
                                      W.irregular_modal_force(sea, wv, b, t, zd))
        assert W.external_bound(wv, a) == W.external_bound(wv, b)
        np.testing.assert_array_equal(W.added_mass_matrix(wv, a), W.added_mass_matrix(wv, b))
    # replace() of a legacy field re-derives the members
    assert replace(leg, cd=0.5).members[0].cd == 0.5
    assert replace(leg, n_legs=3, leg_x=()).members[0].count == 3


def test_legacy_layout_of_the_packed_parameters():
    # [w, U_ow], then per node [weight, U, cos kX, sin kX, rho Cd D/2, rho Cm A w, Phi]
    wv, leg = W.load_description()
    p = W.pack_params(wv, leg)
    s, wq = leg.quadrature(wv.depth, wv.k)
    e = p[2:].reshape(16, 8)
    assert p[0] == 1.8 and p[1] == 0.122
    np.testing.assert_array_equal(e[:, 0], 4 * wq)
    np.testing.assert_array_equal(e[:, 1], wv.velocity_amplitude(s))
    np.testing.assert_array_equal(e[:, 4], 0.5 * 1025.6 * 1.0 * 1.2)
    np.testing.assert_array_equal(e[:, 5], 1025.6 * 2.0 * 0.25 * math.pi * 1.2**2 * 1.8)
    np.testing.assert_array_equal(e[:, 6:], leg.mode_shapes(s).T)


# ------------------------------------------------------------------ kernel == reference
def _mixed(**kw) -> Jacket:
    return jacket(MIXED, quadrature_points=kw.pop("quadrature_points", 12), **kw)


def test_kernel_equals_reference_for_unlike_members_regular_wave():
    rng = np.random.default_rng(12)
    out = np.empty(2)
    for kin in ("engineering", "potential"):
        force = MorisonWave(wave(kinematics=kin), _mixed())
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", W.WaveSteepnessWarning)
            p = force.params()
        nd = force.jacket.nodes(DEPTH, K_WAVE)
        assert p.size == 2 + nd.size * 8
        # dry member: no nodes; every other member its own coefficients
        assert set(nd.member.tolist()) == {0, 1, 2, 3}
        for _ in range(15):
            x = rng.normal(size=6) * np.array([100, 300, 10, 50, 1, 1])
            t = float(rng.uniform(0, 50))
            force_eval(np.int64(force.KIND), p, x, t, out)
            np.testing.assert_allclose(out, force(x, t), rtol=1e-12,
                                       atol=1e-12 * force.magnitude())


def test_kernel_equals_reference_for_unlike_members_irregular_sea():
    rng = np.random.default_rng(5)
    out = np.empty(2)
    for q in (12, "auto"):
        sea = SeaState("jonswap", hs=4.0, tp=6.0, seed=7, components=40)
        force = IrregularWave(sea, MorisonWave(wave(), _mixed(quadrature_points=q)))
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", W.WaveSteepnessWarning)
            p = force.params()
        for _ in range(10):
            x = rng.normal(size=6) * np.array([100, 300, 10, 50, 1, 1])
            t = float(rng.uniform(0, 100))
            force_eval(np.int64(force.KIND), p, x, t, out)
            np.testing.assert_allclose(out, force(x, t), rtol=1e-12,
                                       atol=1e-12 * force.magnitude())
    # the node-wise external bound holds along a time series
    ts = np.linspace(0.0, 200.0, 2001)
    f0 = force.evaluate(ts, np.zeros((ts.size, 6)))
    assert np.max(np.abs(f0)) <= force.magnitude()


def test_external_bound_for_unlike_members():
    force = MorisonWave(wave(), _mixed())
    ts = np.linspace(0.0, 2 * math.pi / OMEGA, 2001)
    f0 = W.modal_force(force.wave, force.jacket, ts, np.zeros((ts.size, 2)))
    peak = float(np.max(np.abs(f0)))
    assert peak <= force.magnitude() <= 3.0 * peak


# ------------------------------------------------------------------ quadrature per member
def test_member_points_rule():
    jac = jacket([Member(diameter=1.0, cd=1.0, cm=2.0)], quadrature_points=16)
    assert jac.member_points(0.0, DEPTH, DEPTH) == 16  # the full depth: as given
    assert jac.member_points(0.0, DEPTH / 2, DEPTH) == 8  # scaled by the wetted length
    assert jac.member_points(30.0, 31.0, DEPTH) == W.MIN_MEMBER_POINTS  # never fewer
    assert jac.member_points(0.0, 0.7 * DEPTH, DEPTH) == math.ceil(16 * 0.7)
    one = replace(jac, quadrature_points=1)
    assert one.member_points(30.0, 31.0, DEPTH) == 1  # not more than asked
    # "auto": the rule on the member's own interval (smallest ladder count that passes)
    k = 3.356
    auto = replace(jac, quadrature_points="auto")
    a, b = 60.0, DEPTH
    n = auto.member_points(a, b, DEPTH, k)
    exact = math.exp(2 * k * (b - DEPTH)) * -math.expm1(-2 * k * (b - a)) / (2 * k)

    def gauss(m):
        x, w = np.polynomial.legendre.leggauss(m)
        s = a + 0.5 * (b - a) * (x + 1)
        return float(np.sum(0.5 * (b - a) * w * np.exp(2 * k * (s - DEPTH))))

    lad = W.QUADRATURE_AUTO_LADDER
    assert abs(gauss(n) - exact) <= W.QUADRATURE_AUTO_RTOL * exact
    assert n == lad[0] or abs(gauss(lad[lad.index(n) - 1]) - exact) > W.QUADRATURE_AUTO_RTOL * exact
    assert auto.member_points(0.0, DEPTH, DEPTH, k) == W.auto_quadrature_points(k, DEPTH)
    with pytest.raises(WaveError, match="quadrature interval"):
        W.auto_quadrature_points(k, DEPTH, interval=(10.0, 5.0))


def test_nodes_arrays():
    nd = _mixed().nodes(DEPTH, K_WAVE)
    assert all(isinstance(a, np.ndarray) and a.shape == (nd.size,)
               for a in (nd.s, nd.weight, nd.x, nd.diameter, nd.cd, nd.cm, nd.member))
    for i, m in enumerate(MIXED):
        sel = nd.member == i
        if i == 4:
            assert not sel.any()  # dry
            continue
        lo, hi = m.wetted(DEPTH)
        assert np.all((nd.s[sel] > lo) & (nd.s[sel] < hi))
        # weights sum to count x wetted length; per-node values are the member's
        assert nd.weight[sel].sum() == pytest.approx(m.count * (hi - lo), rel=1e-14)
        assert np.all(nd.diameter[sel] == m.diameter + 2 * m.marine_growth)
        assert np.all(nd.cd[sel] == m.cd) and np.all(nd.cm[sel] == m.cm)
        assert np.all(nd.x[sel] == m.x)
    np.testing.assert_array_equal(nd.drag(RHO), 0.5 * RHO * nd.cd * nd.diameter)
    np.testing.assert_array_equal(nd.inertia(RHO), RHO * nd.cm * math.pi / 4 * nd.diameter**2)


@settings(max_examples=25, deadline=None)
@given(cut=st.floats(min_value=1.0, max_value=75.0), t=st.floats(min_value=0.0, max_value=3.5),
       zd=st.floats(min_value=-300.0, max_value=300.0))
def test_splitting_a_member_changes_the_force_by_quadrature_error_only(cut, t, zd):
    # a leg [0, h] and the same leg cut at any elevation into two stacked members: the same
    # integral, so the difference is quadrature error; 64 nodes on the full depth (each
    # part gets its share, at least 4) keep it below 1e-7 of the force's scale even with
    # the |v_r| v_r kink (relative velocity changing sign along the leg)
    m = Member(x=4.0, diameter=1.2, cd=1.0, cm=2.0, count=2)
    whole = jacket([m], quadrature_points=64)
    split = jacket([replace(m, top=cut), replace(m, bottom=cut)], quadrature_points=64)
    wv = wave()
    z = np.array([[zd, -0.1 * zd]])
    fw = W.modal_force(wv, whole, [t], z)
    fs = W.modal_force(wv, split, [t], z)
    scale = W.external_bound(wv, whole)
    assert np.max(np.abs(fs - fw)) <= 1e-7 * scale  # measured: 1e-8 at worst


# ------------------------------------------------------------------ added mass
def test_added_mass_of_members_hand_formula():
    wv = wave()
    jac = jacket(MIXED, quadrature_points=12)
    ma = W.added_mass_matrix(wv, jac)
    shapes = jac.mode_shapes  # the shapes are given; the integral is by adaptive quadrature
    hand = np.zeros((2, 2))
    for m in MIXED:
        span = m.wetted(DEPTH)
        if span is None:
            continue
        per = m.count * RHO * (m.cm - 1.0) * math.pi * (m.diameter + 2 * m.marine_growth)**2 / 4
        for i in range(2):
            for j in range(2):
                v, _ = quad(lambda s, i=i, j=j: float(shapes(s)[i] * shapes(s)[j]), *span,
                            epsabs=0.0, epsrel=1e-13)
                hand[i, j] += per * v
    np.testing.assert_allclose(ma, hand, rtol=1e-11)
    # mode 1 by the hand-coded shape, for the conductors alone
    cond = jacket([MIXED[2]])
    v, _ = quad(lambda s: phi1_hand(s) ** 2, 10.0, 60.0, epsabs=0.0, epsrel=1e-13)
    assert W.added_mass_matrix(wv, cond)[0, 0] == pytest.approx(
        3 * RHO * 0.8 * math.pi * 0.8**2 / 4 * v, rel=1e-12)
    # Cm < 1 on a wetted member is refused, naming it; on a dry one it does not matter
    bad = jacket(MIXED[:1] + (replace(MIXED[2], cm=0.9),))
    with pytest.raises(WaveError, match=r"jacket.members\[1\].cm: added mass needs Cm >= 1"):
        W.added_mass_matrix(wv, bad)
    W.added_mass_matrix(wv, jacket(MIXED[:1] + (replace(MIXED[4], cm=0.5),)))


# ------------------------------------------------------------------ above the SWL
def test_extrapolation_with_a_member_ending_between_swl_and_crest():
    # constant mode shape, no current, crest (t = 0): vertical extrapolation loads a member
    # ending at h + a/2 with the surface's drag over [h, h + a/2]
    wv = wave(current=0.0)
    a = 0.5 * H
    const = (ModeShape("table", s=(0.0, 100.0), values=(1.0, 1.0)),)
    kw = dict(modes=const, phi=(1.0,), quadrature_points=24)
    base = Member(bottom=20.0, top=DEPTH + a / 2, diameter=1.2, cd=1.0, cm=2.0, count=2)
    none = W.modal_force(wv, jacket([base], 1, **kw), [0.0], np.zeros((1, 1)))[0, 0]
    ext = W.modal_force(wv, jacket([base], 1, kinematics_above_swl="extrapolation", **kw),
                        [0.0], np.zeros((1, 1)))[0, 0]
    hand = none + 2 * (a / 2) * 0.5 * RHO * 1.2 * float(wv.velocity_amplitude(DEPTH)) ** 2
    assert ext == pytest.approx(hand, rel=2e-3)  # Gauss over the kink at h
    # a member below the trough is unaffected by extrapolation (kinematics at s <= h)
    deep = replace(base, top=50.0)
    n1 = W.modal_force(wv, jacket([deep], 1, **kw), [0.0, 1.0], np.zeros((2, 1)))
    e1 = W.modal_force(wv, jacket([deep], 1, kinematics_above_swl="extrapolation", **kw),
                       [0.0, 1.0], np.zeros((2, 1)))
    np.testing.assert_allclose(e1, n1, rtol=1e-13)


# ------------------------------------------------------------------ validation, TOML
def _toml(tmp_path, jacket_body: str, name: str = "j.toml"):
    text = (resources.files("jacketctl") / "data" / "jacket_paper.toml").read_text()
    head, rest = text.split("[jacket]\n", 1)
    # keep tmd_elevation and quadrature_points of the packaged file, drop the legs
    keep = [ln for ln in rest.split("\n[[modes]]", 1)[0].splitlines()
            if ln.startswith(("tmd_elevation", "quadrature_points"))]
    modes = "\n[[modes]]" + rest.split("\n[[modes]]", 1)[1]
    path = tmp_path / name
    path.write_text(head + "[jacket]\n" + "\n".join(keep) + "\n" + jacket_body + modes)
    return path


MEMBERS_TOML = """
[[jacket.members]]
name = "legs"
x = 0.0
diameter = 1.2
cd = 1.0
cm = 2.0
marine_growth = 0.05
count = 4

[[jacket.members]]
name = "conductor"
x = 2.0
bottom = 5.0
top = 60.0
diameter = 0.6
cd = 1.0
cm = 2.0
"""


def test_toml_members(tmp_path):
    path = _toml(tmp_path, MEMBERS_TOML)
    wv, jac = W.load_description(path)
    assert jac.members == (
        Member(name="legs", x=0.0, diameter=1.2, cd=1.0, cm=2.0, marine_growth=0.05, count=4),
        Member(name="conductor", x=2.0, bottom=5.0, top=60.0, diameter=0.6, cd=1.0, cm=2.0))
    assert not jac.legacy and jac.n_legs is None and jac.leg_x == ()
    # a spec through the file: shared cd replaced on every member, round trip
    f = parse_force(f"wave:{path}:cd=0.8", 2)
    assert all(m.cd == 0.8 for m in f.jacket.members) and f.jacket.members[0].count == 4
    assert parse_force(f.spec, 2) == f and "cd=0.8" in f.spec
    # different cm across members: a flat cm is refused in one line
    unlike = MEMBERS_TOML.replace("diameter = 0.6\ncd = 1.0\ncm = 2.0",
                                  "diameter = 0.6\ncd = 1.0\ncm = 1.5")
    path2 = _toml(tmp_path, unlike, "j2.toml")
    assert W.load_description(path2)[1].common("cm") is None
    with pytest.raises(ForceError, match="members have different cm") as exc:
        parse_force(f"wave:{path2}:cm=2", 2)
    assert "\n" not in str(exc.value)


@pytest.mark.parametrize(
    "body, match",
    [
        (MEMBERS_TOML.replace("count = 4", "count = 4\ncolour = 1"),
         r"jacket.members\[0\].colour: unknown key"),
        (MEMBERS_TOML.replace("cd = 1.0\ncm = 2.0\nmarine_growth", "cm = 2.0\nmarine_growth"),
         r"jacket.members\[0\].cd: missing"),
        (MEMBERS_TOML.replace("top = 60.0", "top = 3.0"), r"conductor.top: must be above"),
        (MEMBERS_TOML.replace("marine_growth = 0.05", "marine_growth = -0.05"),
         r"legs.marine_growth: must be >= 0"),
        (MEMBERS_TOML.replace("count = 4", "count = 0"), r"legs.count: must be >= 1"),
        (MEMBERS_TOML.replace("diameter = 0.6", "diameter = 0"), r"conductor.diameter"),
        ("n_legs = 4\n" + MEMBERS_TOML, r"jacket.n_legs: 4 conflicts with the members"),
        ("cd = 0.7\n" + MEMBERS_TOML, r"jacket.cd: 0.7 conflicts with the members"),
        ("diameter = 1.2\n" + MEMBERS_TOML, r"jacket.diameter: 1.2 conflicts"),
        ("leg_x = [0.0, 0.0, 0.0, 0.0, 1.0]\n" + MEMBERS_TOML, r"jacket.leg_x: conflicts"),
        ("members = 3\n", r"jacket.members: expected \[\[jacket.members\]\] tables"),
        ("", r"jacket.n_legs: missing"),
    ],
)
def test_toml_member_errors(tmp_path, body, match):
    path = _toml(tmp_path, body)
    with pytest.raises(WaveError, match=match) as exc:
        W.load_description(path)
    assert "\n" not in str(exc.value)


def test_agreeing_legacy_values_are_accepted():
    # legacy values that say what the members say are not a conflict (then left None)
    ms = [Member(x=1.0, diameter=1.0, cd=0.9, cm=1.9, count=2)]
    j = jacket(ms, n_legs=2, leg_x=(1.0, 1.0), cd=0.9, cm=1.9, diameter=1.0)
    assert j == jacket(ms)
    # dataclasses.replace of an explicit-members jacket keeps them (e.g. wet_model)
    assert replace(j, phi=(-0.004, 0.003)).members == j.members
    with pytest.raises(WaveError, match="jacket.cd: 0.5 conflicts"):
        replace(j, cd=0.5)

