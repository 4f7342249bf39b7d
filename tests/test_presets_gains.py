"""Presets, TOML overrides and the gain spellings."""

import numpy as np
import pytest

from jacketctl.designfile import load_design, save_design
from jacketctl.gains import NAMED_GAINS, GainError, parse_gain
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
    for suffix in (".toml", ".json", ".mat"):
        f = tmp_path / f"g{suffix}"
        P = np.arange(36.0).reshape(6, 6)
        save_design(f, gain=k, kind="ddsfc", tau_s=0.08, mu=0.8,
                    certificate={"P": P, "Q": P + 1, "R": P + 2},
                    provenance={"solver": "TEST", "certified": True, "bad": float("nan")})
        np.testing.assert_array_equal(parse_gain(str(f), 6), k)
        d = load_design(f)
        assert d["kind"] == "ddsfc" and d["tau_s"] == 0.08 and d["mu"] == 0.8
        np.testing.assert_array_equal(d["certificate"]["R"], P + 2)
        assert d["provenance"]["solver"] == "TEST" and "bad" not in d["provenance"]
    f = tmp_path / "plain.cfg"
    f.write_text("gain = [1, 2, 3, 4, 5, 6]\n")
    np.testing.assert_array_equal(parse_gain(str(f), 6), [1, 2, 3, 4, 5, 6])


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
    with pytest.raises(GainError, match="not valid JSON"):
        (tmp_path / "g.json").write_text("{")
        parse_gain(str(tmp_path / "g.json"), 6)
    f = tmp_path / "g.toml"
    f.write_text("other = 1\n")
    with pytest.raises(GainError, match="no 'gain"):
        parse_gain(str(f), 6)
    f.write_text("gain = ['a']\n")
    with pytest.raises(GainError, match="list of numbers"):
        parse_gain(str(f), 6)
