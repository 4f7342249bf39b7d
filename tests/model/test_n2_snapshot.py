"""Regression snapshot of the 2-mode paper model, stored before N-mode platforms (issue 12).

The N-mode generalisation must reproduce today's N = 2 results: the state-space matrices
A, B, D (and the floor and stroke maps) identically, and simulations and their metrics within
1e-12 relative. The snapshot was written once, by this file, from the code before that work:

    python tests/model/test_n2_snapshot.py --write

(never rewrite it to make a failing test pass: a difference is a regression to explain).
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from jacketctl.controllers import simulate_controller
from jacketctl.controllers.linear import bryson_weights, design_lqr
from jacketctl.io.gains import parse_gain
from jacketctl.model.presets import get_preset
from jacketctl.simulation.kernel import simulate
from jacketctl.simulation.metrics import measure

SNAPSHOT = Path(__file__).resolve().parents[1] / "_data" / "n2_snapshot.npz"
STRIDE = 20  # stored every 20th mesh point: the file stays small, every stage still checked
X0 = np.array([0.01, 0.0, -0.004, 0.0, 0.0, 0.0])


def snapshot() -> dict[str, np.ndarray]:
    """The arrays of the snapshot (name -> array)."""
    out: dict[str, np.ndarray] = {}
    for name in ("paper", "paper-calibrated"):
        plat = get_preset(name).platform
        tag = name.replace("-", "_")
        A, B, D = plat.matrices()
        out[f"{tag}_A"], out[f"{tag}_B"], out[f"{tag}_D"] = A, B, D
        out[f"{tag}_C"], out[f"{tag}_s"] = plat.output_matrix(), plat.stroke_vector()
    pre = get_preset("paper-calibrated")
    plat = pre.platform
    A, B, D = plat.matrices()
    C, s = plat.output_matrix(), plat.stroke_vector()
    K = parse_gain("paper-sfc", plat.n_states)
    runs = {
        "harmonic": simulate(A, B, D, K, 0.02, duration=20.0, x0=X0, force="harmonic:0.5:1.8:1"),
        "wave": simulate(A, B, D, K, 0.03, duration=20.0, force=pre.wave_force()),
        "offmesh": simulate(A, B, D, K, 0.0123, duration=10.0, x0=X0),
    }
    for key, r in runs.items():
        out[f"run_{key}_t"] = r.t[::STRIDE]
        out[f"run_{key}_x"] = r.x[::STRIDE]
        out[f"run_{key}_u"] = r.u[::STRIDE]
        m = measure(r, C, s)
        out[f"run_{key}_pp"] = m.floors_pp
        out[f"run_{key}_ctl"] = np.array([m.control_range, m.stroke_range, m.control_rms])
    lqr = design_lqr(A, B, *bryson_weights(plat))
    run = simulate_controller(A, B, D, lqr, 0.02, duration=10.0, x0=X0)
    out["run_lqr_x"] = run.result.x[::STRIDE]
    return out


def test_n2_results_match_the_snapshot():
    ref = np.load(SNAPSHOT)
    got = snapshot()
    assert set(got) == set(ref.files)
    for key in sorted(ref.files):
        a, b = got[key], ref[key]
        assert a.shape == b.shape, key
        if key.endswith(("_A", "_B", "_D", "_C", "_s")):
            assert np.array_equal(a, b), key  # the model matrices: identical
        else:
            scale = max(float(np.max(np.abs(b))), 1e-300)
            assert float(np.max(np.abs(a - b))) <= 1e-12 * scale, key


if __name__ == "__main__":
    if sys.argv[1:] != ["--write"]:
        sys.exit("usage: python tests/model/test_n2_snapshot.py --write")
    SNAPSHOT.parent.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(SNAPSHOT, **snapshot())
    print(f"wrote {SNAPSHOT}")
