"""Provenance (jacketctl.io.provenance) and what saved designs record of it."""

from __future__ import annotations

import json
import sys
from importlib import metadata

import numpy as np

from jacketctl.io.designfile import load_design, save_design
from jacketctl.io.provenance import LIBRARIES, code_hash, environment, library_versions

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib


def test_versions_are_the_installed_ones():
    v = library_versions()
    assert set(v) == set(LIBRARIES)
    for name in ("numpy", "scipy", "cvxpy", "scs", "clarabel", "numba"):
        assert v[name] == metadata.version(name)
    assert v["jacketctl"]
    assert environment() == {"versions": v, "code_hash": code_hash()}


def test_code_hash_covers_the_synthesis_sources(monkeypatch, tmp_path):
    import jacketctl.io.provenance as pv

    pkg = tmp_path / "pkg"
    (pkg / "synthesis").mkdir(parents=True)
    src = pkg / "synthesis" / "ddsfc.py"
    src.write_text("x = 1\n")
    monkeypatch.setattr(pv, "_design_sources", lambda: [src])
    monkeypatch.setattr(pv, "__file__", str(pkg / "io" / "provenance.py"))
    h1 = pv.code_hash.__wrapped__()
    src.write_text("x = 2\n")
    assert pv.code_hash.__wrapped__() != h1


def test_design_sources_include_synthesis_and_delay():
    import jacketctl.io.provenance as pv

    names = {f.as_posix().split("jacketctl/")[-1] for f in pv._design_sources()}
    assert {"synthesis/ddsfc.py", "synthesis/sfc.py", "synthesis/certificates.py",
            "analysis/margin.py", "model/platform.py"} <= names


def test_saved_designs_record_versions(tmp_path):
    for suf in (".json", ".toml", ".mat"):
        p = save_design(tmp_path / f"d{suf}", gain=np.ones(6), kind="gain",
                        provenance={"preset": "paper"})
        prov = load_design(p)["provenance"]
        assert prov["preset"] == "paper"
        assert prov["versions"]["scs"] == library_versions()["scs"]
        assert set(prov["versions"]) >= {"numpy", "scipy", "cvxpy", "scs", "clarabel", "numba",
                                         "jacketctl"}
        assert prov["code_hash"] == code_hash()
    raw = tomllib.loads((tmp_path / "d.toml").read_text())
    assert raw["provenance"]["versions"]["numpy"] == np.__version__
    assert json.loads((tmp_path / "d.json").read_text())["provenance"]["code_hash"]
