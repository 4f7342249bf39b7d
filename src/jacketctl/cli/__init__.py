"""Command-line interface: a thin layer over the library.

Exit codes: 0 success, 2 user mistake (bad option, file, gain, preset, value),
3 computation that fails (e.g. a gain that does not stabilise the delay-free loop),
130 interrupted (Ctrl-C: one line on stderr, see :mod:`jacketctl.quiet`).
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
    from .. import __version__

    return __version__


# ---------------------------------------------------------------- JSON output
def _dumps(obj: Any) -> str:
    from ..io.jsonsafe import jsonable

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


def _common(p: argparse.ArgumentParser, *, config: bool = True, preset: str = "paper",
            preset_help: str | None = None) -> None:
    """--preset, --config (only where the command reads it) and --json."""
    p.add_argument("--preset", default=preset, metavar="NAME|FILE",
                   help=preset_help or f"built-in parameter set (default: {preset}) or a "
                   "preset file FILE.toml (docs/presets.md), e.g. the one `jacketctl "
                   "calibrate` writes")
    if config:
        p.add_argument("--config", metavar="FILE", help="TOML file with flat keys overriding "
                       "the preset (w1, xi1, wT, mT, KT, ...)")
    p.add_argument("--json", action="store_true", help="print strict JSON with stable keys")


#: --preset help of the commands that need the calibrated wave force and floors.
_CALIBRATED_ONLY = ("parameter set (default: paper-calibrated, the calibrated wave force, "
                    "floors and measuring window; 'paper' has none of them and is refused) "
                    "or a preset file FILE.toml with them")


_SWEEP_HELP = """\
Run or resume a sweep; every key and column is described in docs/sweep.md.

CONFIG.toml (SI units, rad/s; every key optional):
  name, preset (default paper-calibrated), duration_s (default: the preset's),
  window_s = [a, b] (default: the preset's window scaled with duration_s),
  dt, batch_size
  [grid]         controller = [paper-sfc | sfc | ddsfc | passive | FILE | 6 numbers],
                 tau_s = [...], mu = [...]          (Cartesian product)
  [wave]         kind = regular | jonswap | pm | none; regular: height_m,
                 frequency_rad_s, wavenumber = preset | dispersion;
                 jonswap/pm: hs_m, tp_s, gamma, seed, components
  [monte_carlo]  samples, seed, distribution = uniform | normal, include_nominal,
                 tmd_consistent, [monte_carlo.perturb] NAME = r,
                 [monte_carlo.ranges] AXIS = [lo, hi]
  [design]       redesign = [mu | platform | tau], mu, ddsfc_tau_s, solver, cache_dir

Output DIR: results.parquet and results.csv (one row per case), figures/*.png,
summary.json, config.toml, parts/ (what a resumed sweep reads).
Columns: the case's inputs (sample, controller, tau_s, mu, wave point, platform
factors), floor<j>_pp_m, floor<j>_rms_m, floor<j>_sig_pp_m, floor<j>_max_m,
control_range_n, control_rms_n, stroke_range_m, stroke_rms_m, diverged,
diverged_at_s, delay_margin_s, stable, gain_1..n, steps, wall_s, error.
--json: {"name", "out", "backend", "cases", "run", "reused", "failed", "designs",
"wall_s", "files", "errors"}; exit 3 when every case failed.
"""


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="jacketctl",
        description="Active vibration control of an offshore jacket platform with an active "
        "TMD whose actuator acts with a time delay (SI units; frequencies in rad/s).",
        epilog="Exit codes: 0 success, 2 user mistake, 3 computation failed, 130 interrupted "
        "(Ctrl-C). Progress goes to stderr; stdout carries only the result.",
    )
    parser.add_argument("--version", action="version", version=f"jacketctl {_version()}")
    parser.add_argument("--json", dest="global_json", action="store_true",
                        help="as the command's --json (may come before the command)")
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
                   help="simulated time, s (default: the preset's, paper 200, paper-calibrated "
                   "300)")
    p.add_argument("--x0", default=None, metavar="V1,...", help="initial state (default 0)")
    p.add_argument("--force", default="none", metavar="SPEC",
                   help="external force: none | harmonic:AMP:FREQ:MODE | wave (the preset's "
                   "Morison wave force) | wave:FILE:key=value... (default none)")
    p.add_argument("--dt", default=None, metavar="DT",
                   help="integration step bound, s (default: 0.0025, capped where the system "
                   "needs a smaller step for RK4 stability or accuracy; dt_note says why)")
    p.add_argument("--window", default=None, metavar="A,B",
                   help="measuring window, s (default: the preset's window scaled with the "
                   "run length -- paper-calibrated: the last third; paper: the whole run)")
    p.add_argument("--output", default=None, metavar="CSV",
                   help="write the trajectory (t, x1..xn, u, f1..fN); one file per tau")
    p.add_argument("--jobs", type=int, default=-1, metavar="N",
                   help="parallel workers for several taus (default: all cores)")
    _limit_options(p)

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
    p.add_argument("--tau", default=None, metavar="S",
                   help="delay the certificate must cover, s (default: the file's tau_s for "
                        "a (22) certificate P, Q, R; 0 for LMI (8), P only)")
    p.add_argument("--certificate", required=True, metavar="FILE",
                   help="design file (.toml/.json/.mat) with certificate P [, Q, R]")
    p.add_argument("--mu", default=None, metavar="MU",
                   help="bound of eq. (5) (default: the file's, else the preset's)")

    p = sub.add_parser("certify", help="largest delay (or one delay) a Jensen / Wirtinger / "
                       "Bessel-Legendre condition certifies for a fixed gain")
    _common(p)
    p.add_argument("--gain", required=True, metavar="G", help="as for margin")
    p.add_argument("--condition", required=True, metavar="NAME",
                   help="jensen (eq. (22)), wirtinger or bessel-legendre")
    p.add_argument("--mu", default=None, metavar="MU",
                   help="bound of eq. (5), >= 0 (default: the preset's; 0: f = 0)")
    p.add_argument("--tau", default=None, metavar="S",
                   help="certify this delay (s) only; default: search the largest")
    p.add_argument("--tol", default="1e-4", metavar="S",
                   help="bisection tolerance of the search, s (default 1e-4)")
    p.add_argument("--solver", default="CLARABEL", metavar="NAME",
                   help="CLARABEL (default), SCS or MOSEK")

    p = sub.add_parser("calibrate", help="fit the wave-force scale and floor mode shapes to the "
                       "source's Table 1; write a preset file and its fit report (exit 3 if "
                       "a residual exceeds 2 %%)")
    _common(p, config=False, preset_help="only 'paper', the preset it fits (default)")
    p.add_argument("--kinematics", default=None, choices=("engineering", "potential"),
                   help="fit one form only (default: engineering, then potential if needed)")
    p.add_argument("--out", default=None, metavar="FILE.toml",
                   help="preset file to write (default ./jacketctl-calibrated.toml); the fit "
                   "report goes next to it as FILE-fit.json")

    p = sub.add_parser("delays", help="certified delay (Jensen, Wirtinger, Bessel-Legendre), "
                       "exact margin and simulated bound of every design")
    _common(p, config=False, preset="paper-calibrated", preset_help=_CALIBRATED_ONLY)
    p.add_argument("--quick", action="store_true",
                   help="5 ms delay grid for the simulated bounds (instead of 1 ms)")
    p.add_argument("--no-cache", action="store_true", help="redesign instead of using the cache")
    p.add_argument("--redesign", action="store_true",
                   help="design DDSFC anew instead of using the design file shipped with "
                   "jacketctl (its certificate is re-checked either way)")

    p = sub.add_parser("reproduce", help="reproduce the source's Section 5 (tables, delay "
                       "bounds, figures) side by side with its numbers")
    _common(p, config=False, preset="paper-calibrated", preset_help=_CALIBRATED_ONLY)
    p.add_argument("--out", default="jacketctl-reproduce", metavar="DIR",
                   help="output directory (default ./jacketctl-reproduce)")
    p.add_argument("--quick", action="store_true",
                   help="5 ms delay grids for the simulated bounds (instead of 1 ms)")
    p.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    p.add_argument("--redesign", action="store_true",
                   help="design DDSFC anew instead of using the design file shipped with "
                   "jacketctl (its certificate is re-checked either way)")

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

    p = sub.add_parser("compare", help="every controller (passive, bare, SFC, LQR, Hinf, DOFC, "
                       "ISMC, NLC) over a delay grid")
    _common(p, config=False, preset="paper-calibrated",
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
    _limit_options(p)
    return parser


def _limit_options(p: argparse.ArgumentParser) -> None:
    """--force-max, --rate-max, --stroke-max (simulate, compare)."""
    p.add_argument("--force-max", default=None, metavar="N",
                   help="actuator force limit |u| <= N (saturation)")
    p.add_argument("--rate-max", default=None, metavar="N/S",
                   help="actuator force-rate limit |du/dt| <= N/s")
    p.add_argument("--stroke-max", default=None, metavar="M",
                   help="TMD stroke limit |zT - xd| <= M (reported when hit)")


def _limits(args):
    """The ActuatorLimits of --force-max / --rate-max / --stroke-max (None: none given)."""
    lim = [_scalar(v, name, positive=True) for v, name in
           ((args.force_max, "--force-max"), (args.rate_max, "--rate-max"),
            (args.stroke_max, "--stroke-max"))]
    if all(v is None for v in lim):
        return None
    from ..controllers import ActuatorLimits

    return ActuatorLimits(force_max=lim[0], rate_max=lim[1], stroke_max=lim[2])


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


#: Finest bisection tolerance on a delay, s: finer ones cannot end (a bisection stops at
#: the float spacing of the delay, far above 1e-300) or cost solves for digits the LMI
#: solvers (~1e-8 relative) do not carry.
_MIN_TOL = 1e-6


def _tolerance(text: str) -> float:
    tol = _scalar(text, "--tol", positive=True)
    if tol < _MIN_TOL:
        raise UserError(f"--tol: must be >= {_MIN_TOL:g} s (the finest delay resolution "
                        f"the bisection resolves), got {tol:g}")
    return tol


# ---------------------------------------------------------------- commands
def _platform(args):
    from ..model.presets import get_preset, resolve_platform

    preset = get_preset(args.preset)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        plat = resolve_platform(args.preset, args.config)
        plat.check_consistency()
    msgs = [str(w.message) for w in caught]
    for m in msgs:
        print(f"jacketctl: warning: {m}", file=sys.stderr)
    return preset, plat, msgs


#: Largest magnitude of a gain or initial-state entry: beyond it the products the analyses
#: and the divergence test form (B K, K x, 1e6 |x0|, squares) overflow double precision.
_MAX_MAGNITUDE = 1e100


def _bounded(values, what: str):
    import numpy as np

    if np.max(np.abs(values), initial=0.0) > _MAX_MAGNITUDE:
        raise UserError(f"{what}: entries above {_MAX_MAGNITUDE:g} in magnitude overflow "
                        "double precision in the analyses")
    return values


def _gain(spec: str, n: int):
    from ..io.gains import parse_gain

    return _bounded(parse_gain(spec, n), "gain")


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


#: Largest --tau-max, s: a delay near 1e12 s is resolved to 1.2e-4 s in double precision.
_MAX_TAU_MAX = 1e12

#: Most Chebyshev intervals of delay.characteristic_roots (its adaptive collocation).
_ROOT_NODES = 192


def cmd_margin(args) -> dict[str, Any]:
    from ..analysis import margin as delay

    _, plat, msgs = _platform(args)
    A, B, _ = plat.matrices()
    K = _gain(args.gain, plat.n_states)
    tau_max = _scalar(args.tau_max, "--tau-max", positive=True)
    if tau_max > _MAX_TAU_MAX:
        raise UserError(f"--tau-max: at most {_MAX_TAU_MAX:g} s (beyond, a delay's float "
                        "spacing nears the crossings' spacing 2 pi / w and their count "
                        f"is not exact), got {tau_max:g}")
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
        # The list stops at delay.MAX_CROSSINGS events; the total is counted, not listed.
        "crossings_total": res.crossings_total,
        "crossings_truncated": res.crossings_truncated,
        "warnings": msgs,
    }
    roots = None
    if roots_at is not None:
        import numpy as np

        # As delay.loop_stability: for long delays the roots crowd the band |Im s| <= w_top
        # with spacing 2 pi / tau; the collocation (up to 192 intervals) resolves w_top tau
        # <= 192 only (beyond: overflow warnings and roots that are not the rightmost).
        w_top = max((*res.crossing_frequencies, *np.abs(np.linalg.eigvals(A).imag)),
                    default=0.0)
        if np.any(K) and w_top * roots_at > _ROOT_NODES:
            raise UserError(
                f"--roots-at: at most {_ROOT_NODES / w_top:.4g} s for this loop (the roots "
                f"crowd |Im s| <= {w_top:.4g} rad/s with spacing 2 pi / tau; the collocation "
                f"resolves w tau <= {_ROOT_NODES}), got {roots_at:g}")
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
            if res.crossings_truncated:
                print(f"  ... the first {len(res.crossings)} of {res.crossings_total} crossings")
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
        from ..simulation.delay_profiles import parse_tau_profile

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
    x0 = None if args.x0 is None else _bounded(_floats(args.x0, "--x0", n), "--x0")
    window = preset.window_for(duration)  # the preset's window scaled with the run
    if args.window is not None:
        a, b = _floats(args.window, "--window", 2)
        if not (0.0 <= a < b <= duration):
            raise UserError(
                f"--window: need 0 <= A < B <= duration ({duration:g} s), got {a:g},{b:g}"
            )
        window = (a, b)
    return K, taus, duration, dt, x0, window


#: Most halvings of the step for a run that diverges while its linear loop is exactly
#: stable (a numerical failure); then the run is refused (exit 3) naming --dt.
_MAX_STEP_HALVINGS = 4


def _loop_stability(A, B, K, tau):
    """Exact stability of the linear loop at a constant delay (delay.loop_stability);
    None for a time-varying delay or where no exact analysis applies."""
    from ..analysis.margin import loop_stability

    if not isinstance(tau, float):
        return None  # time-varying delay profile: no exact analysis
    try:
        return loop_stability(A, B, K, tau)
    except ValueError:  # e.g. A with an eigenvalue on the imaginary axis
        return None


def _retry_unstable_step(A, B, D, K, tau, r, stab, *, duration, x0, force, limits=None):
    """A run that diverged although its loop is exactly stable: halve the step and rerun
    (up to _MAX_STEP_HALVINGS times); (result, halvings) or ComputationError naming --dt.
    With actuator ``limits`` the loop is nonlinear (the exact verdict is the unlimited
    loop's): when no halving helps, (the diverged run, -halvings tried) -- physics."""
    from ..simulation.kernel import check_steps
    from ..simulation.kernel import simulate as simulate_linear

    def simulate(A, B, D, K, tau, **kw):
        if limits is None:
            return simulate_linear(A, B, D, K, tau, **kw)
        from ..controllers import simulate_controller, state_feedback

        return simulate_controller(A, B, D, state_feedback(K), tau, limits=limits, **kw).result

    dt = r.dt
    for k in range(1, _MAX_STEP_HALVINGS + 1):
        dt *= 0.5
        try:
            check_steps(duration, dt)
        except ValueError as e:
            raise ComputationError(
                f"simulate: the run at tau = {tau:g} s diverges with dt = {2 * dt:g} s although "
                f"the linear loop is exactly stable, and halving the step again exceeds the "
                f"step limit ({e}); give a shorter --duration or a smaller --dt") from None
        r2 = simulate(A, B, D, K, tau, duration=duration, x0=x0, force=force, dt=dt)
        if not r2.diverged:
            return r2, k
    if limits is not None:
        return r, -_MAX_STEP_HALVINGS
    z = stab.rightmost_root
    root = "" if z is None else f", rightmost root {z.real:+.3g} 1/s"
    raise ComputationError(
        f"simulate: the run at tau = {tau:g} s diverges even with dt = {dt:g} s although "
        f"the linear loop is exactly stable{root}: a numerical failure of the step, not "
        f"physics; give a smaller --dt (tried {r.dt:g} s and {_MAX_STEP_HALVINGS} halvings)"
    )


def _step_note(r, dt_requested: float, duration: float, step_halvings: int,
               auto_note: str | None = None) -> str | None:
    """Why the step used differs from the one asked for (None: it does not)."""
    notes = [] if auto_note is None else [auto_note]
    if dt_requested > duration:
        notes.append(f"the step is capped to the run length ({duration:g} s < dt "
                     f"{dt_requested:g} s)")
    if r.fixed_point_halvings:
        notes.append(f"dt halved {r.fixed_point_halvings} time(s): the in-step fixed point "
                     "(a delay shorter than the step) did not converge")
    if step_halvings:
        notes.append(f"dt halved {step_halvings} time(s) from {dt_requested:g} s: the run "
                     "diverged although the linear loop is exactly stable (a numerical "
                     "failure of the step, not physics; a smaller --dt checks the accuracy)")
    return "; ".join(notes) or None


def _limited_measures(r, limits, C, s, win) -> dict[str, Any]:
    """Force range / RMS sampled at the mesh points (the applied force is saturated or rate
    limited, not K x) and the limit hits (controllers.measure_controller)."""
    import numpy as np

    from ..controllers import ControlledRun, measure_controller, state_feedback

    n = C.shape[1]
    run = ControlledRun(result=r, controller=state_feedback(r.gain[:n]), limits=limits, n=n)
    mc = measure_controller(run, C, s, win)
    a, b = mc.window
    sel = (r.t >= a) & (r.t <= b)
    t, u = r.t[sel], r.u[sel]
    # u = 0 until the actuator starts and jumps there (the mesh value at the jump is the
    # right limit): integrate from the first nonzero value on, not across the jump.
    nz = np.flatnonzero(u)
    t, u = (t[nz[0]:], u[nz[0]:]) if nz.size else (t[:0], u[:0])
    rms = float(np.sqrt(np.trapezoid(u * u, t) / (b - a))) if b > a else None
    return {"control_range_n": mc.control_range, "control_rms_n": rms,
            "stroke_peak_m": mc.stroke_peak, "stroke_limit_hit": mc.stroke_limit_hit,
            "saturated_fraction": mc.saturated_fraction,
            "rate_limited_fraction": mc.rate_limited_fraction}


def _run_simulations(plat, K, taus, *, duration, x0, force, dt, window, jobs, warn=(),
                     limits=None):
    import numpy as np

    from ..simulation.kernel import DEFAULT_DT, auto_step, check_steps, simulate_batch
    from ..simulation.metrics import measure

    A, B, D = plat.matrices()
    auto_note = None
    automatic = dt is None
    if dt is None:  # no --dt: the default step, capped where the system needs a smaller one
        dt, auto_note = auto_step(A, B, K, DEFAULT_DT)
        if auto_note is not None:
            try:
                check_steps(duration, dt)
            except ValueError:
                from ..simulation.kernel import MAX_STEPS

                raise UserError(
                    f"simulate: the {auto_note} needs {duration / dt:.3g} steps for "
                    f"{duration:g} s, above the limit of {MAX_STEPS:.0e} steps per run: give "
                    "a shorter --duration, or --dt to override") from None
    if limits is not None and limits.rate_max is not None and dt > 1 / limits.rate_bandwidth:
        # controllers.simulate_controller bounds the step by the actuator state's bandwidth
        cap = (f"step capped to 1 / {limits.rate_bandwidth:g} s by the rate-limited "
               "actuator state (its bandwidth)")
        auto_note = cap if auto_note is None else f"{auto_note}; {cap}"
    try:
        if limits is None:
            results = simulate_batch(A, B, D, [(K, t) for t in taus], duration=duration,
                                     x0=x0, force=force, dt=dt, n_jobs=jobs)
        else:  # the same kernel with the limits applied (controllers.simulate_controller)
            from ..controllers import simulate_controller_batch, state_feedback

            runs = simulate_controller_batch(
                A, B, D, [(state_feedback(K), t) for t in taus], duration=duration, x0=x0,
                force=force, dt=dt, limits=limits, n_jobs=jobs)
            results = [run.result for run in runs]
    except RuntimeError as e:  # e.g. the in-step fixed point did not converge: exit 3
        raise ComputationError(str(e)) from None
    C = plat.output_matrix()
    s = plat.stroke_vector()
    dt_req = dt
    rows = []
    for i, (tau, r) in enumerate(zip(taus, results, strict=True)):
        row_warn = list(warn)
        stab = _loop_stability(A, B, K, tau)
        halvings = 0
        if r.diverged and stab is not None and stab.stable:
            r, halvings = _retry_unstable_step(A, B, D, K, tau, r, stab, duration=duration,
                                               x0=x0, force=force, limits=limits)
            results[i] = r
        limited_diverged = halvings < 0  # with limits: no halving helped (physics)
        halvings = max(halvings, 0)
        note = _step_note(r, dt_req, duration, halvings, auto_note)
        if halvings:
            row_warn.append(f"tau = {tau:g} s: {note}")
        if limited_diverged:
            row_warn.append(f"tau = {tau:g} s: the run diverges with the actuator limits "
                            f"at every step down to dt / {2 ** _MAX_STEP_HALVINGS}, although "
                            "the unlimited linear loop is exactly stable: the limits "
                            "destabilise it")
        if isinstance(tau, float) and tau >= duration:
            row_warn.append(f"tau = {tau:g} s >= duration {duration:g} s: the delayed control "
                            "never acts during the run (an uncontrolled run)")
        for w in row_warn[len(warn):]:
            print(f"jacketctl: warning: {w}", file=sys.stderr)
        z = None if stab is None else stab.rightmost_root
        win = window if window is not None else (0.0, duration)
        if r.diverged:
            # Measure over what exists; the window is clipped to the run.
            end = float(r.t[-1])
            win = (min(win[0], end), min(win[1], end))
        nx = r.x.shape[1]  # with a rate limit: one more state, the actuator force
        Cp, sp = np.pad(C, ((0, 0), (0, nx - C.shape[1]))), np.pad(s, (0, nx - s.size))
        m = measure(r, Cp, sp, win if win[0] < win[1] else None)
        lim = None if limits is None else _limited_measures(r, limits, C, s, m.window)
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
                # Exact stability of the linear loop at this delay (delay.loop_stability, as
                # in the sweeps); a finite run that has not blown up does not decide it.
                "stable": None if stab is None else stab.stable,
                "rightmost_root_per_s": None if z is None else [z.real, z.imag],
                "dt_requested_s": dt_req,
                # No --dt: the step was chosen from the system (simulate.auto_step).
                "dt_automatic": automatic,
                "step_s": r.grid_step,
                "step_halvings": halvings,
                "dt_note": note,
                "warnings": row_warn,
                # Actuator limits (--force-max, --rate-max, --stroke-max); null without.
                "limits": None if limits is None else {
                    "force_max_n": limits.force_max, "rate_max_n_s": limits.rate_max,
                    "stroke_max_m": limits.stroke_max,
                    "note": "force and rate limits applied in the simulation (force range "
                    "and RMS sampled at the mesh points); the stroke limit is reported "
                    "only; stable / rightmost_root_per_s are the unlimited linear loop's"},
                "stroke_peak_m": None if lim is None else lim["stroke_peak_m"],
                "stroke_limit_hit": None if lim is None else lim["stroke_limit_hit"],
                "saturated_fraction": None if lim is None else lim["saturated_fraction"],
                "rate_limited_fraction": None if lim is None else lim["rate_limited_fraction"],
            }
        )
        if lim is not None:
            rows[-1]["control_range_n"] = lim["control_range_n"]
            rows[-1]["control_rms_n"] = lim["control_rms_n"]
    return results, rows


def _status(row: dict[str, Any]) -> str:
    """Text status of a simulate row: the run (ok / DIVERGED) and the loop's exact stability."""
    z = row["rightmost_root_per_s"]
    root = "" if z is None else f" (root {z[0]:+.3g} 1/s)"
    if row.get("limits"):  # the exact verdict is the unlimited linear loop's
        root = (" (unlimited linear loop)" if z is None else
                f" (unlimited linear loop: root {z[0]:+.3g} 1/s)")
    if row["diverged"]:
        status = f"DIVERGED at t = {row['diverged_at_s']:.4f} s"
        return status + (f"; unstable{root}" if row["stable"] is False else "")
    if row["stable"] is False:
        return f"unstable{root}"  # a finite run that has not (yet) blown up
    return "ok" if row["stable"] is None else f"ok, stable{root}"


def _write_csv(path: Path, r, n_modes: int) -> None:
    import numpy as np

    n = 2 * n_modes + 2  # the plant states (a rate limit's actuator state is not one)
    header = ["t"] + [f"x{i + 1}" for i in range(n)] + ["u"] + [f"f{i + 1}" for i in range(n_modes)]
    data = np.column_stack([r.t, r.x[:, :n], r.u, r.f])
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
    if args.force.strip() == "wave" and not preset.wave_calibrated:
        w = (f"--force wave: preset {preset.name!r} has no calibrated wave force (its "
             "Morison constants are uncalibrated defaults; --preset paper-calibrated has one)")
        print(f"jacketctl: warning: {w}", file=sys.stderr)
        msgs = [*msgs, w]
    if args.output is not None:
        out_dir = Path(args.output).parent
        if not out_dir.is_dir():
            raise UserError(f"--output: directory {out_dir} does not exist")
        paths = _csv_paths(args.output, taus)
        if len(set(paths)) != len(paths):  # one file per tau: the same name would overwrite
            raise UserError("--output: two delays give the same file name (a delay listed "
                            "twice?)")
    limits = _limits(args)
    results, rows = _run_simulations(plat, K, taus, duration=duration, x0=x0, force=force,
                                     dt=dt, window=window, jobs=args.jobs, warn=msgs,
                                     limits=limits)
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
            status = _status(row)
            if row["stroke_limit_hit"]:
                status += "; STROKE LIMIT HIT"
            for key, what in (("saturated_fraction", "saturated"),
                              ("rate_limited_fraction", "rate limited")):
                if row[key]:
                    status += f"; {what} {100 * row[key]:.3g} % of the time"
            pp = " ".join(f"{v:16.6g}" for v in row["floors_pp_m"])
            print(f"{row['tau_s']:10.6g} {pp} {row['control_range_n']:14.6g} "
                  f"{row['stroke_range_m']:12.6g}  {status}")
        for row in rows:
            if row["dt_note"]:
                print(f"  tau = {row['tau_s']:g} s: step {row['step_s']:.6g} s: {row['dt_note']}")
    return rows


def _force(spec: str, preset, plat):
    """The --force model; plain ``wave`` is the preset's wave force."""
    from ..model.forces import ForceError, parse_force

    if spec.strip() == "wave":
        try:
            return preset.wave_force(plat)
        except ForceError:
            raise
        except ValueError as e:
            raise UserError(f"--force wave: {e}") from None
    return parse_force(spec, plat.n_modes)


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
    bar = _Progress(True, "calibrate")
    try:
        chosen, fits = cal.calibrate(
            kinematics=args.kinematics,
            progress=lambda kin, i, r: bar.line(
                f"kinematics {kin}: evaluation {i:3d}, max |residual| "
                + (f"{100 * r:.2f} %" if math.isfinite(r) else "not finite")),
        )
    finally:
        bar.close()
    try:
        cal.write_report(chosen, fits, report)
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


def cmd_sweep(args) -> dict[str, Any]:
    """Run or resume a sweep (see :mod:`jacketctl.sweep`)."""
    from ..studies.sweep import copy_config, load_config, run_sweep

    if args.scheduler is not None and args.backend != "dask":
        raise UserError("--scheduler: needs --backend dask")
    cfg = load_config(args.sweep_config)
    out = Path(args.out if args.out is not None else f"sweep-{cfg.name}")
    from ..model.presets import get_preset

    duration = cfg.duration_s if cfg.duration_s is not None else get_preset(cfg.preset).duration_s
    from ..simulation.kernel import DEFAULT_DT, check_steps

    check_steps(duration, cfg.dt or DEFAULT_DT, "sweep")  # refused now, not in every case
    sweep_warn = [f"grid.tau_s = {t:g} s >= duration {duration:g} s: the delayed control "
                  "never acts during those runs" for t in cfg.tau_s if t >= duration]
    for w in sweep_warn:
        print(f"jacketctl: warning: {w}", file=sys.stderr)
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


def _stderr_log(message: str) -> None:
    """Progress of a long command: one line on stderr (stdout stays for the result)."""
    print(f"jacketctl: {message}", file=sys.stderr, flush=True)


def _refuse_uncalibrated(command: str, preset: str) -> None:
    """reproduce and delays need the calibrated wave force, floors and window."""
    if preset == "paper":
        raise UserError(f"{command}: --preset paper has no calibrated wave force, floors or "
                        "measuring window; use paper-calibrated (the default)")


def cmd_reproduce(args) -> dict[str, Any]:
    """The source's Section 5 end to end (see :mod:`jacketctl.reproduce`)."""
    from ..studies.reproduce import ReproduceSettings, run_reproduce

    _refuse_uncalibrated("reproduce", args.preset)
    preset = args.preset
    try:  # fail now, not after the simulations, if DIR cannot be written
        Path(args.out).mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise UserError(f"--out: cannot create {args.out}: {e.strerror}") from None
    settings = ReproduceSettings(preset=preset, grid_step_s=0.005 if args.quick else 0.001,
                                 figures=not args.no_figures, redesign=args.redesign)
    log = _stderr_log
    from ..synthesis.errors import DesignError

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

    from ..io.designfile import DesignFileError, load_design
    from ..synthesis.certificates import check_ddsfc, check_sfc

    preset, plat, msgs = _platform(args)
    A, B, D = plat.matrices()
    n = plat.n_states
    K = _gain(args.gain, n)
    tau = _scalar(args.tau, "--tau", nonnegative=True)
    try:
        doc = load_design(args.certificate)
    except DesignFileError as e:
        raise UserError(str(e)) from None
    tau_source = "--tau" if tau is not None else "file"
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
        if tau is None:  # a (22) certificate is checked at the delay it was made for
            tau = doc["tau_s"] if doc.get("tau_given", True) else None
            if tau is None:
                raise UserError(f"--certificate: {args.certificate} has no tau_s: give --tau")
        chk = check_ddsfc(A, B, D, K, cert["P"], cert["Q"], cert["R"], tau, mu)
    else:
        if tau is None:
            tau, tau_source = 0.0, "default"
        if tau != 0.0:
            raise UserError(
                "--certificate: a certificate of (8) (P only) proves stability at tau = 0 only; "
                "a delay needs P, Q, R of (22)"
            )
        condition = "(8)"
        # (8) in the barred variables: Pb = P, Kb = K Pb, so the gain under test is used.
        chk = check_sfc(A, B, D, cert["P"], np.asarray(K) @ cert["P"], mu)
    payload = {"gain": K, "tau_s": tau, "tau_source": tau_source, "mu": mu,
               "condition": condition, **_check_payload(chk),
               "certificate_file": str(args.certificate), "warnings": msgs}
    if not args.json:
        verdict = "CERTIFIED" if chk.certified else "NOT certified"
        src = {"file": "the file's tau_s", "--tau": "--tau", "default": "no delay"}[tau_source]
        print(f"{verdict}: {condition} at tau = {tau:g} s ({src}), mu = {mu:g}; max eig "
              f"{chk.lmi_max_eig:.6e} (norm {chk.lmi_norm:.3e})")
        for r in chk.reasons:
            print(f"  - {r}")
    if not chk.certified:
        payload["error"] = "not certified: " + "; ".join(chk.reasons)
        payload["_exit"] = 3
    return payload


def cmd_certify(args) -> dict[str, Any]:
    from ..analysis.margin import delay_margin
    from ..synthesis import lkf
    from ..synthesis.conditions import condition_order
    from ..synthesis.errors import SoundnessError

    preset, plat, msgs = _platform(args)
    A, B, D = plat.matrices()
    K = _gain(args.gain, plat.n_states)
    try:
        condition_order(args.condition)
    except ValueError as e:
        raise UserError(f"--condition: {e}") from None
    cond = args.condition.lower()
    mu = _scalar(args.mu, "--mu", nonnegative=True)
    mu = preset.mu if mu is None else mu
    tau = _scalar(args.tau, "--tau", nonnegative=True)
    tol = _tolerance(args.tol)
    base = {"condition": args.condition, "gain": K, "mu": mu, "solver": args.solver,
            "warnings": msgs}
    try:
        if tau is not None:
            dm = delay_margin(A, B, K)  # NotStabilisingError (exit 3) if A + B K is unstable
            c = lkf.certify_delay(cond, A, B, D, K, tau, mu, solver=args.solver, lift=True)
        else:
            r = lkf.max_certified_delay_fixed_gain(cond, A, B, D, K, mu, tol=tol,
                                                   solver=args.solver)
    except SoundnessError as e:
        raise ComputationError(str(e)) from None
    if tau is not None:
        if c is None:
            chk = {"certified": False, "lmi_max_eig": None, "lmi_norm": None, "min_eigs": {},
                   "closed_loop_abscissa": None, "reasons": ["the solver returned no point"]}
        else:
            chk = _check_payload(c.check)
        payload = {**base, "tau_s": tau, **chk,
                   "proved_by": None if c is None or not c.certified else c.proved_by,
                   "t_opt": None if c is None else c.t_opt, "delay_margin_s": dm}
        ok = bool(chk["certified"])
        if not args.json:
            verdict = "CERTIFIED" if ok else "NOT certified"
            how = f" by the {payload['proved_by']}" if ok else ""
            eig = "none" if chk["lmi_max_eig"] is None else f"{chk['lmi_max_eig']:.6e}"
            print(f"{verdict}: {args.condition} at tau = {tau:g} s, mu = {mu:g}{how}; "
                  f"max eig {eig}; exact delay margin "
                  + ("inf" if dm is None else f"{dm:.6g} s"))
            if chk["reasons"]:
                print("  why: " + "; ".join(chk["reasons"]))
        if not ok:
            payload["error"] = "not certified: " + "; ".join(chk["reasons"])
    else:
        cert = r.certificate
        payload = {**base, "max_certified_tau_s": r.max_certified_tau,
                   "bracket_s": list(r.bracket), "delay_margin_s": r.delay_margin_s,
                   "status": r.status, "tol_s": r.tol, "search_hi_s": r.search_hi,
                   "attempts": [{"tau_s": t, "certified": g, "outcome": o}
                                for (t, g), o in zip(r.attempts, r.outcomes, strict=True)],
                   "proved_by": None if cert is None else cert.proved_by,
                   "lmi_max_eig": None if cert is None else cert.lmi_max_eig,
                   "solve_s": r.solve_s}
        ok = cert is not None and r.max_certified_tau > 0
        if not args.json:
            dm = r.delay_margin_s
            print(f"{args.condition}: certified tau <= {r.max_certified_tau:.6g} s for this "
                  f"gain (mu = {mu:g}; bracket [{r.bracket[0]:.6g}, {r.bracket[1]:.6g}] s, "
                  f"status {r.status}); exact delay margin "
                  + ("inf" if dm is None else f"{dm:.6g} s"))
        if not ok:
            payload["error"] = (f"{args.condition} certifies no delay for this gain "
                                f"(status {r.status})")
    if not ok:
        payload["_exit"] = 3
    return payload


def _provenance(preset, plat, **extra) -> dict[str, Any]:
    return {"version": _version(), "preset": preset.name, "params": plat.to_flat(), **extra}


def _save(args, **kw) -> str | None:
    from ..io.designfile import DesignFileError, save_design

    if args.save is None:
        return None
    try:
        return str(save_design(args.save, **kw))
    except DesignFileError as e:
        raise UserError(f"--save: {e}") from None


class _Progress:
    """Progress on stderr: one updating line on a terminal; when stderr is piped, a line
    at most every ``every_s`` seconds (so a log stays short). stdout is never touched."""

    def __init__(self, enabled: bool, label: str, every_s: float = 5.0) -> None:
        self.enabled = enabled
        self.tty = sys.stderr.isatty()
        self.label = label
        self.every_s = every_s
        self._last = -math.inf
        self._open = False

    def line(self, text: str) -> None:
        if not self.enabled:
            return
        import time

        if self.tty:
            print(f"\r{self.label}: {text}", end="", file=sys.stderr, flush=True)
            self._open = True
        elif time.monotonic() - self._last >= self.every_s:
            self._last = time.monotonic()
            print(f"jacketctl: {self.label}: {text}", file=sys.stderr, flush=True)

    def __call__(self, it: int, objective: float, residual: float) -> None:
        self.line(f"iteration {it:4d}  objective {objective:.6e}  residual {residual:.3e}")

    def close(self) -> None:
        if self._open:
            print(file=sys.stderr)
            self._open = False


def cmd_design(args) -> dict[str, Any]:
    if args.design_kind is None:
        raise UserError("design: choose a kind: sfc or ddsfc")
    preset, plat, msgs = _platform(args)
    A, B, D = plat.matrices()
    mu = _scalar(args.mu, "--mu", positive=True)
    mu = preset.mu if mu is None else mu
    solver = args.solver.upper()
    if args.save is not None:  # fail now, not after the design
        save = Path(args.save)
        if not save.parent.is_dir():
            raise UserError(f"--save: directory {save.parent} does not exist")
        if save.is_dir():
            raise UserError(f"--save: {save} is a directory")
    from ..synthesis.errors import DesignError

    try:
        if args.design_kind == "sfc":
            return _design_sfc(args, preset, plat, A, B, D, mu, solver, msgs)
        return _design_ddsfc(args, preset, plat, A, B, D, mu, solver, msgs)
    except DesignError as e:
        raise ComputationError(str(e)) from None


def _design_sfc(args, preset, plat, A, B, D, mu, solver, msgs):
    from ..synthesis.sfc import design_sfc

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
    from ..synthesis.ddsfc import design_ddsfc, max_certified_delay

    if args.max_iter < 1:
        raise UserError("--max-iter: must be >= 1")
    if args.max_tau:
        if args.tau is not None:
            raise UserError("--max-tau searches the delay: do not give --tau too")
        tol = _tolerance(args.tol)
        def step(tau: float, certified: bool, iterations: int) -> None:
            _stderr_log(f"DDSFC --max-tau: tau = {tau:.6g} s "
                        + (f"certified ({iterations} iterations)" if certified
                           else "not certified"))

        r = max_certified_delay(A, B, D, mu, tol=tol, max_iter=args.max_iter, solver=solver,
                                progress=step)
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
    bar = _Progress(True, f"DDSFC tau = {tau:g} s")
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
    from ..studies.compare import DEFAULT_TAUS, run_compare

    taus = DEFAULT_TAUS if args.tau is None else _floats(args.tau, "--tau")
    if any(t < 0 for t in taus):
        raise UserError("--tau: delays must be >= 0 s")
    duration = _scalar(args.duration, "--duration", positive=True)
    if duration is not None:  # refuse a run too long to store now, not after the designs
        from ..simulation.kernel import DEFAULT_DT, check_steps

        check_steps(duration, DEFAULT_DT, "compare: --duration")
    log = _stderr_log
    if args.out is not None:
        try:  # fail now, not after the simulations, if DIR cannot be written
            Path(args.out).mkdir(parents=True, exist_ok=True)
        except OSError as e:
            raise UserError(f"--out: cannot create {args.out}: {e.strerror}") from None
    limits = _limits(args)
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
    from ..studies.delay_conditions import DelaysSettings, run_delays

    _refuse_uncalibrated("delays", args.preset)
    settings = DelaysSettings(preset=args.preset, grid_step_s=0.005 if args.quick else 0.001,
                              use_cache=not args.no_cache, redesign=args.redesign)
    log = _stderr_log
    from ..synthesis.errors import DesignError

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


_COMMANDS = {"compare": cmd_compare,
             "model": cmd_model, "margin": cmd_margin, "simulate": cmd_simulate,
             "reproduce": cmd_reproduce, "verify": cmd_verify, "design": cmd_design,
             "calibrate": cmd_calibrate, "sweep": cmd_sweep}
_COMMANDS["delays"] = cmd_delays
_COMMANDS["certify"] = cmd_certify


def _user_error_types() -> tuple[type[BaseException], ...]:
    from ..io.gains import GainError
    from ..model.platform import ParameterError
    from ..model.presets import ConfigError

    types: list[type[BaseException]] = [UserError, GainError, ParameterError, ConfigError]
    try:
        from ..model.forces import ForceError

        types.append(ForceError)
    except ImportError:  # pragma: no cover
        pass
    return tuple(types)


#: Exit code when stdout is closed before the output is written (128 + SIGPIPE, as a shell
#: reports a program ended by a broken pipe).
BROKEN_PIPE_EXIT = 141


def _broken_pipe() -> int:
    """Point stdout at /dev/null so the interpreter's final flush does not fail again."""
    import os

    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError, AttributeError):  # no real file descriptor (tests)
        pass
    return BROKEN_PIPE_EXIT


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    want_json = "--json" in argv
    parser = build_parser()
    from ..io.quiet import (
        INTERRUPT_EXIT,
        exit_interrupted,
        interrupt_exits,
        report_interrupt,
        signal_received,
    )

    try:
        with interrupt_exits(want_json, _version()):
            args = parser.parse_args(_glue_values(argv))
            args.json = getattr(args, "json", False) or args.global_json
            if args.command is None:
                parser.print_help()
                return 2
            payload = _COMMANDS[args.command](args)
    except KeyboardInterrupt:  # Ctrl-C: one line (+ the JSON error), no traceback
        report_interrupt(want_json, _version())
        if signal_received():  # a real Ctrl-C: end now (see quiet.exit_interrupted)
            exit_interrupted()
        return INTERRUPT_EXIT
    except SystemExit as e:  # --help / --version
        return int(e.code or 0)
    except BrokenPipeError:  # stdout closed early (e.g. `| head`): no traceback
        return _broken_pipe()
    except Exception as e:  # noqa: BLE001 - classify, then one line, no traceback
        user = isinstance(e, _user_error_types())
        if not user and not isinstance(e, ComputationError):
            from ..analysis.margin import NotStabilisingError
            from ..synthesis.errors import SoundnessError

            if isinstance(e, (NotStabilisingError, SoundnessError)):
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
        try:
            if isinstance(payload, list):
                print(_dumps([_envelope(p) for p in payload]))
            else:
                print(_dumps(_envelope(payload)))
            sys.stdout.flush()
        except BrokenPipeError:
            return _broken_pipe()
    if code and isinstance(payload, dict) and "error" in payload:  # --json too: one line
        print(f"jacketctl: error: {str(payload['error']).splitlines()[0]}", file=sys.stderr)
    return code

