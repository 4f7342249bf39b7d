"""CLI contracts of `design` and `verify`: JSON keys, saved designs, certificate checks."""

import json

import numpy as np
import pytest

from cli_run import run, run_json
from jacketctl.cli import main
from jacketctl.io.designfile import load_design, save_design


@pytest.fixture(scope="module")
def sfc_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("d") / "sfc.toml"
    assert main(["design", "sfc", "--save", str(path), "--json"]) == 0
    return path


def test_design_sfc_contract(capsys, tmp_path):
    d = run_json(capsys, "design", "sfc", "--save", str(tmp_path / "s.json"))
    for k in ("schema", "version", "gain", "certified", "lmi_max_eig", "certificate", "solver",
              "delay_margin_s", "solve_s"):
        assert k in d
    assert d["certified"] is True and d["lmi_max_eig"] < 0
    assert set(d["certificate"]) >= {"P", "Kb"}
    P = np.array(d["certificate"]["P"])
    # K = Kb P^-1
    np.testing.assert_allclose(np.array(d["gain"]) @ P, d["certificate"]["Kb"], rtol=1e-9)
    assert d["delay_margin_s"] > 0
    saved = load_design(tmp_path / "s.json")
    np.testing.assert_array_equal(saved["gain"], d["gain"])
    assert saved["kind"] == "sfc" and saved["provenance"]["solver"] == d["solver"]


@pytest.mark.parametrize("suffix", [".toml", ".json", ".mat"])
def test_saved_design_verifies_and_works_as_gain(capsys, tmp_path, sfc_file, suffix):
    doc = load_design(sfc_file)
    f = tmp_path / f"copy{suffix}"
    save_design(f, gain=doc["gain"], kind="sfc", mu=doc["mu"], certificate=doc["certificate"])
    v = run_json(capsys, "verify", "--gain", str(f), "--certificate", str(f))
    assert v["certified"] is True and v["condition"] == "(8)" and v["lmi_max_eig"] < 0
    m = run_json(capsys, "margin", "--gain", str(f))
    assert m["delay_margin_s"] == pytest.approx(doc["provenance"]["delay_margin_s"], abs=1e-12)


def test_tampered_certificate_fails_verify(capsys, tmp_path, sfc_file):
    doc = load_design(sfc_file)
    bad = tmp_path / "bad.toml"
    cert = dict(doc["certificate"])
    cert["P"] = -cert["P"]
    save_design(bad, gain=doc["gain"], kind="sfc", mu=doc["mu"], certificate=cert)
    v = run_json(capsys, "verify", "--gain", str(sfc_file), "--certificate", str(bad), code=3)
    assert v["certified"] is False and "error" in v
    # a certificate for one gain does not certify another
    v = run_json(capsys, "verify", "--gain", "paper-sfc", "--certificate", str(sfc_file), code=3)
    assert v["certified"] is False
    # an (8) certificate says nothing about a delay
    c, _, err = run(capsys, "verify", "--gain", str(sfc_file), "--certificate", str(sfc_file),
                    "--tau", "0.01")
    assert c == 2 and "(22)" in err


def test_design_errors(capsys):
    c, out, err = run(capsys, "design", "sfc", "--mu", "1e6", "--json")
    assert c == 3 and "infeasible" in json.loads(out)["error"].lower()
    assert len(err.strip().splitlines()) == 1
    c, _, err = run(capsys, "design", "sfc", "--solver", "NOPE")
    assert c == 2 and "NOPE" in err
    c, _, err = run(capsys, "design", "ddsfc")
    assert c == 2 and "--tau" in err
    c, _, err = run(capsys, "design", "ddsfc", "--tau", "-1")
    assert c == 2
    c, _, err = run(capsys, "design")
    assert c == 2


def test_design_ddsfc_small_delay_and_verify(capsys, tmp_path):
    f = tmp_path / "dd.toml"
    d = run_json(capsys, "design", "ddsfc", "--tau", "0.03", "--save", str(f))
    for k in ("schema", "version", "gain", "tau_s", "certified", "lmi_max_eig", "certificate",
              "iterations", "solver", "delay_margin_s", "solve_s"):
        assert k in d
    assert d["certified"] is True and d["tau_s"] == 0.03
    assert set(d["certificate"]) >= {"P", "Q", "R"}
    assert d["delay_margin_s"] > 0.03
    v = run_json(capsys, "verify", "--gain", str(f), "--tau", "0.03", "--certificate", str(f))
    assert v["certified"] is True and v["condition"] == "(22)"
    # the same certificate does not cover a much longer delay
    v = run_json(capsys, "verify", "--gain", str(f), "--tau", "0.5", "--certificate", str(f),
                 code=3)
    assert v["certified"] is False
