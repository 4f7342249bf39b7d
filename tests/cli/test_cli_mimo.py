"""The CLI with a two-actuator platform (the 4-mode, 2-TMD test preset): `jacketctl margin`
takes an m x n gain file and reports the exact simultaneous margin (the library's, checked
there against collocation) beside the loop-at-a-time margins; commands that take one actuator
so far refuse the platform in one line (exit 2); one-actuator gain spellings are refused."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from cli_run import run
from jacketctl.analysis.margin import delay_analysis
from jacketctl.model.presets import get_preset

PRESET = str(Path(__file__).resolve().parents[1] / "_data" / "platform4_2tmd.toml")


def test_margin_with_a_two_row_gain(capsys, gain_file):
    path, P, d = gain_file
    code, out, err = run(capsys, "margin", "--preset", PRESET, "--gain", str(path), "--json")
    assert code == 0, err
    doc = json.loads(out)
    A, B, _ = P.matrices()
    assert doc["delay_margin_s"] == pytest.approx(delay_analysis(A, B, d.gain).delay_margin,
                                                  rel=1e-12)
    assert doc["actuators"] == 2 and len(doc["gain"]) == 2 and len(doc["gain"][0]) == 12
    lat = doc["loop_at_a_time"]
    assert lat["simultaneous_margin_s"] == pytest.approx(doc["delay_margin_s"], rel=1e-12)
    assert len(lat["channel_margins_s"]) == 2
    code, out, err = run(capsys, "margin", "--preset", PRESET, "--gain", str(path))
    assert code == 0 and "loop at a time" in out and "eigenvalue of K" in out


@pytest.mark.parametrize("argv, match", [
    (["simulate", "--gain", "paper-sfc", "--tau", "0.01", "--duration", "1"],
     "published one-actuator gain"),
    (["margin", "--gain", "1,2,3,4,5,6,7,8,9,10,11,12"], "one actuator's row"),
    (["margin", "--gain", "paper-sfc"], "published one-actuator gain"),
    (["delays", "--quick"], "`jacketctl delays` is the source's one-actuator study"),
    (["reproduce", "--quick", "--no-figures"],
     "`jacketctl reproduce` is the source's one-actuator study"),
])
def test_one_line_refusals(capsys, argv, match):
    code, out, err = run(capsys, *argv[:1], "--preset", PRESET, *argv[1:])
    assert code == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1 and match in lines[0] and "Traceback" not in err


def test_model_of_a_two_tmd_platform(capsys):
    # the matrices are the model's own (Platform.matrices, stroke_matrix), states named per TMD
    import numpy as np

    P = get_preset(PRESET).platform
    A, B, D = P.matrices()
    code, out, err = run(capsys, "model", "--preset", PRESET, "--json")
    assert code == 0, err
    doc = json.loads(out)
    assert doc["actuators"] == 2
    assert np.array_equal(np.array(doc["B"]), B) and B.shape == (12, 2)
    assert np.array_equal(np.array(doc["A"]), A)
    assert np.array_equal(np.array(doc["stroke_matrix"]), P.stroke_matrix())
    assert doc["state"][-4:] == ["zT1", "zT1'", "zT2", "zT2'"] and len(doc["state"]) == 12
    code, out, err = run(capsys, "model", "--preset", PRESET)
    assert code == 0 and "one column per actuator" in out
    # one TMD: the payload as before (no actuators key, zT)
    doc1 = json.loads(run(capsys, "model", "--json")[1])
    assert "actuators" not in doc1 and doc1["state"][-2:] == ["zT", "zT'"]


def test_platform_import_two_tmds_one_value_each(capsys, tmp_path):
    # a modes file with a tmd2 column: --mT / --wT / --xiT as one value for all or one per TMD;
    # the written preset is the library's ModalData.platform of the same values
    from jacketctl.model.modal_import import read_modes

    src = Path(__file__).resolve().parents[1] / "_data" / "modes4.csv"
    lines = src.read_text().splitlines()
    head = [ln for ln in lines if ln.startswith("#")]
    rows = [ln.split(",") for ln in lines if not ln.startswith("#")]
    rows[0].append("tmd2")
    for r, v in zip(rows[1:], ("-0.4", "0.9", "0.3", "-0.2"), strict=True):
        r.append(v)
    modes = tmp_path / "modes2.csv"
    modes.write_text("\n".join(head + [",".join(r) for r in rows]) + "\n")
    out = tmp_path / "two.toml"
    code, _, err = run(capsys, "platform", "import", str(modes), "--out", str(out),
                       "--mT", "200,300", "--wT", "1.8,10.8", "--xiT", "0.1")
    assert code == 0, err
    P = get_preset(str(out)).platform
    ref = read_modes(modes).platform(mT=[200.0, 300.0], wT=[1.8, 10.8], xiT=0.1)
    assert P.n_tmds == 2 and [t.mT for t in P.tmds] == [200.0, 300.0]
    assert [t.xiT for t in P.tmds] == [0.1, 0.1]
    A, B, _ = P.matrices()
    A2, B2, _ = ref.matrices()
    assert (A == A2).all() and (B == B2).all()
    code, out_, err = run(capsys, "platform", "import", str(modes), "--out",
                          str(tmp_path / "bad.toml"), "--mT", "200,300,400", "--wT", "1.8",
                          "--xiT", "0.1")
    assert code == 2 and "3 values for 2 TMDs" in err and len(err.strip().splitlines()) == 1
