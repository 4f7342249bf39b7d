"""Benchmark: first-compile (cold) and cached (warm) start of the compiled simulation kernels.

Each run is a fresh interpreter (subprocess) with ``NUMBA_CACHE_DIR`` pointing at a new
temporary directory: the *cold* run starts from an empty on-disk cache (numba compiles
everything), the *warm* run re-uses the cache the cold run wrote (numba loads the
compiled code). In each interpreter, timed in this order:

* ``import``: ``jacketctl.simulation.kernel`` and ``jacketctl.controllers`` (numba's import);
* ``simulate``: the first :func:`jacketctl.simulation.kernel.simulate` call (state feedback,
  paper model, paper-sfc gain, tau = 0.02 s, harmonic force, 2 s);
* ``predictor``: the first :func:`jacketctl.controllers.simulate_predictor` call (h = tau =
  0.08 s, same plant and force, 2 s);
* ``controller``: the first :func:`jacketctl.controllers.simulate_controller` call (the same
  gain as a law with a force limit: the kernel's controller/actuator specialisation).

Each figure is the minimum over ``--repeat`` runs (the machine may be shared); ``--cpu``
reports the process's CPU time instead of wall time. Run by hand,
from the repository root with the sources on the path::

    PYTHONPATH=src python benchmarks/bench_cold_start.py [--repeat 3]

``--src DIR`` (repeatable) times the package found in each source directory instead (e.g. a
checkout of an older commit, ``git worktree add /tmp/old HEAD~1``), the runs of the
directories interleaved so that a shared machine's load hits them alike.

No timing is asserted anywhere (the tests do not run this).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time

STAGES = ("import", "simulate", "predictor", "controller")

_WORKER = r"""
import json, time
clock = time.process_time if CPU else time.perf_counter
t0 = clock()
import numpy as np
from jacketctl.controllers import (ActuatorLimits, PredictorController, simulate_controller,
                                   simulate_predictor, state_feedback)
from jacketctl.io.gains import parse_gain
from jacketctl.model.presets import get_preset
from jacketctl.simulation.kernel import simulate
t1 = clock()
P = get_preset("paper").platform
A, B, D = P.matrices()
K = parse_gain("paper-sfc")
x0 = np.array([0.1, 0.0, 0.01, 0.0, 0.05, 0.0])
force = "harmonic:0.5:1.8:1"
t2 = clock()
simulate(A, B, D, K, 0.02, duration=2.0, x0=x0, force=force)
t3 = clock()
simulate_predictor(A, B, D, PredictorController(K, 0.08, A, B), 0.08, duration=2.0, x0=x0,
                   force=force)
t4 = clock()
simulate_controller(A, B, D, state_feedback(K), 0.02, duration=2.0, x0=x0, force=force,
                    limits=ActuatorLimits(force_max=1e5))
t5 = clock()
print(json.dumps({"import": t1 - t0, "simulate": t3 - t2, "predictor": t4 - t3,
                  "controller": t5 - t4}))
"""


def _run_worker(cache: str, src: str | None, cpu: bool) -> dict[str, float]:
    env = dict(os.environ, NUMBA_CACHE_DIR=cache)
    if src is not None:
        env["PYTHONPATH"] = os.path.abspath(src)
    out = subprocess.run([sys.executable, "-c", f"CPU = {cpu}\n" + _WORKER], env=env,
                         capture_output=True, text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def _table(cold: dict[str, list[float]], warm: dict[str, list[float]]) -> None:
    print(f"{'stage':12s} {'cold s':>8s} {'warm s':>8s}")
    for s in STAGES:
        print(f"{s:12s} {min(cold[s]):8.2f} {min(warm[s]):8.2f}")
    c = min(cold["simulate"]) + min(cold["predictor"])
    w = min(warm["simulate"]) + min(warm["predictor"])
    print(f"{'sim + pred':12s} {c:8.2f} {w:8.2f}")
    ct = [sum(v) for v in zip(*(cold[s] for s in STAGES), strict=True)]
    wt = [sum(v) for v in zip(*(warm[s] for s in STAGES), strict=True)]
    print(f"{'all (total)':12s} {min(ct):8.2f} {min(wt):8.2f}")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3, help="runs per figure (min is reported)")
    ap.add_argument("--cpu", action="store_true",
                    help="CPU time of the process (time.process_time) instead of wall time: "
                         "steadier on a loaded machine (the compile is single-threaded)")
    ap.add_argument("--src", action="append", default=None, metavar="DIR",
                    help="source directory to time (repeatable; default: the environment's)")
    ap.add_argument("--json-out", default=None, metavar="FILE",
                    help="write the results as a benchmark JSON document (benchmarks/machine.py)")
    args = ap.parse_args(argv)
    srcs = args.src or [None]
    cold = {d: {s: [] for s in STAGES} for d in srcs}
    warm = {d: {s: [] for s in STAGES} for d in srcs}
    start = time.perf_counter()
    for _ in range(args.repeat):
        for d in srcs:
            with tempfile.TemporaryDirectory(prefix="numba-cold-") as cache:
                for s, v in _run_worker(cache, d, args.cpu).items():  # empty cache: compiles
                    cold[d][s].append(v)
                for s, v in _run_worker(cache, d, args.cpu).items():  # the cache written: loads
                    warm[d][s].append(v)
    print(f"python {sys.version.split()[0]}, {os.cpu_count()} cpus, min of {args.repeat} runs "
          f"({time.perf_counter() - start:.0f} s in all), {'CPU' if args.cpu else 'wall'} "
          f"time")
    for d in srcs:
        if d is not None:
            print(f"\n{d}:")
        _table(cold[d], warm[d])
    if args.json_out:  # the minima _table prints, per source directory
        from machine import record, write_json

        clock = "cpu" if args.cpu else "wall"
        runs = [{"src": d, "clock": clock, "cold_s": {k: min(v) for k, v in cold[d].items()},
                 "warm_s": {k: min(v) for k, v in warm[d].items()}} for d in srcs]
        write_json(args.json_out, record("cold_start", {"repeat": args.repeat, "clock": clock,
                                                        "runs": runs}, args))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
