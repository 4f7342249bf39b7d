"""Render README's result numbers from the shipped ``results.json`` of ``jacketctl reproduce``.

Usage (from a checkout)::

    python scripts/render_readme.py            # rewrite README.md's results block
    python scripts/render_readme.py --check    # exit 1 if README.md's block is stale

The block is the text between ``<!-- results:begin -->`` and ``<!-- results:end -->`` in
README.md; it is rendered from ``docs/results/results.json`` (a ``jacketctl reproduce`` run,
copied there), so README's numbers cannot drift from the code: ``tests/test_readme_results.py``
fails when they disagree.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
RESULTS = ROOT / "docs" / "results" / "results.json"
BEGIN, END = "<!-- results:begin -->", "<!-- results:end -->"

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


def replace_block(readme: str, block: str) -> str:
    """``readme`` with the text between the markers replaced by ``block``."""
    try:
        a = readme.index(BEGIN) + len(BEGIN)
        b = readme.index(END, a)
    except ValueError:
        raise SystemExit(f"README.md has no {BEGIN} ... {END} block") from None
    return readme[:a] + "\n" + block + "\n" + readme[b:]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--check", action="store_true", help="exit 1 if README.md is stale")
    ap.add_argument("--results", default=str(RESULTS))
    a = ap.parse_args()
    res = json.loads(Path(a.results).read_text(encoding="utf-8"))
    old = README.read_text(encoding="utf-8")
    new = replace_block(old, render(res))
    if a.check:
        if new != old:
            print("README.md's results block is stale: run scripts/render_readme.py",
                  file=sys.stderr)
            return 1
        return 0
    README.write_text(new, encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main())
