"""Benchmark: exact delay margin vs grid scan + bisection on the spectral abscissa.

Run by hand (not a test)::

    python benchmarks/bench_margin.py [--n 100] [--seed 0] [--step 0.005] [--tol 1e-6]

Gains are paper-sfc times independent random factors in [low, high] (seeded), kept
only if A + BK is Hurwitz. The baseline is what a user without the crossing-frequency
method would write: step tau by ``--step`` s until the collocation spectral abscissa
becomes >= 0, then bisect that bracket to ``--tol`` s.
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time

import numpy as np

from jacketctl.analysis.margin import delay_margin, spectral_abscissa
from jacketctl.io.gains import NAMED_GAINS
from jacketctl.model.presets import PRESETS


def random_gains(A, B, n, seed, low, high):
    """n stabilising gains: paper-sfc scaled entrywise by U[low, high] factors."""
    rng = np.random.default_rng(seed)
    base = np.array(NAMED_GAINS["paper-sfc"], dtype=float)
    out = []
    while len(out) < n:
        K = base * rng.uniform(low, high, base.size)
        if np.max(np.linalg.eigvals(A + np.outer(B, K)).real) < 0:
            out.append(K)
    return out


def bisection_margin(A, B, K, step, tol, tau_cap):
    """First tau with spectral abscissa >= 0: grid scan then bisection (s); None if none."""
    lo = 0.0
    hi = step
    while spectral_abscissa(A, B, K, hi) < 0:
        lo, hi = hi, hi + step
        if hi > tau_cap:
            return None
    while hi - lo > tol:
        mid = 0.5 * (lo + hi)
        if spectral_abscissa(A, B, K, mid) < 0:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--n", type=int, default=100, help="number of random gains")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--low", type=float, default=0.5, help="smallest scale factor")
    p.add_argument("--high", type=float, default=1.5, help="largest scale factor")
    p.add_argument("--step", type=float, default=0.005, help="baseline grid step (s)")
    p.add_argument("--tol", type=float, default=1e-6, help="baseline bisection width (s)")
    p.add_argument("--tau-cap", type=float, default=2.0, help="baseline scan limit (s)")
    p.add_argument("--repeat", type=int, default=5, help="repeats of the (fast) exact method")
    p.add_argument("--json-out", default=None, metavar="FILE",
                   help="write the results as a benchmark JSON document (benchmarks/machine.py)")
    args = p.parse_args(argv)

    A, B, _ = PRESETS["paper"].platform.matrices()
    gains = random_gains(A, B, args.n, args.seed, args.low, args.high)

    delay_margin(A, B, gains[0])  # warm-up (imports, caches)
    t0 = time.perf_counter()
    for _ in range(args.repeat):
        exact = [delay_margin(A, B, K) for K in gains]
    t_exact = (time.perf_counter() - t0) / args.repeat

    t0 = time.perf_counter()
    base = [bisection_margin(A, B, K, args.step, args.tol, args.tau_cap) for K in gains]
    t_base = time.perf_counter() - t0

    diffs = [
        abs(e - b) for e, b in zip(exact, base, strict=True) if e is not None and b is not None
    ]
    mismatched = sum((e is None) != (b is None) for e, b in zip(exact, base, strict=True))
    finite = [e for e in exact if e is not None]

    print(
        f"machine: {platform.processor() or platform.machine()}, "
        f"{os.cpu_count()} CPUs, Python {platform.python_version()}, numpy {np.__version__}"
    )
    print(
        f"gains: {len(gains)} (paper-sfc x U[{args.low}, {args.high}], seed {args.seed}); "
        f"margins {min(finite):.6f} .. {max(finite):.6f} s"
    )
    print()
    print(f"{'method':<44} {'total (s)':>10} {'per gain (ms)':>14}")
    print(
        f"{'jacketctl.analysis.margin.delay_margin (exact)':<44} {t_exact:>10.4f} "
        f"{1e3 * t_exact / len(gains):>14.3f}"
    )
    label = f"scan {args.step:g} s + bisection to {args.tol:g} s"
    print(f"{label:<44} {t_base:>10.4f} {1e3 * t_base / len(gains):>14.3f}")
    print()
    ratio = t_base / t_exact
    print(f"ratio (baseline / exact): {ratio:.1f}x  (target >= 20x)")
    print(f"max |margin difference|: {max(diffs):.3e} s  (must be <= {args.tol:g} s)")
    if mismatched:
        print(f"gains where only one method found a margin: {mismatched}")
    ok = ratio >= 20 and max(diffs) <= args.tol and not mismatched
    if args.json_out:
        from machine import record, target, write_json

        res = {"gains": len(gains), "scale_range": [args.low, args.high], "seed": args.seed,
               "margin_range_s": [min(finite), max(finite)],
               "exact_s": t_exact, "exact_per_gain_s": t_exact / len(gains),
               "baseline_s": t_base, "baseline_per_gain_s": t_base / len(gains),
               "baseline": {"step_s": args.step, "tol_s": args.tol},
               "ratio": target(ratio, 20.0, at_most=False),
               "max_margin_difference_s": target(max(diffs), args.tol),
               "mismatched": mismatched}
        write_json(args.json_out, record("margin", res, args))
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
