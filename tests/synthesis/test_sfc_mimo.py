"""SFC (LMI (8)) for m actuators: certified by the numpy check; two identical actuators'
certificate is a one-actuator certificate of the summed gain (B [Kb1; Kb2] = B (Kb1 + Kb2));
the necessary bound on mu grows with more actuators (the null space of B^T shrinks)."""

from __future__ import annotations

import numpy as np
import pytest

from jacketctl.model.presets import get_preset
from jacketctl.synthesis.certificates import check_sfc
from jacketctl.synthesis.errors import InfeasibleError
from jacketctl.synthesis.sfc import design_sfc, mu_bound

A, B, D = get_preset("paper").platform.matrices()
B2 = np.column_stack([B, 0.5 * B + 0.1 * np.roll(B, 2)])  # a second, different actuator


@pytest.mark.parametrize("objective", ["feasp", "min-gain"])
def test_two_actuators_certified_independently(objective):
    d = design_sfc(A, B2, D, 0.8, objective=objective)
    assert d.gain.shape == (2, 6) and d.Kb.shape == (2, 6)
    assert d.certified and check_sfc(A, B2, D, d.Pb, d.Kb, 0.8).certified
    np.testing.assert_allclose(d.gain @ d.Pb, d.Kb, rtol=1e-9, atol=1e-9 * np.abs(d.Kb).max())
    assert np.max(np.linalg.eigvals(A + B2 @ d.gain).real) < 0


def test_identical_actuators_sum_to_a_one_actuator_certificate():
    d = design_sfc(A, np.column_stack([B, B]), D, 0.8)
    assert d.certified
    assert check_sfc(A, B, D, d.Pb, d.Kb.sum(axis=0), 0.8).certified


def test_mu_bound_grows_with_actuators():
    assert mu_bound(A, B2, D) >= mu_bound(A, B, D)
    # beyond the one-actuator bound the single actuator is infeasible: two can still be
    mu = 3.5
    assert mu_bound(A, B, D) < mu < mu_bound(A, B2, D)
    with pytest.raises(InfeasibleError, match="infeasible"):
        design_sfc(A, B, D, mu)
    assert design_sfc(A, B2, D, mu).certified


def test_other_routines_refuse_several_actuators_in_one_line():
    from jacketctl.synthesis.margin_opt import design_margin_optimal

    with pytest.raises(ValueError, match="handles one actuator only") as e:
        design_margin_optimal(A, B2, D, np.zeros((2, 6)), None)
    assert "\n" not in str(e.value)
