"""The worker side of a sweep: what a backend runs. One design per design key
(:func:`run_design`, through the design cache) and one batch of cases (:func:`run_batch`:
simulate, measure, the exact delay margin; or, with ``method = "spectral"``, the spectral
sea-state analysis and the exact delay margin); every failure becomes the result's
``error``, never an exception."""

from __future__ import annotations

import math
import time
import warnings
from pathlib import Path
from typing import Any

import numpy as np

from ...model.forces import IrregularWave, NoForce
from ...model.platform import Platform
from ...model.presets import PRESET_FILES, PRESETS, get_preset, is_preset_file, preset_path
from ...model.seas import SeaState
from ...model.waves import G_STANDARD, WaveSteepnessWarning, check_sea_steepness
from ...synthesis.certificates import check_ddsfc, check_sfc
from .cases import case_delays, perturbed_platform

__all__ = ["run_design", "stability", "stability_delays", "run_batch", "SPECTRAL_STATUS"]

#: ``spectral_status`` of a spectral case: converged, or why it has no stationary response.
SPECTRAL_STATUS = ("converged", "unstable", "not_converged", "diverged", "failed")


def _design_task(key: tuple, cache_dir: str | None) -> dict[str, Any]:
    """Make (or load from the cache) one design; never raises (the error is returned)."""
    kind, flat, mu, tau, solver = key
    try:
        from ..reproduce import ReproduceSettings, cached_design

        A, B, D = Platform.from_flat(dict(flat)).matrices()
        settings = ReproduceSettings(solver=solver, cache_dir=cache_dir)
        if kind == "sfc":
            from ...synthesis.sfc import design_sfc

            def make():
                d = design_sfc(A, B, D, mu, solver=solver)
                if not d.certified:
                    raise RuntimeError("SFC design not certified: " + "; ".join(d.check.reasons))
                return {"gain": d.gain, "certificate": {"P": d.Pb, "Kb": d.Kb},
                        "solver": d.solver, "solve_s": d.solve_s, "condition": "(8)"}

            def verify(d):
                c = d["certificate"]
                return check_sfc(A, B, D, c["P"], np.asarray(d["gain"]) @ c["P"], mu).certified

            d, _ = cached_design("sfc", settings, A, B, D, make, verify, mu=mu, solver=solver)
        else:
            if not tau > 0.0:
                raise ValueError("ddsfc: the design delay must be > 0 s (tau_s = 0 with "
                                 "design.redesign = [\"tau\"])")
            from ...synthesis.ddsfc import design_ddsfc

            def make():
                d = design_ddsfc(A, B, D, tau, mu, solver=solver)
                if not d.certified:
                    raise RuntimeError("DDSFC design not certified: "
                                       + "; ".join(d.check.reasons))
                return {"gain": d.gain, "certificate": {"P": d.P, "Q": d.Q, "R": d.R},
                        "solver": d.solver, "solve_s": d.solve_s, "iterations": d.iterations,
                        "condition": "(22)"}

            def verify(d):
                c = d["certificate"]
                return check_ddsfc(A, B, D, d["gain"], c["P"], c["Q"], c["R"], tau,
                                   mu).certified

            d, _ = cached_design("ddsfc", settings, A, B, D, make, verify, mu=mu, tau=tau,
                                 solver=solver)
        g = np.asarray(d["gain"], dtype=float)  # (n,), or (m, n) for m actuators
        gain = [float(v) for v in g] if g.ndim == 1 else [[float(v) for v in r] for r in g]
        return {"gain": gain, "error": None}
    except Exception as e:  # noqa: BLE001 - a failed design fails its cases, not the sweep
        return {"gain": None, "error": _one_line(e)}


def _one_line(e: BaseException) -> str:
    msg = str(e).splitlines()[0] if str(e) else ""
    return f"{type(e).__name__}: {msg}" if msg else type(e).__name__


# ------------------------------------------------------------------ the worker side
_FORCE_CACHE: dict[tuple, Any] = {}
_PRESET_CACHE: dict[tuple, Any] = {}


def _preset_of(name: str):
    """``get_preset(name)``, cached per worker: a preset file (packaged or the user's) is
    parsed once, not once a case (~10 ms each, measured), and again when it changes (its
    modification time and size are part of the key)."""
    if name in PRESETS:
        return PRESETS[name]
    path = Path(name) if is_preset_file(name) else (
        preset_path(name) if name in PRESET_FILES else None)
    try:
        st = path.stat() if path is not None else None
    except OSError:
        return get_preset(name)  # its one-line error
    key = (name, None if st is None else (st.st_mtime_ns, st.st_size))
    if key not in _PRESET_CACHE:
        if len(_PRESET_CACHE) > 64:
            _PRESET_CACHE.clear()
        _PRESET_CACHE[key] = get_preset(name)
    return _PRESET_CACHE[key]


def _force_of(preset_name: str, plat, inputs: dict[str, Any], wavenumber: str):
    """The case's force model (cached per worker: many cases share one)."""
    key = (preset_name, tuple(plat.phi), wavenumber,
           *(inputs.get(k) for k in ("wave_kind", "height_m", "frequency_rad_s", "hs_m",
                                     "tp_s", "gamma", "sea_seed", "components")))
    if key in _FORCE_CACHE:
        return _FORCE_CACHE[key]
    kind = inputs.get("wave_kind", "regular")
    if kind == "none":
        force = NoForce()
    else:
        # through the preset: its jacket description (file or inline) and added mass
        preset = _preset_of(preset_name)
        settings: dict[str, Any] = {}
        if kind == "regular":
            if inputs.get("height_m") is not None:
                settings["height"] = inputs["height_m"]
            if inputs.get("frequency_rad_s") is not None:
                settings["frequency"] = inputs["frequency_rad_s"]
                if wavenumber == "dispersion":
                    settings["wavenumber"] = None
            force = preset.wave_force(plat, **settings)
        else:
            base = preset.wave_force(plat)
            sea = SeaState(kind, inputs["hs_m"], inputs["tp_s"], inputs["gamma"],
                           seed=inputs["sea_seed"], components=inputs["components"])
            force = IrregularWave(sea, base)
    if len(_FORCE_CACHE) > 64:
        _FORCE_CACHE.clear()
    _FORCE_CACHE[key] = force
    return force


def stability(A, B, K, tau: float) -> tuple[float | None, bool]:
    """(exact delay margin s or None if delay-independent, stable at tau) of the linear loop
    (:func:`jacketctl.analysis.margin.loop_stability`, the definition ``simulate`` reports too)."""
    from ...analysis.margin import loop_stability

    # m actuators: B (n, m), K (m, n), the common delay; the exact MIMO margin of
    # det(I - K (sI - A)^-1 B e^{-s tau}) = 0 (delay_analysis)
    res = loop_stability(A, B, K, tau, root=False)
    return res.delay_margin, res.stable


def stability_delays(A, B, K, taus) -> tuple[float | None, bool | None, float]:
    """Stability with one delay per channel, ``taus`` (s): (the exact common-delay margin
    of the loop, s, or None if delay-independent; stable at ``taus``, None when the
    collocation did not settle; the rightmost root's real part, 1/s) by
    :func:`jacketctl.analysis.margin.loop_stability_delays` (no closed form over a delay
    vector exists: a root computation, checked there against the exact common-delay
    walk on the diagonal)."""
    from ...analysis.margin import loop_stability_delays

    res = loop_stability_delays(A, B, K, taus)
    margin = stability(A, B, K, 0.0)[0]  # the margin a common-delay case reports
    return margin, res.stable, res.spectral_abscissa


def _case_model(task: dict[str, Any], row: dict[str, Any]):
    """(platform, gain) of a case (either method), its gain and design columns written into
    ``row``; a failed design raises."""
    if task.get("design_error"):
        raise RuntimeError(f"design failed: {task['design_error']}")
    plat = perturbed_platform(_preset_of(task["preset"]), task["inputs"],
                              task["tmd_consistent"])
    K = np.asarray(task["gain"], dtype=float)
    if K.ndim == 1:
        for i, k in enumerate(K):
            row[f"gain_{i + 1}"] = float(k)
    else:  # (m, n): gain_<row>_<column>, 1-based (gain_12 would be ambiguous)
        for r, c in np.ndindex(K.shape):
            row[f"gain_{r + 1}_{c + 1}"] = float(K[r, c])
    row["design_mu"] = task.get("design_mu")
    row["design_tau_s"] = task.get("design_tau_s")
    return plat, K


def _run_case(task: dict[str, Any]) -> dict[str, Any]:
    """Simulate and measure one case; errors become the row's ``error``."""
    from ...simulation.kernel import simulate
    from ...simulation.metrics import window_statistics

    inputs = task["inputs"]
    row: dict[str, Any] = {"case_id": task["case_id"], **inputs, "error": None}
    t0 = time.perf_counter()
    try:
        plat, K = _case_model(task, row)
        A, B, D = plat.matrices()
        force = _force_of(task["preset"], plat, inputs, task["wavenumber"])
        if getattr(force, "steepness_warning", None):
            row["warnings"] = force.steepness_warning
        tau = case_delays(inputs)  # the common delay, or one per channel (tau<j>_s)
        duration = float(task["duration_s"])
        r = simulate(A, B, D, K, tau, duration=duration, force=force, dt=task["dt"])
        win = task["window_s"] or (0.0, duration)
        a, b = win
        end = float(r.t[-1])
        if end < b:  # diverged: the same window length, ending where the run stopped
            a, b = max(0.0, end - (b - a)), end
        # the stroke of each TMD: a vector (m = 1, today's shape) or one row per TMD
        C = plat.output_matrix()
        s = plat.stroke_vector() if plat.n_actuators == 1 else plat.stroke_matrix()
        # measure and response_statistics in one compiled pass over the stored steps
        m, st = window_statistics(r, C, s, (a, b))
        for j, name in enumerate(plat.floor_names):
            row[f"{name}_pp_m"] = float(m.floors_pp[j])
            row[f"{name}_rms_m"] = float(m.floors_rms[j])
            row[f"{name}_sig_pp_m"] = float(st.floors_sig_pp[j])
            row[f"{name}_max_m"] = float(st.floors_max[j])
        row.update(control_range_n=float(m.control_range), control_rms_n=float(m.control_rms),
                   stroke_range_m=float(m.stroke_range), stroke_rms_m=float(m.stroke_rms),
                   diverged=bool(r.diverged), diverged_at_s=r.diverged_at,
                   window_start_s=float(a), window_end_s=float(b), steps=int(r.t.size - 1))
        if m.control_range_by_actuator is not None:  # m > 1: act<j>_ per actuator (TMD j);
            # the names above hold the largest actuator's (Metrics' scalar fields)
            for j in range(len(m.control_range_by_actuator)):
                row[f"act{j + 1}_control_range_n"] = float(m.control_range_by_actuator[j])
                row[f"act{j + 1}_control_rms_n"] = float(m.control_rms_by_actuator[j])
                row[f"act{j + 1}_stroke_range_m"] = float(m.stroke_range_by_actuator[j])
                row[f"act{j + 1}_stroke_rms_m"] = float(m.stroke_rms_by_actuator[j])
        if isinstance(tau, list) and len(set(tau)) > 1:  # distinct channel delays
            margin, stable, row["rightmost_root_re_1_s"] = stability_delays(A, B, K, tau)
        else:  # a common delay: the exact interval walk
            margin, stable = stability(A, B, K, tau[0] if isinstance(tau, list) else tau)
        row["delay_margin_s"] = margin
        row["stable"] = stable
        if m.floors_accel_peak is not None:  # absolute floor accelerations (new columns)
            for j, name in enumerate(plat.floor_names):
                row[f"{name}_accel_peak_m_s2"] = float(m.floors_accel_peak[j])
                row[f"{name}_accel_peak_g"] = float(m.floors_accel_peak_g[j])
                row[f"{name}_accel_rms_m_s2"] = float(m.floors_accel_rms[j])
                row[f"{name}_accel_rms_g"] = float(m.floors_accel_rms_g[j])
    except Exception as e:  # noqa: BLE001 - recorded, the other cases go on
        row["error"] = _one_line(e)
    row["wall_s"] = time.perf_counter() - t0
    return row


# ------------------------------------------------------------------ the spectral method
_BASE_CACHE: dict[tuple, Any] = {}


def _spectral_base(preset_name: str, plat):
    """The preset's Morison wave (its jacket, water, current, calibrated Cd, Cm) with the
    mode shapes scaled to ``plat`` (cached per worker): what the sea of a case loads, as
    :func:`_force_of` builds it for a time-domain run."""
    key = (preset_name, tuple(plat.phi))
    if key not in _BASE_CACHE:
        if len(_BASE_CACHE) > 64:
            _BASE_CACHE.clear()
        _BASE_CACHE[key] = _preset_of(preset_name).wave_force(plat)
    return _BASE_CACHE[key]


def _status_of(message: str) -> str:
    """The ``spectral_status`` of a :class:`~jacketctl.studies.spectral.SpectralError`."""
    text = message.lower()
    for needle, status in (("unstable", "unstable"), ("not converge", "not_converged"),
                           ("diverge", "diverged")):
        if needle in text:
            return status
    return "failed"


def _run_spectral_case(task: dict[str, Any]) -> dict[str, Any]:
    """The spectral analysis of one case: its row (columns of docs/sweep.md). An unstable
    equivalent loop or a linearisation that does not converge is a row with
    ``spectral_status`` and ``spectral_reason`` (as a diverged run is a row); other
    failures become the row's ``error``."""
    from ..spectral import SpectralError, spectral_analysis

    inputs = task["inputs"]
    sp = task["spectral"]
    row: dict[str, Any] = {"case_id": task["case_id"], **inputs, "method": "spectral",
                           "error": None}
    t0 = time.perf_counter()
    try:
        plat, K = _case_model(task, row)
        if plat.n_actuators > 1:  # the driver refuses such a sweep; a direct call too
            raise ValueError(f"method = \"spectral\": {plat.n_actuators} actuators; the "
                             "spectral sweep takes one actuator so far")
        A, B, _ = plat.matrices()
        tau = float(inputs["tau_s"])
        margin, stable = stability(A, B, K, tau)
        row["delay_margin_s"] = margin
        row["stable"] = stable
        # the platform's floors (the spectral analysis's default): what a time-domain case
        # measures
        base = _spectral_base(task["preset"], plat)
        sea = SeaState(inputs["wave_kind"], inputs["hs_m"], inputs["tp_s"], inputs["gamma"])
        if steep := check_sea_steepness(sea, base.wave, warn=False):
            row["warnings"] = steep
        try:
            res = spectral_analysis(plat, K, tau, sea, base,
                                    duration=float(sp["storm_duration_s"]), tol=sp["tol"],
                                    max_iter=int(sp["max_iter"]), relax=sp["relax"])
        except SpectralError as e:  # no stationary response: an answer, not a failure
            msg = str(e).splitlines()[0] if str(e) else type(e).__name__
            status = _status_of(msg)
            row.update(spectral_status=status, spectral_reason=msg,
                       converged=False if status == "not_converged" else None,
                       iterations=int(sp["max_iter"]) if status == "not_converged" else None)
        else:
            mean, std = np.asarray(res.mean["floors"]), np.asarray(res.std["floors"])
            nu, emax = (np.asarray(res.zero_crossing_hz["floors"]),
                        np.asarray(res.expected_max["floors"]))
            a_std, a_emax = np.asarray(res.std["accel"]), np.asarray(res.expected_max["accel"])
            for j, name in enumerate(plat.floor_names):
                row[f"{name}_mean_m"] = float(mean[j])
                row[f"{name}_std_m"] = float(std[j])
                row[f"{name}_rms_m"] = math.hypot(float(mean[j]), float(std[j]))
                row[f"{name}_sig_pp_m"] = 4.0 * float(std[j])
                row[f"{name}_expected_max_m"] = float(emax[j])
                row[f"{name}_zero_crossing_hz"] = float(nu[j])
            for name, unit in (("control", "n"), ("stroke", "m")):
                m_, s_ = float(res.mean[name]), float(res.std[name])
                row[f"{name}_mean_{unit}"] = m_
                row[f"{name}_std_{unit}"] = s_
                row[f"{name}_rms_{unit}"] = math.hypot(m_, s_)
                row[f"{name}_sig_pp_{unit}"] = float(res.significant[f"{name}_sig_pp"])
                row[f"{name}_expected_max_{unit}"] = float(res.expected_max[name])
            row["power_mean_w"] = float(res.power_mean_w)
            for j, name in enumerate(plat.floor_names):  # zero mean: RMS = std
                row[f"{name}_accel_rms_m_s2"] = float(a_std[j])
                row[f"{name}_accel_rms_g"] = float(a_std[j]) / G_STANDARD
                row[f"{name}_accel_sig_pp_m_s2"] = 4.0 * float(a_std[j])
                row[f"{name}_accel_expected_max_m_s2"] = float(a_emax[j])
                row[f"{name}_accel_expected_max_g"] = float(a_emax[j]) / G_STANDARD
            row.update(iterations=int(res.iterations), converged=bool(res.converged),
                       spectral_status="converged", spectral_reason=None)
    except Exception as e:  # noqa: BLE001 - recorded, the other cases go on
        row["error"] = _one_line(e)
    row["wall_s"] = time.perf_counter() - t0
    return row


def run_batch(tasks: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """One backend task: many cases (amortises scheduling and imports): simulations, or
    spectral analyses for tasks with ``"method": "spectral"``.

    BLAS is held to one thread: its reductions are ordered by the thread count, so the
    eigenvalues behind ``delay_margin_s`` differed in the last bit between the driver
    process (multi-threaded BLAS) and worker processes (joblib and Dask limit them to one),
    measured; with one thread everywhere every backend gives bit-identical tables.
    """
    from threadpoolctl import threadpool_limits

    # Load every BLAS first (scipy bundles its own): the limits reach loaded libraries only.
    from ...analysis import margin  # noqa: F401
    from ...simulation import kernel, metrics  # noqa: F401

    with threadpool_limits(limits=1):
        return [_with_warnings(_run_spectral_case if t.get("method") == "spectral"
                               else _run_case, t) for t in tasks]


def _with_warnings(run, task: dict[str, Any]) -> dict[str, Any]:
    """``run(task)`` with the wave-steepness warning not printed: a worker process's stderr
    would repeat it in Python's multi-line format; the row's ``warnings`` column holds it
    instead (from the case's force, so the same whichever worker ran the case) and the
    driver reports each distinct one once. Other warnings print as they did."""
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", category=WaveSteepnessWarning)
        return run(task)


def run_design(item: tuple) -> dict[str, Any]:
    """One backend task: the design of ``item = (design key, cache_dir)``: ``{"gain": [...],
    "error": None}`` or ``{"gain": None, "error": "..."}``."""
    from threadpoolctl import threadpool_limits

    with threadpool_limits(limits=1):  # as in run_batch: the same design on every backend
        return _design_task(*item)
