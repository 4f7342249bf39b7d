"""``jacketctl simulate``: closed-loop delay-differential simulations (one per delay), their
response measures, the automatic step and its retries, the trajectory CSV files."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

from .args import (
    ComputationError,
    UserError,
    actuator_limits,
    add_common,
    add_limit_options,
    bounded,
    load_platform,
    model_echo,
    parse_delays,
    parse_floats,
    parse_scalar,
    read_gain,
)


def add_parser(sub: Any) -> None:
    """``jacketctl simulate``: its options."""
    p = sub.add_parser("simulate", help="closed-loop delay-differential simulation and metrics")
    add_common(p)
    p.add_argument("--gain", required=True, metavar="G",
                   help="as for margin (several actuators: a gain file with an m x n matrix; "
                   "the rows' control_range_n, control_rms_n, stroke_range_m, stroke_rms_m "
                   "are then the largest actuator's and the key actuators lists each one's)")
    p.add_argument("--tau", default=None, metavar="T[,T2,...]",
                   help="actuator delay(s), s (one run each; several actuators: a delay "
                   "common to every channel)")
    p.add_argument("--delays", default=None, metavar="T1,...,Tm",
                   help="one delay per actuator channel, s (u_i(t) = K_i x(t - T_i)): one "
                   "run; instead of --tau and --tau-profile (one actuator: one value, the "
                   "same run as --tau T)")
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
    add_limit_options(p)


def cmd_simulate(args) -> list[dict[str, Any]]:
    preset, plat, msgs = load_platform(args, actuators=True)
    m_act = plat.n_actuators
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
    limits = actuator_limits(args, m_act)
    results, rows = _run_simulations(plat, K, taus, duration=duration, x0=x0, force=force,
                                     dt=dt, window=window, jobs=args.jobs, warn=msgs,
                                     limits=limits)
    for row in rows:
        row.update(model_echo(preset))
    if args.output is not None:
        for path, r, row in zip(_csv_paths(args.output, taus), results, rows, strict=True):
            _write_csv(path, r, plat.n_modes, plat.n_states)
            row["output"] = str(path)
    if not args.json:
        names = plat.floor_names
        head = f"{'tau (s)':>10} " + " ".join(f"{'pp ' + nm + ' (m)':>16}" for nm in names)
        if m_act == 1:
            head += f" {'u range (N)':>14} {'stroke (m)':>12}  status"
        else:  # one force and one stroke column per actuator
            head += "".join(f" {f'u{i + 1} range (N)':>14} {f'stroke{i + 1} (m)':>12}"
                            for i in range(m_act)) + "  status"
        print(f"force: {force.spec}; duration {duration:g} s; window "
              f"{rows[0]['window_s'][0]:g}..{rows[0]['window_s'][1]:g} s" if rows else "")
        print(head)
        for row in rows:
            status = _status(row)
            if m_act > 1:  # the limit shares per actuator
                status += _actuator_limit_status(row["actuators"])
            else:
                if row["stroke_limit_hit"]:
                    status += "; STROKE LIMIT HIT"
                for key, what in (("saturated_fraction", "saturated"),
                                  ("rate_limited_fraction", "rate limited")):
                    if row[key]:
                        status += f"; {what} {100 * row[key]:.3g} % of the time"
            pp = " ".join(f"{v:16.6g}" for v in row["floors_pp_m"])
            tau_txt = (f"{row['tau_s']:10.6g}" if "delays_s" not in row or
                       len(set(row["delays_s"])) == 1 else
                       f"{','.join(f'{t:g}' for t in row['delays_s']):>10}")
            if m_act == 1:
                acts = f"{row['control_range_n']:14.6g} {row['stroke_range_m']:12.6g}"
            else:
                acts = " ".join(f"{a['control_range_n']:14.6g} {a['stroke_range_m']:12.6g}"
                                for a in row["actuators"])
            print(f"{tau_txt} {pp} {acts}  {status}")
        for row in rows:
            if row["dt_note"]:
                print(f"  tau = {row['tau_s']:g} s: step {row['step_s']:.6g} s: {row['dt_note']}")
    return rows


def _force(spec: str, preset, plat):
    """The --force model (:func:`jacketctl.model.presets.force_from_spec`); plain ``wave``
    is the preset's wave force."""
    from ..model.forces import ForceError
    from ..model.presets import force_from_spec

    try:
        return force_from_spec(spec, plat, preset)
    except ForceError as e:
        msg = str(e)
        raise UserError(f"--{msg}" if msg.startswith("force wave:") else msg) from None


def _simulation_inputs(args, preset, plat):
    n = plat.n_states
    m = plat.n_actuators
    K = read_gain(args.gain, n, m)
    delays = getattr(args, "delays", None)
    if delays is not None:
        if args.tau is not None or getattr(args, "tau_profile", None) is not None:
            raise UserError("give --delays or --tau / --tau-profile, not both")
        vals = parse_delays(delays, m)
        # one actuator: the float, the very run of --tau T; m: one delay per channel
        taus = [vals[0]] if m == 1 else [tuple(vals)]
    elif getattr(args, "tau_profile", None) is not None:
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
        taus = parse_floats(args.tau, "--tau")
    for t in taus:
        if isinstance(t, float) and t < 0:
            raise UserError(f"--tau: delays must be >= 0, got {t:g}")
    duration = parse_scalar(args.duration, "--duration", positive=True) or preset.duration_s
    dt = parse_scalar(args.dt, "--dt", positive=True)
    x0 = None if args.x0 is None else bounded(parse_floats(args.x0, "--x0", n), "--x0")
    window = preset.window_for(duration)  # the preset's window scaled with the run
    if args.window is not None:
        a, b = parse_floats(args.window, "--window", 2)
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
    """Exact stability of the linear loop at a constant delay (delay.loop_stability); for
    one delay per channel (a tuple) the rightmost root by collocation
    (delay.loop_stability_delays; ``stable`` None when it has not settled); None for a
    time-varying delay or where no analysis applies."""
    from ..analysis.margin import loop_stability, loop_stability_delays

    if isinstance(tau, tuple):
        try:
            return loop_stability_delays(A, B, K, tau)
        except ValueError:
            return None
    if not isinstance(tau, float):
        return None  # time-varying delay profile: no exact analysis
    try:
        return loop_stability(A, B, K, tau)
    except ValueError:  # e.g. A with an eigenvalue on the imaginary axis
        return None


def _tau_text(tau) -> str:
    """A delay for messages: T, or T1,..,Tm for one per channel."""
    return ",".join(f"{t:g}" for t in tau) if isinstance(tau, tuple) else f"{tau:g}"


def _kernel_tau(tau):
    """The kernel's delay: a tuple (one per channel) as an (m,) array."""
    import numpy as np

    return np.asarray(tau, dtype=float) if isinstance(tau, tuple) else tau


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
                f"simulate: the run at tau = {_tau_text(tau)} s diverges with dt = {2 * dt:g} s "
                "although "
                f"the linear loop is exactly stable, and halving the step again exceeds the "
                f"step limit ({e}); give a shorter --duration or a smaller --dt") from None
        r2 = simulate(A, B, D, K, _kernel_tau(tau), duration=duration, x0=x0, force=force,
                      dt=dt)
        if not r2.diverged:
            return r2, k
    if limits is not None:
        return r, -_MAX_STEP_HALVINGS
    z = stab.rightmost_root
    root = "" if z is None else f", rightmost root {z.real:+.3g} 1/s"
    raise ComputationError(
        f"simulate: the run at tau = {_tau_text(tau)} s diverges even with dt = {dt:g} s "
        "although "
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
    limited, not K x) and the limit hits (controllers.measure_controller).

    Several actuators (s the (m, n) stroke matrix): the same measures per channel / TMD in
    ``by_actuator`` (a list of m dicts) and the one-actuator keys the largest actuator's
    (``stroke_limit_hit``: true if any TMD's stroke exceeds the limit)."""
    import numpy as np

    from ..controllers import ControlledRun, measure_controller, state_feedback

    n = C.shape[1]
    if np.ndim(s) == 2:
        return _limited_measures_channels(r, limits, C, s, win, n)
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


def _limited_measures_channels(r, limits, C, S, win, n: int) -> dict[str, Any]:
    """:func:`_limited_measures` of an m-actuator run (S (m, n), row c TMD c's stroke)."""
    import numpy as np

    from ..controllers import ControlledRun, measure_controller, state_feedback

    m_act = S.shape[0]
    run = ControlledRun(result=r, controller=state_feedback(r.gain[:, :n]), limits=limits,
                        n=n)
    mc = measure_controller(run, C, S, win)
    a, b = mc.window
    sel = (r.t >= a) & (r.t <= b)
    acts = []
    for c in range(m_act):
        # each channel's force is 0 until its own delay and jumps there: its RMS from its
        # first nonzero value on, as for one actuator
        t, u = r.t[sel], r.u[sel][:, c]
        nz = np.flatnonzero(u)
        t, u = (t[nz[0]:], u[nz[0]:]) if nz.size else (t[:0], u[:0])
        peak = float(mc.stroke_peak_by_actuator[c])
        sat, rate = mc.saturated_fraction_by_actuator, mc.rate_limited_fraction_by_actuator
        acts.append({
            "control_range_n": float(mc.control_range_by_actuator[c]),
            "control_rms_n": float(np.sqrt(np.trapezoid(u * u, t) / (b - a))) if b > a
            else None,
            "stroke_peak_m": peak,
            "stroke_limit_hit": None if mc.stroke_limit_hit_by_actuator is None
            else bool(mc.stroke_limit_hit_by_actuator[c]),
            "saturated_fraction": None if sat is None else float(sat[c]),
            "rate_limited_fraction": None if rate is None else float(rate[c]),
        })

    def largest(k):
        vals = [a[k] for a in acts if a[k] is not None]
        return max(vals) if vals else None

    return {"control_range_n": largest("control_range_n"),
            "control_rms_n": largest("control_rms_n"),
            "stroke_peak_m": largest("stroke_peak_m"),
            "stroke_limit_hit": mc.stroke_limit_hit,
            "saturated_fraction": largest("saturated_fraction"),
            "rate_limited_fraction": largest("rate_limited_fraction"),
            "by_actuator": acts}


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
            results = simulate_batch(A, B, D, [(K, _kernel_tau(t)) for t in taus],
                                     duration=duration,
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
    m_act = plat.n_actuators
    # one TMD: the stroke row s (n,); m: the (m, n) stroke matrix and the relative velocities
    # (the actuators' power), row c actuator c's
    s = plat.stroke_vector() if m_act == 1 else plat.stroke_matrix()
    sv = None if m_act == 1 else plat.stroke_velocity_matrix()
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
            row_warn.append(f"tau = {_tau_text(tau)} s: {note}")
        if limited_diverged:
            row_warn.append(f"tau = {_tau_text(tau)} s: the run diverges with the actuator "
                            f"limits at every step down to dt / {2 ** _MAX_STEP_HALVINGS}, "
                            "although the unlimited linear loop is exactly stable: the "
                            "limits destabilise it")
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
        Cp = np.pad(C, ((0, 0), (0, nx - C.shape[1])))
        if m_act == 1:
            sp = np.pad(s, (0, nx - s.size))
            m = measure(r, Cp, sp, win if win[0] < win[1] else None)
        else:  # rate limits: the actuator states are extra columns (no stroke, no velocity)
            sp, svp = (np.pad(v, ((0, 0), (0, nx - v.shape[1]))) for v in (s, sv))
            m = measure(r, Cp, sp, win if win[0] < win[1] else None, sv=svp)
        lim = None if limits is None else _limited_measures(r, limits, C, s, m.window)
        rows.append(
            {
                # time-varying: the upper bound; one delay per channel: the largest
                "tau_s": (r.tau if r.profile is not None or isinstance(tau, tuple) else tau),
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
                # Absolute floor accelerations a = Cv x' (metrics.measure: from the state
                # derivative, both one-sided values at tau), per floor; g = 9.80665 m/s^2.
                "floors_accel_peak_m_s2": m.floors_accel_peak,
                "floors_accel_peak_g": m.floors_accel_peak_g,
                "floors_accel_rms_m_s2": m.floors_accel_rms,
                "floors_accel_rms_g": m.floors_accel_rms_g,
            }
        )
        if lim is not None:
            rows[-1]["control_range_n"] = lim["control_range_n"]
            rows[-1]["control_rms_n"] = lim["control_rms_n"]
        if m_act > 1:
            rows[-1].update(_actuator_rows(r, m, s, tau, m_act,
                                           None if lim is None else lim["by_actuator"]))
    return results, rows


def _actuator_rows(r, m, S, tau, m_act: int, lim=None) -> dict[str, Any]:
    """The m > 1 keys of a row: ``delays_s`` (each channel's delay, s), ``actuators`` (one
    object per actuator: its force range / RMS, stroke range / RMS / peak, peak power, from
    metrics.measure's per-actuator arrays; the limit keys stroke_limit_hit,
    saturated_fraction, rate_limited_fraction null) and the m = 1 keys control_range_n,
    control_rms_n, stroke_range_m, stroke_rms_m set to the largest actuator's.

    With actuator limits ``lim`` (:func:`_limited_measures`' ``by_actuator``): each
    actuator's force range / RMS are the applied (limited) force's at the mesh points, and
    its stroke peak and limit keys are from controllers.measure_controller."""
    import numpy as np

    taus = list(tau) if isinstance(tau, tuple) else (
        list(np.asarray(r.taus, dtype=float)) if r.taus is not None else [r.tau] * m_act)
    a, b = m.window
    sel = (r.t >= a) & (r.t <= b)
    xs = r.x[sel][:, :S.shape[1]]  # the window's plant states, selected once
    acts = []
    for c in range(m_act):
        stroke = xs @ S[c]
        acts.append({
            "actuator": c + 1,
            "delay_s": float(taus[c]),
            "control_range_n": float(m.control_range_by_actuator[c]),
            "control_rms_n": float(m.control_rms_by_actuator[c]),
            "stroke_range_m": float(m.stroke_range_by_actuator[c]),
            "stroke_rms_m": float(m.stroke_rms_by_actuator[c]),
            # at the mesh points in the window (the range / RMS use the interpolant)
            "stroke_peak_m": float(np.max(np.abs(stroke))) if stroke.size else None,
            "power_peak_w": (None if m.power_peak_by_actuator is None
                             else float(m.power_peak_by_actuator[c])),
            "stroke_limit_hit": None, "saturated_fraction": None,
            "rate_limited_fraction": None,
        })
        if lim is not None:
            acts[-1].update(lim[c])
    # the one-actuator keys hold the largest actuator's value, as Metrics' scalar fields and
    # the sweep's columns do
    keys = ("control_range_n", "control_rms_n", "stroke_range_m", "stroke_rms_m")
    return {"delays_s": [float(t) for t in taus], "actuators": acts,
            **{k: max(a[k] for a in acts) for k in keys}}


def _actuator_limit_status(acts: list[dict[str, Any]]) -> str:
    """The limit hits of an m-actuator row for the text table: "; STROKE LIMIT HIT (TMD
    1)", "; saturated u2 67.4 % of the time", ... (empty when no limit binds)."""
    out = ""
    hit = [str(a["actuator"]) for a in acts if a["stroke_limit_hit"]]
    if hit:
        out += f"; STROKE LIMIT HIT (TMD {', '.join(hit)})"
    for key, what in (("saturated_fraction", "saturated"),
                      ("rate_limited_fraction", "rate limited")):
        parts = [f"u{a['actuator']} {100 * a[key]:.3g} %" for a in acts if a[key]]
        if parts:
            out += f"; {what} {', '.join(parts)} of the time"
    return out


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


def _write_csv(path: Path, r, n_modes: int, n: int | None = None) -> None:
    import numpy as np

    # the plant states (a rate limit's actuator state is not one): 2 N + 2 m
    n = 2 * n_modes + 2 if n is None else n
    us = ["u"] if r.u.ndim == 1 else [f"u{c + 1}" for c in range(r.u.shape[1])]
    header = ["t"] + [f"x{i + 1}" for i in range(n)] + us + [f"f{i + 1}" for i in range(n_modes)]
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
