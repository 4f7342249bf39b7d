"""Benchmark: ``simulate_batch`` on threads against the same runs on processes.

The problem: the ``paper-calibrated`` preset's platform and regular Morison wave, the
published gain ``paper-sfc``, ``--runs`` delays evenly in [``--tau-min``, ``--tau-max``] s,
``--duration`` s each (default 20 runs of 200 s). Timed, best of ``--repeat``, interleaved:

* serial: ``[simulate(...) for each delay]`` in this process;
* threads: ``simulate_batch(..., n_jobs=--workers)``;
* threads, before: each whole ``run_kernel`` call (validation, force constants, mesh,
  allocation and the kernel) on the threads (``map_on_threads``), as simulate_batch ran
  before the per-run work moved to the calling thread;
* processes: the same ``simulate`` calls on a ``ProcessPoolExecutor`` of ``--workers`` warm
  workers (imported and compiled before timing). Two variants: each task returns only the
  final state (the cheapest possible transfer: the stricter baseline, used for the target)
  and each task returns the whole :class:`SimulationResult` (pickled back, as a caller that
  needs the runs pays).

Prints the speedups over serial and the ratio threads / processes (target >= 0.95).
Thread results are checked bit-identical to the serial ones. Run by hand::

    python benchmarks/bench_threads.py [--runs 20] [--duration 200] [--json-out FILE]
"""

from __future__ import annotations

import argparse
import sys
import time
from concurrent.futures import ProcessPoolExecutor

import numpy as np
from machine import describe, record, target, write_json

_W: dict = {}


def _problem(args):
    from jacketctl.io.gains import parse_gain
    from jacketctl.model.presets import get_preset

    pre = get_preset("paper-calibrated")
    plat = pre.platform
    A, B, D = plat.matrices()
    K = parse_gain("paper-sfc", plat.n_states)
    force = pre.wave_force(plat)
    taus = [float(t) for t in np.linspace(args.tau_min, args.tau_max, args.runs)]
    return A, B, D, K, force, taus


def _init_worker(args) -> None:
    """Per-process setup: the problem built and the kernel loaded (warm worker)."""
    from jacketctl.simulation.kernel import simulate

    _W["problem"] = _problem(args)
    _W["duration"] = args.duration
    A, B, D, K, force, taus = _W["problem"]
    simulate(A, B, D, K, taus[0], duration=1.0, force=force)


def _run_in_worker(i: int, full: bool):
    from jacketctl.simulation.kernel import simulate

    A, B, D, K, force, taus = _W["problem"]
    r = simulate(A, B, D, K, taus[i], duration=_W["duration"], force=force)
    return r if full else r.x[-1].copy()


def _warm_pool(pool: ProcessPoolExecutor, workers: int) -> None:
    # one short task per worker (the initializer already compiled): all processes started
    list(pool.map(_noop, range(4 * workers)))


def _noop(i: int) -> int:
    return i


def _machine() -> str:
    return describe()


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=20)
    ap.add_argument("--duration", type=float, default=200.0, help="s (default 200)")
    ap.add_argument("--tau-min", type=float, default=0.0, help="s")
    ap.add_argument("--tau-max", type=float, default=0.04, help="s")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--json-out", metavar="FILE",
                    help="write the results as a benchmark JSON document (benchmarks/machine.py)")
    args = ap.parse_args(argv)
    if args.runs < 1 or args.workers < 1 or args.repeat < 1 or not args.duration > 0:
        print("bench_threads: --runs, --workers, --repeat >= 1 and --duration > 0 required",
              file=sys.stderr)
        return 2

    from jacketctl.simulation.kernel import simulate, simulate_batch

    A, B, D, K, force, taus = _problem(args)
    print(f"machine: {_machine()} (shared: timings are indicative)")
    print(f"problem: paper-calibrated, paper-sfc, regular Morison wave, {args.runs} runs of "
          f"{args.duration:g} s, tau in [{args.tau_min:g}, {args.tau_max:g}] s, "
          f"{args.workers} workers, best of {args.repeat}")
    simulate(A, B, D, K, taus[0], duration=1.0, force=force)  # compile / load the cache

    def serial():
        return [simulate(A, B, D, K, t, duration=args.duration, force=force) for t in taus]

    def threads():
        return simulate_batch(A, B, D, [(K, t) for t in taus], duration=args.duration,
                              force=force, n_jobs=args.workers)

    from jacketctl.simulation.kernel import check_common, map_on_threads, run_kernel

    def threads_before():
        dur, x0, frc, dt = check_common(A.shape[0], D.shape[1], args.duration, None, force,
                                        None)
        return map_on_threads(lambda t: run_kernel(A, B, D, K, t, dur, x0, frc, dt), taus,
                              args.workers)

    best = {"serial": np.inf, "threads": np.inf, "threads_before": np.inf,
            "processes": np.inf, "processes_full": np.inf}
    walls: dict = {k: [] for k in best}
    idx = list(range(len(taus)))
    with ProcessPoolExecutor(max_workers=args.workers, initializer=_init_worker,
                             initargs=(args,)) as pool:
        _warm_pool(pool, args.workers)
        ref = serial()
        got = threads()
        for a, b in zip(ref, got, strict=True):
            for name in ("t", "x", "u", "f", "dx_left", "dx_right"):
                if not np.array_equal(getattr(a, name), getattr(b, name), equal_nan=True):
                    raise SystemExit(f"bench_threads: threads differ from serial in {name}")
        for _ in range(args.repeat):
            for key, fn in (
                ("serial", serial),
                ("threads", threads),
                ("threads_before", threads_before),
                ("processes", lambda: list(pool.map(_run_in_worker, idx, [False] * len(idx)))),
                ("processes_full",
                 lambda: list(pool.map(_run_in_worker, idx, [True] * len(idx)))),
            ):
                t0 = time.perf_counter()
                fn()
                walls[key].append(time.perf_counter() - t0)
                best[key] = min(best[key], walls[key][-1])
    sp = {k: best["serial"] / best[k] for k in ("threads", "threads_before", "processes",
                                                "processes_full")}
    ratio = sp["threads"] / sp["processes"]
    ratio_full = sp["threads"] / sp["processes_full"]
    med = {k: float(np.median(v)) for k, v in walls.items()}
    ratio_med = med["processes"] / med["threads"]
    print(f"\n{'mode':34s} {'wall s':>8s} {'speedup':>8s}")
    print(f"{'serial simulate':34s} {best['serial']:8.3f} {1.0:8.2f}")
    print(f"{'simulate_batch, threads':34s} {best['threads']:8.3f} {sp['threads']:8.2f}")
    print(f"{'threads before (run_kernel each)':34s} {best['threads_before']:8.3f} "
          f"{sp['threads_before']:8.2f}")
    print(f"{'processes (final state back)':34s} {best['processes']:8.3f} "
          f"{sp['processes']:8.2f}")
    print(f"{'processes (whole result back)':34s} {best['processes_full']:8.3f} "
          f"{sp['processes_full']:8.2f}")
    print(f"threads / processes speedup: {ratio:.3f} against final-state processes "
          f"(target >= 0.95: {'met' if ratio >= 0.95 else 'MISSED'}), {ratio_full:.3f} "
          f"against whole-result processes; before: "
          f"{sp['threads_before'] / sp['processes']:.3f}")
    print(f"with median instead of best walls: threads / processes {ratio_med:.3f}, before "
          f"{med['processes'] / med['threads_before']:.3f}")
    if args.json_out:
        out = {
            "runs": args.runs, "duration_s": args.duration, "workers": args.workers,
            "tau_min_s": args.tau_min, "tau_max_s": args.tau_max, "repeat": args.repeat,
            "wall_s": best, "wall_s_all": walls, "wall_s_median": med, "speedup": sp,
            "threads_over_processes_median": ratio_med, "threads_over_processes": ratio,
            "threads_over_processes_full": ratio_full,
            "threads_before_over_processes": sp["threads_before"] / sp["processes"], "target": 0.95,
            "met": bool(ratio >= 0.95),
            "threads_over_processes_target": target(ratio, 0.95, at_most=False),
        }
        write_json(args.json_out, record("threads", out, args))
    return 0


if __name__ == "__main__":
    sys.exit(main())
