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
