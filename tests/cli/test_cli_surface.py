"""``jacketctl simulate`` with the members wetted to the instantaneous surface
(``kinematics_above_swl``), end to end; the one-line refusals (trough, crest, spectral)."""

from __future__ import annotations

import json

import pytest

import jacketctl.cli  # noqa: F401 - the layer under test
from cli_run import run, run_json

SIM = ("simulate", "--gain", "paper-sfc", "--tau", "0.05", "--duration", "3")


@pytest.mark.parametrize("force", [
    "wave:kinematics_above_swl=wheeler",
    "wave:kinematics_above_swl=extrapolation",
    "sea:jonswap:hs=4:tp=9:components=24:kinematics_above_swl=wheeler",
])
def test_simulate_with_the_surface(capsys, force):
    d = run_json(capsys, *SIM, "--force", force)
    none = run_json(capsys, *SIM, "--force", force.replace(
        force.split(":")[-1], "kinematics_above_swl=none"))
    assert json.dumps(d) != json.dumps(none)  # the option changes the run
    assert json.dumps(d).count("NaN") == 0


@pytest.mark.parametrize("force, needle", [
    ("wave:height=40:kinematics_above_swl=wheeler", "crest rises above the mode shapes"),
    ("wave:height=160:kinematics_above_swl=extrapolation", "trough reaches the seabed"),
])
def test_regular_wave_limits_exit_2_one_line(capsys, force, needle):
    code, out, err = run(capsys, *SIM, "--force", force)
    assert code == 2 and "Traceback" not in err
    assert err.strip().splitlines() == [err.strip().splitlines()[-1]]  # one line
    assert err.startswith("jacketctl: error: ") and needle in err


def test_sea_crest_refused_before_the_run(capsys):
    code, out, err = run(capsys, "simulate", "--gain", "paper-sfc", "--tau", "0.05",
                         "--duration", "600", "--force",
                         "sea:jonswap:hs=20:tp=12:seed=1:kinematics_above_swl=wheeler", "--json")
    assert code == 2
    assert "crest rises above the mode shapes' height" in json.loads(out)["error"]
    assert "within t <= " in err.strip().splitlines()[-1]


def test_spectral_refuses_the_surface_options(capsys):
    code, out, err = run(capsys, "spectral", "--gain", "paper-sfc", "--tau", "0.03", "--sea",
                         "jonswap:hs=4:tp=9:kinematics_above_swl=wheeler")
    assert code == 2
    last = err.strip().splitlines()[-1]
    assert last.startswith("jacketctl: error: spectral: kinematics_above_swl = 'wheeler'")
    assert "mean water level" in last
