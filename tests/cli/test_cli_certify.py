"""CLI contracts of `certify` (fixed-gain delay certificates) and `verify`'s delay source."""

import json

import numpy as np
import pytest

from cli_run import run, run_json
from jacketctl.analysis.margin import delay_margin
from jacketctl.io.designfile import save_design
from jacketctl.io.gains import NAMED_GAINS
from jacketctl.model.presets import PRESETS
from jacketctl.synthesis import lkf

pytestmark = pytest.mark.filterwarnings("ignore:Solution may be inaccurate")

A, B, D = PRESETS["paper"].platform.matrices()
K = np.asarray(NAMED_GAINS["paper-sfc"], dtype=float)


def test_certify_one_delay(capsys):
    d = run_json(capsys, "certify", "--gain", "paper-sfc", "--condition", "Wirtinger",
                 "--tau", "0.03")
    for k in ("schema", "version", "certified", "lmi_max_eig", "condition", "tau_s",
              "proved_by", "delay_margin_s", "mu", "gain", "reasons"):
        assert k in d
    assert d["certified"] is True and d["lmi_max_eig"] < 0
    assert d["condition"] == "Wirtinger"  # the name given
    assert d["proved_by"] == "wirtinger analysis LMI" and d["tau_s"] == 0.03
    assert d["mu"] == PRESETS["paper"].mu
    # Past the exact margin (0.0444 s): not certified, exit 3, an error key.
    d = run_json(capsys, "certify", "--gain", "paper-sfc", "--condition", "jensen",
                 "--tau", "0.045", "--mu", "0", code=3)
    assert d["certified"] is False and d["proved_by"] is None and "error" in d


def test_certify_search(capsys):
    d = run_json(capsys, "certify", "--gain", "paper-sfc", "--condition", "jensen",
                 "--tol", "1e-3")
    for k in ("schema", "version", "max_certified_tau_s", "bracket_s", "delay_margin_s",
              "condition", "status", "attempts", "proved_by"):
        assert k in d
    r = lkf.max_certified_delay_fixed_gain("jensen", A, B, D, K, PRESETS["paper"].mu,
                                           tol=1e-3)
    assert d["max_certified_tau_s"] == pytest.approx(r.max_certified_tau)
    assert d["status"] == "ok" and d["condition"] == "jensen"
    lo, hi = d["bracket_s"]
    assert lo == d["max_certified_tau_s"] and hi - lo <= 1e-3
    assert d["delay_margin_s"] == pytest.approx(delay_margin(A, B, K))
    assert max(a["tau_s"] for a in d["attempts"]) >= d["delay_margin_s"]
    assert {a["outcome"] for a in d["attempts"]} <= set(lkf.OUTCOMES)
    c, out, _ = run(capsys, "certify", "--gain", "paper-sfc", "--condition", "jensen",
                    "--tol", "1e-3")
    assert c == 0 and "certified tau <=" in out and len(out.strip().splitlines()) <= 2


def test_certify_nothing_certified_exits_3(capsys):
    # A tiny search upper end with a negative-leading gain: nothing below 1 ms for mu = 5.
    g = ",".join(f"{v:g}" for v in K)
    d = run_json(capsys, "certify", "--gain", g, "--condition", "jensen", "--mu", "50",
                 "--tol", "1e-2", code=3)
    assert d["max_certified_tau_s"] == 0.0 and "error" in d and d["status"] in ("none",
                                                                                 "failed")


@pytest.mark.parametrize("argv", [
    ["--condition", "bessel"],
    ["--condition", "jensen", "--tau", "-1"],
    ["--condition", "jensen", "--mu", "-0.1"],
    ["--condition", "jensen", "--tol", "0"],
])
def test_certify_bad_input_exits_2(capsys, argv):
    c, out, err = run(capsys, "certify", "--gain", "paper-sfc", *argv, "--json")
    assert c == 2 and "error" in json.loads(out) and "Traceback" not in err


def test_certify_unstable_gain_exits_3(capsys):
    d = run_json(capsys, "certify", "--gain", "0,0,0,0,0,1e6", "--condition", "jensen",
                 "--tau", "0.01", code=3)
    assert "error" in d


# ------------------------------------------------------------------ verify: the delay checked
@pytest.fixture(scope="module")
def dd_file(tmp_path_factory):
    """A (22) certificate of the published gain at 0.03 s (fixed-K analysis LMI)."""
    c = lkf.certify_delay("jensen", A, B, D, K, 0.03, PRESETS["paper"].mu)
    assert c.certified
    p = tmp_path_factory.mktemp("v") / "dd.json"
    save_design(p, gain=K, kind="ddsfc", tau_s=0.03, mu=PRESETS["paper"].mu,
                certificate={"P": c.P, "Q": c.Q, "R": c.R})
    return p, c


def test_verify_uses_the_files_tau(capsys, dd_file):
    p, _ = dd_file
    v = run_json(capsys, "verify", "--gain", str(p), "--certificate", str(p))
    assert v["certified"] is True and v["tau_s"] == 0.03 and v["tau_source"] == "file"
    assert v["condition"] == "(22)"
    v = run_json(capsys, "verify", "--gain", str(p), "--certificate", str(p), "--tau", "0.01")
    assert v["tau_s"] == 0.01 and v["tau_source"] == "--tau"
    c, out, _ = run(capsys, "verify", "--gain", str(p), "--certificate", str(p))
    assert c == 0 and "tau_s" in out


def test_verify_without_tau_anywhere_exits_2(capsys, tmp_path, dd_file):
    _, c = dd_file
    f = tmp_path / "notau.json"
    f.write_text(json.dumps({"gain": K.tolist(), "certificate": {
        "P": c.P.tolist(), "Q": c.Q.tolist(), "R": c.R.tolist()}}), encoding="utf-8")
    code, out, err = run(capsys, "verify", "--gain", "paper-sfc", "--certificate", str(f),
                         "--json")
    assert code == 2 and "give --tau" in err and "error" in json.loads(out)
    v = run_json(capsys, "verify", "--gain", "paper-sfc", "--certificate", str(f),
                 "--tau", "0.03")
    assert v["certified"] is True
