"""``jacketctl certify``: the largest delay (or one delay) a Jensen, Wirtinger or
Bessel-Legendre condition certifies for a fixed gain."""

from __future__ import annotations

from typing import Any

from ..synthesis.errors import SoundnessError
from .args import (
    ComputationError,
    UserError,
    add_common,
    load_platform,
    model_echo,
    parse_scalar,
    parse_tolerance,
    read_gain,
)
from .verify import check_payload


def add_parser(sub: Any) -> None:
    """``jacketctl certify``: its options."""
    p = sub.add_parser("certify", help="largest delay (or one delay) a Jensen / Wirtinger / "
                       "Bessel-Legendre condition certifies for a fixed gain")
    add_common(p)
    p.add_argument("--gain", required=True, metavar="G",
                   help="as for margin (several actuators: a gain file with an m x n matrix)")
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


def cmd_certify(args) -> dict[str, Any]:
    from ..analysis.margin import delay_margin
    from ..synthesis import lkf
    from ..synthesis.conditions import condition_order
    preset, plat, msgs = load_platform(args, actuators=True)
    A, B, D = plat.matrices()
    m = plat.n_actuators
    K = read_gain(args.gain, plat.n_states, m)  # (m, n) from a gain file for m > 1
    try:
        condition_order(args.condition)
    except ValueError as e:
        raise UserError(f"--condition: {e}") from None
    cond = args.condition.lower()
    mu = parse_scalar(args.mu, "--mu", nonnegative=True)
    mu = preset.mu if mu is None else mu
    tau = parse_scalar(args.tau, "--tau", nonnegative=True)
    tol = parse_tolerance(args.tol)
    base = {"condition": args.condition, "gain": K, "mu": mu, "solver": args.solver,
            "warnings": msgs, **model_echo(preset)}
    if m > 1:  # the conditions and the exact margin are those of the m-input loop
        base["actuators"] = m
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
            chk = check_payload(c.check)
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
