"""CLI: preset files (--preset FILE), calibrate's outputs, extreme parameter values."""

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from cli_run import run

# ------------------------------------------------------------------ extreme values
EXTREMES = [("w1 = 1e308", "w1"), ("mT = 1e-300", "mT"), ("xi1 = 1e6", "xi1"),
            ("KT = 1e308", "KT"), ("w2 = 1e-300", "w2"), ("xiT = 1e6", "xiT")]


@pytest.mark.parametrize("line,key", EXTREMES)
@pytest.mark.parametrize("command", [["model"], ["margin", "--gain", "paper-sfc"]])
def test_extreme_config_values_one_line_naming_the_key(capsys, tmp_path, line, key, command):
    cfg = tmp_path / "c.toml"
    cfg.write_text(line + "\n")
    code, out, err = run(capsys, *command, "--config", str(cfg))
    assert code == 2 and out == ""
    assert err.count("\n") == 1 and err.startswith(f"jacketctl: error: {key}: out of range")
    code, out, err = run(capsys, *command, "--config", str(cfg), "--json")
    assert code == 2 and err.count("\n") == 1
    assert json.loads(out)["error"].startswith(f"jacketctl: error: {key}:")


def _cli(*argv, cwd=None):
    env = dict(os.environ)
    src = str(Path(__file__).resolve().parents[2] / "src")
    env["PYTHONPATH"] = src + os.pathsep + env.get("PYTHONPATH", "")
    return subprocess.run([sys.executable, "-m", "jacketctl", *argv], capture_output=True,
                          text=True, env=env, cwd=cwd)


def test_extreme_values_stderr_is_one_line_without_warnings(tmp_path):
    """In a real process (warnings go to stderr there): one line, no RuntimeWarning."""
    for line, key in EXTREMES[:3]:
        cfg = tmp_path / "c.toml"
        cfg.write_text(line + "\n")
        r = _cli("margin", "--gain", "paper-sfc", "--config", str(cfg))
        assert r.returncode == 2
        assert "RuntimeWarning" not in r.stderr and "Traceback" not in r.stderr
        assert r.stderr.count("\n") == 1 and f"error: {key}:" in r.stderr, r.stderr


def test_large_but_valid_mismatch_prints_a_short_percentage(capsys, tmp_path):
    cfg = tmp_path / "c.toml"
    cfg.write_text("mT = 1e-6\n")
    code, _, err = run(capsys, "model", "--config", str(cfg))
    assert code == 0
    lines = err.strip().splitlines()  # the KT and the CT warning
    assert len(lines) == 2 and "4.69e+10 %" in lines[0] and all(len(x) < 140 for x in lines)


def test_verify_json_failure_also_prints_the_stderr_line(capsys, tmp_path):
    from jacketctl.io.designfile import save_design
    from jacketctl.io.gains import NAMED_GAINS

    cert = tmp_path / "cert.toml"
    save_design(cert, gain=NAMED_GAINS["paper-sfc"], kind="sfc", mu=0.8,
                certificate={"P": -np.eye(6)})
    code, out, err = run(capsys, "verify", "--gain", "paper-sfc", "--certificate", str(cert),
                         "--json")
    assert code == 3
    d = json.loads(out)
    assert d["certified"] is False and d["error"].startswith("not certified")
    assert err.count("\n") == 1 and err.startswith("jacketctl: error: not certified")


# ------------------------------------------------------------------ --preset FILE
def _sim(capsys, preset, *extra):
    code, out, err = run(capsys, "simulate", "--preset", preset, "--gain", "paper-sfc",
                         "--tau", "0,0.02", "--force", "wave", "--duration", "20", *extra,
                         "--json")
    assert code == 0, err
    return [{k: v for k, v in r.items() if k != "wall_s"} for r in json.loads(out)]


def test_preset_file_round_trips_through_every_command(capsys, tmp_path, monkeypatch):
    from jacketctl.model.presets import preset_path

    monkeypatch.chdir(tmp_path)
    (tmp_path / "jacketctl-calibrated.toml").write_text(
        preset_path("paper-calibrated").read_text(encoding="utf-8"))
    assert _sim(capsys, "./jacketctl-calibrated.toml") == _sim(capsys, "paper-calibrated")
    for cmd in (["model"], ["margin", "--gain", "paper-sfc"]):
        a = run(capsys, *cmd, "--preset", "jacketctl-calibrated.toml", "--json")
        b = run(capsys, *cmd, "--preset", "paper-calibrated", "--json")
        assert a[0] == b[0] == 0 and a[1] == b[1]


def test_bad_preset_file_is_one_line_exit_2(capsys, tmp_path):
    f = tmp_path / "p.toml"
    f.write_text("[platform]\nw1 = 1e308\n")
    code, out, err = run(capsys, "model", "--preset", str(f))
    assert code == 2 and err.count("\n") == 1
    assert err.startswith(f"jacketctl: error: {f}: platform.w1: out of range")
    code, out, err = run(capsys, "model", "--preset", str(tmp_path / "nope.toml"), "--json")
    assert code == 2 and "preset file not found" in json.loads(out)["error"]


# ------------------------------------------------------------------ calibrate's outputs
@pytest.fixture()
def quick_calibrate(monkeypatch):
    """A test double of the least-squares fit: each kinematics form's fit as stored in the
    packaged preset (a real run's results: values, residuals, simulated figures), so the
    CLI's outputs and exit codes are tested in milliseconds. The real calibrate() still
    chooses between the forms. (The fit itself: tests/studies/test_calibrate.py.)"""
    from jacketctl.model.presets import PRESETS, get_preset
    from jacketctl.studies import calibrate as cal

    stored = get_preset("paper-calibrated").calibration
    P = PRESETS["paper"].platform
    mode2 = cal._mode2_floor_shape(P)

    def fit(kin, **kw):
        (rec,) = [f for f in stored["fits"] if f["kinematics"] == kin]
        floors = cal._floor_map(rec["values"], P, mode2)
        # identifiability is stored for the chosen fit only
        ident = (dict(stored["identifiability"]) if rec["values"] == stored["values"]
                 else {"pinned": [], "note": "test double"})
        return cal.CalibrationFit(
            kinematics=kin, values=dict(rec["values"]), simulated=dict(rec["simulated"]),
            residuals=dict(rec["residuals"]),
            floors=tuple((float(a), float(b)) for a, b in floors),
            within_tolerance=rec["within_2_percent"], at_bounds=tuple(rec["at_bounds"]),
            identifiability=ident, nfev=rec["nfev"], wall_s=0.0, message=rec["message"])

    monkeypatch.setattr(cal, "fit", fit)
    return stored


def _package_data_state():
    from importlib import resources

    d = resources.files("jacketctl") / "data"
    return sorted((p.name, p.read_bytes()) for p in d.iterdir() if p.is_file())


def test_calibrate_writes_in_the_working_directory_only(capsys, tmp_path, monkeypatch,
                                                        quick_calibrate):
    monkeypatch.chdir(tmp_path)
    before = _package_data_state()
    code, out, err = run(capsys, "calibrate", "--json")
    assert code == 0, err
    d = json.loads(out)
    assert _package_data_state() == before  # the installed package is never written
    assert sorted(p.name for p in tmp_path.iterdir()) == [
        "jacketctl-calibrated-fit.json", "jacketctl-calibrated.toml"]
    assert d["preset_file"] == "jacketctl-calibrated.toml"
    assert d["report_file"] == "jacketctl-calibrated-fit.json"
    assert d["kinematics"] == "potential" and d["within_2_percent"] is True
    assert [f["kinematics"] for f in d["fits"]] == ["engineering", "potential"]
    rep = json.loads((tmp_path / "jacketctl-calibrated-fit.json").read_text())
    assert rep["schema"] == 1 and "version" in rep and rep["within_2_percent"] is True
    assert rep["values"] == d["values"] and rep["max_abs_residual"] <= 0.02
    # the written preset loads through --preset FILE and is the packaged one's fit
    from jacketctl.model.presets import get_preset

    mine, packaged = get_preset("./jacketctl-calibrated.toml"), get_preset("paper-calibrated")
    assert mine.wave["kinematics"] == packaged.wave["kinematics"]
    for k in ("cd", "cm"):
        assert mine.wave[k] == pytest.approx(packaged.wave[k], rel=1e-12)
    np.testing.assert_allclose(mine.platform.floors, packaged.platform.floors, rtol=1e-12)
    assert (mine.duration_s, mine.window_s) == (packaged.duration_s, packaged.window_s)
    assert mine.calibration["max_abs_residual"] == d["max_abs_residual"]
    a = _sim(capsys, "./jacketctl-calibrated.toml")
    b = _sim(capsys, "paper-calibrated")
    for ra, rb in zip(a, b, strict=True):
        np.testing.assert_allclose(ra["floors_pp_m"], rb["floors_pp_m"], rtol=1e-9)


def test_calibrate_out_file_and_its_report(capsys, tmp_path, monkeypatch, quick_calibrate):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "sub").mkdir()
    code, out, err = run(capsys, "calibrate", "--kinematics", "potential", "--out",
                         "sub/mine.toml")
    assert code == 0, err
    assert sorted(p.name for p in (tmp_path / "sub").iterdir()) == ["mine-fit.json",
                                                                     "mine.toml"]
    assert "wrote sub/mine-fit.json and sub/mine.toml" in out
    code, _, err = run(capsys, "calibrate", "--out", "nodir/x.toml")
    assert code == 2 and "nodir" in err and err.count("\n") == 1
    code, _, err = run(capsys, "calibrate", "--out", "x.json")
    assert code == 2 and "TOML" in err


def test_calibrate_missing_the_target_exits_3_and_writes_no_preset(capsys, tmp_path,
                                                                    monkeypatch,
                                                                    quick_calibrate):
    """The engineering kinematics misses 2 % by far (88 %): exit 3, the report says why,
    no preset claims a calibration."""
    monkeypatch.chdir(tmp_path)
    code, out, err = run(capsys, "calibrate", "--kinematics", "engineering")
    assert code == 3
    assert err.count("\n") == 1 and "missed the 2 % target" in err and "+88.3 %" in err
    assert "sfc_control_range_n" in err and "no preset written" in err
    assert [p.name for p in tmp_path.iterdir()] == ["jacketctl-calibrated-fit.json"]
    rep = json.loads((tmp_path / "jacketctl-calibrated-fit.json").read_text())
    assert rep["within_2_percent"] is False and rep["max_abs_residual"] > 0.5
    code, out, err = run(capsys, "calibrate", "--kinematics", "engineering", "--json")
    assert code == 3 and err.count("\n") == 1
    d = json.loads(out)
    assert d["preset_file"] is None and d["error"].startswith("calibration missed")
    assert not (tmp_path / "jacketctl-calibrated.toml").exists()


def test_write_preset_default_is_the_working_directory(tmp_path, monkeypatch,
                                                       quick_calibrate):
    from jacketctl.studies import calibrate as cal

    monkeypatch.chdir(tmp_path)
    chosen, fits = cal.calibrate(kinematics="potential")
    assert cal.write_preset(chosen, fits) == cal.Path("jacketctl-calibrated.toml")
    bad, bad_fits = cal.calibrate(kinematics="engineering")
    with pytest.raises(ValueError, match="no preset written"):
        cal.write_preset(bad, bad_fits, tmp_path / "x.toml")
    assert not (tmp_path / "x.toml").exists()
