"""``jacketctl compare``: every controller of :mod:`jacketctl.controllers` under actuator delay.

Each controller is designed on the preset (default ``paper-calibrated``), then simulated with
the preset's Morison wave force over a delay grid (default 0, 0.01, ..., 0.12 s), x0 = 0,
``preset.duration_s`` runs measured over ``preset.window_s``. Per (controller, tau): floor
peak to peak, force range, stroke range, diverged; per controller the exact delay margin
where the law is linear (:func:`jacketctl.controllers.controller_delay_analysis`; null for
the switching laws ISMC and NLC, whose small-signal margin inside the boundary layer is
given separately where it exists, and null for passive/bare, which apply no force).

Controllers: passive (TMD, u = 0: the source's "no control"), bare (TMD removed), SFC
(the source's published gain), LQR (Bryson weights), Hinf-SF (LMI), DOFC (LMI output
feedback on displacements), ISMC, NLC, and predictor feedback on the SFC gain
(:mod:`jacketctl.controllers.predictor`): "Predictor SFC (h = tau)" with the delay known
in each run, "Predictor SFC (h = 0.1 s)" with a fixed assumed delay (its ``delay_margin_s``
is null when it is not stable on [0, h]; its exact stability intervals are in its notes;
its force range is sampled at the mesh points). The switching gain rho of ISMC and NLC is
1.2 x the peak matched wave force |G D f| along the Hinf-SF run at tau = 0 (the wave
changes little between the well-damped loops; the ISMC run reports its sigma peak, so a
boundary-layer exit is visible).

Several actuators (a preset with m > 1 TMDs): passive, bare (every TMD removed), SFC (LMI
(8) for m inputs), LQR (R = I_m / u_ref^2) and Hinf-SF (m inputs) run, each with one
common delay on every channel; DOFC, ISMC, NLC and the predictors are one-actuator designs
and are skipped (``skipped`` in the result, and a note). Each row keeps the m = 1 keys
(``control_range_n`` and ``stroke_range_m`` the largest over the actuators) and adds
``actuators``: per actuator its force range, stroke range and peak (and saturated share).

Outputs in DIR: compare.json, compare.csv, compare.md, compare.png.
"""

from __future__ import annotations

import csv
import json
import math
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .. import __version__
from ..controllers import (
    controller_delay_analysis,
    measure_controller,
    simulate_controller,
    simulate_controller_batch,
    state_feedback,
)
from ..controllers.dofc import design_dofc
from ..controllers.linear import (
    bare_matrices,
    bryson_weights,
    design_hinf_sf,
    design_lqr,
    passive,
    performance_output,
)
from ..controllers.lyapunov import design_nlc
from ..controllers.predictor import (
    PredictorController,
    measure_predictor,
    mismatch_analysis,
    simulate_predictor_batch,
)
from ..controllers.sliding import design_ismc, matched_force_peak
from ..io.gains import NAMED_GAINS, parse_gain
from ..io.jsonsafe import jsonable
from ..io.tables import flat_rows, frame
from ..model.presets import get_preset

__all__ = ["DEFAULT_TAUS", "RHO_FACTOR", "accel_keys", "design_controllers", "run_compare",
           "ROW_KEYS",
           "compare_figure", "controller_colours", "preset_notes", "to_dataframe"]

DEFAULT_TAUS = tuple(round(0.01 * k, 2) for k in range(13))
RHO_FACTOR = 1.2
#: Assumed delay (s) of the fixed-h predictor row (the other predictor row uses h = tau).
PREDICTOR_H = 0.1
ROW_KEYS = ("controller", "tau_s", "floors_pp_m", "control_range_n", "diverged",
            "delay_margin_s")


#: The one-actuator designs a several-actuator comparison skips.
SKIPPED_MIMO = ("DOFC", "ISMC", "NLC", "Predictor SFC (h = tau)",
                f"Predictor SFC (h = {PREDICTOR_H:g} s)")


def design_controllers(preset, log: Callable[[str], None] = lambda m: None) -> list[dict]:
    """Design every controller on ``preset``; a list of dicts with ``law``, ``plant``
    (A, B, D), ``delay_margin_s``, ``linearised_margin_s``, ``certified``, ``notes``.
    For m > 1 TMDs the several-actuator designs only (module docstring)."""
    P = preset.platform
    A, B, D = P.matrices()
    plant = (A, B, D)
    out: list[dict] = []
    m_act = P.n_tmds

    def add(law, plant_=plant, certified=None, notes=""):
        dm = lin = None
        if law.is_linear and (np.any(law.Dc) or np.any(law.Cc)):
            try:
                dm = controller_delay_analysis(plant_[0], plant_[1], law).delay_margin
            except ValueError:
                dm = None
        if not law.is_linear:
            try:
                lin = controller_delay_analysis(plant_[0], plant_[1], law.linearised()
                                                ).delay_margin
            except ValueError:  # e.g. the ISMC integrator: a pole at s = 0
                lin = None
        out.append({"law": law, "plant": plant_, "delay_margin_s": dm,
                    "linearised_margin_s": lin, "certified": certified, "notes": notes})
        log(f"designed {law.name}")

    if m_act > 1:
        add(passive(P.n_states, m=m_act), notes=f"{m_act} TMDs attached, u = 0")
        add(passive(P.n_states, name="bare", m=m_act), plant_=bare_matrices(P),
            notes="every TMD removed")
    else:
        add(passive(P.n_states), notes="TMD attached, u = 0 (the source's 'no control')")
        add(passive(P.n_states, name="bare"), plant_=bare_matrices(P), notes="TMD removed")
    if m_act == 1 and P.n_states == len(NAMED_GAINS["paper-sfc"]):
        Ks = parse_gain("paper-sfc")
        add(state_feedback(Ks, name="SFC (published)",
                           reference="Zhang, Hu & Tang (2012), LMI (8)"),
            notes="the source's printed gain")
    else:
        # the printed gain is for the 2-mode paper model: design LMI (8) for these N modes
        from ..synthesis.sfc import design_sfc

        Ks = np.asarray(design_sfc(A, B, D, preset.mu).gain, dtype=float)
        add(state_feedback(Ks, name="SFC (LMI (8))",
                           reference="LMI (8), Proposition 1, designed for this platform"),
            notes=f"designed for the preset's {P.n_modes} modes (the published gain is for "
            "the 2-mode paper model)" if m_act == 1 else
            f"designed for the preset's {P.n_modes} modes and {m_act} actuators (the "
            "published gain is for the 2-mode, one-TMD paper model)")
    Q, R = bryson_weights(P)
    add(design_lqr(A, B, Q, R), notes="Bryson: floors 0.1 m, velocities w1 x 0.1 m/s, 5e4 N"
        + (" per actuator" if m_act > 1 else ""))
    hin = design_hinf_sf(A, B, D, performance_output(P))
    add(hin.controller, certified=hin.certified,
        notes=f"gamma {hin.gamma:.4g}, closed-loop Hinf norm {hin.hinf:.4g} (bisection)")
    if m_act > 1:
        log(f"skipped {', '.join(SKIPPED_MIMO)} (one-actuator designs; {m_act} TMDs)")
        return out
    dof = design_dofc(P)
    add(dof.controller, certified=dof.certified,
        notes=f"gamma {dof.gamma:.4g}, closed-loop Hinf norm {dof.hinf:.4g}; measures "
        + ", ".join(dof.controller.measures))
    run = simulate_controller(A, B, D, hin.controller, 0.0, duration=preset.duration_s,
                              force=preset.wave_force())
    a = preset.window_s[0] if preset.window_s else 0.0
    peak = matched_force_peak(B, D, run.result.f[run.t >= a])
    rho = RHO_FACTOR * peak
    ism = design_ismc(P, rho=rho)
    add(ism.controller, certified=ism.nominal.certified,
        notes=f"rho {rho:.4g} N = {RHO_FACTOR} x peak |G D f| {peak:.4g} N; boundary layer "
        f"phi {ism.phi:.4g}, bandwidth {ism.bandwidth:g} rad/s; nominal Hinf (LMI) for the "
        "unmatched part")
    nlc = design_nlc(P, rho=rho)
    add(nlc, notes=f"rho {rho:.4g} N, k {nlc.info['k']:.4g}, phi {nlc.boundary:.4g}")
    # Predictor feedback (controllers.predictor) on the published SFC gain: with the delay
    # known (h = tau in each run) and with a fixed assumed delay (mismatch elsewhere).
    out.append({"law": PredictorController(Ks, 0.0, A, B, name="Predictor SFC (h = tau)"),
                "plant": plant, "delay_margin_s": None, "linearised_margin_s": None,
                "certified": None, "matched": True,
                "notes": "assumed delay h = the run's tau: finite spectrum eig(A + B K) for "
                "every known delay (no delay margin)"})
    ma = mismatch_analysis(A, B, Ks, PREDICTOR_H)
    ivs = ", ".join(f"({a:.4f}, {b:.4f})" for a, b in ma.stable_intervals)
    out.append({"law": PredictorController(Ks, PREDICTOR_H, A, B,
                                           name=f"Predictor SFC (h = {PREDICTOR_H:g} s)"),
                "plant": plant, "delay_margin_s": ma.stable_range[1] if ma.stable_range[0] == 0
                else None, "linearised_margin_s": None, "certified": None,
                "notes": f"fixed assumed delay h = {PREDICTOR_H:g} s; exact stability intervals "
                f"of the true delay: {ivs} s (delay_margin_s: null, not stable on [0, h])"})
    log("designed predictors")
    return out


def preset_notes(preset, force) -> list[str]:
    """What a reader must know about the preset's force: a preset without calibration
    (e.g. ``paper``, honoured when asked for) runs the jacket file's placeholder Morison
    constants."""
    if preset.calibration is not None:
        return []
    cd, cm = force.jacket.common("cd"), force.jacket.common("cm")  # None: differ by member
    consts = ("per member" if cd is None or cm is None else f"cd = {cd:g}, cm = {cm:g}")
    return [f"preset {preset.name!r} has no calibrated wave force: its Morison constants "
            f"({consts}) are the jacket file's "
            "placeholders, so amplitudes are not comparable with the source's"]


#: (row key, column) of :func:`to_dataframe` (the floors spread over ``floor<i>_pp_m``, the
#: columns of ``compare.csv`` first).
ROW_COLUMNS = (
    ("controller", "controller"), ("tau_s", "tau_s"), ("floors_pp_m", "floor{i}_pp_m"),
    ("control_range_n", "control_range_n"), ("stroke_range_m", "stroke_range_m"),
    ("diverged", "diverged"), ("delay_margin_s", "delay_margin_s"),
    ("diverged_at_s", "diverged_at_s"), ("sigma_peak", "sigma_peak"),
    ("boundary_layer", "boundary_layer"), ("stroke_limit_hit", "stroke_limit_hit"),
    ("saturated_fraction", "saturated_fraction"),
    ("floors_accel_peak_m_s2", "floor{i}_accel_peak_m_s2"),
    ("floors_accel_peak_g", "floor{i}_accel_peak_g"),
    ("floors_accel_rms_m_s2", "floor{i}_accel_rms_m_s2"),
    ("floors_accel_rms_g", "floor{i}_accel_rms_g"),
)


def to_dataframe(result: dict[str, Any]):
    """The rows of a :func:`run_compare` result as a ``pandas.DataFrame``, one row per
    controller and delay (``result["rows"]``, in order).

    Columns (:data:`ROW_COLUMNS`): ``controller``, ``tau_s``, ``floor<i>_pp_m``,
    ``control_range_n``, ``stroke_range_m``, ``diverged``, ``delay_margin_s``,
    ``diverged_at_s``, ``sigma_peak`` and ``boundary_layer`` (switching laws; units of the
    sliding variable), ``stroke_limit_hit``, ``saturated_fraction``, the absolute floor
    accelerations ``floor<i>_accel_peak_m_s2``, ``floor<i>_accel_peak_g``,
    ``floor<i>_accel_rms_m_s2``, ``floor<i>_accel_rms_g``. Raises
    :class:`jacketctl.io.tables.PandasMissingError` (an ``ImportError``) without pandas.
    """
    return frame(*flat_rows(result["rows"], ROW_COLUMNS))


def _actuator_rows(law, m) -> list[dict]:
    """Per actuator (m > 1): force range N, stroke range and peak m, saturated share."""
    sat = m.saturated_fraction_by_actuator
    return [{"index": i, "control_range_n": float(m.control_range_by_actuator[i]),
             "stroke_range_m": None if law.name == "bare" else
             float(m.stroke_range_by_actuator[i]),
             "stroke_peak_m": None if law.name == "bare" else
             float(m.stroke_peak_by_actuator[i]),
             "saturated_fraction": None if sat is None else float(sat[i])}
            for i in range(law.n_inputs)]


def _row(entry: dict, tau: float, m, run) -> dict:
    law = entry["law"]
    extra = {"actuators": _actuator_rows(law, m)} if getattr(law, "n_inputs", 1) > 1 else {}
    return {
        "controller": law.name,
        "tau_s": float(tau),
        "floors_pp_m": [float(v) for v in m.floors_pp],
        "control_range_n": float(m.control_range),
        "diverged": bool(run.diverged),
        "delay_margin_s": entry["delay_margin_s"],
        "stroke_range_m": None if law.name == "bare" else float(m.stroke_range),
        "sigma_peak": m.sigma_peak,
        "boundary_layer": None if law.is_linear else law.boundary,
        "diverged_at_s": run.result.diverged_at,
        "stroke_limit_hit": getattr(m, "stroke_limit_hit", None),
        "saturated_fraction": getattr(m, "saturated_fraction", None),
        **accel_keys(m),
        **extra,
    }


def accel_keys(m) -> dict[str, list[float] | None]:
    """The absolute floor accelerations of measures ``m`` (a ``Metrics`` or ``ControlMetrics``)
    as result keys: ``floors_accel_peak_m_s2``, ``floors_accel_peak_g``,
    ``floors_accel_rms_m_s2``, ``floors_accel_rms_g`` (lists per floor; None if absent)."""
    def lst(v):
        return None if v is None else [float(x) for x in v]

    return {"floors_accel_peak_m_s2": lst(m.floors_accel_peak),
            "floors_accel_peak_g": lst(m.floors_accel_peak_g),
            "floors_accel_rms_m_s2": lst(m.floors_accel_rms),
            "floors_accel_rms_g": lst(m.floors_accel_rms_g)}


def run_compare(taus: Sequence[float] = DEFAULT_TAUS, out: str | Path | None = None,
                preset_name: str = "paper-calibrated", duration: float | None = None,
                figures: bool = True, log: Callable[[str], None] = lambda m: None,
                limits=None) -> dict[str, Any]:
    """Design, simulate over ``taus`` (s), write the outputs to ``out`` (if given).

    ``limits``: a :class:`~jacketctl.controllers.ActuatorLimits` applied to every
    controller-law run (force saturation, rate limit, stroke limit reported); the predictor
    rows run without limits (their loop does not model them) and say so.
    """
    t0 = time.perf_counter()
    taus = [float(t) for t in taus]
    if not taus or any(not (math.isfinite(t) and t >= 0) for t in taus):
        raise ValueError("--tau: delays must be finite numbers >= 0 s")
    preset = get_preset(preset_name)
    P = preset.platform
    dur = float(duration) if duration is not None else preset.duration_s
    if not (math.isfinite(dur) and dur > 0):
        raise ValueError("--duration: must be > 0 s")
    window = preset.window_for(dur)  # the preset's window scaled with the run
    if window is None:  # the last third of the run
        window = (2.0 * dur / 3.0, dur)
    force = preset.wave_force()
    notes = preset_notes(preset, force)
    for note in notes:
        log(f"note: {note}")
    entries = design_controllers(preset, log)
    C = P.output_matrix()
    s = P.stroke_vector() if P.n_tmds == 1 else P.stroke_matrix()
    skipped: list[str] = []
    if P.n_tmds > 1:
        skipped = list(SKIPPED_MIMO)
        notes = [*notes, f"{P.n_tmds} actuators (TMDs): {', '.join(skipped)} are one-actuator "
                 "designs and are skipped; every channel has the row's delay; "
                 "control_range_n / stroke_range_m are the largest over the actuators (each "
                 "actuator's in 'actuators')"]
        log(f"note: {notes[-1]}")
    rows: list[dict] = []
    for e in entries:
        A, B, D = e["plant"]
        if isinstance(e["law"], PredictorController):
            cases = [(e["law"].with_delay(t) if e.get("matched") else e["law"], t)
                     for t in taus]
            runs = simulate_predictor_batch(A, B, D, cases, duration=dur, force=force)
            for tau, r in zip(taus, runs, strict=True):
                rows.append(_row(e, tau, measure_predictor(r, C, s, window), r))
            log(f"simulated {e['law'].name} ({time.perf_counter() - t0:.1f} s)")
            continue
        runs = simulate_controller_batch(A, B, D, [(e["law"], t) for t in taus],
                                         duration=dur, force=force, limits=limits)
        for tau, r in zip(taus, runs, strict=True):
            rows.append(_row(e, tau, measure_controller(r, C, s, window), r))
        log(f"simulated {e['law'].name} ({time.perf_counter() - t0:.1f} s)")
    designs = {e["law"].name: {
        "measures": list(e["law"].measures), "controller_order": e["law"].n_states,
        "linear": e["law"].is_linear, "delay_margin_s": e["delay_margin_s"],
        "linearised_delay_margin_s": e["linearised_margin_s"], "certified": e["certified"],
        "reference": e["law"].reference, "notes": e["notes"]} for e in entries}
    result = {"schema": 1, "version": __version__, "preset": preset.name,
              "measuring": {"duration_s": dur, "window_s": list(window), "x0": "zero",
                            "force": force.spec},
              "taus_s": taus, "rows": rows, "designs": designs, "files": None,
              "notes": notes, "actuators": P.n_tmds, "skipped": skipped,
              "limits": None if limits is None else {
                  "force_max_n": limits.force_max, "rate_max_n_s": limits.rate_max,
                  "stroke_max_m": limits.stroke_max,
                  "note": "applied to the controller-law rows; predictor rows unlimited"},
              "wall_s": time.perf_counter() - t0}
    if out is not None:
        result["files"] = _write(Path(out), result, figures)
    return result


def _write(out: Path, result: dict, figures: bool) -> dict[str, str]:
    out.mkdir(parents=True, exist_ok=True)
    files = {"json": str(out / "compare.json"), "csv": str(out / "compare.csv"),
             "md": str(out / "compare.md")}
    rows = result["rows"]
    nf = len(rows[0]["floors_pp_m"]) if rows else 0
    with open(files["csv"], "w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        w.writerow(["controller", "tau_s", *[f"floor{j + 1}_pp_m" for j in range(nf)],
                    "control_range_n", "stroke_range_m", "diverged", "delay_margin_s",
                    *[f"floor{j + 1}_accel_peak_m_s2" for j in range(nf)],
                    *[f"floor{j + 1}_accel_rms_m_s2" for j in range(nf)]])
        for r in rows:
            w.writerow([r["controller"], r["tau_s"], *r["floors_pp_m"], r["control_range_n"],
                        r["stroke_range_m"], r["diverged"], r["delay_margin_s"],
                        *(r.get("floors_accel_peak_m_s2") or [""] * nf),
                        *(r.get("floors_accel_rms_m_s2") or [""] * nf)])
    lines = [f"# Controllers under actuator delay ({result['preset']})", "",
             f"Runs of {result['measuring']['duration_s']:g} s, x0 = 0, force "
             f"`{result['measuring']['force']}`, measured over "
             f"{result['measuring']['window_s']} s.", "",
             *[f"Note: {n}." for n in result.get("notes", [])],
             *([""] if result.get("notes") else []),
             "| controller | tau (s) | " + " | ".join(f"floor {j + 1} (m)" for j in range(nf))
             + " | u_r (N) | diverged | exact delay margin (s) |",
             "|---|---|" + "---|" * nf + "---|---|---|"]
    for r in rows:
        fl = " | ".join("-" if r["diverged"] else f"{v:.4f}" for v in r["floors_pp_m"])
        dm = r["delay_margin_s"]
        lines.append(f"| {r['controller']} | {r['tau_s']:.3f} | {fl} | "
                     f"{'-' if r['diverged'] else format(r['control_range_n'], '.4g')} | "
                     f"{r['diverged']} | {'-' if dm is None else format(dm, '.6f')} |")
    lines += ["", "## Designs", ""]
    for k, d in result["designs"].items():
        lin = d["linearised_delay_margin_s"]
        lines.append(f"- **{k}**: {d['reference'] or '-'}; measures {', '.join(d['measures'])}; "
                     f"{d['notes']}" + ("" if lin is None else
                                        f"; small-signal margin in the layer {lin:.4f} s"))
    lines += ["", "ISMC, NLC, DOFC are representative designs of the families of the "
              "source's comparison papers, not copies of those papers' controllers."]
    Path(files["md"]).write_text("\n".join(lines) + "\n", encoding="utf-8")
    if figures and rows:
        files["png"] = str(out / "compare.png")
        compare_figure(result, Path(files["png"]))
    result = dict(result, files=files)
    Path(files["json"]).write_text(json.dumps(jsonable(result), indent=2, allow_nan=False) + "\n",
                                   encoding="utf-8")
    return files


def controller_colours(names: Sequence[str]) -> dict[str, Any]:
    """A distinct colour per controller name, in order (20 before any repeats)."""
    import matplotlib

    cycle = matplotlib.colormaps["tab20"].colors if len(names) > 10 else \
        matplotlib.colormaps["tab10"].colors
    return {n: cycle[i % len(cycle)] for i, n in enumerate(names)}


def compare_figure(result: dict, path: Path | None = None):
    """The two-panel figure of ``result`` (floor amplitude, force range vs tau): written
    to ``path`` (PNG), or returned (a matplotlib Figure) when ``path`` is None."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4.2))
    names = list(dict.fromkeys(r["controller"] for r in result["rows"]))
    colours = controller_colours(names)
    for name in names:
        rs = [r for r in result["rows"] if r["controller"] == name]
        t = [r["tau_s"] for r in rs]
        fl = [np.nan if r["diverged"] else r["floors_pp_m"][-1] for r in rs]
        ur = [np.nan if r["diverged"] else max(r["control_range_n"], 1.0) for r in rs]
        # One colour per controller in both panels (the legend is on the left one).
        ax1.plot(t, fl, "o-", ms=3, label=name, color=colours[name])
        if name not in ("passive", "bare"):
            ax2.plot(t, ur, "o-", ms=3, label=name, color=colours[name])
    ax1.set(xlabel="actuator delay tau (s)", ylabel="top floor peak to peak (m)", yscale="log",
            title="floor amplitude (diverged runs omitted)")
    ax2.set(xlabel="actuator delay tau (s)", ylabel="control force range u_r (N)",
            yscale="log", title="force range")
    ax1.legend(fontsize=7)
    fig.tight_layout()
    if path is None:
        return fig
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return None
