"""Presets, TOML overrides and the gain spellings."""

import numpy as np
import pytest

from jacketctl.gains import NAMED_GAINS, GainError, parse_gain, save_gain_file
from jacketctl.platform import ParameterError
from jacketctl.presets import PRESETS, ConfigError, get_preset, resolve_platform


def test_config_overrides_only_named_keys(tmp_path):
    f = tmp_path / "c.toml"
    f.write_text("mT = 500.0\nphi1 = -0.004\n")
    p = resolve_platform("paper", f)
    base = PRESETS["paper"].platform
    assert p.mT == 500.0 and p.phi[0] == -0.004
    assert p.w == base.w and p.KT == base.KT
    # the default output (structure at the TMD) follows phi
    assert p.floors == (p.phi,)


@pytest.mark.parametrize(
    "text,err,needle",
    [
        ("bogus = 1\n", ParameterError, "bogus"),
        ("w3 = 1.0\n", ParameterError, "w3"),
        ("mT = -3\n", ParameterError, "mT"),
        ("xi1 = -0.1\n", ParameterError, "xi1"),
        ("KT = nan\n", ParameterError, "KT"),
        ("mT = \n", ConfigError, "TOML"),
        ("[table]\nmT = 1\n", ConfigError, "table"),
    ],
)
def test_bad_config(tmp_path, text, err, needle):
    f = tmp_path / "c.toml"
    f.write_text(text)
    with pytest.raises(err, match=needle):
        resolve_platform("paper", f)


def test_missing_config_and_preset(tmp_path):
    with pytest.raises(ConfigError, match="not found"):
        resolve_platform("paper", tmp_path / "nope.toml")
    with pytest.raises(ConfigError, match="unknown preset"):
        get_preset("nope")


def test_parse_gain_forms(tmp_path):
    k = parse_gain("paper-sfc", 6)
    np.testing.assert_array_equal(k, NAMED_GAINS["paper-sfc"])
    np.testing.assert_array_equal(parse_gain("-1,2,3e3,-4,5,6", 6), [-1, 2, 3000, -4, 5, 6])
    f = tmp_path / "g.toml"
    save_gain_file(f, k, method="test", tau_s=0.08)
    np.testing.assert_array_equal(parse_gain(str(f), 6), k)


@pytest.mark.parametrize(
    "spec,needle",
    [
        ("1,2,3", "expected 6"),
        ("1,2,x,4,5,6", "'x'"),
        ("1,2,3,4,5,inf", "finite"),
        ("no-such-gain", "neither"),
        ("", "empty"),
    ],
)
def test_parse_gain_errors(spec, needle):
    with pytest.raises(GainError, match=needle):
        parse_gain(spec, 6)


def test_gain_file_errors(tmp_path):
    f = tmp_path / "g.toml"
    f.write_text("other = 1\n")
    with pytest.raises(GainError, match="gain ="):
        parse_gain(str(f), 6)
    f.write_text("gain = ['a']\n")
    with pytest.raises(GainError, match="list of numbers"):
        parse_gain(str(f), 6)
