"""CLI: preset files (--preset FILE), calibrate's outputs, extreme parameter values."""

import json
import os
import subprocess
import sys

import numpy as np
import pytest

from jacketctl.cli import main


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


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
    src = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "src")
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
    cfg.write_text("KT = 1e100\n")
    code, _, err = run(capsys, "model", "--config", str(cfg))
    assert code == 0
    (line,) = err.strip().splitlines()
    assert "6.44e+98 %" in line and len(line) < 140


def test_verify_json_failure_also_prints_the_stderr_line(capsys, tmp_path):
    from jacketctl.designfile import save_design
    from jacketctl.gains import NAMED_GAINS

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
    from jacketctl.presets import preset_path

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
