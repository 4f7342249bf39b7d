"""``jacketctl sweep``: run or resume a grid / Monte Carlo sweep
(:mod:`jacketctl.studies.sweep`)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from .args import UserError

_SWEEP_HELP = """\
Run or resume a sweep; every key and column is described in docs/sweep.md.

CONFIG.toml (SI units, rad/s; every key optional):
  name, preset (default paper-calibrated), duration_s (default: the preset's),
  window_s = [a, b] (default: the preset's window scaled with duration_s),
  dt, batch_size, method = simulate (default: a time-domain run per case) |
  spectral (the spectral sea-state analysis per case: an irregular sea, no
  duration_s / window_s / dt)
  [grid]         controller = [paper-sfc | sfc | ddsfc | passive | FILE | 6 numbers],
                 tau_s = [...], mu = [...]          (Cartesian product)
                 several actuators (a preset with m TMDs): FILE is an m x n gain
                 file; tau_s is the common delay of every channel, or delays_s =
                 [[tau_1, ..., tau_m], ...] (a delay per channel) in its place
  [wave]         kind = regular | jonswap | pm | none; regular: height_m,
                 frequency_rad_s, wavenumber = preset | dispersion;
                 jonswap/pm: hs_m, tp_s, gamma, seed, components
  [monte_carlo]  samples, seed, distribution = uniform | normal, include_nominal,
                 tmd_consistent, [monte_carlo.perturb] NAME = r,
                 [monte_carlo.ranges] AXIS = [lo, hi]
  [design]       redesign = [mu | platform | tau], mu, ddsfc_tau_s, solver, cache_dir
  [spectral]     storm_duration_s (default 10800), max_iter, tol, relax
                 (method = spectral only)

Output DIR: results.parquet and results.csv (one row per case), figures/*.png,
summary.json, config.toml, parts/ (what a resumed sweep reads).
Columns: the case's inputs (sample, controller, tau_s, mu, wave point, platform
factors), floor<j>_pp_m, floor<j>_rms_m, floor<j>_sig_pp_m, floor<j>_max_m,
control_range_n, control_rms_n, stroke_range_m, stroke_rms_m, diverged,
diverged_at_s, delay_margin_s, stable, floor<j>_accel_peak_m_s2, floor<j>_accel_peak_g,
floor<j>_accel_rms_m_s2, floor<j>_accel_rms_g, gain_1..n, steps, warnings (the
case's warnings, "; "-joined; each distinct one is printed once), wall_s, error.
Several actuators: gain_<r>_<c> (row r, column c of the m x n gain),
act<j>_control_range_n, _control_rms_n, act<j>_stroke_range_m, _stroke_rms_m per
actuator j (control_range_n, ... hold the largest actuator's); with delays_s:
tau<j>_s (tau_s is the largest) and rightmost_root_re_1_s; method = spectral
takes one actuator so far.
method = spectral: the same names where a quantity means the same (floor<j>_rms_m,
floor<j>_sig_pp_m, control_rms_n, stroke_rms_m, floor<j>_accel_rms_m_s2, _g,
delay_margin_s, stable), and floor<j>_mean_m, _std_m, _expected_max_m,
_zero_crossing_hz, control_/stroke_ mean, std, sig_pp, expected_max,
floor<j>_accel_sig_pp_m_s2, _accel_expected_max_m_s2, _g, power_mean_w,
iterations, converged, spectral_status, spectral_reason, method.
--json: {"name", "method", "out", "backend", "cases", "run", "reused", "failed",
"designs", "wall_s", "files", "errors"}; exit 3 when every case failed.
"""


_MAX_WARNINGS = 10  # distinct case warnings printed; all are in the table and the JSON


def add_parser(sub: Any) -> None:
    """``jacketctl sweep``: its options."""
    p = sub.add_parser("sweep", help="grid / Monte Carlo sweep over delay, controller, sea "
                       "state and platform uncertainty (locally or on a Dask cluster)",
                       description=_SWEEP_HELP,
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("sweep_config", metavar="CONFIG.toml", help="sweep configuration")
    p.add_argument("--backend", default="local", choices=("local", "dask"),
                   help="local: joblib on all cores (default); dask: a Dask cluster")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="Dask scheduler address (default: start a LocalCluster)")
    p.add_argument("--out", default=None, metavar="DIR", help="output directory "
                   "(default ./sweep-NAME); an existing one is resumed")
    p.add_argument("--jobs", type=int, default=-1, metavar="N",
                   help="local processes or LocalCluster workers (default: all cores)")
    p.add_argument("--retry-failed", action="store_true", help="run failed cases again")
    p.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    p.add_argument("--json", action="store_true", help="print strict JSON with stable keys")


def cmd_sweep(args) -> dict[str, Any]:
    """Run or resume a sweep (see :mod:`jacketctl.studies.sweep`)."""
    from ..studies.sweep import copy_config, load_config, run_sweep

    if args.scheduler is not None and args.backend != "dask":
        raise UserError("--scheduler: needs --backend dask")
    cfg = load_config(args.sweep_config)
    out = Path(args.out if args.out is not None else f"sweep-{cfg.name}")
    from ..model.presets import get_preset

    sweep_warn: list[str] = []
    if cfg.method == "simulate":  # the spectral method has no run (no steps, no duration)
        duration = (cfg.duration_s if cfg.duration_s is not None
                    else get_preset(cfg.preset).duration_s)
        from ..simulation.kernel import DEFAULT_DT, check_steps

        check_steps(duration, cfg.dt or DEFAULT_DT, "sweep")  # refused now, not in every case
        sweep_warn = [f"grid.tau_s = {t:g} s >= duration {duration:g} s: the delayed control "
                      "never acts during those runs" for t in cfg.tau_s if t >= duration]
        sweep_warn += [f"grid.delays_s = {list(v)}: a delay >= duration {duration:g} s: that "
                       "channel's control never acts during those runs"
                       for v in cfg.delays_s if max(v) >= duration]
    for w in sweep_warn:
        print(f"jacketctl: warning: {w}", file=sys.stderr)
    quiet = args.json
    log = (lambda m: None) if quiet else (lambda m: print(f"jacketctl: {m}", file=sys.stderr))
    res = run_sweep(cfg, out, backend=args.backend, scheduler=args.scheduler, n_jobs=args.jobs,
                    progress=None if not quiet else False, retry_failed=args.retry_failed,
                    figures=not args.no_figures, log=log)
    copy_config(args.sweep_config, out)
    # the cases' warnings: each distinct message once (a worker does not print them)
    case_warn = list(res.warnings)
    for w in case_warn[:_MAX_WARNINGS]:
        print(f"jacketctl: warning: {w}", file=sys.stderr)
    if len(case_warn) > _MAX_WARNINGS:
        print(f"jacketctl: warning: ... and {len(case_warn) - _MAX_WARNINGS} more distinct "
              f"warnings (the table's warnings column)", file=sys.stderr)
    sweep_warn = sweep_warn + case_warn
    payload = {"name": cfg.name, "method": cfg.method, "out": str(res.out),
               "backend": res.backend,
               "cases": res.n_cases, "run": res.n_run, "reused": res.n_reused,
               "failed": res.n_failed, "designs": res.n_designs, "wall_s": res.wall_s,
               "files": res.files,
               "errors": sorted({r["error"] for r in res.rows if r.get("error")})[:20],
               "warnings": sweep_warn}
    if not args.json:
        print(f"sweep {cfg.name}: {res.n_cases} cases ({res.n_run} run, {res.n_reused} from "
              f"disk), {res.n_failed} failed, {res.wall_s:.1f} s on {res.backend}")
        for e in payload["errors"][:5]:
            print(f"  failed: {e}")
        print(f"table: {res.files['parquet']} / {res.files['csv']}")
    if res.n_cases and res.n_failed == res.n_cases:
        payload["error"] = f"every case failed (first: {payload['errors'][0]})"
        payload["_exit"] = 3
    return payload
