"""Sweeps build the wave force through the preset: its added mass (``[wave] added_mass =
"legs"``: the wet platform and the force on its modes) and an inline jacket description
give the rows a direct simulation of the same model gives."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from jacketctl.io.gains import parse_gain
from jacketctl.model.presets import get_preset
from jacketctl.simulation.kernel import simulate
from jacketctl.simulation.metrics import measure
from jacketctl.studies.sweep import SweepConfigError, config_from_dict, read_results, run_sweep

DATA = Path(__file__).resolve().parents[1] / "_data"
BASE = {"name": "t", "duration_s": 20.0, "window_s": [10.0, 20.0],
        "grid": {"controller": ["paper-sfc"], "tau_s": [0.02]},
        "wave": {"kind": "regular"}, "monte_carlo": {"samples": 0}}


def _wet_preset(tmp_path) -> str:
    p = tmp_path / "wet.toml"
    p.write_text('schema = "jacketctl.preset/1"\nname = "wet"\nbase = "paper"\n'
                 '[wave]\nadded_mass = "legs"\n')
    return str(p)


def _rows(cfg, out):
    run_sweep(config_from_dict(cfg), out, n_jobs=1, figures=False)
    return read_results(out).to_pylist()


def test_added_mass_preset_sweeps_the_wet_model(tmp_path):
    path = _wet_preset(tmp_path)
    pre = get_preset(path)
    assert pre.added_mass == "legs" and pre.platform.w[0] < 0.9 * pre.dry_platform.w[0]
    [row] = _rows({**BASE, "preset": path}, tmp_path / "o")
    assert row["error"] is None
    plat = pre.platform
    A, B, D = plat.matrices()
    K = parse_gain("paper-sfc", plat.n_states)
    r = simulate(A, B, D, K, 0.02, duration=20.0, force=pre.wave_force())
    m = measure(r, plat.output_matrix(), plat.stroke_vector(), (10.0, 20.0))
    assert row[f"{plat.floor_names[0]}_pp_m"] == pytest.approx(float(m.floors_pp[0]),
                                                               rel=1e-12)
    # the dry model's response differs: the added mass really is in the sweep
    dry = get_preset("paper")
    r0 = simulate(*dry.platform.matrices(), K, 0.02, duration=20.0, force=dry.wave_force())
    m0 = measure(r0, dry.platform.output_matrix(), dry.platform.stroke_vector(), (10.0, 20.0))
    assert abs(row[f"{plat.floor_names[0]}_pp_m"] / float(m0.floors_pp[0]) - 1.0) > 0.01


def test_added_mass_preset_refuses_platform_perturbations(tmp_path):
    cfg = {**BASE, "preset": _wet_preset(tmp_path),
           "monte_carlo": {"samples": 2, "seed": 1, "perturb": {"w1": 0.05}}}
    with pytest.raises(SweepConfigError, match="added_mass"):
        run_sweep(config_from_dict(cfg), tmp_path / "o", n_jobs=1, figures=False)


def test_inline_description_preset_sweeps_as_the_file_one(tmp_path):
    base = {**BASE, "grid": {"controller": ["passive"], "tau_s": [0.0]}}
    a = _rows({**base, "preset": str(DATA / "platform4.toml")}, tmp_path / "file")
    b = _rows({**base, "preset": str(DATA / "platform4_inline.toml")}, tmp_path / "inline")
    assert a[0]["error"] is None and b[0]["error"] is None
    keys = [k for k in a[0] if k.endswith(("_pp_m", "_rms_m", "_range_n", "_range_m"))]
    assert keys
    assert json.dumps([a[0][k] for k in keys]) == json.dumps([b[0][k] for k in keys])
    assert np.isfinite(a[0][keys[0]])
