"""``jacketctl model``: the state-space matrices A, B, D of eqs. (3)-(4) of a preset."""

from __future__ import annotations

from typing import Any

from .args import add_common, load_platform, model_echo


def add_parser(sub: Any) -> None:
    """``jacketctl model``: its options."""
    p = sub.add_parser("model", help="state-space matrices A, B, D of eqs. (3)-(4)")
    add_common(p)


def cmd_model(args) -> dict[str, Any]:
    import numpy as np

    preset, plat, msgs = load_platform(args, actuators=True)
    A, B, D = plat.matrices()
    ev = np.linalg.eigvals(A)
    ev = ev[np.lexsort((ev.imag, ev.real))]
    payload = {
        "preset": preset.name,
        "A": A, "B": B, "D": D,
        "C": plat.output_matrix(),
        "params": plat.to_flat(),
        "floor_names": list(plat.floor_names),
        "state": _state_names(plat.n_modes, plat.n_tmds),
        "open_loop_eigenvalues": [[z.real, z.imag] for z in ev],
        "consistency": plat.consistency(),
        "warnings": msgs,
        **model_echo(preset),
    }
    if plat.n_actuators > 1:  # B has m columns; one stroke row per TMD (zTj - xd_j = S x)
        payload["actuators"] = plat.n_actuators
        payload["stroke_matrix"] = plat.stroke_matrix()
    if not args.json:
        np.set_printoptions(precision=6, suppress=False, linewidth=120)
        print(f"preset: {preset.name} -- {preset.description}")
        print("state x = [" + ", ".join(payload["state"]) + "]")
        for k, v in plat.to_flat().items():
            print(f"  {k:12s} = {v}")
        print("A =\n" + np.array2string(A, precision=6))
        if B.ndim == 1:
            print("B =", np.array2string(B, precision=6))
        else:  # m actuators: one column each
            print(f"B ({B.shape[0]} x {B.shape[1]}, one column per actuator) =\n"
                  + np.array2string(B, precision=6))
        print("D =\n" + np.array2string(D, precision=1))
        print("open-loop eigenvalues (1/s):")
        for z in ev:
            print(f"  {z.real: .6f} {z.imag:+.6f}j")
    return payload


def _state_names(n_modes: int, n_tmds: int = 1) -> list[str]:
    """[z1, z1', ..., zN, zN', zT, zT'] (one TMD) or [..., zT1, zT1', ..., zTm, zTm']."""
    names = []
    for i in range(n_modes):
        names += [f"z{i + 1}", f"z{i + 1}'"]
    if n_tmds == 1:
        return names + ["zT", "zT'"]
    for j in range(n_tmds):
        names += [f"zT{j + 1}", f"zT{j + 1}'"]
    return names
