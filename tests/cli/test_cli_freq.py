"""``jacketctl freq``: the per-delay JSON contract, files under --out, one-line bad input."""

import csv
import json

import numpy as np
import pytest

from cli_run import run, run_json
from jacketctl.cli import main

FAST = ("--points", "300", "--frf-points", "40")


def test_json_list_one_object_per_delay(capsys):
    doc = run_json(capsys, "freq", "--gain", "paper-sfc", "--tau", "0,0.03,0.06", *FAST)
    assert isinstance(doc, list) and [d["tau_s"] for d in doc] == [0.0, 0.03, 0.06]
    for d in doc:
        assert d["schema"] == 1 and "version" in d
        assert d["loop"]["delay_margin_s"] == pytest.approx(0.0444216626, rel=1e-8)
        assert d["loop"]["crossovers_rad_s"] == [pytest.approx(29.96032993, rel=1e-8)]
        assert "frf" not in d and "files" not in d
    assert [d["stable"] for d in doc] == [True, True, False]
    stable = doc[1]["hinf"]
    assert set(stable) >= {"floors[0]<-f1", "accel[0]<-f2", "control<-f1", "stroke<-f2",
                           "floors<-f", "accel<-f", "control<-f", "stroke<-f"}
    assert all(v["peak_gain"] > 0 and v["peak_omega_rad_s"] >= 0 for v in stable.values())
    # unstable at 0.06 s (beyond the margin): null, never a number
    assert all(v == {"peak_gain": None, "peak_omega_rad_s": None}
               for v in doc[2]["hinf"].values())
    assert doc[2]["decay_rate_1_s"] < 0


def test_outputs_subset_and_inline_frf(capsys):
    (d,) = run_json(capsys, "freq", "--gain", "paper-sfc", "--tau", "0.02", "--outputs",
                    "stroke,control", "--inline-frf", *FAST)
    assert d["outputs"] == ["control", "stroke"]
    assert set(d["hinf"]) == {"control<-f1", "control<-f2", "stroke<-f1", "stroke<-f2",
                              "control<-f", "stroke<-f"}
    frf = d["frf"]
    assert len(frf["omega_rad_s"]) == 40
    assert set(frf["channels"]) == {"control<-f1", "control<-f2", "stroke<-f1", "stroke<-f2"}
    # unstable at 0.06 s: no steady state, so no FRF
    (u,) = run_json(capsys, "freq", "--gain", "paper-sfc", "--tau", "0.06", "--inline-frf",
                    "--outputs", "stroke", *FAST)
    assert u["stable"] is False and u["frf"] is None
    # the inline FRF never exceeds the H-infinity peak
    g = np.array(frf["channels"]["stroke<-f1"]["gain"])
    assert g.max() <= d["hinf"]["stroke<-f1"]["peak_gain"] * (1 + 1e-9)


def test_out_writes_tables_and_figures(capsys, tmp_path):
    out = tmp_path / "fq"
    doc = run_json(capsys, "freq", "--gain", "paper-sfc", "--tau", "0,0.03", "--outputs",
                   "floors", "--out", str(out), *FAST)
    names = {p.name for p in out.iterdir()}
    assert {"frf_tau0.csv", "frf_tau0p03.csv", "freq_bode.png", "freq_nyquist.png",
            "freq_frf.png", "freq_roots.png"} <= names
    assert all(str(out / n) in doc[0]["files"] for n in ("frf_tau0.csv", "freq_bode.png"))
    un = run_json(capsys, "freq", "--gain", "paper-sfc", "--tau", "0.06", "--outputs",
                  "floors", "--out", str(tmp_path / "un"), *FAST)
    assert not any(f.endswith(".csv") for f in un[0]["files"])  # unstable: no FRF table
    with open(out / "frf_tau0p03.csv", encoding="utf-8") as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == 40 and "floors[0]<-f1_gain" in rows[0]
    peak = doc[1]["hinf"]["floors[0]<-f1"]["peak_gain"]
    assert max(float(r["floors[0]<-f1_gain"]) for r in rows) <= peak * (1 + 1e-9)


def test_text_output(capsys):
    code, out, _ = run(capsys, "freq", "--gain", "paper-sfc", "--tau", "0.01", "--outputs",
                       "floors", *FAST)
    assert code == 0 and "floors[0]<-f1" in out and "delay margin 0.04442" in out


@pytest.mark.parametrize("argv,msg", [
    (("--tau", "-0.1"), "--tau"),
    (("--tau", "0.01,abc"), "--tau"),
    (("--tau", "0.01", "--outputs", "floors,wave"), "--outputs"),
    (("--tau", "0.01", "--points", "3"), "--points"),
    (("--tau", "0.01", "--band", "5,1"), "--band"),
    (("--tau", "0.01", "--gain", "1,2,3"), "gain"),
    (("--tau", "0.01", "--preset", "no-such-preset"), "preset"),
])
def test_bad_input_one_line_exit_2(capsys, argv, msg):
    args = ["freq", *(("--gain", "paper-sfc") if "--gain" not in argv else ()), *argv,
            "--json"]
    code = main(list(args))
    out, err = capsys.readouterr()
    assert code == 2
    assert len(err.strip().splitlines()) == 1 and msg in err
    assert "error" in json.loads(out)
