"""Calibration of the constants the source does not give: the wave-force scale and the
floors' mode shapes (spec section 1, "The nonlinear self-excited wave force").

The source's wave force comes from an appendix we do not have, and it reports floor
amplitudes without the floors' mode-shape values. This module fits a handful of named,
bounded unknowns so that simulations with the **published** SFC gain (``paper-sfc``)
reproduce the source's Section 5 numbers (spec section 3, Table 1):

* no control (TMD attached, u = 0): floor 1-3 peak-to-peak 1.3738, 1.4489, 1.5634 m;
* SFC at tau = 0: floor 1-3 peak-to-peak 0.2226, 0.2434, 0.2590 m, force range 5.73e4 N.

Unknowns (all bounded; see :data:`UNKNOWNS`):

* ``cd``, ``cm``: effective Morison drag and inertia coefficients of the jacket
  description's legs (placeholder geometry: 4 legs of 1.2 m in phase), i.e. scales of
  the drag and inertia terms; bounded to a factor 20 around the textbook 1 and 2. One Cd
  and one Cm for all members: a description whose members differ in them is refused
  (:func:`check_uniform_coefficients`), not scaled.
* ``floor3``: mode-1 shape at floor 3 relative to the TMD location (phi1), in (0, 1]
  (no floor moves more than the TMD location); ``floor2``, ``floor1``: each floor's
  mode-1 shape relative to the floor above, in [0, 1] (mode 1 grows with height).

The mode-2 floor values are not fitted (mode 2 is barely excited at 1.8 rad/s, so the
data cannot pin them): they are the placeholder cantilever shape at the placeholder floor
elevations of ``data/jacket_paper.toml``, and the preset says so.

Measuring choices (:data:`MEASURING`, used for every experiment on the calibrated
preset): x0 = 0 (the platform at rest when the wave starts), 300 s runs, measured over
[200, 300] s, after the start-up transient has decayed.

Method: bounded nonlinear least squares (``scipy.optimize.least_squares``, trust region
reflective, forward differences) on the 7 relative residuals ``sim / target - 1``, with
cd, cm in log space. The two simulations per evaluation depend only on (cd, cm); floor
values only re-measure stored runs. Identifiability from the Jacobian at the solution.
Deterministic: fixed start, fixed algorithm, deterministic simulations.

Outputs (``jacketctl calibrate``; never the installed package): the preset file
(:data:`DEFAULT_PRESET_FILE` in the working directory, or ``--out FILE``) and its fit report
``NAME-fit.json`` next to it (:func:`fit_report`). A fit whose worst residual exceeds 2 %
writes the report only, no preset (exit 3).

The wave kinematics form is a modelling choice (spec: the source's (k, w) pair is off
the dispersion relation, so the two textbook forms differ ~10x): the calibration tries
the model's default ``engineering`` form first and falls back to ``potential`` only if
the engineering form cannot reach the 2 % target within the bounds; both fits are
recorded.
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import tomli_w

from .. import __version__
from ..io.gains import NAMED_GAINS
from ..io.jsonsafe import jsonable
from ..model import waves as _waves
from ..model.forces import MorisonWave
from ..model.presets import PRESETS
from .reference import PAPER_TABLE

__all__ = [
    "MEASURING",
    "TARGETS",
    "UNKNOWNS",
    "Unknown",
    "CalibrationFit",
    "fit",
    "calibrate",
    "check_uniform_coefficients",
    "preset_document",
    "write_preset",
    "write_report",
    "fit_report",
    "report_path",
    "worst_residual",
    "DEFAULT_PRESET_FILE",
    "BOUNDS",
    "PHYSICAL_LIMITS",
    "unknowns",
    "physical_refit",
]

#: Measuring choices for every experiment on the calibrated preset.
MEASURING = {"duration_s": 300.0, "window_s": (200.0, 300.0), "x0": "zero"}

TOLERANCE = 0.02  # target: every fitted quantity within 2 %


@dataclass(frozen=True)
class Unknown:
    """A calibrated quantity: bounds, start, and whether it is fitted in log space."""

    name: str
    lo: float
    hi: float
    start: float
    log: bool
    meaning: str


UNKNOWNS: tuple[Unknown, ...] = (
    Unknown("cd", 0.05, 5.0, 0.5, True,
            "effective Morison drag coefficient of the description's legs (4 x 1.2 m)"),
    Unknown("cm", 0.1, 10.0, 1.0, True,
            "effective Morison inertia coefficient of the description's legs"),
    Unknown("floor3", 0.02, 1.0, 0.5, False,
            "mode-1 shape at floor 3 / mode-1 shape at the TMD (phi1)"),
    Unknown("floor2", 0.0, 1.0, 0.9, False, "mode-1 shape at floor 2 / at floor 3"),
    Unknown("floor1", 0.0, 1.0, 0.9, False, "mode-1 shape at floor 1 / at floor 2"),
)


#: Bound sets of :func:`fit`: ``"default"`` (:data:`UNKNOWNS`, the shipped preset's fit) and
#: ``"physical"`` (:data:`PHYSICAL_LIMITS` tightened in).
BOUNDS = ("default", "physical")
#: Physical limits of the ``"physical"`` bound set: Cm >= 1, the Froude-Krylov part of the
#: inertia coefficient (Cm = 1 + Ca with an added-mass coefficient Ca >= 0); the shipped
#: calibrated preset's Cm = 0.88 lies below it.
PHYSICAL_LIMITS: dict[str, tuple[float, float]] = {"cm": (1.0, 10.0)}


def unknowns(bounds: str = "default") -> tuple[Unknown, ...]:
    """:data:`UNKNOWNS` under a bound set of :data:`BOUNDS` (starts moved inside)."""
    if bounds not in BOUNDS:
        raise ValueError(f"bounds: expected one of {', '.join(BOUNDS)}, got {bounds!r}")
    if bounds == "default":
        return UNKNOWNS
    out = []
    for u in UNKNOWNS:
        if u.name in PHYSICAL_LIMITS:
            lo, hi = PHYSICAL_LIMITS[u.name]
            u = Unknown(u.name, lo, hi, min(max(u.start, lo), hi), u.log, u.meaning)
        out.append(u)
    return tuple(out)


def _targets() -> dict[str, float]:
    nc = PAPER_TABLE["no control"]["floors_pp_m"]
    sfc = PAPER_TABLE["SFC tau=0"]["floors_pp_m"]
    out = {f"no_control_floor{j + 1}_pp_m": float(v) for j, v in enumerate(nc)}
    out.update({f"sfc_floor{j + 1}_pp_m": float(v) for j, v in enumerate(sfc)})
    out["sfc_control_range_n"] = float(PAPER_TABLE["SFC tau=0"]["control_range_n"])
    return out


#: The source's numbers the fit reproduces (spec section 3, Table 1).
TARGETS: dict[str, float] = _targets()


@dataclass(frozen=True)
class CalibrationFit:
    """One least-squares fit for one kinematics form.

    ``values``: fitted unknowns; ``simulated``/``residuals``: by target name (residual =
    simulated / target - 1); ``floors``: the (3, 2) floor output map (mode-1 column fitted,
    mode-2 column placeholder); ``identifiability``: Jacobian-based diagnostics.
    """

    kinematics: str
    values: dict[str, float]
    simulated: dict[str, float]
    residuals: dict[str, float]
    floors: tuple[tuple[float, float], ...]
    within_tolerance: bool
    at_bounds: tuple[str, ...]
    identifiability: dict[str, Any]
    nfev: int
    wall_s: float
    message: str
    bounds: str = "default"

    @property
    def max_abs_residual(self) -> float:
        return max(abs(v) for v in self.residuals.values())


def _mode2_floor_shape(platform) -> np.ndarray:
    return MorisonWave.for_platform(platform).floor_matrix()[:, 1]


def _floor_map(theta: dict[str, float], platform, mode2: np.ndarray) -> np.ndarray:
    phi1 = platform.phi[0]
    f3 = phi1 * theta["floor3"]
    f2 = f3 * theta["floor2"]
    f1 = f2 * theta["floor1"]
    return np.column_stack([[f1, f2, f3], mode2])


def check_uniform_coefficients() -> None:
    """Refuse (ValueError, one line) a jacket description whose members have different Cd
    or Cm: the fit has one Cd and one Cm, and does not scale unlike members together."""
    _, jac = _waves.load_description()
    if jac.common("cd") is None or jac.common("cm") is None:
        raise ValueError("calibrate: the jacket's members have different Cd/Cm; the fit "
                         "has one Cd and one Cm (give every member the same values)")


class _Forward:
    """Simulations cached by (cd, cm); floor maps re-measure the stored runs."""

    def __init__(self, kinematics: str, platform, gain) -> None:
        check_uniform_coefficients()
        self.kin = kinematics
        self.P = PRESETS["paper"].platform if platform is None else platform
        self.K = np.asarray(NAMED_GAINS["paper-sfc"] if gain is None else gain, dtype=float)
        self.A, self.B, self.D = self.P.matrices()
        self.mode2 = _mode2_floor_shape(self.P)
        self.cache: dict[tuple[float, float], tuple] = {}

    def runs(self, cd: float, cm: float):
        from ..simulation.kernel import simulate_batch

        key = (cd, cm)
        if key not in self.cache:
            force = MorisonWave.for_platform(self.P, cd=cd, cm=cm, kinematics=self.kin)
            self.cache[key] = tuple(simulate_batch(
                self.A, self.B, self.D, [(np.zeros(self.P.n_states), 0.0), (self.K, 0.0)],
                duration=MEASURING["duration_s"], force=force,
            ))
        return self.cache[key]

    def simulate(self, theta: dict[str, float]) -> dict[str, float]:
        from ..simulation.metrics import measure

        floors = _floor_map(theta, self.P, self.mode2)
        C = np.zeros((3, self.P.n_states))
        C[:, 0 : 2 * self.P.n_modes : 2] = floors
        s = self.P.stroke_vector()
        nc, sfc = self.runs(theta["cd"], theta["cm"])
        out: dict[str, float] = {}
        for label, run in (("no_control", nc), ("sfc", sfc)):
            if run.diverged:
                raise RuntimeError(f"calibration run diverged ({label}, theta = {theta})")
            m = measure(run, C, s, MEASURING["window_s"])
            for j, v in enumerate(m.floors_pp):
                out[f"{label}_floor{j + 1}_pp_m"] = float(v)
            if label == "sfc":
                out["sfc_control_range_n"] = float(m.control_range)
        return out


def _to_theta(z: np.ndarray) -> dict[str, float]:
    return {u.name: float(math.exp(v) if u.log else v) for u, v in zip(UNKNOWNS, z, strict=True)}


def _from_theta(theta: dict[str, float]) -> np.ndarray:
    return np.array([math.log(theta[u.name]) if u.log else theta[u.name] for u in UNKNOWNS])


def fit(
    kinematics: str = "engineering",
    *,
    start: dict[str, float] | None = None,
    platform=None,
    gain=None,
    max_nfev: int = 100,
    progress: Callable[[int, float], None] | None = None,
    bounds: str = "default",
) -> CalibrationFit:
    """Least-squares fit of :data:`UNKNOWNS` to :data:`TARGETS` for one kinematics form,
    within the bound set ``bounds`` (:data:`BOUNDS`; ``"physical"``: Cm >= 1)."""
    from scipy.optimize import least_squares

    unk = unknowns(bounds)
    t0 = time.perf_counter()
    fwd = _Forward(kinematics, platform, gain)
    names = list(TARGETS)
    target = np.array([TARGETS[k] for k in names])
    count = [0]

    def resid(z):
        sim = fwd.simulate(_to_theta(z))
        r = np.array([sim[k] for k in names]) / target - 1.0
        count[0] += 1
        if progress is not None:
            progress(count[0], float(np.max(np.abs(r))))
        return r

    theta0 = {u.name: u.start for u in unk} if start is None else dict(start)
    z0 = _from_theta(theta0)
    lo = _from_theta({u.name: u.lo for u in unk})
    hi = _from_theta({u.name: u.hi for u in unk})
    z0 = np.clip(z0, lo, hi)
    res = least_squares(resid, z0, bounds=(lo, hi), method="trf", diff_step=1e-4,
                        x_scale=1.0, xtol=1e-10, ftol=1e-12, gtol=1e-12, max_nfev=max_nfev)
    theta = _to_theta(res.x)
    sim = fwd.simulate(theta)
    residuals = {k: sim[k] / TARGETS[k] - 1.0 for k in names}
    at_bounds = tuple(
        u.name for u, z, a, b in zip(unk, res.x, lo, hi, strict=True)
        if min(abs(z - a), abs(b - z)) <= 1e-6 * max(1.0, abs(b - a))
    )
    floors = _floor_map(theta, fwd.P, fwd.mode2)
    return CalibrationFit(
        kinematics=kinematics,
        values=theta,
        simulated=sim,
        residuals=residuals,
        floors=tuple((float(a), float(b)) for a, b in floors),
        within_tolerance=all(abs(v) <= TOLERANCE for v in residuals.values()),
        at_bounds=at_bounds,
        identifiability=_identifiability(res.jac, names),
        nfev=int(res.nfev),
        wall_s=time.perf_counter() - t0,
        message=str(res.message),
        bounds=bounds,
    )


def _identifiability(J: np.ndarray, names: list[str]) -> dict[str, Any]:
    """What the data pin down: singular values of the Jacobian of the relative residuals
    and 1-sigma parameter errors for a 1 % error in every target."""
    J = np.asarray(J, dtype=float)
    sv = np.linalg.svd(J, compute_uv=False)
    sigma = {}
    try:
        cov = np.linalg.inv(J.T @ J) * 0.01**2
        err = np.sqrt(np.clip(np.diag(cov), 0.0, None))
        corr = cov / np.outer(err, err)
    except np.linalg.LinAlgError:
        err = np.full(J.shape[1], np.inf)
        corr = np.full((J.shape[1], J.shape[1]), np.nan)
    for u, e in zip(UNKNOWNS, err, strict=True):
        # log-space unknowns: the error is relative already
        sigma[u.name] = float(e)
    return {
        "singular_values": [float(v) for v in sv],
        "condition_number": float(sv[0] / sv[-1]) if sv[-1] > 0 else math.inf,
        "sigma_per_1pct_target_error": sigma,
        "sigma_note": "cd, cm: relative (log space); floor ratios: absolute",
        "pinned": [u.name for u in UNKNOWNS if sigma[u.name] < 0.05],
        "correlation": [[float(c) for c in row] for row in corr],
        "targets": names,
    }


def calibrate(
    *,
    kinematics: str | None = None,
    progress: Callable[[str, int, float], None] | None = None,
    max_nfev: int = 100,
    starts: dict[str, dict[str, float]] | None = None,
) -> tuple[CalibrationFit, list[CalibrationFit]]:
    """Run the fit; returns (chosen fit, all fits tried).

    With ``kinematics=None``: the ``engineering`` form first; ``potential`` only if
    engineering misses the 2 % target (both recorded). ``starts``: start values per
    kinematics form (default: each unknown's ``start``).
    """
    order = [kinematics] if kinematics else ["engineering", "potential"]
    fits = []
    for kin in order:
        cb = None if progress is None else (lambda i, r, k=kin: progress(k, i, r))
        f = fit(kin, max_nfev=max_nfev, progress=cb, start=(starts or {}).get(kin))
        fits.append(f)
        if f.within_tolerance:
            break
    ok = [f for f in fits if f.within_tolerance]
    chosen = ok[0] if ok else min(fits, key=lambda f: f.max_abs_residual)
    return chosen, fits


def physical_refit(chosen: CalibrationFit, *, max_nfev: int = 100,
                   progress: Callable[[int, float], None] | None = None) -> CalibrationFit:
    """The fit again within the ``"physical"`` bounds (Cm >= 1), same kinematics, started
    from ``chosen``'s values moved inside; reported beside it, never written as a preset."""
    start = dict(chosen.values)
    for name, (lo, hi) in PHYSICAL_LIMITS.items():
        start[name] = min(max(start[name], lo), hi)
    return fit(chosen.kinematics, start=start, max_nfev=max_nfev, progress=progress,
               bounds="physical")


def physical_record(f: CalibrationFit) -> dict[str, Any]:
    """The JSON record of a :func:`physical_refit` (new key ``physical_bounds`` of the
    calibrate output and fit report): the fit record plus its bounds."""
    rec = _fit_record(f)
    rec["bound_set"] = f.bounds
    rec["bounds"] = {u.name: [u.lo, u.hi] for u in unknowns(f.bounds)}
    return rec


def _fit_record(f: CalibrationFit) -> dict[str, Any]:
    return {
        "kinematics": f.kinematics,
        "values": f.values,
        "residuals": f.residuals,
        "simulated": f.simulated,
        "max_abs_residual": f.max_abs_residual,
        "within_2_percent": f.within_tolerance,
        "at_bounds": list(f.at_bounds),
        "nfev": f.nfev,
        "message": f.message,
    }


def preset_document(chosen: CalibrationFit, fits: list[CalibrationFit]) -> dict[str, Any]:
    """The TOML layout of the ``paper-calibrated`` preset (see presets.preset_from_dict)."""
    flagged = not chosen.within_tolerance
    ident = dict(chosen.identifiability)
    ident.pop("correlation", None)
    doc: dict[str, Any] = {
        "schema": "jacketctl.preset/1",
        "name": "paper-calibrated",
        "base": "paper",
        "description": (
            "paper preset + CALIBRATED wave force scale (cd, cm) and floor mode shapes "
            "(jacketctl calibrate); floors 1-3 as outputs"
            + ("; FLAGGED: the 2 % target was not reached" if flagged else "")
        ),
        "generated_by": f"jacketctl {__version__} calibrate",
        "duration_s": MEASURING["duration_s"],
        "window_s": list(MEASURING["window_s"]),
        "platform": {
            "floors": [list(r) for r in chosen.floors],
            "floor_names": ["floor1", "floor2", "floor3"],
        },
        "wave": {
            "kinematics": chosen.kinematics,
            "cd": chosen.values["cd"],
            "cm": chosen.values["cm"],
        },
        "calibration": {
            "calibrated": ["wave.cd", "wave.cm", "platform.floors[j][0] (mode 1, floors 1-3)"],
            "not_calibrated": [
                "platform.floors[j][1] (mode 2): placeholder cantilever shape at the "
                "placeholder floor elevations of data/jacket_paper.toml",
                "all other jacket description values: see data/jacket_paper.toml",
            ],
            "kinematics_choice": (
                "engineering form tried first (the model's default); potential form used only "
                "if engineering missed the 2 % target within the bounds"
            ),
            "flagged": flagged,
            "method": "scipy.optimize.least_squares (trf, bounded), relative residuals, "
                      "published SFC gain paper-sfc",
            "measuring": {"duration_s": MEASURING["duration_s"],
                          "window_s": list(MEASURING["window_s"]), "x0": MEASURING["x0"]},
            "targets": TARGETS,
            "bounds": {u.name: [u.lo, u.hi] for u in UNKNOWNS},
            "meaning": {u.name: u.meaning for u in UNKNOWNS},
            "values": chosen.values,
            "residuals": chosen.residuals,
            "max_abs_residual": chosen.max_abs_residual,
            "identifiability": ident,
            "fits": [_fit_record(f) for f in fits],
        },
    }
    return doc


#: Where ``jacketctl calibrate`` writes without ``--out``: the working directory.
DEFAULT_PRESET_FILE = "jacketctl-calibrated.toml"


def report_path(preset_file: str | Path) -> Path:
    """The fit report next to a preset file: ``NAME.toml`` -> ``NAME-fit.json``."""
    p = Path(preset_file)
    return p.with_name(f"{p.stem}-fit.json")


def worst_residual(f: CalibrationFit) -> tuple[str, float]:
    """(target name, residual) of the largest |simulated / target - 1|."""
    k = max(f.residuals, key=lambda n: abs(f.residuals[n]))
    return k, f.residuals[k]


def fit_report(chosen: CalibrationFit, fits: list[CalibrationFit]) -> dict[str, Any]:
    """The fit report (JSON layout, docs/presets.md): chosen fit, every fit tried, targets,
    bounds, identifiability; ``within_2_percent`` says whether a preset may be written."""
    name, r = worst_residual(chosen)
    return {
        "schema": 1,
        "version": __version__,
        "kind": "jacketctl.calibration-fit",
        "kinematics": chosen.kinematics,
        "values": chosen.values,
        "residuals": chosen.residuals,
        "simulated": chosen.simulated,
        "max_abs_residual": chosen.max_abs_residual,
        "worst_target": name,
        "within_2_percent": chosen.within_tolerance,
        "tolerance": TOLERANCE,
        "flagged": not chosen.within_tolerance,
        "floors": [list(row) for row in chosen.floors],
        "identifiability": chosen.identifiability,
        "fits": [_fit_record(f) for f in fits],
        "measuring": {"duration_s": MEASURING["duration_s"],
                      "window_s": list(MEASURING["window_s"]), "x0": MEASURING["x0"]},
        "targets": TARGETS,
        "bounds": {u.name: [u.lo, u.hi] for u in UNKNOWNS},
        "meaning": {u.name: u.meaning for u in UNKNOWNS},
    }


def write_report(chosen: CalibrationFit, fits: list[CalibrationFit],
                 path: str | Path, physical: CalibrationFit | None = None) -> Path:
    """Write :func:`fit_report` as strict JSON (non-finite numbers become null); with
    ``physical`` (:func:`physical_refit`) the new key ``physical_bounds``."""
    p = Path(path)
    doc = fit_report(chosen, fits)
    if physical is not None:
        doc["physical_bounds"] = physical_record(physical)
    p.write_text(json.dumps(jsonable(doc), allow_nan=False, indent=2)
                 + "\n", encoding="utf-8")
    return p


def write_preset(chosen: CalibrationFit, fits: list[CalibrationFit],
                 path: str | Path | None = None) -> Path:
    """Write the preset TOML (default: :data:`DEFAULT_PRESET_FILE` in the working directory;
    never the installed package). Refuses a fit that missed the 2 % target: such a file
    would claim a calibration that did not happen."""
    if not chosen.within_tolerance:
        name, r = worst_residual(chosen)
        raise ValueError(f"the fit missed the {100 * TOLERANCE:g} % target (worst residual "
                         f"{100 * r:+.3g} % on {name}): no preset written")
    p = Path(DEFAULT_PRESET_FILE if path is None else path)
    header = (
        "# GENERATED by `jacketctl calibrate` (jacketctl.studies.calibrate): do not edit by hand.\n"
        "# Every value under [wave] and the mode-1 column of [platform].floors is CALIBRATED\n"
        "# (fit and residuals under [calibration]); the rest comes from the 'paper' preset\n"
        "# and data/jacket_paper.toml. Layout: docs/presets.md.\n"
    )
    p.write_text(header + tomli_w.dumps(_finite(preset_document(chosen, fits))), encoding="utf-8")
    return p


def _finite(obj: Any) -> Any:
    """TOML has no null: drop None; keep inf/nan out of stored files."""
    if isinstance(obj, dict):
        return {k: _finite(v) for k, v in obj.items() if v is not None}
    if isinstance(obj, (list, tuple)):
        return [_finite(v) for v in obj]
    if isinstance(obj, float) and not math.isfinite(obj):
        return str(obj)
    return obj
