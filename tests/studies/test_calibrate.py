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


def test_physical_bounds_refit(preset, tmp_path):
    """Cm >= 1 (Froude-Krylov): the shipped fit's Cm = 0.88 lies below; the refit respects
    the bound, sits on it, and its residuals (worse than the shipped fit's) are reported."""
    c = preset.calibration
    assert c["values"]["cm"] < 1.0  # why the option exists
    phys = {u.name: (u.lo, u.hi) for u in cal.unknowns("physical")}
    assert phys["cm"] == (1.0, 10.0) and phys["cd"] == (0.05, 5.0)
    with pytest.raises(ValueError, match="bounds"):
        cal.unknowns("loose")
    # the shipped fit as a CalibrationFit (its stored values and residuals): no refit needed
    chosen = cal.CalibrationFit(
        kinematics=preset.wave["kinematics"], values=dict(c["values"]), simulated={},
        residuals=dict(c["residuals"]), floors=(), within_tolerance=True, at_bounds=(),
        identifiability={}, nfev=0, wall_s=0.0, message="stored")
    f = cal.physical_refit(chosen, max_nfev=2)
    assert f.bounds == "physical" and f.kinematics == chosen.kinematics
    assert f.values["cm"] >= 1.0
    assert "cm" in f.at_bounds  # the data want Cm below 1
    assert f.max_abs_residual > chosen.max_abs_residual
    rec = cal.physical_record(f)
    assert rec["bounds"]["cm"] == [1.0, 10.0] and rec["bound_set"] == "physical"
    assert set(rec["residuals"]) == set(cal.TARGETS)
    p = cal.write_report(f, [f], tmp_path / "x-fit.json", physical=f)
    import json

    doc = json.loads(p.read_text())
    assert doc["physical_bounds"]["max_abs_residual"] == pytest.approx(f.max_abs_residual)
    assert doc["max_abs_residual"] == pytest.approx(f.max_abs_residual)  # old keys stay
