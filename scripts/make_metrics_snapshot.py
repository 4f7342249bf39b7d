"""Write the reference snapshot of the window statistics (``tests/_data/metrics_snapshot.npz``).

Run from a checkout (developers)::

    python scripts/make_metrics_snapshot.py [--out FILE]

The snapshot holds every field of ``jacketctl.simulation.metrics.measure`` and of
``jacketctl.model.seas.response_statistics`` for a handful of runs that cover their paths:
the paper-calibrated preset under gain paper-sfc at tau = 0.02 s with its Morison wave (200 s,
the preset's window, with and without the actuator power), the same run over the whole run
(the window starts before tau: the zero force before the actuator starts), a run beyond the
delay margin (diverged: the sweep's window rule), an irregular JONSWAP sea, the 4-mode test
platform (tests/_data/platform4.toml), a passive run (K = 0), and a coarse-step run at an
off-mesh delay whose windows start and end between stored steps (with an explicit velocity
matrix, and a velocity output that has no accelerations). It was written once from the code
before the compiled window pass (issue 13); ``tests/simulation/test_metrics_snapshot.py``
re-runs the same simulations and checks both the Python reference and the compiled pass
against it to 1e-12 relative. Never rewrite it to make a failing test pass: a difference is
a regression to explain (the stored run fingerprints tell a changed kernel from changed
statistics).
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "tests" / "_data" / "metrics_snapshot.npz"
PLATFORM4 = ROOT / "tests" / "_data" / "platform4.toml"
X0 = np.array([0.01, 0.0, -0.004, 0.0, 0.0, 0.0])


def runs() -> dict[str, tuple]:
    """name -> (result, platform, [(label, window, kwargs of measure)], stats window)."""
    from jacketctl.io.gains import parse_gain
    from jacketctl.model.forces import IrregularWave
    from jacketctl.model.presets import get_preset
    from jacketctl.model.seas import SeaState
    from jacketctl.simulation.kernel import simulate
    from jacketctl.simulation.metrics import floor_velocity_matrix

    pre = get_preset("paper-calibrated")
    plat = pre.platform
    A, B, D = plat.matrices()
    K = parse_gain("paper-sfc", plat.n_states)
    sv = plat.stroke_velocity_vector()
    wave = pre.wave_force()
    win = pre.window_for(200.0)
    out: dict[str, tuple] = {}

    r = simulate(A, B, D, K, 0.02, duration=200.0, force=wave)
    out["calibrated"] = (r, plat, [("preset", win, {}), ("power", win, {"sv": sv}),
                                   ("whole", None, {"sv": sv})], win)

    r = simulate(A, B, D, K, 0.06, duration=200.0, force=wave)  # margin 0.0444 s: diverges
    end = float(r.t[-1])
    dwin = (max(0.0, end - (win[1] - win[0])), end)  # the sweep's rule for a diverged run
    out["diverged"] = (r, plat, [("cut", dwin, {"sv": sv}), ("asked", (1.0, 200.0), {})], dwin)

    sea = SeaState("jonswap", 6.0, 8.0, 3.3, seed=7, components=64)
    r = simulate(A, B, D, K, 0.03, duration=120.0, force=IrregularWave(sea, wave))
    out["irregular"] = (r, plat, [("w", (40.0, 120.0), {"sv": sv})], (40.0, 120.0))

    p4 = get_preset(str(PLATFORM4))
    plat4 = p4.platform
    A4, B4, D4 = plat4.matrices()
    # paper-sfc's mode-1, mode-2 and TMD entries, nothing on the higher modes
    K4 = np.concatenate([K[:4], np.zeros(4), K[4:]])
    r = simulate(A4, B4, D4, K4, 0.01, duration=30.0, force=p4.wave_force())
    out["platform4"] = (r, plat4, [("w", (10.0, 30.0), {"sv": plat4.stroke_velocity_vector()})],
                        (10.0, 30.0))

    r = simulate(A, B, D, np.zeros(plat.n_states), 0.0, duration=100.0, force=wave)
    out["passive"] = (r, plat, [("w", (50.0, 100.0), {"sv": sv}), ("whole", None, {})],
                      (50.0, 100.0))

    r = simulate(A, B, D, K, 0.0123, duration=20.0, x0=X0, force="harmonic:0.5:1.8:1",
                 dt=0.01)
    C = plat.output_matrix()
    out["offmesh"] = (r, plat, [
        ("between", (3.00123, 17.98765), {"sv": sv}),
        ("over_tau", (0.0047, 7.3031), {}),  # a < tau < b: the force jumps inside
        ("before_tau", (0.0011, 0.0097), {}),  # all before the actuator starts
        ("cv", (2.5, 9.1234), {"Cv": 2.0 * floor_velocity_matrix(C)}),
        ("velocity_output", (1.2345, 6.789), {"C": sv[None, :]}),  # no accelerations
    ], (3.00123, 17.98765))
    return out


def snapshot(measure: Callable | None = None, statistics: Callable | None = None
             ) -> dict[str, np.ndarray]:
    """The snapshot's arrays (name -> array) from ``measure`` (default the library's) and
    ``statistics`` (default ``response_statistics``)."""
    from jacketctl.model.seas import response_statistics
    from jacketctl.simulation.metrics import measure as library_measure

    measure = measure or library_measure
    statistics = statistics or response_statistics
    out: dict[str, np.ndarray] = {}
    for name, (r, plat, calls, swin) in runs().items():
        out[f"{name}/fingerprint"] = np.concatenate(
            [[r.t.size, r.t[-1], float(r.diverged)], r.x[-1], r.x[r.t.size // 2]])
        C0, s = plat.output_matrix(), plat.stroke_vector()
        for label, window, kw in calls:
            kw = dict(kw)
            C = kw.pop("C", C0)
            m = measure(r, C, s, window, **kw)
            key = f"{name}/{label}/measure"
            out[f"{key}/window"] = np.array(m.window)
            for field in ("floors_pp", "floors_rms", "control_range", "control_rms",
                          "stroke_range", "stroke_rms", "power_peak", "floors_accel_peak",
                          "floors_accel_rms", "floors_accel_peak_g", "floors_accel_rms_g"):
                v = getattr(m, field)
                if v is not None:  # a None is an absent key: the test compares the key sets
                    out[f"{key}/{field}"] = np.atleast_1d(np.asarray(v, dtype=float))
        st = statistics(r, C0, swin)
        key = f"{name}/statistics"
        for field in ("window", "floors_rms", "floors_sig_pp", "floors_max", "floors_pp",
                      "control_rms", "control_range", "n_cycles"):
            out[f"{key}/{field}"] = np.atleast_1d(np.asarray(getattr(st, field), dtype=float))
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=OUT)
    args = ap.parse_args()
    data = snapshot()
    args.out.parent.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(args.out, **data)
    print(f"wrote {args.out} ({len(data)} arrays)", file=sys.stderr)


if __name__ == "__main__":
    main()
