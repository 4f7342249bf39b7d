"""``jacketctl reproduce``: the source's Section 5 end to end, side by side with its numbers.

On the ``paper-calibrated`` preset (calibrated wave force and floors, its measuring
choices: x0 = 0, 300 s runs measured over [200, 300] s) with **our own** designs (SFC of
LMI (8), DDSFC of Propositions 2-3 at tau = 0.08 s) and with the published SFC gain:

* Table 1: no control, SFC (ours and published) at tau = 0, DDSFC (ours) at 0.08 s; the
  comparison controllers' rows (NLC, DOFC, ISMC) are computed with representative designs
  of those families (:mod:`jacketctl.controllers`), the source's numbers beside them.
* Table 2: SFC (published and ours) over the source's delays; Table 3: DDSFC over its delays.
* Delay bounds per controller: the exact delay margin (:mod:`jacketctl.analysis.margin`), the bound
  found by simulation (:func:`jacketctl.studies.simbound.scan_simulated_bound`: largest delay on a
  1 ms grid up to which the floor amplitudes stay within 10 % of the tau = 0 level, scanned
  upward until they leave the band, capped at 2 x the exact margin, "beyond the scan" if
  nothing failed; with the run length), and the source's claim (for its published SFC gain
  only: it published no other gain).
* Per case also the TMD stroke range and the peak actuator power |u (zT' - xd')|.
* Figures like the source's Figs. 2-15.

Rows the calibration fitted (no control, published SFC at tau = 0) are marked *fitted*, all
others *predictions*.

The DDSFC design is the first certifiable iterate of a nonconvex (CCL) path, so it moves with
the SCS patch version. To make the figures the same under every supported solver version,
reproduce uses the design file shipped in the package (:mod:`jacketctl.studies.shipped`, shared
with ``delays``: :data:`SHIPPED_DDSFC`, made by
``scripts/make_shipped_design.py``, with its provenance: versions, date, CCL settings); its
certificate of (22) is re-checked in numpy on load and the file refused if it fails.
``redesign=True`` (``--redesign``) designs anew. results.json and the report say which.

Outputs in DIR: report.md, report.html, tables/*.csv, figures/*.png, results.json (with the
library versions and the design code's hash, ``environment``, and the DDSFC design used,
``ddsfc_design``). Designs and analyses are cached on disk (:mod:`jacketctl.studies.designcache`),
keyed by their inputs, the design code's hash and the solver versions, and re-verified when
loaded.
"""

from __future__ import annotations

import inspect
import json
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .. import __version__
from ..analysis.margin import delay_margin
from ..controllers import measure_controller, simulate_controller
from ..io.designfile import DesignFileError, load_design, save_design
from ..io.gains import NAMED_GAINS
from ..io.jsonsafe import jsonable
from ..io.provenance import environment
from ..io.report import Figure, Report, Table, fmt
from ..io.tables import flat_rows, frame
from ..model.presets import get_preset
from ..model.waves import self_excitation
from ..synthesis.certificates import check_ddsfc, check_sfc
from ..synthesis.conditions import check_condition
from ..synthesis.ddsfc import design_ddsfc
from ..synthesis.errors import DesignError
from ..synthesis.lkf import max_certified_delay_fixed_gain
from .compare import accel_keys, design_controllers
from .designcache import cache_key, cache_root, cached
from .reference import (
    PAPER_CLAIMS,
    PAPER_DELAY_BOUND_NOTE,
    PAPER_DELAY_BOUNDS_S,
    PAPER_TABLE,
    PAPER_TABLE2_TAUS_S,
    PAPER_TABLE3_TAUS_S,
)
from .shipped import (  # public home of the shipped design (shared with delays)
    DDSFC_DESIGN_TAU,
    SHIPPED_DDSFC,
    ccl_settings,
    ddsfc_design_record,
    describe_ddsfc,
    load_shipped_ddsfc,
    make_ddsfc_design,
    shipped_ddsfc_path,
)
from .simbound import (
    SCAN_CAP_FACTOR,
    SIM_BOUND_RTOL,
    SimulatedBound,
    scan_cap,
    scan_simulated_bound,
)

__all__ = ["ReproduceSettings", "run_reproduce", "FLAG_RTOL", "SIM_BOUND_RTOL",
           "cached_design", "SHIPPED_DDSFC", "shipped_ddsfc_path", "load_shipped_ddsfc",
           "make_ddsfc_design", "ccl_settings", "row_role", "to_dataframe"]

FLAG_RTOL = 0.05  # deviations from the source beyond 5 % are flagged


@dataclass(frozen=True)
class ReproduceSettings:
    """What to run. ``grid_step_s``: delay grid of the simulated bounds (s)."""

    preset: str = "paper-calibrated"
    grid_step_s: float = 0.001
    solver: str = "CLARABEL"
    figures: bool = True
    cache_dir: str | None = None
    redesign: bool = False  # design DDSFC anew instead of using the shipped design file


# ------------------------------------------------------------------ design cache
def _cache_dir(settings: ReproduceSettings) -> Path:
    return cache_root("designs", settings.cache_dir)


def cached_design(kind: str, settings: ReproduceSettings, A, B, D, make: Callable[[], dict],
                  verify: Callable[[dict], bool], **inputs) -> tuple[dict, bool]:
    """A design dict (gain, certificate, ...) from the design cache if it re-verifies, else
    ``make()`` (stored). Keyed by ``kind``, the plant, ``inputs``, the design code and the
    solver versions (:func:`jacketctl.studies.designcache.cache_key`)."""
    return cached(kind, _cache_dir(settings), (A, B, D), make, verify, **inputs)


def _defaults(fn) -> str:
    """The keyword defaults of a design routine: part of the cache key, so that a change
    of method (not only of inputs) invalidates cached designs."""
    return repr(sorted((k, p.default) for k, p in inspect.signature(fn).parameters.items()
                       if p.default is not inspect.Parameter.empty))


def _designs(P, mu: float, settings: ReproduceSettings, log) -> dict[str, dict]:
    from ..synthesis.sfc import design_sfc

    A, B, D = P.matrices()

    def make_sfc():
        d = design_sfc(A, B, D, mu, solver=settings.solver)
        if not d.certified:
            raise DesignError("SFC design not certified: " + "; ".join(d.check.reasons))
        return {"gain": d.gain, "certificate": {"P": d.Pb, "Kb": d.Kb}, "solver": d.solver,
                "solve_s": d.solve_s, "condition": "(8)"}

    def verify_sfc(d):
        c = d["certificate"]
        return check_sfc(A, B, D, c["P"], np.asarray(d["gain"]) @ np.asarray(c["P"]),
                         mu).certified

    def verify_ddsfc(d):
        c = d["certificate"]
        return check_ddsfc(A, B, D, d["gain"], c["P"], c["Q"], c["R"], DDSFC_DESIGN_TAU,
                           mu).certified

    out: dict[str, dict] = {}
    t = time.perf_counter()
    sfc, hit = cached_design("sfc", settings, A, B, D, make_sfc, verify_sfc, mu=mu,
                             solver=settings.solver, method=_defaults(design_sfc))
    log(f"SFC design (LMI (8)): {'cache' if hit else 'solved'} in {time.perf_counter() - t:.1f} s")
    t = time.perf_counter()
    if settings.redesign:
        dd, hit = cached_design(
            "ddsfc", settings, A, B, D,
            lambda: make_ddsfc_design(A, B, D, mu, solver=settings.solver), verify_ddsfc,
            mu=mu, tau=DDSFC_DESIGN_TAU, solver=settings.solver,
            method=_defaults(design_ddsfc))
        dd = {**dd, "origin": "redesigned", "file": None}
        log(f"DDSFC design at tau = {DDSFC_DESIGN_TAU} s (--redesign): "
            f"{'cache' if hit else 'solved'} in {time.perf_counter() - t:.1f} s")
    else:
        # this module's shipped_ddsfc_path (tests point it at a tampered file)
        dd = {**load_shipped_ddsfc(A, B, D, mu, shipped_ddsfc_path()), "origin": "shipped",
              "condition": "(22)"}
        log(f"DDSFC design at tau = {DDSFC_DESIGN_TAU} s: shipped {dd['file']}, certificate "
            f"re-checked ({time.perf_counter() - t:.1f} s)")
    if "lmi_max_eig" not in dd or dd["lmi_max_eig"] is None:
        c = dd["certificate"]
        dd["lmi_max_eig"] = check_ddsfc(A, B, D, dd["gain"], c["P"], c["Q"], c["R"],
                                        DDSFC_DESIGN_TAU, mu).lmi_max_eig
    dd["made"] = describe_ddsfc(dd)
    out["SFC (ours)"] = {**sfc, "certified": True, "source": "ours"}
    out["DDSFC (ours)"] = {**dd, "certified": True, "source": "ours"}
    out["SFC (published)"] = {"gain": np.asarray(NAMED_GAINS["paper-sfc"], dtype=float),
                              "source": "published", "certified": None}
    for d in out.values():
        d["gain"] = np.asarray(d["gain"], dtype=float)
        d["delay_margin_s"] = delay_margin(A, B, d["gain"])
    return out


CONDITIONS = ("jensen", "wirtinger", "bessel-legendre")


def _certified_delays(designs: dict, P, mu: float, settings: ReproduceSettings,
                      log) -> list[dict]:
    """Largest delay each condition certifies for each gain (fixed-K analysis LMI,
    bisection to 0.1 ms); cached by inputs, the stored certificate re-checked on load."""
    A, B, D = P.matrices()
    rows = []
    t0 = time.perf_counter()
    for name, d in designs.items():
        row: dict[str, Any] = {"controller": name, "delay_margin_s": d["delay_margin_s"]}
        for cond in CONDITIONS:
            key = cache_key("analysis", (A, B, D), cond=cond, mu=mu, gain=tuple(d["gain"]),
                            tol=1e-4)
            path = _cache_dir(settings) / f"analysis-{key}.json"
            tau = None
            if path.exists():
                try:
                    doc = load_design(path)
                    c = doc["certificate"]
                    t = doc["tau_s"]
                    if t == 0.0 or check_condition(cond, A, B, D, d["gain"], c["P"], c["Q"],
                                                   c["R"], t, mu).certified:
                        tau = t
                except (DesignFileError, KeyError, ValueError):
                    tau = None
            if tau is None:
                r = max_certified_delay_fixed_gain(cond, A, B, D, d["gain"], mu, tol=1e-4)
                tau = r.max_certified_tau
                cert = ({} if r.certificate is None else
                        {"P": r.certificate.P, "Q": r.certificate.Q, "R": r.certificate.R})
                try:
                    path.parent.mkdir(parents=True, exist_ok=True)
                    save_design(path, gain=d["gain"], kind="analysis", tau_s=tau, mu=mu,
                                certificate=cert, provenance={"condition": cond})
                except OSError:
                    pass
            row[cond] = tau
        rows.append(row)
    log(f"certified delays by condition: {time.perf_counter() - t0:.1f} s")
    return rows


# ------------------------------------------------------------------ simulations
@dataclass
class _Case:
    controller: str
    tau: float
    K: np.ndarray
    keep: bool = False  # keep the trajectory (for a figure)


def _simulate(cases: list[_Case], P, preset, force, log, chunk: int = 16) -> list[dict]:
    """Run all cases in chunks (memory), returning one metrics row per case."""
    from ..simulation.kernel import simulate_batch
    from ..simulation.metrics import measure

    A, B, D = P.matrices()
    C, s, sv = P.output_matrix(), P.stroke_vector(), P.stroke_velocity_vector()
    rows: list[dict] = []
    t0 = time.perf_counter()
    for i in range(0, len(cases), chunk):
        part = cases[i : i + chunk]
        runs = simulate_batch(A, B, D, [(c.K, c.tau) for c in part],
                              duration=preset.duration_s, force=force)
        for c, r in zip(part, runs, strict=True):
            a, b = preset.window_s
            end = float(r.t[-1])
            if end < b:  # diverged: the same window length, ending where the run stopped
                a, b = max(0.0, end - (b - a)), end
            m = measure(r, C, s, (a, b), sv=sv)
            rows.append({
                "controller": c.controller,
                "tau_s": c.tau,
                "floors_pp_m": [float(v) for v in m.floors_pp],
                "control_range_n": float(m.control_range),
                "stroke_range_m": float(m.stroke_range),
                "power_peak_w": m.power_peak,
                "diverged": bool(r.diverged),
                "diverged_at_s": r.diverged_at,
                **accel_keys(m),
                "_run": r if c.keep else None,
            })
        log(f"simulations: {min(i + chunk, len(cases))}/{len(cases)} "
            f"({time.perf_counter() - t0:.1f} s)")
    return rows


#: Rows the calibration fitted (``jacketctl calibrate``: wave-force scale and floor mode
#: shapes chosen so that these reproduce the source's Table 1): (controller, tau_s).
FITTED_ROWS = (("no control", 0.0), ("SFC (published)", 0.0))


def row_role(controller: str, tau_s: float) -> str:
    """``"fitted"`` for a calibration target (:data:`FITTED_ROWS`: agreement with the
    source by construction), ``"prediction"`` for every other row."""
    fitted = any(controller == c and abs(tau_s - t) < 1e-12 for c, t in FITTED_ROWS)
    return "fitted" if fitted else "prediction"


def _with_paper(row: dict, paper_floors, paper_u) -> dict:
    """Add the source's values, relative deviations, the >5 % flag and the row's role."""
    row = dict(row)
    row["role"] = row_role(row["controller"], row["tau_s"])
    row["paper_floors_pp_m"] = None if paper_floors is None else list(paper_floors)
    row["paper_control_range_n"] = paper_u
    devs = []
    if paper_floors is not None:
        for ours, ref in zip(row["floors_pp_m"], paper_floors, strict=False):
            if ours is not None and ref is not None:
                devs.append(ours / ref - 1.0)
    if paper_u is not None and row.get("control_range_n") is not None:
        row["control_range_deviation"] = row["control_range_n"] / paper_u - 1.0
        devs.append(row["control_range_deviation"])
    row["floors_pp_deviation"] = (
        None if paper_floors is None or row["floors_pp_m"] is None
        else [None if r is None else o / r - 1.0
              for o, r in zip(row["floors_pp_m"], paper_floors, strict=False)]
    )
    row["max_abs_deviation"] = max((abs(d) for d in devs), default=None)
    row["flagged"] = row["max_abs_deviation"] is not None and row["max_abs_deviation"] > FLAG_RTOL
    return row


def _claim(controller: str, tau: float) -> tuple[list | None, float | None]:
    """The source's stated numbers for its own SFC gain (published) and its DDSFC (which
    ours reproduces); none for our SFC, a different gain."""
    key = {"SFC (published)": "SFC", "DDSFC (ours)": "DDSFC"}.get(controller)
    c = PAPER_CLAIMS.get(key, {}).get(round(tau, 6)) if key else None
    if not c:
        return None, None
    floors = [c["floor1_pp_m"], None, None] if "floor1_pp_m" in c else None
    return floors, c.get("control_range_n")


# ------------------------------------------------------------------ delay bounds
def _explain(margin: float | None, sb: SimulatedBound, claim: float | None,
             step: float, name: str) -> str:
    parts = []
    sim = sb.bound_s
    if sb.beyond_scan:
        parts.append(f"no run of the scan left the 10 % band up to its cap {sb.cap_s:.3g} s: "
                     "the bound lies beyond the scan")
    if margin is None:
        parts.append("delay-independent stable: no finite margin")
        return "; ".join(parts)
    if sim is not None and not sb.beyond_scan:
        if sim + step < margin - 1e-12:
            parts.append("the simulated bound is below the exact margin: near the margin the "
                         "loop is lightly damped and amplifies the wave response past 10 %")
        elif sim > margin + 1e-12:
            parts.append("the simulated bound exceeds the exact margin: just past it the loop "
                         "grows slowly and a finite run still looks stable")
        else:
            parts.append("the simulated bound matches the exact margin to the grid step")
    if claim is not None and abs(claim - margin) > step:
        parts.append(f"the source's {claim:g} s comes from simulations of unstated length "
                     "with its own wave force; " + PAPER_DELAY_BOUND_NOTE)
    if claim is None:
        parts.append("no source bound: the source did not publish this gain"
                     + (f" (its {PAPER_DELAY_BOUNDS_S['DDSFC']:g} s is for its own DDSFC "
                        "gain, designed by the same method)" if name.startswith("DDSFC")
                        else ""))
    return "; ".join(parts)


# ------------------------------------------------------------------ figures
def _figure(name: str, caption: str, row: dict, P, window):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    r = row["_run"]
    fig, axes = plt.subplots(4, 1, figsize=(8, 9), sharex=True)
    y = r.x @ P.output_matrix().T
    for j in range(3):
        axes[j].plot(r.t, y[:, j], lw=0.6)
        axes[j].set_ylabel(f"{P.floor_names[j]} (m)")
    axes[3].plot(r.t, r.u, lw=0.6, color="C3")
    axes[3].set_ylabel("u(t - tau) (N)")
    axes[3].set_xlabel("time (s)")
    for ax in axes:
        ax.axvspan(*window, color="0.9", zorder=0)
        ax.grid(True, lw=0.3)
    status = f", diverged at {r.diverged_at:.1f} s" if r.diverged else ""
    axes[0].set_title(f"{row['controller']}, tau = {row['tau_s']:g} s{status} "
                      "(shaded: measuring window)")
    return Figure(name, caption, fig)


# ------------------------------------------------------------------ main
def run_reproduce(out: str | Path, settings: ReproduceSettings = ReproduceSettings(),
                  log: Callable[[str], None] | None = None) -> dict[str, Any]:
    """Run everything and write the report to ``out``; returns the results.json payload."""
    log = log or (lambda msg: print(msg, file=sys.stderr))
    t_start = time.perf_counter()
    out = Path(out)
    preset = get_preset(settings.preset)
    P = preset.platform
    if preset.window_s is None or P.floors == (P.phi,):
        raise ValueError(f"preset {settings.preset!r} has no floors/measuring window: "
                         "reproduce needs the calibrated preset (run `jacketctl calibrate`)")
    force = preset.wave_force()
    log(f"preset {preset.name}: {preset.duration_s:g} s runs, window {preset.window_s} s, "
        f"force {force.spec}")
    designs = _designs(P, preset.mu, settings, log)
    n = P.n_states
    zero = np.zeros(n)

    cases: list[_Case] = [_Case("no control", 0.0, zero, keep=True)]
    sfc_taus = sorted({0.0, *PAPER_TABLE2_TAUS_S})
    dd_taus = sorted({0.0, *PAPER_TABLE3_TAUS_S})
    fig_cases = {("SFC (published)", 0.0), ("SFC (published)", 0.045),
                 ("SFC (published)", 0.046), ("DDSFC (ours)", 0.08), ("DDSFC (ours)", 0.107)}
    for name in ("SFC (published)", "SFC (ours)"):
        for tau in sfc_taus:
            cases.append(_Case(name, tau, designs[name]["gain"], (name, tau) in fig_cases))
    for tau in dd_taus:
        cases.append(_Case("DDSFC (ours)", tau, designs["DDSFC (ours)"]["gain"],
                           ("DDSFC (ours)", tau) in fig_cases))
    main_rows = _simulate(cases, P, preset, force, log)

    def find(name, tau):
        return next(r for r in main_rows if r["controller"] == name and abs(r["tau_s"] - tau)
                    < 1e-12)

    # Simulated bounds (jacketctl.studies.simbound): scan up until the floors leave the 10 % band,
    # capped at 2 x the exact margin.
    step = settings.grid_step_s
    sims: dict[str, SimulatedBound] = {}
    t0 = time.perf_counter()
    for name, d in designs.items():
        def run(taus, name=name, K=d["gain"]):
            return _simulate([_Case(name, t, K) for t in taus], P, preset, force,
                             lambda m: None)

        sims[name] = scan_simulated_bound(run, find(name, 0.0)["floors_pp_m"],
                                          grid_step_s=step,
                                          cap_s=scan_cap(d["delay_margin_s"]))
    log(f"simulated bounds: {sum(len(v.rows) for v in sims.values())} runs "
        f"({time.perf_counter() - t0:.1f} s)")

    # Table 1
    t1 = [_with_paper(main_rows[0], PAPER_TABLE["no control"]["floors_pp_m"], None)]
    t1.append(_with_paper(find("SFC (ours)", 0.0), PAPER_TABLE["SFC tau=0"]["floors_pp_m"],
                          PAPER_TABLE["SFC tau=0"]["control_range_n"]))
    t1.append(_with_paper(find("SFC (published)", 0.0), PAPER_TABLE["SFC tau=0"]["floors_pp_m"],
                          PAPER_TABLE["SFC tau=0"]["control_range_n"]))
    t1.append(_with_paper(find("DDSFC (ours)", DDSFC_DESIGN_TAU),
                          PAPER_TABLE["DDSFC tau=0.08"]["floors_pp_m"],
                          PAPER_TABLE["DDSFC tau=0.08"]["control_range_n"]))
    t1 += _comparison_rows(preset, log)
    # Tables 2, 3 (with the source's numbers where it states one)
    t2 = [_with_paper(find(name, tau), *_claim(name, tau))
          for name in ("SFC (published)", "SFC (ours)") for tau in sfc_taus]
    t3 = [_with_paper(find("DDSFC (ours)", tau),
                      *((PAPER_TABLE["DDSFC tau=0.08"]["floors_pp_m"],
                         PAPER_TABLE["DDSFC tau=0.08"]["control_range_n"])
                        if abs(tau - DDSFC_DESIGN_TAU) < 1e-12 else _claim("DDSFC", tau)))
          for tau in dd_taus]

    # Delay bounds
    bounds = []
    for name, d in designs.items():
        sb = sims[name]
        # The source published one gain (its SFC); for our designs it states no bound.
        claim = PAPER_DELAY_BOUNDS_S["SFC"] if name == "SFC (published)" else None
        bounds.append({
            "controller": name,
            "delay_margin_s": d["delay_margin_s"],
            "simulated_bound_s": sb.bound_s,
            "simulated_bound_beyond_scan": sb.beyond_scan,
            "simulated_first_failure_s": sb.first_failure_s,
            "simulation": {"duration_s": preset.duration_s, "window_s": list(preset.window_s),
                           "grid_step_s": step, "coarse_step_s": sb.coarse_step_s,
                           "cap_s": sb.cap_s, "runs": len(sb.rows),
                           "criterion": "floor amplitudes within 10 % of tau = 0, no "
                           "divergence, at every grid delay up to the bound (coarse scan "
                           "upward until the first failure, refined to the grid step in the "
                           f"last interval; cap {SCAN_CAP_FACTOR:g} x the exact margin)"},
            "paper_claim_s": claim,
            "paper_claim_is_for": "the source's SFC gain" if claim is not None else None,
            "explanation": _explain(d["delay_margin_s"], sb, claim, step, name),
        })

    certified = _certified_delays(designs, P, preset.mu, settings, log)

    # What the wave force satisfies along the runs (bound (5) vs the model)
    model_bound = []
    for name, tau in (("no control", 0.0), ("SFC (published)", 0.0),
                      ("DDSFC (ours)", DDSFC_DESIGN_TAU)):
        r = find(name, tau)["_run"]
        sel = r.t >= preset.window_s[0]
        se = self_excitation(force, r.t[sel], r.x[sel], mu=preset.mu, stride=10)
        model_bound.append({"controller": name, "tau_s": tau, "max_ratio": se.max_ratio,
                            "mu": se.mu, "within_mu": se.within_mu,
                            "external_max": se.external_max, "motion_max": se.motion_max,
                            "summary": se.summary()})

    dd = designs["DDSFC (ours)"]
    results = {
        "schema": 1,
        "version": __version__,
        "preset": preset.name,
        "measuring": {"duration_s": preset.duration_s, "window_s": list(preset.window_s),
                      "x0": "zero", "force": force.spec},
        "designs": {k: {"gain": v["gain"], "delay_margin_s": v["delay_margin_s"],
                        "certified": v["certified"], "source": v["source"],
                        **({"origin": v["origin"], "made": v["made"]} if "origin" in v
                           else {})}
                    for k, v in designs.items()},
        "ddsfc_design": ddsfc_design_record(dd),
        "environment": environment(),
        "roles": {"fitted": [list(r) for r in FITTED_ROWS],
                  "note": "fitted rows are calibration targets (agreement with the source by "
                          "construction); every other row is a prediction"},
        "table1": _public(t1),
        "table2": _public(t2),
        "table3": _public(t3),
        "delay_bounds": bounds,
        "calibration": preset.calibration,
        "model_bound": model_bound,
        "certified_delays": certified,
        "wall_s": None,
    }

    # Report
    rep = Report("jacketctl reproduction of Zhang, Hu & Tang (2012), Section 5")
    rep.text(
        f"jacketctl {__version__}, preset `{preset.name}` (calibrated wave force and floor "
        f"mode shapes; see the calibration section). Every run: x0 = 0, "
        f"{preset.duration_s:g} s, measured over [{preset.window_s[0]:g}, "
        f"{preset.window_s[1]:g}] s. Force: `{force.spec}`. Rows marked ! deviate from the "
        f"source by more than {100 * FLAG_RTOL:g} %. Column *role*: **fitted** rows (no "
        "control and SFC with the published gain, at tau = 0) are the calibration's targets, "
        "so their agreement with the source is by construction; every other row is a "
        "**prediction**. DDSFC design used: " + dd["made"] + "."
    )
    cols = [("controller", "Controller"), ("tau_s", "tau (s)"), ("role", "role"),
            ("f1", "floor 1 (m)"),
            ("f2", "floor 2 (m)"), ("f3", "floor 3 (m)"), ("control_range_n", "u_r (N)"),
            ("p1", "paper floor 1"), ("p2", "paper floor 2"), ("p3", "paper floor 3"),
            ("paper_control_range_n", "paper u_r"), ("dev", "max dev."),
            ("stroke_range_m", "stroke (m)"), ("power_peak_w", "peak power (W)"),
            ("diverged", "diverged")]

    def table(name, title, rows_, note=""):
        shown = []
        for r in rows_:
            s = dict(r)
            for j in range(3):
                s[f"f{j + 1}"] = None if r["floors_pp_m"] is None else r["floors_pp_m"][j]
                pf = r.get("paper_floors_pp_m")
                s[f"p{j + 1}"] = None if pf is None else pf[j]
            md = r.get("max_abs_deviation")
            s["dev"] = None if md is None else f"{100 * md:.1f} %"
            shown.append(s)
        return Table(name, title, cols, shown, note=note, flag="flagged")

    rep.heading("Table 1: peak-to-peak floor displacements and control-force range")
    rep.table(table("table1", "Table 1", t1,
                    "NLC, DOFC, ISMC: computed with jacketctl.controllers (tau = 0), the "
                    "source's numbers beside them. These designs are representative of the "
                    "families of those papers (Zribi et al. 2004; Zhang, Han & Han 2011; "
                    "Zhang, Han, Zhang & Yu 2012), not copies: the source does not restate "
                    "them, and ours are tuned to a force range like SFC's, not to theirs."))
    rep.heading("Table 2: SFC under delay")
    rep.table(table("table2", "Table 2 (SFC)", t2,
                    "Source: amplitudes stay at the tau = 0 level up to 0.045 s while the "
                    "force grows; at 0.046 s floor 1 reaches about 3.7 m."))
    rep.heading("Table 3: DDSFC (designed at tau = 0.08 s) under delay")
    rep.table(table("table3", "Table 3 (DDSFC)", t3,
                    "Source: amplitudes about constant up to 0.105 s; at 0.106 s the force "
                    "range jumps to about 1.5e6 N; at 0.107 s floor 1 reaches about 0.9 m."))
    rep.heading("Delay bounds")
    rep.table(Table("delay_bounds", "Allowable delay", [
        ("controller", "Controller"), ("delay_margin_s", "exact margin (s)"),
        ("simulated", "simulated bound"), ("run", "run / window"),
        ("paper_claim_s", "source (s)"), ("explanation", "why they differ")],
        [{**b, "simulated": sims[b["controller"]].describe(),
          "run": f"{preset.duration_s:g} s / {preset.window_s[0]:g}-"
          f"{preset.window_s[1]:g} s, grid {step * 1e3:g} ms, scan cap "
          f"{b['simulation']['cap_s']:.3g} s"} for b in bounds],
        note=PAPER_DELAY_BOUND_NOTE))
    rep.heading("Certified delays by condition")
    rep.table(Table("certified_delays", "Largest delay certified for each gain (s), mu = "
                    f"{preset.mu:g}", [("controller", "Controller"), ("jensen", "Jensen (22)"),
                                       ("wirtinger", "Wirtinger"),
                                       ("bessel-legendre", "Bessel-Legendre"),
                                       ("delay_margin_s", "exact margin")], certified,
                    note="Fixed-gain analysis LMIs (jacketctl.synthesis.lkf), bisection to "
                    "0.1 ms on [0, 2 x exact margin], each certificate checked in numpy; no "
                    "sufficient condition can reach the exact margin (searched past it, so "
                    "this is measured, not imposed). More designs: `jacketctl delays`."))
    rep.heading("Designs")
    rep.text("\n".join(
        f"- **{k}**: K = [{', '.join(fmt(float(g), 6) for g in v['gain'])}], exact delay "
        f"margin {fmt(v['delay_margin_s'], 6)} s"
        + ("" if v["certified"] is None else
           f", certified ({v.get('condition', '')}, checked in numpy)")
        + (f"; {v['made']}" if v.get("made") else "")
        for k, v in designs.items()))
    rep.heading("What the wave force satisfies")
    rep.text(
        "Bound (5), ||f(x,t)|| <= mu ||x||, cannot hold for this force: its external part "
        "f(0,t) is not zero. The most it can satisfy is a bound on the motion-dependent part, "
        "||f(x,t) - f(0,t)|| <= mu ||x||; drag grows with the square of the relative velocity, "
        "so no mu holds for all states. Along the measured windows:\n\n"
        + "\n".join(f"- {b['controller']}, tau = {b['tau_s']:g} s: {b['summary']}"
                     for b in model_bound)
        + "\n\nSo the designs' certificates (for mu = "
        f"{preset.mu:g}) cover the motion-dependent part only "
        + ("where the ratio is within mu" if all(b["within_mu"] for b in model_bound)
           else "where the ratio is within mu, which it is NOT everywhere here")
        + "; the external wave load is a disturbance they do not address."
    )
    cal = preset.calibration or {}
    rep.heading("Calibration")
    rep.text(
        f"Calibrated by `jacketctl calibrate`: {', '.join(cal.get('calibrated', []))}; "
        f"kinematics `{preset.wave.get('kinematics')}`; max |residual| "
        f"{100 * cal.get('max_abs_residual', float('nan')):.2f} %"
        + (" (FLAGGED: above 2 %)" if cal.get("flagged") else "") + ". Not calibrated: "
        + "; ".join(cal.get("not_calibrated", [])) + "."
    )
    if settings.figures:
        rep.heading("Figures")
        figs = [("fig02_05_sfc_tau0", "SFC (published gain), tau = 0 (cf. Figs. 2-5)",
                 ("SFC (published)", 0.0)),
                ("fig06_09_sfc_tau0045", "SFC (published gain), tau = 0.045 s (cf. Figs. 6-9)",
                 ("SFC (published)", 0.045)),
                ("fig10_sfc_tau0046", "SFC (published gain), tau = 0.046 s (cf. Fig. 10)",
                 ("SFC (published)", 0.046)),
                ("fig11_14_ddsfc_tau008", "DDSFC (ours), tau = 0.08 s (cf. Figs. 11-14)",
                 ("DDSFC (ours)", 0.08)),
                ("fig15_ddsfc_tau0107", "DDSFC (ours), tau = 0.107 s (cf. Fig. 15)",
                 ("DDSFC (ours)", 0.107))]
        for name, caption, (ctrl, tau) in figs:
            rep.figure(_figure(name, caption, find(ctrl, tau), P, preset.window_s))
    rep.write(out)
    results["wall_s"] = time.perf_counter() - t_start
    (out / "results.json").write_text(json.dumps(jsonable(results), indent=2,
                                                 allow_nan=False) + "\n", encoding="utf-8")
    log(f"wrote {out / 'report.md'}, {out / 'report.html'}, {out / 'results.json'} "
        f"({results['wall_s']:.1f} s)")
    return jsonable(results)


def _comparison_rows(preset, log) -> list[dict]:
    """Table 1 rows NLC, DOFC, ISMC computed with :mod:`jacketctl.controllers` at tau = 0."""
    P = preset.platform
    C, s = P.output_matrix(), P.stroke_vector()
    laws = {e["law"].name: e for e in design_controllers(preset)
            if e["law"].name in ("NLC", "DOFC", "ISMC")}
    rows = []
    for name in ("NLC", "DOFC", "ISMC"):
        e = laws[name]
        A, B, D = e["plant"]
        r = simulate_controller(A, B, D, e["law"], 0.0, duration=preset.duration_s,
                                force=preset.wave_force())
        m = measure_controller(r, C, s, preset.window_s)
        ref = PAPER_TABLE[name]
        row = {"controller": f"{name} (ours, representative)", "tau_s": 0.0,
               "floors_pp_m": [float(v) for v in m.floors_pp],
               "control_range_n": float(m.control_range),
               "stroke_range_m": float(m.stroke_range), "power_peak_w": None,
               "diverged": bool(r.diverged), "diverged_at_s": r.result.diverged_at,
               **accel_keys(m)}
        row = _with_paper(row, ref["floors_pp_m"], ref["control_range_n"])
        row["note"] = (f"representative {name}-family design ({e['law'].reference}), not the "
                       "cited paper's controller; source's numbers beside it")
        rows.append(row)
    log("comparison controllers NLC, DOFC, ISMC: designed and simulated")
    return rows


def _public(rows: list[dict]) -> list[dict]:
    return [{k: v for k, v in r.items() if not k.startswith("_")} for r in rows]


_RUN_COLUMNS = (
    ("controller", "controller"), ("tau_s", "tau_s"), ("role", "role"),
    ("floors_pp_m", "floor{i}_pp_m"), ("control_range_n", "control_range_n"),
    ("stroke_range_m", "stroke_range_m"), ("power_peak_w", "power_peak_w"),
    ("diverged", "diverged"), ("diverged_at_s", "diverged_at_s"),
    ("paper_floors_pp_m", "paper_floor{i}_pp_m"),
    ("paper_control_range_n", "paper_control_range_n"),
    ("floors_pp_deviation", "floor{i}_pp_deviation"), ("max_abs_deviation", "max_abs_deviation"),
    ("flagged", "flagged"),
    ("floors_accel_peak_m_s2", "floor{i}_accel_peak_m_s2"),
    ("floors_accel_peak_g", "floor{i}_accel_peak_g"),
    ("floors_accel_rms_m_s2", "floor{i}_accel_rms_m_s2"),
    ("floors_accel_rms_g", "floor{i}_accel_rms_g"),
)
#: table -> (row key, column) of :func:`to_dataframe` (lists and dicts spread over columns,
#: :func:`jacketctl.io.tables.flat_rows`).
TABLE_COLUMNS = {
    "table1": _RUN_COLUMNS, "table2": _RUN_COLUMNS, "table3": _RUN_COLUMNS,
    "delay_bounds": (
        ("controller", "controller"), ("delay_margin_s", "delay_margin_s"),
        ("simulated_bound_s", "simulated_bound_s"),
        ("simulated_bound_beyond_scan", "simulated_bound_beyond_scan"),
        ("simulated_first_failure_s", "simulated_first_failure_s"),
        ("paper_claim_s", "paper_claim_s"), ("paper_claim_is_for", "paper_claim_is_for"),
        ("explanation", "explanation")),
    "certified_delays": (
        ("controller", "controller"), ("delay_margin_s", "delay_margin_s"),
        ("jensen", "certified_jensen_s"), ("wirtinger", "certified_wirtinger_s"),
        ("bessel-legendre", "certified_bessel_legendre_s")),
    "model_bound": (
        ("controller", "controller"), ("tau_s", "tau_s"), ("max_ratio", "max_ratio"),
        ("mu", "mu"), ("within_mu", "within_mu"), ("external_max", "external_max"),
        ("motion_max", "motion_max")),
}


def to_dataframe(result: dict[str, Any], table: str = "table1"):
    """One table of a :func:`run_reproduce` result (``results.json``) as a
    ``pandas.DataFrame``, one row per entry of ``result[table]``, in order.

    ``table``: ``"table1"``, ``"table2"``, ``"table3"`` (columns ``controller``, ``tau_s``,
    ``role``, ``floor<i>_pp_m``, ``control_range_n``, ``stroke_range_m``, ``power_peak_w``,
    ``diverged``, ``diverged_at_s``, ``paper_floor<i>_pp_m``, ``paper_control_range_n``,
    ``floor<i>_pp_deviation`` (relative), ``max_abs_deviation``, ``flagged``, the absolute
    floor accelerations ``floor<i>_accel_peak_m_s2``, ``_accel_peak_g``,
    ``_accel_rms_m_s2``, ``_accel_rms_g``),
    ``"delay_bounds"``, ``"certified_delays"`` (``certified_<condition>_s``) or
    ``"model_bound"`` (:data:`TABLE_COLUMNS`). Raises ``ValueError`` for another name,
    :class:`jacketctl.io.tables.PandasMissingError` (an ``ImportError``) without pandas.
    """
    if table not in TABLE_COLUMNS:
        raise ValueError(f"table: expected one of {', '.join(TABLE_COLUMNS)}, got {table!r}")
    return frame(*flat_rows(result[table], TABLE_COLUMNS[table]))

