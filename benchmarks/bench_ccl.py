"""Benchmark: DDSFC design by CCL (DPP, built once) vs the loop a user would write.

Run by hand (not a test)::

    python benchmarks/bench_ccl.py [--tau 0.08] [--mu 0.8] [--solver CLARABEL] [--max-iter 500]
        [--quick] [--skip-naive] [--max-tau] [--json-out FILE]

Every design method of ``design_ddsfc`` (``METHODS``: the paper's CCL ``"ccl"``, the default,
and ``"eps-start"``) is timed in the same run as the naive loop, and the ratios printed against
the issue-13 target (<= 0.5 s and >= 60x the naive loop). Every row's gain is re-checked here by
the numpy check of (22) and its exact delay margin (column ``cert``). ``--max-tau`` also times
the bisection ``max_certified_delay`` per method. Timings on a shared machine are indicative.

Both run the CCL of Proposition 3 ((26), (27), (30), objective (29) linearised at the previous
iterate) from the convex relaxation's point (linearisation point = I), and stop on the same test
(the (22) fixed-K LMI on K = Kb Pb^-1, solved by ``--solver``, verdict by the numpy check). The
baseline rebuilds both cvxpy problems every iteration, in the original (unscaled) coordinates,
as written from the paper, with ``--solver`` for every solve. ``design_ddsfc`` (defaults) runs
the CCL steps in one warm-started SCS workspace (only c updated), over-relaxes the linearisation
point (w = 0.6), and runs the (22) test (phase-I form, ``--solver``) where the trend of its value
predicts success; the other rows switch those off one at a time.
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time

import numpy as np


def naive(A, B, D, tau, mu, solver, max_iter):
    """The straightforward loop: new cp.Problem objects every iteration."""
    import cvxpy as cp

    from jacketctl.synthesis.certificates import check_ddsfc

    n, N = D.shape
    I, Z = np.eye(n), np.zeros
    Bc = B.reshape(n, 1)
    lin = [I] * 6
    t_solve, t0 = 0.0, time.perf_counter()
    for it in range(max_iter + 1):
        Pb, Qb, Rb, S, Sb, Lb, Mb = (cp.Variable((n, n), symmetric=True) for _ in range(7))
        Kb = cp.Variable((1, n))
        BK = Bc @ Kb
        M = cp.bmat([
            [A @ Pb + Pb @ A.T + Qb - Rb, BK + Rb, D, tau * Pb @ A.T, mu * Pb],
            [(BK + Rb).T, -Qb - Rb, Z((n, N)), tau * BK.T, Z((n, n))],
            [D.T, Z((N, n)), -np.eye(N), tau * D.T, Z((N, n))],
            [tau * A @ Pb, tau * BK, tau * D, -S, Z((n, n))],
            [mu * Pb, Z((n, n)), Z((n, N)), Z((n, n)), -I],
        ])
        cons = [0.5 * (M + M.T) << -1e-6 * np.eye(M.shape[0]), Qb >> 1e-6 * I,
                Rb >> 1e-6 * I, S >> 1e-6 * I, cp.bmat([[Sb, Lb], [Lb, Mb]]) >> 0,
                cp.bmat([[Sb, I], [I, S]]) >> 0, cp.bmat([[Lb, I], [I, Pb]]) >> 0,
                cp.bmat([[Mb, I], [I, Rb]]) >> 0]
        pS, pSb, pP, pL, pR, pM = lin
        obj = cp.trace(pSb @ S + pS @ Sb + pL @ Pb + pP @ Lb + pM @ Rb + pR @ Mb)
        prob = cp.Problem(cp.Minimize(obj), cons)
        prob.solve(solver=solver)
        t_solve += prob.solver_stats.solve_time or 0.0
        K = np.linalg.solve(Pb.value.T, Kb.value.ravel())
        # Same stopping test: (22) in (P, Q, R) with K fixed, then the numpy check.
        P, Q, R = (cp.Variable((n, n), symmetric=True) for _ in range(3))
        BKo = Bc @ K.reshape(1, n)
        M22 = cp.bmat([
            [P @ A + A.T @ P + Q - R, P @ BKo + R, P @ D, tau * A.T @ R, mu * I],
            [(P @ BKo + R).T, -Q - R, Z((n, N)), tau * BKo.T @ R, Z((n, n))],
            [(P @ D).T, Z((N, n)), -np.eye(N), tau * D.T @ R, Z((N, n))],
            [tau * R @ A, tau * R @ BKo, tau * R @ D, -R, Z((n, n))],
            [mu * I, Z((n, n)), Z((n, N)), Z((n, n)), -I],
        ])
        p22 = cp.Problem(cp.Minimize(0), [0.5 * (M22 + M22.T) << -1e-6 * np.eye(M22.shape[0]),
                                          P >> 1e-6 * I, Q >> 1e-6 * I, R >> 1e-6 * I])
        try:
            p22.solve(solver=solver)
            t_solve += p22.solver_stats.solve_time or 0.0
            ok = P.value is not None and check_ddsfc(A, B, D, K, P.value, Q.value, R.value,
                                                     tau, mu).certified
        except cp.SolverError:
            ok = False
        if ok:
            return it, t_solve, time.perf_counter() - t0, K, True
        lin = [0.5 * (v.value + v.value.T) for v in (S, Sb, Pb, Lb, Rb, Mb)]
    return max_iter, t_solve, time.perf_counter() - t0, K, False


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--tau", type=float, default=0.08)
    p.add_argument("--mu", type=float, default=0.8)
    p.add_argument("--solver", default="CLARABEL")
    p.add_argument("--max-iter", type=int, default=500)
    p.add_argument("--skip-naive", action="store_true", help="only time design_ddsfc")
    p.add_argument("--quick", action="store_true",
                   help="one row per method only (and the user loop)")
    p.add_argument("--max-tau", action="store_true",
                   help="also time max_certified_delay (bisection) per method")
    p.add_argument("--json-out", default=None, metavar="FILE",
                   help="write the results as a benchmark JSON document (benchmarks/machine.py)")
    a = p.parse_args(argv)

    import warnings

    import cvxpy

    from jacketctl.analysis.margin import delay_margin
    from jacketctl.model.presets import PRESETS
    from jacketctl.synthesis.certificates import check_ddsfc
    from jacketctl.synthesis.ddsfc import METHODS, design_ddsfc, max_certified_delay

    warnings.filterwarnings("ignore", message="Solution may be inaccurate")
    A, B, D = PRESETS["paper"].platform.matrices()
    import scs

    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(f"machine: {platform.machine()} {platform.processor() or ''} cpus={os.cpu_count()} "
          f"load(1 min)={load:.2f} python {sys.version.split()[0]} cvxpy {cvxpy.__version__} "
          f"scs {scs.__version__} solver {a.solver}")
    print(f"DDSFC at tau = {a.tau:g} s, mu = {a.mu:g}")

    # Untimed warm-up: the first cvxpy/Clarabel/SCS call in a process pays one-off set-up
    # (~0.5 s measured), like imports; both methods are timed after it.
    design_ddsfc(A, B, D, 0.03, a.mu, solver=a.solver)
    print("  (one untimed warm-up design at tau = 0.03 s first)")
    rows = []
    variants = [(f"design_ddsfc method={m!r}" + (" (default: SCS CCL, w=0.6)"
                                                  if m == "ccl" else ""), {"method": m})
                for m in METHODS]
    if not a.quick:
        variants += [
            ("  ... ccl, test (22) every iteration", {"test_every": 1}),
            ("  ... ccl, w = 0 (plain CCL)", {"relax": 0.0}),
            (f"  ... ccl, CCL by {a.solver} (cvxpy DPP)", {"ccl_solver": a.solver}),
        ]
    for label, kw in variants:
        t0 = time.perf_counter()
        d = design_ddsfc(A, B, D, a.tau, a.mu, solver=a.solver, max_iter=a.max_iter, **kw)
        wall = time.perf_counter() - t0
        # Re-checked here, independently of the design's own verdict.
        ok = check_ddsfc(A, B, D, d.gain, d.P, d.Q, d.R, a.tau, a.mu).certified
        dm = delay_margin(A, B, d.gain)
        ok = ok and (dm is None or dm >= a.tau)
        rows.append({"label": label, "method": kw.get("method", "ccl") if len(kw) == 1
                     and "method" in kw else None, "iterations": d.iterations,
                     "s_per_iter": wall / max(d.iterations + 1, 1), "wall_s": wall,
                     "certified": bool(ok), "delay_margin_s": dm, "proved_by": d.proved_by,
                     "options": kw})
    naive_row = None
    if not a.skip_naive:
        it, ts, wall, K, ok = naive(A, B, D, a.tau, a.mu, a.solver, a.max_iter)
        naive_row = {"label": "rebuilt every iteration (user loop)", "method": None,
                     "iterations": it, "s_per_iter": wall / (it + 1), "wall_s": wall,
                     "certified": bool(ok), "delay_margin_s": delay_margin(A, B, K) if ok
                     else None, "proved_by": "(22) fixed-K LMI", "solver_s": ts,
                     "options": None}
        rows.append(naive_row)
        print(f"  (user loop: solver time {ts:.2f} s of {wall:.2f} s wall)")

    print(f"{'method':52s} {'iters':>6s} {'s/iter':>8s} {'total s':>8s} {'cert':>5s} "
          f"{'margin s':>9s}")
    for r in rows:
        dm = r["delay_margin_s"]
        print(f"{r['label']:52s} {r['iterations']:6d} {r['s_per_iter']:8.3f} "
              f"{r['wall_s']:8.2f} {r['certified']!s:>5s} "
              f"{'none' if dm is None else f'{dm:.4f}':>9s}")
    by_method = {r["method"]: r for r in rows if r["method"] is not None}
    ccl_s = by_method["ccl"]["wall_s"]
    targets = {}
    for m, r in by_method.items():
        t = {"wall_s": r["wall_s"], "certified": r["certified"],
             "ratio_to_ccl": ccl_s / r["wall_s"], "target_s": 0.5,
             "meets_time_target": r["certified"] and r["wall_s"] <= 0.5}
        line = (f"method {m!r}: {r['wall_s']:.3f} s (target <= 0.5 s: "
                f"{'met' if t['meets_time_target'] else 'MISSED by %.3f s' % (r['wall_s'] - 0.5)})"
                f", ccl / {m} = {t['ratio_to_ccl']:.2f}x")
        if naive_row is not None:
            t["naive_over_method"] = naive_row["wall_s"] / r["wall_s"]
            t["meets_ratio_target"] = r["certified"] and t["naive_over_method"] >= 60
            line += (f", user loop / {m} = {t['naive_over_method']:.1f}x (target >= 60x: "
                     f"{'met' if t['meets_ratio_target'] else 'MISSED'})")
        targets[m] = t
        print(line)
    max_tau = {}
    if a.max_tau:
        for m in METHODS:
            t0 = time.perf_counter()
            r = max_certified_delay(A, B, D, a.mu, solver=a.solver, method=m)
            wall = time.perf_counter() - t0
            max_tau[m] = {"wall_s": wall, "max_certified_tau_s": r.max_certified_tau,
                          "attempts": len(r.designs)}
            print(f"--max-tau method {m!r}: {r.max_certified_tau:.6g} s in {wall:.2f} s "
                  f"({len(r.designs)} attempts)")
        for m in max_tau:
            max_tau[m]["ratio_to_ccl"] = max_tau["ccl"]["wall_s"] / max_tau[m]["wall_s"]
            print(f"--max-tau ccl / {m} = {max_tau[m]['ratio_to_ccl']:.2f}x")
    if a.json_out:
        from machine import record, target, write_json

        for m, t in targets.items():  # an uncertified design meets no target
            cert = by_method[m]["certified"]
            t["time_target"] = target(t["wall_s"], 0.5)
            t["time_target"]["met"] = bool(cert and t["time_target"]["met"])
            if "naive_over_method" in t:
                t["ratio_target"] = target(t["naive_over_method"], 60.0, at_most=False)
                t["ratio_target"]["met"] = bool(cert and t["ratio_target"]["met"])
        res = {"tau_s": a.tau, "mu": a.mu, "solver": a.solver,
               "load_1min": load if load == load else None, "rows": rows,
               "targets": targets, "max_tau": max_tau or None}
        write_json(a.json_out, record("ccl", res, a))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
