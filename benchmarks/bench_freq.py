"""Benchmark: the exact-delay frequency response and H-infinity norm (``jacketctl freq``)
against python-control on the delay-free loop, side by side.

Run by hand (not a test)::

    python benchmarks/bench_freq.py [--points 2000] [--repeat 5]

Paper platform, gain ``paper-sfc``. At tau = 0 both compute the same closed-loop FRF
(mode-1 force to the TMD floor), so the agreement is printed with the times:

* ``frf``: ``ClosedLoop.frequency_response`` (one complex solve per frequency, exact in the
  delay) vs ``control.frequency_response`` of ``ClosedLoop.statespace()`` (delay-free only);
* ``hinf``: ``ClosedLoop.hinf_norm`` (fine sweep + local refinement, every channel) vs the
  peak of python-control's FRF on a dense grid of 200 000 points (one channel; what a user
  without slycot's ``linfnorm`` would do), and their relative difference.

The ratios are ours / python-control's (below 1: ours faster). Prints one JSON object.
"""

from __future__ import annotations

import argparse
import json
import time

import control
import numpy as np
from machine import record, write_json

import jacketctl


def _best(fn, repeat: int) -> float:
    ts = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t0)
    return float(min(ts))


def main() -> None:
    ap = argparse.ArgumentParser(description="freq vs python-control")
    ap.add_argument("--points", type=int, default=2000)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--json-out", default=None, metavar="FILE",
                    help="write the results as a benchmark JSON document (benchmarks/machine.py)")
    a = ap.parse_args()
    plat = jacketctl.resolve_platform("paper")
    K = jacketctl.parse_gain("paper-sfc", plat.n_states)
    loop = jacketctl.ClosedLoop(plat, K, 0.0)
    sys_cl = loop.statespace()
    w = np.geomspace(0.1, 100.0, a.points)

    ours = loop.frequency_response(w, outputs=["floors"], inputs=[1]).channels()["floors[0]<-f1"]
    peer = np.asarray(control.frequency_response(sys_cl, w).complex)[0, 0]
    t_ours = _best(lambda: loop.frequency_response(w, outputs=["floors"], inputs=[1]), a.repeat)
    t_peer = _best(lambda: control.frequency_response(sys_cl, w), a.repeat)
    frf = {"points": a.points, "ours_s": t_ours, "python_control_s": t_peer,
           "ratio": t_ours / t_peer,
           "max_rel_difference": float(np.max(np.abs(ours - peer) / np.abs(peer)))}

    dense = np.geomspace(0.1, 100.0, 200_000)
    h = loop.hinf_norm(outputs=["floors"], inputs=[1]).peaks["floors[0]<-f1"]
    peer_peak = float(np.max(np.abs(np.asarray(control.frequency_response(sys_cl, dense)
                                               .magnitude)[0, 0])))
    t_h = _best(lambda: loop.hinf_norm(), a.repeat)
    t_hp = _best(lambda: control.frequency_response(sys_cl, dense), max(1, a.repeat // 2))
    hinf = {"ours_all_channels_s": t_h, "python_control_dense_grid_s": t_hp,
            "ratio": t_h / t_hp, "peak_ours": h.peak_gain, "peak_python_control": peer_peak,
            "rel_difference": (h.peak_gain - peer_peak) / peer_peak}
    # the delay costs nothing extra: the same evaluation at tau = 0.03 s
    t_tau = _best(lambda: loop.with_delay(0.03).frequency_response(w, outputs=["floors"],
                                                                   inputs=[1]), a.repeat)
    print(json.dumps({"versions": {"jacketctl": jacketctl.__version__,
                                   "control": control.__version__, "numpy": np.__version__},
                      "frf": frf, "frf_tau_0.03_s": t_tau, "hinf": hinf}, indent=2))
    if a.json_out:
        write_json(a.json_out, record("freq", {"frf": frf, "frf_tau_0.03_s": t_tau,
                                               "hinf": {**hinf, "dense_points": dense.size}},
                                      a))


if __name__ == "__main__":
    main()
