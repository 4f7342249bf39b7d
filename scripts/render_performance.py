"""README's performance section, rendered from the benchmark documents in ``benchmarks/results/``.

Every benchmark of ``benchmarks/`` writes, with ``--json-out FILE``, one document of
``benchmarks/machine.py`` (schema ``jacketctl.benchmark``, version 1). The committed ones live
in ``benchmarks/results/<name>.json``; :data:`COMMANDS` holds the exact command that writes
each of them (``benchmarks/README.md`` lists them, rendered from here too).

:data:`BLOCKS` is the registry: README block name -> :class:`PerfBlock` (the documents it
reads and its renderer). A renderer gets ``{name: document}`` of the documents that exist
and returns Markdown; every number it prints comes from them (the prose around them, and the
fixed sentence saying why a target is missed, are text). To add a benchmark::

    COMMANDS["cluster"] = ("python benchmarks/bench_cluster.py ... "
                           "--json-out benchmarks/results/cluster.json")

    @register("perf-cluster", "cluster")
    def render_cluster(docs):
        r = docs["cluster"]["results"]
        return f"... {r['wall_s']:.1f} s ..." + run_lines(docs)

and put ``<!-- perf-cluster:begin -->`` / ``<!-- perf-cluster:end -->`` in README.md, then
run ``python scripts/render_readme.py``. A block whose documents are all missing renders a
line saying the benchmark has no recorded run; a block with some missing says which.
"""

from __future__ import annotations

import json
import shlex
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
RESULTS_DIR = ROOT / "benchmarks" / "results"
BENCH_README = ROOT / "benchmarks" / "README.md"
SCHEMA, VERSION = "jacketctl.benchmark", 1

_OUT = "--json-out benchmarks/results/"
#: document name -> the full command whose run README shows (run from the repository root).
COMMANDS: dict[str, str] = {
    "simulate": f"python benchmarks/bench_simulate.py {_OUT}simulate.json",
    "cold_start": f"python benchmarks/bench_cold_start.py --cpu --before 0951d72 "
                  f"{_OUT}cold_start.json",
    "spectral": f"python benchmarks/bench_spectral.py {_OUT}spectral.json",
    "freq": f"python benchmarks/bench_freq.py {_OUT}freq.json",
    "margin": f"python benchmarks/bench_margin.py {_OUT}margin.json",
    "ccl": f"python benchmarks/bench_ccl.py --tau 0.08 --max-tau {_OUT}ccl.json",
    "ccl_tau005": f"python benchmarks/bench_ccl.py --tau 0.05 --quick --skip-naive "
                  f"{_OUT}ccl_tau005.json",
    "threads": f"python benchmarks/bench_threads.py --duration 200 {_OUT}threads.json",
    "threads_20s": f"python benchmarks/bench_threads.py --duration 20 {_OUT}threads_20s.json",
    "threads_2s": f"python benchmarks/bench_threads.py --duration 2 {_OUT}threads_2s.json",
    "sweep": f"python benchmarks/bench_sweep.py --n 1000 --per-case 0 --spectral-cases 0 "
             f"{_OUT}sweep.json",
    "sweep_spectral": f"python benchmarks/bench_sweep.py --no-throughput --spectral-cases 16 "
                      f"--per-case 0 {_OUT}sweep_spectral.json",
    "sweep_per_case": f"python benchmarks/bench_sweep.py --per-case-only --per-case 24 "
                      f"{_OUT}sweep_per_case.json",
    "reproduce": f"python benchmarks/bench_reproduce.py {_OUT}reproduce.json",
    "cluster": f"python benchmarks/bench_cluster.py --n 10000 {_OUT}cluster.json",
    "memory": f"python benchmarks/bench_memory.py --before 0951d72 --src src {_OUT}memory.json",
    "mimo": f"python benchmarks/bench_mimo.py {_OUT}mimo.json",
}

Docs = dict[str, dict[str, Any]]


@dataclass(frozen=True)
class PerfBlock:
    """A README block: the documents it reads (names in ``benchmarks/results``), its renderer."""

    sources: tuple[str, ...]
    render: Callable[[Docs], str]


#: README block name -> :class:`PerfBlock`, in README order.
BLOCKS: dict[str, PerfBlock] = {}


def register(block: str, *sources: str) -> Callable[[Callable[[Docs], str]], Callable[[Docs], str]]:
    """Decorator: register ``fn(docs) -> str`` as the renderer of README block ``block``,
    reading the documents ``sources`` (``benchmarks/results/<source>.json``)."""
    def deco(fn: Callable[[Docs], str]) -> Callable[[Docs], str]:
        BLOCKS[block] = PerfBlock(tuple(sources), fn)
        return fn
    return deco


def load(name: str, results_dir: Path = RESULTS_DIR) -> dict[str, Any] | None:
    """The document ``results_dir/<name>.json``, or ``None`` when there is none."""
    p = Path(results_dir) / f"{name}.json"
    if not p.is_file():
        return None
    return json.loads(p.read_text(encoding="utf-8"))


def render_block(block: str, results_dir: Path = RESULTS_DIR) -> str:
    """The Markdown of README block ``block`` (without its markers)."""
    b = BLOCKS[block]
    docs = {s: d for s in b.sources if (d := load(s, results_dir)) is not None}
    missing = [s for s in b.sources if s not in docs]
    note = "\n\n".join(f"_`{COMMANDS.get(s, s)}`: no recorded run "
                       f"(`benchmarks/results/{s}.json` is missing)._" for s in missing)
    if not docs:
        return note
    text = b.render(docs)
    return text + ("\n\n" + note if note else "")


def render_blocks(results_dir: Path = RESULTS_DIR) -> dict[str, str]:
    """Every block rendered: ``perf-machine`` (:func:`render_machine`) and those of
    :data:`BLOCKS`, block name -> Markdown."""
    return {"perf-machine": render_machine(results_dir),
            **{name: render_block(name, results_dir) for name in BLOCKS}}


# ------------------------------------------------------------------------------ helpers
def verdict(t: dict[str, Any] | None, fmt: str = ".2f", unit: str = "") -> str:
    """``t`` (a target entry of ``machine.target``) as "target >= 60x: missed by 41x, ..."."""
    if not t or t.get("value") is None or t.get("met") is None:
        return "not measured"
    v, g, sense = t["value"], t["target"], t["sense"]
    head = f"target {sense} {g:g}{unit}"
    if t["met"]:
        return f"{head}: met"
    if sense == "<=":
        return f"{head}: **missed** by {v - g:{fmt}}{unit} ({v / g:.2f}x the target)"
    return f"{head}: **missed** by {g - v:{fmt}}{unit} ({100 * v / g:.0f} % of the target)"


def missed(t: dict[str, Any] | None) -> bool:
    """Whether target entry ``t`` was measured and missed."""
    return bool(t) and t.get("met") is False


def is_full_run(name: str, doc: dict[str, Any]) -> bool:
    """Whether ``doc`` was written by exactly :data:`COMMANDS` ``[name]``."""
    cmd = COMMANDS.get(name)
    if cmd is None:
        return False
    words = shlex.split(cmd)[1:]
    return [Path(words[0]).name, *words[1:]] == list(doc.get("argv", []))


def run_lines(docs: Docs) -> str:
    """One italic line per document: its command and date; a quick run says so."""
    out = []
    for name, d in docs.items():
        argv = d.get("argv") or ["?"]
        cmd = "python benchmarks/" + " ".join(shlex.quote(a) for a in argv)
        line = f"_Run {d.get('finished_utc', '?')}: `{cmd}`"
        if not is_full_run(name, d):
            line += (f" — **not the full command** (`{COMMANDS.get(name, '?')}`): indicative "
                     "of the pipeline only, not the numbers to quote")
        out.append(line + "._")
    return "\n\n" + "  \n".join(out)


def _ms(x: float) -> str:
    return f"{1e3 * x:.3g} ms"


def _t(x: float) -> str:
    """A time (s) to 3 significant digits: 1.85 s, 4.2 ms."""
    return f"{x:.3g} s" if x >= 0.1 else _ms(x)


def _yes(x: Any) -> str:
    return "yes" if x else "**NO**"


# ------------------------------------------------------------------------------ blocks
_VERSIONS = (("numpy", "numpy"), ("scipy", "scipy"), ("numba", "numba"), ("jitcdde", "jitcdde"),
             ("cvxpy", "cvxpy"), ("scs", "SCS"), ("clarabel", "Clarabel"),
             ("control", "python-control"), ("dask", "Dask"), ("pyarrow", "pyarrow"))


def machine_line(d: dict[str, Any]) -> str:
    """The machine and library versions of document ``d``, one line."""
    m, v = d.get("machine") or {}, d.get("versions") or {}
    libs = ", ".join(f"{label} {v[k]}" for k, label in _VERSIONS if v.get(k))
    return (f"{m.get('cpu', '?')}, {m.get('logical_cpus', '?')} logical CPUs, "
            f"{m.get('platform', '?')}, Python {m.get('python', '?')}; {libs}")


def render_machine(results_dir: Path = RESULTS_DIR) -> str:
    """The machine line(s) of every committed document (grouped when they agree)."""
    groups: dict[str, list[str]] = {}
    dates = []
    for p in sorted(Path(results_dir).glob("*.json")):
        d = json.loads(p.read_text(encoding="utf-8"))
        groups.setdefault(machine_line(d), []).append(p.stem)
        dates.append(d.get("finished_utc", "?"))
    if not groups:
        return "_No benchmark has a recorded run (`benchmarks/results/` is empty)._"
    span = f"{min(dates)} to {max(dates)}"
    if len(groups) == 1:
        return f"Last runs ({span}): {next(iter(groups))}."
    return f"Last runs ({span}):\n\n" + "\n".join(
        f"- {line}: {', '.join(names)}" for line, names in groups.items())


@register("perf-simulate", "simulate")
def render_simulate(docs: Docs) -> str:
    """bench_simulate: warm and cold, jitcdde vs jacketctl."""
    r = docs["simulate"]["results"]
    j, de, tu, cold = r["jitcdde"], r["default"], r["tuned"], r.get("cold")
    lo, hi = r["tau_range_s"]
    t = r["ratio_tuned_batch"]
    same = "both solvers within" if r["matched_accuracy"] else "**not** both solvers within"
    rows = [
        f"`python benchmarks/bench_simulate.py` — the closed loop with paper-sfc, "
        f"{r['duration_s']:g} s, {r['n_delays']} delays in [{lo:g}, {hi:g}] s, force "
        f"`{r['force']}`, {same} {r['accuracy_target']:g} relative of a tight reference "
        f"(jitcdde tightened to atol = rtol = {j['tol']:.0e} to get there):",
        "",
        "| case | jitcdde | jacketctl | ratio | target |",
        "|---|---|---|---|---|",
        f"| warm, matched accuracy: coarsest dt meeting {r['accuracy_target']:g} "
        f"({tu['dt_s']:.4f} s, error {tu['error']:.1e}), batch | {_t(j['warm_s'])} | "
        f"{_t(tu['batch_s'])} | {t['value']:.1f}x | {verdict(t, '.1f', 'x')} |",
        f"| warm, default dt {de['dt_s']:g} s (error {de['error']:.1e}, "
        f"{j['error'] / de['error']:.0f}x tighter than jitcdde's), batch | {_t(j['warm_s'])} "
        f"| {_t(de['batch_s'])} | {r['ratio_default_batch']:.1f}x | |",
        f"| warm, default dt, serial | {_t(j['warm_s'])} | {_t(de['serial_s'])} | "
        f"{r['ratio_default_serial']:.1f}x | |",
    ]
    if cold:
        c = cold["ratio"]
        rows += [
            f"| cold: fresh process, compile included (empty numba cache) | "
            f"{_t(cold['jitcdde_s'])} | {_t(cold['jacketctl_s'])} | {c['value']:.1f}x | "
            f"{verdict(c, '.1f', 'x')} |",
            f"| fresh process, numba's on-disk cache filled | {_t(cold['jitcdde_s'])} | "
            f"{_t(cold['cached_s'])} | {cold['ratio_cached']:.1f}x | |",
        ]
        if missed(c):
            rows += ["", (
                f"The cold target is missed: in the fresh process, imports, numba's first "
                f"compile of the kernel and the first run take {cold['jacketctl_compile_s']:.2f}"
                f" s (the compile is mostly type inference; plain state feedback compiles a "
                f"specialisation with the controller and actuator branches pruned, but the "
                f"kernel also carries time-varying delays and three force kinds), while "
                f"jitcdde's build and C compile take {cold['jitcdde_compile_s']:.2f} s. The "
                f"compile happens once per machine: with numba's on-disk cache filled a fresh "
                f"process takes {_t(cold['cached_s'])} in all.")]
    else:
        rows += ["", "(cold start not measured: `--skip-cold`)"]
    return "\n".join(rows) + run_lines(docs)


@register("perf-cold-start", "cold_start")
def render_cold_start(docs: Docs) -> str:
    """bench_cold_start: first compile, cached start, reinstalls, the CLI process, jitcdde."""
    r = docs["cold_start"]["results"]
    srcs = r["sources"]
    out = [f"`python benchmarks/bench_cold_start.py` — fresh interpreters on a fresh copy of "
           f"the package, empty cache ({r['clock']} time, min of {r['repeat']}; a version "
           f"label is a git revision timed in the same run):", "",
           "| version | first `simulate` | first `measure` | `jacketctl simulate` process, "
           "cold / warm | first `simulate` after a reinstall (same path / new path) | "
           "imports + first `simulate` | jitcdde cold, same first run | jitcdde / ours |",
           "|---|---|---|---|---|---|---|---|"]
    for label, s in srcs.items():
        name = "this version" if label in ("default", "src") else f"`{label}`"
        c = s["cold"]
        j = s.get("jitcdde_cold")
        ratio = s.get("ratio_jitcdde_over_first_simulate")
        out.append(
            f"| {name} | {_t(c['simulate'])} | {_t(c['measure'])} | {_t(s['cli']['cold'])} / "
            f"{_t(s['cli']['warm'])} | {_t(s['reinstall_same_path']['simulate'])} / "
            f"{_t(s['reinstall_new_path']['simulate'])} | "
            f"{_t(s['cold_first_simulate_process'])} | {'-' if j is None else _t(j)} | "
            f"{'-' if ratio is None else f'{ratio:.2f}x'} |")
    tgt = r.get("cold_target")
    last = list(srcs.values())[-1]
    text = (f"\nCold-start target (jitcdde cold / our first `simulate` process): "
            f"{verdict(tgt, '.2f', 'x')}.")
    if missed(tgt):
        text += (" numba compiles the kernel on its first call (type inference, then LLVM), "
                 "while jitcdde's generated C compiles fast; no numba compile reaches it. What "
                 "there is instead: the compiled code is cached once per machine outside the "
                 "installed package (`~/.cache/jacketctl/numba`, or `$JACKETCTL_CACHE`; a "
                 "user's `NUMBA_CACHE_DIR` wins), keyed by the jacketctl and numba versions "
                 "and the compiled sources' content, so it survives reinstalls (the reinstall "
                 "column); the CLI prints one line before it compiles; `jacketctl warmup` "
                 "compiles every specialisation ahead. Further first calls: "
                 f"`simulate_predictor` {_t(last['cold']['predictor'])}, `simulate_controller` "
                 f"{_t(last['cold']['controller'])} (their own specialisations).")
    out.append(text)
    return "\n".join(out) + run_lines(docs)


@register("perf-spectral", "spectral")
def render_spectral(docs: Docs) -> str:
    """bench_spectral: spectral evaluation vs a time-domain storm."""
    r = docs["spectral"]["results"]
    cases = r["cases"]
    scaled = {c["scaled_from_s"] for c in cases}
    how = ("the whole storm simulated" if scaled == {None} else
           "time-domain times scaled from a "
           + ", ".join(f"{s:g} s" for s in sorted(x for x in scaled if x is not None))
           + " run")
    rows = [f"`python benchmarks/bench_spectral.py` — one spectral evaluation of a sea state "
            f"(`jacketctl spectral`, Borgman fixed point) against one time-domain run of the "
            f"same {r['storm_h']:g} h storm at tau = {r['tau_s']:g} s ({how}):", "",
            "| sea (JONSWAP) | spectral | time domain, 64 components | ratio | target | "
            "time domain, sea resolving the modes | ratio |", "|---|---|---|---|---|---|---|"]
    for c in cases:
        t = c.get("target") or {"value": c["ratio_64_components"], "target": r["target_ratio"],
                                "sense": ">=", "met": c["ratio_64_components"]
                                >= r["target_ratio"]}
        rows.append(
            f"| Hs {c['hs_m']:g} m, Tp {c['tp_s']:g} s | {_t(c['spectral_s'])} | "
            f"{c['time_domain_storm_s_64_components']:.1f} s | "
            f"{c['ratio_64_components']:.0f}x | {verdict(t, '.0f', 'x')} | "
            f"{c['time_domain_storm_s']:.0f} s ({c['components']} components) | "
            f"{c['ratio']:,.0f}x |")
    if not r["meets_target"]:
        rows += ["", "The target is missed where one spectral evaluation (a fixed point over "
                 "the spectrum) costs more than the cheapest time-domain sea's run over the "
                 "storm; the machine is shared, and both times move with its load."]
    return "\n".join(rows) + run_lines(docs)


@register("perf-freq", "freq")
def render_freq(docs: Docs) -> str:
    """bench_freq: FRF and H-infinity norm vs python-control."""
    r = docs["freq"]["results"]
    f, h = r["frf"], r["hinf"]
    grid = f"{h['dense_points']:,}".replace(",", " ") if "dense_points" in h else "dense"
    return (f"`python benchmarks/bench_freq.py` — the exact-delay closed-loop FRF "
            f"(`jacketctl freq`, {f['points']} frequencies) {_t(f['ours_s'])} against "
            f"python-control's delay-free `frequency_response` {_t(f['python_control_s'])} "
            f"(**{f['ratio']:.2f}x**, equal to {f['max_rel_difference']:.0e} relative at tau = "
            f"0; the same FRF at tau = 0.03 s {_t(r['frf_tau_0.03_s'])}, "
            f"{r['frf_tau_0.03_s'] / f['ours_s']:.2f}x the delay-free one); every channel's "
            f"H-infinity norm by sweep + refinement {_t(h['ours_all_channels_s'])} against "
            f"the peak of one channel on python-control's {grid}-point grid "
            f"{_t(h['python_control_dense_grid_s'])} (**{h['ratio']:.2f}x**, peaks equal to "
            f"{abs(h['rel_difference']):.0e} relative). Ratios are ours / python-control's "
            f"(below 1: ours faster); no target." + run_lines(docs))


@register("perf-margin", "margin")
def render_margin(docs: Docs) -> str:
    """bench_margin: exact delay margin vs scan + bisection."""
    r = docs["margin"]["results"]
    lo, hi = r["scale_range"]
    b, t, dm = r["baseline"], r["ratio"], r["max_margin_difference_s"]
    return (f"`python benchmarks/bench_margin.py` — delay margin of {r['gains']} random "
            f"stabilising gains (paper-sfc x U[{lo:g}, {hi:g}], seed {r['seed']}): the exact "
            f"method {_ms(r['exact_per_gain_s'])} per gain vs {_ms(r['baseline_per_gain_s'])} "
            f"for a {b['step_s']:g} s scan plus bisection to {b['tol_s']:g} s on the "
            f"collocation spectral abscissa: **{t['value']:.0f}x** ({verdict(t, '.1f', 'x')}); "
            f"the two margins agree to {dm['value']:.1e} s ({verdict(dm, '.1e', ' s')}; "
            f"gains where only one method found a margin: {r['mismatched']})."
            + run_lines(docs))


_CCL_LABELS = {"test_every": "ccl, (22) tested every step", "relax": "ccl, no over-relaxation "
               "(plain CCL)", "ccl_solver": "ccl, CCL steps through cvxpy"}


def _ccl_row(row: dict[str, Any], tgt: dict[str, Any] | None) -> str:
    opts = row.get("options")
    if opts is None:
        name = "user loop (cvxpy problems rebuilt every step)"
    elif set(opts) == {"method"}:
        name = f"`--method {opts['method']}`" + (" (default)" if opts["method"] == "ccl" else "")
    else:
        name = _CCL_LABELS.get(next(iter(opts)), str(opts))
    dm = row["delay_margin_s"]
    time_v = verdict(tgt.get("time_target"), ".2f", " s") if tgt else ""
    ratio = ""
    if tgt and "ratio_target" in tgt:
        ratio = f"{tgt['naive_over_method']:.1f}x ({verdict(tgt['ratio_target'], '.1f', 'x')})"
    return (f"| {name} | {row['iterations']} | {_t(row['wall_s'])} | {_yes(row['certified'])}"
            f" ({row['proved_by']}) | {'-' if dm is None else f'{dm:.4f} s'} | {time_v} | "
            f"{ratio} |")


def _ccl_table(doc: dict[str, Any]) -> list[str]:
    r = doc["results"]
    rows = [f"At tau = {r['tau_s']:g} s, mu = {r['mu']:g} ((22) checked by {r['solver']}):", "",
            "| design | steps | wall | certified | delay margin | time | user loop / this |",
            "|---|---|---|---|---|---|---|"]
    for row in r["rows"]:
        opts = row.get("options") or {}
        tgt = r["targets"].get(opts["method"]) if set(opts) == {"method"} else None
        rows.append(_ccl_row(row, tgt))
    if not any(row.get("options") is None for row in r["rows"]):
        rows += ["", "(user loop not run: `--skip-naive`)"]
    for m, t in (r.get("max_tau") or {}).items():
        rows += ["", f"`--max-tau`, method `{m}`: largest certified delay "
                 f"{t['max_certified_tau_s']:.4g} s in {t['wall_s']:.2f} s ({t['attempts']} "
                 f"designs; ccl / {m} = {t['ratio_to_ccl']:.2f}x)."]
    return rows


@register("perf-ccl", "ccl", "ccl_tau005")
def render_ccl(docs: Docs) -> str:
    """bench_ccl: the DDSFC design per method against the naive cvxpy loop."""
    out = ["`python benchmarks/bench_ccl.py` — the DDSFC design (`design ddsfc --method`), "
           "each design re-checked by the numpy check of (22) and its exact delay margin, "
           "against the straightforward cvxpy loop that rebuilds the problem every step, in "
           "the same run (issue 13's targets: <= 0.5 s and >= 60x the loop)."]
    miss = False
    for name in ("ccl", "ccl_tau005"):
        if name in docs:
            out += [""] + _ccl_table(docs[name])
            tg = docs[name]["results"]["targets"].values()
            miss |= any(missed(t.get("time_target")) or missed(t.get("ratio_target"))
                        for t in tg)
    if miss:
        out += ["", "Missed targets: the paper's CCL (Proposition 3) needs tens of cone "
                "complementarity steps, each a cone solve, plus (22) tests; the eps-condition "
                "start certifies in one convex solve only where the eps condition has a "
                "solution (the `proved_by` column says which condition proved each design); "
                "the machine is shared."]
    return "\n".join(out) + run_lines(docs)


@register("perf-threads", "threads", "threads_20s", "threads_2s")
def render_threads(docs: Docs) -> str:
    """bench_threads: threads against processes, per run length."""
    parts = []
    target_doc = docs.get("threads")
    for name in ("threads", "threads_20s", "threads_2s"):
        if name not in docs:
            continue
        r = docs[name]["results"]
        s = (f"{r['threads_over_processes']:.2f} at {r['duration_s']:g} s runs "
             f"(before: {r['threads_before_over_processes']:.2f})")
        if name == "threads":
            s += f" ({verdict(r['threads_over_processes_target'], '.2f')})"
        parts.append(s)
    r0 = next(iter(docs.values()))["results"]
    text = (f"`python benchmarks/bench_threads.py` — `simulate_batch` on {r0['workers']} threads "
            f"against {r0['workers']} warm processes, {r0['runs']} runs, best of "
            f"{r0['repeat']}: threads/processes speedup " + ", ".join(parts)
            + "; \"before\" is each whole run on the threads, as before the per-run work "
            "(validation, mesh, allocation) moved to the calling thread and only the kernel "
            "calls ran on the threads.")
    if target_doc and missed(target_doc["results"]["threads_over_processes_target"]):
        text += (" The target is missed: what is still done per run under the GIL (the "
                 "calling thread's preparation, the results' assembly) does not overlap with "
                 "the kernels; the machine is shared.")
    return text + run_lines(docs)


@register("perf-sweep", "sweep", "sweep_spectral", "sweep_per_case")
def render_sweep(docs: Docs) -> str:
    """bench_sweep: throughput, spectral vs simulate, per-case cost vs kernel."""
    out = []
    if "sweep" in docs:
        r = docs["sweep"]["results"]
        labels = list(r["sims_per_s"])
        rates = [r["sims_per_s"][k] for k in labels]
        ext = r["extrapolated_10000_s"][labels[1]]
        out.append(
            f"`python benchmarks/bench_sweep.py` — {r['simulations']} simulations of "
            f"{r['duration_s']:g} s (regular wave, paper-sfc, {r['batch_size']} per task): "
            f"{rates[0]:.2f} sims/s ({labels[0]}), {rates[1]:.2f} ({labels[1]}: "
            f"{r['scaling_1_to_workers']:.2f}x), {rates[2]:.2f} ({labels[2]}: "
            f"{100 * r['dask_overhead_vs_local']:+.0f} % wall time against local, cluster "
            f"start included); tables identical across the three: "
            f"{_yes(r['identical_tables'])}. "
            f"10 000 simulations, extrapolated from the {labels[1]} rate (not run): "
            f"{ext:.0f} s (the cluster sweep is measured by `bench_cluster.py`).")
    if "sweep_spectral" in docs and docs["sweep_spectral"]["results"]["spectral_vs_simulate"]:
        s = docs["sweep_spectral"]["results"]["spectral_vs_simulate"]
        c = s["cases_per_s"]
        out.append(
            f"`--no-throughput`: over {s['cases']} cases of the same JONSWAP grid on 1 worker, "
            f"`method = \"spectral\"` ran {c['spectral']:.2f} cases/s against "
            f"{c['simulate']:.3f} for the grid simulated for {s['duration_s']:g} s: "
            f"{s['spectral_over_simulate']:.0f}x (for a simulated 3 h storm, extrapolated: "
            f"~{s['extrapolated_3h_storm']:.0f}x).")
    if "sweep_per_case" in docs:
        p = docs["sweep_per_case"]["results"]["per_case"]
        t = p.get("case_over_kernel_target") or {
            "value": p["case_over_kernel"], "target": p["target_case_over_kernel"],
            "sense": "<=", "met": p["case_over_kernel"] <= p["target_case_over_kernel"]}
        text = (f"`--per-case-only`: a sweep case's wall time against `simulate` alone "
                f"({p['cases']} cases of {p['duration_s']:g} s, medians): "
                f"{p['case_over_kernel_before']:.2f}x with the Python statistics, "
                f"{p['case_over_kernel']:.3f}x with the compiled window pass "
                f"({verdict(t, '.3f', 'x')}; each case's wall over the `simulate` call "
                f"inside that same case: median "
                f"{p['after_case_over_own_kernel_median']:.3f}x, "
                f"{p['before_case_over_own_kernel_median']:.2f}x before); cases/s "
                f"{p['before_cases_per_s']:.1f} -> "
                f"{p['after_cases_per_s']:.1f}; the two tables agree to "
                f"{p['before_after_max_rel_diff']:.0e} relative.")
        if missed(t):
            text += (" The target is missed: what a case costs above its kernel is per-case "
                     "Python work outside the compiled pass (the case's force and model "
                     "set-up, its exact delay analysis, its row); the machine is shared.")
        out.append(text)
    return "\n\n".join(out) + run_lines(docs)


@register("perf-reproduce", "reproduce")
def render_reproduce(docs: Docs) -> str:
    """bench_reproduce: ``jacketctl reproduce`` cold and warm."""
    r = docs["reproduce"]["results"]
    w = r["warm_s"]
    mode = " --quick" if r["quick"] else ""
    mode += "" if r["figures"] else " --no-figures"
    return (f"`python benchmarks/bench_reproduce.py` — `jacketctl reproduce{mode}` end to "
            f"end: {w['value']:.1f} s with warm caches ({verdict(w, '.1f', ' s')}), "
            f"{r['cold_s']:.1f} s cold (empty numba, design and analysis caches: a cold run "
            f"loads and re-checks the shipped DDSFC design, and computes the SFC design and the "
            f"certified-delay bisections)." + run_lines(docs))


_MIB = 1.0 / 2**20


def _version_name(label: str) -> str:
    return "this version" if label in ("src", "installed") else f"`{label}`"


@register("perf-cluster", "cluster")
def render_cluster(docs: Docs) -> str:
    """bench_cluster: the measured 10 000-run Dask sweep against the local baseline."""
    r = docs["cluster"]["results"]
    c, b, z = r["cluster"], r["baseline"], r["resume"]
    workers = ", ".join(f"{w * _MIB:.0f}" for w in c["worker_peaks_b"])
    return (f"`python benchmarks/bench_cluster.py` — {r['simulations']} simulations of "
            f"{r['duration_s']:g} s (regular wave, paper-sfc, {r['batch_size']} per task) "
            f"through `jacketctl sweep --backend dask` on a LocalCluster of {r['workers']} "
            f"workers, end to end (process and cluster start, Parquet"
            f"{', figures' if r['figures'] else ''}), **measured**: {c['wall_s']:.0f} s, "
            f"{c['sims_per_s']:.2f} sims/s; {c['rows']} rows, {c['distinct_case_ids']} "
            f"distinct case hashes, {c['errors']} errors; results.parquet "
            f"{c['parquet_bytes'] * _MIB:.2g} MiB; peak RSS: driver "
            f"{c['driver_peak_b'] * _MIB:.0f} MiB, workers {workers} MiB. Same run, "
            f"{b['simulations']} cases through `--backend local` ({r['workers']} workers): "
            f"{b['sims_per_s']:.2f} sims/s, which extrapolates to {b['extrapolated_n_s']:.0f} "
            f"s: measured / extrapolated {r['measured_over_extrapolated_wall']:.2f}. The same "
            f"command again on its output: {z['run']} run, {z['reused']} reused in "
            f"{z['wall_s']:.1f} s, the same table: {_yes(z['same_table'])}. CI runs a small "
            f"one (`tests/test_bench_cluster.py`); the fault injection (a worker killed, the "
            f"client interrupted, the sweep re-run) is `tests/studies/test_sweep_faults.py`."
            + run_lines(docs))


@register("perf-memory", "memory")
def render_memory(docs: Docs) -> str:
    """bench_memory: peak RSS against case count (fixed batch_size) and against duration."""
    r = docs["memory"]["results"]
    out = [f"`python benchmarks/bench_memory.py` — peak RSS of a sweep against its case count "
           f"(batch_size {r['batch_size']}, {r['backend']}, {r['workers']} workers, "
           f"{r['case_duration_s']:g} s per case; each row a fresh process):"]
    for label, c in r["cases"].items():
        out += ["", f"{_version_name(label)}:", "",
                "| cases | driver before the sweep (MiB) | driver peak (MiB) "
                "| largest worker peak (MiB) |", "|---|---|---|---|"]
        for row in c["rows"]:
            wp = "-" if row["worker_peak_b"] is None else f"{row['worker_peak_b'] * _MIB:.0f}"
            out.append(f"| {row['cases']} | {row['driver_base_b'] * _MIB:.0f} | "
                       f"{row['driver_peak_b'] * _MIB:.0f} | {wp} |")
        if c.get("driver_growth_per_1000_cases_b") is not None:
            out += ["", f"Growth per 1000 cases: driver "
                        f"{c['driver_growth_per_1000_cases_b'] * _MIB:.1f} MiB, largest worker "
                        f"{c['worker_peak_per_1000_cases_b'] * _MIB:+.1f} MiB."]
    out += ["", "The workers hold one batch at a time. The driver builds tasks as the backend "
                "asks for them, submits a bounded window to Dask and writes rows to `parts/` "
                "as tasks finish; what it still holds per case is the case list and, at the "
                "end, the table assembled columnar from `parts/` (plus what the allocators "
                "keep)."]
    for label, d in r["duration"].items():
        out += ["", f"One run against its duration ({_version_name(label)}):", "",
                "| duration (s) | steps | stored arrays (MiB) | peak RSS (MiB) |",
                "|---|---|---|---|"]
        for row in d["rows"]:
            out.append(f"| {row['duration_s']:g} | {row['steps']} | "
                       f"{row['arrays_b'] * _MIB:.1f} | {row['peak_b'] * _MIB:.0f} |")
        if d.get("arrays_per_hour_b") is not None and d.get("peak_per_hour_b") is not None:
            out += ["", f"A run stores every step (the exact metrics read its Hermite "
                        f"interpolant): {d['arrays_per_hour_b'] * _MIB:.0f} MiB of arrays per "
                        f"simulated hour, peak RSS {d['peak_per_hour_b'] * _MIB:.0f} MiB per "
                        "hour."]
        break  # the first version only: a run's storage is the same in both
    return "\n".join(out) + run_lines(docs)


@register("perf-mimo", "mimo")
def render_mimo(docs: Docs) -> str:
    """bench_mimo: two actuators against one (simulate, exact margin, DDSFC design)."""
    r = docs["mimo"]["results"]
    c1, c2, q = r["cases"]["m1"], r["cases"]["m2"], r["ratios_m2_over_m1"]
    return (f"`python benchmarks/bench_mimo.py` — the cost of two actuators against one, same "
            f"run (the paper's 2-mode platform with its TMD, {c1['states']} states, against the "
            f"same structure with a second TMD, {c2['states']} states; each with its own SFC "
            f"gain): one {r['duration_s']:g} s run {_t(c1['simulate_s'])} vs "
            f"{_t(c2['simulate_s'])} ({q['simulate_s']:.2f}x, best of {r['repeat']} over "
            f"{r['runs']} delays); the exact delay analysis {_t(c1['margin_s'])} vs "
            f"{_t(c2['margin_s'])} ({q['margin_s']:.2f}x: the 2nm Kronecker matrix and "
            f"branch-wise Newton against the Hamiltonian); the DDSFC design at "
            f"{r['ddsfc_tau_s']:g} s {_t(c1['ddsfc_s'])} vs {_t(c2['ddsfc_s'])} "
            f"({q['ddsfc_s']:.2f}x). No target." + run_lines(docs))


def render_commands() -> str:
    """benchmarks/README.md's list of the full commands (:data:`COMMANDS`)."""
    return "```sh\n" + "\n".join(COMMANDS.values()) + "\n```"
