"""Benchmark: sweep throughput locally (1 and 2 workers) and through a Dask LocalCluster.

The same sweep in all three runs, in one process, each into a fresh output directory:
``--n`` simulations (default 10 000) of ``--duration`` s (default 200 s) under the
``paper-calibrated`` preset's regular Morison wave, published gain ``paper-sfc``, a grid of
delays in [0, 0.04] s x wave frequencies in [1.5, 2.1] rad/s. Every case is the full sweep
work: simulation, exact metrics (``metrics.measure``), random-response statistics and the
exact delay analysis. Reported: simulations per second of each run, the 1 -> 2 worker
scaling (local), the Dask overhead vs local with the same number of workers, and a check
that the three tables are identical. Run by hand::

    python benchmarks/bench_sweep.py [--n 10000] [--duration 200] [--workers 2]

A smaller ``--n`` gives the rates to extrapolate from (printed, labelled as such).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import tempfile
import time
from pathlib import Path


def _config(n: int, duration: float, batch: int):
    from jacketctl.studies.sweep import config_from_dict

    n_f = max(1, int(round(math.sqrt(n))))
    n_t = max(1, int(math.ceil(n / n_f)))
    taus = [round(0.04 * i / max(1, n_t - 1), 9) for i in range(n_t)]
    freqs = [round(1.5 + 0.6 * i / max(1, n_f - 1), 9) for i in range(n_f)]
    return config_from_dict({
        "name": "bench", "duration_s": duration, "window_s": [duration / 2, duration],
        "batch_size": batch,
        "grid": {"controller": ["paper-sfc"], "tau_s": taus},
        "wave": {"kind": "regular", "frequency_rad_s": freqs},
    }), n_t * n_f


def _table(out: Path):
    from jacketctl.studies.sweep import read_results

    return [{k: v for k, v in r.items() if k != "wall_s"} for r in read_results(out).to_pylist()]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=10000, help="simulations per run")
    ap.add_argument("--duration", type=float, default=200.0, help="simulated time, s")
    ap.add_argument("--workers", type=int, default=2, help="workers of the parallel runs")
    ap.add_argument("--batch", type=int, default=25, help="simulations per task")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()

    from distributed import Client, LocalCluster

    from jacketctl.studies.sweep import run_sweep

    cfg, n = _config(args.n, args.duration, args.batch)
    # Compile (or load) the kernel once so the on-disk numba cache exists for the workers.
    run_sweep(_config(1, 5.0, 1)[0], tempfile.mkdtemp(), n_jobs=1, figures=False)

    runs: dict[str, float] = {}
    tables = {}
    with tempfile.TemporaryDirectory() as tmp:
        for label, kw in (("local, 1 worker", {"n_jobs": 1}),
                          (f"local, {args.workers} workers", {"n_jobs": args.workers})):
            out = Path(tmp) / label.replace(" ", "").replace(",", "_")
            t = time.perf_counter()
            run_sweep(cfg, out, figures=False, progress=False, **kw)
            runs[label] = time.perf_counter() - t
            tables[label] = _table(out)
        label = f"dask LocalCluster, {args.workers} workers"
        out = Path(tmp) / "dask"
        t = time.perf_counter()  # cluster start-up included: it is part of the cost
        with LocalCluster(n_workers=args.workers, threads_per_worker=1, processes=True,
                          dashboard_address=":0") as cluster, Client(cluster) as client:
            run_sweep(cfg, out, backend="dask", client=client, figures=False, progress=False)
        runs[label] = time.perf_counter() - t
        tables[label] = _table(out)

    first = next(iter(tables.values()))
    identical = all(t == first for t in tables.values())
    rates = {k: n / v for k, v in runs.items()}
    local1, localw, dask = (rates[k] for k in runs)
    res = {
        "machine": f"{platform.machine()} {os.cpu_count()} cores, {platform.python_version()}",
        "simulations": n, "duration_s": args.duration, "batch_size": args.batch,
        "wall_s": runs, "sims_per_s": rates,
        "scaling_1_to_workers": localw / local1,
        "dask_overhead_vs_local": runs[list(runs)[2]] / runs[list(runs)[1]] - 1.0,
        "identical_tables": identical,
        "extrapolated_10000_s": {k: 10000 / r for k, r in rates.items()},
    }
    if args.json:
        print(json.dumps(res, indent=2))
        return
    print(f"machine: {res['machine']}; {n} simulations of {args.duration:g} s (regular wave, "
          f"paper-sfc), {args.batch} per task")
    for k in runs:
        print(f"  {k:32s} {runs[k]:8.1f} s  {rates[k]:7.2f} sims/s")
    print(f"  scaling 1 -> {args.workers} workers (local): {res['scaling_1_to_workers']:.2f}x")
    print(f"  Dask overhead vs local ({args.workers} workers, cluster start included): "
          f"{100 * res['dask_overhead_vs_local']:+.1f} %")
    print(f"  tables identical across the three runs: {identical}")
    if n != 10000:
        print("  EXTRAPOLATED to 10 000 simulations (measured rate, not a 10 000 run): "
              + ", ".join(f"{k}: {v:.0f} s" for k, v in res["extrapolated_10000_s"].items()))


if __name__ == "__main__":
    main()
