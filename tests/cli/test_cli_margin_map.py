"""`jacketctl margin --map T1MAX,T2MAX [--out DIR]` on the 4-mode, 2-TMD test preset: the
`delay_map` block beside every key margin had before (the line tau_1 = tau_2 meets the
crossing curves at the exact margin the same run reports), files only under --out, and bad
--map input refused in one line (exit 2, the JSON error object with --json)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from cli_run import run
from jacketctl.cli import main
from jacketctl.io.designfile import save_design
from jacketctl.model.presets import get_preset
from jacketctl.synthesis.sfc import design_sfc

PRESET = str(Path(__file__).resolve().parents[1] / "_data" / "platform4_2tmd.toml")
MAP = ["--map", "0.06,0.05", "--map-grid", "4,3"]


@pytest.fixture(scope="module")
def gain_file(tmp_path_factory):
    P = get_preset(PRESET).platform
    path = tmp_path_factory.mktemp("g") / "k2.toml"
    save_design(path, gain=design_sfc(P, mu=0.8).gain, kind="sfc", mu=0.8)
    return str(path)


def _doc(capsys, *argv):
    code, out, err = run(capsys, "margin", "--preset", PRESET, *argv, "--json")
    assert code == 0, err
    return json.loads(out)


def test_map_block_beside_every_existing_key_and_no_file_without_out(capsys, gain_file,
                                                                      tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    plain = _doc(capsys, "--gain", gain_file)
    doc = _doc(capsys, "--gain", gain_file, *MAP)
    assert set(plain) < set(doc) and set(doc) - set(plain) == {"delay_map"}
    for key in plain:
        if key != "warnings":
            assert doc[key] == plain[key], key
    b = doc["delay_map"]
    assert b["grid"] == [4, 3] and b["paths"] is None
    assert (b["tau1_max_s"], b["tau2_max_s"]) == (0.06, 0.05)
    assert 0.0 < b["stable_fraction"] < 1.0
    assert b["common_margin_s"] == doc["delay_margin_s"]
    assert b["loop_at_a_time_s"] == doc["loop_at_a_time"]["channel_margins_s"]
    assert abs(b["ray_boundary_s"] - doc["delay_margin_s"]) <= b["ray_tolerance_s"]
    assert list(tmp_path.iterdir()) == []  # nothing written without --out


def test_out_writes_the_figure_and_the_grid(capsys, gain_file, tmp_path):
    out = tmp_path / "map"
    b = _doc(capsys, "--gain", gain_file, *MAP, "--out", str(out))["delay_map"]
    assert sorted(p.name for p in out.iterdir()) == \
        ["delay_map.csv", "delay_map.json", "delay_map.png"]
    assert b["paths"] == {"figure": str(out / "delay_map.png"),
                          "json": str(out / "delay_map.json"), "csv": str(out / "delay_map.csv")}
    assert (out / "delay_map.png").stat().st_size > 5000
    grid = json.loads((out / "delay_map.json").read_text())
    assert grid["schema"] == 1 and grid["grid"] == [4, 3] and len(grid["stable"]) == 3
    assert len((out / "delay_map.csv").read_text().splitlines()) == 1 + 12
    code, text, err = run(capsys, "margin", "--preset", PRESET, "--gain", gain_file, *MAP)
    assert code == 0, err
    assert "(tau_1, tau_2) map over [0, 0.06] x [0, 0.05] s, 4 x 3 grid" in text
    assert "the line meets the crossing curves at" in text


@pytest.mark.parametrize("argv, match", [
    (["--map", "x"], "--map: 'x' is not a number"),
    (["--map", "0.1,-1"], "two delays > 0"),
    (["--map", "0.1,0.1,0.1"], "two delays > 0"),
    (["--map", "nan"], "not a finite number"),
    (["--map", "50"], "--map: at most"),
    (["--map", "0.1", "--map-grid", "1"], "--map-grid: expected N or N1,N2"),
    (["--map", "0.1", "--map-grid", "2.5"], "--map-grid: expected N or N1,N2"),
    (["--map-grid", "5"], "--map-grid: only with --map"),
    (["--out", "never"], "--out: only with --map"),
])
def test_bad_map_input_one_line_exit_2(capsys, gain_file, tmp_path, monkeypatch, argv, match):
    monkeypatch.chdir(tmp_path)
    code, out, err = run(capsys, "margin", "--preset", PRESET, "--gain", gain_file, *argv)
    lines = err.strip().splitlines()
    assert code == 2 and len(lines) == 1 and match in lines[0], err
    assert "Traceback" not in err
    code = main(["margin", "--preset", PRESET, "--gain", gain_file, *argv, "--json"])
    out, err = capsys.readouterr()
    assert code == 2 and match in json.loads(out)["error"]
    assert list(tmp_path.iterdir()) == []


def test_map_needs_two_actuators(capsys, tmp_path):
    code, out, err = run(capsys, "margin", "--gain", "paper-sfc", "--map", "0.05",
                         "--out", str(tmp_path / "m"))
    assert code == 2 and "needs a platform with two actuators" in err
    assert len(err.strip().splitlines()) == 1 and not (tmp_path / "m").exists()
