"""``jacketctl spectral``: the spectral (stochastically linearised) response of the delayed
loop u(t) = K x(t - tau) to an irregular sea (:mod:`jacketctl.studies.spectral`)."""

from __future__ import annotations

import sys
from typing import Any

from .args import (
    ComputationError,
    UserError,
    add_common,
    load_platform,
    model_echo,
    parse_delays,
    parse_floats,
    parse_scalar,
    read_gain,
)


def add_parser(sub: Any) -> None:
    """``jacketctl spectral``: its options."""
    p = sub.add_parser("spectral", help="spectral sea-state analysis (Borgman-linearised "
                       "Morison drag, delayed closed loop): std, significant values, "
                       "expected maxima")
    add_common(p)
    p.add_argument("--gain", required=True, metavar="G",
                   help="named gain (paper-sfc), TOML file with gain = [...], or 2N+2 numbers "
                   "(m TMDs: a gain file with an m x (2N+2m) matrix)")
    p.add_argument("--tau", default=None, metavar="S",
                   help="actuator delay, s (>= 0); m TMDs: one delay common to every "
                   "channel, or m comma-separated, one per actuator (the same as --delays)")
    p.add_argument("--delays", default=None, metavar="T1,...,Tm",
                   help="one delay per actuator channel, s (u_i(t) = K_i x(t - T_i)); "
                   "instead of --tau (one actuator: one value, the same as --tau T)")
    p.add_argument("--sea", required=True, metavar="SPEC",
                   help="SPECTRUM:hs=H:tp=T[:gamma=G][:FILE][:key=value...] as the "
                   "`--force sea:...` spec without its 'sea:' (SPECTRUM jonswap or pm); "
                   "without jacket/water keys the preset's wave force (its Cd, Cm) is used")
    p.add_argument("--duration-h", default="3", metavar="H",
                   help="storm duration for the expected maxima, hours (default 3)")
    p.add_argument("--max-iter", type=int, default=100, metavar="N",
                   help="most fixed-point iterations of the linearisation (default 100)")
    p.add_argument("--floors", choices=("platform", "jacket"), default="platform",
                   help="floors reported: the platform's (default; what simulate measures) "
                        "or the jacket description's")


def cmd_spectral(args) -> dict[str, Any]:
    from ..model.forces import ForceError, require_mean_level
    from ..model.presets import parse_preset_spec
    from ..studies.spectral import SpectralError, spectral_analysis

    preset, plat, msgs = load_platform(args, actuators=True)
    m = plat.n_actuators
    K = read_gain(args.gain, plat.n_states, m)
    tau: Any
    if args.delays is not None:
        if args.tau is not None:
            raise UserError("give --delays or --tau, not both")
        vals = parse_delays(args.delays, m)
        # one actuator: the float of --tau T; m: the vector of --tau T1,..,Tm
        tau = vals[0] if m == 1 else tuple(vals)
    elif args.tau is None:
        raise UserError("spectral: give --tau T or --delays T1,...,Tm")
    elif m > 1 and "," in args.tau:
        tau = tuple(parse_floats(args.tau, "--tau", m))
        if any(t < 0 for t in tau):
            raise UserError("--tau: delays must be >= 0 s")
    else:
        tau = parse_scalar(args.tau, "--tau", nonnegative=True)
    hours = parse_scalar(args.duration_h, "--duration-h", positive=True)
    if args.max_iter < 1:
        raise UserError("--max-iter: must be >= 1")
    text = args.sea.strip()
    if text.lower().startswith("sea:"):
        text = text[4:]
    try:
        # a preset with its own jacket description (an N-mode one; a file or inline) lends
        # it to the sea
        force = parse_preset_spec(f"sea:{text}", plat.n_modes, preset)
    except ForceError as e:
        raise UserError(f"--sea: {e}") from None
    # No jacket/water part: the preset's own wave force (its Cd, Cm, phi, jacket).
    own = ("wave", f"wave:{preset.wave_source()}")
    # (with added_mass = "legs": the force as given, projected on the wet modes)
    base = preset.wave_force(plat) if force.base.spec in own else preset.model_force(force.base)
    require_mean_level(base, "spectral")  # no surface term in the linearisation
    if force.base.spec == "wave" and not preset.wave_calibrated:
        msg = (f"preset {args.preset!r}: its wave force's Cd, Cm are not calibrated (the "
               "packaged placeholder jacket); --preset paper-calibrated has a regular-wave fit")
        print(f"jacketctl: warning: {msg}", file=sys.stderr)
        msgs = [*msgs, msg]
    try:
        res = spectral_analysis(plat, K, tau, force.sea, base, duration=hours * 3600.0,
                                max_iter=args.max_iter, floors=args.floors)
    except SpectralError as e:
        raise ComputationError(str(e)) from None
    payload = res.to_dict()
    payload["floor_source"] = args.floors
    payload["sea"]["spec"] = f"sea:{text}"
    payload["sea"]["current_m_s"] = base.wave.current
    payload["gain"] = K
    payload["warnings"] = msgs
    payload.update(model_echo(preset))
    if not args.json:
        tau_txt = f"{tau:g}" if isinstance(tau, float) else \
            "(" + ", ".join(f"{t:g}" for t in tau) + ")"
        print(f"{force.sea.label.rsplit(', seed', 1)[0]}; tau = {tau_txt} s; storm "
              f"{hours:g} h; {res.iterations} iterations (converged)")
        for name in ("floors", "accel"):
            unit = "m" if name == "floors" else "m/s^2"
            for j, fl in enumerate(res.floor_names):
                print(f"  {name} {fl}: mean {res.mean[name][j]:.4g} {unit}, std "
                      f"{res.std[name][j]:.4g}, expected max {res.expected_max[name][j]:.4g}")
        for name, unit in (("control", "N"), ("stroke", "m")):
            which = " (largest of the actuators)" if res.actuators else ""
            print(f"  {name}{which}: mean {res.mean[name]:.4g} {unit}, std {res.std[name]:.4g}, "
                  f"expected max {res.expected_max[name]:.4g}")
        for a in res.actuators:
            print(f"  actuator {a['index'] + 1} (tau {a['tau_s']:g} s): control std "
                  f"{a['std']['control']:.4g} N, expected max {a['expected_max']['control']:.4g}"
                  f" N; stroke std {a['std']['stroke']:.4g} m, expected max "
                  f"{a['expected_max']['stroke']:.4g} m; mean power {a['power_mean_w']:.4g} W")
        print(f"  mean actuator power: {res.power_mean_w:.4g} W"
              + (" (total)" if res.actuators else ""))
    return payload
