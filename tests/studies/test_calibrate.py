"""Calibration: the stored preset is what the fit produces, and reproduces its residuals."""

import numpy as np
import pytest

from jacketctl.model.presets import get_preset
from jacketctl.studies import calibrate as cal


@pytest.fixture(scope="module")
def preset():
    return get_preset("paper-calibrated")


def test_preset_is_marked_and_complete(preset):
    c = preset.calibration
    assert c is not None and "wave.cd" in c["calibrated"]
    assert preset.platform.floor_names == ("floor1", "floor2", "floor3")
    assert preset.window_s == cal.MEASURING["window_s"]
    assert preset.duration_s == cal.MEASURING["duration_s"]
    # constraints: mode 1 grows with height, no floor moves more than the TMD location
    m1 = np.array([f[0] for f in preset.platform.floors])
    assert np.all(np.abs(np.diff(m1)) >= 0) and np.all(np.abs(m1) <= abs(preset.platform.phi[0]))
    for u in cal.UNKNOWNS:
        assert u.lo <= c["values"][u.name] <= u.hi
    assert c["flagged"] == (c["max_abs_residual"] > cal.TOLERANCE)


def test_stored_residuals_reproduce(preset):
    """Forward model at the stored values gives the stored residuals (same simulations)."""
    c = preset.calibration
    fwd = cal._Forward(preset.wave["kinematics"], None, None)
    sim = fwd.simulate(c["values"])
    for k, r in c["residuals"].items():
        assert sim[k] / cal.TARGETS[k] - 1.0 == pytest.approx(r, abs=1e-9)
    # and through the preset's own wave force and floor map
    from jacketctl.io.gains import NAMED_GAINS
    from jacketctl.simulation.kernel import simulate
    from jacketctl.simulation.metrics import measure

    P = preset.platform
    A, B, D = P.matrices()
    run = simulate(A, B, D, NAMED_GAINS["paper-sfc"], 0.0, duration=preset.duration_s,
                   force=preset.wave_force())
    m = measure(run, P.output_matrix(), P.stroke_vector(), preset.window_s)
    np.testing.assert_allclose(m.floors_pp, [sim[f"sfc_floor{j}_pp_m"] for j in (1, 2, 3)],
                               rtol=1e-12)


def test_fit_from_stored_point_stays(preset):
    """Refitting from the stored optimum returns it (deterministic, converged)."""
    c = preset.calibration
    f = cal.fit(preset.wave["kinematics"], start=c["values"], max_nfev=8)
    for k, v in c["values"].items():
        assert f.values[k] == pytest.approx(v, rel=1e-4, abs=1e-6)
    assert f.max_abs_residual <= c["max_abs_residual"] + 1e-9


def test_window_is_stable(preset):
    """The measuring window gives the same figures as a later window of a longer run."""
    from jacketctl.simulation.kernel import simulate
    from jacketctl.simulation.metrics import measure

    P = preset.platform
    A, B, D = P.matrices()
    f = preset.wave_force()
    long = simulate(A, B, D, np.zeros(6), 0.0, duration=500.0, force=f)
    a, b = preset.window_s
    m1 = measure(long, P.output_matrix(), P.stroke_vector(), (a, b))
    m2 = measure(long, P.output_matrix(), P.stroke_vector(), (400.0, 500.0))
    np.testing.assert_allclose(m1.floors_pp, m2.floors_pp, rtol=1e-4)
