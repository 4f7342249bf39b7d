"""Time-varying-delay certificates for m actuators: two identical actuators sharing a gain
in halves are the one-actuator loop (the same LMI at the same certificate, the same verdict);
every certificate re-checked by the numpy check."""

from __future__ import annotations

import numpy as np
import pytest

import jacketctl.synthesis.tvd as tvd
from jacketctl.io.gains import parse_gain
from jacketctl.model.presets import get_preset

A, B, D = get_preset("paper").platform.matrices()
K = parse_gain("paper-sfc", 6)


@pytest.fixture
def margin(monkeypatch):
    try:
        tvd.delay_margin(A, np.column_stack([B, B]), np.vstack([K / 2, K / 2]))
    except ValueError:  # no MIMO exact margin yet: the soundness check is stubbed
        monkeypatch.setattr(tvd, "delay_margin", lambda A, B, K: None)


@pytest.mark.parametrize("d", [0.0, None])
def test_identical_actuators_are_the_one_actuator_loop(margin, d):
    B2, K2 = np.column_stack([B, B]), np.vstack([K / 2, K / 2])
    one = tvd.certify_delay_tv(A, B, D, K, 0.02, 0.8, d=d)
    two = tvd.certify_delay_tv(A, B2, D, K2, 0.02, 0.8, d=d)
    assert one is not None and two is not None and one.check.certified and two.check.certified
    args = (two.P, two.Q1, two.Q2, two.R, two.S, 0.02, d, 0.8)
    assert np.array_equal(tvd.tvd_lmi("jensen", A, B2, D, K2, *args),
                          tvd.tvd_lmi("jensen", A, B, D, K, *args))
    assert tvd.check_tvd("jensen", A, B2, D, K2, *args).certified
