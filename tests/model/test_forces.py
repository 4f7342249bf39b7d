"""Tests of the force models and their spec strings (f(x, t) of eq. (3))."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from jacketctl.model.forces import ForceError, ForceModel, Harmonic, NoForce, parse_force


def test_none():
    f = parse_force("none", 2)
    assert isinstance(f, NoForce) and f.spec == "none"
    np.testing.assert_array_equal(f(np.ones(6), 1.0), np.zeros(2))
    assert parse_force("  NONE ", 3) == NoForce()


def test_harmonic_values():
    f = parse_force("harmonic:0.5:1.8:1", 2)
    assert isinstance(f, Harmonic) and (f.amp, f.freq, f.mode) == (0.5, 1.8, 1)
    x = np.zeros(6)
    for t in (0.0, 0.3, 7.7):
        np.testing.assert_array_equal(f(x, t), [0.5 * math.sin(1.8 * t), 0.0])
    g = Harmonic(2.0, 3.0, 2)
    np.testing.assert_array_equal(g(x, 0.5), [0.0, 2.0 * math.sin(1.5)])
    assert g.params().tolist() == [2.0, 3.0, 1.0]
    assert Harmonic(1, 0, 1)(x, 3.0)[0] == 0.0  # freq = 0 is allowed (f = 0)


@pytest.mark.parametrize(
    "spec, match",
    [
        ("", "unknown force"),
        ("waves", "unknown force"),
        ("none:1", "no fields"),
        ("harmonic", "3 fields"),
        ("harmonic:1:2", "3 fields"),
        ("harmonic:1:2:1:4", "3 fields"),
        ("harmonic:a:2:1", "AMP is not a number"),
        ("harmonic:1:b:1", "FREQ is not a number"),
        ("harmonic:nan:2:1", "AMP must be finite"),
        ("harmonic:1:inf:1", "FREQ must be finite"),
        ("harmonic:1:-2:1", "FREQ must be >= 0"),
        ("harmonic:1:2:1.5", "MODE is not an integer"),
        ("harmonic:1:2:0", "out of range 1..2"),
        ("harmonic:1:2:3", "out of range 1..2"),
    ],
)
def test_parse_errors(spec, match):
    with pytest.raises(ForceError, match=match) as exc:
        parse_force(spec, 2)
    assert isinstance(exc.value, ValueError)
    assert "\n" not in str(exc.value)


def test_parse_rejects_non_string():
    with pytest.raises(ForceError):
        parse_force(1.0, 2)  # type: ignore[arg-type]


def test_constructor_errors_and_validate():
    with pytest.raises(ForceError):
        Harmonic(math.nan, 1.0, 1)
    with pytest.raises(ForceError):
        Harmonic(1.0, -1.0, 1)
    with pytest.raises(ForceError):
        Harmonic(1.0, 1.0, 0)
    with pytest.raises(ForceError):
        Harmonic(1.0, 1.0, True)
    with pytest.raises(ForceError, match="out of range"):
        Harmonic(1.0, 1.0, 3).validate(2)
    with pytest.raises(ForceError, match="out of range"):
        Harmonic(1.0, 1.0, 3)(np.zeros(6), 0.0)
    with pytest.raises(ForceError):
        NoForce()(np.zeros(3), 0.0)  # not a 2 N + 2 state


def test_base_class_is_abstract():
    f = ForceModel()
    with pytest.raises(NotImplementedError):
        f.params()
    with pytest.raises(NotImplementedError):
        f(np.zeros(6), 0.0)


def test_equality_and_repr():
    assert Harmonic(1, 2, 1) == Harmonic(1.0, 2.0, 1)
    assert Harmonic(1, 2, 1) != Harmonic(1, 2, 2)
    assert Harmonic(1, 2, 1) != NoForce()
    assert hash(Harmonic(1, 2, 1)) == hash(Harmonic(1.0, 2.0, 1))
    assert "harmonic:1.0:2.0:1" in repr(Harmonic(1, 2, 1))


finite = st.floats(allow_nan=False, allow_infinity=False, width=64)


@settings(max_examples=200)
@given(amp=finite, freq=finite.map(abs), n_modes=st.integers(1, 6), data=st.data())
def test_spec_round_trip(amp, freq, n_modes, data):
    mode = data.draw(st.integers(1, n_modes))
    f = Harmonic(amp, freq, mode)
    g = parse_force(f.spec, n_modes)
    assert g == f and g.spec == f.spec


def test_kernel_matches_reference():
    # The compiled if-chain evaluates each kind like its pure-Python __call__.
    from jacketctl.simulation.kernel import force_eval

    rng = np.random.default_rng(0)
    for model in (NoForce(), Harmonic(0.7, 1.8, 1), Harmonic(-3.0, 10.0, 2)):
        for _ in range(5):
            x, t = rng.normal(size=6), float(rng.uniform(0, 100))
            out = np.full(2, np.nan)
            force_eval(model.KIND, model.params(), x, t, out)
            np.testing.assert_allclose(out, model(x, t), rtol=1e-15, atol=0)


def test_added_mass_option():
    """added_mass = "none" (default) leaves the model as given; "legs" is the wet model."""
    from jacketctl.model.forces import MorisonWave, apply_added_mass, wet_model
    from jacketctl.model.presets import PRESETS

    P = PRESETS["paper"].platform
    f = MorisonWave.for_platform(P)
    p0, f0 = apply_added_mass(P, f)
    assert p0 is P and f0 is f
    p1, f1 = apply_added_mass(P, f, "legs")
    p2, _ = wet_model(P, f)
    assert p1 == p2 and p1.w[0] < P.w[0]
    # a 1-mode hand check: w_wet = w / sqrt(1 + m_a), m_a = n rho (Cm - 1) pi D^2/4 int Phi^2
    from jacketctl.model.platform import Platform
    from jacketctl.model.waves import Jacket

    P1 = Platform(w=(2.0,), xi=(0.01,), phi=(0.003,), wT=2.0, xiT=0.1, mT=400.0, KT=1600.0,
                  CT=160.0)
    jac = f.jacket
    j1 = Jacket(n_legs=4, diameter=1.2, cd=1.0, cm=2.0, tmd_elevation=91.44,
                modes=(jac.modes[0],), phi=(0.003,))
    w1 = MorisonWave(f.wave, j1)
    s = np.linspace(0.0, f.wave.depth, 100001)
    ma = 4 * f.wave.rho * 1.0 * math.pi * 0.36 * np.trapezoid(j1.mode_shapes(s)[0] ** 2, s)
    pw, _ = apply_added_mass(P1, w1, "legs")
    assert pw.w[0] == pytest.approx(2.0 / math.sqrt(1.0 + ma), rel=1e-9)
    assert pw.phi[0] == pytest.approx(0.003 / math.sqrt(1.0 + ma), rel=1e-9)
    with pytest.raises(ForceError, match="added_mass"):
        apply_added_mass(P, f, "hull")
    with pytest.raises(ForceError, match="Cm >= 1"):
        apply_added_mass(P, MorisonWave.for_platform(P, cm=0.88), "legs")
