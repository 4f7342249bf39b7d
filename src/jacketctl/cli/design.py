"""``jacketctl design sfc|ddsfc``: a certified state feedback of LMI (8) (Proposition 1) or of
Propositions 2-3 (CCL), optionally saved with its certificate and provenance."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from ..synthesis.errors import DesignError
from .args import (
    ComputationError,
    Parser,
    Progress,
    UserError,
    add_common,
    gain_lines,
    load_platform,
    model_echo,
    package_version,
    parse_scalar,
    parse_tolerance,
    stderr_log,
)


def add_parser(sub: Any) -> None:
    """``jacketctl design``: its options."""
    p = sub.add_parser("design", help="design a certified state feedback (SFC or DDSFC)")
    dsub = p.add_subparsers(dest="design_kind", metavar="KIND", parser_class=Parser)
    q = dsub.add_parser("sfc", help="delay-free state feedback of LMI (8), Proposition 1")
    add_common(q)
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
    add_common(q)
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
    q.add_argument("--method", default="ccl", choices=("ccl", "eps-start"),
                   help="ccl: the paper's CCL (default); eps-start: the convex eps condition "
                   "first, then the CCL (always certified by the numpy check of (22))")
    q.add_argument("--save", default=None, metavar="FILE",
                   help="write gain + certificate + provenance (.toml, .json or .mat)")


def cmd_design(args) -> dict[str, Any]:
    if args.design_kind is None:
        raise UserError("design: choose a kind: sfc or ddsfc")
    preset, plat, msgs = load_platform(args, actuators=True)
    A, B, D = plat.matrices()
    mu = parse_scalar(args.mu, "--mu", positive=True)
    mu = preset.mu if mu is None else mu
    solver = args.solver.upper()
    if args.save is not None:  # fail now, not after the design
        save = Path(args.save)
        if not save.parent.is_dir():
            raise UserError(f"--save: directory {save.parent} does not exist")
        if save.is_dir():
            raise UserError(f"--save: {save} is a directory")
    try:
        if args.design_kind == "sfc":
            payload = _design_sfc(args, preset, plat, A, B, D, mu, solver, msgs)
        else:
            payload = _design_ddsfc(args, preset, plat, A, B, D, mu, solver, msgs)
    except DesignError as e:
        raise ComputationError(str(e)) from None
    if plat.n_actuators > 1:  # the gain is (m, n): one row per actuator
        payload["actuators"] = plat.n_actuators
    return {**payload, **model_echo(preset)}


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
        print("\n".join(gain_lines(d.gain)))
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
        tol = parse_tolerance(args.tol)
        def step(tau: float, certified: bool, iterations: int) -> None:
            stderr_log(f"DDSFC --max-tau: tau = {tau:.6g} s "
                        + (f"certified ({iterations} iterations)" if certified
                           else "not certified"))

        r = max_certified_delay(A, B, D, mu, tol=tol, max_iter=args.max_iter, solver=solver,
                                progress=step,
                                # only a non-default method is passed: callers' fakes and
                                # wrappers of the old signature keep working
                                **({} if args.method == "ccl" else {"method": args.method}))
        d = r.design
        payload = {
            "max_certified_tau_s": r.max_certified_tau,
            "bracket_s": list(r.bracket),
            "gain": None if d is None else d.gain,
            "designs": [{"tau_s": t, "certified": c, "iterations": i} for t, c, i in r.designs],
            "tol_s": r.tol,
            "mu": mu,
            "delay_margin_s": None if d is None else d.delay_margin_s,
            "method": args.method,
            "messages": msgs,
        }
        if d is not None:
            payload["saved"] = _save_ddsfc(args, preset, plat, d, mu)
        if not args.json:
            print(f"largest certified design delay: {r.max_certified_tau:.6g} s "
                  f"(bracket [{r.bracket[0]:.6g}, {r.bracket[1]:.6g}] s, tol {r.tol:g} s)")
            if d is not None:
                print("\n".join(gain_lines(d.gain)))
                _print_margin(d.delay_margin_s)
        return payload
    if args.tau is None:
        raise UserError("design ddsfc: give --tau S (or --max-tau)")
    tau = parse_scalar(args.tau, "--tau", positive=True)
    bar = Progress(True, f"DDSFC tau = {tau:g} s")
    try:
        d = design_ddsfc(A, B, D, tau, mu, max_iter=args.max_iter, solver=solver, progress=bar,
                         method=args.method)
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
        "method": d.method,
        "messages": msgs,
    }
    payload["saved"] = _save_ddsfc(args, preset, plat, d, mu)
    if not args.json:
        print(f"DDSFC (Propositions 2-3, tau = {tau:g} s, mu = {mu:g}, CCL steps by "
              f"{d.ccl_solver}, certificate by {d.solver}): "
              f"certified by {d.proved_by} after {d.iterations} iterations, "
              f"max eig of (22) = {d.lmi_max_eig:.3e}")
        print("\n".join(gain_lines(d.gain)))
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


def _provenance(preset, plat, **extra) -> dict[str, Any]:
    return {"version": package_version(), "preset": preset.name, "params": plat.to_flat(),
            "added_mass": preset.added_mass, **extra}


def _save(args, **kw) -> str | None:
    from ..io.designfile import DesignFileError, save_design

    if args.save is None:
        return None
    try:
        return str(save_design(args.save, **kw))
    except DesignFileError as e:
        raise UserError(f"--save: {e}") from None
