"""`jacketctl sweep` on a two-actuator platform (the 4-mode, 2-TMD test preset): a 2-case
sweep with an m x n gain file writes gain_<r>_<c> and act<j>_ columns whose values are the
Python API's simulate + measure and exact margin of the case (computed here, independently
of the sweep); a re-run reuses every case; the spectral method and one-actuator gains are
refused in one line (exit 2)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from cli_run import run, run_json
from jacketctl.analysis.margin import delay_analysis
from jacketctl.io.designfile import save_design
from jacketctl.model.presets import get_preset
from jacketctl.simulation.kernel import simulate
from jacketctl.simulation.metrics import measure
from jacketctl.studies.sweep import read_results
from jacketctl.synthesis.sfc import design_sfc

PRESET = str(Path(__file__).resolve().parents[1] / "_data" / "platform4_2tmd.toml")


@pytest.fixture(scope="module")
def config(tmp_path_factory):
    d = tmp_path_factory.mktemp("sweep2")
    P = get_preset(PRESET).platform
    K = design_sfc(P, mu=0.8).gain
    save_design(d / "k2.toml", gain=K, kind="sfc", mu=0.8)
    cfg = d / "two.toml"
    cfg.write_text(f'preset = {json.dumps(PRESET)}\nduration_s = 3.0\nwindow_s = [1.5, 3.0]\n'
                   '[grid]\ncontroller = ["k2.toml"]\ntau_s = [0.0, 0.012]\n',
                   encoding="utf-8")
    return d, cfg, K


def test_two_case_sweep_columns_values_and_reuse(capsys, config, monkeypatch):
    d, cfg, K = config
    monkeypatch.chdir(d)  # the gain file is named relative to the working directory
    out = d / "out"
    doc = run_json(capsys, "sweep", str(cfg), "--out", str(out), "--jobs", "1",
                   "--no-figures")
    assert doc["cases"] == 2 and doc["run"] == 2 and doc["failed"] == 0, doc["errors"]
    rows = read_results(out).to_pylist()
    cols = set(rows[0])
    assert {f"gain_{r}_{c}" for r in (1, 2) for c in range(1, 13)} <= cols
    assert {f"act{j}_{k}" for j in (1, 2) for k in ("control_range_n", "control_rms_n",
                                                    "stroke_range_m", "stroke_rms_m")} <= cols
    csv_head = (out / "results.csv").read_text(encoding="utf-8").splitlines()[0].split(",")
    assert "gain_2_12" in csv_head and "act2_stroke_range_m" in csv_head
    row = next(r for r in rows if r["tau_s"] == 0.012)
    assert np.array_equal([[row[f"gain_{r}_{c}"] for c in range(1, 13)] for r in (1, 2)], K)
    # the oracle: the Python API's run of the case, independent of the sweep
    preset = get_preset(PRESET)
    P = preset.platform
    A, B, D = P.matrices()
    r = simulate(A, B, D, K, 0.012, duration=3.0, force=preset.wave_force(P))
    met = measure(r, P.output_matrix(), P.stroke_matrix(), (1.5, 3.0))
    for j in range(2):
        assert row[f"act{j + 1}_control_range_n"] == pytest.approx(
            float(met.control_range_by_actuator[j]), rel=1e-12)
        assert row[f"act{j + 1}_stroke_rms_m"] == pytest.approx(
            float(met.stroke_rms_by_actuator[j]), rel=1e-12)
    assert row["control_range_n"] == pytest.approx(float(met.control_range), rel=1e-12)
    assert row["delay_margin_s"] == pytest.approx(delay_analysis(A, B, K).delay_margin,
                                                  rel=1e-12)
    again = run_json(capsys, "sweep", str(cfg), "--out", str(out), "--jobs", "1",
                     "--no-figures")
    assert again["run"] == 0 and again["reused"] == 2


@pytest.mark.parametrize("body, match", [
    ('method = "spectral"\n[wave]\nkind = "jonswap"\nhs_m = 8.0\ntp_s = 3.5\n'
     '[grid]\ncontroller = ["passive"]\n', "spectral sweep takes one actuator"),
    ('[grid]\ncontroller = ["paper-sfc"]\n', "published one-actuator gain"),
])
def test_one_line_refusals(capsys, tmp_path, body, match):
    cfg = tmp_path / "bad.toml"
    cfg.write_text(f"preset = {json.dumps(PRESET)}\n" + body, encoding="utf-8")
    code, out, err = run(capsys, "sweep", str(cfg), "--out", str(tmp_path / "o"))
    assert code == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1 and match in lines[0] and "Traceback" not in err
