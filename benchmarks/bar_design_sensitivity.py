"""Bar: how much the Clarabel/scipy designs of ``jacketctl delays`` move with the solver.

Run by hand (not a test; a few minutes)::

    python benchmarks/bar_design_sensitivity.py

A proxy for a solver version change, on the ``paper-calibrated`` plant (mu from the preset):

* SFC of LMI (8) and the Wirtinger / Bessel-Legendre designs at the design delay ``delays``
  found (read from this run's bisection): solved by Clarabel and by SCS, a different solver
  altogether; reported: the largest relative gain difference and the exact-margin difference
  (s). Convex problems: an interior-point solution moves at the solver's tolerance.
* margin-optimal (Nelder-Mead, :func:`jacketctl.synthesis.margin_opt.design_margin_optimal`):
  the same search from the SFC gain perturbed by a relative 1e-9 and 1e-6 (alternating
  signs), the shipped DDSFC as the extra start; reported: the exact margin of each result.
  A local search of a nonsmooth function: if tiny perturbations of the start move the result,
  the design is path-dependent like CCL and moves with the solver that made the SFC gain.

Prints one JSON object on stdout.
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def main() -> int:
    sys.path.insert(0, str(ROOT / "src"))
    from jacketctl.analysis.margin import delay_margin
    from jacketctl.io.provenance import library_versions
    from jacketctl.model.presets import get_preset
    from jacketctl.studies.delay_conditions import AMPLITUDE_FACTOR, DESIGN_TOL
    from jacketctl.studies.shipped import load_shipped_ddsfc
    from jacketctl.synthesis.errors import DesignError
    from jacketctl.synthesis.lkf import design_condition, max_certified_delay
    from jacketctl.synthesis.margin_opt import WaveProxy, design_margin_optimal
    from jacketctl.synthesis.sfc import design_sfc

    t0 = time.perf_counter()
    pre = get_preset("paper-calibrated")
    P = pre.platform
    A, B, D = P.matrices()
    mu = pre.mu
    out: dict = {"schema": 1, "versions": dict(library_versions())}

    def compare(K1, K2) -> dict:
        K1, K2 = np.asarray(K1, float), np.asarray(K2, float)
        return {"gain_rel_diff": float(np.max(np.abs(K1 - K2)) / np.max(np.abs(K1))),
                "margin_clarabel_s": delay_margin(A, B, K1),
                "margin_scs_s": delay_margin(A, B, K2)}

    sfc = {s: design_sfc(A, B, D, mu, solver=s).gain for s in ("CLARABEL", "SCS")}
    out["sfc"] = compare(sfc["CLARABEL"], sfc["SCS"])
    for cond in ("wirtinger", "bessel-legendre"):
        r = max_certified_delay(cond, A, B, D, mu, tol=DESIGN_TOL)
        tau = r.max_certified_tau
        row = {"design_tau_s": tau, "bracket_s": list(r.bracket)}
        try:
            ds = design_condition(cond, A, B, D, tau, mu, solver="SCS")
            row |= compare(r.design.gain, ds.gain) | {"scs_certified": bool(ds.certified)}
        except DesignError as e:
            row["scs"] = f"no design: {e}"
        out[cond] = row
    f = pre.wave_force()
    proxy = WaveProxy.from_force(f, P.output_matrix(), f.wave.frequency)
    Kd = load_shipped_ddsfc(A, B, D, mu)["gain"]
    K = np.asarray(sfc["CLARABEL"], float)
    signs = np.array([(-1.0) ** i for i in range(K.size)])
    mo = []
    for eps in (0.0, 1e-9, 1e-6):
        r = design_margin_optimal(A, B, D, K * (1 + eps * signs), proxy,
                                  factor=AMPLITUDE_FACTOR, extra_starts=[Kd])
        mo.append({"start_perturbation": eps, "margin_s": delay_margin(A, B, r.gain),
                   "feasible": bool(r.feasible)})
    out["margin_optimal"] = mo
    out["wall_s"] = time.perf_counter() - t0
    print(json.dumps(out, indent=2, allow_nan=False))
    return 0


if __name__ == "__main__":
    sys.exit(main())
