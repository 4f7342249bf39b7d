"""``jacketctl freq``: exact frequency responses and H-infinity norms of the delayed closed
loop u(t) = K x(t - tau) (several actuators: also one delay per channel, ``--delays``), the
loop transfer's gain crossovers and the delay margin, FRF tables and figures. The work is
:mod:`jacketctl.studies.frequency_study`; this module parses the options, turns bad ones
into one-line errors and prints.

Channel names (stable): ``"<output><-<input>"`` with outputs ``floors[i]``, ``accel[i]``
(0-based, the order of ``floors_pp_m``), ``control``, ``stroke`` and inputs ``f1`` .. ``fN``
(the modal force components) and ``eta`` (the wave elevation, per metre of wave amplitude:
the RAO through the linearised Morison force,
:meth:`jacketctl.controllers.loop.ClosedLoop.elevation_input`); MIMO blocks
``"<group><-f"`` (largest singular value over the force inputs) and ``"<group><-eta"``.
"""

from __future__ import annotations

import sys
from typing import Any

from .args import (
    ComputationError,
    UserError,
    add_common,
    load_platform,
    parse_delays,
    parse_floats,
    read_gain,
)

GROUPS = ("floors", "accel", "control", "stroke")


def add_parser(sub: Any) -> None:
    """``jacketctl freq``: its options."""
    p = sub.add_parser("freq", help="exact closed-loop frequency responses and H-infinity "
                       "norms with the delay e^{-j w tau}")
    add_common(p)
    p.add_argument("--gain", required=True, metavar="G",
                   help="named gain (paper-sfc), TOML file with gain = [...], or 2N+2 numbers; "
                   "several actuators (TMDs): a gain file with an m x n matrix (outputs "
                   "control[i], stroke[i] per actuator; the loop figure freq_loci.png: the "
                   "characteristic loci)")
    p.add_argument("--tau", default=None, metavar="T[,T2,...]",
                   help="actuator delay(s), s (one result object per delay; several "
                   "actuators: a delay common to every channel)")
    p.add_argument("--delays", default=None, metavar="T1,...,Tm",
                   help="one delay per actuator channel, s (u_i(t) = K_i x(t - T_i)): one "
                   "result object at that delay vector (tau_s the largest, delays_s the "
                   "vector); instead of --tau (one actuator: one value, the same as --tau T)")
    p.add_argument("--outputs", default=",".join(GROUPS), metavar="LIST",
                   help="output groups, comma-separated from floors,accel,control,stroke "
                   "(default all)")
    p.add_argument("--points", type=int, default=4000, metavar="N",
                   help="log-spaced sweep points of the H-infinity search (default 4000; each "
                   "local maximum is then refined)")
    p.add_argument("--band", default=None, metavar="WMIN,WMAX",
                   help="frequency band of the sweep, rad/s (default: two decades beyond the "
                   "poles of A and A + B K)")
    p.add_argument("--frf-points", type=int, default=400, metavar="N",
                   help="log-spaced frequencies of the FRF tables and figures (default 400)")
    p.add_argument("--out", default=None, metavar="DIR",
                   help="write FRF tables (CSV, Parquet) and figures (PNG) into DIR")
    p.add_argument("--inline-frf", action="store_true",
                   help="also put the FRF arrays into the JSON (key frf)")
    p.add_argument("--inputs", default=None, metavar="LIST",
                   help="inputs, comma-separated from f1..fN (the modal force components) and "
                   "eta (the wave elevation: the RAO, per metre of wave amplitude); default "
                   "all the force components")
    p.add_argument("--rao-sea", default=None, metavar="SPEC",
                   help="linearise the Morison drag of eta at this sea state (Borgman fixed "
                   "point, as `jacketctl spectral --sea`: SPECTRUM:hs=H:tp=T[:gamma=G]"
                   "[:FILE][:key=value...]); default the small-amplitude limit (drag "
                   "linearised about the current)")
    p.add_argument("--rao-wave", default=None, metavar="SPEC",
                   help="jacket and water of eta without --rao-sea: wave[:FILE][:key=value...] "
                   "(e.g. wave:cd=0.8:current=0.5; default the preset's wave force)")


def _taus(args, m: int) -> list[Any]:
    """The study's delays: --tau's list of common delays, or --delays' one delay vector
    (one actuator: its float, the very object of --tau T)."""
    if args.delays is not None:
        if args.tau is not None:
            raise UserError("give --delays or --tau, not both")
        vals = parse_delays(args.delays, m)
        return [vals[0]] if m == 1 else [tuple(vals)]
    if args.tau is None:
        raise UserError("freq: give --tau T[,T2,...] or --delays T1,...,Tm")
    taus = parse_floats(args.tau, "--tau")
    if any(t < 0 for t in taus):
        raise UserError(f"--tau: delays must be >= 0 s, got {args.tau}")
    if len(set(taus)) != len(taus):
        raise UserError(f"--tau: repeated delay in {args.tau}")
    return taus


def _outputs(text: str) -> list[str]:
    outs = [o.strip() for o in text.split(",") if o.strip()]
    bad = [o for o in outs if o not in GROUPS]
    if bad or not outs:
        raise UserError(f"--outputs: choose from {','.join(GROUPS)}, got {text!r}")
    return [g for g in GROUPS if g in outs]


def _inputs(text: str | None, n_forces: int) -> tuple[list[int], bool]:
    """(1-based force components, eta asked for) of --inputs."""
    if text is None:
        return list(range(1, n_forces + 1)), False
    items = [o.strip() for o in text.split(",") if o.strip()]
    forces: list[int] = []
    eta = False
    msg = (f"--inputs: distinct names from f1..f{n_forces} and eta, comma-separated, "
           f"got {text!r}")
    for it in items:
        if it == "eta" and not eta:
            eta = True
        elif it.startswith("f") and it[1:].isdigit() and 1 <= int(it[1:]) <= n_forces \
                and int(it[1:]) not in forces:
            forces.append(int(it[1:]))
        else:
            raise UserError(msg)
    if not items:
        raise UserError(msg)
    return forces, eta


def _rao_input(args, preset, plat):
    """The RaoInput of --rao-sea / --rao-wave (:func:`jacketctl.studies.frequency_study.
    rao_input`), its warnings printed (the study puts them into the objects)."""
    from ..studies.frequency_study import rao_input

    if args.rao_sea is not None and args.rao_wave is not None:
        raise UserError("--rao-wave: give the jacket and water keys in --rao-sea instead")
    opt = "--rao-sea" if args.rao_sea is not None else "--rao-wave"
    try:
        rao = rao_input(preset, plat, sea=args.rao_sea, wave=args.rao_wave, name=args.preset)
    except ValueError as e:  # ForceError included
        raise UserError(f"{opt}: {e}") from None
    for m in rao.warnings:
        print(f"jacketctl: warning: {m}", file=sys.stderr)
    return rao


def cmd_freq(args) -> list[dict[str, Any]]:
    """Frequency responses at each delay (:func:`jacketctl.studies.frequency_study.
    frequency_study`): check the options, run the study, print."""
    import numpy as np

    from ..controllers.seastate import SpectralError
    from ..studies.frequency_study import frequency_study

    preset, plat, msgs = load_platform(args, actuators=True)
    n_forces = plat.matrices()[2].shape[1]
    m = plat.n_actuators
    K = np.asarray(read_gain(args.gain, plat.n_states, m), dtype=float)
    taus = _taus(args, m)
    outputs = _outputs(args.outputs)
    forces, eta = _inputs(args.inputs, n_forces)
    if not eta and (args.rao_sea is not None or args.rao_wave is not None):
        raise UserError("--rao-sea/--rao-wave: they linearise the wave elevation's input; "
                        "add eta to --inputs")
    rao = _rao_input(args, preset, plat) if eta else None
    if args.points < 16 or args.points > 1_000_000:
        raise UserError(f"--points: between 16 and 1000000, got {args.points}")
    if args.frf_points < 2 or args.frf_points > 100_000:
        raise UserError(f"--frf-points: between 2 and 100000, got {args.frf_points}")
    band = None
    if args.band is not None:
        lo, hi = parse_floats(args.band, "--band", 2)
        if not 0 < lo < hi:
            raise UserError(f"--band: need 0 < WMIN < WMAX rad/s, got {args.band}")
        band = (lo, hi)
    try:
        objs = frequency_study(plat, K, taus, outputs=outputs,
                               forces=None if args.inputs is None else forces, eta=rao,
                               band=band, points=args.points, frf_points=args.frf_points,
                               inline_frf=args.inline_frf, out=args.out, preset=preset,
                               warnings=msgs)
    except SpectralError as e:  # the sea-state linearisation where the loop is stable
        raise ComputationError(f"--rao-sea: {e}") from None
    if not args.json:
        _print(objs)
    return objs


def _print(objs: list[dict[str, Any]]) -> None:
    for o in objs:
        verdict = ("stability unsettled (collocation)" if o["stable"] is None
                   else "stable" if o["stable"] else "UNSTABLE")
        print((f"tau = {o['tau_s']:g} s: " if "delays_s" not in o else
               f"delays = {','.join(f'{t:g}' for t in o['delays_s'])} s: ") + verdict
              + ("" if o["decay_rate_1_s"] is None
                 else f", decay rate {o['decay_rate_1_s']:.4g} 1/s"))
        for k, v in o["hinf"].items():
            if v["peak_gain"] is None:
                print(f"  {k:16s} no H-infinity norm (unstable)")
            else:
                print(f"  {k:16s} peak {v['peak_gain']:.6g} at {v['peak_omega_rad_s']:.6g}"
                      " rad/s")
        if o["rao_linearisation"] is not None:
            print(f"  eta (per m of wave amplitude): Morison drag linearised "
                  f"{o['rao_linearisation']}"
                  + ("" if o["rao_stable"] else "; its equivalent loop is UNSTABLE"))
    loop = objs[-1]["loop"]
    dm = loop["delay_margin_s"]
    print(("gain crossovers |L(j w)| = 1 (rad/s): " if "actuators" not in objs[-1] else
           "gain crossovers (an eigenvalue of L(j w) of modulus 1) (rad/s): ")
          + (", ".join(f"{w:.6f}" for w in loop["crossovers_rad_s"]) or "none")
          + "; delay margin " + ("none (delay-independent)" if dm is None
                                 else f"{dm:.9f} s"))
