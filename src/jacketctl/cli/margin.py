"""``jacketctl margin``: the exact delay margin of u(t) = K x(t - tau), the stability switches
and the rightmost characteristic roots (:mod:`jacketctl.analysis.margin`)."""

from __future__ import annotations

from typing import Any

from .args import (
    ComputationError,
    UserError,
    add_common,
    load_platform,
    model_echo,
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
    return payload
