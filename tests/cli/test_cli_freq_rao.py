"""``jacketctl freq --inputs ...,eta [--rao-sea SPEC | --rao-wave SPEC]``: the RAO channels,
their linearisation key, the CSV columns, the old contract untouched, one-line errors."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest

from cli_run import run, run_json
from jacketctl.cli import main
from jacketctl.controllers.loop import ClosedLoop
from jacketctl.controllers.seastate import SpectralError
from jacketctl.io.gains import NAMED_GAINS
from jacketctl.model.presets import get_preset
from jacketctl.model.seas import SeaState

FAST = ("--points", "300", "--frf-points", "40")
K = np.asarray(NAMED_GAINS["paper-sfc"])


def test_default_inputs_keep_the_old_objects(capsys):
    (old,) = run_json(capsys, "freq", "--gain", "paper-sfc", "--tau", "0.03", *FAST)
    (new,) = run_json(capsys, "freq", "--gain", "paper-sfc", "--tau", "0.03", "--inputs",
                      "f1,f2", *FAST)
    assert old["inputs"] == ["f1", "f2"] and old["rao_linearisation"] is None
    assert old["rao_stable"] is None
    assert new["hinf"] == old["hinf"]


def test_eta_channels_small_amplitude_equal_the_api(capsys):
    (d,) = run_json(capsys, "freq", "--gain", "paper-sfc", "--tau", "0.03", "--inputs",
                    "f1,eta", "--outputs", "floors,control", *FAST)
    assert d["inputs"] == ["f1", "eta"] and d["rao_linearisation"] == "small-amplitude"
    assert d["rao_stable"] is True
    assert set(d["hinf"]) == {"floors[0]<-f1", "control<-f1", "floors<-f", "control<-f",
                              "floors[0]<-eta", "control<-eta", "floors<-eta"}
    preset = get_preset("paper")
    ref = ClosedLoop(preset.platform, K, 0.03).hinf_norm(
        outputs=["floors"], inputs=["eta"], points=300, base=preset.wave_force(),
        band=tuple(d["band_rad_s"]))
    assert d["hinf"]["floors[0]<-eta"]["peak_gain"] == pytest.approx(
        ref.peaks["floors[0]<-eta"].peak_gain, rel=1e-12)
    # f1 alone: the same numbers as the default run's f1 channels
    (full,) = run_json(capsys, "freq", "--gain", "paper-sfc", "--tau", "0.03", "--outputs",
                       "floors,control", *FAST)
    assert d["hinf"]["floors[0]<-f1"] == full["hinf"]["floors[0]<-f1"]


def test_rao_sea_and_wave_linearisations(capsys):
    args = ("freq", "--gain", "paper-sfc", "--tau", "0.03", "--inputs", "eta", "--outputs",
            "floors", *FAST)
    (s,) = run_json(capsys, *args, "--rao-sea", "jonswap:hs=4:tp=9")
    (a,) = run_json(capsys, *args)
    assert s["rao_linearisation"] == "sea jonswap:hs=4:tp=9"
    assert s["inputs"] == ["eta"] and set(s["hinf"]) == {"floors[0]<-eta", "floors<-eta"}
    # the Borgman damping of the sea lowers the resonant RAO against the small-amplitude one
    assert s["hinf"]["floors[0]<-eta"]["peak_gain"] < a["hinf"]["floors[0]<-eta"]["peak_gain"]
    preset = get_preset("paper")
    ref = ClosedLoop(preset.platform, K, 0.03).hinf_norm(
        outputs=["floors"], inputs=["eta"], points=300, sea=SeaState("jonswap", 4.0, 9.0),
        base=preset.wave_force(), band=tuple(s["band_rad_s"]))
    assert s["hinf"]["floors[0]<-eta"]["peak_gain"] == pytest.approx(
        ref.peaks["floors[0]<-eta"].peak_gain, rel=1e-12)
    (c,) = run_json(capsys, *args, "--rao-wave", "wave:current=1.0")
    assert c["rao_linearisation"] == "small-amplitude"
    assert c["hinf"]["floors[0]<-eta"]["peak_gain"] != a["hinf"]["floors[0]<-eta"]["peak_gain"]


def test_unstable_delay_gives_null_eta_channels(capsys):
    doc = run_json(capsys, "freq", "--gain", "paper-sfc", "--tau", "0.03,0.06", "--inputs",
                   "eta", "--outputs", "stroke", "--inline-frf", *FAST)
    assert doc[1]["stable"] is False and doc[1]["rao_stable"] is False
    assert all(v == {"peak_gain": None, "peak_omega_rad_s": None}
               for v in doc[1]["hinf"].values())
    assert doc[1]["frf"] is None
    assert set(doc[0]["frf"]["channels"]) == {"stroke<-eta"}


def test_sea_linearisation_failing_where_the_loop_is_unstable(capsys, monkeypatch):
    real = ClosedLoop.elevation_input

    def fails(self, sea=None, base=None):
        if sea is not None and self.tau > 0.05:
            raise SpectralError("the stochastic linearisation did not converge")
        return real(self, sea, base)

    monkeypatch.setattr(ClosedLoop, "elevation_input", fails)
    doc = run_json(capsys, "freq", "--gain", "paper-sfc", "--tau", "0.03,0.06", "--inputs",
                   "eta", "--outputs", "stroke", "--rao-sea", "jonswap:hs=4:tp=9", *FAST)
    assert doc[1]["rao_stable"] is None
    assert doc[1]["hinf"] == {"stroke<-eta": {"peak_gain": None, "peak_omega_rad_s": None}}
    assert any("no eta channels" in w for w in doc[1]["warnings"])
    assert doc[0]["hinf"]["stroke<-eta"]["peak_gain"] > 0
    # where the loop is stable, a failing linearisation is exit 3, one line
    monkeypatch.setattr(ClosedLoop, "elevation_input", lambda self, sea=None, base=None: (
        _ for _ in ()).throw(SpectralError("did not converge")))
    code, out, err = run(capsys, "freq", "--gain", "paper-sfc", "--tau", "0.03", "--inputs",
                         "eta", "--rao-sea", "jonswap:hs=4:tp=9", "--json", *FAST)
    errors = [ln for ln in err.splitlines() if ln.startswith("jacketctl: error")]
    assert code == 3 and len(errors) == 1 and "did not converge" in errors[0]
    assert "error" in json.loads(out)


def test_csv_has_the_eta_columns(capsys, tmp_path):
    out = tmp_path / "rao"
    (d,) = run_json(capsys, "freq", "--gain", "paper-sfc", "--tau", "0.02", "--inputs",
                    "f2,eta", "--outputs", "floors", "--out", str(out), *FAST)
    with open(out / "frf_tau0p02.csv", encoding="utf-8") as fh:
        rows = list(csv.DictReader(fh))
    assert {"floors[0]<-f2_gain", "floors[0]<-eta_gain", "floors[0]<-eta_phase_rad"} <= \
        set(rows[0])
    assert "floors[0]<-f1_gain" not in rows[0]
    peak = d["hinf"]["floors[0]<-eta"]["peak_gain"]
    assert max(float(r["floors[0]<-eta_gain"]) for r in rows) <= peak * (1 + 1e-9)
    assert (out / "freq_rao.png").exists() and str(out / "freq_rao.png") in d["files"]


@pytest.mark.parametrize("argv,msg", [
    (("--inputs", "f3"), "--inputs"),
    (("--inputs", "f1,f1"), "--inputs"),
    (("--inputs", "wave"), "--inputs"),
    (("--inputs", ""), "--inputs"),
    (("--rao-sea", "jonswap:hs=4:tp=9"), "add eta"),
    (("--inputs", "eta", "--rao-sea", "jonswap:hs=4"), "--rao-sea"),
    (("--inputs", "eta", "--rao-wave", "harmonic:1:1:1"), "--rao-wave"),
    (("--inputs", "eta", "--rao-wave", "wave:cd=-1"), "--rao-wave"),
    (("--inputs", "eta", "--rao-sea", "pm:hs=2:tp=8", "--rao-wave", "wave"), "--rao-wave"),
])
def test_bad_rao_input_one_line_exit_2(capsys, argv, msg):
    code = main(["freq", "--gain", "paper-sfc", "--tau", "0.01", *argv, "--json"])
    out, err = capsys.readouterr()
    assert code == 2, err
    errors = [ln for ln in err.splitlines() if ln.startswith("jacketctl: error")]
    assert len(errors) == 1 and msg in errors[0]
    assert "error" in json.loads(out)


def test_four_mode_platform_rao(capsys):
    from pathlib import Path

    p4 = str(Path(__file__).parent.parent / "_data" / "platform4.toml")
    (d,) = run_json(capsys, "freq", "--preset", p4, "--gain", ",".join(["0"] * 10), "--tau",
                    "0", "--inputs", "eta", "--outputs", "floors", "--rao-sea",
                    "jonswap:hs=4:tp=9", *FAST)
    assert d["rao_stable"] is True and d["inputs"] == ["eta"]
    assert set(d["hinf"]) == {"floors[0]<-eta", "floors[1]<-eta", "floors<-eta"}
    assert all(v["peak_gain"] > 0 for v in d["hinf"].values())
