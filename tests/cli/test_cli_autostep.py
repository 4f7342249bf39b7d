"""simulate without --dt: the step is chosen from the system (simulate.auto_step), the
paper model keeps the default step bit for bit."""

from __future__ import annotations

import pytest

from cli_run import run_json
from jacketctl.cli import main
from jacketctl.io.gains import parse_gain
from jacketctl.model.presets import get_preset
from jacketctl.simulation.kernel import DEFAULT_DT, RK4_STABLE_RADIUS, STEP_SAFETY, auto_step

X0 = "0.1,0,0,0,0,0"


@pytest.mark.parametrize("preset", ["paper", "paper-calibrated"])
def test_paper_model_keeps_the_default_step(preset):
    A, B, _ = get_preset(preset).platform.matrices()
    assert auto_step(A, B, parse_gain("paper-sfc")) == (DEFAULT_DT, None)
    assert auto_step(A, B, [0.0] * 6) == (DEFAULT_DT, None)


def test_paper_run_unchanged_bit_for_bit(capsys):
    argv = ["simulate", "--gain", "paper-sfc", "--tau", "0,0.02", "--duration", "5",
            "--x0", X0, "--force", "harmonic:0.5:1.8:1"]
    auto = run_json(capsys, *argv)
    fixed = run_json(capsys, *argv, "--dt", str(DEFAULT_DT))
    for a, f in zip(auto, fixed, strict=True):
        assert a["dt_automatic"] is True and f["dt_automatic"] is False
        assert a["dt_note"] is None and a["dt_s"] == DEFAULT_DT
        for k in ("floors_pp_m", "floors_rms_m", "control_range_n", "control_rms_n",
                  "stroke_range_m", "steps"):
            assert a[k] == f[k], k


@pytest.fixture
def stiff(tmp_path):
    def make(text):
        p = tmp_path / "c.toml"
        p.write_text(text)
        return str(p)
    return make


def test_stiff_damping_gets_a_stable_step(capsys, stiff):
    cfg = stiff("xi1 = 1000\n")
    argv = ["simulate", "--gain", "paper-sfc", "--tau", "0,0.01", "--duration", "2",
            "--x0", X0, "--config", cfg]
    auto = run_json(capsys, *argv)
    ref = run_json(capsys, *argv, "--dt", "5e-5")
    for a, r in zip(auto, ref, strict=True):
        assert a["stable"] is True and not a["diverged"] and a["step_halvings"] == 0
        assert "RK4 stability" in a["dt_note"] and a["dt_s"] < DEFAULT_DT
        # |lambda| = 2 xi1 w1 (overdamped mode 1: -3636 1/s) sets the step
        assert a["dt_s"] * 3636 <= STEP_SAFETY * RK4_STABLE_RADIUS * (1 + 1e-3)
        assert a["floors_pp_m"][0] == pytest.approx(r["floors_pp_m"][0], rel=1e-6)


def test_fast_mode_gets_steps_per_period(capsys, stiff):
    cfg = stiff("w2 = 1e5\n")
    argv = ["simulate", "--gain", "paper-sfc", "--tau", "0.01", "--x0", X0, "--config", cfg]
    (a,) = run_json(capsys, *argv, "--duration", "0.05")
    assert not a["diverged"] and a["step_halvings"] == 0 and "steps per period" in a["dt_note"]
    assert a["dt_s"] <= 2 * 3.141593 / (32 * 0.9999e5)  # the mode: -500 +- 99998.75j
    code = main(argv)  # the default 200 s: too many steps -> refused in one line
    _, err = capsys.readouterr()
    assert code == 2 and len(err.strip().splitlines()) == 1
    assert "--dt" in err and "limit of 2e+06 steps" in err
