"""A demanding user's bad inputs: every one is refused in one line (exit 2), fast, with
no traceback and no RuntimeWarning -- never a hang, a GB allocation or a wrong number."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
import warnings
from pathlib import Path

import pytest

from jacketctl.cli import main

SIM = ["simulate", "--gain", "paper-sfc"]

# (argv, needle in the one-line error)
BAD = [
    (SIM + ["--tau", "0", "--duration", "1e12"], "limit of 2e+06 steps"),
    (SIM + ["--tau", "0", "--duration", "1", "--dt", "1e-12"], "limit of 2e+06 steps"),
    (SIM + ["--tau-profile", "random:0.01:0.04:0.3:1:1e-9", "--duration", "10"],
     "knot spacing"),
    (SIM + ["--tau-profile", "random:0.01:0.04:0.3:1", "--duration", "1e9"], "steps"),
    (SIM + ["--tau", "0", "--duration", "10", "--x0", "1e308,0,0,0,0,0"], "--x0: entries"),
    (["simulate", "--gain", "1e200,0,0,0,0,0", "--tau", "0.01", "--duration", "1"],
     "gain: entries above"),
    (["margin", "--gain", "1e308,1e308,1e308,1e308,1e308,1e308"], "gain: entries above"),
    (["certify", "--gain", "1e300,0,0,0,0,0", "--condition", "jensen"], "gain: entries"),
    (["certify", "--gain", "paper-sfc", "--condition", "jensen", "--tol", "1e-300"],
     "--tol: must be >= 1e-06"),
    (["design", "ddsfc", "--max-tau", "--tol", "1e-300"], "--tol: must be >= 1e-06"),
    (["design", "ddsfc", "--tau", "0.05", "--save", "/nonexistent/dir/x.toml"],
     "does not exist"),
    (["compare", "--duration", "1e12"], "limit of 2e+06 steps"),
    (SIM + ["--tau", ","], "not a number"),
    (SIM + ["--tau", "0", "--dt", "nan"], "not a finite number"),
    (SIM + ["--tau", "0", "--duration", "10", "--window", "20,30"], "--window"),
    (["margin", "--gain", "1,2,3,4,5,6,7"], "expected 6"),
    (SIM + ["--tau", "0.01,0.01", "--duration", "1", "--output", "/tmp/jacketctl-o.csv"],
     "same file name"),
    (["margin", "--gain", "paper-sfc", "--roots-at", "1e12"], "--roots-at: at most 6.408 s"),
    (["margin", "--gain", "paper-sfc", "--tau-max", "1e300"], "--tau-max: at most 1e+12 s"),
]


@pytest.mark.parametrize("argv,needle", BAD, ids=[" ".join(a[:6]) for a, _ in BAD])
def test_bad_input_is_one_line_exit_2(capsys, argv, needle, tmp_path):
    t0 = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)  # a RuntimeWarning fails the test
        code = main([*argv, "--json"])
    out, err = capsys.readouterr()
    assert time.perf_counter() - t0 < 10.0, "refused too slowly"
    lines = err.strip().splitlines()
    assert code == 2, err
    assert len(lines) == 1 and needle in lines[0], err
    assert "Traceback" not in err and needle in json.loads(out)["error"]


def test_save_directory_checked_before_the_design(capsys, tmp_path):
    code = main(["design", "ddsfc", "--tau", "0.05", "--save", str(tmp_path)])
    _, err = capsys.readouterr()
    assert code == 2 and "is a directory" in err and "iteration" not in err


def test_broken_pipe_is_no_traceback():
    """`jacketctl ... | head` closes stdout early: exit 141 (SIGPIPE), no traceback."""
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(
        [str(Path(__file__).resolve().parents[2] / "src"), os.environ.get("PYTHONPATH", "")]))
    p = subprocess.Popen([sys.executable, "-m", "jacketctl", "margin", "--gain", "paper-sfc",
                          "--tau-max", "1e6", "--json"], stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, env=env)
    p.stdout.close()  # the reader goes away before the (80 kB) result is written
    err = p.stderr.read().decode()
    p.wait(timeout=60)
    assert "Traceback" not in err and p.returncode == 141, err


SWEEP_BAD = [
    ('name = 5\n', "name: expected a non-empty string"),
    ('name = "../../etc"\n', "no path"),
    ('duration_s = 1e12\n', "limit of 2e+06 steps"),
    ('dt = 1e-12\n', "limit of 2e+06 steps"),
    ('[grid]\ncontroller = [[1, 2]]\n', "grid.controller[0]: expected a string"),
    ('[monte_carlo]\nsamples = 100000000\n', "above the limit of 1e+06"),
    ('[grid]\ntau_s = []\n', "must not be empty"),
    ('duration_s = "x"\n', "expected a number"),
]


@pytest.mark.parametrize("text,needle", SWEEP_BAD, ids=[t for t, _ in SWEEP_BAD])
def test_bad_sweep_config_is_one_line_exit_2(capsys, tmp_path, monkeypatch, text, needle):
    monkeypatch.chdir(tmp_path)
    cfg = tmp_path / "s.toml"
    cfg.write_text(text)
    t0 = time.perf_counter()
    code = main(["sweep", str(cfg), "--json", "--no-figures", "--jobs", "1"])
    out, err = capsys.readouterr()
    assert time.perf_counter() - t0 < 10.0, "refused too slowly"
    assert code == 2, err
    assert len(err.strip().splitlines()) == 1 and needle in err, err
    assert needle in json.loads(out)["error"]
    assert list(tmp_path.iterdir()) == [cfg]  # nothing written


def test_an_unexpected_library_failure_is_one_line_exit_3(monkeypatch, capsys):
    import jacketctl.cli as cli

    def boom(args):
        raise RuntimeError("solver crashed\nsecond line")

    monkeypatch.setitem(cli._COMMANDS, "model", boom)
    monkeypatch.delenv("JACKETCTL_TRACEBACK", raising=False)
    assert cli.main(["model", "--json"]) == 3
    out, err = capsys.readouterr()
    assert err.count("\n") == 1 and "RuntimeError: solver crashed" in err
    assert "JACKETCTL_TRACEBACK" in err and "Traceback" not in err
    assert "solver crashed" in json.loads(out)["error"]
    monkeypatch.setenv("JACKETCTL_TRACEBACK", "1")
    with pytest.raises(RuntimeError, match="solver crashed"):
        cli.main(["model"])
