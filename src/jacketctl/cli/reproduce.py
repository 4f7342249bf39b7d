"""``jacketctl reproduce``: the source's Section 5 end to end
(:mod:`jacketctl.studies.reproduce`)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from ..synthesis.errors import DesignError
from .args import (
    CALIBRATED_ONLY,
    ComputationError,
    UserError,
    add_common,
    add_redesign_option,
    refuse_uncalibrated,
    stderr_log,
)


def add_parser(sub: Any) -> None:
    """``jacketctl reproduce``: its options."""
    p = sub.add_parser("reproduce", help="reproduce the source's Section 5 (tables, delay "
                       "bounds, figures) side by side with its numbers")
    add_common(p, config=False, preset="paper-calibrated", preset_help=CALIBRATED_ONLY)
    p.add_argument("--out", default="jacketctl-reproduce", metavar="DIR",
                   help="output directory (default ./jacketctl-reproduce)")
    p.add_argument("--quick", action="store_true",
                   help="5 ms delay grids for the simulated bounds (instead of 1 ms)")
    p.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    add_redesign_option(p)


def cmd_reproduce(args) -> dict[str, Any]:
    """The source's Section 5 end to end (see :mod:`jacketctl.studies.reproduce`)."""
    from ..studies.reproduce import ReproduceSettings, run_reproduce

    refuse_uncalibrated("reproduce", args.preset)
    preset = args.preset
    try:  # fail now, not after the simulations, if DIR cannot be written
        Path(args.out).mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise UserError(f"--out: cannot create {args.out}: {e.strerror}") from None
    settings = ReproduceSettings(preset=preset, grid_step_s=0.005 if args.quick else 0.001,
                                 figures=not args.no_figures, redesign=args.redesign)
    log = stderr_log
    try:
        res = run_reproduce(args.out, settings, log=log)
    except DesignError as e:  # a design that does not certify (shipped or new): exit 3
        raise ComputationError(str(e)) from None
    out = Path(args.out)
    res["files"] = {"report_md": str(out / "report.md"), "report_html": str(out / "report.html"),
                    "results_json": str(out / "results.json"),
                    "tables": str(out / "tables"), "figures": str(out / "figures")}
    if not args.json:
        _print_reproduce_summary(res)
    return res


def _print_reproduce_summary(res) -> None:
    print(f"Table 1 (preset {res['preset']}, {res['measuring']['duration_s']:g} s runs, "
          f"window {res['measuring']['window_s']} s):")
    for r in res["table1"]:
        ours = ("-" if r["floors_pp_m"] is None else
                ", ".join(f"{v:.4f}" for v in r["floors_pp_m"]))
        paper = ("-" if r.get("paper_floors_pp_m") is None else
                 ", ".join(f"{v:.4f}" for v in r["paper_floors_pp_m"]))
        u = "-" if r["control_range_n"] is None else f"{r['control_range_n']:.4g}"
        pu = "-" if r.get("paper_control_range_n") is None else f"{r['paper_control_range_n']:.4g}"
        flag = "  ! > 5 %" if r.get("flagged") else ""
        print(f"  {r['controller']:22s} floors {ours:26s} (paper {paper}); u_r {u} "
              f"(paper {pu}){flag}")
    print("delay bounds:")
    for b in res["delay_bounds"]:
        m = "none" if b["delay_margin_s"] is None else f"{b['delay_margin_s']:.6f} s"
        sb = "-" if b["simulated_bound_s"] is None else f"{b['simulated_bound_s']:.3f} s"
        if b.get("simulated_bound_beyond_scan"):
            sb = f"beyond the scan (cap {b['simulation']['cap_s']:.3g} s)"
        print(f"  {b['controller']:18s} exact margin {m}, simulated {sb} "
              f"({b['simulation']['duration_s']:g} s runs), source "
              + ("-" if b["paper_claim_s"] is None else f"{b['paper_claim_s']} s"))
    print(f"report: {res['files']['report_md']} ({res['wall_s']:.1f} s)")
