"""Benchmark: one spectral evaluation (``spectral_analysis``) against one time-domain run of
the same storm, side by side (target: the spectral method >= 100x faster).

Run by hand (not a test)::

    python benchmarks/bench_spectral.py [--storm-h 3] [--full]

Paper preset, gain ``paper-sfc``, tau = 0.03 s, JONSWAP Hs 4 m, Tp 9 s (and Tp 3.5 s). The
time-domain run uses the sea ``SeaState.resolving`` discretises for the storm (closed-loop
damping 0.02; equal-frequency components, as many as resolving mode 1 over the storm takes,
at most 20000). Without ``--full`` it simulates ``--probe-s`` seconds (default 60) and
scales the time linearly to the storm (the kernel's cost per step is constant); ``--full``
runs the whole storm. The default 64-component equal-energy sea (the cheapest time-domain
sea, which misses mode 1) is timed too; the target is checked against it.
The kernel is compiled before timing. Prints one JSON object.
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np
from machine import record, target, write_json

from jacketctl.io.gains import parse_gain
from jacketctl.model.forces import IrregularWave
from jacketctl.model.presets import get_preset, resolve_platform
from jacketctl.model.seas import SeaState
from jacketctl.simulation.kernel import simulate
from jacketctl.studies.spectral import spectral_analysis


def main() -> None:
    ap = argparse.ArgumentParser(description="spectral vs time-domain storm")
    ap.add_argument("--storm-h", type=float, default=3.0)
    ap.add_argument("--probe-s", type=float, default=60.0)
    ap.add_argument("--full", action="store_true")
    ap.add_argument("--json-out", default=None, metavar="FILE",
                    help="write the results as a benchmark JSON document (benchmarks/machine.py)")
    a = ap.parse_args()
    plat = resolve_platform("paper")
    base = get_preset("paper").wave_force(plat)
    K = parse_gain("paper-sfc", plat.n_states)
    A, B, D = plat.matrices()
    tau, storm = 0.03, a.storm_h * 3600.0
    simulate(A, B, D, K, tau, duration=1.0, force="sea:jonswap:hs=4:tp=9")  # compile
    rows = []
    for tp in (9.0, 3.5):
        sea = SeaState("jonswap", 4.0, tp)
        ts = []
        for _ in range(5):
            t0 = time.perf_counter()
            spectral_analysis(plat, K, tau, sea, base, duration=storm)
            ts.append(time.perf_counter() - t0)
        t_spec = float(np.min(ts))
        s = sea.resolving([plat.w[0]], [0.02], storm)
        force = IrregularWave(s, base)
        run_s = storm if a.full else a.probe_s
        t0 = time.perf_counter()
        simulate(A, B, D, K, tau, duration=run_s, force=force)
        t_td = (time.perf_counter() - t0) * storm / run_s
        t0 = time.perf_counter()  # the default 64 equal-energy components: the cheapest sea
        simulate(A, B, D, K, tau, duration=run_s, force=IrregularWave(sea, base))
        t_64 = (time.perf_counter() - t0) * storm / run_s
        rows.append({"hs_m": 4.0, "tp_s": tp, "components": s.components,
                     "spectral_s": t_spec, "time_domain_storm_s": t_td,
                     "time_domain_storm_s_64_components": t_64,
                     "scaled_from_s": None if a.full else run_s, "ratio": t_td / t_spec,
                     "ratio_64_components": t_64 / t_spec})
    out = {"storm_h": a.storm_h, "tau_s": tau, "cases": rows, "target_ratio": 100.0,
           "meets_target": all(r["ratio_64_components"] >= 100.0 for r in rows)}
    print(json.dumps(out, indent=2))
    if a.json_out:
        for r in rows:
            r["target"] = target(r["ratio_64_components"], 100.0, at_most=False)
        write_json(a.json_out, record("spectral", out, a))


if __name__ == "__main__":
    main()
