"""Two actuators end to end through the Python API (issue 14): the 4-mode, 2-TMD test
preset; an SFC design (LMI (8)) and a DDSFC design (CCL) for both actuators, each certified
by the numpy check; the exact common-delay margin against the collocation spectral abscissa
(its sign changes there) and against simulation (a run just above the margin grows at the
rate of the rightmost characteristic root, found independently by collocation); metrics
per actuator."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from jacketctl.analysis.margin import (
    characteristic_roots,
    delay_analysis,
    loop_at_a_time_margins,
    spectral_abscissa,
)
from jacketctl.model.presets import get_preset
from jacketctl.simulation.kernel import simulate
from jacketctl.simulation.metrics import measure
from jacketctl.synthesis.certificates import check_ddsfc, check_sfc
from jacketctl.synthesis.ddsfc import design_ddsfc
from jacketctl.synthesis.sfc import design_sfc

PRESET = Path(__file__).resolve().parent / "_data" / "platform4_2tmd.toml"


@pytest.fixture(scope="module")
def plant():
    P = get_preset(str(PRESET)).platform
    A, B, D = P.matrices()
    assert P.n_actuators == 2 and B.shape == (12, 2)
    d = design_sfc(P, mu=0.8)
    return P, A, B, D, d


def test_sfc_for_two_actuators_and_its_exact_margin(plant):
    P, A, B, D, d = plant
    assert d.gain.shape == (2, 12)
    assert check_sfc(A, B, D, d.Pb, d.Kb, 0.8).certified
    da = delay_analysis(A, B, d.gain)
    tm = da.delay_margin
    assert tm is not None and tm > 0 and d.delay_margin_s == tm
    # the independent check: the collocation spectral abscissa changes sign at the margin
    assert spectral_abscissa(A, B, d.gain, 0.99 * tm) < 0 < spectral_abscissa(A, B, d.gain,
                                                                              1.01 * tm)
    lat = loop_at_a_time_margins(A, B, d.gain)
    assert lat.simultaneous_margin == pytest.approx(tm, rel=1e-12)
    assert lat.difference == pytest.approx(min(lat.channel_margins) - tm, rel=1e-12)


def test_simulation_grows_at_the_rightmost_root_just_above_the_margin(plant):
    P, A, B, D, d = plant
    tau = 1.05 * delay_analysis(A, B, d.gain).delay_margin
    root = characteristic_roots(A, B, d.gain, tau, 2)[0]
    assert root.real > 0
    x0 = np.zeros(12)
    x0[0] = 0.01
    r = simulate(A, B, D, d.gain, tau, duration=60.0, x0=x0)
    assert r.u.shape == (r.t.size, 2) and not r.diverged
    y = (P.output_matrix() @ r.x.T)[0]
    period = 2 * np.pi / root.imag
    edges = np.arange(20.0, 60.0, period)
    t_mid, peaks = [], []
    for a, b in zip(edges[:-1], edges[1:], strict=True):
        sel = (r.t >= a) & (r.t < b)
        t_mid.append(0.5 * (a + b))
        peaks.append(np.max(np.abs(y[sel])))
    rate = np.polyfit(t_mid, np.log(peaks), 1)[0]
    assert rate == pytest.approx(root.real, rel=0.1)
    m = measure(r, P.output_matrix(), P.stroke_matrix())
    assert m.control_range_by_actuator.shape == (2,)
    assert m.stroke_range_by_actuator.shape == (2,)
    assert m.control_range == pytest.approx(m.control_range_by_actuator.max(), rel=1e-12)


def test_ddsfc_for_two_actuators(plant):
    P, A, B, D, _ = plant
    dd = design_ddsfc(P, tau=0.01, mu=0.8)
    assert dd.gain.shape == (2, 12)
    assert check_ddsfc(A, B, D, dd.gain, dd.P, dd.Q, dd.R, 0.01, 0.8).certified
    # soundness: (22) is sufficient, so the exact margin exceeds the design delay
    assert dd.delay_margin_s is not None and dd.delay_margin_s > 0.01
    assert delay_analysis(A, B, dd.gain).delay_margin == pytest.approx(dd.delay_margin_s)
