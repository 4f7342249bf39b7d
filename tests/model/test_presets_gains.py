"""Presets, TOML overrides and the gain spellings."""

import numpy as np
import pytest

from jacketctl.io.designfile import load_design, save_design
from jacketctl.io.gains import NAMED_GAINS, GainError, parse_gain
from jacketctl.model.platform import ParameterError
from jacketctl.model.presets import PRESETS, ConfigError, get_preset, resolve_platform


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


# ------------------------------------------------------------------ preset files
def _packaged_text():
    from jacketctl.model.presets import preset_path

    return preset_path("paper-calibrated").read_text(encoding="utf-8")


def test_preset_file_equals_the_packaged_preset(tmp_path):
    f = tmp_path / "copy.toml"
    f.write_text(_packaged_text())
    a, b = get_preset(str(f)), get_preset("paper-calibrated")
    assert a == b  # platform, wave settings, measuring choices, provenance
    assert a.wave_force().params().tolist() == b.wave_force().params().tolist()


def _jacket_with_three_modes(path):
    from importlib import resources

    from jacketctl.model.waves import DEFAULT_JACKET

    text = (resources.files("jacketctl") / "data" / DEFAULT_JACKET).read_text()
    text += ('\n[[modes]]\nshape = "cantilever"\norder = 3\nlength = 91.44\n'
             'phi_tmd = 0.003\n')
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)


HAND = """\
# written by hand: three modes, own wave force, own floors
schema = "jacketctl.preset/1"
name = "three-modes"
base = "paper"
description = "paper + a third mode"
duration_s = 40.0
window_s = [20.0, 40.0]
mu = 0.7

[platform]
w3 = 30.0
xi3 = 0.01
phi3 = 0.003
floors = [[-0.001, 0.002, 0.001], [-0.0011, 0.0034, 0.003]]
floor_names = ["deck", "top"]

[wave]
source = "../jackets/j3.toml"
kinematics = "potential"
cd = 0.4
cm = 0.9
"""


def test_hand_written_preset_with_relative_jacket_path(tmp_path, monkeypatch):
    _jacket_with_three_modes(tmp_path / "a" / "jackets" / "j3.toml")
    (tmp_path / "a" / "presets").mkdir()
    f = tmp_path / "a" / "presets" / "p3.toml"
    f.write_text(HAND)
    elsewhere = tmp_path / "run" / "deeper"  # "../jackets" from here does not exist
    elsewhere.mkdir(parents=True)
    monkeypatch.chdir(elsewhere)  # the jacket path is relative to the preset file, not cwd
    p = get_preset(str(f))
    assert p.name == "three-modes" and p.platform.n_modes == 3 and p.mu == 0.7
    assert p.duration_s == 40.0 and p.window_s == (20.0, 40.0)
    assert p.platform.floor_names == ("deck", "top")
    assert p.wave["source"] == str((tmp_path / "a" / "jackets" / "j3.toml").resolve())
    force = p.wave_force()
    assert force.jacket.n_modes == 3 and force.wave.kinematics == "potential"
    assert force.jacket.cd == 0.4 and force.jacket.cm == 0.9


@pytest.mark.parametrize(
    "text,needle",
    [
        ("nmae = 'x'\n", r"nmae: unknown key"),
        ("schema = 'jacketctl.preset/9'\n", r"schema: expected"),
        ("base = 'pape'\n", r"base: unknown preset 'pape'"),
        ("base = 'none'\n[platform]\nw1 = 1.0\n", r"duration_s: missing"),
        ("mu = 'x'\n", r"mu: expected a number"),
        ("duration_s = true\n", r"duration_s: expected a number"),
        ("duration_s = -1.0\n", r"duration_s: must be > 0"),
        ("window_s = [100.0, 500.0]\n", r"window_s: need 0 <= start < end"),
        ("window_s = 3\n", r"window_s: expected \[start, end\]"),
        ("name = 3\n", r"name: expected a string"),
        ("platform = 3\n", r"platform: expected a table"),
        ("[platform]\nw11 = 1.0\n", r"platform\.w11: unknown parameter"),
        ("[platform]\nw1 = 'fast'\n", r"platform\.w1: expected a number"),
        ("[platform]\nw1 = 1e308\n", r"platform\.w1: out of range"),
        ("[platform]\nfloor_names = 'abc'\n", r"platform\.floor_names: expected a list"),
        ("[wave]\ncdd = 1.0\n", r"wave\.cdd: unknown key"),
        ("[wave]\ncd = 'big'\n", r"wave\.cd: expected a number"),
        ("[wave]\ncd = -1.0\n", r"wave\.cd: must be >= 0"),
        ("[wave]\nkinematics = 'airy'\n", r"wave\.kinematics: expected one of"),
        ("[wave]\nsource = 'nope.toml'\n", r"wave\.source: jacket description not found"),
        ("[wave]\nsource = 3\n", r"wave\.source: expected a string"),
        ("calibration = 1\n", r"calibration: expected a table"),
        ("mu = \n", r"not valid TOML"),
    ],
)
def test_bad_preset_file_one_line_naming_file_and_key(tmp_path, text, needle):
    f = tmp_path / "bad.toml"
    f.write_text(text)
    with pytest.raises(ConfigError, match=needle) as e:
        get_preset(str(f))
    msg = str(e.value)
    assert msg.startswith(str(f)) and "\n" not in msg


def test_preset_names_and_files():
    from jacketctl.model.presets import is_preset_file

    assert not is_preset_file("paper-calibrated")
    assert is_preset_file("x.toml") and is_preset_file("./x") and is_preset_file("d/x")
    with pytest.raises(ConfigError, match="preset file not found"):
        get_preset("./nope.toml")


def test_base_none_needs_a_complete_platform(tmp_path):
    f = tmp_path / "one.toml"
    f.write_text("base = 'none'\nduration_s = 10.0\nmu = 0.5\n[platform]\nw1 = 2.0\n"
                 "xi1 = 0.01\nphi1 = 0.01\nwT = 2.0\nxiT = 0.1\nmT = 100.0\nKT = 400.0\n"
                 "CT = 40.0\n")
    p = get_preset(str(f))
    assert p.platform.n_modes == 1 and p.name == "one" and p.window_s is None
    f.write_text("base = 'none'\nduration_s = 10.0\nmu = 0.5\n[platform]\nw1 = 2.0\n")
    with pytest.raises(ConfigError, match=r"platform\.(CT|KT|mT|phi1|wT|xi1|xiT): missing"):
        get_preset(str(f))


# ---------------------------------------------------------------- N modes (issue 12)
W4 = [1.818, 10.8683, 30.4, 59.6]
XI4 = [0.005, 0.005, 0.01, 0.01]
PHI4 = [-0.003445, 0.00344628, -0.0030, 0.0025]


def _lists(w=W4, xi=XI4, phi=PHI4) -> str:
    return f"w = {list(w)}\nxi = {list(xi)}\nphi = {list(phi)}\n"


def test_config_list_form_gives_every_mode(tmp_path):
    f = tmp_path / "c.toml"
    f.write_text(_lists())
    p = resolve_platform("paper", f)
    base = PRESETS["paper"].platform
    assert p.n_modes == 4 and p.n_states == 10
    assert p.w == tuple(W4) and p.xi == tuple(XI4) and p.phi == tuple(PHI4)
    assert (p.wT, p.mT, p.KT, p.CT) == (base.wT, base.mT, base.KT, base.CT)
    # the same platform spelled key by key from nothing
    flat = {f"{k}{i + 1}": v[i] for k, v in (("w", W4), ("xi", XI4), ("phi", PHI4))
            for i in range(4)}
    q = type(p).from_flat({**flat, "wT": p.wT, "xiT": p.xiT, "mT": p.mT, "KT": p.KT,
                           "CT": p.CT})
    for a, b in zip(p.matrices(), q.matrices(), strict=True):
        np.testing.assert_array_equal(a, b)
    # a shorter list drops the base's second mode
    f.write_text(_lists(W4[:1], XI4[:1], PHI4[:1]))
    assert resolve_platform("paper", f).n_modes == 1


@pytest.mark.parametrize("text,needle", [
    (_lists() + "w2 = 3.0\n", "w2: given twice"),
    ("w = [1.0, 2.0]\nxi = [0.1]\nphi = [1e-3, 1e-3]\n", "xi: expected 2 values"),
    ("w = [1.0, -2.0]\nxi = [0.1, 0.1]\nphi = [1e-3, 1e-3]\n", "w[1]"),
    ("w = []\n", "w: expected at least one value"),
    ("w = [1.0, 2.0, 3.0]\nxi = [0.1, 0.1, 0.1]\n", "phi3: missing"),
])
def test_config_list_form_errors(tmp_path, text, needle):
    f = tmp_path / "c.toml"
    f.write_text(text)
    with pytest.raises(ParameterError, match=needle.replace("[", r"\[")):
        resolve_platform("paper", f)


def test_preset_file_list_form_and_floors(tmp_path):
    f = tmp_path / "p4.toml"
    f.write_text('base = "paper"\n[platform]\n' + _lists()
                 + "floors = [[1e-3, 2e-3, 3e-3, 4e-3]]\nfloor_names = ['deck']\n")
    p = get_preset(str(f)).platform
    assert p.n_modes == 4 and p.floor_names == ("deck",)
    np.testing.assert_array_equal(p.output_matrix()[0, 0:8:2], [1e-3, 2e-3, 3e-3, 4e-3])
    f.write_text('base = "paper"\n[platform]\n' + _lists() + "floors = [[1e-3, 2e-3]]\n")
    with pytest.raises(ConfigError, match=r"floors\[0\]: expected 4 mode-shape values"):
        get_preset(str(f))


def test_named_gain_says_it_is_for_the_paper_model():
    with pytest.raises(GainError, match="paper-sfc: is for the 2-mode paper model") as e:
        parse_gain("paper-sfc", 10)
    assert "\n" not in str(e.value) and "4 modes (10 states)" in str(e.value)
    with pytest.raises(GainError, match=r"expected 10 gain entries \(2 N \+ 2.*N = 4"):
        parse_gain("1,2,3,4,5,6", 10)
    assert parse_gain(",".join(["1"] * 10), 10).shape == (10,)
