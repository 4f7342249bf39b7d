"""CLI usability: global --json, help that says what the code does, presets, measuring
window, progress lines."""

from __future__ import annotations

import json

import pytest

from jacketctl.cli import build_parser, main
from jacketctl.model.presets import get_preset
from jacketctl.studies import calibrate as cal
from jacketctl.studies.compare import preset_notes
from jacketctl.synthesis import ddsfc


def _help(capsys, *argv) -> str:
    assert main([*argv, "--help"]) == 0
    return " ".join(capsys.readouterr().out.split())  # argparse wraps: join the lines


def test_global_json_before_the_command(capsys):
    assert main(["--json", "model"]) == 0
    before = json.loads(capsys.readouterr().out)
    assert main(["model", "--json"]) == 0
    after = json.loads(capsys.readouterr().out)
    assert before == after and before["schema"] == 1
    # and for a failure: the JSON error on stdout too
    assert main(["--json", "model", "--preset", "nope"]) == 2
    assert "unknown preset" in json.loads(capsys.readouterr().out)["error"]
    assert main(["--json", "design", "sfc", "--mu", "x"]) == 2
    assert json.loads(capsys.readouterr().out)["error"]


@pytest.mark.parametrize("cmd", ["reproduce", "delays", "compare"])
def test_calibrated_commands_default_and_say_so(capsys, cmd):
    text = _help(capsys, cmd)
    assert "default: paper-calibrated" in text
    assert "--config" not in text
    assert build_parser().parse_args([cmd]).preset == "paper-calibrated"


@pytest.mark.parametrize("argv,has", [
    (["model"], True), (["margin"], True), (["simulate"], True), (["verify"], True),
    (["design", "sfc"], True), (["design", "ddsfc"], True), (["calibrate"], False),
])
def test_config_only_where_it_applies(capsys, argv, has):
    assert ("--config" in _help(capsys, *argv)) is has


@pytest.mark.parametrize("cmd", ["reproduce", "delays"])
def test_explicit_paper_preset_is_refused_in_one_line(capsys, tmp_path, cmd):
    out = tmp_path / "out"
    argv = [cmd, "--preset", "paper", "--json"] + (["--out", str(out)] if cmd == "reproduce"
                                                  else [])
    assert main(argv) == 2
    o, e = capsys.readouterr()
    assert len(e.strip().splitlines()) == 1 and "--preset paper" in e
    assert "paper-calibrated" in json.loads(o)["error"]
    assert not out.exists()  # refused before anything was written


def test_config_refused_where_it_does_not_apply(capsys, tmp_path):
    cfg = tmp_path / "c.toml"
    cfg.write_text("w1 = 1.8\n")
    for cmd in ("reproduce", "compare", "calibrate"):
        assert main([cmd, "--config", str(cfg), "--json"]) == 2
        o, e = capsys.readouterr()
        assert "--config" in json.loads(o)["error"] and len(e.strip().splitlines()) == 1


def test_compare_honours_paper_and_states_the_uncalibrated_force():
    assert build_parser().parse_args(["compare", "--preset", "paper"]).preset == "paper"
    paper = get_preset("paper")
    (note,) = preset_notes(paper, paper.wave_force())
    assert "no calibrated wave force" in note and "cd = 1" in note
    cal_p = get_preset("paper-calibrated")
    assert preset_notes(cal_p, cal_p.wave_force()) == []


def test_measuring_window_scales_with_the_run():
    p = get_preset("paper-calibrated")
    assert p.window_s == (200.0, 300.0) and p.duration_s == 300.0
    assert p.window_for(None) == p.window_s == p.window_for(300.0)
    assert p.window_for(600.0) == pytest.approx((400.0, 600.0))  # the last third
    assert p.window_for(60.0) == pytest.approx((40.0, 60.0))
    assert get_preset("paper").window_for(500.0) is None  # no window: the whole run
    with pytest.raises(ValueError):
        p.window_for(-1.0)


def test_simulate_window_follows_duration(capsys):
    base = ["simulate", "--gain", "paper-sfc", "--tau", "0", "--x0", "0.1,0,0,0,0,0",
            "--json"]
    assert main([*base, "--preset", "paper-calibrated", "--duration", "60"]) == 0
    (row,) = json.loads(capsys.readouterr().out)
    assert row["window_s"] == pytest.approx([40.0, 60.0])
    assert main([*base, "--duration", "60"]) == 0  # paper: no window, the whole run
    (row,) = json.loads(capsys.readouterr().out)
    assert row["window_s"] == pytest.approx([0.0, 60.0])
    assert "scaled with the run length" in _help(capsys, "simulate")


def test_sweep_help_documents_its_keys(capsys):
    text = _help(capsys, "sweep")
    for key in ("duration_s", "window_s", "[grid]", "tau_s", "[wave]", "[monte_carlo]",
                "[design]", "floor<j>_pp_m", "control_range_n", "delay_margin_s", "stable",
                "results.parquet", "docs/sweep.md"):
        assert key in text, key


def test_max_tau_progress_one_call_per_bisection_step(monkeypatch):
    calls = []

    class Fake:
        certified, iterations = True, 7

    def fake_design(A, B, D, tau, mu, **kw):
        if tau > 0.06:
            raise ddsfc.NotConvergedError("no", iterations=kw["max_iter"], best_residual=1.0)
        return Fake()

    monkeypatch.setattr(ddsfc, "design_ddsfc", fake_design)
    A, B, D = get_preset("paper").platform.matrices()
    r = ddsfc.max_certified_delay(A, B, D, 0.8, tol=0.01, max_iter=5,
                                  progress=lambda *a: calls.append(a))
    assert calls == [tuple(d) for d in r.designs] and len(calls) >= 3
    assert 0.05 <= r.max_certified_tau <= 0.06


def test_max_tau_cli_prints_each_step(monkeypatch, capsys):
    def fake(A, B, D, mu, *, tol, max_iter, solver, progress):
        progress(0.1, False, 500)
        progress(0.05, True, 7)
        return ddsfc.MaxDelayResult(max_certified_tau=0.05, bracket=(0.05, 0.1), design=None,
                                    designs=((0.1, False, 500), (0.05, True, 7)), tol=tol)

    monkeypatch.setattr(ddsfc, "max_certified_delay", fake)
    assert main(["design", "ddsfc", "--max-tau", "--json"]) == 0
    o, e = capsys.readouterr()
    assert json.loads(o)["max_certified_tau_s"] == 0.05
    lines = e.strip().splitlines()
    assert lines == ["jacketctl: DDSFC --max-tau: tau = 0.1 s not certified",
                     "jacketctl: DDSFC --max-tau: tau = 0.05 s certified (7 iterations)"]


def test_calibrate_progress_never_says_nan(monkeypatch, capsys):
    def fake(*, kinematics, progress):
        progress("engineering", 1, 0.25)
        progress("engineering", 2, float("nan"))
        raise ValueError("stop here")

    monkeypatch.setattr(cal, "calibrate", fake)
    assert main(["calibrate", "--json"]) == 2
    o, e = capsys.readouterr()
    assert "nan" not in e.lower() and "max |residual| 25.00 %" in e
    assert json.loads(o)["error"]


def test_keyboard_interrupt_in_a_command_is_one_line_and_130(monkeypatch, capfd):
    import jacketctl.model.presets

    def boom(*args, **kw):
        raise KeyboardInterrupt

    monkeypatch.setattr(jacketctl.model.presets, "resolve_platform", boom)
    for _ in range(2):  # one report per command, also for the next command
        assert main(["model", "--json"]) == 130
        o, e = capfd.readouterr()  # the report is written to the file descriptors
        assert e == "jacketctl: interrupted\n"
        assert json.loads(o)["error"] == "interrupted"


def test_sweep_window_follows_duration(tmp_path):
    from jacketctl.studies.sweep import config_from_dict, run_sweep

    cfg = config_from_dict({"name": "w", "preset": "paper-calibrated", "duration_s": 30.0,
                            "grid": {"controller": ["passive"], "tau_s": [0.0]},
                            "wave": {"kind": "none"}})
    res = run_sweep(cfg, tmp_path / "o", n_jobs=1, figures=False)
    (row,) = res.rows
    assert (row["window_start_s"], row["window_end_s"]) == pytest.approx((20.0, 30.0))
