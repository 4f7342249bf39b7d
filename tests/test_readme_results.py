"""README's result numbers are rendered from the shipped results.json and cannot drift:
README's block must equal what scripts/render_readme.py makes of docs/results/results.json,
and that file must be a real, full ``jacketctl reproduce`` run with the shipped design."""

from __future__ import annotations

import copy
import importlib.util
import json
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def _renderer():
    spec = importlib.util.spec_from_file_location("render_readme",
                                                  ROOT / "scripts" / "render_readme.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _shipped() -> dict:
    return json.loads((ROOT / "docs" / "results" / "results.json").read_text(encoding="utf-8"))


def test_readme_block_matches_the_shipped_results():
    r = _renderer()
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    assert r.replace_block(readme, r.render(_shipped())) == readme, (
        "README.md's results block is stale: run python scripts/render_readme.py")


def test_a_changed_number_is_caught():
    r = _renderer()
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    res = copy.deepcopy(_shipped())
    b = next(b for b in res["delay_bounds"] if b["controller"] == "DDSFC (ours)")
    b["delay_margin_s"] += 1e-4
    assert r.replace_block(readme, r.render(res)) != readme


def test_shipped_results_are_a_full_run_with_the_shipped_design():
    from jacketctl.io.designfile import load_design
    from jacketctl.studies.reproduce import SHIPPED_DDSFC, shipped_ddsfc_path

    res = _shipped()
    assert res["schema"] == 1 and res["preset"] == "paper-calibrated"
    assert res["ddsfc_design"]["used"] == "shipped"
    assert res["ddsfc_design"]["file"] == SHIPPED_DDSFC
    assert np.allclose(res["designs"]["DDSFC (ours)"]["gain"],
                       load_design(shipped_ddsfc_path())["gain"], rtol=0, atol=0)
    assert all(b["simulation"]["grid_step_s"] == 0.001 for b in res["delay_bounds"])
    assert set(res["environment"]["versions"]) >= {"numpy", "scipy", "cvxpy", "scs",
                                                   "clarabel", "numba", "jacketctl"}


def test_shipped_results_agree_with_the_code():
    """Recompute what is cheap: every design's exact margin, and the DDSFC prediction row
    (one 300 s simulation at tau = 0.08 s)."""
    from jacketctl.analysis.margin import delay_margin
    from jacketctl.model.presets import get_preset
    from jacketctl.simulation.kernel import simulate_batch
    from jacketctl.simulation.metrics import measure

    res = _shipped()
    pre = get_preset(res["preset"])
    P = pre.platform
    A, B, D = P.matrices()
    for name, d in res["designs"].items():
        assert abs(delay_margin(A, B, np.asarray(d["gain"])) - d["delay_margin_s"]) < 1e-9, name
    row = next(r for r in res["table1"] if r["controller"] == "DDSFC (ours)")
    K = np.asarray(res["designs"]["DDSFC (ours)"]["gain"])
    (r,) = simulate_batch(A, B, D, [(K, row["tau_s"])], duration=pre.duration_s,
                          force=pre.wave_force())
    m = measure(r, P.output_matrix(), P.stroke_vector(), pre.window_s)
    assert np.allclose(m.floors_pp, row["floors_pp_m"], rtol=1e-6, atol=0)
    assert abs(m.control_range / row["control_range_n"] - 1) < 1e-6


# ------------------------------------------------------------------ delays and margin blocks
def _json(name: str) -> dict:
    return json.loads((ROOT / "docs" / "results" / name).read_text(encoding="utf-8"))


def _margin_script():
    spec = importlib.util.spec_from_file_location("make_margin_numbers",
                                                  ROOT / "scripts" / "make_margin_numbers.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_every_readme_block_matches_its_shipped_json():
    r = _renderer()
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    for name in r.BLOCKS:
        begin, end = r.markers(name)
        assert readme.count(begin) == 1 and readme.count(end) == 1, name
    assert r.render_all(readme) == readme, (
        "README.md's rendered blocks are stale: run python scripts/render_readme.py")


def test_a_changed_delays_or_margin_number_is_caught(tmp_path):
    r = _renderer()
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    res = _json("delays.json")
    row = next(d for d in res["designs"] if d["name"] == "DDSFC (Jensen, paper)")
    row["certified_delay_s"]["wirtinger"] += 2e-4
    assert r.replace_block(readme, r.render_delays(res), "delays") != readme
    res = _json("delays.json")
    next(c for c in res["conservatism"] if c["name"] == "SFC (ours)")[
        "fraction_of_margin"]["jensen"] = 0.80
    assert r.replace_block(readme, r.render_delays(res), "delays") != readme
    m = _json("margin.json")
    m["margin"]["growth_rate_per_s"] *= 1.1
    assert r.replace_block(readme, r.render_margin(m), "margin") != readme
    m = _json("margin.json")
    m["time_varying"]["no_rate_bound"]["max_certified_s"] -= 3e-4
    assert r.replace_block(readme, r.render_tvdelay(m), "tvdelay") != readme


def test_shipped_delays_json_is_a_full_run_with_the_shipped_design():
    from jacketctl.io.designfile import load_design
    from jacketctl.studies.shipped import SHIPPED_DDSFC, shipped_ddsfc_path

    res = _json("delays.json")
    assert res["schema"] == 1 and res["preset"] == "paper-calibrated" and res["version"]
    assert res["simulation"]["grid_step_s"] == 0.001  # not --quick
    assert [d["name"] for d in res["designs"]] == [
        "SFC (ours)", "SFC (published)", "DDSFC (Jensen, paper)", "Wirtinger",
        "Bessel-Legendre", "margin-optimal"]
    dd = res["ddsfc_design"]
    assert dd["used"] == "shipped" and dd["file"] == SHIPPED_DDSFC
    row = next(d for d in res["designs"] if d["name"] == "DDSFC (Jensen, paper)")
    assert row["gain"] == load_design(shipped_ddsfc_path())["gain"].tolist()
    assert set(res["environment"]["versions"]) >= {"numpy", "scipy", "cvxpy", "scs",
                                                   "clarabel", "numba", "jacketctl"}


def test_shipped_delays_json_agrees_with_the_code():
    """Recompute what is cheap: every gain's exact margin and decay rate, the published
    gain, the Jensen certified delay of paper-sfc (bisection, to its tolerance) and the
    tau = 0 floors of the shipped DDSFC (one 300 s simulation)."""
    from jacketctl.analysis.margin import delay_margin
    from jacketctl.io.gains import NAMED_GAINS
    from jacketctl.model.presets import get_preset
    from jacketctl.simulation.kernel import simulate_batch
    from jacketctl.simulation.metrics import measure
    from jacketctl.synthesis.lkf import max_certified_delay_fixed_gain

    res = _json("delays.json")
    pre = get_preset(res["preset"])
    P = pre.platform
    A, B, D = P.matrices()
    rows = {d["name"]: d for d in res["designs"]}
    assert rows["SFC (published)"]["gain"] == list(NAMED_GAINS["paper-sfc"])
    for name, d in rows.items():
        K = np.asarray(d["gain"])
        assert abs(delay_margin(A, B, K) - d["delay_margin_s"]) < 1e-9, name
        alpha = float(np.max(np.linalg.eigvals(A + np.outer(B, K)).real))
        assert abs(alpha - d["abscissa_per_s"]) < 1e-9 * max(1.0, abs(alpha)), name
    tol = res["analysis"]["tol_s"]
    j = max_certified_delay_fixed_gain("jensen", A, B, D, np.asarray(NAMED_GAINS["paper-sfc"]),
                                       res["mu"], tol=tol)
    assert abs(j.max_certified_tau - rows["SFC (published)"]["certified_delay_s"]["jensen"]) \
        <= tol
    dd = rows["DDSFC (Jensen, paper)"]
    (r,) = simulate_batch(A, B, D, [(np.asarray(dd["gain"]), 0.0)], duration=pre.duration_s,
                          force=pre.wave_force())
    m = measure(r, P.output_matrix(), P.stroke_vector(), pre.window_s)
    assert np.allclose(m.floors_pp, dd["tau0_floors_pp_m"], rtol=1e-6, atol=0)


def test_shipped_margin_json_agrees_with_the_code():
    """margin.json is what scripts/make_margin_numbers.py computes now (a few seconds)."""
    shipped = _json("margin.json")
    new = json.loads(json.dumps(_margin_script().compute()))
    for k in ("schema", "version", "preset", "gain_name", "gain", "mu", "tol_s"):
        assert new[k] == shipped[k], k
    for k, v in shipped["margin"].items():
        assert abs(new["margin"][k] - v) <= 1e-9 * max(1.0, abs(v)), k
    # certified delays: bisections, equal to their tolerance (an LMI answer at a delay within
    # tol of the boundary may flip with the solver version)
    tol = shipped["tol_s"]
    pairs = [(new["constant_delay"], shipped["constant_delay"])] + [
        (new["time_varying"][k], shipped["time_varying"][k]) for k in ("d0", "no_rate_bound")]
    for a, b in pairs:
        assert abs(a["max_certified_s"] - b["max_certified_s"]) <= tol, (a, b)
    tv = shipped["time_varying"]
    assert tv["d0"]["d"] == 0.0 and tv["no_rate_bound"]["d"] is None
    # the same Jensen bisection as delays.json's paper-sfc row
    pub = next(d for d in _json("delays.json")["designs"] if d["name"] == "SFC (published)")
    assert abs(shipped["constant_delay"]["max_certified_s"]
               - pub["certified_delay_s"]["jensen"]) <= tol


def test_docs_pages_blocks_match_their_shipped_json():
    r = _renderer()
    for page in r.DOC_BLOCKS:
        text = page.read_text(encoding="utf-8")
        assert r.render_docs(page, text) == text, (
            f"{page.name}'s rendered blocks are stale: run python scripts/render_readme.py")


def test_a_changed_spectral_validation_number_is_caught():
    r = _renderer()
    text = r.SPECTRAL_DOC.read_text(encoding="utf-8")
    v = json.loads(r.SPECTRAL_VAL.read_text(encoding="utf-8"))
    v["cases"][0]["ratio_mc_over_spectral"]["floor1"] *= 1.01
    block = r.render_spectral_validation(v)
    assert r.replace_block(text, block, "spectral-validation") != text
