"""Benchmark: DDSFC design by CCL (DPP, built once) vs the loop a user would write.

Run by hand (not a test)::

    python benchmarks/bench_ccl.py [--tau 0.08] [--mu 0.8] [--solver CLARABEL] [--max-iter 500]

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
    p.add_argument("--quick", action="store_true", help="defaults row only (and the user loop)")
    a = p.parse_args(argv)

    import warnings

    import cvxpy

    from jacketctl.analysis.margin import delay_margin
    from jacketctl.model.presets import PRESETS
    from jacketctl.synthesis.ddsfc import design_ddsfc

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
    variants = [("design_ddsfc (defaults: SCS CCL, w=0.6, adaptive)", {})]
    if not a.quick:
        variants += [
            ("  ... test (22) every iteration", {"test_every": 1}),
            ("  ... w = 0 (plain CCL)", {"relax": 0.0}),
            (f"  ... CCL by {a.solver} (cvxpy DPP)", {"ccl_solver": a.solver}),
            ("  ... with eps warm start", {"warm_start": True}),
        ]
    for label, kw in variants:
        t0 = time.perf_counter()
        d = design_ddsfc(A, B, D, a.tau, a.mu, solver=a.solver, max_iter=a.max_iter, **kw)
        wall = time.perf_counter() - t0
        rows.append((label, d.iterations, wall / max(d.iterations + 1, 1), wall, d.certified,
                     d.delay_margin_s))
    if not a.skip_naive:
        it, ts, wall, K, ok = naive(A, B, D, a.tau, a.mu, a.solver, a.max_iter)
        rows.append(("rebuilt every iteration (user loop)", it, wall / (it + 1), wall, ok,
                     delay_margin(A, B, K) if ok else float("nan")))
        print(f"  (user loop: solver time {ts:.2f} s of {wall:.2f} s wall)")

    print(f"{'method':52s} {'iters':>6s} {'s/iter':>8s} {'total s':>8s} {'cert':>5s} "
          f"{'margin s':>9s}")
    for label, it, per, tot, ok, dm in rows:
        print(f"{label:52s} {it:6d} {per:8.3f} {tot:8.2f} {ok!s:>5s} {dm:9.4f}")
    if not a.skip_naive:
        print(f"ratio user loop / design_ddsfc: {rows[-1][3] / rows[0][3]:.2f}x")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
