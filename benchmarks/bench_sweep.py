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

``--per-case N`` (default 24; 0 skips) first measures the per-case cost against the kernel
(issue 13: a sweep case's wall time <= 1.15x its kernel time), one worker in this process:
N cases of the same sweep, each case's ``wall_s`` (row) next to the same run timed through
``simulate`` alone (its kernel time; medians, and their ratio), and the cases per second of
the sweep now ("after": the compiled window pass of ``metrics.window_statistics``, the
preset parsed once per worker) and of the previous per-case path ("before", in the same
run: ``measure_reference`` + ``seas.response_statistics`` and a preset parse per case,
patched in for that run only; the two tables are checked to agree to 1e-12 relative).
``--per-case-only`` runs only this; ``--json-out FILE`` writes the numbers (with
everything else measured) as JSON::

    python benchmarks/bench_sweep.py --per-case-only --per-case 24 --json-out per_case.json

Then the case rate of ``method = "spectral"`` against ``method = "simulate"`` on the same
grid (``--spectral-cases`` cases, default 16: paper-sfc and passive, delays in [0, 0.03] s,
JONSWAP Hs 6 m, Tp 6-12 s; simulated for ``--duration`` s with 64 components, one worker,
each method into a fresh directory): cases per second of each and their ratio. The spectral
case is a whole stationary storm (std, significant values, expected maxima over 3 h); the
simulated one a single realisation of ``--duration`` s. ``--no-throughput`` runs this
comparison only::

    python benchmarks/bench_sweep.py --no-throughput --spectral-cases 16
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


def _spectral_configs(n: int, duration: float):
    """(spectral, simulate) configurations of the same grid of about ``n`` cases."""
    from jacketctl.studies.sweep import config_from_dict

    n_tp = max(1, int(math.ceil(n / 4)))
    tps = [round(6.0 + 6.0 * i / max(1, n_tp - 1), 9) for i in range(n_tp)]
    grid = {"controller": ["paper-sfc", "passive"], "tau_s": [0.0, 0.03]}
    wave = {"kind": "jonswap", "hs_m": [6.0], "tp_s": tps}
    spectral = config_from_dict({"name": "bench-spectral", "method": "spectral",
                                 "grid": grid, "wave": wave})
    simulate = config_from_dict({"name": "bench-simulate", "duration_s": duration,
                                 "window_s": [duration / 3, duration], "grid": grid,
                                 "wave": wave})
    return spectral, simulate, 4 * n_tp


def spectral_ratio(n: int, duration: float) -> dict:
    """Cases per second of the spectral and the simulate method (one worker) and the ratio."""
    from jacketctl.studies.sweep import run_sweep

    spectral, simulate, n_cases = _spectral_configs(n, duration)
    wall = {}
    with tempfile.TemporaryDirectory() as tmp:
        for label, cfg in (("spectral", spectral), ("simulate", simulate)):
            t = time.perf_counter()
            res = run_sweep(cfg, Path(tmp) / label, n_jobs=1, figures=False, progress=False)
            wall[label] = time.perf_counter() - t
            if res.n_failed:
                raise RuntimeError(f"{label}: {res.n_failed} cases failed")
    rates = {k: n_cases / v for k, v in wall.items()}
    return {"cases": n_cases, "duration_s": duration, "wall_s": wall, "cases_per_s": rates,
            "spectral_over_simulate": rates["spectral"] / rates["simulate"],
            # a run's cost grows with its length: the ratio for a simulated 3 h storm
            "extrapolated_3h_storm": rates["spectral"] / rates["simulate"] * 10800.0 / duration}


def _reference_path():
    """Context manager: the sweep worker's per-case path before issue 13 (the Python
    ``measure_reference`` and ``response_statistics``, a preset parse per case)."""
    import contextlib

    import jacketctl.studies.sweep.worker as worker
    from jacketctl.model.presets import get_preset
    from jacketctl.model.seas import response_statistics
    from jacketctl.simulation import metrics

    def window_statistics(r, C, s, window, sv=None, Cv=None):
        return (metrics.measure_reference(r, C, s, window, sv=sv, Cv=Cv),
                response_statistics(r, C, window))

    @contextlib.contextmanager
    def patched():
        saved = metrics.window_statistics, worker._preset_of
        metrics.window_statistics, worker._preset_of = window_statistics, get_preset
        try:
            yield
        finally:
            metrics.window_statistics, worker._preset_of = saved

    return patched()


def _timed_simulate(record: list):
    """Context manager: ``simulate`` (as the sweep worker imports it) timed into ``record``:
    the kernel time of each case, measured inside the case itself."""
    import contextlib

    import jacketctl.simulation.kernel as kernel

    @contextlib.contextmanager
    def patched():
        orig = kernel.simulate

        def simulate(*args, **kw):
            t = time.perf_counter()
            try:
                return orig(*args, **kw)
            finally:
                record.append(time.perf_counter() - t)

        kernel.simulate = simulate
        try:
            yield
        finally:
            kernel.simulate = orig

    return patched()


def per_case(n: int, duration: float) -> dict:
    """A sweep case's wall time against its kernel time, and cases/s before/after."""
    import statistics

    from jacketctl.io.gains import parse_gain
    from jacketctl.model.presets import get_preset
    from jacketctl.simulation.kernel import simulate
    from jacketctl.studies.sweep import read_results, run_sweep

    cfg, n_cases = _config(n, duration, max(1, n))
    out: dict = {"cases": n_cases, "duration_s": duration, "window_s": list(cfg.window_s)}
    rows = {}
    with tempfile.TemporaryDirectory() as tmp:
        for label in ("before", "after"):
            ctx = _reference_path() if label == "before" else _null()
            inside: list[float] = []
            with ctx, _timed_simulate(inside):
                t = time.perf_counter()
                run_sweep(cfg, Path(tmp) / label, n_jobs=1, figures=False, progress=False)
                wall = time.perf_counter() - t
            rows[label] = read_results(Path(tmp) / label).to_pylist()  # in run order
            # each case's wall time over its own simulate call (same case, same moment)
            ratios = [r["wall_s"] / k for r, k in zip(rows[label], inside, strict=True)]
            out[f"{label}_case_over_own_kernel_median"] = statistics.median(ratios)
            out[f"{label}_case_over_own_kernel_total"] = (
                sum(r["wall_s"] for r in rows[label]) / sum(inside))
            out[f"{label}_own_kernel_median_s"] = statistics.median(inside)
            rows[label].sort(key=lambda r: r["case_id"])
            out[f"{label}_wall_s"] = wall
            out[f"{label}_cases_per_s"] = n_cases / wall
            out[f"{label}_case_wall_median_s"] = statistics.median(
                r["wall_s"] for r in rows[label])
    # the same numbers either way (floats to 1e-12 relative; the wall times aside)
    worst = 0.0
    for a, b in zip(rows["before"], rows["after"], strict=True):
        for k, v in a.items():
            if k != "wall_s" and isinstance(v, float) and math.isfinite(v) and v != 0.0:
                worst = max(worst, abs(b[k] - v) / abs(v))
            elif k != "wall_s":
                assert b[k] == v or (isinstance(v, float) and math.isnan(v)), k
    out["before_after_max_rel_diff"] = worst
    # each case's run through simulate alone: its kernel time
    pre = get_preset("paper-calibrated")
    plat = pre.platform
    A, B, D = plat.matrices()
    K = parse_gain("paper-sfc", plat.n_states)
    kernel = []
    for r in rows["after"]:
        force = pre.wave_force(plat, frequency=r["frequency_rad_s"])
        t = time.perf_counter()
        run = simulate(A, B, D, K, r["tau_s"], duration=duration, force=force, dt=cfg.dt)
        kernel.append(time.perf_counter() - t)
        assert run.t.size - 1 == r["steps"], "not the sweep's run"
    out["kernel_median_s"] = statistics.median(kernel)
    out["case_over_kernel"] = out["after_case_wall_median_s"] / out["kernel_median_s"]
    out["case_over_kernel_before"] = (out["before_case_wall_median_s"]
                                      / out["kernel_median_s"])
    out["speedup_cases_per_s"] = out["after_cases_per_s"] / out["before_cases_per_s"]
    out["target_case_over_kernel"] = 1.15
    out["kernel_all_s"] = kernel
    out["case_walls_after_s"] = [r["wall_s"] for r in rows["after"]]
    return out


def _null():
    import contextlib

    return contextlib.nullcontext()


def _print_per_case(pc: dict | None) -> None:
    if pc is None:
        return
    print(f"per-case cost ({pc['cases']} cases of {pc['duration_s']:g} s, window "
          f"{pc['window_s'][0]:g}-{pc['window_s'][1]:g} s, 1 worker in this process):")
    print(f"  each case's wall over its own simulate call (same run): median "
          f"{pc['after_case_over_own_kernel_median']:.3f}x, total "
          f"{pc['after_case_over_own_kernel_total']:.3f}x (before: median "
          f"{pc['before_case_over_own_kernel_median']:.3f}x)")
    print(f"  sweep case wall (median) {1e3 * pc['after_case_wall_median_s']:7.1f} ms   "
          f"kernel (simulate alone, median) {1e3 * pc['kernel_median_s']:7.1f} ms   "
          f"ratio {pc['case_over_kernel']:.3f}x (target <= {pc['target_case_over_kernel']}x"
          f"{'' if pc['case_over_kernel'] <= pc['target_case_over_kernel'] else ': MISSED'})")
    before = 1e3 * pc["before_case_wall_median_s"]
    print(f"  before (reference path, same run): case wall {before:.1f} ms, ratio "
          f"{pc['case_over_kernel_before']:.3f}x")
    print(f"  cases/s: before {pc['before_cases_per_s']:.2f}, after {pc['after_cases_per_s']:.2f} "
          f"({pc['speedup_cases_per_s']:.2f}x); tables agree to "
          f"{pc['before_after_max_rel_diff']:.1e} relative")


def _table(out: Path):
    from jacketctl.studies.sweep import read_results

    return [{k: v for k, v in r.items() if k != "wall_s"} for r in read_results(out).to_pylist()]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=10000, help="simulations per run")
    ap.add_argument("--duration", type=float, default=200.0, help="simulated time, s")
    ap.add_argument("--workers", type=int, default=2, help="workers of the parallel runs")
    ap.add_argument("--batch", type=int, default=25, help="simulations per task")
    ap.add_argument("--spectral-cases", type=int, default=16,
                    help="cases of the spectral-vs-simulate comparison (0: skip)")
    ap.add_argument("--no-throughput", action="store_true",
                    help="only the spectral-vs-simulate comparison")
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--per-case", type=int, default=24,
                    help="cases of the per-case cost vs kernel measurement (0: skip)")
    ap.add_argument("--per-case-only", action="store_true",
                    help="only the per-case cost measurement")
    ap.add_argument("--json-out", type=Path, default=None, metavar="FILE",
                    help="write the measured numbers to FILE (a benchmark JSON document, "
                         "benchmarks/machine.py: sweep_per_case with --per-case-only, "
                         "sweep_spectral with --no-throughput, else sweep)")
    args = ap.parse_args()

    from jacketctl.studies.sweep import run_sweep

    # Compile (or load) the kernel once so the on-disk numba cache exists for the workers.
    with tempfile.TemporaryDirectory() as tmp:
        run_sweep(_config(1, 5.0, 1)[0], tmp, n_jobs=1, figures=False)
        with _reference_path():  # and the reference path's first call
            run_sweep(_config(1, 5.0, 1)[0], Path(tmp) / "ref", n_jobs=1, figures=False)
    pc = per_case(args.per_case, args.duration) if args.per_case else None
    if args.per_case_only:
        _write_json(args.json_out, "sweep_per_case", {"per_case": pc}, args)
        if args.json:
            print(json.dumps({"per_case": pc}, indent=2))
        else:
            _print_per_case(pc)
        return
    ratio = spectral_ratio(args.spectral_cases, args.duration) if args.spectral_cases else None
    if args.no_throughput:
        _write_json(args.json_out, "sweep_spectral",
                    {"per_case": pc, "spectral_vs_simulate": ratio}, args)
        if args.json:
            print(json.dumps({"per_case": pc, "spectral_vs_simulate": ratio}, indent=2))
        else:
            _print_per_case(pc)
            _print_ratio(ratio)
        return

    from distributed import Client, LocalCluster

    cfg, n = _config(args.n, args.duration, args.batch)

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
        "spectral_vs_simulate": ratio,
        "per_case": pc,
    }
    _write_json(args.json_out, "sweep", res, args)
    if args.json:
        print(json.dumps(res, indent=2))
        return
    _print_per_case(pc)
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
    _print_ratio(ratio)


def _write_json(path: Path | None, name: str, doc: dict, args: argparse.Namespace) -> None:
    """Write ``doc`` as the benchmark document ``name`` (benchmarks/machine.py)."""
    if path is None:
        return
    from machine import record, target, write_json

    pc = doc.get("per_case")
    if pc is not None:  # the issue-13 target as a target entry
        pc["case_over_kernel_target"] = target(pc["case_over_kernel"],
                                               pc["target_case_over_kernel"])
    write_json(path, record(name, doc, args))


def _print_ratio(ratio: dict | None) -> None:
    if ratio is None:
        return
    r = ratio["cases_per_s"]
    print(f"method = spectral vs simulate ({ratio['cases']} cases, JONSWAP Hs 6 m, simulated "
          f"{ratio['duration_s']:g} s, 1 worker): {r['spectral']:.2f} vs {r['simulate']:.3f} "
          f"cases/s, ratio {ratio['spectral_over_simulate']:.0f}x; EXTRAPOLATED to simulated "
          f"3 h storms (run cost proportional to length, not run): "
          f"{ratio['extrapolated_3h_storm']:.0f}x")


if __name__ == "__main__":
    main()
