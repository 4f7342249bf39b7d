"""Benchmark: first-compile (cold) and cached (warm) start of the compiled simulation code.

Each run is a fresh interpreter (subprocess) on a fresh copy of the package's sources (an
"installed" copy, no ``__pycache__``), with ``JACKETCTL_CACHE`` pointing at a new temporary
directory and ``NUMBA_CACHE_DIR`` unset (a package without jacketctl's numba cache locator
caches next to its sources, numba's default). Scenarios, in this order on one cache:

* ``cold``: empty cache, numba compiles everything;
* ``warm``: the same installed copy again (numba loads what ``cold`` wrote);
* ``reinstall_same_path``: the installed copy deleted and copied anew (new files, new mtimes,
  no ``__pycache__``: ``pip install --force-reinstall``), then the same run;
* ``reinstall_new_path``: a second copy at another path (a new virtual environment).

In each interpreter, timed in this order:

* ``import``: ``jacketctl.simulation.kernel``, ``metrics`` and ``jacketctl.controllers``
  (numba's import);
* ``simulate``: the first :func:`jacketctl.simulation.kernel.simulate` call (state feedback,
  paper model, paper-sfc gain, tau = 0.02 s, harmonic force, 2 s);
* ``measure``: the first :func:`jacketctl.simulation.metrics.measure` of that run (the
  compiled window pass, with the power peak and accelerations as the CLI measures them);
* ``predictor``: the first :func:`jacketctl.controllers.simulate_predictor` call (h = tau =
  0.08 s, same plant and force, 2 s);
* ``controller``: the first :func:`jacketctl.controllers.simulate_controller` call (the same
  gain as a law with a force limit: the kernel's controller/actuator specialisation).

Also: the whole ``jacketctl simulate --json`` process (the CLI's path: simulate + measure),
cold and warm on its own empty cache; and the baseline, jitcdde's cold start on the same
first run in a fresh interpreter (imports, building the DDE, its C compile, the 2 s run).

Each figure is the minimum over ``--repeat`` runs (the machine may be shared); ``--cpu``
reports CPU time instead of wall time (the process's, plus its children's for jitcdde's
compiler and for the CLI process). Run by hand, from the repository root with the sources
on the path::

    PYTHONPATH=src python benchmarks/bench_cold_start.py [--repeat 3]

``--src DIR`` (repeatable) times the package found in each source directory instead (e.g. a
checkout of an older commit, ``git worktree add /tmp/old HEAD~1``), the runs of the
directories interleaved so that a shared machine's load hits them alike; ``--before REV``
adds the package at git revision REV (exported by ``git archive``). The last line printed
is the figures as JSON; ``--json-out FILE`` writes them as a benchmark document.

No timing is asserted anywhere (the tests do not run this).
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time

STAGES = ("import", "simulate", "measure", "predictor", "controller")
# scenario -> what one fresh interpreter does (see the module docstring)
SCENARIOS = ("cold", "warm", "reinstall_same_path", "reinstall_new_path")

_WORKER = r"""
import json, time
clock = time.process_time if CPU else time.perf_counter
t0 = clock()
import numpy as np
from jacketctl.controllers import (ActuatorLimits, PredictorController, simulate_controller,
                                   simulate_predictor, state_feedback)
from jacketctl.io.gains import parse_gain
from jacketctl.model.presets import get_preset
from jacketctl.simulation.kernel import simulate
from jacketctl.simulation.metrics import measure
t1 = clock()
P = get_preset("paper").platform
A, B, D = P.matrices()
K = parse_gain("paper-sfc")
x0 = np.array([0.1, 0.0, 0.01, 0.0, 0.05, 0.0])
force = "harmonic:0.5:1.8:1"
t2 = clock()
r = simulate(A, B, D, K, 0.02, duration=2.0, x0=x0, force=force)
t3 = clock()
measure(r, P.output_matrix(), P.stroke_vector(), None, P.stroke_velocity_vector())
t3m = clock()
simulate_predictor(A, B, D, PredictorController(K, 0.08, A, B), 0.08, duration=2.0, x0=x0,
                   force=force)
t4 = clock()
simulate_controller(A, B, D, state_feedback(K), 0.02, duration=2.0, x0=x0, force=force,
                    limits=ActuatorLimits(force_max=1e5))
t5 = clock()
print(json.dumps({"import": t1 - t0, "simulate": t3 - t2, "measure": t3m - t3,
                  "predictor": t4 - t3m, "controller": t5 - t4}))
"""

# jitcdde's cold start on the same first run (the baseline of the target): build the DDE,
# compile its C module (a compiler subprocess: --cpu counts the children's CPU too), 2 s.
_JITCDDE = r"""
import json, os, sys, time
def clock():
    if not CPU:
        return time.perf_counter()
    t = os.times()
    return t.user + t.system + t.children_user + t.children_system
t0 = clock()
sys.path.insert(0, BENCH_DIR)
import numpy as np
from bench_simulate import _jitcdde_build, _jitcdde_run
from jacketctl.io.gains import parse_gain
from jacketctl.model.forces import parse_force
from jacketctl.model.presets import get_preset
P = get_preset("paper").platform
A, B, D = P.matrices()
K = parse_gain("paper-sfc")
force = parse_force("harmonic:0.5:1.8:1", P.n_modes)
dde = _jitcdde_build(A, B, D, force, 0.02)
_jitcdde_run(dde, K, 0.02, np.linspace(0.01, 2.0, 200), 1e-8)
print(json.dumps({"jitcdde": clock() - t0}))
"""

# the CLI's path: a whole `jacketctl simulate` process (simulate + measure + JSON), timed
# from outside (wall, or the child's CPU from its rusage)
_CLI_ARGS = ["-m", "jacketctl", "simulate", "--gain", "paper-sfc", "--tau", "0.02",
             "--duration", "2", "--force", "harmonic:0.5:1.8:1", "--json"]


def _env(cache: str, src: str | None) -> dict[str, str]:
    """The environment of a run: no user cache settings, ``$JACKETCTL_CACHE`` = ``cache``
    (a package without the locator caches next to its sources, numba's default)."""
    env = {k: v for k, v in os.environ.items() if k not in ("NUMBA_CACHE_DIR", "JACKETCTL_CACHE")}
    env["JACKETCTL_CACHE"] = cache
    if src is not None:
        env["PYTHONPATH"] = os.path.abspath(src)
    return env


def _run_worker(cache: str, src: str | None, cpu: bool) -> dict[str, float]:
    out = subprocess.run([sys.executable, "-c", f"CPU = {cpu}\n" + _WORKER],
                         env=_env(cache, src), capture_output=True, text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def _run_cli(cache: str, src: str | None, cpu: bool) -> float:
    """Wall or CPU seconds of one whole ``jacketctl simulate --json`` process."""
    t0 = time.perf_counter()
    p = subprocess.Popen([sys.executable, *_CLI_ARGS], env=_env(cache, src),
                         stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    _, status, ru = os.wait4(p.pid, 0)
    p.returncode = os.waitstatus_to_exitcode(status)
    if p.returncode != 0:
        raise RuntimeError(f"jacketctl simulate exited {p.returncode}")
    return ru.ru_utime + ru.ru_stime if cpu else time.perf_counter() - t0


def _run_jitcdde(src: str | None, cpu: bool) -> float:
    with tempfile.TemporaryDirectory(prefix="jitcdde-cold-") as cwd:  # its build directory
        env = _env(cwd, src)
        code = f"CPU = {cpu}\nBENCH_DIR = {os.path.dirname(os.path.abspath(__file__))!r}\n"
        out = subprocess.run([sys.executable, "-c", code + _JITCDDE], env=env, cwd=cwd,
                             capture_output=True, text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])["jitcdde"]


def _copy_src(src: str | None, dest: str) -> str:
    """A fresh copy of the package's sources (new files, new mtimes, no __pycache__): a
    reinstall. Returns the directory to put on the path."""
    base = src or os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "src")
    shutil.copytree(os.path.join(base, "jacketctl"), os.path.join(dest, "jacketctl"),
                    copy_function=shutil.copy, ignore=shutil.ignore_patterns("__pycache__"))
    return dest


def _one_round(src: str | None, cpu: bool, res: dict) -> None:
    """One repetition of every scenario for one source directory (appends to ``res``)."""
    with tempfile.TemporaryDirectory(prefix="jacketctl-cold-") as tmp:
        # an installed copy: the numba default writes its cache next to the sources, so
        # every scenario starts from a copy without __pycache__
        inst = _copy_src(src, os.path.join(tmp, "site-a"))
        cache = os.path.join(tmp, "cache")
        os.mkdir(cache)
        for scen in SCENARIOS:
            run_src = inst
            if scen == "reinstall_same_path":  # uninstall (the tree and its __pycache__ go)
                shutil.rmtree(os.path.join(inst, "jacketctl"))
                _copy_src(src, inst)
            elif scen == "reinstall_new_path":  # e.g. a new virtual environment
                run_src = _copy_src(src, os.path.join(tmp, "site-b"))
            for s, v in _run_worker(cache, run_src, cpu).items():
                res[scen][s].append(v)
        with tempfile.TemporaryDirectory(prefix="jacketctl-cli-") as cache2:
            inst2 = _copy_src(src, os.path.join(cache2, "site"))
            c2 = os.path.join(cache2, "cache")
            os.mkdir(c2)
            res["cli"]["cold"].append(_run_cli(c2, inst2, cpu))
            res["cli"]["warm"].append(_run_cli(c2, inst2, cpu))


def _table(res: dict) -> None:
    print(f"{'stage':12s}" + "".join(f" {s[:14]:>14s}" for s in SCENARIOS))
    for st in STAGES:
        print(f"{st:12s}" + "".join(f" {min(res[s][st]):14.2f}" for s in SCENARIOS))
    for label, keys in (("sim+measure", ("simulate", "measure")),
                        ("all (total)", STAGES)):
        vals = []
        for s in SCENARIOS:
            tot = [sum(v) for v in zip(*(res[s][k] for k in keys), strict=True)]
            vals.append(min(tot))
        print(f"{label:12s}" + "".join(f" {v:14.2f}" for v in vals))
    print(f"CLI `jacketctl simulate --json` (whole process): cold {min(res['cli']['cold']):.2f} s, "
          f"warm {min(res['cli']['warm']):.2f} s")
    if res["jitcdde"]:
        j = min(res["jitcdde"])
        c = min(a + b for a, b in zip(res["cold"]["import"], res["cold"]["simulate"],
                                      strict=True))
        print(f"jitcdde cold (imports + build + C compile + the same first run): {j:.2f} s")
        print(f"cold ratio jitcdde / (imports + first simulate): {j / c:.2f}x (target >= 2x); "
              f"jitcdde / CLI process: {j / min(res['cli']['cold']):.2f}x")


def _summary(res: dict) -> dict:
    """The JSON figures (min over the repeats)."""
    out: dict = {s: {st: min(res[s][st]) for st in STAGES} for s in SCENARIOS}
    out["cli"] = {k: min(v) for k, v in res["cli"].items()}
    # the whole first-simulate process: imports + the first simulate (what jitcdde's figure is)
    out["cold_first_simulate_process"] = min(
        a + b for a, b in zip(res["cold"]["import"], res["cold"]["simulate"], strict=True))
    if res["jitcdde"]:
        j = min(res["jitcdde"])
        out["jitcdde_cold"] = j
        out["ratio_jitcdde_over_first_simulate"] = j / out["cold_first_simulate_process"]
        out["ratio_jitcdde_over_cli_process"] = j / out["cli"]["cold"]
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3, help="runs per figure (min is reported)")
    ap.add_argument("--cpu", action="store_true",
                    help="CPU time of the process (time.process_time) instead of wall time: "
                         "steadier on a loaded machine (the compile is single-threaded)")
    ap.add_argument("--src", action="append", default=None, metavar="DIR",
                    help="source directory to time (repeatable; default: the environment's)")
    ap.add_argument("--before", default=None, metavar="REV",
                    help="also time the package at git revision REV (its src/ exported by "
                         "`git archive`), first: before and after in the same run")
    ap.add_argument("--json-out", default=None, metavar="FILE",
                    help="write the figures as a benchmark document (benchmarks/machine.py)")
    args = ap.parse_args(argv)
    srcs: list = list(args.src or [None])
    labels: dict = {}
    keep = None
    if args.before:
        keep = tempfile.TemporaryDirectory(prefix="jacketctl-before-")
        archive = subprocess.run(["git", "archive", args.before, "src"], capture_output=True,
                                 check=True).stdout
        subprocess.run(["tar", "-x", "-C", keep.name], input=archive, check=True)
        srcs.insert(0, os.path.join(keep.name, "src"))
        labels[srcs[0]] = args.before
    res = {d: {**{sc: {s: [] for s in STAGES} for sc in SCENARIOS},
               "cli": {"cold": [], "warm": []}, "jitcdde": []} for d in srcs}
    start = time.perf_counter()
    for _ in range(args.repeat):
        for d in srcs:
            _one_round(d, args.cpu, res[d])
        j = _run_jitcdde(srcs[0], args.cpu)  # the baseline, the same for every source
        for d in srcs:
            res[d]["jitcdde"].append(j)
    print(f"python {sys.version.split()[0]}, {os.cpu_count()} cpus, min of {args.repeat} runs "
          f"({time.perf_counter() - start:.0f} s in all), {'CPU' if args.cpu else 'wall'} "
          f"time")
    for d in srcs:
        if d is not None:
            print(f"\n{d}:")
        _table(res[d])
    summary = {"clock": "cpu" if args.cpu else "wall", "repeat": args.repeat,
               "sources": {labels.get(d, d or "default"): _summary(res[d]) for d in srcs}}
    print(json.dumps({"schema": "jacketctl.bench.cold_start", "version": 1, **summary},
                     allow_nan=False))
    if args.json_out:
        from machine import record, target, write_json

        after = summary["sources"][labels.get(srcs[-1], srcs[-1] or "default")]
        if "ratio_jitcdde_over_first_simulate" in after:
            summary["cold_target"] = target(after["ratio_jitcdde_over_first_simulate"], 2.0,
                                            at_most=False)
        write_json(args.json_out, record("cold_start", summary, args))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
