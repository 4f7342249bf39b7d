"""CLI contracts: JSON keys, exit codes, one-line errors, lazy imports."""

import json
import os
import subprocess
import sys

import numpy as np
import pytest

from cli_run import run, run_json
from jacketctl.model.presets import PRESETS

PAPER_SFC = "-12218,1066,44527,1782,-4894,-11949"


def test_model_json(capsys):
    d = run_json(capsys, "model")
    assert d["schema"] == 1 and isinstance(d["version"], str)
    A, B, D = PRESETS["paper"].platform.matrices()
    np.testing.assert_array_equal(np.array(d["A"]), A)
    np.testing.assert_array_equal(np.array(d["B"]), B)
    np.testing.assert_array_equal(np.array(d["D"]), D)
    for k in ("w1", "w2", "xi1", "xi2", "wT", "xiT", "mT", "KT", "CT", "phi1", "phi2"):
        assert k in d["params"]


def test_model_text(capsys):
    code, out, _ = run(capsys, "model")
    assert code == 0 and "A =" in out


def test_config_override(capsys, tmp_path):
    f = tmp_path / "c.toml"
    f.write_text("mT = 400.0\n")
    d = run_json(capsys, "model", "--config", str(f))
    assert d["params"]["mT"] == 400.0
    assert d["B"][5] == pytest.approx(1 / 400.0)
    # KT no longer matches mT wT^2: a warning, not a failure
    assert any("KT" in w for w in d["warnings"])


@pytest.mark.parametrize(
    "argv,code,needle",
    [
        (["model", "--preset", "nope"], 2, "unknown preset"),
        (["model", "--config", "/no/such/file.toml"], 2, "not found"),
        (["margin", "--gain", "1,2,3"], 2, "expected 6"),
        (["margin", "--gain", "nonsense"], 2, "neither"),
        (["margin", "--gain", "paper-sfc", "--tau-max", "-1"], 2, "tau-max"),
        (["margin", "--gain", "0,0,0,0,0,1e9"], 3, "stabilise"),
        (["simulate", "--gain", "paper-sfc", "--tau", "-0.1"], 2, "tau"),
        (["simulate", "--gain", "paper-sfc", "--tau", "0", "--x0", "1,2"], 2, "x0"),
        (["simulate", "--gain", "paper-sfc", "--tau", "0", "--force", "bad:1"], 2, "force"),
        (["simulate", "--gain", "paper-sfc", "--tau", "0", "--duration", "10",
          "--window", "5,20"], 2, "window"),
        (["simulate", "--gain", "paper-sfc"], 2, "--tau"),
        (["frobnicate"], 2, "invalid choice"),
    ],
)
def test_errors_one_line(capsys, argv, code, needle):
    c, out, err = run(capsys, *argv)
    assert c == code
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert needle in lines[0]
    assert "Traceback" not in err
    c, out, err = run(capsys, *argv, "--json")
    assert c == code
    assert needle in json.loads(out)["error"]


def test_negative_leading_values(capsys):
    d = run_json(capsys, "margin", "--gain", PAPER_SFC)
    d2 = run_json(capsys, "margin", "--gain", "paper-sfc")
    assert d["delay_margin_s"] == d2["delay_margin_s"]


def test_margin_json_contract(capsys):
    d = run_json(capsys, "margin", "--gain", "paper-sfc", "--roots-at", "0.02")
    for k in ("delay_margin_s", "crossover_rad_s", "stable_at_zero", "crossings",
              "stability_intervals", "roots"):
        assert k in d
    assert d["stable_at_zero"] is True
    assert 0 < d["delay_margin_s"] < 1
    c0 = d["crossings"][0]
    assert set(c0) >= {"omega_rad_s", "tau_s", "direction"}
    assert c0["tau_s"] == pytest.approx(d["delay_margin_s"])
    assert c0["direction"] == "destabilising"
    assert d["stability_intervals"][0][0] == 0.0
    assert d["stability_intervals"][0][1] == pytest.approx(d["delay_margin_s"])
    # at tau = 0.02 < margin every reported root is in the left half plane
    assert all(re < 0 for re, _ in d["roots"])


def test_simulate_json_contract(capsys, tmp_path):
    out = tmp_path / "traj.csv"
    d = run_json(capsys, "simulate", "--gain", "paper-sfc", "--tau", "0,0.01",
                 "--duration", "5", "--x0", "-0.1,0,0,0,0,0", "--force", "harmonic:1:1.8:1",
                 "--output", str(out))
    assert isinstance(d, list) and len(d) == 2
    for row, tau in zip(d, (0.0, 0.01), strict=True):
        assert row["schema"] == 1
        assert row["tau_s"] == tau
        for k in ("duration_s", "window_s", "floors_pp_m", "control_range_n",
                  "stroke_range_m", "diverged", "diverged_at_s", "wall_s"):
            assert k in row
        assert row["window_s"] == [0.0, 5.0]
        assert row["diverged"] is False and row["diverged_at_s"] is None
        assert len(row["floors_pp_m"]) == 1
    files = sorted(p.name for p in tmp_path.iterdir())
    assert files == ["traj_tau0.01.csv", "traj_tau0.csv"]
    header = (tmp_path / "traj_tau0.csv").read_text().splitlines()[0]
    assert header == "t,x1,x2,x3,x4,x5,x6,u,f1,f2"
    data = np.loadtxt(tmp_path / "traj_tau0.01.csv", delimiter=",", skiprows=1)
    assert data[0, 0] == 0.0 and data[-1, 0] == pytest.approx(5.0)
    assert data[0, 1] == -0.1
    # the actuator starts at t = 0 with no past input: u(t - tau) = 0 until tau
    assert np.all(data[data[:, 0] < 0.01 - 1e-12, 7] == 0.0)


def test_simulate_json_floor_accelerations(capsys):
    # New keys (old ones unchanged): per floor, m/s^2 and g. In the harmonic steady state at
    # w_f every floor moves as Y sin(w_f t + p): peak |a| = w_f^2 pp / 2, RMS a = w_f^2 RMS y.
    wf = 1.3
    (row,) = run_json(capsys, "simulate", "--gain", "paper-sfc", "--tau", "0.02",
                      "--duration", "240", "--force", f"harmonic:0.5:{wf}:1",
                      "--window", f"{240 - 20 * np.pi / wf},240")
    for k in ("floors_pp_m", "floors_rms_m", "control_range_n", "stroke_range_m"):
        assert k in row
    pp, rms = np.array(row["floors_pp_m"]), np.array(row["floors_rms_m"])
    peak, arms = np.array(row["floors_accel_peak_m_s2"]), np.array(row["floors_accel_rms_m_s2"])
    assert peak.shape == pp.shape == (1,) and pp[0] > 1e-3  # a real response
    np.testing.assert_allclose(peak, wf * wf * pp / 2, rtol=1e-4)
    np.testing.assert_allclose(arms, wf * wf * rms, rtol=1e-4)
    np.testing.assert_allclose(row["floors_accel_peak_g"], peak / 9.80665, rtol=1e-12)
    np.testing.assert_allclose(row["floors_accel_rms_g"], arms / 9.80665, rtol=1e-12)


def test_simulate_single_tau_is_list_and_diverged(capsys):
    d = run_json(capsys, "simulate", "--gain", "paper-sfc", "--tau", "0.2", "--duration", "60",
                 "--x0", "0.1,0,0,0,0,0")
    assert isinstance(d, list) and len(d) == 1
    assert d[0]["diverged"] is True
    assert 0 < d[0]["diverged_at_s"] <= 60


def test_help_and_light_commands_do_not_import_heavy_modules():
    code = (
        "import sys, io, contextlib\n"
        "from jacketctl.cli import main\n"
        "with contextlib.redirect_stdout(io.StringIO()):\n"
        "    main(['--help']); main(['model', '--json'])\n"
        "    main(['margin', '--gain', 'paper-sfc', '--json'])\n"
        "heavy = [m for m in ('numba', 'cvxpy', 'control') if m in sys.modules]\n"
        "print(','.join(heavy))\n"
    )
    env = dict(os.environ)
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env,
                       check=True)
    assert r.stdout.strip() == ""


def test_console_script_help():
    r = subprocess.run([sys.executable, "-m", "jacketctl.cli", "--help"], capture_output=True,
                       text=True)
    assert r.returncode == 0 and "simulate" in r.stdout


def test_unwritable_output_is_a_one_line_user_error(capsys):
    for argv in (["reproduce", "--out", "/proc/nonexistent/x"],
                 ["compare", "--out", "/proc/nonexistent/x"],
                 ["simulate", "--gain", "paper-sfc", "--tau", "0", "--duration", "1",
                  "--output", "/proc/nonexistent/x.csv"]):
        c, out, err = run(capsys, *argv)
        assert c == 2, argv
        assert len(err.strip().splitlines()) == 1 and "Traceback" not in err


def test_compare_with_actuator_limits(capsys):
    d = run_json(capsys, "compare", "--tau", "0", "--duration", "30", "--force-max", "2e4",
                 "--stroke-max", "5", "--no-figures")
    assert d["limits"]["force_max_n"] == 2e4
    rows = {r["controller"]: r for r in d["rows"]}
    sfc = rows["SFC (published)"]
    assert sfc["control_range_n"] <= 4e4 * (1 + 1e-12)
    assert sfc["saturated_fraction"] > 0 and sfc["stroke_limit_hit"] is True
    for r in d["rows"]:
        for k in ("controller", "tau_s", "floors_pp_m", "control_range_n", "diverged",
                  "delay_margin_s"):
            assert k in r
