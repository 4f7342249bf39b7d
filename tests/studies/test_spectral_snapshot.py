"""The spectral analysis's numbers across its refactoring (the model-layer linearised Morison
force, the one delayed-loop state response of analysis.frequency, the controllers-layer core).

tests/_data/spectral_snapshot_4d6332f.json was recorded by the code as it was (commit
4d6332f). The refactoring then found a bug there: the velocity selector S_v of
A_eq = A - D C S_v set a whole block (every mode's row picked the sum of all modal
velocities), so the Borgman damping acted on z1' + z2' in every mode. Fixed
(model.linear_morison.velocity_selector; tests/controllers/test_rao.py's time-domain run with
drag and a current fails without the fix); the std values rose 1.3-4.7 % (paper-sfc,
tau = 0.0355 s, the validation's five sea states). So: with the old selector put back the
refactored code reproduces the old numbers to 1e-12 (nothing else changed), and
tests/_data/spectral_snapshot.json holds the fixed code's numbers for regression."""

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

DATA = Path(__file__).parent.parent / "_data"
SNAP = json.loads((DATA / "spectral_snapshot.json").read_text())
SNAP_OLD = json.loads((DATA / "spectral_snapshot_4d6332f.json").read_text())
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


def _old_selector(n_modes):
    # the selector as it was at 4d6332f (the block assignment)
    S = np.zeros((n_modes, 2 * n_modes + 2))
    S[np.arange(n_modes), 1 : 2 * n_modes : 2] = 1.0
    return S


@pytest.mark.parametrize("case", SNAP_OLD, ids=[c["label"] for c in SNAP_OLD])
def test_refactoring_reproduces_the_old_numbers_with_the_old_selector(case, monkeypatch):
    from jacketctl.model import linear_morison

    monkeypatch.setattr(linear_morison, "velocity_selector", _old_selector)
    _check(case)


@pytest.mark.parametrize("case", SNAP, ids=[c["label"] for c in SNAP])
def test_spectral_numbers_unchanged(case):
    _check(case)


def _check(case):
    base, sea, tau = CASES[case["label"]]
    # recorded with the jacket description's floors (the default then)
    r = spectral_analysis(PLAT, K, tau, sea, base(), floors="jacket")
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
