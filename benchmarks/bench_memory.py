"""Benchmark: peak memory (RSS) of a sweep against its case count at a fixed ``batch_size``,
and of one run against its duration.

*Cases.* For each N of ``--cases`` (default 500 2000 8000) a fresh interpreter runs a sweep
of N cases (paper-calibrated preset, regular wave, paper-sfc, a grid of delays x wave
frequencies) of ``--case-duration`` s each (default 2 s: the case count is what is measured,
not the run length) with ``batch_size = --batch`` (default 25) on ``--backend`` (``local``:
joblib, ``--workers`` processes; ``dask``: a LocalCluster of ``--workers`` processes), while
a sampler thread reads every 10 ms the RSS of the driver process and of each of its child
processes (the workers). Reported per N: the driver's RSS before the sweep (imports done),
its peak, the largest worker peak, and the growth per 1000 cases of each (least-squares
slope over the Ns). Bounded by ``batch_size`` means the workers' slope is ~0; the driver's
slope is what it still holds per case (the case list, the final table assembled columnar
from ``parts/``, and what the allocators keep of it), printed, not asserted.

*Duration.* For each T of ``--durations`` (default 100 400 1600 4800 s; 4800 s is near the
kernel's limit of 2e6 steps per run at the default step) a fresh interpreter (the last
source only) runs one ``simulate`` (same model, tau = 0.02 s, default step) and
``metrics.measure`` of it; reported: peak RSS, the bytes of the run's stored arrays, and the
growth per simulated hour (a run stores every step: memory grows linearly with duration, by
design: the Hermite interpolant that the exact metrics use needs the whole trajectory).

``--src DIR`` (repeatable) measures the package of each source directory instead (e.g. the
commit before the streaming sweep driver); ``--before REV`` measures the package at git
revision REV too (exported with ``git archive``), so before and after come from the same
run. Run by hand from the repository root::

    python benchmarks/bench_memory.py [--cases 500 2000 8000] [--before 0951d72 --src src]
        [--json-out benchmarks/results/memory.json]

No memory figure is asserted in the tests (they do not run this).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile

import numpy as np
from machine import describe, record, write_json

_SAMPLER = r"""
import os, threading, time, json, resource, sys, warnings
import psutil
warnings.simplefilter("ignore")
me = psutil.Process(os.getpid())
peak = {"driver": 0, "workers": {}}
stop = threading.Event()
def sample():
    while not stop.is_set():
        try:
            peak["driver"] = max(peak["driver"], me.memory_info().rss)
            for ch in me.children(recursive=True):
                try:
                    rss = ch.memory_info().rss
                except psutil.Error:
                    continue
                peak["workers"][ch.pid] = max(peak["workers"].get(ch.pid, 0), rss)
        except psutil.Error:
            pass
        stop.wait(0.01)
"""

_CASES = _SAMPLER + r"""
import math, tempfile
from jacketctl.studies.sweep import config_from_dict, run_sweep
n, duration, batch = int(sys.argv[1]), float(sys.argv[2]), int(sys.argv[3])
backend, workers = sys.argv[4], int(sys.argv[5])
n_f = max(1, int(round(math.sqrt(n))))
n_t = max(1, int(math.ceil(n / n_f)))
cfg = config_from_dict({
    "name": "mem", "duration_s": duration, "window_s": [duration / 2, duration],
    "batch_size": batch, "grid": {"controller": ["paper-sfc"],
    "tau_s": [round(0.04 * i / max(1, n_t - 1), 9) for i in range(n_t)]},
    "wave": {"kind": "regular",
             "frequency_rad_s": [round(1.5 + 0.6 * i / max(1, n_f - 1), 9) for i in range(n_f)]}})
with tempfile.TemporaryDirectory() as tmp:
    # compile / load the kernels first: the baseline is the driver ready to run
    run_sweep(config_from_dict({"name": "w", "duration_s": 1.0, "window_s": [0.5, 1.0],
              "grid": {"controller": ["paper-sfc"], "tau_s": [0.0]}}), tmp + "/w", n_jobs=1,
              figures=False, progress=False)
    base = me.memory_info().rss
    threading.Thread(target=sample, daemon=True).start()
    t = time.perf_counter()
    res = run_sweep(cfg, tmp + "/run", backend=backend, n_jobs=workers, figures=False,
                    progress=False)
    wall = time.perf_counter() - t
    stop.set()
    assert res.n_failed == 0, res.n_failed
w = sorted(peak["workers"].values(), reverse=True)
print(json.dumps({"cases": res.n_cases, "driver_base_b": base, "driver_peak_b": peak["driver"],
                  "driver_maxrss_b": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024,
                  "worker_peak_b": w[0] if w else None,
                  "worker_peaks_b": w[:max(1, workers)], "wall_s": wall}))
"""

_DURATION = _SAMPLER + r"""
import numpy as np
from jacketctl.io.gains import parse_gain
from jacketctl.model.presets import get_preset
from jacketctl.simulation import metrics
from jacketctl.simulation.kernel import simulate
T = float(sys.argv[1])
pre = get_preset("paper-calibrated")
P = pre.platform
A, B, D = P.matrices()
K = parse_gain("paper-sfc", P.n_states)
force = pre.wave_force(P)
r1 = simulate(A, B, D, K, 0.02, duration=1.0, force=force)  # kernels loaded before the baseline
metrics.measure(r1, P.output_matrix(), P.stroke_vector(), (0.5, 1.0))
base = me.memory_info().rss
threading.Thread(target=sample, daemon=True).start()
run = simulate(A, B, D, K, 0.02, duration=T, force=force)
metrics.measure(run, P.output_matrix(), P.stroke_vector(), (T / 2, T))
stop.set()
arrays = sum(v.nbytes for v in vars(run).values() if isinstance(v, np.ndarray))
print(json.dumps({"duration_s": T, "steps": int(run.t.size - 1), "base_b": base,
                  "peak_b": peak["driver"], "arrays_b": arrays}))
"""


def _run(code: str, src: str | None, *argv) -> dict:
    env = dict(os.environ)
    if src is not None:
        env["PYTHONPATH"] = os.path.abspath(src)
    r = subprocess.run([sys.executable, "-c", code, *map(str, argv)], capture_output=True,
                       text=True, env=env)
    if r.returncode != 0:
        raise RuntimeError(f"measurement failed ({src}): {r.stderr.strip().splitlines()[-1:]}")
    return json.loads(r.stdout.strip().splitlines()[-1])


def _slope(x: list[float], y: list[float]) -> float:
    """Least-squares slope of y over x."""
    x, y = np.asarray(x, float), np.asarray(y, float)
    return float(np.sum((x - x.mean()) * (y - y.mean())) / np.sum((x - x.mean()) ** 2))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", type=int, nargs="+", default=[500, 2000, 8000])
    ap.add_argument("--case-duration", type=float, default=2.0, help="s per case")
    ap.add_argument("--batch", type=int, default=25, help="batch_size of the sweeps")
    ap.add_argument("--backend", choices=("local", "dask"), default="local")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--durations", type=float, nargs="+", default=[100, 400, 1600, 4800])
    ap.add_argument("--src", action="append", default=None, metavar="DIR",
                    help="source directory of the package to measure (repeatable)")
    ap.add_argument("--before", default=None, metavar="REV",
                    help="also measure the package at git revision REV (its src/ exported "
                         "by `git archive` into a temporary directory), first")
    ap.add_argument("--json-out", default=None, metavar="FILE")
    a = ap.parse_args()
    srcs: list = list(a.src or [None])
    tmp = None
    if a.before:
        tmp = tempfile.TemporaryDirectory()
        archive = subprocess.run(["git", "archive", a.before, "src"], capture_output=True,
                                 check=True).stdout
        subprocess.run(["tar", "-x", "-C", tmp.name], input=archive, check=True)
        srcs.insert(0, os.path.join(tmp.name, "src"))
        labels = {srcs[0]: a.before}
    else:
        labels = {}
    mib = 1.0 / 2**20
    print(describe())
    out: dict = {"batch_size": a.batch, "backend": a.backend, "workers": a.workers,
                 "case_duration_s": a.case_duration, "cases": {}, "duration": {}}
    for src in srcs:
        label = labels.get(src, src or "installed")
        rows = [_run(_CASES, src, n, a.case_duration, a.batch, a.backend, a.workers)
                for n in a.cases]
        n = [r["cases"] for r in rows]
        res = {"rows": rows,
               "driver_peak_per_1000_cases_b": 1000 * _slope(n, [r["driver_peak_b"] for r in rows]),
               "driver_growth_per_1000_cases_b": 1000 * _slope(
                   n, [r["driver_peak_b"] - r["driver_base_b"] for r in rows]),
               "worker_peak_per_1000_cases_b": 1000 * _slope(
                   n, [r["worker_peak_b"] or 0 for r in rows])}
        out["cases"][label] = res
        print(f"\nsweep memory ({label}): batch_size {a.batch}, {a.backend}, {a.workers} "
              f"workers, {a.case_duration:g} s per case")
        print("| cases | driver before (MiB) | driver peak (MiB) | largest worker peak (MiB) "
              "| wall (s) |")
        print("|---|---|---|---|---|")
        for r in rows:
            wp = "-" if r["worker_peak_b"] is None else f"{r['worker_peak_b'] * mib:.0f}"
            print(f"| {r['cases']} | {r['driver_base_b'] * mib:.0f} | "
                  f"{r['driver_peak_b'] * mib:.0f} | {wp} | {r['wall_s']:.1f} |")
        print(f"growth per 1000 cases: driver {res['driver_growth_per_1000_cases_b'] * mib:.2f} "
              f"MiB, largest worker {res['worker_peak_per_1000_cases_b'] * mib:.2f} MiB")
    for src in srcs[-1:]:  # this version only: a run's storage is the same in all
        label = labels.get(src, src or "installed")
        rows = [_run(_DURATION, src, t) for t in a.durations]
        T = [r["duration_s"] for r in rows]
        res = {"rows": rows,
               "peak_per_hour_b": 3600 * _slope(T, [r["peak_b"] for r in rows]),
               "arrays_per_hour_b": 3600 * _slope(T, [r["arrays_b"] for r in rows])}
        out["duration"][label] = res
        print(f"\none run's memory ({label}): simulate, default step")
        print("| duration (s) | steps | stored arrays (MiB) | peak RSS (MiB) |")
        print("|---|---|---|---|")
        for r in rows:
            print(f"| {r['duration_s']:g} | {r['steps']} | {r['arrays_b'] * mib:.1f} | "
                  f"{r['peak_b'] * mib:.0f} |")
        print(f"growth per simulated hour: arrays {res['arrays_per_hour_b'] * mib:.1f} MiB, "
              f"peak RSS {res['peak_per_hour_b'] * mib:.1f} MiB")
    if a.json_out:
        write_json(a.json_out, record("memory", out, a))


if __name__ == "__main__":
    main()
