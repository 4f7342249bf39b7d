"""CLI: numerics never shown as physics (simulate's exact stability, step halving, step
notes, warnings) and bounded work for margin and sweeps."""

from __future__ import annotations

import json
import math

import pytest

from cli_run import run
from jacketctl import cli

X0 = "0.1,0,0,0,0,0"


def run_json(capsys, *argv):
    code, out, err = run(capsys, *argv, "--json")
    assert code == 0, err
    return json.loads(out), err


# ------------------------------------------------------------------------ margin
def test_margin_default_unchanged(capsys):
    d, _ = run_json(capsys, "margin", "--gain", "paper-sfc")
    assert len(d["crossings"]) == d["crossings_total"] == 5
    assert d["crossings_truncated"] is False
    code, out, _ = run(capsys, "margin", "--gain", "paper-sfc")
    assert code == 0 and "..." not in out and out.count("destabilising") == 5


def test_margin_huge_tau_max_is_cut(capsys):
    d, _ = run_json(capsys, "margin", "--gain", "paper-sfc", "--tau-max", "1e9")
    assert d["crossings_truncated"] is True and len(d["crossings"]) == 1000
    period = 2 * math.pi / d["crossover_rad_s"]
    assert d["crossings_total"] == math.floor((1e9 - d["delay_margin_s"]) / period) + 1
    assert d["stability_intervals"] == [[0.0, d["delay_margin_s"]]]
    code, out, _ = run(capsys, "margin", "--gain", "paper-sfc", "--tau-max", "1e9")
    assert code == 0 and f"the first 1000 of {d['crossings_total']} crossings" in out


def test_margin_walk_limit_is_a_one_line_refusal(capsys, monkeypatch):
    from jacketctl.analysis import margin as delay

    monkeypatch.setattr(delay, "MAX_EVENTS", 1)
    code, out, err = run(capsys, "margin", "--gain", "paper-sfc", "--tau-max", "1e9", "--json")
    assert code == 2 and len(err.strip().splitlines()) == 1 and "more than 1 root" in err
    assert "error" in json.loads(out)


# ---------------------------------------------------------------------- simulate
def test_simulate_reports_exact_stability(capsys):
    d, _ = run_json(capsys, "simulate", "--gain", "paper-sfc", "--tau", "0,0.02,0.05",
                    "--duration", "3", "--x0", X0)
    stable = [r["stable"] for r in d]
    assert stable == [True, True, False]
    re = [r["rightmost_root_per_s"][0] for r in d]
    assert re[0] < 0 and re[1] < 0 and re[2] == pytest.approx(1.9731, abs=1e-3)
    assert not d[2]["diverged"]  # 3 s are too short to blow up: the verdict is exact anyway
    code, out, _ = run(capsys, "simulate", "--gain", "paper-sfc", "--tau", "0,0.05",
                       "--duration", "3", "--x0", X0)
    lines = out.splitlines()
    assert code == 0 and "unstable (root +1.97 1/s)" in lines[-1]
    assert "ok, stable (root -1.17 1/s)" in lines[-2]


def test_simulate_unstable_divergence_stays_physics(capsys):
    d, err = run_json(capsys, "simulate", "--gain", "paper-sfc", "--tau", "0.1",
                      "--duration", "20", "--x0", X0)
    assert d[0]["diverged"] and d[0]["stable"] is False and d[0]["step_halvings"] == 0
    code, out, _ = run(capsys, "simulate", "--gain", "paper-sfc", "--tau", "0.1",
                       "--duration", "20", "--x0", X0)
    assert "DIVERGED at t =" in out and "; unstable (root +6.87 1/s)" in out


def test_simulate_numerical_divergence_halves_the_step(capsys):
    d, err = run_json(capsys, "simulate", "--gain", "paper-sfc", "--tau", "0", "--dt", "0.3",
                      "--x0", X0, "--duration", "50")
    r = d[0]
    assert r["stable"] is True and r["diverged"] is False
    assert r["step_halvings"] >= 1 and r["dt_s"] == 0.3 / 2 ** r["step_halvings"]
    assert r["dt_requested_s"] == 0.3 and "diverged although" in r["dt_note"]
    assert any("dt halved" in w for w in r["warnings"]) and "dt halved" in err


def test_simulate_numerical_divergence_refused_naming_dt(capsys):
    code, out, err = run(capsys, "simulate", "--gain", "paper-sfc", "--tau", "0", "--dt", "5",
                         "--x0", X0, "--duration", "50", "--json")
    assert code == 3 and len(err.strip().splitlines()) == 1
    assert "--dt" in err and "exactly stable" in err
    assert "--dt" in json.loads(out)["error"]


def test_simulate_halving_bound(capsys, monkeypatch):
    monkeypatch.setattr(cli.simulate, "_MAX_STEP_HALVINGS", 0)  # the simulate command module
    code, _, err = run(capsys, "simulate", "--gain", "paper-sfc", "--tau", "0", "--dt", "0.3",
                       "--x0", X0, "--duration", "50")
    assert code == 3 and "--dt" in err


def test_simulate_step_notes(capsys):
    d, _ = run_json(capsys, "simulate", "--gain", "paper-sfc", "--tau", "0", "--dt", "1.5",
                    "--duration", "1")
    assert d[0]["step_s"] == 1.0 and "capped to the run length" in d[0]["dt_note"]
    d, _ = run_json(capsys, "simulate", "--gain", "paper-sfc", "--tau", "0.02", "--dt", "0.3",
                    "--duration", "5", "--x0", X0)
    assert d[0]["dt_s"] < 0.3 and "fixed point" in d[0]["dt_note"]
    d, _ = run_json(capsys, "simulate", "--gain", "paper-sfc", "--tau", "0.02", "--duration", "5")
    assert d[0]["dt_note"] is None and d[0]["step_halvings"] == 0
    assert d[0]["step_s"] == d[0]["dt_s"] == d[0]["dt_requested_s"] == 0.0025
    assert d[0]["warnings"] == []


def test_simulate_warns_delay_beyond_run(capsys):
    d, err = run_json(capsys, "simulate", "--gain", "paper-sfc", "--tau", "0.02,30",
                      "--duration", "10", "--x0", X0)
    assert d[0]["warnings"] == [] and any("never acts" in w for w in d[1]["warnings"])
    assert err.count("never acts") == 1
    assert d[1]["stable"] is False and d[1]["rightmost_root_per_s"] is None


def test_simulate_profile_has_no_exact_analysis(capsys):
    d, _ = run_json(capsys, "simulate", "--gain", "paper-sfc", "--tau-profile",
                    "sin:0.02:0.005:1", "--duration", "2")
    assert d[0]["stable"] is None and d[0]["rightmost_root_per_s"] is None


def test_simulate_warns_uncalibrated_wave(capsys):
    d, err = run_json(capsys, "simulate", "--gain", "paper-sfc", "--tau", "0",
                      "--duration", "1", "--force", "wave")
    assert any("no calibrated wave" in w for w in d[0]["warnings"]) and "calibrated" in err
    d, err = run_json(capsys, "simulate", "--preset", "paper-calibrated", "--gain", "paper-sfc",
                      "--tau", "0", "--duration", "1", "--force", "wave")
    assert not any("calibrated" in w for w in d[0]["warnings"]) and "calibrated" not in err


# ------------------------------------------------------------------------- sweep
def test_sweep_long_delay_finishes_and_warns(capsys, tmp_path):
    cfg = tmp_path / "big.toml"
    cfg.write_text('name = "big"\npreset = "paper"\nduration_s = 5.0\n'
                   '[grid]\ncontroller = ["paper-sfc"]\ntau_s = [1e9]\n[wave]\nkind = "none"\n')
    d, err = run_json(capsys, "sweep", str(cfg), "--out", str(tmp_path / "o"), "--no-figures",
                      "--jobs", "1")
    assert d["failed"] == 0 and "never acts" in err and len(d["warnings"]) == 1
    from jacketctl.studies.sweep import read_results

    row = read_results(tmp_path / "o").to_pylist()[0]
    assert row["stable"] is False and row["diverged"] is False


def test_library_run_with_delay_beyond_the_run_is_open_loop():
    """tau = 1e9 s: no history sized by the delay, the control never acts (u = 0)."""
    import numpy as np

    from jacketctl.io.gains import parse_gain
    from jacketctl.model.presets import PRESETS
    from jacketctl.simulation.kernel import simulate

    A, B, D = PRESETS["paper"].platform.matrices()
    K = parse_gain("paper-sfc", 6)
    x0 = [0.1, 0, 0, 0, 0, 0]
    r = simulate(A, B, D, K, 1e9, duration=10.0, x0=x0)
    free = simulate(A, B, D, np.zeros(6), 1e9, duration=10.0, x0=x0)
    assert r.t.size == free.t.size == 4001 and not np.any(r.u)
    np.testing.assert_array_equal(r.x, free.x)
