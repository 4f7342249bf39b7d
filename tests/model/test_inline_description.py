"""A preset's jacket description inline (``[wave.description]``): the same model and force as
the same tables in a ``[wave] source`` file, read by the one reader
(waves.description_from_dict), with one-line errors."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import tomli_w
import tomllib

from jacketctl.model.presets import ConfigError, force_from_spec, get_preset, resolve_preset
from jacketctl.simulation.kernel import simulate

DATA = Path(__file__).parents[1] / "_data"
FILE = get_preset(str(DATA / "platform4.toml"))
INLINE = get_preset(str(DATA / "platform4_inline.toml"))


def test_inline_equals_the_source_file():
    for a, b in zip(FILE.platform.matrices(), INLINE.platform.matrices(), strict=True):
        np.testing.assert_array_equal(a, b)
    fa, fb = FILE.wave_force(), INLINE.wave_force()
    np.testing.assert_array_equal(fa.params(), fb.params())
    A, B, D = FILE.platform.matrices()
    K = np.zeros(FILE.platform.n_states)
    K[0] = 2.0e4  # any gain: the two runs must agree to the last bit
    ra = simulate(A, B, D, K, 0.01, duration=2.0, force=fa, dt=0.005)
    rb = simulate(A, B, D, K, 0.01, duration=2.0, force=fb, dt=0.005)
    np.testing.assert_array_equal(ra.x, rb.x)
    assert np.ptp(ra.x[:, 0]) > 0  # the force acts
    # specs without a FILE take the inline description, as they take the source file
    for spec in ("wave:cd=0.7", "sea:jonswap:hs=2:tp=8:cm=1.5"):
        x = force_from_spec(spec, FILE.platform, FILE)
        y = force_from_spec(spec, INLINE.platform, INLINE)
        np.testing.assert_array_equal(x.params(), y.params())
        assert force_from_spec(y.spec, INLINE.platform, INLINE) == y  # spec read back
    # added mass works on an inline description as on a file
    wa = resolve_preset(FILE, added_mass="legs")
    wb = resolve_preset(INLINE, added_mass="legs")
    assert wa.platform == wb.platform and wa.platform.w[0] < FILE.platform.w[0]
    np.testing.assert_array_equal(wa.wave_force().params(), wb.wave_force().params())


def _write(tmp_path, mutate) -> Path:
    doc = tomllib.loads((DATA / "platform4_inline.toml").read_text())
    mutate(doc)
    p = tmp_path / "p.toml"
    p.write_text(tomli_w.dumps(doc))
    return p


@pytest.mark.parametrize("mutate, match", [
    (lambda d: d["wave"].update(source="jacket4.toml"), "not both"),
    (lambda d: d["wave"]["description"].update(modez=[]), r"wave\.description\.modez: unknown"),
    (lambda d: d["wave"]["description"]["jacket"].update(cdd=1.0),
     r"wave\.description\.jacket\.cdd: unknown key"),
    (lambda d: d["wave"]["description"]["jacket"].update(cd=-1.0),
     r"wave\.description\.jacket\.cd: must be >= 0"),
    (lambda d: d["wave"]["description"].pop("jacket"), r"wave\.description: missing table"),
    (lambda d: d["wave"]["description"]["modes"].pop(), "mode shapes do not match"),
    (lambda d: d["wave"].update(description="jacket4.toml"), "wave.description"),
])
def test_inline_errors_are_one_line(tmp_path, mutate, match):
    (tmp_path / "jacket4.toml").write_text((DATA / "jacket4.toml").read_text())
    p = _write(tmp_path, mutate)
    with pytest.raises(ConfigError, match=match) as e:
        get_preset(str(p))
    assert "\n" not in str(e.value) and str(e.value).startswith(str(p))
