"""DDSFC (Propositions 2-3, CCL) for m actuators: every method's gain (m, n) certified by
the numpy check of (22) at its (P, Q, R); two identical actuators sharing a gain in halves
give the one-actuator loop, so their certificate certifies the summed gain on one actuator.
The exact delay margin of the design (the soundness check) needs the MIMO margin: without
it the design is refused, never returned unchecked."""

from __future__ import annotations

import numpy as np
import pytest

import jacketctl.synthesis.ddsfc as ddsfc
from jacketctl.model.presets import get_preset
from jacketctl.synthesis.certificates import check_ddsfc

A, B, D = get_preset("paper").platform.matrices()
B2 = np.column_stack([B, 0.5 * B + 0.1 * np.roll(B, 2)])


def _mimo_margin_available() -> bool:
    try:
        ddsfc.delay_margin(A, B2, np.zeros((2, 6)) + 1e-3)
    except ValueError:
        return False
    except Exception:  # noqa: BLE001 - e.g. not stabilising: the function exists
        return True
    return True


@pytest.fixture
def no_margin(monkeypatch):
    """The design without its margin check (the certificate is what these tests check)."""
    if not _mimo_margin_available():
        monkeypatch.setattr(ddsfc, "delay_margin", lambda A, B, K: None)


@pytest.mark.parametrize("kw", [{"method": "ccl"}, {"method": "eps-start"}])
def test_two_actuators_certified_by_the_numpy_check(no_margin, kw):
    d = ddsfc.design_ddsfc(A, B2, D, 0.08, 0.8, **kw)
    assert d.gain.shape == (2, 6) and d.certified
    assert check_ddsfc(A, B2, D, d.gain, d.P, d.Q, d.R, 0.08, 0.8).certified


def test_identical_actuators_certify_the_summed_gain(no_margin):
    d = ddsfc.design_ddsfc(A, np.column_stack([B, B]), D, 0.05, 0.8)
    assert check_ddsfc(A, B, D, d.gain.sum(axis=0), d.P, d.Q, d.R, 0.05, 0.8).certified


def test_refused_without_an_exact_margin(monkeypatch):
    def no_mimo(A, B, K):
        raise ValueError("B must have shape (6,)")

    monkeypatch.setattr(ddsfc, "delay_margin", no_mimo)
    with pytest.raises(ddsfc.DesignError, match="exact delay margin could not be computed"):
        ddsfc.design_ddsfc(A, B2, D, 0.03, 0.8)
