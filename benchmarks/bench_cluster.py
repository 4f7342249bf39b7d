"""Benchmark: a measured cluster sweep: ``--n`` simulations (default 10 000) end to end
through ``jacketctl sweep --backend dask`` on a Dask LocalCluster of ``--workers`` worker
processes (default 2), Parquet output, figures included; measured, not extrapolated.

The sweep: ``--duration`` s runs (default 200 s) under the ``paper-calibrated`` preset's
regular Morison wave with the published gain ``paper-sfc``, a grid of delays in [0, 0.04] s x
wave frequencies in [1.5, 2.1] rad/s, ``--batch`` cases per task (default 25). The command
runs as a user would run it, in a fresh process (cluster start, imports and the numba cache
load included), while a sampler reads every 50 ms the RSS of the command's process and of
its children (the workers).

Baseline in the same run: ``--baseline-n`` cases (default 1000) of the same grid rule
through ``--backend local`` with the same number of workers: its rate, the time it
extrapolates to for ``--n``, and the measured cluster rate against it. Checked, not just
timed: the cluster table has ``--n`` rows, as many distinct case hashes, no error; then the
same command runs again on its output (resume): nothing to run, the same table.
Run by hand::

    python benchmarks/bench_cluster.py [--n 10000] [--workers 2] [--json-out FILE]

No timing is asserted anywhere; ``tests/test_bench_cluster.py`` runs a tiny one (so the
script cannot rot) and checks its bookkeeping only.
"""

from __future__ import annotations

import argparse
import json
import math
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

from machine import describe, record, write_json


def _config_text(n: int, duration: float, batch: int, name: str) -> tuple[str, int]:
    n_f = max(1, int(round(math.sqrt(n))))
    n_t = max(1, int(math.ceil(n / n_f)))
    taus = [round(0.04 * i / max(1, n_t - 1), 9) for i in range(n_t)]
    freqs = [round(1.5 + 0.6 * i / max(1, n_f - 1), 9) for i in range(n_f)]
    text = (f'name = "{name}"\npreset = "paper-calibrated"\nduration_s = {duration!r}\n'
            f"window_s = [{duration / 2!r}, {duration!r}]\nbatch_size = {batch}\n"
            f'[grid]\ncontroller = ["paper-sfc"]\ntau_s = {taus!r}\n'
            f'[wave]\nkind = "regular"\nfrequency_rad_s = {freqs!r}\n')
    return text, n_t * n_f


def _rss_sampler(pid: int, peaks: dict, stop: threading.Event) -> None:
    import psutil

    try:
        root = psutil.Process(pid)
    except psutil.Error:
        return
    while not stop.is_set():
        try:
            peaks["driver"] = max(peaks.get("driver", 0), root.memory_info().rss)
            for ch in root.children(recursive=True):
                try:
                    peaks.setdefault("children", {})
                    peaks["children"][ch.pid] = max(peaks["children"].get(ch.pid, 0),
                                                    ch.memory_info().rss)
                except psutil.Error:
                    continue
        except psutil.Error:
            break
        stop.wait(0.05)


def run_cli(cfg: Path, out: Path, backend: str, workers: int, figures: bool) -> dict:
    """``jacketctl sweep`` in a fresh process: its JSON, wall time and peak RSS."""
    cmd = [sys.executable, "-m", "jacketctl", "sweep", str(cfg), "--backend", backend,
           "--jobs", str(workers), "--out", str(out), "--json"]
    if not figures:
        cmd.append("--no-figures")
    peaks: dict = {}
    stop = threading.Event()
    t = time.perf_counter()
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    th = threading.Thread(target=_rss_sampler, args=(proc.pid, peaks, stop), daemon=True)
    th.start()
    stdout, stderr = proc.communicate()
    wall = time.perf_counter() - t
    stop.set()
    th.join()
    if proc.returncode != 0:
        raise RuntimeError(f"jacketctl sweep failed ({proc.returncode}): "
                           f"{stderr.strip().splitlines()[-1:]}")
    payload = json.loads(stdout)
    kids = sorted(peaks.get("children", {}).values(), reverse=True)
    return {"wall_s": wall, "payload": payload, "driver_peak_b": peaks.get("driver"),
            "worker_peaks_b": kids[:workers]}


def _check_table(out: Path, n: int) -> dict:
    import pyarrow.parquet as pq

    t = pq.read_table(out / "results.parquet")
    ids = t.column("case_id").to_pylist()
    errors = [e for e in t.column("error").to_pylist() if e]
    return {"rows": t.num_rows, "distinct_case_ids": len(set(ids)), "errors": len(errors),
            "parquet_bytes": (out / "results.parquet").stat().st_size,
            "ok": t.num_rows == n == len(set(ids)) and not errors}


def _table(out: Path) -> list:
    import pyarrow.parquet as pq

    return [{k: v for k, v in r.items() if k != "wall_s"}
            for r in pq.read_table(out / "results.parquet").to_pylist()]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=10000, help="simulations of the cluster sweep")
    ap.add_argument("--baseline-n", type=int, default=1000,
                    help="simulations of the local baseline (same grid rule)")
    ap.add_argument("--duration", type=float, default=200.0, help="simulated time, s")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--batch", type=int, default=25, help="simulations per task")
    ap.add_argument("--no-figures", action="store_true", help="skip the sweep's figures")
    ap.add_argument("--keep", default=None, metavar="DIR",
                    help="keep the sweeps' output directories under DIR")
    ap.add_argument("--json-out", default=None, metavar="FILE")
    a = ap.parse_args()
    figures = not a.no_figures
    print(describe())
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(a.keep) if a.keep else Path(tmp)
        root.mkdir(parents=True, exist_ok=True)
        text, n = _config_text(a.n, a.duration, a.batch, "cluster")
        btext, bn = _config_text(a.baseline_n, a.duration, a.batch, "baseline")
        (root / "cluster.toml").write_text(text, encoding="utf-8")
        (root / "baseline.toml").write_text(btext, encoding="utf-8")
        # the numba cache filled first (as on any machine after its first run)
        warm_text, _ = _config_text(2, 2.0, 1, "warm")
        (root / "warm.toml").write_text(warm_text, encoding="utf-8")
        run_cli(root / "warm.toml", root / "warm", "local", 1, False)

        base = run_cli(root / "baseline.toml", root / "baseline", "local", a.workers, figures)
        base_check = _check_table(root / "baseline", bn)
        clu = run_cli(root / "cluster.toml", root / "cluster", "dask", a.workers, figures)
        clu_check = _check_table(root / "cluster", n)
        before = _table(root / "cluster")
        again = run_cli(root / "cluster.toml", root / "cluster", "dask", a.workers, figures)
        resumed_same = _table(root / "cluster") == before
    base_rate = bn / base["wall_s"]
    rate = n / clu["wall_s"]
    res = {
        "simulations": n, "duration_s": a.duration, "batch_size": a.batch,
        "workers": a.workers, "figures": figures,
        "cluster": {"backend": "dask LocalCluster", "wall_s": clu["wall_s"],
                    "sims_per_s": rate, "sweep_wall_s": clu["payload"]["wall_s"],
                    "driver_peak_b": clu["driver_peak_b"],
                    "worker_peaks_b": clu["worker_peaks_b"], **clu_check},
        "baseline": {"backend": "local (joblib)", "simulations": bn,
                     "wall_s": base["wall_s"], "sims_per_s": base_rate,
                     "extrapolated_n_s": n / base_rate,
                     "driver_peak_b": base["driver_peak_b"], **base_check},
        "cluster_over_local_rate": rate / base_rate,
        "measured_over_extrapolated_wall": clu["wall_s"] / (n / base_rate),
        "resume": {"wall_s": again["wall_s"], "run": again["payload"]["run"],
                   "reused": again["payload"]["reused"], "same_table": resumed_same},
    }
    mib = 1.0 / 2**20
    print(f"{n} simulations of {a.duration:g} s (regular wave, paper-sfc, {a.batch} per "
          f"task), `jacketctl sweep --backend dask`, LocalCluster of {a.workers} workers, "
          f"end to end (process start, cluster start, Parquet, figures={figures}):")
    print(f"  measured: {clu['wall_s']:.1f} s, {rate:.2f} sims/s; rows {clu_check['rows']}, "
          f"distinct case hashes {clu_check['distinct_case_ids']}, errors "
          f"{clu_check['errors']}, results.parquet {clu_check['parquet_bytes'] * mib:.2f} MiB; "
          f"driver peak RSS {clu['driver_peak_b'] * mib:.0f} MiB, workers "
          + ", ".join(f"{w * mib:.0f}" for w in clu["worker_peaks_b"]) + " MiB")
    print(f"  baseline (same run): {bn} simulations through --backend local, {a.workers} "
          f"workers: {base['wall_s']:.1f} s, {base_rate:.2f} sims/s -> {n} extrapolated "
          f"{n / base_rate:.0f} s; cluster rate / local rate {res['cluster_over_local_rate']:.3f}")
    print(f"  re-run on its own output (resume): {again['payload']['run']} run, "
          f"{again['payload']['reused']} reused, {again['wall_s']:.1f} s, same table: "
          f"{resumed_same}")
    if a.json_out:
        write_json(a.json_out, record("cluster", res, a))


if __name__ == "__main__":
    main()
