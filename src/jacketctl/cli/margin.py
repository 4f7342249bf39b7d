"""``jacketctl margin``: the exact delay margin of u(t) = K x(t - tau), the stability switches
and the rightmost characteristic roots (:mod:`jacketctl.analysis.margin`)."""

from __future__ import annotations

import sys
from typing import Any

from .args import (
    ComputationError,
    UserError,
    add_common,
    load_platform,
    model_echo,
    parse_floats,
    parse_scalar,
    read_gain,
)


def add_parser(sub: Any) -> None:
    """``jacketctl margin``: its options."""
    p = sub.add_parser("margin", help="exact delay margin of u(t) = K x(t - tau)")
    add_common(p)
    p.add_argument("--gain", required=True, metavar="G",
                   help="named gain (paper-sfc), TOML file with gain = [...], or 6 numbers a,b,...")
    p.add_argument("--tau-max", type=str, default="1.0", metavar="S",
                   help="list crossings and stability intervals up to this delay (s, default 1)")
    p.add_argument("--roots-at", type=str, default=None, metavar="TAU",
                   help="also give the rightmost characteristic roots at this delay (s)")
    p.add_argument("--n-roots", type=int, default=6, metavar="N",
                   help="number of rightmost roots with --roots-at (default 6)")
    p.add_argument("--map", default=None, metavar="T1MAX,T2MAX",
                   help="two actuators: the stability map over one delay per actuator, "
                   "0 <= tau_1 <= T1MAX, 0 <= tau_2 <= T2MAX (s; one number: both), with the "
                   "exact crossing curves, the common-delay margin and the loop-at-a-time "
                   "margins (JSON key delay_map)")
    p.add_argument("--map-grid", default=None, metavar="N[,N2]",
                   help=f"grid points per delay axis of --map (default {_MAP_GRID}; "
                   f"2 to {_MAP_GRID_MAX})")
    p.add_argument("--out", default=None, metavar="DIR",
                   help="with --map: write DIR/delay_map.png (the figure), delay_map.json and "
                   "delay_map.csv (the grid)")


#: Default and largest grid points per axis of --map (a point costs one collocation).
_MAP_GRID = 21
_MAP_GRID_MAX = 101


#: Largest --tau-max, s: a delay near 1e12 s is resolved to 1.2e-4 s in double precision.
_MAX_TAU_MAX = 1e12


#: Most Chebyshev intervals of delay.characteristic_roots (its adaptive collocation).
_ROOT_NODES = 192


def cmd_margin(args) -> dict[str, Any]:
    from ..analysis import margin as delay

    preset, plat, msgs = load_platform(args, actuators=True)
    A, B, _ = plat.matrices()
    m = plat.n_actuators
    K = read_gain(args.gain, plat.n_states, m)  # (m, n) from a gain file for m > 1
    tau_max = parse_scalar(args.tau_max, "--tau-max", positive=True)
    if tau_max > _MAX_TAU_MAX:
        raise UserError(f"--tau-max: at most {_MAX_TAU_MAX:g} s (beyond, a delay's float "
                        "spacing nears the crossings' spacing 2 pi / w and their count "
                        f"is not exact), got {tau_max:g}")
    roots_at = parse_scalar(args.roots_at, "--roots-at", nonnegative=True)
    if args.n_roots < 1:
        raise UserError("--n-roots: must be >= 1")
    box, grid = _map_options(args, m)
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
        **model_echo(preset),
    }
    if m > 1:  # each channel delayed alone (what allmargin reports) beside the true margin
        lat = delay.loop_at_a_time_margins(A, B, K)
        payload["actuators"] = m
        payload["loop_at_a_time"] = {
            "channel_margins_s": list(lat.channel_margins),
            "channel_crossovers_rad_s": list(lat.channel_crossovers),
            "simultaneous_margin_s": lat.simultaneous_margin,
            "difference_s": lat.difference}
    if box is not None:
        payload["delay_map"] = _delay_map(A, B, K, box, grid, args)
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
        print(("gain crossings |K (jwI - A)^-1 B| = 1" if m == 1 else
               "gain crossings (an eigenvalue of K (jwI - A)^-1 B of modulus 1)")
              + " at w (rad/s): "
              + (", ".join(f"{w:.6f}" for w in res.crossing_frequencies) or "none"))
        if res.crossings:
            print(f"root crossings for 0 <= tau <= {res.tau_max:g} s:")
            for c in res.crossings:
                print(f"  tau = {c.tau:.9f} s  w = {c.omega:.6f} rad/s  {c.direction}")
            if res.crossings_truncated:
                print(f"  ... the first {len(res.crossings)} of {res.crossings_total} crossings")
        print("stability intervals (s): "
              + (", ".join(f"[{a:.9f}, {b:.9f}]" for a, b in res.stability_intervals) or "none"))
        if m > 1:
            lt = payload["loop_at_a_time"]
            chans = ", ".join("delay-independent" if x is None else f"{x:.9f} s"
                              for x in lt["channel_margins_s"])
            print(f"loop at a time (each channel delayed alone): {chans}; the simultaneous "
                  f"margin is the one above (difference {lt['difference_s']:.3g} s)"
                  if lt["difference_s"] is not None else
                  f"loop at a time (each channel delayed alone): {chans}")
        if roots is not None:
            print(f"rightmost characteristic roots at tau = {roots_at:g} s:")
            for z in roots:
                print(f"  {z.real: .9f} {z.imag:+.9f}j")
        if box is not None:
            _print_map(payload["delay_map"])
    return payload


def _map_options(args, m: int) -> tuple[tuple[float, float] | None, tuple[int, int]]:
    """(T1MAX, T2MAX) of --map (None without it) and the grid of --map-grid; one-line
    UserErrors for bad values and for --map-grid / --out without --map."""
    if args.map is None:
        for opt, val in (("--map-grid", args.map_grid), ("--out", args.out)):
            if val is not None:
                raise UserError(f"{opt}: only with --map T1MAX,T2MAX")
        return None, (_MAP_GRID, _MAP_GRID)
    if m != 2:
        raise UserError(f"--map: the (tau_1, tau_2) map needs a platform with two actuators "
                        f"(TMDs), this one has {m}")
    vals = parse_floats(args.map, "--map")
    if len(vals) == 1:
        vals = vals * 2
    if len(vals) != 2 or min(vals) <= 0.0:
        raise UserError(f"--map: expected T1MAX,T2MAX, two delays > 0 (s), got {args.map!r}")
    if max(vals) > _MAX_TAU_MAX:
        raise UserError(f"--map: at most {_MAX_TAU_MAX:g} s, got {max(vals):g}")
    grid = (_MAP_GRID, _MAP_GRID)
    if args.map_grid is not None:
        g = parse_floats(args.map_grid, "--map-grid")
        if len(g) == 1:
            g = g * 2
        if len(g) != 2 or any(v != int(v) or not 2 <= v <= _MAP_GRID_MAX for v in g):
            raise UserError(f"--map-grid: expected N or N1,N2, integers from 2 to "
                            f"{_MAP_GRID_MAX}, got {args.map_grid!r}")
        grid = (int(g[0]), int(g[1]))
    return (vals[0], vals[1]), grid


def _delay_map(A, B, K, box: tuple[float, float], grid: tuple[int, int],
               args) -> dict[str, Any]:
    """The ``delay_map`` JSON block (and, with --out, the files)."""
    from ..studies import delay_map as dm

    try:
        data = dm.compute_delay_map(A, B, K, box[0], box[1], grid)
    except dm.MapRangeError as exc:  # the box is too large for the collocation
        raise UserError(f"--map: {exc}") from None
    except ValueError as exc:
        raise ComputationError(f"--map: {exc}") from None
    block: dict[str, Any] = {**data.summary(), "paths": None}
    for w in data.warnings:
        print(f"jacketctl: warning: --map: {w}", file=sys.stderr)
    if args.out is not None:
        try:
            block["paths"] = dm.write_delay_map(data, args.out)
        except OSError as exc:
            raise UserError(f"--out: cannot write into {args.out!r}: {exc.strerror or exc}") \
                from None
    return block


def _print_map(b: dict[str, Any]) -> None:
    def s(v):
        return "none" if v is None else f"{v:.9f} s"

    print(f"(tau_1, tau_2) map over [0, {b['tau1_max_s']:g}] x [0, {b['tau2_max_s']:g}] s, "
          f"{b['grid'][0]} x {b['grid'][1]} grid: {100 * b['stable_fraction']:.1f} % stable")
    print(f"  common delay tau_1 = tau_2: exact margin {s(b['common_margin_s'])}; the line "
          f"meets the crossing curves at {s(b['ray_boundary_s'])}")
    print("  loop at a time (on the axes): "
          + ", ".join(s(v) for v in b["loop_at_a_time_s"]))
    if b["paths"]:
        print("  wrote " + ", ".join(b["paths"].values()))
