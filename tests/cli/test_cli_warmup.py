"""``jacketctl warmup``: compiles the simulation code ahead; the CLI's compile notice."""

from __future__ import annotations

import jacketctl.cli as cli
from cli_run import run, run_json
from jacketctl.io import compilenotice

STEPS = ["simulation kernel (state feedback)", "simulation kernel (surface wave force)",
         "simulation kernel (controller, actuator limits)", "simulation kernel (predictor)",
         "window statistics (measure)", "response statistics (sweeps, spectral)"]


def test_warmup_json(capsys):
    d = run_json(capsys, "warmup")
    assert d["schema"] == 1 and d["version"]
    assert [s["name"] for s in d["steps"]] == STEPS
    assert all(isinstance(s["compiled"], bool) and s["seconds"] >= 0 for s in d["steps"])
    assert d["compiled"] == sum(s["compiled"] for s in d["steps"])
    assert d["cache_paths"] and all(isinstance(p, str) for p in d["cache_paths"])
    # everything is compiled (or loaded) now: a second warmup compiles nothing
    again = run_json(capsys, "warmup")
    assert again["compiled"] == 0 and not any(s["compiled"] for s in again["steps"])


def test_warmup_text(capsys):
    code, out, err = run(capsys, "warmup")
    assert code == 0
    assert out.splitlines()[-1].startswith("total ")
    assert "cached in " in out
    assert err.count("jacketctl: warmup: ") == len(STEPS)


def test_the_cli_turns_the_compile_notice_on(capsys, monkeypatch):
    seen = []
    monkeypatch.setitem(cli._COMMANDS, "model", lambda args: seen.append(
        compilenotice.enabled()) or {})
    assert not compilenotice.enabled()
    run(capsys, "model")
    assert seen == [True]
    assert not compilenotice.enabled()  # off again after the command (a library is silent)
