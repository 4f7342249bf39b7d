"""``jacketctl calibrate``: fit the wave-force scale and floor mode shapes to the source's
Table 1; write a preset file and its fit report."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from .args import Progress, UserError, add_common


def add_parser(sub: Any) -> None:
    """``jacketctl calibrate``: its options."""
    p = sub.add_parser("calibrate", help="fit the wave-force scale and floor mode shapes to the "
                       "source's Table 1; write a preset file and its fit report (exit 3 if "
                       "a residual exceeds 2 %%)")
    add_common(p, config=False, preset_help="only 'paper', the preset it fits (default)")
    p.add_argument("--kinematics", default=None, choices=("engineering", "potential"),
                   help="fit one form only (default: engineering, then potential if needed)")
    p.add_argument("--physical-bounds", action="store_true",
                   help="also refit within physical bounds (Cm >= 1, the Froude-Krylov value) "
                   "and report its residuals beside the fit (key physical_bounds); the preset "
                   "written stays the unconstrained fit")
    p.add_argument("--out", default=None, metavar="FILE.toml",
                   help="preset file to write (default ./jacketctl-calibrated.toml); the fit "
                   "report goes next to it as FILE-fit.json")


def cmd_calibrate(args) -> dict[str, Any]:
    from ..studies import calibrate as cal

    if args.preset != "paper":
        raise UserError("calibrate fits the 'paper' preset; --preset does not apply")
    # Never the installed package: the working directory unless --out says otherwise.
    path = Path(args.out if args.out is not None else cal.DEFAULT_PRESET_FILE)
    report = cal.report_path(path)
    if path.suffix.lower() != ".toml":
        raise UserError(f"--out: a preset file is TOML: give FILE.toml, got {path}")
    if not path.parent.is_dir():  # fail now, not after the fit
        raise UserError(f"--out: directory {path.parent} does not exist")
    bar = Progress(True, "calibrate")
    try:
        chosen, fits = cal.calibrate(
            kinematics=args.kinematics,
            progress=lambda kin, i, r: bar.line(
                f"kinematics {kin}: evaluation {i:3d}, max |residual| "
                + (f"{100 * r:.2f} %" if math.isfinite(r) else "not finite")),
        )
        phys = None
        if getattr(args, "physical_bounds", False):
            phys = cal.physical_refit(chosen, progress=lambda i, r: bar.line(
                f"physical bounds (Cm >= 1): evaluation {i:3d}, max |residual| "
                + (f"{100 * r:.2f} %" if math.isfinite(r) else "not finite")))
    finally:
        bar.close()
    try:
        cal.write_report(chosen, fits, report, physical=phys)
        written = cal.write_preset(chosen, fits, path) if chosen.within_tolerance else None
    except OSError as e:
        raise UserError(f"--out: cannot write {e.filename or path}: {e.strerror}") from None
    doc = cal.fit_report(chosen, fits)
    payload = {
        "preset_file": None if written is None else str(written),
        "report_file": str(report),
        "kinematics": chosen.kinematics,
        "values": chosen.values,
        "residuals": chosen.residuals,
        "max_abs_residual": chosen.max_abs_residual,
        "within_2_percent": chosen.within_tolerance,
        "flagged": not chosen.within_tolerance,
        "identifiability": chosen.identifiability,
        "fits": doc["fits"],
        "measuring": doc["measuring"],
    }
    if phys is not None:
        payload["physical_bounds"] = cal.physical_record(phys)
    if not args.json:
        for f in fits:
            print(f"kinematics {f.kinematics}: max |residual| {100 * f.max_abs_residual:.2f} %"
                  f"{' (bounds hit: ' + ', '.join(f.at_bounds) + ')' if f.at_bounds else ''}"
                  f", {f.nfev} evaluations, {f.wall_s:.1f} s")
        print(f"chosen: {chosen.kinematics}; " + ", ".join(
            f"{k} = {v:.6g}" for k, v in chosen.values.items()))
        for k, v in chosen.residuals.items():
            print(f"  {k:28s} {chosen.simulated[k]:12.6g}  target {cal.TARGETS[k]:12.6g}  "
                  f"{100 * v:+.2f} %")
        if phys is not None:
            print(f"physical bounds (Cm >= 1): max |residual| "
                  f"{100 * phys.max_abs_residual:.2f} % (fit: "
                  f"{100 * chosen.max_abs_residual:.2f} %); " + ", ".join(
                      f"{k} = {v:.6g}" for k, v in phys.values.items()))
            for k, v in phys.residuals.items():
                print(f"  {k:28s} {100 * chosen.residuals[k]:+.2f} %  physical {100 * v:+.2f} %")
        print("pinned by the data (1-sigma < 5 % per 1 % target error): "
              + ", ".join(chosen.identifiability["pinned"]))
        print(f"wrote {report}" + ("" if written is None else f" and {written}"))
    if written is None:
        name, r = cal.worst_residual(chosen)
        payload["error"] = (
            f"calibration missed the {100 * cal.TOLERANCE:g} % target: worst residual "
            f"{100 * r:+.3g} % ({name}, kinematics "
            f"{'/'.join(f.kinematics for f in fits)}); no preset written, fit report {report}"
        )
        payload["_exit"] = 3
    return payload
