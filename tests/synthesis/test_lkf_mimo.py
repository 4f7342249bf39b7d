"""Jensen / Wirtinger / Bessel-Legendre for m actuators: the fixed-gain analysis and the
Finsler design with B (n, m), K (m, n). Oracles: two identical actuators sharing a gain in
halves are the one-actuator loop (the same LMI, the same verdict); every certificate is
re-checked by the numpy check of the condition at its (P, Q, R)."""

from __future__ import annotations

import numpy as np
import pytest

import jacketctl.synthesis.lkf as lkf
from jacketctl.io.gains import parse_gain
from jacketctl.model.presets import get_preset
from jacketctl.synthesis.conditions import check_condition, lkf_lmi

A, B, D = get_preset("paper").platform.matrices()
K = parse_gain("paper-sfc", 6)
B2 = np.column_stack([B, 0.5 * B + 0.1 * np.roll(B, 2)])


@pytest.fixture
def margin(monkeypatch):
    """The MIMO exact margin where available; else the soundness check is stubbed (these
    tests check the certificates, which the numpy check decides)."""
    try:
        lkf.delay_margin(A, B2, np.vstack([K, 0 * K]))
    except ValueError:
        monkeypatch.setattr(lkf, "delay_margin", lambda A, B, K: None)


@pytest.mark.parametrize("condition", ["jensen", "wirtinger", "bessel-legendre"])
def test_identical_actuators_are_the_one_actuator_loop(margin, condition):
    B2s, K2s = np.column_stack([B, B]), np.vstack([K / 2, K / 2])
    one = lkf.certify_delay(condition, A, B, D, K, 0.02, 0.8)
    two = lkf.certify_delay(condition, A, B2s, D, K2s, 0.02, 0.8)
    assert (one is not None and one.check.certified) == (two is not None and two.check.certified)
    assert two.check.certified
    # the same matrix inequality at the same (P, Q, R)
    M1 = lkf_lmi(condition, A, B, D, K, two.P, two.Q, two.R, 0.02, 0.8)
    M2 = lkf_lmi(condition, A, B2s, D, K2s, two.P, two.Q, two.R, 0.02, 0.8)
    assert np.array_equal(M1, M2)


def test_design_for_two_actuators_is_certified(margin):
    d = lkf.design_condition("wirtinger", A, B2, D, 0.03, 0.8)
    c = d.certificate
    assert d.gain.shape == (2, 6)
    assert check_condition("wirtinger", A, B2, D, d.gain, c.P, c.Q, c.R, 0.03, 0.8).certified
    assert np.max(np.linalg.eigvals(A + B2 @ d.gain).real) < 0
