"""The DDSFC design shipped in the package, shared by ``reproduce`` and ``delays``.

The DDSFC design (Propositions 2-3, cone complementarity) is the first certifiable iterate of
a nonconvex path whose steps SCS solves, so its gain moves with the SCS patch version. To
make every printed DDSFC number the same under every supported solver version, ``jacketctl
reproduce`` and ``jacketctl delays`` use the design file shipped in the package
(:data:`SHIPPED_DDSFC`, made by ``scripts/make_shipped_design.py`` with its provenance:
library versions, date, CCL settings, plant hash). :func:`load_shipped_ddsfc` re-checks its
certificate of (22) in numpy on the caller's plant and refuses the file if it fails; both
commands design anew only with ``--redesign`` (:func:`make_ddsfc_design`).
:func:`ddsfc_design_record` is the JSON record of which design was used and how it was made
(``ddsfc_design`` in ``reproduce``'s results.json and in ``delays --json``).
"""

from __future__ import annotations

import inspect
from pathlib import Path
from typing import Any

import numpy as np

from ..io.designfile import DesignFileError, load_design
from ..io.provenance import environment
from ..synthesis.certificates import check_ddsfc
from ..synthesis.ddsfc import design_ddsfc
from ..synthesis.errors import DesignError

__all__ = ["DDSFC_DESIGN_TAU", "SHIPPED_DDSFC", "shipped_ddsfc_path", "load_shipped_ddsfc",
           "make_ddsfc_design", "ccl_settings", "describe_ddsfc", "ddsfc_design_record"]

#: Design delay of the shipped DDSFC (s), the source's.
DDSFC_DESIGN_TAU = 0.08
#: The shipped DDSFC design file: package data, made by ``scripts/make_shipped_design.py``
#: (its provenance inside).
SHIPPED_DDSFC = "ddsfc_paper_calibrated_tau0.08.json"


def ccl_settings() -> dict[str, Any]:
    """The settings a DDSFC design is made with: the keyword defaults of
    :func:`jacketctl.synthesis.ddsfc.design_ddsfc` (CCL iterations, solvers, relaxation,
    test schedule, warm start)."""
    return {k: p.default for k, p in inspect.signature(design_ddsfc).parameters.items()
            if p.default is not inspect.Parameter.empty and k not in ("mu", "progress")}


def make_ddsfc_design(A, B, D, mu: float, tau: float = DDSFC_DESIGN_TAU,
                      solver: str = "CLARABEL") -> dict[str, Any]:
    """A certified DDSFC design (CCL, Proposition 3) at delay ``tau`` (s) as a dict: gain
    (n,), certificate P, Q, R (n, n) of (22), and how it was made. Raises
    :class:`~jacketctl.synthesis.errors.DesignError` if it does not certify."""
    d = design_ddsfc(A, B, D, tau, mu, solver=solver)
    if not d.certified:
        raise DesignError("DDSFC design not certified: " + "; ".join(d.check.reasons))
    return {"gain": d.gain, "certificate": {"P": d.P, "Q": d.Q, "R": d.R},
            "solver": d.solver, "ccl_solver": d.ccl_solver, "solve_s": d.solve_s,
            "iterations": d.iterations, "proved_by": d.proved_by,
            "lmi_max_eig": d.lmi_max_eig, "delay_margin_s": d.delay_margin_s,
            "condition": "(22)", "ccl_settings": {**ccl_settings(), "solver": solver}}


def shipped_ddsfc_path() -> Path:
    """Path of the shipped DDSFC design file (package data, read only)."""
    return Path(__file__).resolve().parent.parent / "data" / SHIPPED_DDSFC


def load_shipped_ddsfc(A, B, D, mu: float, path: str | Path | None = None,
                       command: str = "reproduce") -> dict[str, Any]:
    """The shipped DDSFC design, its certificate of (22) re-checked in numpy on this plant.

    ``A`` (n, n), ``B``, ``D`` (n,): the plant of eq. (6); ``mu``: the bound of eq. (5);
    ``path``: another file to load instead (default :func:`shipped_ddsfc_path`);
    ``command``: the jacketctl command named in the error's ``--redesign`` hint.

    Returns the design dict (``gain`` (n,) in N per unit state, ``certificate`` P, Q, R,
    its ``provenance``, ``file``, ``lmi_max_eig`` of the check). Raises
    :class:`~jacketctl.synthesis.errors.DesignError` (one line) if the file is missing or
    unreadable, is not a DDSFC design at 0.08 s for this mu, or its certificate fails.
    """
    path = shipped_ddsfc_path() if path is None else Path(path)
    redo = f"; run `jacketctl {command} --redesign` to design anew"
    try:
        doc = load_design(path)
    except DesignFileError as e:
        raise DesignError(f"shipped DDSFC design: {e}{redo}") from None
    c = doc["certificate"]
    n = np.asarray(A).shape[0]
    if (doc["kind"] != "ddsfc" or abs(doc["tau_s"] - DDSFC_DESIGN_TAU) > 1e-12
            or doc["mu"] is None or abs(doc["mu"] - mu) > 1e-12
            or doc["gain"].shape != (n,)
            or any(c.get(k) is None or c[k].shape != (n, n) for k in "PQR")):
        raise DesignError(f"shipped DDSFC design {path.name} is not a DDSFC design at "
                          f"tau = {DDSFC_DESIGN_TAU} s, mu = {mu:g} for this plant{redo}")
    chk = check_ddsfc(A, B, D, doc["gain"], c["P"], c["Q"], c["R"], DDSFC_DESIGN_TAU, mu)
    if not chk.certified:
        raise DesignError(f"shipped DDSFC design {path.name} fails its certificate of (22) "
                          f"on this plant ({'; '.join(chk.reasons)}){redo}")
    return {"gain": doc["gain"], "certificate": c, "provenance": doc["provenance"],
            "file": path.name, "lmi_max_eig": chk.lmi_max_eig}


def describe_ddsfc(d: dict[str, Any]) -> str:
    """How a DDSFC design was made (one sentence for reports), from its ``origin``
    (``"shipped"`` or ``"redesigned"``) and provenance."""
    if d["origin"] == "shipped":
        pv = d["provenance"]
        v = pv.get("versions", {})
        cs = pv.get("ccl_settings", {})
        return (f"shipped design file `{d['file']}` (package data, made by "
                f"`{pv.get('made_by', '?')}` on {pv.get('date', '?')} with SCS "
                f"{v.get('scs', '?')}, cvxpy {v.get('cvxpy', '?')}, Clarabel "
                f"{v.get('clarabel', '?')}, numpy {v.get('numpy', '?')}; CCL steps by "
                f"{cs.get('ccl_solver', '?')}, certificate by {cs.get('solver', '?')}, "
                f"max {cs.get('max_iter', '?')} iterations, relax {cs.get('relax', '?')}; "
                f"certified by {pv.get('proved_by', '?')} after {pv.get('iterations', '?')} "
                f"iterations); its certificate of (22) re-checked in numpy on load (max eig "
                f"{d['lmi_max_eig']:.3e})")
    cs = d.get("ccl_settings", {})
    return (f"designed in this run (`--redesign`, design cache keyed by the design code and "
            f"solver versions): CCL steps by {cs.get('ccl_solver', '?')}, certificate by "
            f"{cs.get('solver', '?')}, certified by {d.get('proved_by', '?')} after "
            f"{d.get('iterations', '?')} iterations")


def ddsfc_design_record(d: dict[str, Any]) -> dict[str, Any]:
    """The JSON record of the DDSFC design used: ``used`` (``"shipped"`` or
    ``"redesigned"``), ``file`` (or None), ``provenance`` (the file's; for a new design its
    settings and this run's environment), ``lmi_max_eig`` of the (22) check and ``made``
    (:func:`describe_ddsfc`). ``d`` has ``origin``, ``file``, ``lmi_max_eig``, ``made``."""
    return {
        "used": d["origin"], "file": d["file"],
        "provenance": d.get("provenance") if d["origin"] == "shipped" else {
            k: d.get(k) for k in ("solver", "ccl_solver", "iterations", "proved_by",
                                  "ccl_settings")} | {"environment": environment()},
        "lmi_max_eig": d["lmi_max_eig"], "made": d["made"]}
