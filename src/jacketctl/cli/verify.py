"""``jacketctl verify``: check a certificate of LMI (8) or (22) from a design file for a gain."""

from __future__ import annotations

from typing import Any

from .args import UserError, add_common, load_platform, model_echo, parse_scalar, read_gain


def add_parser(sub: Any) -> None:
    """``jacketctl verify``: its options."""
    p = sub.add_parser("verify", help="check a certificate of (8) or (22) for a gain")
    add_common(p)
    p.add_argument("--gain", required=True, metavar="G",
                   help="as for margin (several actuators: a gain file with an m x n matrix, "
                   "e.g. the design file itself)")
    p.add_argument("--tau", default=None, metavar="S",
                   help="delay the certificate must cover, s (default: the file's tau_s for "
                        "a (22) certificate P, Q, R; 0 for LMI (8), P only)")
    p.add_argument("--certificate", required=True, metavar="FILE",
                   help="design file (.toml/.json/.mat) with certificate P [, Q, R]")
    p.add_argument("--mu", default=None, metavar="MU",
                   help="bound of eq. (5) (default: the file's, else the preset's)")


def check_payload(chk) -> dict[str, Any]:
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

    preset, plat, msgs = load_platform(args, actuators=True)
    A, B, D = plat.matrices()
    n = plat.n_states
    m = plat.n_actuators
    K = read_gain(args.gain, n, m)  # (m, n) from a gain file for m > 1
    tau = parse_scalar(args.tau, "--tau", nonnegative=True)
    try:
        doc = load_design(args.certificate)
    except DesignFileError as e:
        raise UserError(str(e)) from None
    tau_source = "--tau" if tau is not None else "file"
    cert = doc["certificate"]
    mu = parse_scalar(args.mu, "--mu", positive=True)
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
               "condition": condition, **check_payload(chk),
               "certificate_file": str(args.certificate), "warnings": msgs,
               **model_echo(preset)}
    if m > 1:
        payload["actuators"] = m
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
