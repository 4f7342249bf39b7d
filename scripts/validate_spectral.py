"""Validate ``jacketctl spectral`` against a Monte Carlo of the nonlinear time-domain model.

Run by hand (not a test; several minutes on two cores)::

    python scripts/validate_spectral.py [--out docs/results/spectral_validation.json]
                                        [--seeds-max 40] [--quick] [--fractions 0.8]
    python scripts/validate_spectral.py --respectral FILE [--out FILE]

By default the paper preset, gain ``paper-sfc`` (exact delay margin 0.0444 s; ``--preset``,
``--gain`` choose others, ``--seas`` the sea states), four JONSWAP sea
states (peak periods short and long relative to mode 1's 3.46 s, 1.818 rad/s) plus a large-Hs
one, and delays 0, 0.4 and 0.8 x the margin: time-domain runs (the nonlinear self-excited
Morison force of ``IrregularWave``, the sea discretised equal-frequency by
``SeaState.resolving`` for a closed-loop damping ratio 0.02 and the run length), 100 s of
transient dropped, 300 s measured, seeds in batches of 4 until the 95 % confidence
half-width of the mean std of floor 1 and of the control force is <= 2 % (or ``--seeds-max``).
Writes one JSON document: per case the spectral and Monte Carlo std, their ratio, the
half-widths, the seeds used and the times.

``--respectral FILE`` keeps FILE's Monte Carlo results (the time-domain runs, which do not
depend on the spectral code) and recomputes the spectral side, the ratios and the verdicts
with the current code; the document then says so (``"spectral_recomputed"``).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

import numpy as np

from jacketctl import __version__
from jacketctl.analysis.margin import delay_margin
from jacketctl.io.gains import parse_gain
from jacketctl.model.forces import IrregularWave
from jacketctl.model.presets import get_preset, resolve_platform
from jacketctl.model.seas import SeaState
from jacketctl.simulation.kernel import map_on_threads, simulate
from jacketctl.studies.spectral import spectral_analysis

SEAS = [(4.0, 9.0), (4.0, 12.0), (4.0, 5.0), (2.0, 3.5), (8.0, 3.5)]  # (Hs m, Tp s)
FRACTIONS = (0.0, 0.4, 0.8)
T_MEASURE, T_DROP = 300.0, 100.0


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="docs/results/spectral_validation.json")
    ap.add_argument("--seeds-max", type=int, default=40)
    ap.add_argument("--quick", action="store_true", help="two sea states, 0.8 x margin only")
    ap.add_argument("--fractions", default=None,
                    help="delays as fractions of the margin, e.g. 0.8 (default 0,0.4,0.8)")
    ap.add_argument("--preset", default="paper", help="preset name or file (default paper)")
    ap.add_argument("--gain", default="paper-sfc",
                    help="gain: a name, numbers, a gain file or a design JSON (default "
                         "paper-sfc)")
    ap.add_argument("--seas", default=None,
                    help="sea states HS:TP[,HS:TP...] (default the five of the docstring)")
    ap.add_argument("--respectral", default=None, metavar="FILE",
                    help="recompute the spectral side of FILE's cases (Monte Carlo kept)")
    a = ap.parse_args()
    if a.respectral:  # the file's own preset and gain
        doc = json.loads(Path(a.respectral).read_text(encoding="utf-8"))
        a.preset, a.gain = doc["preset"], doc["gain"]
    plat = resolve_platform(a.preset)
    base = get_preset(a.preset).wave_force(plat)
    K = _gain(a.gain, plat.n_states)
    A, B, D = plat.matrices()
    margin = delay_margin(A, B, K)
    # "floor 1": the jacket description's floor 1 (the paper platform's own output is the
    # TMD level), in the time domain and in the spectral analysis (floors="jacket")
    Cf = np.zeros((len(base.jacket.floors), plat.n_states))
    Cf[:, 0 : 2 * plat.n_modes : 2] = base.jacket.floor_matrix()
    if a.respectral:
        return _respectral(a.respectral, a.out, plat, K, base, margin)
    seas = SEAS[:2] if a.quick else SEAS
    if a.seas:
        seas = [tuple(float(v) for v in item.split(":")) for item in a.seas.split(",")]
    fractions = (0.8,) if a.quick else FRACTIONS
    if a.fractions:
        fractions = tuple(float(f) for f in a.fractions.split(","))
    cases = []
    for hs, tp in seas:
        for frac in fractions:
            tau = frac * margin
            sea = SeaState("jonswap", hs, tp)
            t0 = time.perf_counter()
            r = spectral_analysis(plat, K, tau, sea, base, floors="jacket")
            t_spec = time.perf_counter() - t0
            spectral = _spectral_block(r)

            def one(seed, hs=hs, tp=tp, tau=tau):
                s = SeaState("jonswap", hs, tp, seed=seed).resolving(
                    [plat.w[0]], [0.02], T_MEASURE)
                run = simulate(A, B, D, K, tau, duration=T_DROP + T_MEASURE,
                               force=IrregularWave(s, base))
                sel = run.t > T_DROP
                return float((run.x[sel] @ Cf[0]).std()), float(run.u[sel].std())

            t0 = time.perf_counter()
            res: list[tuple[float, float]] = []
            while len(res) < a.seeds_max:
                res += map_on_threads(one, list(range(len(res), len(res) + 4)), -1)
                y = np.array(res)
                hw = 1.96 * y.std(axis=0, ddof=1) / math.sqrt(len(res)) / y.mean(axis=0)
                if np.all(hw <= 0.02):
                    break
            t_mc = time.perf_counter() - t0
            mc = y.mean(axis=0)
            case = {
                "hs_m": hs, "tp_s": tp, "tau_s": tau, "tau_over_margin": frac,
                "spectral": spectral,
                "monte_carlo": {"floor1_std_m": mc[0], "control_std_n": mc[1],
                                "ci95_halfwidth_rel": [float(h) for h in hw],
                                "seeds": len(res)},
                "time_s": {"spectral": t_spec, "monte_carlo": t_mc},
            }
            case.update(_verdict(case))
            cases.append(case)
            print(json.dumps(case), file=sys.stderr, flush=True)
            _write(a.out, margin, cases, a)  # after each case: a partial run keeps its cases
    out = _write(a.out, margin, cases, a)
    print(json.dumps({"out": str(out), "cases": len(cases),
                      "all_within_10pct": all(c["within_10pct"] for c in cases)}))
    return 0


def _spectral_block(r) -> dict:
    return {"floor1_std_m": r.std["floors"][0], "control_std_n": r.std["control"],
            "iterations": r.iterations}


def _verdict(case: dict) -> dict:
    """The ratios Monte Carlo / spectral and whether both are within 10 %."""
    sp, mc = case["spectral"], case["monte_carlo"]
    ratio = {"floor1": mc["floor1_std_m"] / sp["floor1_std_m"],
             "control": mc["control_std_n"] / sp["control_std_n"]}
    return {"ratio_mc_over_spectral": ratio,
            "within_10pct": bool(all(abs(v - 1.0) <= 0.1 for v in ratio.values()))}


def _respectral(src: str, out: str, plat, K, base, margin: float) -> int:
    doc = json.loads(Path(src).read_text(encoding="utf-8"))
    if abs(doc["delay_margin_s"] - margin) > 1e-9 * margin:
        raise SystemExit(f"{src}: delay margin {doc['delay_margin_s']} differs from today's "
                         f"{margin}: a different gain or platform, rerun the Monte Carlo")
    for case in doc["cases"]:
        sea = SeaState("jonswap", case["hs_m"], case["tp_s"])
        t0 = time.perf_counter()
        r = spectral_analysis(plat, K, case["tau_s"], sea, base, floors="jacket")
        case["time_s"]["spectral"] = time.perf_counter() - t0
        case["spectral"] = _spectral_block(r)
        case.update(_verdict(case))
    doc["spectral_recomputed"] = {
        "version": __version__,
        "note": "spectral side recomputed by --respectral; Monte Carlo runs kept from the "
                f"original run (jacketctl {doc['version']})"}
    p = Path(out)
    p.parent.mkdir(parents=True, exist_ok=True)
    p.write_text(json.dumps(doc, indent=2, allow_nan=False) + "\n")
    print(json.dumps({"out": str(p), "cases": len(doc["cases"]),
                      "all_within_10pct": all(c["within_10pct"] for c in doc["cases"])}))
    return 0


def _gain(spec: str, n: int) -> np.ndarray:
    """parse_gain's specs, or the gain of a design JSON (``jacketctl design ... --save``)."""
    if spec.endswith(".json"):
        from jacketctl.io.designfile import load_design

        return np.asarray(load_design(spec)["gain"], dtype=float)
    return parse_gain(spec, n)


def _write(path: str, margin: float, cases: list, a) -> Path:
    doc = {"schema": "jacketctl.spectral_validation/1", "version": __version__,
           "preset": a.preset, "gain": a.gain, "delay_margin_s": margin,
           "sea_discretisation": "equal-frequency, SeaState.resolving(w1, xi 0.02, 300 s)",
           "run": {"drop_s": T_DROP, "measure_s": T_MEASURE}, "cases": cases}
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(doc, indent=2, allow_nan=False) + "\n")
    return out


if __name__ == "__main__":
    sys.exit(main())
