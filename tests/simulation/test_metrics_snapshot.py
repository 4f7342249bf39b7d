"""The window statistics against their reference snapshot (tests/_data/metrics_snapshot.npz).

The snapshot was written once by ``scripts/make_metrics_snapshot.py`` from the Python
``measure`` and ``response_statistics`` before the compiled window pass (issue 13): every
field, for runs that cover their paths (the script's docstring lists them). The same runs are
simulated again here and measured; every field must match to 1e-12 relative. Never rewrite
the snapshot to make this pass: a difference is a regression to explain.
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest

import jacketctl.simulation.metrics as metrics
from jacketctl.model import seas

ROOT = Path(__file__).resolve().parents[2]
SNAPSHOT = ROOT / "tests" / "_data" / "metrics_snapshot.npz"
RTOL = 1e-12


def _script():
    spec = importlib.util.spec_from_file_location(
        "make_metrics_snapshot", ROOT / "scripts" / "make_metrics_snapshot.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.fixture(scope="module")
def reference() -> dict[str, np.ndarray]:
    with np.load(SNAPSHOT) as f:
        return {k: f[k] for k in f.files}


@pytest.fixture(scope="module")
def script():
    return _script()


def _compare(got: dict[str, np.ndarray], ref: dict[str, np.ndarray]) -> None:
    assert set(got) == set(ref), sorted(set(got) ^ set(ref))  # a None is a missing key
    fp = [k for k in ref if k.endswith("/fingerprint")]
    for k in fp:  # the runs themselves first: a kernel change is not a statistics bug
        np.testing.assert_allclose(got[k], ref[k], rtol=RTOL, atol=0.0,
                                   err_msg=f"{k}: the simulation changed, not the statistics")
    bad = []
    for k in sorted(set(ref) - set(fp)):
        a, b = got[k], ref[k]
        if a.shape != b.shape or not np.allclose(a, b, rtol=RTOL, atol=0.0):
            bad.append(f"{k}: got {a}, snapshot {b}")
    assert not bad, "\n".join(bad)


def _stats(r, C, window):  # the compiled statistics (any stroke vector: not reported)
    return metrics.window_statistics(r, C, np.zeros(r.x.shape[1]), window)[1]


def test_reference_implementations_match_the_snapshot(script, reference):
    """The Python reference (``measure_reference``, ``seas.response_statistics``)."""
    _compare(script.snapshot(metrics.measure_reference, seas.response_statistics), reference)


def test_compiled_pass_matches_the_snapshot(script, reference):
    """``measure`` and ``window_statistics`` (the compiled one-pass statistics)."""
    _compare(script.snapshot(metrics.measure, _stats), reference)


def test_window_statistics_metrics_are_measure(script):
    """The metrics half of ``window_statistics`` is ``measure`` (bit for bit: one code)."""
    r, plat, calls, swin = script.runs()["calibrated"]
    C, s, sv = plat.output_matrix(), plat.stroke_vector(), plat.stroke_velocity_vector()
    m, st = metrics.window_statistics(r, C, s, swin, sv=sv)
    m0 = metrics.measure(r, C, s, swin, sv=sv)
    for f in ("floors_pp", "floors_rms", "control_range", "control_rms", "stroke_range",
              "stroke_rms", "power_peak", "floors_accel_peak", "floors_accel_rms", "window"):
        assert np.array_equal(getattr(m, f), getattr(m0, f)), f
    assert st.window == tuple(swin)
