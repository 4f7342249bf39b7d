"""`jacketctl reproduce` end to end on a short setting: files, keys, finite numbers."""

import json
import math

import pytest

from jacketctl.cli import main

ROW_KEYS = ("controller", "tau_s", "floors_pp_m", "control_range_n", "stroke_range_m",
            "diverged", "paper_floors_pp_m", "paper_control_range_n")


@pytest.fixture(scope="module")
def outdir(tmp_path_factory):
    import os

    out = tmp_path_factory.mktemp("rep")
    cache = tmp_path_factory.mktemp("cache")
    old = os.environ.get("JACKETCTL_CACHE")
    os.environ["JACKETCTL_CACHE"] = str(cache)
    try:
        # --redesign: the DDSFC design is made (and cached) in the run; the shipped design
        # (the default) is tested in test_shipped_design.py
        assert main(["reproduce", "--quick", "--redesign", "--out", str(out / "r"),
                     "--json"]) == 0
    finally:
        if old is None:
            os.environ.pop("JACKETCTL_CACHE")
        else:
            os.environ["JACKETCTL_CACHE"] = old
    assert list((cache / "designs").glob("ddsfc-*.json"))  # the design was cached
    return out / "r"


def _finite(x):
    if isinstance(x, (int, float)) and not isinstance(x, bool):
        assert math.isfinite(x)
    elif isinstance(x, list):
        for v in x:
            _finite(v)


def test_files(outdir):
    for f in ("report.md", "report.html", "results.json", "tables/table1.csv",
              "tables/table2.csv", "tables/table3.csv", "tables/delay_bounds.csv",
              "figures/fig02_05_sfc_tau0.png", "figures/fig15_ddsfc_tau0107.png"):
        assert (outdir / f).exists(), f
    md = (outdir / "report.md").read_text()
    assert "figures/fig10_sfc_tau0046.png" in md
    assert "data:image/png;base64," in (outdir / "report.html").read_text()


def test_results_json_keys_and_numbers(outdir):
    res = json.loads((outdir / "results.json").read_text())
    for k in ("schema", "version", "table1", "table2", "table3", "delay_bounds", "calibration"):
        assert k in res
    assert res["schema"] == 1
    for table in ("table1", "table2", "table3"):
        assert res[table]
        for row in res[table]:
            for k in ROW_KEYS:
                assert k in row, (table, k)
            if row["floors_pp_m"] is not None:
                assert len(row["floors_pp_m"]) == 3
                _finite(row["floors_pp_m"])
                _finite(row["control_range_n"])
                _finite(row["stroke_range_m"])
                if not row["diverged"]:  # absolute floor accelerations (m/s^2 and g)
                    acc, g = row["floors_accel_peak_m_s2"], row["floors_accel_peak_g"]
                    assert len(acc) == 3 and all(v > 0 for v in acc)
                    assert g == pytest.approx([v / 9.80665 for v in acc])
                    assert all(0 < r <= p for r, p in zip(row["floors_accel_rms_m_s2"], acc,
                                                          strict=True))
    names = [r["controller"] for r in res["table1"]]
    assert names[:4] == ["no control", "SFC (ours)", "SFC (published)", "DDSFC (ours)"]
    comp = [r for r in res["table1"] if r["controller"].endswith("(ours, representative)")]
    assert [r["controller"].split()[0] for r in comp] == ["NLC", "DOFC", "ISMC"]
    for r in comp:  # computed, with the source's numbers beside them
        assert r["floors_pp_m"] is not None and r["paper_floors_pp_m"] is not None
    taus2 = sorted({r["tau_s"] for r in res["table2"]})
    assert {0.02, 0.026, 0.03, 0.04, 0.042, 0.045, 0.046} <= set(taus2)
    for b in res["delay_bounds"]:
        assert b["delay_margin_s"] is not None and b["delay_margin_s"] > 0
        assert b["simulation"]["duration_s"] > 0
    # the published SFC at tau = 0 reproduces the calibration (floors within 2 %)
    pub = res["table1"][2]
    for ours, ref in zip(pub["floors_pp_m"], pub["paper_floors_pp_m"], strict=True):
        assert abs(ours / ref - 1) <= 0.02
    # the exact margin of the published gain brackets the simulated bound on the 5 ms grid
    b = next(b for b in res["delay_bounds"] if b["controller"] == "SFC (published)")
    assert abs(b["simulated_bound_s"] - b["delay_margin_s"]) <= 0.01


def test_certified_delays_by_condition(outdir):
    res = json.loads((outdir / "results.json").read_text())
    rows = res["certified_delays"]
    assert {r["controller"] for r in rows} == {"SFC (ours)", "SFC (published)", "DDSFC (ours)"}
    for r in rows:
        # each condition certifies at least Jensen's delay, none exceeds the exact margin
        assert 0 < r["jensen"] <= r["wirtinger"] + 1e-4 <= r["delay_margin_s"] + 2e-4
        assert r["bessel-legendre"] <= r["delay_margin_s"]
    dd = next(r for r in rows if r["controller"] == "DDSFC (ours)")
    assert dd["jensen"] >= 0.08 - 1e-4  # the design's own certificate level


def test_provenance_roles_and_source_bounds(outdir):
    from jacketctl.io.provenance import library_versions

    res = json.loads((outdir / "results.json").read_text())
    v = res["environment"]["versions"]
    assert v == library_versions() and res["environment"]["code_hash"]
    assert res["ddsfc_design"]["used"] == "redesigned" and res["ddsfc_design"]["file"] is None
    assert "--redesign" in res["ddsfc_design"]["made"]
    roles = {(r["controller"], r["tau_s"]): r["role"] for t in ("table1", "table2", "table3")
             for r in res[t]}
    assert roles[("no control", 0.0)] == "fitted"
    assert roles[("SFC (published)", 0.0)] == "fitted"
    assert {r for k, r in roles.items() if k not in (("no control", 0.0),
                                                     ("SFC (published)", 0.0))} == {"prediction"}
    claims = {b["controller"]: b["paper_claim_s"] for b in res["delay_bounds"]}
    assert claims == {"SFC (published)": 0.045, "SFC (ours)": None, "DDSFC (ours)": None}
    for b in res["delay_bounds"]:  # scanned to the first failure, below the 2 x margin cap
        assert b["simulated_bound_beyond_scan"] is False
        assert b["simulation"]["cap_s"] == 2 * b["delay_margin_s"]
        assert b["simulated_first_failure_s"] > b["simulated_bound_s"]
    md = (outdir / "report.md").read_text()
    assert "| fitted |" in md and "| prediction |" in md and "DDSFC design used:" in md


# ------------------------------------------------------------------ rules on synthetic rows
# Unit tests of the flag (no simulation; the module-scoped
# ``outdir`` run above is not requested here).
def _row(floors, u=None):
    return {"controller": "x", "tau_s": 0.0, "floors_pp_m": floors, "control_range_n": u}


def test_rows_beyond_5_percent_of_the_source_are_flagged():
    from jacketctl.studies.reproduce import _with_paper

    src = [0.2, 0.3, 0.4]
    r = _with_paper(_row([0.22, 0.3, 0.4]), src, None)  # floor 1 is 10 % high
    assert r["flagged"] and r["max_abs_deviation"] == pytest.approx(0.10)
    assert r["floors_pp_deviation"] == pytest.approx([0.10, 0.0, 0.0])
    assert _with_paper(_row([0.2, 0.3, 0.4 * 0.949]), src, None)["flagged"]  # 5.1 % low
    assert not _with_paper(_row([0.2 * 1.049, 0.3, 0.4 * 0.951]), src, None)["flagged"]
    # the control range counts too; a floor the source does not give does not
    r = _with_paper(_row([0.2, 0.3, 0.4], u=1.1e5), src, 1.0e5)
    assert r["flagged"] and r["control_range_deviation"] == pytest.approx(0.10)
    r = _with_paper(_row([0.2, 0.9, 0.4]), [0.2, None, 0.4], None)
    assert not r["flagged"] and r["floors_pp_deviation"][1] is None
    r = _with_paper(_row([0.2, 0.3, 0.4]), None, None)  # nothing to compare with
    assert not r["flagged"] and r["max_abs_deviation"] is None
