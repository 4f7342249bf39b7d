"""``jacketctl warmup``: compile the simulation code ahead (once per installation).

The compiled functions (the simulation kernel's specialisations, the window statistics)
compile on their first use in a fresh environment and are cached outside the package
(:mod:`jacketctl.io.numbacache`); this command runs each once on a tiny problem, so the
first real command starts at the cached speed. Run again, it only loads the cache.
"""

from __future__ import annotations

import sys
import time
import warnings
from typing import Any

from ..io import compilenotice


def add_parser(sub: Any) -> None:
    """``jacketctl warmup``: its options."""
    p = sub.add_parser("warmup", help="compile the simulation code ahead (once per "
                       "installation: later commands load it from the cache)")
    p.add_argument("--json", action="store_true", help="print strict JSON with stable keys")


def _tasks():
    """(name, run, dispatcher): each compiled entry point the commands use, on a tiny run of
    the paper model."""
    import numpy as np

    from ..controllers import (
        ActuatorLimits,
        PredictorController,
        simulate_controller,
        simulate_predictor,
        state_feedback,
    )
    from ..io.gains import parse_gain
    from ..model.presets import force_from_spec, get_preset
    from ..simulation import kernel, window_pass
    from ..simulation.metrics import measure, window_statistics

    preset = get_preset("paper")
    P = preset.platform
    A, B, D = P.matrices()
    K = parse_gain("paper-sfc")
    x0 = np.zeros(A.shape[0])
    x0[0] = 0.01
    force = "harmonic:0.5:1.8:1"
    run = {}

    def plain():
        run["r"] = kernel.simulate(A, B, D, K, 0.02, duration=0.5, x0=x0, force=force)

    def surface():
        with warnings.catch_warnings():  # the paper's steep wave: no steepness warning here
            warnings.simplefilter("ignore")
            f = force_from_spec("wave:kinematics_above_swl=wheeler", P, preset)
        kernel.simulate(A, B, D, K, 0.02, duration=0.5, force=f)

    def controller():
        simulate_controller(A, B, D, state_feedback(K), 0.02, duration=0.5, x0=x0,
                            force=force, limits=ActuatorLimits(force_max=1e5))

    def predictor():
        simulate_predictor(A, B, D, PredictorController(K, 0.04, A, B), 0.04, duration=0.5,
                           x0=x0, force=force)

    C, s, sv = P.output_matrix(), P.stroke_vector(), P.stroke_velocity_vector()
    ck = kernel.compiled_kernel
    return [
        ("simulation kernel (state feedback)", plain, ck),
        ("simulation kernel (surface wave force)", surface, ck),
        ("simulation kernel (controller, actuator limits)", controller, ck),
        ("simulation kernel (predictor)", predictor, ck),
        ("window statistics (measure)", lambda: measure(run["r"], C, s, None, sv),
         window_pass.compiled_window_pass),
        ("response statistics (sweeps, spectral)",
         lambda: window_statistics(run["r"], C, s, None, sv), window_pass.compiled_sample_stats),
    ]


def cmd_warmup(args) -> dict[str, Any]:
    """Run ``jacketctl warmup``."""
    was = compilenotice.enabled()
    compilenotice.disable()  # this command reports each step itself
    steps = []
    start = time.perf_counter()
    try:
        for name, fn, disp in _tasks():
            misses = sum(disp.stats.cache_misses.values())
            print(f"jacketctl: warmup: {name}...", file=sys.stderr, flush=True)
            t0 = time.perf_counter()
            fn()
            steps.append({"name": name, "seconds": time.perf_counter() - t0,
                          "compiled": sum(disp.stats.cache_misses.values()) > misses})
    finally:
        if was:
            compilenotice.enable()
    paths = sorted({str(d.stats.cache_path) for _, _, d in _tasks()})
    payload = {"cache_paths": paths, "steps": steps, "compiled": sum(s["compiled"] for s in steps),
               "seconds": time.perf_counter() - start}
    if not args.json:
        for s in steps:
            how = "compiled" if s["compiled"] else "cached"
            print(f"{s['name']:48s} {how:8s} {s['seconds']:6.2f} s")
        print(f"total {payload['seconds']:.2f} s, {payload['compiled']} compiled; cached in "
              + ", ".join(paths))
    return payload
