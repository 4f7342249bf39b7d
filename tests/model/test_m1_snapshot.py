"""Regression snapshot of the one-actuator (m = 1) toolkit, stored before several actuators
(issue 14).

Generalising from one active TMD to m must keep every m = 1 result: the model's arrays
identically (values and shapes: B and K stay vectors), and the exact delay analysis, the
characteristic roots, the frequency responses, the certificate checks, the simulations and
their metrics within 1e-12 relative. The designs solved by a cone solver are compared to
1e-12 only with the solver versions that stored them (recorded in the file); with other
versions they must still certify and agree to 1e-6. Written once, by this file, from the code
before that work::

    python tests/model/test_m1_snapshot.py --write

(never rewrite it to make a failing test pass: a difference is a regression to explain).
"""

from __future__ import annotations

import json
import sys
from importlib import metadata
from pathlib import Path

import numpy as np
import pytest

from jacketctl.analysis.frequency import frequency_response, loop_transfer
from jacketctl.analysis.margin import characteristic_roots, delay_analysis
from jacketctl.controllers import (
    ActuatorLimits,
    PredictorController,
    simulate_controller,
    simulate_predictor,
    state_feedback,
)
from jacketctl.controllers.linear import bryson_weights, design_lqr
from jacketctl.io.designfile import load_design
from jacketctl.io.gains import parse_gain
from jacketctl.model.presets import get_preset
from jacketctl.simulation.kernel import simulate, simulate_batch
from jacketctl.simulation.metrics import measure
from jacketctl.synthesis.certificates import check_ddsfc, check_sfc
from jacketctl.synthesis.ddsfc import design_ddsfc
from jacketctl.synthesis.sfc import design_sfc

DATA = Path(__file__).resolve().parents[1] / "_data"
SNAPSHOT = DATA / "m1_snapshot.npz"
SOLVED = DATA / "m1_snapshot_solved.json"
SHIPPED = Path(__file__).resolve().parents[2] / "src" / "jacketctl" / "data" / \
    "ddsfc_paper_calibrated_tau0.08.json"
STRIDE = 20
X0 = np.array([0.01, 0.0, -0.004, 0.0, 0.0, 0.0])
SOLVERS = ("cvxpy", "clarabel", "scs", "numpy", "scipy")


def _platforms():
    yield "paper", get_preset("paper").platform
    yield "paper_calibrated", get_preset("paper-calibrated").platform
    yield "platform4", get_preset(str(DATA / "platform4.toml")).platform  # N = 4


def _analysis_fields(prefix: str, da, out: dict) -> None:
    out[f"{prefix}_margin"] = np.array([np.nan if da.delay_margin is None else da.delay_margin])
    out[f"{prefix}_crossover"] = np.array([np.nan if da.crossover is None else da.crossover])
    out[f"{prefix}_unstable0"] = np.array([da.unstable_at_zero])
    out[f"{prefix}_freqs"] = np.array(da.crossing_frequencies)
    sign = {"destabilising": 1.0, "stabilising": -1.0}
    out[f"{prefix}_cross"] = np.array([[c.tau, c.omega, sign[c.direction]]
                                       for c in da.crossings]).reshape(-1, 3)
    out[f"{prefix}_intervals"] = np.array(da.stability_intervals, dtype=float).reshape(-1, 2)


def snapshot() -> dict[str, np.ndarray]:
    """The deterministic arrays (name -> array): no cone solver involved."""
    out: dict[str, np.ndarray] = {}
    for tag, plat in _platforms():
        A, B, D = plat.matrices()
        out[f"{tag}_A"], out[f"{tag}_B"], out[f"{tag}_D"] = A, B, D
        out[f"{tag}_C"], out[f"{tag}_s"] = plat.output_matrix(), plat.stroke_vector()
        out[f"{tag}_sv"] = plat.stroke_velocity_vector()
    plat = get_preset("paper").platform
    A, B, D = plat.matrices()
    K = parse_gain("paper-sfc", plat.n_states)
    out["K"] = K
    _analysis_fields("da1", delay_analysis(A, B, K, tau_max=1.0), out)
    _analysis_fields("da10", delay_analysis(A, B, K, tau_max=10.0, max_crossings=50), out)
    for i, t in enumerate((0.0, 1e-8, 0.02, 0.05)):
        out[f"roots_{i}"] = np.asarray(characteristic_roots(A, B, K, t, 6))
    w = np.geomspace(0.1, 100.0, 50)
    out["loop"] = loop_transfer(A, B, K, w)
    fr = frequency_response(A, B, D, K, 0.02, w, C=plat.output_matrix(), s=plat.stroke_vector())
    for name in sorted(vars(fr)):
        v = getattr(fr, name)
        if isinstance(v, np.ndarray) and v.dtype.kind in "fc":
            out[f"frf_{name}"] = v
    # certificate checks at fixed points (numpy only)
    shipped = load_design(SHIPPED)
    pc = get_preset("paper-calibrated").platform
    Ac, Bc, Dc = pc.matrices()
    cert = shipped["certificate"]
    c = check_ddsfc(Ac, Bc, Dc, np.asarray(shipped["gain"]), np.asarray(cert["P"]),
                    np.asarray(cert["Q"]), np.asarray(cert["R"]), shipped["tau_s"],
                    shipped["mu"])
    out["shipped_check"] = np.array([c.lmi_max_eig, c.lmi_norm, c.closed_loop_abscissa,
                                     float(c.certified)])
    # simulations and metrics (on the calibrated preset, as the n2 snapshot)
    pre = get_preset("paper-calibrated")
    A, B, D = pc.matrices()
    C, s, sv = pc.output_matrix(), pc.stroke_vector(), pc.stroke_velocity_vector()
    runs = {
        "harmonic": simulate(A, B, D, K, 0.02, duration=20.0, x0=X0, force="harmonic:0.5:1.8:1"),
        "wave": simulate(A, B, D, K, 0.03, duration=20.0, force=pre.wave_force()),
        "offmesh": simulate(A, B, D, K, 0.0123, duration=10.0, x0=X0),
        "tau0": simulate(A, B, D, K, 0.0, duration=10.0, x0=X0),
        "limits": simulate_controller(
            A, B, D, state_feedback(K), 0.02, duration=10.0, x0=X0, force="harmonic:0.5:1.8:1",
            limits=ActuatorLimits(force_max=2e4, rate_max=2e5)).result,
        "predictor": simulate_predictor(A, B, D, PredictorController(K, 0.05, A, B), 0.05,
                                        duration=10.0, x0=X0).result,
    }
    for i, r in enumerate(simulate_batch(A, B, D, [(K, 0.01), (K, 0.03)], duration=10.0,
                                         x0=X0)):
        runs[f"batch{i}"] = r
    for key, r in runs.items():
        out[f"run_{key}_t"] = r.t[::STRIDE]
        out[f"run_{key}_x"] = r.x[::STRIDE]
        out[f"run_{key}_u"] = r.u[::STRIDE]
        nx = r.x.shape[1]
        Cp, sp = np.pad(C, ((0, 0), (0, nx - C.shape[1]))), np.pad(s, (0, nx - s.size))
        m = measure(r, Cp, sp, sv=np.pad(sv, (0, nx - sv.size)))
        out[f"run_{key}_pp"] = m.floors_pp
        out[f"run_{key}_rms"] = m.floors_rms
        out[f"run_{key}_ctl"] = np.array([m.control_range, m.control_rms, m.stroke_range,
                                          m.stroke_rms, np.nan if m.power_peak is None
                                          else m.power_peak])
        if m.floors_accel_peak is not None:
            out[f"run_{key}_acc"] = np.concatenate([m.floors_accel_peak, m.floors_accel_rms])
    lqr = design_lqr(A, B, *bryson_weights(pc))
    out["lqr_Dc"] = np.asarray(lqr.Dc)  # state feedback: y = x, u = Dc y
    return out


def solved() -> dict:
    """The cone-solver designs: gains and their checks, with the versions that made them."""
    plat = get_preset("paper").platform
    A, B, D = plat.matrices()
    sfc = design_sfc(A, B, D, 0.8)
    dd = design_ddsfc(A, B, D, 0.03, 0.8)
    return {"versions": {p: _version(p) for p in SOLVERS},
            "sfc_gain": sfc.gain.tolist(), "sfc_certified": bool(sfc.certified),
            "sfc_Pb": np.asarray(sfc.Pb).tolist(), "sfc_Kb": np.asarray(sfc.Kb).tolist(),
            "ddsfc_gain": dd.gain.tolist(), "ddsfc_certified": bool(dd.certified),
            "ddsfc_iterations": int(dd.iterations)}


def _version(pkg: str) -> str | None:
    try:
        return metadata.version(pkg)
    except metadata.PackageNotFoundError:
        return None


@pytest.fixture(scope="module")
def stored():
    with np.load(SNAPSHOT) as f:
        return {k: f[k] for k in f.files}


@pytest.fixture(scope="module")
def current():
    return snapshot()


def test_the_same_arrays(stored, current):
    assert set(current) == set(stored)


def test_model_arrays_identical_values_and_shapes(stored, current):
    for k in stored:
        if k.split("_")[-1] in ("A", "B", "D", "C", "s", "sv") or k == "K":
            assert current[k].shape == stored[k].shape, k
            assert np.array_equal(current[k], stored[k]), k
    assert stored["paper_B"].ndim == 1 and stored["K"].ndim == 1  # vectors for m = 1


def test_everything_else_within_1e_12(stored, current):
    for k, ref in stored.items():
        got = current[k]
        assert got.shape == ref.shape, k
        scale = np.nanmax(np.abs(ref)) if ref.size and np.isfinite(ref).any() else 0.0
        assert np.array_equal(np.isnan(got), np.isnan(ref)), k
        ok = ~np.isnan(ref)
        assert np.all(np.abs(got[ok] - ref[ok]) <= 1e-12 * max(scale, 1e-300)), k


def test_solver_designs():
    ref = json.loads(SOLVED.read_text())
    got = solved()
    assert got["sfc_certified"] and got["ddsfc_certified"]
    same = got["versions"] == ref["versions"]
    rtol = 1e-12 if same else 1e-6
    for key in ("sfc_gain", "ddsfc_gain"):
        np.testing.assert_allclose(got[key], ref[key], rtol=rtol, atol=0.0, err_msg=key)
    # the stored SFC certificate re-checked in numpy: the same point, the same verdict
    plat = get_preset("paper").platform
    A, B, D = plat.matrices()
    c = check_sfc(A, B, D, np.asarray(ref["sfc_Pb"]), np.asarray(ref["sfc_Kb"]), 0.8)
    assert c.certified


if __name__ == "__main__" and "--write" in sys.argv:
    np.savez_compressed(SNAPSHOT, **snapshot())
    SOLVED.write_text(json.dumps(solved(), indent=1) + "\n", encoding="utf-8")
    print(f"wrote {SNAPSHOT} and {SOLVED}")
