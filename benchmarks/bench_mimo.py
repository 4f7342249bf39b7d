"""Benchmark: the cost of two actuators against one (issue 14), measured in the same run.

The paper's 2-mode platform with its one TMD (m = 1) against the same structure with a
second TMD of the same mass lower on the jacket (m = 2; ``Platform.from_tmds``), each with
its own SFC gain (LMI (8), ``design_sfc``):

* ``simulate``: 20 runs of ``--duration`` s (default 200 s) at delays in [0, 0.8 x margin],
  harmonic force on mode 1, the default step (warm: the kernel compiled first);
* ``margin``: the exact delay analysis (``delay_analysis``: the Hamiltonian for m = 1, the
  2nm Kronecker matrix and branch-wise Newton for m = 2), best of ``--repeat``;
* ``ddsfc``: the DDSFC design (CCL, SCS) at ``--tau`` (default 0.02 s), best of
  ``--repeat``.

Printed and written (``--json-out FILE``) as seconds per case and the ratio m = 2 / m = 1.
Run by hand from the repository root::

    python benchmarks/bench_mimo.py [--repeat 3] [--json-out benchmarks/results/mimo.json]

No timing is asserted anywhere (the tests do not run this).
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from machine import describe, record, write_json


def _platforms():
    from jacketctl.model.platform import Platform, Tmd
    from jacketctl.model.presets import get_preset

    one = get_preset("paper").platform
    t1 = one.tmds[0]
    t2 = Tmd.tuned(tuple(0.5 * np.asarray(t1.phi)), t1.mT, 1.05 * t1.wT, t1.xiT)
    two = Platform.from_tmds(one.w, one.xi, (t1, t2))
    return {"m1": one, "m2": two}


def _best(fn, repeat: int) -> float:
    best = float("inf")
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t)
    return best


def _measure(P, a) -> dict:
    """The three timings of platform P (s): per simulated run, margin, DDSFC design."""
    from jacketctl.analysis.margin import delay_analysis
    from jacketctl.simulation.kernel import simulate
    from jacketctl.synthesis.ddsfc import design_ddsfc
    from jacketctl.synthesis.sfc import design_sfc

    A, B, D = P.matrices()
    K = design_sfc(P, mu=0.8).gain
    dm = delay_analysis(A, B, K).delay_margin
    taus = np.linspace(0.0, 0.8 * dm, a.runs)
    force = "harmonic:0.5:1.8:1"
    simulate(A, B, D, K, 0.01, duration=1.0, force=force)  # compiled (or loaded) first

    def runs():
        for t in taus:
            simulate(A, B, D, K, float(t), duration=a.duration, force=force)

    return {"actuators": P.n_actuators, "states": P.n_states, "delay_margin_s": dm,
            "simulate_s": _best(runs, a.repeat) / a.runs,
            "margin_s": _best(lambda: delay_analysis(A, B, K), a.repeat),
            "ddsfc_s": _best(lambda: design_ddsfc(P, tau=a.tau, mu=0.8), a.repeat)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=200.0, help="s per simulated run")
    ap.add_argument("--runs", type=int, default=20, help="simulated runs per case")
    ap.add_argument("--tau", type=float, default=0.02, help="DDSFC design delay, s")
    ap.add_argument("--repeat", type=int, default=3, help="best of N")
    ap.add_argument("--json-out", default=None, metavar="FILE")
    a = ap.parse_args()

    print(describe())
    res: dict = {"duration_s": a.duration, "runs": a.runs, "ddsfc_tau_s": a.tau,
                 "repeat": a.repeat, "cases": {}}
    for name, P in _platforms().items():
        res["cases"][name] = _measure(P, a)
    c1, c2 = res["cases"]["m1"], res["cases"]["m2"]
    res["ratios_m2_over_m1"] = {k: c2[k] / c1[k] for k in ("simulate_s", "margin_s", "ddsfc_s")}
    print(f"{'':10s} {'m = 1':>12s} {'m = 2':>12s} {'m2 / m1':>9s}")
    for k, label in (("simulate_s", "simulate"), ("margin_s", "margin"), ("ddsfc_s", "ddsfc")):
        print(f"{label:10s} {c1[k]:12.4g} {c2[k]:12.4g} {res['ratios_m2_over_m1'][k]:9.2f}")
    if a.json_out:
        write_json(a.json_out, record("mimo", res, a))


if __name__ == "__main__":
    main()
