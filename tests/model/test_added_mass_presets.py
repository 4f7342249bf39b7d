"""The added-mass option of the presets (``added_mass = "none" | "legs"``): one resolution
(presets.resolve_preset) gives the wet platform and the force on its modes, checked against
an independent hand computation of the wet frequencies."""

from __future__ import annotations

import math
from importlib import resources

import numpy as np
import pytest
import scipy.integrate
import scipy.linalg
import scipy.optimize
import tomllib

from jacketctl.model.forces import ForceError, IrregularWave, MorisonWave, wet_model
from jacketctl.model.presets import (
    PRESETS,
    ConfigError,
    PresetWave,
    force_from_spec,
    load_preset_file,
    resolve_platform,
    resolve_preset,
)

PAPER = PRESETS["paper"]


def _hand_wet_frequencies() -> np.ndarray:
    """w_wet of the paper preset from its jacket file by hand: Euler-Bernoulli cantilever
    shapes (roots of cos x cosh x = -1), scaled to phi at the TMD, the 2x2 added mass
    n_legs rho (Cm - 1) pi D^2/4 int_0^h Phi_i Phi_j ds by adaptive quadrature, then the
    generalised eigenproblem diag(w^2) v = w_wet^2 (I + M_a) v."""
    doc = tomllib.loads((resources.files("jacketctl") / "data" / "jacket_paper.toml")
                        .read_text(encoding="utf-8"))
    wave, jac, modes = doc["wave"], doc["jacket"], doc["modes"]
    s_tmd = jac["tmd_elevation"]

    def shape(order: int, length: float):
        x0 = (order - 0.5) * math.pi  # the root lies near (n - 1/2) pi
        bl = scipy.optimize.brentq(lambda x: math.cos(x) * math.cosh(x) + 1.0, x0 - 0.5,
                                   x0 + 0.5)
        b = bl / length
        sig = (math.cosh(bl) + math.cos(bl)) / (math.sinh(bl) + math.sin(bl))
        return lambda s: (math.cosh(b * s) - math.cos(b * s)
                          - sig * (math.sinh(b * s) - math.sin(b * s)))

    psi = [shape(m["order"], m["length"]) for m in modes]
    phi = PAPER.platform.phi
    Phi = [lambda s, i=i: phi[i] * psi[i](s) / psi[i](s_tmd) for i in range(2)]
    per = jac["n_legs"] * wave["rho"] * (jac["cm"] - 1.0) * math.pi * jac["diameter"] ** 2 / 4
    Ma = np.array([[per * scipy.integrate.quad(lambda s, i=i, j=j: Phi[i](s) * Phi[j](s), 0.0,
                                               wave["depth"], epsabs=0, epsrel=1e-13)[0]
                    for j in range(2)] for i in range(2)])
    lam = scipy.linalg.eigh(np.diag(np.array(PAPER.platform.w) ** 2), np.eye(2) + Ma,
                            eigvals_only=True)
    return np.sqrt(lam)


def test_paper_wet_frequencies_by_hand():
    wet = resolve_preset("paper", added_mass="legs")
    np.testing.assert_allclose(wet.platform.w, _hand_wet_frequencies(), rtol=1e-10)
    assert wet.added_mass == "legs"
    assert wet.dry_platform == PAPER.platform  # the given frequencies, kept as dry
    ratio = wet.platform.w[0] / PAPER.platform.w[0]
    assert 0.78 < ratio < 0.80  # the placeholder legs lower w1 by ~21 %
    assert resolve_platform("paper", added_mass="legs") == wet.platform


def test_default_is_the_given_platform():
    assert resolve_preset("paper").platform is PAPER.platform
    assert resolve_preset("paper", added_mass="none").platform == PAPER.platform
    assert resolve_platform("paper") is PAPER.platform
    assert PAPER.added_mass == "none"


def test_wet_force_is_the_wet_model_force():
    wet = resolve_preset("paper", added_mass="legs")
    f = wet.wave_force()
    plat_ref, f_ref = wet_model(PAPER.platform, PAPER.wave_force())
    assert plat_ref == wet.platform
    assert isinstance(f, PresetWave) and f.wet
    np.testing.assert_array_equal(f.params(), f_ref.params())
    # every route to the force on this platform is the wet one: plain "wave", its own
    # spec read back, a wave spec with keys, and a sea's base
    assert force_from_spec("wave", wet.platform, wet) == f
    assert force_from_spec(f.spec, wet.platform, wet) == f
    g = force_from_spec("wave:cd=0.7", wet.platform, wet)
    _, g_ref = wet_model(PAPER.platform, MorisonWave.for_platform(PAPER.platform, cd=0.7))
    np.testing.assert_array_equal(g.params(), g_ref.params())
    sea = force_from_spec("sea:jonswap:hs=2:tp=8", wet.platform, wet)
    assert isinstance(sea, IrregularWave)
    np.testing.assert_array_equal(sea.base.params(), f_ref.params())
    assert sea.spec.endswith(":added_mass=legs")
    # a harmonic force acts on the model's (wet) modes as it is
    assert force_from_spec("harmonic:1:1.8:1", wet.platform, wet).spec == "harmonic:1.0:1.8:1"


def test_wet_force_refuses_other_platforms_and_mismatched_specs():
    wet = resolve_preset("paper", added_mass="legs")
    with pytest.raises(ForceError, match="own"):
        wet.wave_force(PAPER.platform)
    with pytest.raises(ForceError, match="own"):
        force_from_spec("wave:cd=0.7", PAPER.platform, wet)
    with pytest.raises(ForceError, match="does not match"):
        force_from_spec("wave:added_mass=legs", PAPER.platform, PAPER)
    with pytest.raises(ForceError, match="does not match"):
        force_from_spec("wave:added_mass=none", wet.platform, wet)


def test_preset_file_and_config_keys(tmp_path):
    p = tmp_path / "wet.toml"
    p.write_text('schema = "jacketctl.preset/1"\n[wave]\nadded_mass = "legs"\n')
    wet = load_preset_file(p)
    assert wet.added_mass == "legs"
    assert wet.platform == resolve_preset("paper", added_mass="legs").platform
    assert wet.dry_platform == PAPER.platform
    # the CLI option overrides the file's choice; --config overrides the dry values
    assert resolve_preset(str(p), added_mass="none").platform == PAPER.platform
    c = tmp_path / "c.toml"
    c.write_text('added_mass = "legs"\nw1 = 2.0\n')
    via_config = resolve_preset("paper", c)
    dry = PAPER.platform.replace(w=(2.0, PAPER.platform.w[1]))
    assert via_config.dry_platform == dry
    assert via_config.platform == wet_model(dry, MorisonWave.for_platform(dry))[0]
    assert resolve_preset("paper", c, "none").platform == dry
    # config over a wet preset file: the file's option stays, the dry values change
    c2 = tmp_path / "c2.toml"
    c2.write_text("w1 = 2.0\n")
    assert resolve_preset(str(p), c2).platform == via_config.platform


def test_bad_added_mass_values(tmp_path):
    p = tmp_path / "low_cm.toml"
    p.write_text('schema = "jacketctl.preset/1"\n[wave]\ncm = 0.88\nadded_mass = "legs"\n')
    with pytest.raises(ConfigError, match=r"low_cm.toml: wave.added_mass: .*Cm >= 1") as e:
        load_preset_file(p)
    assert "\n" not in str(e.value)
    q = tmp_path / "typo.toml"
    q.write_text('schema = "jacketctl.preset/1"\n[wave]\nadded_mass = "hull"\n')
    with pytest.raises(ConfigError, match="wave.added_mass"):
        load_preset_file(q)
    r = tmp_path / "in_platform.toml"
    r.write_text('schema = "jacketctl.preset/1"\n[platform]\nadded_mass = "legs"\n')
    with pytest.raises(ConfigError, match=r"platform.added_mass: .*\[wave\]"):
        load_preset_file(r)
    with pytest.raises(ForceError, match="Cm >= 1"):
        resolve_preset("paper-calibrated", added_mass="legs")
    with pytest.raises(ConfigError, match="added_mass"):
        resolve_preset("paper", added_mass="hull")
