"""Benchmark: jacketctl's compiled RK4 DDE solver vs jitcdde on the paper's closed loop.

The same problem in both: paper platform, ``paper-sfc`` gain, eq. (3) with
u = K x(t - tau), x0 = 0 (so the zero past is consistent with u = 0 for t < 0),
a harmonic wave force near resonance, ``--n-delays`` delays evenly in
[tau_min, tau_max], ``--duration`` s each. jitcdde is compiled once with tau and
the 6 gain entries as control parameters and re-used via ``set_parameters``.

Accuracy is matched: both must be within ``--target`` (max over states of
max_t |x - x_ref| / max_t |x_ref|, at the sampling times) of a tight reference
(jacketctl at dt / 16, cross-checked against jitcdde at tolerance 1e-12); jitcdde's
tolerances are tightened by 10x until it is.

Timings: warm (compiled code re-used; best of ``--repeat``) and cold (in fresh
subprocesses: imports + jitcdde C compile, or numba compile with an empty
NUMBA_CACHE_DIR, plus all runs). Run by hand::

    python benchmarks/bench_simulate.py [--n-delays 20] [--duration 200]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
import warnings

import numpy as np
from machine import describe, record, target, write_json


def _problem(args):
    from jacketctl.io.gains import NAMED_GAINS
    from jacketctl.model.forces import parse_force
    from jacketctl.model.presets import PRESETS

    P = PRESETS["paper"].platform
    A, B, D = P.matrices()
    K = np.array(NAMED_GAINS["paper-sfc"])
    force = parse_force(args.force, P.n_modes)
    taus = np.linspace(args.tau_min, args.tau_max, args.n_delays)
    times = np.linspace(args.sample, args.duration, round(args.duration / args.sample))
    return A, B, D, K, force, taus, times


# ----------------------------------------------------------------------------- jitcdde
def _jitcdde_build(A, B, D, force, max_delay):
    import symengine
    from jitcdde import jitcdde, t, y

    n = A.shape[0]
    tau_s = symengine.Symbol("tau")
    ks = symengine.symbols(f"k0:{n}")
    u = sum(ks[k] * y(k, t - tau_s) for k in range(n))
    fvec = [0.0] * D.shape[1]
    if force.KIND == 1:  # harmonic (amp, freq, 0-based mode)
        amp, freq, mode = force.params()
        fvec[int(mode)] = amp * symengine.sin(freq * t)
    f = [
        sum(A[i, j] * y(j) for j in range(n) if A[i, j] != 0)
        + B[i] * u
        + sum(D[i, k] * fvec[k] for k in range(D.shape[1]) if D[i, k] != 0)
        for i in range(n)
    ]
    dde = jitcdde(f, control_pars=[tau_s, *ks], max_delay=max_delay, verbose=False)
    dde.compile_C(simplify=False)
    return dde


def _jitcdde_run(dde, K, tau, times, tol):
    n = K.size
    dde.set_integration_parameters(atol=tol, rtol=tol, first_step=1e-3)
    dde.purge_past()
    dde.constant_past(np.zeros(n), time=0.0)
    dde.set_parameters(tau, *K)
    # x0 = 0, f(0) = 0: the past's derivative complies with the DDE at t = 0.
    dde.initial_discontinuities_handled = True
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return np.array([dde.integrate(tt) for tt in times])


# ----------------------------------------------------------------------------- jacketctl
def _jacketctl_batch(A, B, D, K, force, taus, args, dt=None, n_jobs=None):
    from jacketctl.simulation.kernel import simulate_batch

    return simulate_batch(
        A, B, D, [(K, float(tau)) for tau in taus], duration=args.duration, force=force,
        dt=dt, n_jobs=args.n_jobs if n_jobs is None else n_jobs,
    )


def _err(X, R):
    scale = np.max(np.abs(R), axis=0)
    return float(np.max(np.max(np.abs(X - R), axis=0) / np.where(scale > 0, scale, 1.0)))


# ----------------------------------------------------------------------------- cold
def _cold_worker(args):
    start = time.perf_counter()
    if args.cold_worker == "jitcdde":
        A, B, D, K, force, taus, times = _problem(args)
        dde = _jitcdde_build(A, B, D, force, float(taus.max()))
        compiled = time.perf_counter()
        for tau in taus:
            _jitcdde_run(dde, K, float(tau), times, args.jitcdde_tol)
    else:
        A, B, D, K, force, taus, times = _problem(args)
        from jacketctl.simulation import kernel as _sim  # noqa: F401  (imports numba)

        # The first case compiles (or loads the cache); then the other 19.
        res = _jacketctl_batch(A, B, D, K, force, taus[:1], args)
        compiled = time.perf_counter()
        res += _jacketctl_batch(A, B, D, K, force, taus[1:], args)
        for r in res:
            r.dense(times)
    end = time.perf_counter()
    print(json.dumps({"total": end - start, "compile": compiled - start}))


def _cold(args, which, extra_env=None):
    cmd = [sys.executable, os.path.abspath(__file__), "--cold-worker", which,
           "--jitcdde-tol", repr(args.jitcdde_tol)]
    for k in ("duration", "n_delays", "tau_min", "tau_max", "force", "sample", "n_jobs"):
        cmd += [f"--{k.replace('_', '-')}", str(getattr(args, k))]
    env = dict(os.environ, **(extra_env or {}))
    out = subprocess.run(cmd, env=env, capture_output=True, text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


# ----------------------------------------------------------------------------- main
def _machine() -> str:
    import jitcdde
    import numba

    return describe(f", numba {numba.__version__}, "
                    f"jitcdde {getattr(jitcdde, '__version__', '?')}")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=200.0, help="s (default 200)")
    ap.add_argument("--n-delays", type=int, default=20)
    ap.add_argument("--tau-min", type=float, default=0.001, help="s")
    ap.add_argument("--tau-max", type=float, default=0.04, help="s")
    ap.add_argument("--force", default="harmonic:0.5:1.8:1")
    ap.add_argument("--sample", type=float, default=0.01, help="output spacing, s")
    ap.add_argument("--target", type=float, default=1e-6, help="relative accuracy")
    ap.add_argument("--jitcdde-tol", type=float, default=1e-8, help="start tolerance")
    ap.add_argument("--n-jobs", type=int, default=-1)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--skip-cold", action="store_true")
    ap.add_argument("--json-out", default=None, metavar="FILE",
                    help="write the results as a benchmark JSON document (benchmarks/machine.py)")
    ap.add_argument("--cold-worker", choices=("jitcdde", "jacketctl"), help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.cold_worker:
        _cold_worker(args)
        return 0

    from jacketctl.simulation.kernel import DEFAULT_DT

    print(f"machine: {_machine()}")
    print(f"problem: paper platform, paper-sfc, x0 = 0, force {args.force}, {args.duration:g} s, "
          f"{args.n_delays} delays in [{args.tau_min:g}, {args.tau_max:g}] s, "
          f"output every {args.sample:g} s")
    A, B, D, K, force, taus, times = _problem(args)

    # Reference: jacketctl at dt / 16 (4th order: ~1e-5 of the default's error).
    refs = [r.dense(times) for r in _jacketctl_batch(A, B, D, K, force, taus, args,
                                                      dt=DEFAULT_DT / 16)]
    dde = _jitcdde_build(A, B, D, force, float(taus.max()))
    check = _err(_jitcdde_run(dde, K, float(taus[-1]), times, 1e-12), refs[-1])
    print(f"reference: jacketctl dt = {DEFAULT_DT / 16:g} s; jitcdde(tol 1e-12) vs reference "
          f"at tau = {taus[-1]:g} s: {check:.2e}")

    # jacketctl at its default step (warm: compiled above).
    _jacketctl_batch(A, B, D, K, force, taus[:2], args)
    best_b = best_s = np.inf
    for _ in range(args.repeat):
        t0 = time.perf_counter()
        res = _jacketctl_batch(A, B, D, K, force, taus, args)
        dense = [r.dense(times) for r in res]
        best_b = min(best_b, time.perf_counter() - t0)
        t0 = time.perf_counter()
        for tau in taus:
            _jacketctl_batch(A, B, D, K, force, [tau], args, n_jobs=1)[0].dense(times)
        best_s = min(best_s, time.perf_counter() - t0)
    err_j = max(_err(X, R) for X, R in zip(dense, refs, strict=True))

    # jacketctl at the coarsest step meeting the target (the counterpart of jitcdde's
    # tolerance search): dt = DEFAULT_DT * 2^(k/2).
    dt_t, err_t, best_t = DEFAULT_DT, err_j, best_b
    for k in range(1, 7):
        dt_try = DEFAULT_DT * 2 ** (k / 2)
        res = _jacketctl_batch(A, B, D, K, force, taus, args, dt=dt_try)
        e = max(_err(r.dense(times), R) for r, R in zip(res, refs, strict=True))
        if e > args.target:
            break
        w = np.inf
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            [r.dense(times) for r in _jacketctl_batch(A, B, D, K, force, taus, args, dt=dt_try)]
            w = min(w, time.perf_counter() - t0)
        dt_t, err_t, best_t = dt_try, e, w

    # jitcdde: tighten until within target.
    tol = args.jitcdde_tol
    tried = []
    while True:
        t0 = time.perf_counter()
        out = [_jitcdde_run(dde, K, float(tau), times, tol) for tau in taus]
        wall = time.perf_counter() - t0
        err_c = max(_err(X, R) for X, R in zip(out, refs, strict=True))
        tried.append((tol, err_c, wall))
        if err_c <= args.target or tol <= 1e-13:
            break
        tol /= 10.0
    for _ in range(args.repeat - 1):
        t0 = time.perf_counter()
        for tau in taus:
            _jitcdde_run(dde, K, float(tau), times, tol)
        wall = min(wall, time.perf_counter() - t0)
    args.jitcdde_tol = tol

    print("\njitcdde tolerance search (all delays):")
    for tl, e, w in tried:
        print(f"  atol = rtol = {tl:.0e}: max error {e:.2e}, {w:.3f} s")
    print(f"\n{'solver':44s} {'max rel. error':>15s} {'warm s':>9s}")
    rows = [
        (f"jitcdde (tol {tol:.0e}, serial)", err_c, wall),
        (f"jacketctl simulate_batch (dt {DEFAULT_DT:g}, n_jobs {args.n_jobs})", err_j, best_b),
        (f"jacketctl serial (dt {DEFAULT_DT:g})", err_j, best_s),
    ]
    rows.append((f"jacketctl simulate_batch (dt {dt_t:.4g}, tuned)", err_t, best_t))
    for name, e, w in rows:
        print(f"{name:44s} {e:15.2e} {w:9.3f}")
    ok = max(err_c, err_j, err_t) <= args.target
    print(f"matched accuracy (both <= {args.target:g}): {'yes' if ok else 'NO'}")
    print(f"warm ratio jitcdde / jacketctl: batch {wall / best_b:.1f}x, serial "
          f"{wall / best_s:.1f}x at the default dt; batch {wall / best_t:.1f}x at the tuned "
          f"dt (target >= 5x)")

    if not args.skip_cold:
        cj = _cold(args, "jitcdde")
        with tempfile.TemporaryDirectory(prefix="numba-cold-") as cache:
            cn = _cold(args, "jacketctl", {"NUMBA_CACHE_DIR": cache})
            # Same empty-then-filled cache: a later process loads the compiled kernel.
            cc = _cold(args, "jacketctl", {"NUMBA_CACHE_DIR": cache})
        print(f"\ncold (fresh process: imports + compile + {args.n_delays} runs):")
        print(f"  jitcdde:   {cj['total']:.2f} s (build + C compile {cj['compile']:.2f} s)")
        print(f"  jacketctl: {cn['total']:.2f} s (imports + numba compile + first run "
              f"{cn['compile']:.2f} s, empty NUMBA_CACHE_DIR)")
        print(f"cold ratio jitcdde / jacketctl: {cj['total'] / cn['total']:.1f}x "
              f"(target >= 2x)")
        print(f"fresh process with numba's on-disk cache filled (every run after the first "
              f"on a machine): jacketctl {cc['total']:.2f} s (imports + cache load + first "
              f"run {cc['compile']:.2f} s); ratio vs jitcdde cold "
              f"{cj['total'] / cc['total']:.1f}x")
    if args.json_out:
        res = {"duration_s": args.duration, "n_delays": args.n_delays,
               "tau_range_s": [args.tau_min, args.tau_max], "force": args.force,
               "accuracy_target": args.target, "matched_accuracy": bool(ok),
               "jitcdde": {"tol": tol, "error": err_c, "warm_s": wall},
               "default": {"dt_s": DEFAULT_DT, "error": err_j, "batch_s": best_b,
                           "serial_s": best_s},
               "tuned": {"dt_s": dt_t, "error": err_t, "batch_s": best_t},
               "ratio_tuned_batch": target(wall / best_t, 5.0, at_most=False),
               "ratio_default_batch": wall / best_b, "ratio_default_serial": wall / best_s,
               "cold": None}
        if not args.skip_cold:
            res["cold"] = {"jitcdde_s": cj["total"], "jitcdde_compile_s": cj["compile"],
                           "jacketctl_s": cn["total"], "jacketctl_compile_s": cn["compile"],
                           "cached_s": cc["total"],
                           "ratio": target(cj["total"] / cn["total"], 2.0, at_most=False),
                           "ratio_cached": cj["total"] / cc["total"]}
        write_json(args.json_out, record("simulate", res, args))
    return 0


if __name__ == "__main__":
    sys.exit(main())
