"""``jacketctl freq``: exact frequency responses and H-infinity norms of the delayed closed
loop u(t) = K x(t - tau) (:mod:`jacketctl.analysis.frequency`), the loop transfer's gain
crossovers and the delay margin (:mod:`jacketctl.analysis.margin`), FRF tables and figures.

Channel names (stable): ``"<output><-<input>"`` with outputs ``floors[i]``, ``accel[i]``
(0-based, the order of ``floors_pp_m``), ``control``, ``stroke`` and inputs ``f1`` .. ``fN``
(the modal force components) and ``eta`` (the wave elevation, per metre of wave amplitude:
the RAO through the linearised Morison force,
:meth:`jacketctl.controllers.loop.ClosedLoop.elevation_input`); MIMO blocks
``"<group><-f"`` (largest singular value over the force inputs) and ``"<group><-eta"``.
"""

from __future__ import annotations

import dataclasses
import math
import os
import sys
from typing import Any

from .args import (
    ComputationError,
    UserError,
    add_common,
    load_platform,
    model_echo,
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
                   help="named gain (paper-sfc), TOML file with gain = [...], or 2N+2 numbers")
    p.add_argument("--tau", required=True, metavar="T[,T2,...]",
                   help="actuator delay(s), s (one result object per delay)")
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


def _rao_base(args, preset, plat, msgs):
    """(the regular-wave force of eta's jacket and water, the sea or None, the label)."""
    from ..model.forces import ForceError, IrregularWave, MorisonWave
    from ..model.presets import parse_preset_spec

    if args.rao_sea is not None and args.rao_wave is not None:
        raise UserError("--rao-wave: give the jacket and water keys in --rao-sea instead")
    if args.rao_sea is not None:
        text = args.rao_sea.strip()
        if text.lower().startswith("sea:"):
            text = text[4:]
        try:
            # the preset's jacket description (file or inline) lends itself to the sea
            force = parse_preset_spec(f"sea:{text}", plat.n_modes, preset)
        except ForceError as e:
            raise UserError(f"--rao-sea: {e}") from None
        if not isinstance(force, IrregularWave):  # parse_force of "sea:..." is one
            raise UserError(f"--rao-sea: not a sea state: {args.rao_sea!r}")
        own = ("wave", f"wave:{preset.wave_source()}")
        # (with added_mass = "legs": the force as given, projected on the wet modes)
        base = (preset.wave_force(plat) if force.base.spec in own
                else preset.model_force(force.base))
        plain, sea, label = force.base.spec == "wave", force.sea, f"sea {text}"
    elif args.rao_wave is not None:
        try:
            base = preset.model_force(parse_preset_spec(args.rao_wave.strip(), plat.n_modes,
                                                        preset))
        except ForceError as e:
            raise UserError(f"--rao-wave: {e}") from None
        if not isinstance(base, MorisonWave):
            raise UserError(f"--rao-wave: expected wave[:FILE][:key=value...], got "
                            f"{args.rao_wave!r}")
        plain, sea, label = False, None, None
    else:
        base, plain, sea, label = preset.wave_force(plat), True, None, None
    if plain and not preset.wave_calibrated:
        msg = (f"preset {args.preset!r}: its wave force's Cd, Cm are not calibrated (the "
               "packaged placeholder jacket); --preset paper-calibrated has a regular-wave fit")
        print(f"jacketctl: warning: {msg}", file=sys.stderr)
        msgs.append(msg)
    return base, sea, label


def _finite(x: float) -> float | None:
    return x if x is not None and math.isfinite(x) else None


def cmd_freq(args) -> list[dict[str, Any]]:
    import numpy as np

    from ..analysis import frequency as fr
    from ..analysis import margin as delay

    preset, plat, msgs = load_platform(args)
    msgs = list(msgs)
    A, B, D = plat.matrices()
    C, s = plat.output_matrix(), plat.stroke_vector()
    K = np.asarray(read_gain(args.gain, plat.n_states), dtype=float)
    taus = parse_floats(args.tau, "--tau")
    if any(t < 0 for t in taus):
        raise UserError(f"--tau: delays must be >= 0 s, got {args.tau}")
    if len(set(taus)) != len(taus):
        raise UserError(f"--tau: repeated delay in {args.tau}")
    outputs = _outputs(args.outputs)
    forces, eta = _inputs(args.inputs, D.shape[1])
    if not eta and (args.rao_sea is not None or args.rao_wave is not None):
        raise UserError("--rao-sea/--rao-wave: they linearise the wave elevation's input; "
                        "add eta to --inputs")
    default_inputs = args.inputs is None
    Df = D[:, [i - 1 for i in forces]]
    fnames = tuple(f"f{i}" for i in forces)
    rao_base = _rao_base(args, preset, plat, msgs) if eta else None
    if args.points < 16 or args.points > 1_000_000:
        raise UserError(f"--points: between 16 and 1000000, got {args.points}")
    if args.frf_points < 2 or args.frf_points > 100_000:
        raise UserError(f"--frf-points: between 2 and 100000, got {args.frf_points}")
    if args.band is None:
        b1, b2 = fr.default_band(A), fr.default_band(A + np.outer(B, K))
        band = (min(b1[0], b2[0]), max(b1[1], b2[1]))
    else:
        lo, hi = parse_floats(args.band, "--band", 2)
        if not 0 < lo < hi:
            raise UserError(f"--band: need 0 < WMIN < WMAX rad/s, got {args.band}")
        band = (lo, hi)
    omega = np.geomspace(band[0], band[1], args.frf_points)
    tau_max = max(taus) + 0.01
    res = delay.delay_analysis(A, B, K, tau_max=tau_max, max_crossings=0)
    out_dir = args.out
    if out_dir is not None:
        os.makedirs(out_dir, exist_ok=True)
    objs: list[dict[str, Any]] = []
    frfs = []
    for tau in taus:
        st = delay.loop_stability(A, B, K, tau, root=True)
        peaks: dict[str, Any] = {}
        frf = None
        if forces:
            # the default (all force components) is exactly what freq computed before
            kw = {} if default_inputs else {"input_names": fnames}
            Dsel = D if default_inputs else Df
            norms = fr.hinf_norms(A, B, Dsel, K, tau, C=C, s=s, outputs=outputs, band=band,
                                  points=args.points, **kw)
            peaks.update(norms.peaks)
            frf = fr.frequency_response(A, B, Dsel, K, tau, omega, C=C, s=s, outputs=outputs,
                                        **kw)
        rao_stable = rao_label = None
        if eta:
            frf, eta_peaks, rao_stable, rao_label = _eta(plat, K, tau, rao_base, frf, omega,
                                                         outputs, band, args.points,
                                                         bool(st.stable), msgs)
            peaks.update(eta_peaks)
        frfs.append(frf if st.stable else None)
        z = st.rightmost_root
        obj: dict[str, Any] = {
            "tau_s": tau,
            "stable": bool(st.stable),
            "gain": K,
            "outputs": outputs,
            "inputs": [*fnames, *(("eta",) if eta else ())],
            "rao_linearisation": rao_label,
            "rao_stable": rao_stable,
            "hinf": {k: {"peak_gain": v.peak_gain, "peak_omega_rad_s": v.peak_omega}
                     for k, v in peaks.items()},
            "loop": {"crossovers_rad_s": list(res.crossing_frequencies),
                     "delay_margin_s": res.delay_margin,
                     "stable_at_zero": res.stable_at_zero},
            "rightmost_root": None if z is None else [z.real, z.imag],
            "decay_rate_1_s": None if z is None else _finite(-z.real),
            "band_rad_s": list(band),
            "sweep_points": args.points,
            "warnings": msgs,
            **model_echo(preset),
        }
        # An unstable loop has no steady state: no FRF (null), no table, not in the figure.
        if args.inline_frf:
            obj["frf"] = None if not st.stable else {
                "omega_rad_s": frf.omega,
                "channels": {k: {"gain": np.abs(h), "phase_rad": np.angle(h)}
                             for k, h in frf.channels().items()}}
        if out_dir is not None:
            obj["files"] = _write_tables(frf, out_dir, tau) if st.stable else []
        objs.append(obj)
    if out_dir is not None:
        figs = _figures(A, B, D, K, C, s, taus, frfs, omega, outputs, res, out_dir,
                        forces)
        for o in objs:
            o["files"] = o.get("files", []) + figs
    if not args.json:
        for o in objs:
            print(f"tau = {o['tau_s']:g} s: {'stable' if o['stable'] else 'UNSTABLE'}"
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
        dm = res.delay_margin
        print("gain crossovers |L(j w)| = 1 (rad/s): "
              + (", ".join(f"{w:.6f}" for w in res.crossing_frequencies) or "none")
              + "; delay margin " + ("none (delay-independent)" if dm is None
                                     else f"{dm:.9f} s"))
    return objs


def _eta(plat, K, tau, rao_base, frf, omega, outputs, band, points, stable, msgs):
    """The eta channels at one delay: (the FRF with the eta column appended when its loop is
    stable, their peaks, that loop's stability, the linearisation's label). A sea-state
    linearisation that fails where the loop itself is unstable gives null channels (no
    stationary response to linearise about) and rao_stable null; elsewhere it exits 3."""
    import numpy as np

    from ..analysis import frequency as fr
    from ..controllers.loop import ClosedLoop
    from ..controllers.seastate import SpectralError

    base, sea, label = rao_base
    B = plat.matrices()[1]
    C, s = plat.output_matrix(), plat.stroke_vector()
    try:
        el = ClosedLoop(plat, K, tau).elevation_input(sea, base)
    except SpectralError as e:
        if stable:
            raise ComputationError(f"--rao-sea: {e}") from None
        msgs.append(f"tau = {tau:g} s: --rao-sea: {e} (the loop is unstable): no eta channels")
        probe = ClosedLoop(plat, K, tau).elevation_input(None, base)  # for the names only
        names = fr.frequency_response(probe.A_eq, B, probe.columns, K, tau, omega[:1], C=C,
                                      s=s, outputs=outputs, input_names=("eta",))
        nulls = {k: fr.ChannelPeak(None, None) for k in (*names.channels(), *names.blocks())}
        return frf, nulls, None, label
    kw = {"C": C, "s": s, "outputs": outputs, "input_names": ("eta",)}
    norms = fr.hinf_norms(el.A_eq, B, el.columns, K, tau, band=band, points=points, **kw)
    if norms.stable:
        r = fr.frequency_response(el.A_eq, B, el.columns, K, tau, omega, **kw)
        if frf is None:
            frf = r
        else:
            frf = dataclasses.replace(
                frf, groups={g: np.concatenate([frf.groups[g], r.groups[g]], axis=2)
                             for g in frf.groups},
                input_names=(*frf.input_names, "eta"))
    return frf, norms.peaks, bool(norms.stable), label or el.linearisation


def _tag(tau: float) -> str:
    return f"tau{tau:.6g}".replace(".", "p")


def _write_tables(frf, out_dir: str, tau: float) -> list[str]:
    """Wide table: omega_rad_s, then <channel>_gain and <channel>_phase_rad per channel."""
    import numpy as np

    cols = {"omega_rad_s": frf.omega}
    for k, h in frf.channels().items():
        cols[f"{k}_gain"] = np.abs(h)
        cols[f"{k}_phase_rad"] = np.angle(h)
    path = os.path.join(out_dir, f"frf_{_tag(tau)}.csv")
    names = list(cols)
    data = np.column_stack([cols[c] for c in names])
    with open(path, "w", encoding="utf-8") as fh:
        fh.write(",".join(f'"{c}"' for c in names) + "\n")
        for row in data:
            fh.write(",".join(repr(float(v)) for v in row) + "\n")
    files = [path]
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:  # Parquet is optional: the CSV carries the same numbers
        return files
    ppath = os.path.join(out_dir, f"frf_{_tag(tau)}.parquet")
    pq.write_table(pa.table({c: cols[c] for c in names}), ppath)
    return files + [ppath]


def _figures(A, B, D, K, C, s, taus, frfs, omega, outputs, res, out_dir,
             forces=(1,)) -> list[str]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    from ..analysis import frequency as fr
    from ..analysis import margin as delay

    files = []
    unstable = [t for t, f in zip(taus, frfs, strict=True) if f is None]
    # L on a dense grid of its own (the tables' grid may be coarse)
    omega_l = np.geomspace(omega[0], omega[-1], 4000)
    L = fr.loop_transfer(A, B, K, omega_l)
    # Bode of L: the delay multiplies L by e^{-j w tau}, a phase lag w tau (gain unchanged)
    fig, (ax1, ax2) = plt.subplots(2, 1, sharex=True, figsize=(7, 6))
    ax1.loglog(omega_l, np.abs(L), color="k")
    ax1.axhline(1.0, color="gray", ls=":")
    for w in res.crossing_frequencies:
        ax1.axvline(w, color="tab:red", ls="--", lw=0.8)
        ax2.axvline(w, color="tab:red", ls="--", lw=0.8)
    ax1.set_ylabel("|L(jw)|")
    ax1.set_title("Loop transfer L = K (jwI - A)^-1 B (u = +K x, critical point +1)")
    for tau in taus:
        ph = np.unwrap(np.angle(L * np.exp(-1j * omega_l * tau)))
        ax2.semilogx(omega_l, np.degrees(ph), label=f"arg L e^(-jw tau), tau = {tau:g} s")
    ax2.semilogx(omega_l, -np.degrees(omega_l * max(taus)), ls=":", color="gray",
                 label=f"delay phase lag -w tau, tau = {max(taus):g} s")
    ax2.set_xlabel("w (rad/s)")
    ax2.set_ylabel("phase (deg)")
    ax2.legend(fontsize=7)
    files.append(_save(fig, out_dir, "freq_bode.png"))
    # Nyquist of L e^{-jw tau} with the unit circle and the critical point +1
    fig, ax = plt.subplots(figsize=(6, 6))
    th = np.linspace(0, 2 * np.pi, 400)
    ax.plot(np.cos(th), np.sin(th), color="gray", ls=":", label="unit circle")
    for tau in taus:
        Ld = L * np.exp(-1j * omega_l * tau)
        ax.plot(Ld.real, Ld.imag, label=f"tau = {tau:g} s")
        ax.plot(Ld.real, -Ld.imag, color=ax.lines[-1].get_color(), alpha=0.3)
    ax.plot([1.0], [0.0], "r+", ms=12, label="critical point +1")
    # the region that decides stability: around the unit circle and +1 (|L| may be ~1e3)
    ax.set_xlim(-3.0, 3.0)
    ax.set_ylim(-3.0, 3.0)
    ax.set_aspect("equal")
    ax.set_title("Nyquist of L(jw) e^(-jw tau) (window |Re|, |Im| <= 3)")
    ax.legend(fontsize=7)
    files.append(_save(fig, out_dir, "freq_nyquist.png"))
    # closed-loop FRF magnitudes, controlled vs uncontrolled (K = 0), input f1
    unc = fr.frequency_response(A, B, D, np.zeros_like(K), 0.0, omega, C=C, s=s,
                                outputs=outputs)
    first = f"<-f{forces[0]}" if forces else "<-f1"
    names = [k for k in unc.channels() if k.endswith(first) and not k.startswith("control")]
    fig, axes = plt.subplots(len(names), 1, sharex=True, figsize=(7, 2.2 * len(names) + 1),
                             squeeze=False)
    for ax, nm in zip(axes[:, 0], names, strict=True):
        ax.loglog(omega, np.abs(unc.channels()[nm]), color="k", ls="--", label="uncontrolled")
        for tau, f in zip(taus, frfs, strict=True):
            if f is None:  # unstable at this delay: no steady-state response
                continue
            if nm in f.channels():
                ax.loglog(omega, np.abs(f.channels()[nm]),
                          label=f"controlled, tau = {tau:g} s")
        ax.set_ylabel(f"|{nm}|", fontsize=8)
    axes[0, 0].legend(fontsize=7)
    if unstable:
        axes[0, 0].set_title("unstable (no steady state, not shown): tau = "
                             + ", ".join(f"{t:g}" for t in unstable) + " s", fontsize=8)
    axes[-1, 0].set_xlabel("w (rad/s)")
    files.append(_save(fig, out_dir, "freq_frf.png"))
    # the RAO: floor responses per metre of wave amplitude, at each delay
    rao = [(tau, f) for tau, f in zip(taus, frfs, strict=True)
           if f is not None and "eta" in f.input_names]
    if rao:
        names = [k for k in rao[0][1].channels() if k.endswith("<-eta")
                 and not k.startswith("control")]
        fig, axes = plt.subplots(len(names), 1, sharex=True,
                                 figsize=(7, 2.2 * len(names) + 1), squeeze=False)
        for ax, nm in zip(axes[:, 0], names, strict=True):
            for tau, f in rao:
                ax.loglog(omega, np.abs(f.channels()[nm]), label=f"tau = {tau:g} s")
            ax.set_ylabel(f"|{nm}| per m", fontsize=8)
        axes[0, 0].legend(fontsize=7)
        axes[0, 0].set_title("RAO: response per metre of wave amplitude (linearised Morison "
                             "force)", fontsize=8)
        axes[-1, 0].set_xlabel("w (rad/s)")
        files.append(_save(fig, out_dir, "freq_rao.png"))
    # rightmost characteristic roots against tau, with the exact stability switches
    top = max(taus)
    if res.delay_margin:
        top = max(top, 1.5 * res.delay_margin)
    top = top if top > 0 else 0.1
    grid = np.linspace(0.0, top, 31)
    full = delay.delay_analysis(A, B, K, tau_max=top, max_crossings=50)
    fig, ax = plt.subplots(figsize=(7, 4))
    for t in grid:
        try:
            z = delay.characteristic_roots(A, B, K, float(t), n_roots=4)
        except ValueError:
            continue
        ax.plot([t] * len(z), z.real, "k.", ms=3)
    for c in full.crossings:
        ax.axvline(c.tau, color="tab:red" if c.direction == "destabilising" else "tab:green",
                   ls="--", lw=0.8)
    ax.axhline(0.0, color="gray", lw=0.8)
    ax.set_xlabel("tau (s)")
    ax.set_ylabel("Re s of the rightmost roots (1/s)")
    ax.set_title("Root locus in the delay (dashed: exact stability switches)")
    files.append(_save(fig, out_dir, "freq_roots.png"))
    return files


def _save(fig, out_dir: str, name: str) -> str:
    import matplotlib.pyplot as plt

    path = os.path.join(out_dir, name)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
