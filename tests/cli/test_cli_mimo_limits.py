"""`simulate --force-max / --rate-max / --stroke-max` on the two-actuator test platform (4
modes, 2 TMDs) with an m x n gain file: the limits per channel, the measures per actuator.

Oracles independent of the CLI's row building: the Python API (controllers.simulate_controller
+ measure_controller), the unlimited run (limits that never bind), the applied force of the
trajectory CSV (|u_i| <= F_i, |du_i/dt| <= R_i)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from cli_run import cli_json, run, run_json
from jacketctl.controllers import (
    ActuatorLimits,
    measure_controller,
    simulate_controller,
    state_feedback,
)
from jacketctl.model.presets import get_preset

PRESET = str(Path(__file__).resolve().parents[1] / "_data" / "platform4_2tmd.toml")
DELAYS = (0.005, 0.015)
SIM = ("--duration", "8", "--force", "harmonic:1.0:1.818:1", "--dt", "0.0025",
       "--delays", ",".join(map(str, DELAYS)))
PER_ACT = ("control_range_n", "control_rms_n", "stroke_range_m", "stroke_rms_m",
           "stroke_peak_m", "power_peak_w")


@pytest.fixture(scope="module")
def gain(tmp_path_factory):
    """`design sfc --save` on the 2-TMD platform: (K (2, 12), the gain file)."""
    path = tmp_path_factory.mktemp("sfc") / "k2.toml"
    doc = cli_json("design", "sfc", "--preset", PRESET, "--save", str(path))
    return np.array(doc["gain"]), str(path)


@pytest.fixture(scope="module")
def free(gain):
    """The unlimited run's row."""
    (row,) = cli_json("simulate", "--preset", PRESET, "--gain", gain[1], *SIM)
    return row


def simulate(capsys, gain, *extra):
    (row,) = run_json(capsys, "simulate", "--preset", PRESET, "--gain", gain[1], *SIM, *extra)
    return row


def api(K, limits):
    """The Python API's limited run and its measures (the CLI rows' oracle)."""
    P = get_preset(PRESET).platform
    A, B, D = P.matrices()
    r = simulate_controller(A, B, D, state_feedback(K), np.array(DELAYS), duration=8.0,
                            force="harmonic:1.0:1.818:1", dt=0.0025, limits=limits)
    return r, measure_controller(r, P.output_matrix(), P.stroke_matrix(), None)


def test_limits_that_never_bind_are_the_unlimited_run(capsys, gain, free):
    row = simulate(capsys, gain, "--force-max", "1e9", "--rate-max", "1e12")
    assert row["limits"]["force_max_n"] == 1e9 and free["limits"] is None
    np.testing.assert_allclose(row["floors_pp_m"], free["floors_pp_m"], rtol=1e-3)
    for a, f in zip(row["actuators"], free["actuators"], strict=True):
        assert a["actuator"] == f["actuator"] and a["delay_s"] == f["delay_s"]
        # a rate limit is an actuator state tracking the command with bandwidth 400 1/s (a
        # ~2.5 ms lag): the run differs by a few 1e-3, the forces sampled at the mesh points
        for k, rel in (("control_range_n", 5e-3), ("control_rms_n", 5e-3),
                       ("stroke_range_m", 5e-3), ("stroke_rms_m", 5e-3),
                       ("stroke_peak_m", 5e-3), ("power_peak_w", 2e-2)):
            assert a[k] == pytest.approx(f[k], rel=rel), k
        assert a["saturated_fraction"] == 0.0 and a["rate_limited_fraction"] == 0.0
        assert a["stroke_limit_hit"] is None and f["stroke_limit_hit"] is None
        assert f["saturated_fraction"] is None and f["rate_limited_fraction"] is None
    for k in ("control_range_n", "control_rms_n", "stroke_range_m", "stroke_rms_m"):
        assert row[k] == max(a[k] for a in row["actuators"])


def test_a_loose_force_limit_alone_is_the_unlimited_run_exactly(capsys, gain, free):
    """A force limit that never binds: the same kernel run (no actuator state) -- floors,
    strokes and power identical, the force range sampled at the mesh points."""
    row = simulate(capsys, gain, "--force-max", "1e9")
    assert row["floors_pp_m"] == pytest.approx(free["floors_pp_m"], rel=1e-12)
    for a, f in zip(row["actuators"], free["actuators"], strict=True):
        for k in ("stroke_range_m", "stroke_rms_m", "stroke_peak_m", "power_peak_w"):
            assert a[k] == pytest.approx(f[k], rel=1e-12), k
        assert a["control_range_n"] == pytest.approx(f["control_range_n"], rel=1e-4)
        assert a["control_rms_n"] == pytest.approx(f["control_rms_n"], rel=2e-3)


def test_per_channel_force_limit_binds_only_where_given(capsys, gain, free, tmp_path):
    """--force-max 1e9,200: only channel 2 saturates (its unlimited range is ~1400 N): its
    applied force stays within +-200 N, channel 1 is never at a limit, and the row's m = 1
    keys are the largest actuator's."""
    f2 = 200.0
    assert free["actuators"][1]["control_range_n"] > 4 * f2  # the limit does bind
    csv = tmp_path / "run.csv"
    row = simulate(capsys, gain, "--force-max", f"1e9,{f2:g}", "--output", str(csv))
    a1, a2 = row["actuators"]
    assert a2["control_range_n"] <= 2 * f2 * (1 + 1e-12)
    assert a2["control_range_n"] == pytest.approx(2 * f2, rel=1e-9)  # it saturates both ways
    assert a2["control_rms_n"] <= f2 * (1 + 1e-12)
    assert 0.1 < a2["saturated_fraction"] < 1.0 and a1["saturated_fraction"] == 0.0
    assert row["saturated_fraction"] == a2["saturated_fraction"]
    assert row["control_range_n"] == max(a1["control_range_n"], a2["control_range_n"])
    # the trajectory: channel 2's applied force within the limit, channel 1's beyond it
    data = np.genfromtxt(csv, delimiter=",", names=True)
    assert np.max(np.abs(data["u2"])) <= f2 * (1 + 1e-12)
    assert np.max(np.abs(data["u1"])) > 1.2 * f2
    # channel 1 is the limited run's unsaturated channel: the API's, to 1e-12
    r, mc = api(gain[0], ActuatorLimits(force_max=(1e9, f2)))
    np.testing.assert_allclose([a1["control_range_n"], a2["control_range_n"]],
                               mc.control_range_by_actuator, rtol=1e-12)
    np.testing.assert_allclose(data["u1"], r.u[:, 0], rtol=1e-12, atol=1e-9)


def test_rows_equal_the_python_api(capsys, gain):
    """Force and rate limits per channel, a stroke limit only TMD 1 exceeds: every
    per-actuator measure equals controllers.measure_controller's to 1e-12."""
    K = gain[0]
    lim = ActuatorLimits(force_max=(300.0, 500.0), rate_max=(2000.0, 800.0), stroke_max=0.2)
    r, mc = api(K, lim)
    row = simulate(capsys, gain, "--force-max", "300,500", "--rate-max", "2000,800",
                   "--stroke-max", "0.2")
    acts = row["actuators"]
    for c, a in enumerate(acts):
        assert a["control_range_n"] == pytest.approx(mc.control_range_by_actuator[c],
                                                     rel=1e-12)
        assert a["stroke_peak_m"] == pytest.approx(mc.stroke_peak_by_actuator[c], rel=1e-12)
        assert a["stroke_range_m"] == pytest.approx(mc.stroke_range_by_actuator[c], rel=1e-12)
        assert a["saturated_fraction"] == pytest.approx(mc.saturated_fraction_by_actuator[c],
                                                        rel=1e-12, abs=1e-15)
        assert a["rate_limited_fraction"] == pytest.approx(
            mc.rate_limited_fraction_by_actuator[c], rel=1e-12, abs=1e-15)
        assert a["stroke_limit_hit"] is bool(mc.stroke_peak_by_actuator[c] > 0.2)
    np.testing.assert_allclose(row["floors_pp_m"], mc.floors_pp, rtol=1e-12)
    # the case is informative: TMD 1 hits the stroke limit, TMD 2 does not; both channels
    # are limited, in different shares
    assert [a["stroke_limit_hit"] for a in acts] == [True, False]
    assert row["stroke_limit_hit"] is True and mc.stroke_limit_hit is True
    assert acts[0]["saturated_fraction"] != acts[1]["saturated_fraction"]
    assert acts[0]["rate_limited_fraction"] != acts[1]["rate_limited_fraction"]
    assert max(a["rate_limited_fraction"] for a in acts) > 0.0
    for k, field in (("control_range_n", "control_range"), ("stroke_peak_m", "stroke_peak"),
                     ("saturated_fraction", "saturated_fraction"),
                     ("rate_limited_fraction", "rate_limited_fraction")):
        assert row[k] == max(a[k] for a in acts), k
        assert row[k] == pytest.approx(getattr(mc, field), rel=1e-12), k


def test_per_channel_rate_limit_on_the_trajectory(capsys, gain, tmp_path):
    """--rate-max 1e12,300: channel 2's applied force slope within 300 N/s (the CSV),
    channel 1 never rate limited; the shares as reported."""
    csv = tmp_path / "run.csv"
    row = simulate(capsys, gain, "--rate-max", "1e12,300", "--output", str(csv))
    data = np.genfromtxt(csv, delimiter=",", names=True)
    slope = np.diff(data["u2"]) / np.diff(data["t"])
    assert np.max(np.abs(slope)) <= 300.0 * (1 + 1e-6)
    assert np.max(np.abs(np.diff(data["u1"]) / np.diff(data["t"]))) > 600.0
    a1, a2 = row["actuators"]
    assert a1["rate_limited_fraction"] == 0.0 and a2["rate_limited_fraction"] > 0.1
    assert a1["saturated_fraction"] is None and row["saturated_fraction"] is None
    assert row["rate_limited_fraction"] == a2["rate_limited_fraction"]


def test_stroke_limit_of_either_tmd_is_flagged(capsys, gain, free):
    peaks = [a["stroke_peak_m"] for a in free["actuators"]]
    lo, hi = sorted(peaks)
    assert hi > 2 * lo  # the TMDs' strokes differ: a limit between them tells them apart
    row = simulate(capsys, gain, "--stroke-max", f"{(lo + hi) / 2:.6g}")
    flags = [a["stroke_limit_hit"] for a in row["actuators"]]
    assert flags == [p > (lo + hi) / 2 for p in peaks] and row["stroke_limit_hit"] is True
    row = simulate(capsys, gain, "--stroke-max", f"{2 * hi:.6g}")
    assert [a["stroke_limit_hit"] for a in row["actuators"]] == [False, False]
    assert row["stroke_limit_hit"] is False
    assert row["saturated_fraction"] is None and row["rate_limited_fraction"] is None


def test_stroke_limit_per_tmd(capsys, gain, free):
    # one limit per TMD: each TMD's flag against its own limit (swapping the two limits
    # swaps the flags); the JSON echoes both
    peaks = [a["stroke_peak_m"] for a in free["actuators"]]
    lims = [peaks[0] * 0.5, peaks[1] * 2.0]  # TMD 1 over its limit, TMD 2 under
    row = simulate(capsys, gain, "--stroke-max", ",".join(f"{v:.6g}" for v in lims))
    assert [a["stroke_limit_hit"] for a in row["actuators"]] == [True, False]
    assert row["stroke_limit_hit"] is True
    assert row["limits"]["stroke_max_m"] == pytest.approx(lims, rel=1e-5)
    lims = [peaks[0] * 2.0, peaks[1] * 0.5]
    row = simulate(capsys, gain, "--stroke-max", ",".join(f"{v:.6g}" for v in lims))
    assert [a["stroke_limit_hit"] for a in row["actuators"]] == [False, True]
    code, out, err = run(capsys, "simulate", "--preset", PRESET, "--gain", gain[1], *SIM,
                         "--stroke-max", "1,2,3", "--json")
    assert code == 2 and "--stroke-max" in err and len(err.strip().splitlines()) == 1


def test_text_table_states_the_limit_shares(capsys, gain):
    code, out, err = run(capsys, "simulate", "--preset", PRESET, "--gain", gain[1], *SIM,
                         "--force-max", "1e9,200")
    assert code == 0, err
    line = out.strip().splitlines()[-1]
    assert "u2 range" in out and "STROKE LIMIT" not in line
    assert "; saturated u2 " in line and "u1 0" not in line  # only the channel that binds
    code, out, err = run(capsys, "simulate", "--preset", PRESET, "--gain", gain[1], *SIM,
                         "--stroke-max", "0.2", "--rate-max", "2000,800")
    assert code == 0, err
    line = out.strip().splitlines()[-1]
    assert "STROKE LIMIT HIT (TMD 1)" in line and "saturated" not in line
    assert "; rate limited u2 " in line and "u1" not in line  # channel 1 never at its rate
