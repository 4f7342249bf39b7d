"""``jacketctl delays``: certified delay, exact margin and simulated bound of every design
(:mod:`jacketctl.studies.delay_conditions`)."""

from __future__ import annotations

from typing import Any

from ..synthesis.errors import DesignError
from .args import (
    CALIBRATED_ONLY,
    ComputationError,
    add_common,
    add_redesign_option,
    refuse_uncalibrated,
    stderr_log,
)


def add_parser(sub: Any) -> None:
    """``jacketctl delays``: its options."""
    p = sub.add_parser("delays", help="certified delay (Jensen, Wirtinger, Bessel-Legendre), "
                       "exact margin and simulated bound of every design")
    add_common(p, config=False, preset="paper-calibrated", preset_help=CALIBRATED_ONLY)
    p.add_argument("--quick", action="store_true",
                   help="5 ms delay grid for the simulated bounds (instead of 1 ms)")
    p.add_argument("--no-cache", action="store_true", help="redesign instead of using the cache")
    add_redesign_option(p)


def cmd_delays(args) -> dict[str, Any]:
    """Delay tolerance of every design (see :mod:`jacketctl.studies.delay_conditions`)."""
    from ..studies.delay_conditions import DelaysSettings, run_delays

    refuse_uncalibrated("delays", args.preset)
    settings = DelaysSettings(preset=args.preset, grid_step_s=0.005 if args.quick else 0.001,
                              use_cache=not args.no_cache, redesign=args.redesign)
    log = stderr_log
    try:
        res = run_delays(settings, log=log)
    except DesignError as e:  # a design that did not certify: exit 3
        raise ComputationError(str(e)) from None
    if not args.json:
        sim = res["simulation"]
        print(f"preset {res['preset']}, mu = {res['mu']:g}; simulated bounds: "
              f"{sim['duration_s']:g} s runs, window {sim['window_s']} s, grid "
              f"{sim['grid_step_s'] * 1e3:g} ms")
        for r in res["designs"]:
            c = r["certified_delay_s"]
            dm, sb = r["delay_margin_s"], r["simulated_bound_s"]
            print(f"  {r['name']:22s} certified J/W/BL {c['jensen']:.4f}/{c['wirtinger']:.4f}/"
                  f"{c['bessel-legendre']:.4f} s, exact {'inf' if dm is None else f'{dm:.4f}'}"
                  f" s, simulated {'-' if sb is None else f'{sb:.3f}'} s, tau=0 floors "
                  + ", ".join(f"{v:.4f}" for v in r["tau0_floors_pp_m"])
                  + f" m, u_r {r['tau0_control_range_n']:.4g} N")
        print(f"  DDSFC design: {res['ddsfc_design']['made']}")
    return res
