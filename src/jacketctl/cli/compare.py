"""``jacketctl compare``: every comparison controller over a delay grid
(:mod:`jacketctl.studies.compare`)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from .args import (
    UserError,
    actuator_limits,
    add_added_mass_option,
    add_common,
    add_limit_options,
    model_echo,
    parse_floats,
    parse_scalar,
    stderr_log,
)


def add_parser(sub: Any) -> None:
    """``jacketctl compare``: its options."""
    p = sub.add_parser("compare", help="every controller (passive, bare, SFC, LQR, Hinf, DOFC, "
                       "ISMC, NLC) over a delay grid (several TMDs: passive, bare, SFC, LQR, "
                       "Hinf)")
    add_common(p, config=False, preset="paper-calibrated",
            preset_help="parameter set (default: paper-calibrated; 'paper' runs with its "
            "uncalibrated placeholder wave force, cd = 1, cm = 2, and says so)")
    p.add_argument("--tau", default=None, metavar="LIST",
                   help="delays in s, comma-separated (default 0,0.01,...,0.12)")
    p.add_argument("--duration", default=None, metavar="S",
                   help="run length, s (default: the preset's, 300 for paper-calibrated); "
                   "measured over the preset's window scaled with the run length (the last "
                   "third for paper-calibrated), the last third where the preset has none")
    p.add_argument("--out", default=None, metavar="DIR",
                   help="write compare.json/.csv/.md/.png here")
    p.add_argument("--no-figures", action="store_true", help="skip the PNG figure")
    add_limit_options(p)
    add_added_mass_option(p)


def cmd_compare(args) -> dict[str, Any]:
    """Comparison controllers under delay (see :mod:`jacketctl.studies.compare`)."""
    from ..model.presets import resolve_preset
    from ..studies.compare import DEFAULT_TAUS, run_compare

    taus = DEFAULT_TAUS if args.tau is None else parse_floats(args.tau, "--tau")
    if any(t < 0 for t in taus):
        raise UserError("--tau: delays must be >= 0 s")
    duration = parse_scalar(args.duration, "--duration", positive=True)
    if duration is not None:  # refuse a run too long to store now, not after the designs
        from ..simulation.kernel import DEFAULT_DT, check_steps

        check_steps(duration, DEFAULT_DT, "compare: --duration")
    log = stderr_log
    if args.out is not None:
        try:  # fail now, not after the simulations, if DIR cannot be written
            Path(args.out).mkdir(parents=True, exist_ok=True)
        except OSError as e:
            raise UserError(f"--out: cannot create {args.out}: {e.strerror}") from None
    limits = actuator_limits(args)
    preset = resolve_preset(args.preset, None, args.added_mass)  # --added-mass: the wet model
    res = run_compare(taus, args.out, preset_name=preset, duration=duration,
                      figures=not args.no_figures, log=log, limits=limits)
    res.pop("schema", None)
    res.pop("version", None)
    res.update(model_echo(preset))
    if not args.json:
        for r in res["rows"]:
            fl = ", ".join(f"{v:.4f}" for v in r["floors_pp_m"])
            acc = r.get("floors_accel_peak_m_s2")  # absolute floor accelerations
            acc = "" if not acc or r["diverged"] else (
                "  a_max [" + ", ".join(f"{v:.4g}" for v in acc) + "] m/s^2")
            dm = r["delay_margin_s"]
            if r["diverged"]:
                fl = f"diverged at {r['diverged_at_s']:.4g} s"
            hit = "  STROKE LIMIT HIT" if r.get("stroke_limit_hit") else ""
            ur = f"{r['control_range_n']:.4g}" if "actuators" not in r else \
                "[" + ", ".join(f"{a['control_range_n']:.4g}" for a in r["actuators"]) + "]"
            print(f"{r['controller']:16s} tau {r['tau_s']:.3f} s  floors [{fl}] m{acc}  "
                  f"u_r {ur} N  exact delay margin "
                  f"{'-' if dm is None else format(dm, '.6f')} s{hit}")
        if res.get("skipped"):
            print(f"skipped (one-actuator designs, {res['actuators']} actuators): "
                  + ", ".join(res["skipped"]))
    return res
