"""The configuration schemas (pydantic): preset files, --config overrides, sweep files.

Every refused file gives ONE line naming the file and the key path as written in the file;
the CLI prints it with exit 2 and no traceback. The schemas' JSON Schema documents every
field.
"""

from __future__ import annotations

import json
import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cli_run import run
from jacketctl.io.tomlfile import validate
from jacketctl.model.platform import ParameterError
from jacketctl.model.presets import (
    ConfigError,
    OverrideError,
    OverrideSchema,
    PresetFileSchema,
    get_preset,
    load_config,
    preset_from_dict,
)
from jacketctl.studies.sweep import SweepConfigError, WaveAxes, config_from_dict
from jacketctl.studies.sweep import load_config as load_sweep
from jacketctl.studies.sweep.config import (
    DesignSettings,
    MonteCarlo,
    SweepConfig,
    SweepFileSchema,
)

# (TOML text, the message after "FILE: ") -- each kind of error the brief names
PRESET_BAD = [
    ("unknown key", "mue = 0.8\n", "mue: unknown key (known: schema, name, base,"),
    ("wrong type", "mu = '0.8'\n", "mu: expected a number, got '0.8'"),
    ("bool is not a number", "duration_s = true\n", "duration_s: expected a number, got True"),
    ("numeric string", "[wave]\ncurrent = '0.5'\n", "wave.current: expected a number, got '0.5'"),
    ("bool in a list", "window_s = [true, 10.0]\n", "window_s[0]: expected a number, got True"),
    ("non-finite", "duration_s = inf\n", "duration_s: must be a finite number, got inf"),
    ("negative", "mu = -0.5\n", "mu: must be > 0, got -0.5"),
    ("nested unknown key", "[wave]\ncdd = 1.0\n", "wave.cdd: unknown key (known: source,"),
    ("nested wrong type", "[wave]\nheight = 'tall'\n", "wave.height: expected a number"),
    ("nested negative", "[platform]\nmT = -3.0\n", "platform.mT: must be > 0, got -3"),
    ("nested non-finite", "[platform]\nphi1 = nan\n", "platform.phi1: must be a finite number"),
    ("nested unknown flat key", "[platform]\nmass = 1.0\n", "platform.mass: unknown key"),
    ("list element", "window_s = [0.0, 'end']\n", "window_s[1]: expected a number, got 'end'"),
    ("list in list element", "[platform]\nfloors = [[0.1, 0.2], [0.3, true]]\n",
     "platform.floors[1][1]: expected a number, got True"),
    ("integer count", "[wave]\nquadrature_points = 2.5\n",
     "wave.quadrature_points: expected an integer, got 2.5"),
    ("table expected", "wave = 3\n", "wave: expected a table [wave], got 3"),
    ("literal", "[wave]\nkinematics = 'airy'\n",
     "wave.kinematics: expected one of 'engineering' or 'potential', got 'airy'"),
]


@pytest.mark.parametrize("what,text,msg", PRESET_BAD, ids=[w for w, _, _ in PRESET_BAD])
def test_preset_file_error_is_one_line_naming_file_and_key(tmp_path, what, text, msg):
    f = tmp_path / "p.toml"
    f.write_text(text)
    with pytest.raises(ConfigError) as e:
        get_preset(str(f))
    line = str(e.value)
    assert "\n" not in line and line.startswith(f"{f}: {msg}"), line


SWEEP_BAD = [
    ("unknown key", "nmae = 'x'\n", "nmae: unknown key (known: name, preset,"),
    ("wrong type", "duration_s = '300'\n", "duration_s: expected a number, got '300'"),
    ("bool is not a count", "batch_size = true\n", "batch_size: expected an integer, got True"),
    ("non-finite", "dt = inf\n", "dt: must be a finite number, got inf"),
    ("negative", "duration_s = -10.0\n", "duration_s: must be > 0, got -10"),
    ("nested unknown key", "[grid]\ntaus = [0.0]\n", "grid.taus: unknown key (known: controller,"),
    ("nested sub-table key", "[monte_carlo.perturb]\nw1 = -0.1\n",
     "monte_carlo.perturb.w1: must be > 0, got -0.1"),
    ("nested bool", "[monte_carlo]\ntmd_consistent = 'yes'\n",
     "monte_carlo.tmd_consistent: expected true or false, got 'yes'"),
    ("list element", "[wave]\nfrequency_rad_s = [1.6, 1.7, 'x']\n",
     "wave.frequency_rad_s[2]: expected a number, got 'x'"),
    ("list element negative", "[grid]\ntau_s = [0.0, -0.02]\n",
     "grid.tau_s[1]: must be >= 0, got -0.02"),
    ("single value for a list", "[grid]\ntau_s = -0.02\n", "grid.tau_s: must be >= 0, got -0.02"),
    ("list element literal", "[design]\nredesign = ['mu', 'tua']\n",
     "design.redesign[1]: expected one of 'mu', 'platform' or 'tau', got 'tua'"),
    ("range shape", "[monte_carlo.ranges]\ntau_s = [0.1]\n",
     "monte_carlo.ranges.tau_s: expected [lo, hi], got [0.1]"),
    ("range axis", "[monte_carlo.ranges]\ndepth = [1.0, 2.0]\n",
     "monte_carlo.ranges.depth: expected one of 'tau_s',"),
    ("cross-field", "[wave]\nkind = 'jonswap'\nhs_m = 2.0\n",
     "wave.hs_m: an irregular sea (jonswap) needs hs_m and tp_s"),
]


@pytest.mark.parametrize("what,text,msg", SWEEP_BAD, ids=[w for w, _, _ in SWEEP_BAD])
def test_sweep_file_error_is_one_line_naming_key_and_file(tmp_path, what, text, msg):
    f = tmp_path / "s.toml"
    f.write_text(text)
    with pytest.raises(SweepConfigError) as e:
        load_sweep(f)
    line = str(e.value)
    # the key first (the CLI's message starts with it), the file at the end
    assert "\n" not in line and line.startswith(msg) and line.endswith(f"(in {f})"), line


def test_several_errors_report_the_first_and_count_the_rest(tmp_path):
    f = tmp_path / "p.toml"
    f.write_text("mu = 'x'\nduration_s = -1.0\n[wave]\ncd = 'y'\n")
    with pytest.raises(ConfigError, match=r": duration_s: must be > 0, got -1 \(and 2 more\)$"):
        get_preset(str(f))
    s = tmp_path / "s.toml"
    s.write_text("dt = -1.0\n[grid]\ntau_s = ['a', 'b']\n")
    with pytest.raises(SweepConfigError, match=r"^dt: must be > 0, got -1 \(and 2 more, in "):
        load_sweep(s)


@pytest.mark.parametrize("text,msg", [
    ("KT = 'stiff'\n", "KT: expected a number, got 'stiff'"),
    ("w2 = -1.0\n", "w2: must be > 0, got -1"),
    ("xi1 = inf\n", "xi1: must be a finite number, got inf"),
    ("floor_names = ['a', 2]\n", "floor_names[1]: expected a string, got 2"),
    ("mass = 3.0\n", "mass: unknown key (known: wT, xiT, mT, KT, CT, floors, floor_names, "
     "w<i>, xi<i>, phi<i> for mode i)"),
    ("[deck]\nmT = 1.0\n", "deck: tables are not allowed"),
])
def test_override_file_errors(tmp_path, text, msg):
    f = tmp_path / "c.toml"
    f.write_text(text)
    with pytest.raises(OverrideError) as e:
        load_config(f)
    # both a bad file (ConfigError) and a bad parameter (ParameterError, as before)
    assert isinstance(e.value, ConfigError) and isinstance(e.value, ParameterError)
    assert str(e.value).startswith(f"{f}: {msg}")


def test_override_values_come_back_as_floats(tmp_path):
    f = tmp_path / "c.toml"
    f.write_text("mT = 500\nphi1 = -0.004\nfloor_names = ['deck']\n")
    assert load_config(f) == {"mT": 500.0, "phi1": -0.004, "floor_names": ["deck"]}
    assert isinstance(load_config(f)["mT"], float)


@pytest.mark.parametrize("argv_of,text,needle", [
    (lambda f: ["model", "--preset", f], "[wave]\ncd = inf\n", "p.toml: wave.cd: must be a finite"),
    (lambda f: ["model", "--config", f], "mT = true\n", "p.toml: mT: expected a number, got True"),
    (lambda f: ["sweep", f, "--no-figures"], "[grid]\nmu = [0.8, 'x']\n",
     "error: grid.mu[1]: expected a number, got 'x' (in "),
])
def test_cli_prints_one_line_exit_2(capsys, tmp_path, monkeypatch, argv_of, text, needle):
    monkeypatch.chdir(tmp_path)
    f = tmp_path / "p.toml"
    f.write_text(text)
    code, out, err = run(capsys, *argv_of(str(f)))
    assert code == 2 and "Traceback" not in err
    assert err.count("\n") == 1 and needle in err, err
    code, out, err = run(capsys, *argv_of(str(f)), "--json")
    assert code == 2 and needle in json.loads(out)["error"]


def test_configs_built_in_python_are_checked_by_the_same_schema():
    with pytest.raises(SweepConfigError, match=r"^wave\.kind: expected one of 'regular'"):
        WaveAxes(kind="swell")
    with pytest.raises(SweepConfigError, match=r"^monte_carlo\.perturb\.w1: must be > 0"):
        MonteCarlo(perturb=(("w1", -0.1),))
    with pytest.raises(SweepConfigError, match=r"^grid\.tau_s\[1\]: must be >= 0"):
        SweepConfig(name="x", tau_s=(0.0, -1.0))
    with pytest.raises(SweepConfigError, match=r"^design\.ddsfc_tau_s: expected a number"):
        DesignSettings(ddsfc_tau_s="0.08")
    d = DesignSettings(redesign=("tau", "mu", "tau"), solver="scs")
    assert d.redesign == ("mu", "tau") and d.solver == "SCS"  # normalized as from a file
    cfg = config_from_dict({"name": "n", "grid": {"controller": " passive ", "tau_s": 0.02},
                            "monte_carlo": {"samples": 2.0, "perturb": {"w1": 1}}})
    assert cfg.controller == ("passive",) and cfg.tau_s == (0.02,)
    assert cfg.monte_carlo.samples == 2 and cfg.monte_carlo.perturb == (("w1", 1.0),)


def _field_docs(schema: dict) -> list[tuple[str, str]]:
    """(path, description) of every property of a JSON Schema, $defs included."""
    out = []
    for name, d in [("", schema), *schema.get("$defs", {}).items()]:
        for key, prop in d.get("properties", {}).items():
            out.append((f"{name}.{key}", prop.get("description", "")))
    return out


@pytest.mark.parametrize("schema", [PresetFileSchema, OverrideSchema, SweepFileSchema])
def test_json_schemas_document_every_field(schema):
    js = schema.model_json_schema()
    json.dumps(js, allow_nan=False)  # strict JSON
    docs = _field_docs(js)
    assert len(docs) >= 7
    assert [p for p, d in docs if not d] == []
    # unknown keys are refused in the schema too (the platform table: typed per-mode keys)
    for name, d in [("", js), *js.get("$defs", {}).items()]:
        if "patternProperties" in d:
            assert d["additionalProperties"] == {"type": "number"}
        else:
            assert d.get("additionalProperties") is False, name


def test_preset_json_schema_states_units_and_bounds():
    js = PresetFileSchema.model_json_schema()
    props = js["properties"]
    assert props["schema"]["const"] == "jacketctl.preset/1"  # the alias, as written in files
    dur = props["duration_s"]["anyOf"][0]
    assert dur["exclusiveMinimum"] == 0 and "s" in props["duration_s"]["description"]
    wave = js["$defs"]["WaveSettings"]["properties"]
    assert wave["cd"]["anyOf"][0]["minimum"] == 0 and "m/s^2" in wave["g"]["description"]


finite = st.floats(min_value=1e-6, max_value=1e6, allow_nan=False)


@settings(max_examples=40, deadline=None)
@given(mu=finite, dur=finite, bad=st.one_of(st.booleans(), st.text(max_size=3),
                                            st.just(math.inf), st.just(-1.0)))
def test_valid_numbers_pass_and_bad_ones_never_do(mu, dur, bad):
    p = preset_from_dict({"mu": mu, "duration_s": dur})
    assert p.mu == mu and p.duration_s == dur
    with pytest.raises(ConfigError, match=r"^<dict>: mu: "):
        preset_from_dict({"mu": bad, "duration_s": dur})
    cfg = config_from_dict({"grid": {"tau_s": [0.0, mu]}, "duration_s": dur})
    assert cfg.tau_s == (0.0, mu)
    with pytest.raises(SweepConfigError, match=r"^grid\.tau_s\[1\]: "):
        config_from_dict({"grid": {"tau_s": [0.0, bad]}})


def test_validate_without_a_file_name():
    with pytest.raises(ValueError, match=r"^batch_size: must be >= 1, got 0$"):
        validate(SweepFileSchema, {"batch_size": 0}, None, ValueError)
