"""Command-line interface: a thin layer over the library.

Exit codes: 0 success, 2 user mistake (bad option, file, gain, preset, value),
3 computation that fails (e.g. a gain that does not stabilise the delay-free loop).
Every command has ``--json`` (strict JSON: non-finite numbers become ``null``);
every JSON object carries ``"schema": 1`` and ``"version"``.

Heavy modules (numba via ``simulate``, cvxpy via the designs) are imported inside
the commands that use them, so ``--help``, ``model`` and ``margin`` start fast.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import Any

SCHEMA = 1

# Options whose value may start with '-' (negative numbers): argparse would take
# "-12218,1066,..." for an option, so such values are glued on as "--opt=value".
_VALUE_OPTS = ("--gain", "--x0", "--tau", "--window", "--force", "--roots-at", "--tau-max",
               "--duration", "--dt", "--tau-profile")


class UserError(Exception):
    """A mistake in what the user asked for: exit 2."""


class ComputationError(Exception):
    """A computation that could not be done for valid input: exit 3."""


def _version() -> str:
    from . import __version__

    return __version__


# ---------------------------------------------------------------- JSON output
def _dumps(obj: Any) -> str:
    from .jsonsafe import jsonable

    return json.dumps(jsonable(obj), allow_nan=False, indent=2)


def _envelope(payload: dict[str, Any]) -> dict[str, Any]:
    return {"schema": SCHEMA, "version": _version(), **payload}


# ------------------------------------------------------------ option parsing
class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # one line, no usage dump
        raise UserError(f"{self.prog}: {message}")


def _floats(text: str, what: str, n: int | None = None) -> list[float]:
    parts = [p.strip() for p in text.split(",")]
    out = []
    for p in parts:
        try:
            v = float(p)
        except ValueError:
            raise UserError(f"{what}: {p!r} is not a number") from None
        if not math.isfinite(v):
            raise UserError(f"{what}: {p!r} is not a finite number")
        out.append(v)
    if n is not None and len(out) != n:
        raise UserError(f"{what}: expected {n} comma-separated numbers, got {len(out)}")
    return out


def _glue_values(argv: Sequence[str]) -> list[str]:
    out: list[str] = []
    it = iter(range(len(argv)))
    for i in it:
        tok = argv[i]
        if tok in _VALUE_OPTS and i + 1 < len(argv):
            out.append(f"{tok}={argv[i + 1]}")
            next(it, None)
        else:
            out.append(tok)
    return out


def _common(p: argparse.ArgumentParser) -> None:
    p.add_argument("--preset", default="paper", metavar="NAME",
                   help="built-in parameter set (default: paper)")
    p.add_argument("--config", metavar="FILE",
                   help="TOML file with flat keys overriding the preset (w1, xi1, wT, mT, KT, ...)")
    p.add_argument("--json", action="store_true", help="print strict JSON with stable keys")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="jacketctl",
        description="Active vibration control of an offshore jacket platform with an active "
        "TMD whose actuator acts with a time delay (SI units; frequencies in rad/s).",
    )
    parser.add_argument("--version", action="version", version=f"jacketctl {_version()}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)

    p = sub.add_parser("model", help="state-space matrices A, B, D of eqs. (3)-(4)")
    _common(p)

    p = sub.add_parser("margin", help="exact delay margin of u(t) = K x(t - tau)")
    _common(p)
    p.add_argument("--gain", required=True, metavar="G",
                   help="named gain (paper-sfc), TOML file with gain = [...], or 6 numbers a,b,...")
    p.add_argument("--tau-max", type=str, default="1.0", metavar="S",
                   help="list crossings and stability intervals up to this delay (s, default 1)")
    p.add_argument("--roots-at", type=str, default=None, metavar="TAU",
                   help="also give the rightmost characteristic roots at this delay (s)")
    p.add_argument("--n-roots", type=int, default=6, metavar="N",
                   help="number of rightmost roots with --roots-at (default 6)")

    p = sub.add_parser("simulate", help="closed-loop delay-differential simulation and metrics")
    _common(p)
    p.add_argument("--gain", required=True, metavar="G", help="as for margin")
    p.add_argument("--tau", default=None, metavar="T[,T2,...]", help="actuator delay(s), s")
    p.add_argument("--tau-profile", default=None, metavar="SPEC",
                   help="time-varying delay instead of --tau: sin:TAU0:AMP:W (tau0 + amp "
                   "sin(w t); s, s, rad/s) | random:TAUMIN:TAUMAX:RATE:SEED[:KNOT_DT] (seeded "
                   "piecewise-linear walk, |tau'| <= RATE < 1)")
    p.add_argument("--duration", default=None, metavar="S",
                   help="simulated time, s (default: the preset's measuring choice)")
    p.add_argument("--x0", default=None, metavar="V1,...", help="initial state (default 0)")
    p.add_argument("--force", default="none", metavar="SPEC",
                   help="external force: none | harmonic:AMP:FREQ:MODE | wave (the preset's "
                   "Morison wave force) | wave:FILE:key=value... (default none)")
    p.add_argument("--dt", default=None, metavar="DT", help="integration step, s")
    p.add_argument("--window", default=None, metavar="A,B",
                   help="measuring window, s (default: the whole run)")
    p.add_argument("--output", default=None, metavar="CSV",
                   help="write the trajectory (t, x1..xn, u, f1..fN); one file per tau")
    p.add_argument("--jobs", type=int, default=-1, metavar="N",
                   help="parallel workers for several taus (default: all cores)")

    p = sub.add_parser("design", help="design a certified state feedback (SFC or DDSFC)")
    dsub = p.add_subparsers(dest="design_kind", metavar="KIND", parser_class=_Parser)
    q = dsub.add_parser("sfc", help="delay-free state feedback of LMI (8), Proposition 1")
    _common(q)
    q.add_argument("--mu", default=None, metavar="MU",
                   help="bound of the nonlinear force, eq. (5) (default: the preset's, 0.8)")
    q.add_argument("--solver", default="CLARABEL", metavar="NAME",
                   help="CLARABEL (default), SCS or MOSEK")
    q.add_argument("--objective", default="feasp", choices=("feasp", "min-gain"),
                   help="feasp: most negative max eigenvalue of (8) (MATLAB feasp); "
                   "min-gain: smallest ||Kb|| with a fixed margin on (8)")
    q.add_argument("--save", default=None, metavar="FILE",
                   help="write gain + certificate + provenance (.toml, .json or .mat)")
    q = dsub.add_parser("ddsfc", help="delay-dependent state feedback, Propositions 2-3 (CCL)")
    _common(q)
    q.add_argument("--tau", default=None, metavar="S", help="design delay, s")
    q.add_argument("--max-tau", action="store_true",
                   help="find the largest delay whose design is certified (bisection)")
    q.add_argument("--tol", default="0.001", metavar="S", help="bisection tolerance, s")
    q.add_argument("--mu", default=None, metavar="MU",
                   help="bound of the nonlinear force, eq. (5) (default: the preset's, 0.8)")
    q.add_argument("--max-iter", type=int, default=500, metavar="N",
                   help="cone complementarity iterations (default 500)")
    q.add_argument("--solver", default="CLARABEL", metavar="NAME",
                   help="CLARABEL (default), SCS or MOSEK")
    q.add_argument("--save", default=None, metavar="FILE",
                   help="write gain + certificate + provenance (.toml, .json or .mat)")

    p = sub.add_parser("verify", help="check a certificate of (8) or (22) for a gain")
    _common(p)
    p.add_argument("--gain", required=True, metavar="G", help="as for margin")
    p.add_argument("--tau", default="0", metavar="S",
                   help="delay the certificate must cover, s (0: LMI (8) if no Q, R)")
    p.add_argument("--certificate", required=True, metavar="FILE",
                   help="design file (.toml/.json/.mat) with certificate P [, Q, R]")
    p.add_argument("--mu", default=None, metavar="MU",
                   help="bound of eq. (5) (default: the file's, else the preset's)")

    p = sub.add_parser("calibrate", help="fit the wave-force scale and floor mode shapes to the "
                       "source's Table 1 and write the paper-calibrated preset")
    _common(p)
    p.add_argument("--kinematics", default=None, choices=("engineering", "potential"),
                   help="fit one form only (default: engineering, then potential if needed)")
    p.add_argument("--out", default=None, metavar="FILE",
                   help="write the preset here instead of the package's data directory")

    p = sub.add_parser("delays", help="certified delay (Jensen, Wirtinger, Bessel-Legendre), "
                       "exact margin and simulated bound of every design")
    _common(p)
    p.add_argument("--quick", action="store_true",
                   help="5 ms delay grid for the simulated bounds (instead of 1 ms)")
    p.add_argument("--no-cache", action="store_true", help="redesign instead of using the cache")

    p = sub.add_parser("reproduce", help="reproduce the source's Section 5 (tables, delay "
                       "bounds, figures) side by side with its numbers")
    _common(p)
    p.add_argument("--out", default="jacketctl-reproduce", metavar="DIR",
                   help="output directory (default ./jacketctl-reproduce)")
    p.add_argument("--quick", action="store_true",
                   help="5 ms delay grids for the simulated bounds (instead of 1 ms)")
    p.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    p.add_argument("--redesign", action="store_true",
                   help="design DDSFC anew instead of using the design file shipped with "
                   "jacketctl (its certificate is re-checked either way)")

    p = sub.add_parser("sweep", help="grid / Monte Carlo sweep over delay, controller, sea "
                       "state and platform uncertainty (locally or on a Dask cluster)")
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

    p = sub.add_parser("compare", help="every controller (passive, bare, SFC, LQR, Hinf, DOFC, "
                       "ISMC, NLC) over a delay grid")
    _common(p)
    p.set_defaults(preset="paper-calibrated")
    p.add_argument("--tau", default=None, metavar="LIST",
                   help="delays in s, comma-separated (default 0,0.01,...,0.12)")
    p.add_argument("--duration", default=None, metavar="S",
                   help="run length, s (default: the preset's)")
    p.add_argument("--out", default=None, metavar="DIR",
                   help="write compare.json/.csv/.md/.png here")
    p.add_argument("--no-figures", action="store_true", help="skip the PNG figure")
    p.add_argument("--force-max", default=None, metavar="N",
                   help="actuator force limit |u| <= N (saturation)")
    p.add_argument("--rate-max", default=None, metavar="N/S",
                   help="actuator force-rate limit |du/dt| <= N/s")
    p.add_argument("--stroke-max", default=None, metavar="M",
                   help="TMD stroke limit |zT - xd| <= M (reported when hit)")
    return parser


def _scalar(text: str | None, what: str, *, positive: bool = False,
            nonnegative: bool = False) -> float | None:
    if text is None:
        return None
    (v,) = _floats(text, what, 1)
    if positive and v <= 0:
        raise UserError(f"{what}: must be > 0, got {v:g}")
    if nonnegative and v < 0:
        raise UserError(f"{what}: must be >= 0, got {v:g}")
    return v


# ---------------------------------------------------------------- commands
def _platform(args):
    from .presets import get_preset, resolve_platform

    preset = get_preset(args.preset)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        plat = resolve_platform(args.preset, args.config)
        plat.check_consistency()
    msgs = [str(w.message) for w in caught]
    for m in msgs:
        print(f"jacketctl: warning: {m}", file=sys.stderr)
    return preset, plat, msgs


def _gain(spec: str, n: int):
    from .gains import parse_gain

    return parse_gain(spec, n)


def cmd_model(args) -> dict[str, Any]:
    import numpy as np

    preset, plat, msgs = _platform(args)
    A, B, D = plat.matrices()
    ev = np.linalg.eigvals(A)
    ev = ev[np.lexsort((ev.imag, ev.real))]
    payload = {
        "preset": preset.name,
        "A": A, "B": B, "D": D,
        "C": plat.output_matrix(),
        "params": plat.to_flat(),
        "floor_names": list(plat.floor_names),
        "state": _state_names(plat.n_modes),
        "open_loop_eigenvalues": [[z.real, z.imag] for z in ev],
        "consistency": plat.consistency(),
        "warnings": msgs,
    }
    if not args.json:
        np.set_printoptions(precision=6, suppress=False, linewidth=120)
        print(f"preset: {preset.name} -- {preset.description}")
        print("state x = [" + ", ".join(payload["state"]) + "]")
        for k, v in plat.to_flat().items():
            print(f"  {k:12s} = {v}")
        print("A =\n" + np.array2string(A, precision=6))
        print("B =", np.array2string(B, precision=6))
        print("D =\n" + np.array2string(D, precision=1))
        print("open-loop eigenvalues (1/s):")
        for z in ev:
            print(f"  {z.real: .6f} {z.imag:+.6f}j")
    return payload


def _state_names(n_modes: int) -> list[str]:
    names = []
    for i in range(n_modes):
        names += [f"z{i + 1}", f"z{i + 1}'"]
    return names + ["zT", "zT'"]


def cmd_margin(args) -> dict[str, Any]:
    from . import delay

    _, plat, msgs = _platform(args)
    A, B, _ = plat.matrices()
    K = _gain(args.gain, plat.n_states)
    tau_max = _scalar(args.tau_max, "--tau-max", positive=True)
    roots_at = _scalar(args.roots_at, "--roots-at", nonnegative=True)
    if args.n_roots < 1:
        raise UserError("--n-roots: must be >= 1")
    res = delay.delay_analysis(A, B, K, tau_max=tau_max)
    if not res.stable_at_zero:
        raise ComputationError(
            f"the gain does not stabilise the delay-free loop: A + B K has "
            f"{res.unstable_at_zero} eigenvalue(s) with Re >= 0, so no delay margin exists"
        )
    payload: dict[str, Any] = {
        "gain": K,
        "delay_margin_s": res.delay_margin,
        "crossover_rad_s": res.crossover,
        "stable_at_zero": res.stable_at_zero,
        "delay_independent": res.delay_independent,
        "crossing_frequencies_rad_s": list(res.crossing_frequencies),
        "crossings": [
            {"omega_rad_s": c.omega, "tau_s": c.tau, "direction": c.direction}
            for c in res.crossings
        ],
        "stability_intervals": [list(iv) for iv in res.stability_intervals],
        "tau_max_s": res.tau_max,
        "warnings": msgs,
    }
    roots = None
    if roots_at is not None:
        roots = delay.characteristic_roots(A, B, K, roots_at, n_roots=args.n_roots)
        payload["roots_at_s"] = roots_at
        payload["roots"] = [[z.real, z.imag] for z in roots]
    if not args.json:
        if res.delay_margin is None:
            print("delay-independent: |L(j w)| < 1 at every frequency, stable for every tau >= 0")
        else:
            print(f"delay margin: {res.delay_margin:.9f} s "
                  f"(roots cross at +-j {res.crossover:.6f} rad/s)")
        print("gain crossings |K (jwI - A)^-1 B| = 1 at w (rad/s): "
              + (", ".join(f"{w:.6f}" for w in res.crossing_frequencies) or "none"))
        if res.crossings:
            print(f"root crossings for 0 <= tau <= {res.tau_max:g} s:")
            for c in res.crossings:
                print(f"  tau = {c.tau:.9f} s  w = {c.omega:.6f} rad/s  {c.direction}")
        print("stability intervals (s): "
              + (", ".join(f"[{a:.9f}, {b:.9f}]" for a, b in res.stability_intervals) or "none"))
        if roots is not None:
            print(f"rightmost characteristic roots at tau = {roots_at:g} s:")
            for z in roots:
                print(f"  {z.real: .9f} {z.imag:+.9f}j")
    return payload


def _simulation_inputs(args, preset, plat):
    n = plat.n_states
    K = _gain(args.gain, n)
    if getattr(args, "tau_profile", None) is not None:
        if args.tau is not None:
            raise UserError("give --tau or --tau-profile, not both")
        from .delays_tv import parse_tau_profile

        try:
            taus = [parse_tau_profile(args.tau_profile)]
        except ValueError as e:
            raise UserError(f"--tau-profile: {e}") from None
    elif args.tau is None:
        raise UserError("simulate: give --tau T[,T2,...] or --tau-profile SPEC")
    else:
        taus = _floats(args.tau, "--tau")
    for t in taus:
        if isinstance(t, float) and t < 0:
            raise UserError(f"--tau: delays must be >= 0, got {t:g}")
    duration = _scalar(args.duration, "--duration", positive=True) or preset.duration_s
    dt = _scalar(args.dt, "--dt", positive=True)
    x0 = None if args.x0 is None else _floats(args.x0, "--x0", n)
    window = preset.window_s if args.duration is None else None
    if window is not None and window[1] > duration:
        window = None
    if args.window is not None:
        a, b = _floats(args.window, "--window", 2)
        if not (0.0 <= a < b <= duration):
            raise UserError(
                f"--window: need 0 <= A < B <= duration ({duration:g} s), got {a:g},{b:g}"
            )
        window = (a, b)
    return K, taus, duration, dt, x0, window


def _run_simulations(plat, K, taus, *, duration, x0, force, dt, window, jobs):
    from .metrics import measure
    from .simulate import simulate_batch

    A, B, D = plat.matrices()
    results = simulate_batch(A, B, D, [(K, t) for t in taus], duration=duration, x0=x0,
                             force=force, dt=dt, n_jobs=jobs)
    C = plat.output_matrix()
    s = plat.stroke_vector()
    rows = []
    for tau, r in zip(taus, results, strict=True):
        win = window if window is not None else (0.0, duration)
        if r.diverged:
            # Measure over what exists; the window is clipped to the run.
            end = float(r.t[-1])
            win = (min(win[0], end), min(win[1], end))
        m = measure(r, C, s, win if win[0] < win[1] else None)
        rows.append(
            {
                "tau_s": tau if r.profile is None else r.tau,  # time-varying: upper bound
                **({"tau_profile": r.profile.spec} if r.profile is not None else {}),
                "duration_s": duration,
                "window_s": list(m.window),
                "floors_pp_m": m.floors_pp,
                "control_range_n": m.control_range,
                "stroke_range_m": m.stroke_range,
                "diverged": r.diverged,
                "diverged_at_s": r.diverged_at,
                "wall_s": r.wall_s,
                "floor_names": list(plat.floor_names),
                "floors_rms_m": m.floors_rms,
                "control_rms_n": m.control_rms,
                "stroke_rms_m": m.stroke_rms,
                "dt_s": r.dt,
                "steps": int(len(r.t) - 1),
            }
        )
    return results, rows


def _write_csv(path: Path, r, n_modes: int) -> None:
    import numpy as np

    n = r.x.shape[1]
    header = ["t"] + [f"x{i + 1}" for i in range(n)] + ["u"] + [f"f{i + 1}" for i in range(n_modes)]
    data = np.column_stack([r.t, r.x, r.u, r.f])
    try:
        np.savetxt(path, data, delimiter=",", header=",".join(header), comments="", fmt="%.17g")
    except OSError as e:
        raise UserError(f"--output: cannot write {path}: {e.strerror}") from None


def _csv_paths(output: str, taus: list[float]) -> list[Path]:
    p = Path(output)
    if len(taus) == 1:
        return [p]
    suffix = p.suffix or ".csv"
    return [p.with_name(f"{p.stem}_tau{t:.6g}{suffix}") for t in taus]


def cmd_simulate(args) -> list[dict[str, Any]]:
    preset, plat, msgs = _platform(args)
    K, taus, duration, dt, x0, window = _simulation_inputs(args, preset, plat)
    force = _force(args.force, preset, plat)
    if args.output is not None:
        out_dir = Path(args.output).parent
        if not out_dir.is_dir():
            raise UserError(f"--output: directory {out_dir} does not exist")
    results, rows = _run_simulations(plat, K, taus, duration=duration, x0=x0, force=force,
                                     dt=dt, window=window, jobs=args.jobs)
    if args.output is not None:
        for path, r, row in zip(_csv_paths(args.output, taus), results, rows, strict=True):
            _write_csv(path, r, plat.n_modes)
            row["output"] = str(path)
    if not args.json:
        names = plat.floor_names
        head = f"{'tau (s)':>10} " + " ".join(f"{'pp ' + nm + ' (m)':>16}" for nm in names)
        head += f" {'u range (N)':>14} {'stroke (m)':>12}  status"
        print(f"force: {force.spec}; duration {duration:g} s; window "
              f"{rows[0]['window_s'][0]:g}..{rows[0]['window_s'][1]:g} s" if rows else "")
        print(head)
        for row in rows:
            status = (f"DIVERGED at t = {row['diverged_at_s']:.4f} s" if row["diverged"] else "ok")
            pp = " ".join(f"{v:16.6g}" for v in row["floors_pp_m"])
            print(f"{row['tau_s']:10.6g} {pp} {row['control_range_n']:14.6g} "
                  f"{row['stroke_range_m']:12.6g}  {status}")
    return rows


def _force(spec: str, preset, plat):
    """The --force model; plain ``wave`` is the preset's wave force."""
    from .forces import ForceError, parse_force

    if spec.strip() == "wave":
        try:
            return preset.wave_force(plat)
        except ForceError:
            raise
        except ValueError as e:
            raise UserError(f"--force wave: {e}") from None
    return parse_force(spec, plat.n_modes)


def cmd_calibrate(args) -> dict[str, Any]:
    from . import calibrate as cal

    if args.preset != "paper" or args.config is not None:
        raise UserError("calibrate fits the 'paper' preset; --preset/--config do not apply")
    bar = _Progress(not args.json, "calibrate")
    try:
        chosen, fits = cal.calibrate(
            kinematics=args.kinematics,
            progress=lambda kin, i, r: bar(i, r, float("nan")),
        )
    finally:
        bar.close()
    try:
        path = cal.write_preset(chosen, fits, args.out)
    except OSError as e:
        raise UserError(f"cannot write the preset: {e}") from None
    doc = cal.preset_document(chosen, fits)
    payload = {
        "preset_file": str(path),
        "kinematics": chosen.kinematics,
        "values": chosen.values,
        "residuals": chosen.residuals,
        "max_abs_residual": chosen.max_abs_residual,
        "within_2_percent": chosen.within_tolerance,
        "flagged": not chosen.within_tolerance,
        "identifiability": chosen.identifiability,
        "fits": doc["calibration"]["fits"],
        "measuring": doc["calibration"]["measuring"],
    }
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
        print("pinned by the data (1-sigma < 5 % per 1 % target error): "
              + ", ".join(chosen.identifiability["pinned"]))
        if not chosen.within_tolerance:
            print("FLAGGED: the 2 % target was not reached within the bounds")
        print(f"wrote {path}")
    return payload


def cmd_sweep(args) -> dict[str, Any]:
    """Run or resume a sweep (see :mod:`jacketctl.sweep`)."""
    from .sweep import copy_config, load_config, run_sweep

    if args.scheduler is not None and args.backend != "dask":
        raise UserError("--scheduler: needs --backend dask")
    cfg = load_config(args.sweep_config)
    out = Path(args.out if args.out is not None else f"sweep-{cfg.name}")
    quiet = args.json
    log = (lambda m: None) if quiet else (lambda m: print(f"jacketctl: {m}", file=sys.stderr))
    res = run_sweep(cfg, out, backend=args.backend, scheduler=args.scheduler, n_jobs=args.jobs,
                    progress=None if not quiet else False, retry_failed=args.retry_failed,
                    figures=not args.no_figures, log=log)
    copy_config(args.sweep_config, out)
    payload = {"name": cfg.name, "out": str(res.out), "backend": res.backend,
               "cases": res.n_cases, "run": res.n_run, "reused": res.n_reused,
               "failed": res.n_failed, "designs": res.n_designs, "wall_s": res.wall_s,
               "files": res.files,
               "errors": sorted({r["error"] for r in res.rows if r.get("error")})[:20]}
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


def cmd_reproduce(args) -> dict[str, Any]:
    """The source's Section 5 end to end (see :mod:`jacketctl.reproduce`)."""
    from .reproduce import ReproduceSettings, run_reproduce

    if args.config is not None:
        raise UserError("reproduce runs a preset as it is: --config does not apply")
    preset = "paper-calibrated" if args.preset == "paper" else args.preset
    try:  # fail now, not after the simulations, if DIR cannot be written
        Path(args.out).mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise UserError(f"--out: cannot create {args.out}: {e.strerror}") from None
    settings = ReproduceSettings(preset=preset, grid_step_s=0.005 if args.quick else 0.001,
                                 figures=not args.no_figures, redesign=args.redesign)
    quiet = args.json and not sys.stderr.isatty()
    log = (lambda m: None) if quiet else (lambda m: print(f"jacketctl: {m}", file=sys.stderr))
    from .synthesis.errors import DesignError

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


def _check_payload(chk) -> dict[str, Any]:
    return {
        "certified": chk.certified,
        "lmi_max_eig": chk.lmi_max_eig,
        "lmi_norm": chk.lmi_norm,
        "min_eigs": chk.min_eigs,
        "closed_loop_abscissa": chk.closed_loop_abscissa,
        "reasons": list(chk.reasons),
    }


def cmd_verify(args) -> dict[str, Any]:
    import numpy as np

    from .designfile import DesignFileError, load_design
    from .synthesis.certificates import check_ddsfc, check_sfc

    preset, plat, msgs = _platform(args)
    A, B, D = plat.matrices()
    n = plat.n_states
    K = _gain(args.gain, n)
    tau = _scalar(args.tau, "--tau", nonnegative=True)
    try:
        doc = load_design(args.certificate)
    except DesignFileError as e:
        raise UserError(str(e)) from None
    cert = doc["certificate"]
    mu = _scalar(args.mu, "--mu", positive=True)
    if mu is None:
        mu = doc["mu"] if doc["mu"] is not None else preset.mu
    for name, M in cert.items():
        if name in ("P", "Q", "R") and M.shape != (n, n):
            raise UserError(f"--certificate: {name} must be {n} x {n}, got {M.shape}")
    if "P" not in cert:
        raise UserError(f"--certificate: {args.certificate} has no certificate matrix P")
    if "Q" in cert and "R" in cert:
        condition = "(22)"
        chk = check_ddsfc(A, B, D, K, cert["P"], cert["Q"], cert["R"], tau, mu)
    else:
        if tau != 0.0:
            raise UserError(
                "--certificate: a certificate of (8) (P only) proves stability at tau = 0 only; "
                "a delay needs P, Q, R of (22)"
            )
        condition = "(8)"
        # (8) in the barred variables: Pb = P, Kb = K Pb, so the gain under test is used.
        chk = check_sfc(A, B, D, cert["P"], np.asarray(K) @ cert["P"], mu)
    payload = {"gain": K, "tau_s": tau, "mu": mu, "condition": condition,
               **_check_payload(chk), "certificate_file": str(args.certificate),
               "warnings": msgs}
    if not args.json:
        verdict = "CERTIFIED" if chk.certified else "NOT certified"
        print(f"{verdict}: {condition} at tau = {tau:g} s, mu = {mu:g}; max eig "
              f"{chk.lmi_max_eig:.6e} (norm {chk.lmi_norm:.3e})")
        for r in chk.reasons:
            print(f"  - {r}")
    if not chk.certified:
        payload["error"] = "not certified: " + "; ".join(chk.reasons)
        payload["_exit"] = 3
    return payload


def _provenance(preset, plat, **extra) -> dict[str, Any]:
    return {"version": _version(), "preset": preset.name, "params": plat.to_flat(), **extra}


def _save(args, **kw) -> str | None:
    from .designfile import DesignFileError, save_design

    if args.save is None:
        return None
    try:
        return str(save_design(args.save, **kw))
    except DesignFileError as e:
        raise UserError(f"--save: {e}") from None


class _Progress:
    """One-line progress on a terminal (stderr); silent with --json or when piped."""

    def __init__(self, enabled: bool, label: str) -> None:
        self.enabled = enabled and sys.stderr.isatty()
        self.label = label

    def __call__(self, it: int, objective: float, residual: float) -> None:
        if self.enabled:
            print(f"\r{self.label}: iteration {it:4d}  objective {objective:.6e}  "
                  f"residual {residual:.3e}", end="", file=sys.stderr, flush=True)

    def close(self) -> None:
        if self.enabled:
            print(file=sys.stderr)


def cmd_design(args) -> dict[str, Any]:
    if args.design_kind is None:
        raise UserError("design: choose a kind: sfc or ddsfc")
    preset, plat, msgs = _platform(args)
    A, B, D = plat.matrices()
    mu = _scalar(args.mu, "--mu", positive=True)
    mu = preset.mu if mu is None else mu
    solver = args.solver.upper()
    from .synthesis.errors import DesignError

    try:
        if args.design_kind == "sfc":
            return _design_sfc(args, preset, plat, A, B, D, mu, solver, msgs)
        return _design_ddsfc(args, preset, plat, A, B, D, mu, solver, msgs)
    except DesignError as e:
        raise ComputationError(str(e)) from None


def _design_sfc(args, preset, plat, A, B, D, mu, solver, msgs):
    from .synthesis.sfc import design_sfc

    d = design_sfc(A, B, D, mu, objective=args.objective, solver=solver)
    payload = {
        "gain": d.gain,
        "certified": d.certified,
        "lmi_max_eig": d.lmi_max_eig,
        "certificate": {"P": d.Pb, "Kb": d.Kb},
        "solver": d.solver,
        "delay_margin_s": d.delay_margin_s,
        "solve_s": d.solve_s,
        "mu": mu,
        "objective": d.objective,
        "solver_status": d.solver_status,
        "fallback_from": d.fallback_from,
        "messages": list(d.messages) + msgs,
    }
    if not d.certified:
        raise ComputationError(
            f"SFC design not certified: {'; '.join(d.check.reasons) or 'check failed'}"
        )
    payload["saved"] = _save(
        args, gain=d.gain, kind="sfc", tau_s=0.0, mu=mu,
        certificate={"P": d.Pb, "Kb": d.Kb},
        provenance=_provenance(preset, plat, solver=d.solver, objective=d.objective,
                               certified=d.certified, lmi_max_eig=d.lmi_max_eig,
                               delay_margin_s=d.delay_margin_s, condition="(8)"),
    )
    if not args.json:
        print(f"SFC (LMI (8), mu = {mu:g}, objective {d.objective}, solver {d.solver}): "
              f"certified, max eig of (8) = {d.lmi_max_eig:.3e}")
        if d.fallback_from:
            print(f"  note: solver {d.fallback_from} failed, used {d.solver}")
        print("  K = [" + ", ".join(f"{k:.6g}" for k in d.gain) + "]")
        _print_margin(d.delay_margin_s)
        print(f"  solve time {d.solve_s:.3f} s" + (f"; saved {payload['saved']}"
                                                 if payload["saved"] else ""))
    return payload


def _print_margin(margin) -> None:
    if margin is None:
        print("  exact delay margin: none (delay-independent stable)")
    else:
        print(f"  exact delay margin: {margin:.9f} s")


def _design_ddsfc(args, preset, plat, A, B, D, mu, solver, msgs):
    from .synthesis.ddsfc import design_ddsfc, max_certified_delay

    if args.max_iter < 1:
        raise UserError("--max-iter: must be >= 1")
    if args.max_tau:
        if args.tau is not None:
            raise UserError("--max-tau searches the delay: do not give --tau too")
        tol = _scalar(args.tol, "--tol", positive=True)
        r = max_certified_delay(A, B, D, mu, tol=tol, max_iter=args.max_iter, solver=solver)
        d = r.design
        payload = {
            "max_certified_tau_s": r.max_certified_tau,
            "bracket_s": list(r.bracket),
            "gain": None if d is None else d.gain,
            "designs": [{"tau_s": t, "certified": c, "iterations": i} for t, c, i in r.designs],
            "tol_s": r.tol,
            "mu": mu,
            "delay_margin_s": None if d is None else d.delay_margin_s,
            "messages": msgs,
        }
        if d is not None:
            payload["saved"] = _save_ddsfc(args, preset, plat, d, mu)
        if not args.json:
            print(f"largest certified design delay: {r.max_certified_tau:.6g} s "
                  f"(bracket [{r.bracket[0]:.6g}, {r.bracket[1]:.6g}] s, tol {r.tol:g} s)")
            if d is not None:
                print("  K = [" + ", ".join(f"{k:.6g}" for k in d.gain) + "]")
                _print_margin(d.delay_margin_s)
        return payload
    if args.tau is None:
        raise UserError("design ddsfc: give --tau S (or --max-tau)")
    tau = _scalar(args.tau, "--tau", positive=True)
    bar = _Progress(not args.json, f"DDSFC tau = {tau:g} s")
    try:
        d = design_ddsfc(A, B, D, tau, mu, max_iter=args.max_iter, solver=solver, progress=bar)
    finally:
        bar.close()
    if not d.certified:
        raise ComputationError(
            f"DDSFC design not certified: {'; '.join(d.check.reasons) or 'check failed'}"
        )
    payload = {
        "gain": d.gain,
        "tau_s": tau,
        "certified": d.certified,
        "lmi_max_eig": d.lmi_max_eig,
        "certificate": {"P": d.P, "Q": d.Q, "R": d.R},
        "iterations": d.iterations,
        "solver": d.solver,
        "delay_margin_s": d.delay_margin_s,
        "solve_s": d.solve_s,
        "mu": mu,
        "proved_by": d.proved_by,
        "ccl_solver": d.ccl_solver,
        "messages": msgs,
    }
    payload["saved"] = _save_ddsfc(args, preset, plat, d, mu)
    if not args.json:
        print(f"DDSFC (Propositions 2-3, tau = {tau:g} s, mu = {mu:g}, CCL steps by "
              f"{d.ccl_solver}, certificate by {d.solver}): "
              f"certified by {d.proved_by} after {d.iterations} iterations, "
              f"max eig of (22) = {d.lmi_max_eig:.3e}")
        print("  K = [" + ", ".join(f"{k:.6g}" for k in d.gain) + "]")
        _print_margin(d.delay_margin_s)
        print(f"  solve time {d.solve_s:.3f} s" + (f"; saved {payload['saved']}"
                                                 if payload["saved"] else ""))
    return payload


def _save_ddsfc(args, preset, plat, d, mu):
    return _save(
        args, gain=d.gain, kind="ddsfc", tau_s=d.tau, mu=mu,
        certificate={"P": d.P, "Q": d.Q, "R": d.R},
        provenance=_provenance(preset, plat, solver=d.solver, ccl_solver=d.ccl_solver,
                               certified=d.certified,
                               lmi_max_eig=d.lmi_max_eig, iterations=d.iterations,
                               delay_margin_s=d.delay_margin_s, condition="(22)"),
    )


def cmd_compare(args) -> dict[str, Any]:
    """Comparison controllers under delay (see :mod:`jacketctl.compare`)."""
    from .compare import DEFAULT_TAUS, run_compare

    if args.config is not None:
        raise UserError("compare runs a preset as it is: --config does not apply")
    taus = DEFAULT_TAUS if args.tau is None else _floats(args.tau, "--tau")
    if any(t < 0 for t in taus):
        raise UserError("--tau: delays must be >= 0 s")
    duration = _scalar(args.duration, "--duration", positive=True)
    quiet = args.json and not sys.stderr.isatty()
    log = (lambda m: None) if quiet else (lambda m: print(f"jacketctl: {m}", file=sys.stderr))
    if args.out is not None:
        try:  # fail now, not after the simulations, if DIR cannot be written
            Path(args.out).mkdir(parents=True, exist_ok=True)
        except OSError as e:
            raise UserError(f"--out: cannot create {args.out}: {e.strerror}") from None
    lim = [_scalar(v, name, positive=True) for v, name in
           ((args.force_max, "--force-max"), (args.rate_max, "--rate-max"),
            (args.stroke_max, "--stroke-max"))]
    limits = None
    if any(v is not None for v in lim):
        from .controllers import ActuatorLimits

        limits = ActuatorLimits(force_max=lim[0], rate_max=lim[1], stroke_max=lim[2])
    res = run_compare(taus, args.out, preset_name=args.preset, duration=duration,
                      figures=not args.no_figures, log=log, limits=limits)
    res.pop("schema", None)
    res.pop("version", None)
    if not args.json:
        for r in res["rows"]:
            fl = ", ".join(f"{v:.4f}" for v in r["floors_pp_m"])
            dm = r["delay_margin_s"]
            if r["diverged"]:
                fl = f"diverged at {r['diverged_at_s']:.4g} s"
            hit = "  STROKE LIMIT HIT" if r.get("stroke_limit_hit") else ""
            print(f"{r['controller']:16s} tau {r['tau_s']:.3f} s  floors [{fl}] m  "
                  f"u_r {r['control_range_n']:.4g} N  exact delay margin "
                  f"{'-' if dm is None else format(dm, '.6f')} s{hit}")
    return res


def cmd_delays(args) -> dict[str, Any]:
    """Delay tolerance of every design (see :mod:`jacketctl.delays`)."""
    from .delays import DelaysSettings, run_delays

    if args.config is not None:
        raise UserError("delays runs a preset as it is: --config does not apply")
    preset = "paper-calibrated" if args.preset == "paper" else args.preset
    settings = DelaysSettings(preset=preset, grid_step_s=0.005 if args.quick else 0.001,
                              use_cache=not args.no_cache)
    quiet = args.json and not sys.stderr.isatty()
    log = (lambda m: None) if quiet else (lambda m: print(f"jacketctl: {m}", file=sys.stderr))
    from .synthesis.errors import DesignError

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
    return res


_COMMANDS = {"compare": cmd_compare,
             "model": cmd_model, "margin": cmd_margin, "simulate": cmd_simulate,
             "reproduce": cmd_reproduce, "verify": cmd_verify, "design": cmd_design,
             "calibrate": cmd_calibrate, "sweep": cmd_sweep}
_COMMANDS["delays"] = cmd_delays


def _user_error_types() -> tuple[type[BaseException], ...]:
    from .gains import GainError
    from .platform import ParameterError
    from .presets import ConfigError

    types: list[type[BaseException]] = [UserError, GainError, ParameterError, ConfigError]
    try:
        from .forces import ForceError

        types.append(ForceError)
    except ImportError:  # pragma: no cover
        pass
    return tuple(types)


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    want_json = "--json" in argv
    parser = build_parser()
    try:
        args = parser.parse_args(_glue_values(argv))
        if args.command is None:
            parser.print_help()
            return 2
        payload = _COMMANDS[args.command](args)
    except SystemExit as e:  # --help / --version
        return int(e.code or 0)
    except Exception as e:  # noqa: BLE001 - classify, then one line, no traceback
        user = isinstance(e, _user_error_types())
        if not user and not isinstance(e, ComputationError):
            from .delay import NotStabilisingError

            if isinstance(e, NotStabilisingError):
                user = False
            elif isinstance(e, ValueError):
                user = True  # library input validation: the user's numbers
            elif isinstance(e, OSError) and e.filename is not None:
                user = True  # a path the user gave cannot be read or written
                e = UserError(f"{e.filename}: {e.strerror}")
            else:
                raise
        msg = str(e).splitlines()[0] if str(e) else type(e).__name__
        if not msg.startswith("jacketctl"):
            msg = f"jacketctl: error: {msg}"
        print(msg, file=sys.stderr)
        if want_json:
            print(json.dumps({"schema": SCHEMA, "version": _version(), "error": msg}))
        return 2 if user else 3
    code = payload.pop("_exit", 0) if isinstance(payload, dict) else 0
    if args.json:
        if isinstance(payload, list):
            print(_dumps([_envelope(p) for p in payload]))
        else:
            print(_dumps(_envelope(payload)))
    elif code and "error" in payload:
        print(f"jacketctl: error: {payload['error']}", file=sys.stderr)
    return code


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
