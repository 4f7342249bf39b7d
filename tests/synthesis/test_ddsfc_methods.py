"""DDSFC design methods (``method=``): every returned gain certified by the numpy check of (22)
and by its exact delay margin; the default (the paper's CCL) unchanged."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import jacketctl
from jacketctl.analysis.margin import delay_margin
from jacketctl.io.designfile import load_design
from jacketctl.model.presets import get_preset
from jacketctl.synthesis import ddsfc
from jacketctl.synthesis.certificates import check_ddsfc
from jacketctl.synthesis.ddsfc import METHODS, design_ddsfc

pytestmark = pytest.mark.filterwarnings("ignore:Solution may be inaccurate")

TAU = 0.08


@pytest.fixture(scope="module")
def plant():
    pre = get_preset("paper-calibrated")
    return pre.mu, pre.platform.matrices()


def _independently_certified(A, B, D, d, tau, mu) -> None:
    # The verdict is recomputed here, never taken from the design object or a solver status.
    chk = check_ddsfc(A, B, D, d.gain, d.P, d.Q, d.R, tau, mu)
    assert chk.certified, chk.reasons
    dm = delay_margin(A, B, d.gain)
    assert dm is None or dm >= tau


@pytest.mark.parametrize("method", [m for m in METHODS if m != "ccl"])
def test_new_method_certifies_at_80ms(plant, method):
    mu, (A, B, D) = plant
    d = design_ddsfc(A, B, D, TAU, mu, method=method)
    assert d.method == method and d.certified
    _independently_certified(A, B, D, d, TAU, mu)


def test_eps_start_is_deterministic(plant):
    mu, (A, B, D) = plant
    a = design_ddsfc(A, B, D, 0.05, mu, method="eps-start")
    b = design_ddsfc(A, B, D, 0.05, mu, method="eps-start")
    assert np.array_equal(a.gain, b.gain)
    assert a.proved_by.endswith("eps warm start") and a.iterations == 0
    _independently_certified(A, B, D, a, 0.05, mu)


def test_default_method_unchanged_against_shipped_file(plant):
    mu, (A, B, D) = plant
    doc = load_design(Path(jacketctl.__file__).parent / "data"
                      / "ddsfc_paper_calibrated_tau0.08.json")
    d = design_ddsfc(A, B, D, TAU, mu)
    assert d.method == "ccl"
    np.testing.assert_allclose(d.gain, doc["gain"], rtol=1e-9)


def test_uncertifiable_proposal_is_rejected(plant, monkeypatch):
    # Planted bug: a proposal step that hands back a gain that cannot be certified. The method
    # must not return it just because a solver produced it: the numpy check decides.
    mu, (A, B, D) = plant

    class Bad:
        def __init__(self, *a, **k):
            pass

        def __call__(self, eps):
            return np.zeros(A.shape[0])  # K = 0: the open loop, not certifiable with mu = 0.8

    monkeypatch.setattr(ddsfc, "_EpsWarmStart", Bad)
    d = design_ddsfc(A, B, D, 0.05, mu, method="eps-start")
    assert not d.proved_by.endswith("eps warm start")
    assert np.any(d.gain != 0)
    _independently_certified(A, B, D, d, 0.05, mu)


@pytest.mark.parametrize("bad", ["CCL", "fast", "", None, 3])
def test_unknown_method_is_a_clear_error(plant, bad):
    mu, (A, B, D) = plant
    with pytest.raises(ValueError, match="method must be one of"):
        design_ddsfc(A, B, D, TAU, mu, method=bad)
