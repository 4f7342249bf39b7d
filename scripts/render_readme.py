"""Render README's result numbers from the shipped JSON files in ``docs/results/``.

Usage (from a checkout)::

    python scripts/render_readme.py            # rewrite README.md's rendered blocks
    python scripts/render_readme.py --check    # exit 1 if a block of README.md is stale

Each block is the text between ``<!-- NAME:begin -->`` and ``<!-- NAME:end -->`` in README.md:

* ``results``: from ``docs/results/results.json``, a ``jacketctl reproduce`` run (its
  ``DIR/results.json``, copied there);
* ``delays``: from ``docs/results/delays.json``, the output of ``jacketctl delays --json``;
* ``tvdelay`` and ``margin``: from ``docs/results/margin.json``, written by
  ``python scripts/make_margin_numbers.py``;

* ``perf-*`` (README's performance section): from the benchmark documents in
  ``benchmarks/results/``, by the renderers registered in ``scripts/render_performance.py``
  (which also renders the list of commands in ``benchmarks/README.md``);

and the blocks of docs pages (:data:`DOC_BLOCKS`): docs/spectral.md's validation tables from
``docs/results/spectral_validation*.json``, written by ``python scripts/validate_spectral.py``.

So README's numbers cannot drift from the code: ``tests/test_readme_results.py`` fails when
README and the shipped files disagree, and recomputes the cheap numbers from the code.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import sys
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
RESULTS = ROOT / "docs" / "results" / "results.json"
DELAYS = ROOT / "docs" / "results" / "delays.json"
MARGIN = ROOT / "docs" / "results" / "margin.json"
SPECTRAL_VAL = ROOT / "docs" / "results" / "spectral_validation.json"
SPECTRAL_VAL_DELAYS = ROOT / "docs" / "results" / "spectral_validation_delays.json"
SPECTRAL_VAL_NEAR = ROOT / "docs" / "results" / "spectral_validation_near_margin.json"
SPECTRAL_VAL_DDSFC = ROOT / "docs" / "results" / "spectral_validation_ddsfc.json"
SPECTRAL_DOC = ROOT / "docs" / "spectral.md"
BEGIN, END = "<!-- results:begin -->", "<!-- results:end -->"


def _load_performance():
    """scripts/render_performance.py, loaded by path (scripts/ is not a package)."""
    spec = importlib.util.spec_from_file_location(
        "render_performance", Path(__file__).resolve().parent / "render_performance.py")
    mod = importlib.util.module_from_spec(spec)
    sys.modules.setdefault("render_performance", mod)  # dataclasses look their module up
    spec.loader.exec_module(mod)
    return mod


#: the performance renderers' module (its ``BLOCKS`` registry, ``render_blocks``...).
performance = _load_performance()


def markers(name: str) -> tuple[str, str]:
    """The begin/end markers of README block ``name``."""
    return f"<!-- {name}:begin -->", f"<!-- {name}:end -->"

_CASES = {  # results.json Table 1 controller -> README label
    "no control": "no control",
    "SFC (published)": "SFC, published gain, tau = 0",
    "SFC (ours)": "SFC, our design (LMI (8), feasp), tau = 0",
    "DDSFC (ours)": "DDSFC, our design at 0.08 s, tau = 0.08 s",
}
_BOUNDS = {"SFC (published)": "SFC, published gain", "SFC (ours)": "SFC, our design",
           "DDSFC (ours)": "DDSFC, our design at 0.08 s"}


def _floors(v: list | None) -> str:
    return "-" if v is None else ", ".join(f"{x:.4f}" for x in v)


def _force(x: float, digits: int = 3) -> str:
    """A force (N) like 5.730e4."""
    m, e = f"{x:.{digits}e}".split("e")
    return f"{m}e{int(e)}"


def _case(r: dict[str, Any]) -> str:
    u = r["control_range_n"]
    ours = _floors(r["floors_pp_m"]) + ("" if not u else f"; {_force(u)}")
    src = ("-" if r.get("paper_floors_pp_m") is None else _floors(r["paper_floors_pp_m"])
           + ("" if r.get("paper_control_range_n") is None
              else f"; {_force(r['paper_control_range_n'], 4)}"))
    dev = r.get("max_abs_deviation")
    dev_s = "-" if dev is None else f"{100 * dev:.1f} %"
    return f"| {_CASES[r['controller']]} | {r['role']} | {ours} | {src} | {dev_s} |"


def render(res: dict[str, Any]) -> str:
    """The README block (Markdown, without the markers) for a ``results.json`` payload."""
    m = res["measuring"]
    rows = {r["controller"]: r for r in res["table1"]}
    out = [f"Floors 1-3 peak to peak (m) and force range (N), `{res['preset']}`, "
           f"{m['duration_s']:g} s runs from rest, measured over [{m['window_s'][0]:g}, "
           f"{m['window_s'][1]:g}] s (jacketctl {res['version']}):", "",
           "| case | role | ours | source | max deviation |", "|---|---|---|---|---|"]
    out += [_case(rows[c]) for c in _CASES]
    comp = [r for r in res["table1"] if r["controller"].endswith("(ours, representative)")]
    if comp:
        names = " / ".join(r["controller"].split()[0] for r in comp)
        out.append(
            f"| {names} (ours, representative of those papers' families) | prediction | "
            + " / ".join(f"{r['floors_pp_m'][0]:.3g}" for r in comp) + " (floor 1); "
            + " / ".join(_force(r["control_range_n"], 1) for r in comp) + " | "
            + " / ".join(f"{r['paper_floors_pp_m'][0]:.4f}" for r in comp) + "; "
            + " / ".join(_force(r["paper_control_range_n"], 3) for r in comp) + " | - |")
    dd = res["ddsfc_design"]
    pv = dd.get("provenance") or {}
    ver = pv.get("versions") or (pv.get("environment") or {}).get("versions") or {}
    ddr = rows["DDSFC (ours)"]
    if dd["used"] == "shipped":
        how = (f"the design file shipped with jacketctl (`{dd['file']}`, made on "
               f"{pv.get('date', '?')} with SCS {ver.get('scs', '?')}, cvxpy "
               f"{ver.get('cvxpy', '?')}, Clarabel {ver.get('clarabel', '?')}; its "
               "certificate of (22) is re-checked on load)")
    else:
        how = f"a design made in the run (`--redesign`, SCS {ver.get('scs', '?')})"
    out += ["", "Role *fitted*: the calibration's targets (`jacketctl calibrate` fits the "
            "wave-force scale and floor mode shapes to these rows), so their agreement is by "
            "construction. Every other row is a *prediction*: the DDSFC row, with "
            f"{how}, deviates from the source by at most "
            f"{100 * ddr['max_abs_deviation']:.1f} % (floors and force range); the source's "
            "own DDSFC gain is not published, so ours is another point of the same design "
            "method."]
    out += ["", "Delay bounds (exact margin of the linear loop; simulated bound = largest "
            "delay up to which the floor amplitudes stay within 10 % of the tau = 0 level, "
            f"{m['duration_s']:g} s runs, grid "
            f"{res['delay_bounds'][0]['simulation']['grid_step_s'] * 1e3:g} ms, scan capped "
            "at 2 x the exact margin):", "",
            "| controller | exact margin | simulated | source (simulated, length unstated) |",
            "|---|---|---|---|"]
    for b in res["delay_bounds"]:
        sim = ("beyond the scan" if b.get("simulated_bound_beyond_scan")
               else "-" if b["simulated_bound_s"] is None else f"{b['simulated_bound_s']:.3f} s")
        src = "-" if b["paper_claim_s"] is None else f"{b['paper_claim_s']:g} s"
        out.append(f"| {_BOUNDS[b['controller']]} | {b['delay_margin_s']:.6f} s | {sim} | "
                   f"{src} |")
    out += ["", "The source states a bound only for the gain it published (its SFC); its "
            "0.105 s for DDSFC is for its own, unpublished, DDSFC gain."]
    t2 = {(r["controller"], r["tau_s"]): r for r in res["table2"]}
    past = t2.get(("SFC (published)", 0.046))
    pub0 = rows["SFC (published)"]
    if past is not None:
        out += ["", "Just past its margin the SFC loop does not blow up in simulation: the "
                "quadratic drag bounds it in a large limit cycle (floor 1 "
                f"{past['floors_pp_m'][0]:.3g} m peak to peak at tau = 0.046 s; the source "
                "reports 3.7 m from a run of unstated length). The TMD stroke is "
                f"{pub0['stroke_range_m']:.3g} m peak to peak and the peak actuator power "
                f"{pub0['power_peak_w'] / 1e6:.2g} MW with the published SFC at tau = 0: the "
                "source's TMD (469 kg driven by 5.7e4 N) is not a buildable device, which the "
                "report makes visible."]
    if comp:
        out += ["", "The comparison controllers are tuned to a force range like the SFC's "
                f"({_force(pub0['control_range_n'], 1)} N), not the source's "
                f"{_force(min(r['paper_control_range_n'] for r in comp), 1)}-"
                f"{_force(max(r['paper_control_range_n'] for r in comp), 1)} N, so their "
                "amplitudes are not comparable to the source's rows."]
    out += ["", f"Rendered by `scripts/render_readme.py` from `docs/results/results.json` "
            f"(SCS {res['environment']['versions'].get('scs')}, numpy "
            f"{res['environment']['versions'].get('numpy')})."]
    return "\n".join(out)


_DELAY_ROWS = {  # delays.json design -> README label
    "SFC (published)": "SFC, published",
    "SFC (ours)": "SFC, ours",
    "DDSFC (Jensen, paper)": "DDSFC (Jensen, paper's method) at 0.08 s",
    "Wirtinger": "Wirtinger design",
    "Bessel-Legendre": "Bessel-Legendre design",
    "margin-optimal": "margin-optimal (decay rate >= SFC's, floors <= 1.1 x SFC's)",
}


def _s(x: float | None, fmt: str = ".4f") -> str:
    """A delay (s) in the table: 4 decimals, "0" for nothing certified, "-" for None."""
    if x is None:
        return "-"
    return "0" if x == 0 else f"{x:{fmt}}"


def _pct_range(xs: list[float]) -> str:
    lo, hi = f"{100 * min(xs):.1f}", f"{100 * max(xs):.1f}"
    return f"{lo} %" if lo == hi else f"{lo}-{hi} %"


def _pct_range0(xs: list[float]) -> str:
    lo, hi = f"{100 * min(xs):.0f}", f"{100 * max(xs):.0f}"
    return f"{lo} %" if lo == hi else f"{lo}-{hi} %"


def render_delays(res: dict[str, Any]) -> str:
    """The README block of ``jacketctl delays`` (Markdown, without the markers)."""
    sim = res["simulation"]
    an = res["analysis"]
    rows = {r["name"]: r for r in res["designs"]}
    out = [f"Largest delay each condition certifies for a fixed gain (mu = {res['mu']:g}, "
           f"analysis LMI, bisection to {an['tol_s']:g} s on [0, 2 x the exact margin], so "
           "\"certified < exact margin\" is measured, not imposed; a certificate past the "
           "margin raises `SoundnessError`), the exact margin, and the bound by simulation "
           f"(calibrated wave force, {sim['duration_s']:g} s runs, floors within 10 % of "
           f"tau = 0, {sim['grid_step_s'] * 1e3:g} ms grid), delays in s:", "",
           "| gain | Jensen (22) | Wirtinger | Bessel-Legendre | exact margin | simulated | "
           "decay rate (1/s) |", "|---|---|---|---|---|---|---|"]
    for name, label in _DELAY_ROWS.items():
        r = rows[name]
        c = r["certified_delay_s"]
        sb = ("beyond the scan" if r.get("simulated_bound_beyond_scan")
              else _s(r["simulated_bound_s"], ".3f"))
        out.append(f"| {label} | {_s(c['jensen'])} | {_s(c['wirtinger'])} | "
                   f"{_s(c['bessel-legendre'])} | {_s(r['delay_margin_s'])} | {sb} | "
                   f"{-r['abscissa_per_s']:.3g} |")
    # Conservatism (f = 0, the exact margin's footing), for the LMI (8)/(22) gains and for
    # the designs made for the other conditions (their Jensen fractions are near 0).
    cons = {c["name"]: c["fraction_of_margin"] for c in res["conservatism"]
            if c["delay_margin_s"]}
    own = [n for n in ("SFC (published)", "SFC (ours)", "DDSFC (Jensen, paper)") if n in cons]
    other = [n for n in ("Wirtinger", "Bessel-Legendre", "margin-optimal") if n in cons]

    def frac(names: list[str], *conds: str) -> list[float]:
        return [cons[n][k] for n in names for k in conds]

    mo, sfc = rows["margin-optimal"], rows["SFC (ours)"]
    dd = res["ddsfc_design"]
    pv = dd.get("provenance") or {}
    ver = pv.get("versions") or (pv.get("environment") or {}).get("versions") or {}
    how = (f"the design file shipped with jacketctl (`{dd['file']}`, made with SCS "
           f"{ver.get('scs', '?')}; the same as `reproduce`'s, its certificate re-checked on "
           "load; `jacketctl delays --redesign` designs anew)" if dd["used"] == "shipped"
           else f"a design made in the run (`--redesign`, SCS {ver.get('scs', '?')})")
    out += ["", "With f = 0 (mu = 0, the exact margin's footing) Wirtinger and Bessel-Legendre "
            f"certify {_pct_range(frac(own, 'wirtinger', 'bessel-legendre'))} of the exact "
            f"margin for the SFC and DDSFC gains, Jensen {_pct_range0(frac(own, 'jensen'))}; "
            "for the Wirtinger, Bessel-Legendre and margin-optimal designs Wirtinger certifies "
            f"{_pct_range(frac(other, 'wirtinger'))}, Bessel-Legendre "
            f"{_pct_range(frac(other, 'bessel-legendre'))}, Jensen "
            f"{_pct_range0(frac(other, 'jensen'))}. The Wirtinger and Bessel-Legendre designs "
            "buy their margins by controlling weakly (decay rate near the open loop's); the "
            "margin-optimal design keeps the SFC's decay rate and tau = 0 amplitudes "
            f"({mo['tau0_floors_vs_sfc']:.2f} x) with "
            f"{mo['delay_margin_s'] / sfc['delay_margin_s']:.2f} x its exact margin. The DDSFC "
            f"row uses {how}."]
    env = (res.get("environment") or {}).get("versions") or {}
    out += ["", f"Rendered by `scripts/render_readme.py` from `docs/results/delays.json` "
            f"(`jacketctl delays --json`, jacketctl {res['version']}"
            + (f", Clarabel {env.get('clarabel')}, cvxpy {env.get('cvxpy')}, scipy "
               f"{env.get('scipy')}" if env else "") + ")."]
    return "\n".join(out)


def render_tvdelay(m: dict[str, Any]) -> str:
    """The README sentence on the time-varying delay certificate (paper-sfc)."""
    tv = m["time_varying"]
    return (f"For {m['gain_name']} (mu = {m['mu']:g}) it certifies "
            f"{tv['d0']['max_certified_s']:.4f} s at d = 0 down to "
            f"{tv['no_rate_bound']['max_certified_s']:.4f} s with no rate bound (constant "
            f"delay, Jensen (22): {m['constant_delay']['max_certified_s']:.4f} s, exact margin "
            f"{m['margin']['delay_margin_s']:.4f} s; bisection to {m['tol_s']:g} s, "
            "`docs/results/margin.json` by `scripts/make_margin_numbers.py`).")


def render_margin(m: dict[str, Any]) -> str:
    """The README paragraph on the exact margin of the published SFC gain."""
    g = m["margin"]
    return (f"For the published SFC gain, `jacketctl margin --gain {m['gain_name']}` gives the "
            f"exact margin **{g['delay_margin_s']:.9f} s** (roots cross at +-j "
            f"{g['crossover_rad_s']:.3f} rad/s); the paper's 0.045 s is the largest delay that "
            "still looked stable in its simulations of unstated length. Just above the margin "
            f"the loop grows slowly (rate {g['growth_rate_per_s']:.3f} 1/s at "
            f"{g['growth_at_factor']:g} x margin: the rightmost characteristic root), so a "
            "short simulation can still look \"working\" (`docs/results/margin.json`, by "
            "`scripts/make_margin_numbers.py`).")


def _pct(x: float) -> str:
    return f"{100 * x:.1f} %"


def render_spectral_validation(v: dict[str, Any]) -> str:
    """The docs/spectral.md table of a ``scripts/validate_spectral.py`` run, with a summary
    of its seeds and confidence half-widths."""
    rows = ["| Hs (m) | Tp (s) | tau / margin | floor 1 std, spectral (m) | MC / spectral "
            "| control std, spectral (N) | MC / spectral | seeds "
            "| 95 % half-width (floor 1, control) |",
            "|---|---|---|---|---|---|---|---|---|"]
    hws, seeds = [], []
    for c in v["cases"]:
        mc, sp, r = c["monte_carlo"], c["spectral"], c["ratio_mc_over_spectral"]
        hw = mc["ci95_halfwidth_rel"]
        hws += hw
        seeds.append(mc["seeds"])
        rows.append(f"| {c['hs_m']:g} | {c['tp_s']:g} | {c['tau_over_margin']:g} "
                    f"| {sp['floor1_std_m']:.4f} | {r['floor1']:.3f} "
                    f"| {sp['control_std_n']:.4g} | {r['control']:.3f} | {mc['seeds']} "
                    f"| {_pct(hw[0])}, {_pct(hw[1])} |")
    run = v["run"]
    ok = sum(bool(c["within_10pct"]) for c in v["cases"])
    seed_txt = (f"{min(seeds)}" if min(seeds) == max(seeds) else f"{min(seeds)}-{max(seeds)}")
    met = max(hws) <= 0.02
    summary = (f"Preset `{v['preset']}`, gain `{v['gain']}` (exact delay margin "
               f"{v['delay_margin_s']:.4f} s); {seed_txt} seeds per case of "
               f"{run['measure_s']:g} s measured after {run['drop_s']:g} s of transient; the "
               f"95 % confidence half-widths are {_pct(min(hws))}-{_pct(max(hws))}"
               + (" (all <= 2 %)" if met else " (not all <= 2 %)")
               + f". {ok} of {len(v['cases'])} cases agree within 10 % on both quantities. "
               f"jacketctl {v['version']}"
               + (f"; spectral side recomputed with jacketctl "
                  f"{v['spectral_recomputed']['version']} (Monte Carlo runs kept)"
                  if v.get("spectral_recomputed") else "") + ".")
    return summary + "\n\n" + "\n".join(rows)


#: docs pages with rendered blocks: page -> {block name: (shipped JSON file, renderer)}.
DOC_BLOCKS = {SPECTRAL_DOC: {"spectral-validation": (SPECTRAL_VAL, render_spectral_validation),
                             "spectral-validation-delays": (SPECTRAL_VAL_DELAYS,
                                                            render_spectral_validation),
                             "spectral-validation-near-margin": (SPECTRAL_VAL_NEAR,
                                                                 render_spectral_validation),
                             "spectral-validation-ddsfc": (SPECTRAL_VAL_DDSFC,
                                                           render_spectral_validation)}}

#: README blocks: name -> (shipped JSON file, renderer).
BLOCKS = {"results": (RESULTS, render), "delays": (DELAYS, render_delays),
          "tvdelay": (MARGIN, render_tvdelay), "margin": (MARGIN, render_margin)}


def replace_block(readme: str, block: str, name: str = "results") -> str:
    """``readme`` with the text between the markers of block ``name`` replaced by
    ``block``."""
    begin, end = markers(name)
    try:
        a = readme.index(begin) + len(begin)
        b = readme.index(end, a)
    except ValueError:
        raise SystemExit(f"no {begin} ... {end} block to render") from None
    return readme[:a] + "\n" + block + "\n" + readme[b:]


def render_all(readme: str, sources: dict[str, Path] | None = None,
               perf_dir: Path | None = None) -> str:
    """``readme`` with every block of :data:`BLOCKS` rendered from its JSON file
    (``sources`` overrides files by block name) and the performance blocks from the
    benchmark documents in ``perf_dir`` (default ``benchmarks/results``)."""
    cache: dict[Path, Any] = {}
    for name, (path, fn) in BLOCKS.items():
        path = Path((sources or {}).get(name, path))
        if path not in cache:
            cache[path] = json.loads(path.read_text(encoding="utf-8"))
        readme = replace_block(readme, fn(cache[path]), name)
    return render_performance_blocks(readme, perf_dir)


def render_performance_blocks(readme: str, perf_dir: Path | None = None) -> str:
    """``readme`` with its ``perf-*`` blocks rendered from ``perf_dir``'s documents."""
    blocks = performance.render_blocks(perf_dir or performance.RESULTS_DIR)
    for name, text in blocks.items():
        readme = replace_block(readme, text, name)
    return readme


def render_bench_readme(text: str) -> str:
    """benchmarks/README.md with its ``perf-commands`` block rendered."""
    return replace_block(text, performance.render_commands(), "perf-commands")


def render_docs(page: Path, text: str) -> str:
    """``text`` (the docs page ``page``) with its :data:`DOC_BLOCKS` rendered."""
    for name, (path, fn) in DOC_BLOCKS[page].items():
        text = replace_block(text, fn(json.loads(path.read_text(encoding="utf-8"))), name)
    return text


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--check", action="store_true", help="exit 1 if README.md is stale")
    ap.add_argument("--results", default=str(RESULTS))
    ap.add_argument("--delays", default=str(DELAYS))
    ap.add_argument("--margin", default=str(MARGIN))
    a = ap.parse_args()
    old = README.read_text(encoding="utf-8")
    new = render_all(old, {"results": a.results, "delays": a.delays, "tvdelay": a.margin,
                           "margin": a.margin})
    pages = {README: (old, new)}
    bench = performance.BENCH_README.read_text(encoding="utf-8")
    pages[performance.BENCH_README] = (bench, render_bench_readme(bench))
    for page in DOC_BLOCKS:
        text = page.read_text(encoding="utf-8")
        pages[page] = (text, render_docs(page, text))
    if a.check:
        stale = [str(p.relative_to(ROOT)) for p, (o, n) in pages.items() if o != n]
        if stale:
            print(f"rendered blocks are stale in {', '.join(stale)}: run "
                  "scripts/render_readme.py", file=sys.stderr)
            return 1
        return 0
    for page, (o, n) in pages.items():
        if n != o:
            page.write_text(n, encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main())
