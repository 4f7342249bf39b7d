"""Waves outside linear theory's range: the CLI warns in one stderr line and runs."""

from __future__ import annotations

import json

import jacketctl.cli  # noqa: F401 - the layer under test
from cli_run import run


def test_steep_wave_warns_one_line_and_runs(capsys):
    code, out, err = run(capsys, "simulate", "--gain", "paper-sfc", "--tau", "0.05", "--force",
                         "sea:jonswap:hs=6:tp=3.2", "--duration", "2", "--json")
    assert code == 0, err
    assert json.loads(out)  # the run happened
    lines = [ln for ln in err.splitlines() if "steepness" in ln]
    assert len(lines) == 1, err
    assert lines[0].startswith("jacketctl: warning: sea Hs = 6 m, Tp = 3.2 s")
    assert "Hs/Lp = 0.375" in lines[0]
    assert "Traceback" not in err and "WaveSteepnessWarning" not in err


def test_above_swl_simulates(capsys):
    code, out, err = run(capsys, "simulate", "--gain", "paper-sfc", "--tau", "0.05", "--force",
                         "wave:kinematics_above_swl=wheeler", "--duration", "2", "--json")
    assert code == 0, err
    assert json.loads(out)
