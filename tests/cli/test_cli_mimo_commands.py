"""`certify`, `verify`, `design`, `freq` and `simulate` with a two-actuator platform (the
4-mode, 2-TMD test preset) and m x n gain files. The oracles are independent of the CLI: the
numpy certificate checks, the exact margin of :mod:`jacketctl.analysis.margin`, the Python
API's simulation and metrics."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import tomllib

from cli_run import cli_json, run, run_json
from jacketctl.analysis.margin import delay_analysis
from jacketctl.io.designfile import load_design, save_design
from jacketctl.io.gains import load_gain_file
from jacketctl.model.presets import get_preset
from jacketctl.synthesis.certificates import check_ddsfc, check_sfc

PRESET = str(Path(__file__).resolve().parents[1] / "_data" / "platform4_2tmd.toml")


@pytest.fixture(scope="module")
def plant():
    P = get_preset(PRESET).platform
    return P, *P.matrices()


@pytest.fixture(scope="module")
def sfc(tmp_path_factory, plant):
    """`design sfc --save` on the 2-TMD platform: (JSON document, saved file)."""
    path = tmp_path_factory.mktemp("sfc") / "k2.toml"
    return cli_json("design", "sfc", "--preset", PRESET, "--save", str(path)), path


@pytest.fixture(scope="module")
def ddsfc(tmp_path_factory):
    """`design ddsfc --tau 0.005 --method eps-start --save` (a few seconds)."""
    path = tmp_path_factory.mktemp("dd") / "d2.json"
    return cli_json("design", "ddsfc", "--preset", PRESET, "--tau", "0.005", "--method",
                    "eps-start", "--save", str(path)), path


def one_line_error(code, out, err, match, *, json_out=False):
    assert code == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and match in lines[0] and "Traceback" not in err, err
    if json_out:
        assert "error" in json.loads(out)


# ------------------------------------------------------------------------- design, verify
def test_design_sfc_two_rows_saved_and_read_back(capsys, plant, sfc):
    P, A, B, D = plant
    doc, path = sfc
    K = np.array(doc["gain"])
    assert doc["actuators"] == 2 and K.shape == (2, 12) and doc["certified"] is True
    # the saved file holds both rows, exactly; --gain FILE reads them back as (m, n)
    np.testing.assert_array_equal(load_gain_file(path, 12, 2), K)
    saved = tomllib.loads(path.read_text())
    assert np.shape(saved["gain"]) == (2, 12)
    # independent oracles: the numpy check of (8) with the saved certificate, K = Kb P^-1,
    # the exact margin of the 2-input loop
    cert = load_design(path)["certificate"]
    assert check_sfc(A, B, D, cert["P"], cert["Kb"], doc["mu"]).certified
    np.testing.assert_allclose(K @ cert["P"], cert["Kb"], rtol=1e-9, atol=1e-9)
    assert doc["delay_margin_s"] == pytest.approx(delay_analysis(A, B, K).delay_margin,
                                                  rel=1e-12)
    m = run_json(capsys, "margin", "--preset", PRESET, "--gain", str(path))
    assert m["delay_margin_s"] == pytest.approx(doc["delay_margin_s"], rel=1e-12)


def test_design_sfc_text_prints_every_row(capsys, tmp_path):
    code, out, err = run(capsys, "design", "sfc", "--preset", PRESET)
    assert code == 0, err
    rows = [ln for ln in out.splitlines() if ln.strip().startswith("actuator ")]
    assert "K (2 x 12, one row per actuator):" in out and len(rows) == 2
    assert all(len(r.split("[", 1)[1].split(",")) == 12 for r in rows)


def test_m1_design_file_keeps_its_flat_gain(capsys, tmp_path):
    f = tmp_path / "k1.toml"
    d = run_json(capsys, "design", "sfc", "--save", str(f))
    assert "actuators" not in d and np.shape(d["gain"]) == (6,)
    assert np.shape(tomllib.loads(f.read_text())["gain"]) == (6,)  # one flat row, as before
    code, out, _ = run(capsys, "design", "sfc")
    assert "  K = [" in out and "actuator" not in out


def test_verify_two_row_sfc_certificate(capsys, sfc):
    doc, path = sfc
    v = run_json(capsys, "verify", "--preset", PRESET, "--gain", str(path), "--certificate",
                 str(path))
    assert v["certified"] is True and v["actuators"] == 2 and np.shape(v["gain"]) == (2, 12)
    assert v["condition"] == "(8)" and v["lmi_max_eig"] == pytest.approx(doc["lmi_max_eig"],
                                                                          rel=1e-6)


def test_verify_uses_the_second_row(capsys, tmp_path, sfc):
    """A gain whose second row differs from the certified one is not certified by it."""
    doc, path = sfc
    K = np.array(doc["gain"])
    K[1] *= 3.0
    bad = tmp_path / "k2bad.toml"
    save_design(bad, gain=K, kind="gain")
    v = run_json(capsys, "verify", "--preset", PRESET, "--gain", str(bad), "--certificate",
                 str(path), code=3)
    assert v["certified"] is False and "error" in v


def test_design_ddsfc_two_rows_verified(capsys, plant, ddsfc):
    P, A, B, D = plant
    doc, path = ddsfc
    K = np.array(doc["gain"])
    assert doc["actuators"] == 2 and K.shape == (2, 12) and doc["certified"] is True
    np.testing.assert_array_equal(load_gain_file(path, 12, 2), K)
    cert = load_design(path)["certificate"]
    # the numpy check of (22) (independent of the design's solver)
    assert check_ddsfc(A, B, D, K, cert["P"], cert["Q"], cert["R"], 0.005, doc["mu"]).certified
    v = run_json(capsys, "verify", "--preset", PRESET, "--gain", str(path), "--certificate",
                 str(path))
    assert v["certified"] is True and v["condition"] == "(22)" and v["tau_s"] == 0.005
    assert doc["delay_margin_s"] == pytest.approx(delay_analysis(A, B, K).delay_margin,
                                                  rel=1e-12)


# ---------------------------------------------------------------------------------- certify
def test_certify_two_row_gain_at_one_delay(capsys, plant, ddsfc):
    P, A, B, D = plant
    doc, path = ddsfc
    c = run_json(capsys, "certify", "--preset", PRESET, "--gain", str(path), "--condition",
                 "jensen", "--tau", "0.004")
    assert c["certified"] is True and c["actuators"] == 2 and np.shape(c["gain"]) == (2, 12)
    assert c["delay_margin_s"] == pytest.approx(doc["delay_margin_s"], rel=1e-12)
    # beyond the exact (2-input) margin no condition can certify (soundness)
    beyond = 1.05 * doc["delay_margin_s"]
    c = run_json(capsys, "certify", "--preset", PRESET, "--gain", str(path), "--condition",
                 "jensen", "--tau", f"{beyond:.6f}", code=3)
    assert c["certified"] is False and "error" in c


# ------------------------------------------------------------------------------ bad input
@pytest.mark.parametrize("argv, match", [
    (["certify", "--condition", "jensen", "--tau", "0.01",
      "--gain", ",".join(["1"] * 12)], "one actuator's row"),
    (["verify", "--certificate", "X", "--gain", "paper-sfc"], "published one-actuator gain"),
    (["design", "ddsfc", "--tau", "0"], "--tau: must be > 0"),
])
@pytest.mark.parametrize("json_out", [False, True])
def test_one_line_errors(capsys, argv, match, json_out):
    if argv[0] == "design":
        argv = [*argv[:2], "--preset", PRESET, *argv[2:]]
    else:
        argv = [argv[0], "--preset", PRESET, *argv[1:]]
    code, out, err = run(capsys, *argv, *(["--json"] if json_out else []))
    one_line_error(code, out, err, match, json_out=json_out)


def test_one_row_file_on_two_actuators_and_two_rows_on_one(capsys, tmp_path, sfc):
    doc, path = sfc
    one = tmp_path / "one.toml"
    save_design(one, gain=np.array(doc["gain"])[0], kind="gain")
    code, out, err = run(capsys, "verify", "--preset", PRESET, "--gain", str(one),
                         "--certificate", str(path))
    one_line_error(code, out, err, "expected an 2 x 12 gain matrix")
    code, out, err = run(capsys, "certify", "--gain", str(path), "--condition", "jensen",
                         "--tau", "0.01", "--json")
    one_line_error(code, out, err, "this platform has one actuator", json_out=True)


# ------------------------------------------------------------------------------------ freq
def test_freq_two_actuators_tables_and_figures(capsys, tmp_path, plant, sfc):
    P, A, B, D = plant
    doc, path = sfc
    out = tmp_path / "f"
    objs = run_json(capsys, "freq", "--preset", PRESET, "--gain", str(path), "--tau", "0.01",
                    "--outputs", "stroke", "--points", "64", "--frf-points", "20",
                    "--out", str(out))
    (o,) = objs
    assert o["actuators"] == 2 and np.shape(o["gain"]) == (2, 12) and o["stable"] is True
    assert {"stroke[0]<-f1", "stroke[1]<-f1", "stroke<-f"} <= set(o["hinf"])
    assert o["loop"]["delay_margin_s"] == pytest.approx(doc["delay_margin_s"], rel=1e-12)
    names = {Path(f).name for f in o["files"]}
    assert {"freq_loci.png", "freq_frf.png", "freq_roots.png", "frf_tau0p01.csv"} <= names
    assert "freq_bode.png" not in names and "freq_nyquist.png" not in names
    table = (out / "frf_tau0p01.csv").read_text()
    assert "stroke[1]<-f1" in table and "stroke[0]<-f4" in table
    code, text, err = run(capsys, "freq", "--preset", PRESET, "--gain", str(path), "--tau",
                          "0.01", "--outputs", "control", "--points", "32", "--frf-points", "2")
    assert code == 0 and "control[1]<-f1" in text and "an eigenvalue of L(j w)" in text


@pytest.mark.parametrize("sea", [None, "jonswap:hs=2:tp=8"])
def test_freq_eta_for_two_actuators_equals_the_study(capsys, sfc, sea):
    """--inputs eta (the wave-elevation RAO) with an m x n gain: control[i] / stroke[i]
    channels, the peaks of studies.frequency_study.delay_response (its oracles:
    tests/studies/test_frequency_study_mimo.py)."""
    from jacketctl.studies import frequency_study as fs

    doc, path = sfc
    (o,) = run_json(capsys, "freq", "--preset", PRESET, "--gain", str(path), "--tau", "0.01",
                    "--inputs", "eta", "--points", "64",
                    *([] if sea is None else ["--rao-sea", sea]))
    assert o["inputs"] == ["eta"] and o["actuators"] == 2 and o["rao_stable"] is True
    pre = get_preset(PRESET)
    A, B, _ = pre.platform.matrices()
    band = fs.default_frequency_band(A, B, np.array(doc["gain"]))
    assert o["band_rad_s"] == pytest.approx(list(band), rel=1e-12)
    r = fs.delay_response(pre.platform, np.array(doc["gain"]), 0.01, [1.0], forces=[],
                          eta=fs.rao_input(pre, pre.platform, sea=sea), band=band, points=64)
    for k in ("control[0]<-eta", "control[1]<-eta", "stroke[0]<-eta", "stroke[1]<-eta",
              "floors<-eta"):
        assert o["hinf"][k]["peak_gain"] == pytest.approx(r.peaks[k].peak_gain, rel=1e-9), k


# -------------------------------------------------------------------------------- simulate
SIM = ("--duration", "8", "--force", "harmonic:1.0:1.818:1", "--dt", "0.0025")


def _api_metrics(P, K, taus):
    """The Python API's run and per-actuator measures (the oracle of the CLI rows)."""
    from jacketctl.simulation.kernel import simulate
    from jacketctl.simulation.metrics import measure

    A, B, D = P.matrices()
    r = simulate(A, B, D, K, taus, duration=8.0, force="harmonic:1.0:1.818:1", dt=0.0025)
    return r, measure(r, P.output_matrix(), P.stroke_matrix(), None,
                      sv=P.stroke_velocity_matrix())


def test_simulate_per_actuator_metrics_equal_the_api(capsys, plant, sfc):
    P = plant[0]
    doc, path = sfc
    K = np.array(doc["gain"])
    (row,) = run_json(capsys, "simulate", "--preset", PRESET, "--gain", str(path),
                      "--delays", "0.005,0.015", *SIM)
    r, m = _api_metrics(P, K, np.array([0.005, 0.015]))
    acts = row["actuators"]
    assert [a["actuator"] for a in acts] == [1, 2] and row["delays_s"] == [0.005, 0.015]
    for c, a in enumerate(acts):
        assert a["delay_s"] == [0.005, 0.015][c]
        assert a["control_range_n"] == pytest.approx(m.control_range_by_actuator[c], rel=1e-12)
        assert a["control_rms_n"] == pytest.approx(m.control_rms_by_actuator[c], rel=1e-12)
        assert a["stroke_range_m"] == pytest.approx(m.stroke_range_by_actuator[c], rel=1e-12)
        assert a["stroke_rms_m"] == pytest.approx(m.stroke_rms_by_actuator[c], rel=1e-12)
        assert a["power_peak_w"] == pytest.approx(m.power_peak_by_actuator[c], rel=1e-12)
        assert a["stroke_peak_m"] == pytest.approx(
            np.max(np.abs(r.x @ P.stroke_matrix()[c])), rel=1e-12)
    # the m = 1 keys: the largest actuator's, as Metrics' scalars (the two actuators differ:
    # the first's or the last's would be seen)
    for k, field in (("control_range_n", "control_range"), ("control_rms_n", "control_rms"),
                     ("stroke_range_m", "stroke_range"), ("stroke_rms_m", "stroke_rms")):
        assert row[k] == max(a[k] for a in acts)
        assert row[k] == pytest.approx(getattr(m, field), rel=1e-12)
    assert abs(acts[0]["control_range_n"] - acts[1]["control_range_n"]) > 10.0
    for k in ("tau_s", "floors_pp_m", "control_range_n", "stroke_range_m", "stroke_peak_m",
              "stroke_limit_hit", "stable", "rightmost_root_per_s", "limits"):
        assert k in row
    np.testing.assert_allclose(row["floors_pp_m"], m.floors_pp, rtol=1e-12)
    assert row["tau_s"] == 0.015 and row["stable"] is True
    # the stability of the delay vector: the rightmost root by collocation (its own oracle)
    from jacketctl.analysis.margin import characteristic_roots_delays

    A, B, _ = P.matrices()
    z = characteristic_roots_delays(A, B, K, [0.005, 0.015], n_roots=1)[0]
    assert row["rightmost_root_per_s"][0] == pytest.approx(z.real, rel=1e-6)


def test_delays_equal_to_tau_and_distinct_delays_differ(capsys, sfc):
    doc, path = sfc
    base = ("simulate", "--preset", PRESET, "--gain", str(path), *SIM)
    (a,) = run_json(capsys, *base, "--tau", "0.01")
    (b,) = run_json(capsys, *base, "--delays", "0.01,0.01")
    (c,) = run_json(capsys, *base, "--delays", "0.01,0.02")
    for k in ("floors_pp_m", "floors_rms_m", "control_range_n", "stroke_range_m", "actuators",
              "tau_s", "steps"):
        assert a[k] == b[k], k  # exactly the same run
    assert a["stable"] == b["stable"]
    assert c["actuators"][1]["control_range_n"] != a["actuators"][1]["control_range_n"]
    assert c["floors_pp_m"] != a["floors_pp_m"]


def test_m1_delays_is_tau(capsys):
    base = ("simulate", "--gain", "paper-sfc", "--duration", "5", "--force",
            "harmonic:1:1.8:1")
    (a,) = run_json(capsys, *base, "--tau", "0.02")
    (b,) = run_json(capsys, *base, "--delays", "0.02")
    a.pop("wall_s"), b.pop("wall_s")
    assert a == b and "actuators" not in a and "delays_s" not in a


def test_simulate_text_table_and_csv(capsys, tmp_path, sfc):
    doc, path = sfc
    csv = tmp_path / "run.csv"
    code, out, err = run(capsys, "simulate", "--preset", PRESET, "--gain", str(path),
                         "--delays", "0.005,0.015", *SIM, "--output", str(csv))
    assert code == 0, err
    head = next(ln for ln in out.splitlines() if "tau (s)" in ln)
    assert "u1 range (N)" in head and "stroke2 (m)" in head
    cols = csv.read_text().splitlines()[0].split(",")
    assert cols[13:15] == ["u1", "u2"] and cols[-1] == "f4" and "x12" in cols


@pytest.mark.parametrize("extra, match", [
    (["--delays", "0.01"], "--delays: expected 2 delays (one per actuator channel), got 1"),
    (["--delays", "0.01,0.02,0.03"], "expected 2 delays"),
    (["--delays", "0.01,-0.02"], "delays must be >= 0"),
    (["--delays", "0.01,0.02", "--tau", "0.01"], "not both"),
    (["--delays", "0.01,0.02", "--tau-profile", "sin:0.01:0.001:1"], "not both"),
    (["--tau", "0.01", "--force-max", "100,200,300"], "one value for every actuator or 2"),
    (["--tau", "0.01", "--force-max", "100,0"], "--force-max: must be > 0"),
])
@pytest.mark.parametrize("json_out", [False, True])
def test_simulate_one_line_errors(capsys, sfc, extra, match, json_out):
    code, out, err = run(capsys, "simulate", "--preset", PRESET, "--gain", str(sfc[1]),
                         "--duration", "1", *extra, *(["--json"] if json_out else []))
    one_line_error(code, out, err, match, json_out=json_out)


def test_m1_delays_wrong_count(capsys):
    code, out, err = run(capsys, "simulate", "--gain", "paper-sfc", "--delays", "0.01,0.02",
                         "--duration", "1")
    one_line_error(code, out, err, "expected 1 delay (one per actuator channel)")


def test_certify_search_two_row_gain(capsys, ddsfc):
    """The largest certified delay of the 2-input loop: positive, below its exact margin
    (soundness), the bisection's bracket within --tol, the margin itself among the tries."""
    doc, path = ddsfc
    c = run_json(capsys, "certify", "--preset", PRESET, "--gain", str(path), "--condition",
                 "jensen", "--tol", "0.01")
    assert c["actuators"] == 2 and c["status"] == "ok"
    lo, hi = c["bracket_s"]
    assert 0.005 <= c["max_certified_tau_s"] == lo < c["delay_margin_s"] and hi - lo <= 0.01
    assert c["delay_margin_s"] == pytest.approx(doc["delay_margin_s"], rel=1e-12)
    assert any(a["tau_s"] == c["delay_margin_s"] and not a["certified"]
               for a in c["attempts"])
