"""`jacketctl spectral` and `jacketctl compare` with a two-actuator platform (the 4-mode,
2-TMD test preset): per-actuator JSON beside the m = 1 keys, the library's numbers, the
one-actuator designs skipped with a note, one-line refusals."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from cli_run import run
from jacketctl.analysis.margin import delay_margin
from jacketctl.controllers.linear import bryson_weights, design_lqr
from jacketctl.model.presets import get_preset
from jacketctl.model.seas import SeaState
from jacketctl.simulation.kernel import simulate
from jacketctl.studies.spectral import spectral_analysis

PRESET = str(Path(__file__).resolve().parents[1] / "_data" / "platform4_2tmd.toml")


def test_spectral_two_actuators_json(capsys, gain_file):
    path, P, d = gain_file
    code, out, err = run(capsys, "spectral", "--preset", PRESET, "--gain", str(path),
                         "--tau", "0.01,0.015", "--sea", "jonswap:hs=4:tp=9", "--json")
    assert code == 0, err
    doc = json.loads(out)
    pre = get_preset(PRESET)
    ref = spectral_analysis(P, d.gain, (0.01, 0.015), SeaState("jonswap", 4.0, 9.0),
                            pre.wave_force(P))
    assert doc["tau_s"] == [0.01, 0.015]
    assert np.array(doc["gain"]).shape == (2, 12)
    # the m = 1 keys, kept
    for key in ("mean", "std", "expected_max", "zero_crossing_hz"):
        assert set(doc[key]) == {"floors", "accel", "control", "stroke"}
    assert set(doc["significant"]) == {"floors_sig_pp", "accel_sig_pp", "control_sig_pp",
                                       "stroke_sig_pp"}
    acts = doc["actuators"]
    assert len(acts) == 2 and [a["tau_s"] for a in acts] == [0.01, 0.015]
    for a, r in zip(acts, ref.actuators, strict=True):
        assert a["std"]["control"] == pytest.approx(r["std"]["control"], rel=1e-12)
        assert a["std"]["stroke"] == pytest.approx(r["std"]["stroke"], rel=1e-12)
        assert a["power_mean_w"] == pytest.approx(r["power_mean_w"], rel=1e-12)
    assert doc["power_mean_w"] == pytest.approx(sum(a["power_mean_w"] for a in acts),
                                                rel=1e-12)
    assert doc["std"]["control"] == max(a["std"]["control"] for a in acts)
    assert doc["std"]["stroke"] == max(a["std"]["stroke"] for a in acts)
    assert doc["std"]["floors"] == pytest.approx(ref.std["floors"], rel=1e-12)
    code, out, err = run(capsys, "spectral", "--preset", PRESET, "--gain", str(path),
                         "--tau", "0.01", "--sea", "jonswap:hs=4:tp=9")
    assert code == 0 and "actuator 2 (tau 0.01 s)" in out and "(total)" in out


@pytest.mark.parametrize("argv, code, match", [
    (["--tau", "0.01,0.02,0.03"], 2, "--tau: expected 2 comma-separated numbers"),
    (["--tau", "0.01,-0.02"], 2, "--tau: delays must be >= 0"),
    (["--tau", "0.5"], 3, "unstable at tau = 0.5 s"),
])
def test_spectral_two_actuators_refusals(capsys, gain_file, argv, code, match):
    path = gain_file[0]
    c, out, err = run(capsys, "spectral", "--preset", PRESET, "--gain", str(path),
                      "--sea", "jonswap:hs=4:tp=9", *argv, "--json")
    assert c == code
    assert match in json.loads(out)["error"]
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in err


def test_spectral_refuses_one_actuator_gain(capsys):
    c, out, err = run(capsys, "spectral", "--preset", PRESET, "--gain",
                      ",".join(["1"] * 12), "--tau", "0.01", "--sea", "jonswap:hs=4:tp=9")
    assert c == 2 and len(err.strip().splitlines()) == 1 and "Traceback" not in err


def test_compare_two_actuators(capsys, tmp_path):
    out_dir = tmp_path / "cmp"
    code, out, err = run(capsys, "compare", "--preset", PRESET, "--tau", "0,0.01",
                         "--duration", "3", "--no-figures", "--out", str(out_dir), "--json")
    assert code == 0, err
    doc = json.loads(out)
    names = list(dict.fromkeys(r["controller"] for r in doc["rows"]))
    assert names == ["passive", "bare", "SFC (LMI (8))", "LQR", "Hinf-SF"]
    assert doc["actuators"] == 2
    assert {"DOFC", "ISMC", "NLC"} <= set(doc["skipped"])
    assert any("skipped" in n for n in doc["notes"])
    P = get_preset(PRESET).platform
    A, B, D = P.matrices()
    lqr = design_lqr(A, B, *bryson_weights(P))
    for r in doc["rows"]:
        assert set(("controller", "tau_s", "floors_pp_m", "control_range_n", "diverged",
                    "delay_margin_s", "stroke_range_m")) <= set(r)
        acts = r["actuators"]
        assert len(acts) == 2
        assert r["control_range_n"] == max(a["control_range_n"] for a in acts)
        if r["controller"] == "LQR":
            assert r["delay_margin_s"] == pytest.approx(delay_margin(A, B, lqr.Dc), rel=1e-9)
            assert acts[0]["control_range_n"] != pytest.approx(acts[1]["control_range_n"],
                                                               rel=1e-3)
        if r["controller"] == "passive" and r["tau_s"] == 0.0:
            assert r["control_range_n"] == 0.0
            # each TMD's stroke, recomputed from an independent kernel run's states
            pre = get_preset(PRESET)
            run_ = simulate(A, B, D, np.zeros((2, 12)), 0.0, duration=3.0,
                            force=pre.wave_force())
            a_, b_ = doc["measuring"]["window_s"]
            sel = (run_.t >= a_) & (run_.t <= b_)
            ptp = np.ptp(run_.x[sel] @ P.stroke_matrix().T, axis=0)
            for i in range(2):
                assert ptp[i] <= acts[i]["stroke_range_m"] <= ptp[i] * 1.001
            assert r["stroke_range_m"] == max(a["stroke_range_m"] for a in acts)
    saved = json.loads((out_dir / "compare.json").read_text())
    assert saved["rows"][3]["actuators"] == doc["rows"][3]["actuators"]
    code, out, err = run(capsys, "compare", "--preset", PRESET, "--tau", "0",
                         "--duration", "2", "--no-figures")
    assert code == 0 and "skipped (one-actuator designs, 2 actuators)" in out
