"""OUT/config.toml re-runs the sweep identically: a relative preset file is kept resolved."""

from __future__ import annotations

import csv
import json

from jacketctl.cli import main
from jacketctl.model.presets import preset_path


def sweep(capsys, *argv):
    code = main(["sweep", *argv, "--json", "--no-figures", "--jobs", "1"])
    out, err = capsys.readouterr()
    assert code == 0, err
    return json.loads(out)


def test_config_copy_reruns_identically(tmp_path, capsys, monkeypatch):
    (tmp_path / "cfg").mkdir()
    (tmp_path / "cfg" / "p.toml").write_text(preset_path("paper-calibrated").read_text())
    (tmp_path / "cfg" / "s.toml").write_text(
        '# my sweep\npreset = "p.toml"\nduration_s = 4.0\nwindow_s = [2.0, 4.0]\n'
        '[grid]\ncontroller = ["paper-sfc"]\ntau_s = [0.0, 0.01]\n[wave]\nkind = "regular"\n'
        '[design]\ncache_dir = "cache"\n')
    monkeypatch.chdir(tmp_path)
    first = sweep(capsys, "cfg/s.toml", "--out", "out")
    copy = tmp_path / "out" / "config.toml"
    assert f'preset = "{(tmp_path / "cfg" / "p.toml").resolve()}"' in copy.read_text()
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    # resume from the copy, in its own directory: every case is found on disk
    again = sweep(capsys, str(copy), "--out", str(tmp_path / "out"))
    assert (again["cases"], again["reused"], again["failed"]) == (2, 2, 0)
    assert again["name"] == first["name"] == "s"  # the default name (stem) is kept
    # a fresh run of the copy gives the same table
    fresh = sweep(capsys, str(copy), "--out", str(tmp_path / "fresh"))
    assert (fresh["run"], fresh["failed"]) == (2, 0) and first["failed"] == 0
    # csv.reader: a field may hold commas (the warnings column), quoted
    a, b = (list(csv.reader((tmp_path / d / "results.csv").open(newline="")))
            for d in ("out", "fresh"))
    drop = {a[0].index(c) for c in ("wall_s",)}
    strip = [[[v for i, v in enumerate(row) if i not in drop] for row in t] for t in (a, b)]
    assert strip[0] == strip[1]
