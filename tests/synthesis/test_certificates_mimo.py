"""The numpy certificate checks for m actuators: B (n, m), gains of m rows. Oracles: two
identical actuators sharing a gain in halves are the one-actuator loop (the same matrix
inequality, exactly: halving is exact in binary), an actuator with a zero column adds
nothing, and the closed-loop abscissa is that of A + B K computed directly."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from jacketctl.io.designfile import load_design
from jacketctl.model.presets import get_preset
from jacketctl.synthesis.certificates import check_ddsfc, check_sfc, lmi8, lmi22

DATA = Path(__file__).resolve().parents[1] / "_data"
SHIPPED = Path(__file__).resolve().parents[2] / "src" / "jacketctl" / "data" / \
    "ddsfc_paper_calibrated_tau0.08.json"


@pytest.fixture(scope="module")
def sfc():
    ref = json.loads((DATA / "m1_snapshot_solved.json").read_text())
    A, B, D = get_preset("paper").platform.matrices()
    return A, B, D, np.asarray(ref["sfc_Pb"]), np.asarray(ref["sfc_Kb"])


def test_two_halves_are_one_actuator_sfc(sfc):
    A, B, D, Pb, Kb = sfc
    B2, Kb2 = np.column_stack([B, B]), np.vstack([Kb / 2, Kb / 2])
    assert np.array_equal(lmi8(A, B2, D, Pb, Kb2, 0.8), lmi8(A, B, D, Pb, Kb, 0.8))
    one, two = check_sfc(A, B, D, Pb, Kb, 0.8), check_sfc(A, B2, D, Pb, Kb2, 0.8)
    assert one.certified and two.certified
    assert two.lmi_max_eig == one.lmi_max_eig
    assert two.closed_loop_abscissa == pytest.approx(one.closed_loop_abscissa, rel=1e-12)


def test_zero_column_adds_nothing_and_a_harmful_second_actuator_fails(sfc):
    A, B, D, Pb, Kb = sfc
    B2 = np.column_stack([B, np.zeros_like(B)])
    rng = np.random.default_rng(1)
    Kb2 = np.vstack([Kb, rng.normal(size=Kb.size)])  # the idle channel's gain: irrelevant
    assert np.array_equal(lmi8(A, B2, D, Pb, Kb2, 0.8), lmi8(A, B, D, Pb, Kb, 0.8))
    # an active second actuator pushing with the opposite gain undoes the first: no
    # certificate, and A + B K = A is not Hurwitz-certified through (8)
    bad = check_sfc(A, np.column_stack([B, B]), D, Pb, np.vstack([Kb, -Kb]), 0.8)
    assert not bad.certified


def test_ddsfc_check_two_halves_and_direct_abscissa():
    d = load_design(SHIPPED)
    c = d["certificate"]
    A, B, D = get_preset("paper-calibrated").platform.matrices()
    K, P, Q, R = d["gain"], c["P"], c["Q"], c["R"]
    B2, K2 = np.column_stack([B, B]), np.vstack([K / 2, K / 2])
    M1 = lmi22(A, B, D, K, P, Q, R, d["tau_s"], d["mu"])
    assert np.array_equal(lmi22(A, B2, D, K2, P, Q, R, d["tau_s"], d["mu"]), M1)
    two = check_ddsfc(A, B2, D, K2, P, Q, R, d["tau_s"], d["mu"])
    assert two.certified
    direct = np.max(np.linalg.eigvals(A + B2 @ K2).real)
    assert two.closed_loop_abscissa == pytest.approx(direct, rel=1e-12)
    # a second row of the wrong length is refused, not broadcast
    with pytest.raises(ValueError):
        lmi22(A, B2, D, np.vstack([K, K])[:, :-1], P, Q, R, d["tau_s"], d["mu"])
