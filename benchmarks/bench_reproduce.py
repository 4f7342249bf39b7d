"""Benchmark: wall time of `jacketctl reproduce` cold and warm (run by hand, not a test).

cold: empty numba cache and empty design cache (compile + SFC design + certified-delay
bisections + all simulations; DDSFC is the shipped design file, re-checked);
warm: the same caches reused (target: under 60 s on a 2-core machine).

    python benchmarks/bench_reproduce.py [--quick] [--no-figures]
"""

from __future__ import annotations

import argparse
import os
import platform
import subprocess
import sys
import tempfile
import time


def _run(args, env, out) -> float:
    cmd = [sys.executable, "-m", "jacketctl", "reproduce", "--out", out, "--json"]
    cmd += ["--quick"] if args.quick else []
    cmd += ["--no-figures"] if args.no_figures else []
    t = time.perf_counter()
    subprocess.run(cmd, env=env, check=True, stdout=subprocess.DEVNULL)
    return time.perf_counter() - t


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--no-figures", action="store_true")
    ap.add_argument("--json-out", default=None, metavar="FILE",
                    help="write the results as a benchmark JSON document (benchmarks/machine.py)")
    args = ap.parse_args(argv)
    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} CPUs, "
          f"{platform.platform()}, Python {platform.python_version()}")
    with tempfile.TemporaryDirectory() as tmp:
        env = dict(os.environ, NUMBA_CACHE_DIR=os.path.join(tmp, "numba"),
                   JACKETCTL_CACHE=os.path.join(tmp, "cache"))
        cold = _run(args, env, os.path.join(tmp, "out1"))
        warm = _run(args, env, os.path.join(tmp, "out2"))
    print(f"reproduce cold (empty numba + design caches): {cold:.1f} s")
    print(f"reproduce warm (caches reused):               {warm:.1f} s  (target < 60 s)")
    print(f"cold / warm: {cold / warm:.2f}x")
    if args.json_out:
        from machine import record, target, write_json

        write_json(args.json_out, record("reproduce", {
            "quick": args.quick, "figures": not args.no_figures, "cold_s": cold,
            "warm_s": target(warm, 60.0), "cold_over_warm": cold / warm}, args))
    return 0


if __name__ == "__main__":
    sys.exit(main())
