"""The DDSFC design of ``reproduce``: requirement (a) under the installed SCS, the design file
shipped in the package (provenance, re-verified on load, refused when it fails)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from jacketctl.cli import main
from jacketctl.io.designfile import load_design, save_design
from jacketctl.io.provenance import library_versions
from jacketctl.model.presets import get_preset
from jacketctl.studies.reproduce import (
    DDSFC_DESIGN_TAU,
    SHIPPED_DDSFC,
    load_shipped_ddsfc,
    shipped_ddsfc_path,
)
from jacketctl.synthesis.errors import DesignError

#: Issue 10 (a): with every supported SCS version the design at 0.08 s is certified with its
#: exact delay margin in this band (s). Measured: SCS 3.3.1 0.102371 s, 3.3.2 0.101132 s.
MARGIN_BAND_S = (0.100, 0.106)


@pytest.fixture(scope="module")
def plant():
    pre = get_preset("paper-calibrated")
    return pre, pre.platform.matrices()


def test_design_at_008_is_certified_in_the_band_with_the_installed_scs():
    rc_json = _run_json(["design", "ddsfc", "--tau", "0.08", "--json"])
    scs = library_versions()["scs"]
    assert rc_json["certified"] is True, scs
    m = rc_json["delay_margin_s"]
    assert MARGIN_BAND_S[0] <= m <= MARGIN_BAND_S[1], f"SCS {scs}: exact margin {m} s"


def _run_json(argv):
    import contextlib
    import io

    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        assert main(argv) == 0
    return json.loads(buf.getvalue())


def test_shipped_file_is_package_data_with_provenance(plant):
    pre, (A, B, D) = plant
    path = shipped_ddsfc_path()
    assert path.name == SHIPPED_DDSFC and path.parent.name == "data"
    doc = load_design(path)
    pv = doc["provenance"]
    assert doc["kind"] == "ddsfc" and doc["tau_s"] == DDSFC_DESIGN_TAU
    assert set(pv["versions"]) >= {"numpy", "scipy", "cvxpy", "scs", "clarabel", "numba",
                                   "jacketctl"}
    assert pv["made_by"] == "scripts/make_shipped_design.py" and len(pv["date"]) == 10
    assert pv["ccl_settings"]["ccl_solver"] == "SCS" and pv["ccl_settings"]["max_iter"] > 0
    d = load_shipped_ddsfc(A, B, D, pre.mu)
    assert np.array_equal(d["gain"], doc["gain"]) and d["lmi_max_eig"] < 0
    from jacketctl.analysis.margin import delay_margin

    assert MARGIN_BAND_S[0] <= delay_margin(A, B, d["gain"]) <= MARGIN_BAND_S[1]


def _tampered(tmp_path, scale_gain=1.0, scale_R=1.0):
    doc = load_design(shipped_ddsfc_path())
    c = dict(doc["certificate"])
    c["R"] = c["R"] * scale_R
    p = tmp_path / SHIPPED_DDSFC
    save_design(p, gain=doc["gain"] * scale_gain, kind="ddsfc", tau_s=doc["tau_s"],
                mu=doc["mu"], certificate=c, provenance=doc["provenance"])
    return p


def test_a_file_whose_certificate_fails_is_refused(plant, tmp_path):
    pre, (A, B, D) = plant
    for kw in ({"scale_gain": 3.0}, {"scale_R": 1e-3}):
        with pytest.raises(DesignError, match="fails its certificate of \\(22\\)"):
            load_shipped_ddsfc(A, B, D, pre.mu, _tampered(tmp_path, **kw))
    with pytest.raises(DesignError, match="not a DDSFC design"):
        load_shipped_ddsfc(A, B, D, pre.mu + 0.1, shipped_ddsfc_path())
    with pytest.raises(DesignError, match="not found"):
        load_shipped_ddsfc(A, B, D, pre.mu, tmp_path / "missing.json")


def test_cli_refuses_in_one_line(tmp_path, monkeypatch, capsys):
    import jacketctl.studies.reproduce as rp

    bad = _tampered(tmp_path, scale_gain=3.0)
    monkeypatch.setattr(rp, "shipped_ddsfc_path", lambda: bad)
    monkeypatch.setenv("JACKETCTL_CACHE", str(tmp_path / "cache"))
    rc = main(["reproduce", "--quick", "--no-figures", "--out", str(tmp_path / "o"), "--json"])
    out, err = capsys.readouterr()
    assert rc == 3
    # progress lines precede it on stderr; the refusal itself is one line, the last
    errors = [ln for ln in err.splitlines() if ln.startswith("jacketctl: error:")]
    assert len(errors) == 1 and err.splitlines()[-1] == errors[0]
    assert "--redesign" in errors[0] and "Traceback" not in err
    assert "error" in json.loads(out)


def test_reproduce_uses_the_shipped_design_unless_redesign(plant, tmp_path):
    from jacketctl.studies.reproduce import ReproduceSettings, _designs

    pre, (A, B, D) = plant
    log = []
    d = _designs(pre.platform, pre.mu, ReproduceSettings(cache_dir=str(tmp_path)), log.append)
    dd = d["DDSFC (ours)"]
    assert dd["origin"] == "shipped" and dd["file"] == SHIPPED_DDSFC
    assert np.array_equal(dd["gain"], load_design(shipped_ddsfc_path())["gain"])
    assert "shipped design file" in dd["made"] and "SCS" in dd["made"]
    assert not list(tmp_path.glob("ddsfc-*.json"))  # nothing designed
