"""The spectral analysis's numbers before and after its refactoring (the model-layer
linearised Morison force, the one delayed-loop state response of analysis.frequency, the
controllers-layer core): recorded in tests/_data/spectral_snapshot.json by the code as it was
(commit 4d6332f), reproduced to 1e-12 relative."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from jacketctl.io.gains import parse_gain
from jacketctl.model.forces import MorisonWave
from jacketctl.model.presets import get_preset, resolve_platform
from jacketctl.model.seas import SeaState
from jacketctl.studies.spectral import spectral_analysis

SNAP = json.loads((Path(__file__).parent.parent / "_data" / "spectral_snapshot.json")
                  .read_text())
PLAT = resolve_platform("paper")
K = parse_gain("paper-sfc", 6)
CASES = {
    "paper-hs4-tp9": (lambda: get_preset("paper").wave_force(PLAT),
                      SeaState("jonswap", 4.0, 9.0), 0.03),
    "paper-current1-pm": (lambda: MorisonWave.for_platform(PLAT, current=1.0),
                          SeaState("pm", 3.0, 6.0), 0.0),
    "calibrated-hs6-tp5": (lambda: get_preset("paper-calibrated").wave_force(PLAT),
                           SeaState("jonswap", 6.0, 5.0, gamma=2.0), 0.02),
}


def _close(a, b):
    np.testing.assert_allclose(np.asarray(a, dtype=float), np.asarray(b, dtype=float),
                               rtol=1e-12, atol=0.0)


@pytest.mark.parametrize("case", SNAP, ids=[c["label"] for c in SNAP])
def test_spectral_numbers_unchanged(case):
    base, sea, tau = CASES[case["label"]]
    r = spectral_analysis(PLAT, K, tau, sea, base())
    d = r.to_dict()
    assert d["iterations"] == case["iterations"] and d["converged"] is case["converged"]
    for key in ("mean", "std", "significant", "expected_max", "zero_crossing_hz"):
        for name, v in case[key].items():
            if key == "mean" and name == "accel":
                assert d[key][name] == v  # exactly zero
                continue
            _close(d[key][name], v)
    _close(d["power_mean_w"], case["power_mean_w"])
    _close(r.damping, case["damping"])
    assert r.omega.size == case["n_omega"]
    _close(r.omega.sum(), case["omega_sum"])
    _close(r.spectra["floors"][:, 0].sum(), case["floor0_spectrum_sum"])
