"""``jacketctl delays``: the simulated-bound rule, the report tables, CLI argument errors.

The full run (designs, analyses, ~250 wave simulations) takes minutes; it is exercised by
``jacketctl delays`` itself, not here.
"""

from __future__ import annotations

import json

import numpy as np

from jacketctl.cli import main
from jacketctl.studies.delay_conditions import report_tables
from jacketctl.studies.simbound import bound_from_rows as _bound


def test_bound_stops_at_first_failure():
    ref = [1.0, 1.0, 1.0]
    rows = [{"tau_s": t, "diverged": False, "floors_pp_m": [a, a, a]}
            for t, a in ((0.01, 1.02), (0.02, 1.09), (0.03, 1.2), (0.04, 1.0))]
    assert _bound(rows, ref) == 0.02  # 0.04 is back within 10 %, but 0.03 failed first
    rows[0]["diverged"] = True
    assert _bound(rows, ref) is None


def test_bound_is_the_last_delay_within_10_percent():
    ref = [1.0, 2.0, 4.0]

    def rows(*amps):  # relative amplitude of every floor at tau = 0.01, 0.02, ...
        return [{"tau_s": 0.01 * (i + 1), "diverged": False,
                 "floors_pp_m": [a * v for v in ref]} for i, a in enumerate(amps)]

    assert _bound(rows(1.02, 1.09, 0.91, 1.2, 1.0), ref) == 0.03
    assert _bound(rows(1.05, 1.11, 1.0), ref) == 0.01  # 11 % high fails
    assert _bound(rows(1.05, 0.89, 1.0), ref) == 0.01  # 11 % low fails
    assert _bound(rows(1.11), ref) is None
    one = rows(1.0, 1.0)
    one[1]["floors_pp_m"][0] *= 1.15  # one floor out of three is enough to fail
    assert _bound(one, ref) == 0.01


def test_report_tables_from_a_result():
    c = {"jensen": 0.04, "wirtinger": 0.043, "bessel-legendre": 0.044}
    res = {"mu": 0.8, "simulation": {"duration_s": 300.0, "window_s": [200.0, 300.0],
                                     "grid_step_s": 0.001},
           "designs": [{"name": "SFC", "design_tau_s": 0.0, "certified_delay_s": c,
                        "delay_margin_s": 0.0444, "simulated_bound_s": 0.044,
                        "abscissa_per_s": -1.2, "tau0_floors_pp_m": [0.2, 0.21, 0.22],
                        "tau0_control_range_n": 5.7e4}],
           "conservatism": [{"name": "SFC", "delay_margin_s": 0.0444, "certified_mu0_s": c,
                             "fraction_of_margin": {k: v / 0.0444 for k, v in c.items()}}]}
    t1, t2 = report_tables(res)
    md = t1.to_markdown() + t2.to_markdown()
    assert "Bessel-Legendre" in md and "0.044" in md


def test_cli_rejects_config(capsys, tmp_path):
    cfg = tmp_path / "c.toml"
    cfg.write_text("w1 = 1.8\n")
    assert main(["delays", "--config", str(cfg), "--json"]) == 2
    assert '"schema": 1' in capsys.readouterr().out


# ------------------------------------------------------------------ the DDSFC design
def test_delays_uses_the_shipped_ddsfc_design(tmp_path):
    """The DDSFC row of ``delays`` is the design file shipped in the package (the same as
    reproduce's), re-checked on load; nothing is designed and the record says so."""
    from jacketctl.io.designfile import load_design
    from jacketctl.model.presets import get_preset
    from jacketctl.studies.delay_conditions import DelaysSettings, ddsfc_design
    from jacketctl.studies.shipped import SHIPPED_DDSFC, ddsfc_design_record, shipped_ddsfc_path

    pre = get_preset("paper-calibrated")
    A, B, D = pre.platform.matrices()
    d = ddsfc_design(A, B, D, pre.mu, DelaysSettings(cache_dir=str(tmp_path)))
    doc = load_design(shipped_ddsfc_path())
    assert d["origin"] == "shipped" and d["file"] == SHIPPED_DDSFC
    assert np.array_equal(d["gain"], doc["gain"]) and d["lmi_max_eig"] < 0
    rec = ddsfc_design_record(d)
    assert rec["used"] == "shipped" and rec["provenance"]["versions"]["scs"]
    assert "shipped design file" in rec["made"]
    assert not list(tmp_path.iterdir())  # nothing designed, nothing cached


def test_delays_refuses_a_failing_shipped_design(tmp_path, monkeypatch, capsys):
    import jacketctl.studies.shipped as sh
    from jacketctl.io.designfile import load_design, save_design

    doc = load_design(sh.shipped_ddsfc_path())
    bad = tmp_path / sh.SHIPPED_DDSFC
    save_design(bad, gain=doc["gain"] * 3.0, kind="ddsfc", tau_s=doc["tau_s"], mu=doc["mu"],
                certificate=doc["certificate"], provenance=doc["provenance"])
    monkeypatch.setattr(sh, "shipped_ddsfc_path", lambda: bad)
    monkeypatch.setenv("JACKETCTL_CACHE", str(tmp_path / "cache"))
    assert main(["delays", "--json"]) == 3
    out, err = capsys.readouterr()
    msg = json.loads(out)["error"]
    assert "fails its certificate of (22)" in msg and "jacketctl delays --redesign" in msg
    assert "Traceback" not in err


def test_delays_redesign_designs_anew(tmp_path):
    """``redesign``: a new CCL design (cached), certified, recorded as redesigned."""
    from jacketctl.model.presets import get_preset
    from jacketctl.studies.delay_conditions import DelaysSettings, ddsfc_design
    from jacketctl.studies.shipped import ddsfc_design_record
    from jacketctl.synthesis.certificates import check_ddsfc

    pre = get_preset("paper-calibrated")
    A, B, D = pre.platform.matrices()
    s = DelaysSettings(cache_dir=str(tmp_path), redesign=True)
    d = ddsfc_design(A, B, D, pre.mu, s)
    c = {k: np.asarray(v) for k, v in d["certificate"].items()}
    assert check_ddsfc(A, B, D, np.asarray(d["gain"]), c["P"], c["Q"], c["R"], 0.08,
                       pre.mu).certified
    rec = ddsfc_design_record(d)
    assert rec["used"] == "redesigned" and rec["file"] is None
    assert rec["provenance"]["ccl_solver"] == "SCS" and "environment" in rec["provenance"]
    assert len(list(tmp_path.glob("ddsfc-*.json"))) == 1
    again = ddsfc_design(A, B, D, pre.mu, s)  # from the cache now, same gain
    assert np.array_equal(np.asarray(again["gain"]), np.asarray(d["gain"]))


def test_report_tables_say_which_ddsfc_design():
    c = {"jensen": 0.04, "wirtinger": 0.043, "bessel-legendre": 0.044}
    res = {"mu": 0.8, "simulation": {"duration_s": 300.0, "window_s": [200.0, 300.0],
                                     "grid_step_s": 0.001},
           "ddsfc_design": {"used": "shipped", "made": "shipped design file `x.json`"},
           "designs": [{"name": "SFC", "design_tau_s": 0.0, "certified_delay_s": c,
                        "delay_margin_s": 0.0444, "simulated_bound_s": 0.044,
                        "abscissa_per_s": -1.2, "tau0_floors_pp_m": [0.2, 0.21, 0.22],
                        "tau0_control_range_n": 5.7e4}],
           "conservatism": []}
    t1, _ = report_tables(res)
    assert "DDSFC: shipped design file `x.json`" in t1.to_markdown()
