"""The sweep's cases: the grid and Monte Carlo expansion of a configuration into
:class:`Case` objects, each identified by a hash of its inputs and the run settings (what a
resumed sweep matches), the perturbed platform of a Monte Carlo sample and the design key of a
designed controller."""

from __future__ import annotations

import hashlib
import itertools
import json
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ...model.platform import Platform
from ...model.presets import get_preset
from .config import DESIGNED, SweepConfig, SweepConfigError

__all__ = ["MAX_CASES", "Case", "run_settings", "measuring_window", "case_hash", "build_cases",
           "perturbed_platform", "design_key", "fixed_gains", "actuator_identity",
           "delay_axis", "case_delays"]

#: Most cases of one sweep (the case list is built in memory before anything runs).
MAX_CASES = 1_000_000


@dataclass(frozen=True)
class Case:
    """One case of the sweep (a simulation, or a spectral analysis with ``method =
    "spectral"``): ``inputs`` (column values) and its stable ``case_id``."""

    index: int
    case_id: str
    inputs: dict[str, Any]


def run_settings(cfg: SweepConfig, preset) -> dict[str, Any]:
    """The run settings every case id includes (a change re-runs the cases).

    ``method = "simulate"`` (the default) gives the settings of a time-domain run, with no
    ``method`` key: the ids of every sweep made before the key existed stay the same. The
    spectral method's settings name it and its own settings instead of the run's length,
    window and step (it has none).
    """
    if cfg.method != "simulate":
        sp = cfg.spectral
        return {"preset": cfg.preset, "method": cfg.method,
                "storm_duration_s": sp.storm_duration_s, "max_iter": sp.max_iter,
                "tol": sp.tol, "relax": sp.relax,
                "tmd_consistent": cfg.monte_carlo.tmd_consistent,
                "redesign": list(cfg.design.redesign), "design_mu": cfg.design.mu,
                "ddsfc_tau_s": cfg.design.ddsfc_tau_s, "solver": cfg.design.solver}
    window = measuring_window(cfg, preset)
    return {"preset": cfg.preset,
            "duration_s": cfg.duration_s if cfg.duration_s is not None else preset.duration_s,
            "window_s": list(window) if window else None,
            "dt": cfg.dt, "wavenumber": cfg.wave.wavenumber,
            "tmd_consistent": cfg.monte_carlo.tmd_consistent,
            "redesign": list(cfg.design.redesign), "design_mu": cfg.design.mu,
            "ddsfc_tau_s": cfg.design.ddsfc_tau_s, "solver": cfg.design.solver}


def measuring_window(cfg: SweepConfig, preset) -> tuple[float, float] | None:
    """The measuring window (a, b), s, of every case (None: the whole run)."""
    duration = cfg.duration_s if cfg.duration_s is not None else preset.duration_s
    # Default: the preset's window scaled with the run length (Preset.window_for).
    w = cfg.window_s if cfg.window_s is not None else preset.window_for(duration)
    if w is not None and w[1] > duration:
        raise SweepConfigError(f"window_s: ends at {w[1]:g} s, after duration_s = "
                               f"{duration:g} s")
    return None if w is None else (float(w[0]), float(w[1]))


def case_hash(inputs: dict[str, Any], settings: dict[str, Any],
              extra: dict[str, Any] | None = None) -> str:
    """A case's id: 20 hex digits of the SHA-256 of its inputs and the run settings, and
    ``extra`` when given (a several-actuator platform: :func:`actuator_identity`; None
    leaves the one-actuator ids of every earlier sweep as they were)."""
    doc: dict[str, Any] = {"inputs": inputs, "settings": settings}
    if extra is not None:
        doc["actuators"] = extra
    text = json.dumps(doc, sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:20]


def fixed_gains(cfg: SweepConfig, preset) -> dict[str, np.ndarray]:
    """The gains of the grid's controllers that are not designed: ``passive`` (zeros) and
    named gains, gain files or numbers (:func:`jacketctl.io.gains.parse_gain`; a bad one
    raises its one-line ``GainError``). (n,) for one actuator, (m, n) for m actuators
    (then only gain files: names and comma lists are one actuator's row)."""
    from ...io.gains import parse_gain

    plat = preset.platform
    n, m = plat.n_states, plat.n_actuators
    out: dict[str, np.ndarray] = {}
    for ctl in cfg.controller:
        if ctl == "passive":
            out[ctl] = np.zeros(n) if m == 1 else np.zeros((m, n))
        elif ctl not in DESIGNED:
            out[ctl] = parse_gain(ctl, n) if m == 1 else parse_gain(ctl, n, m)
    return out


def actuator_identity(cfg: SweepConfig, preset, gains: dict[str, np.ndarray]
                      ) -> dict[str, dict[str, Any]] | None:
    """What a several-actuator case's id adds to its inputs and settings, per controller
    (None for one actuator: ids unchanged): the nominal platform's every parameter (the
    preset is a file whose TMDs 2..m the preset name does not pin down) and, for a
    controller that is not designed, its gain's values (a gain file edited in place
    re-runs its cases). Designed gains follow from the platform, mu, delay and solver,
    which the id holds already."""
    plat = preset.platform
    if plat.n_actuators == 1:
        return None
    flat = plat.to_flat()
    return {ctl: {"m": plat.n_actuators, "platform": flat,
                  "gain": None if ctl not in gains else np.asarray(gains[ctl]).tolist()}
            for ctl in cfg.controller}


def build_cases(cfg: SweepConfig) -> list[Case]:
    """Every case of the sweep, in a fixed order (sample, controller, mu, wave, tau)."""
    preset = get_preset(cfg.preset)
    flat = preset.platform.to_flat()
    for k, _ in cfg.monte_carlo.perturb:
        if k not in flat or k in ("floors", "floor_names"):
            known = [q for q in flat if q not in ("floors", "floor_names")]
            raise SweepConfigError(f"monte_carlo.perturb.{k}: not a platform parameter "
                                   f"(known: {', '.join(known)})")
    settings = run_settings(cfg, preset)
    ident = actuator_identity(cfg, preset, fixed_gains(cfg, preset)) \
        if preset.platform.n_actuators > 1 else None
    mus = cfg.mu or (preset.mu,)
    points = cfg.wave.points()
    if cfg.method == "spectral":  # the continuous spectrum: no phases, no components
        for pt in points:
            pt.pop("sea_seed", None)
            pt.pop("components", None)
    if cfg.wave.kind == "regular":  # the preset's values stand where an axis is not swept
        w0 = preset.wave_force().wave
        for pt in points:
            pt["height_m"] = w0.height if pt["height_m"] is None else pt["height_m"]
            pt["frequency_rad_s"] = w0.w if pt["frequency_rad_s"] is None else pt[
                "frequency_rad_s"]
    delays = delay_axis(cfg, preset)
    cases = []
    n_cases = (max(cfg.monte_carlo.samples, 1) * len(cfg.controller) * len(mus) * len(points)
               * len(delays))
    if n_cases > MAX_CASES:  # refuse before drawing: a huge sweep would hang here
        raise SweepConfigError(f"the sweep has {n_cases:.3g} cases, above the limit of "
                               f"{MAX_CASES:.0e}: fewer samples or grid points")
    grid = list(itertools.product(cfg.controller, mus, points, delays))
    for draw in cfg.monte_carlo.draws():
        for ctl, mu, wave, (tau, vec) in grid:
            inputs: dict[str, Any] = {"sample": draw["sample"], "controller": ctl,
                                      "tau_s": float(tau), "mu": float(mu), **wave}
            if vec is not None:  # one delay per channel: tau<j>_s
                inputs.update({f"tau{j + 1}_s": float(t) for j, t in enumerate(vec)})
            for k, v in draw.items():
                if k != "sample":
                    inputs[k] = v
            cases.append(Case(len(cases), case_hash(
                inputs, settings, None if ident is None else ident[ctl]), inputs))
    return cases


def delay_axis(cfg: SweepConfig, preset) -> list[tuple[float, tuple[float, ...] | None]]:
    """The grid's delay points (tau_s, per-channel delays or None), s: ``grid.tau_s`` (a
    common delay: None), or per ``grid.delays_s`` entry its largest delay (the case's
    ``tau_s``, the figures' delay axis) and the vector (its length checked against the
    preset's number of actuators)."""
    if not cfg.delays_s:
        return [(float(t), None) for t in cfg.tau_s]
    m = preset.platform.n_actuators
    if m == 1:
        raise SweepConfigError("grid.delays_s: the preset's platform has one actuator; give "
                               "its delays as grid.tau_s")
    for i, v in enumerate(cfg.delays_s):
        if len(v) != m:
            raise SweepConfigError(f"grid.delays_s[{i}]: expected {m} delays (one per "
                                   f"actuator), got {len(v)}")
    return [(max(v), tuple(v)) for v in cfg.delays_s]


def case_delays(inputs: dict[str, Any]) -> float | list[float]:
    """A case's delay (s): ``tau_s`` (common to every channel), or the list of its
    per-channel ``tau<j>_s`` inputs (a ``grid.delays_s`` case)."""
    if "tau1_s" not in inputs:
        return float(inputs["tau_s"])
    taus = []
    while f"tau{len(taus) + 1}_s" in inputs:
        taus.append(float(inputs[f"tau{len(taus) + 1}_s"]))
    return taus


# ------------------------------------------------------------------ platform, designs
def perturbed_platform(preset, inputs: dict[str, Any], tmd_consistent: bool):
    """The case's (perturbed) platform: each ``scale_<key>`` input multiplies the flat
    parameter ``<key>`` (:meth:`Platform.to_flat`; TMD j >= 2 has the suffix ``@j``:
    ``scale_mT@2``). With ``tmd_consistent`` every TMD j's wT, xiT follow its own drawn
    mT, KT, CT (``mT@j``, ...), so each TMD row stays consistent."""
    base = preset.platform.to_flat()
    flat = dict(base)
    scales = {k[6:]: v for k, v in inputs.items() if k.startswith("scale_")}
    for k, s in scales.items():
        flat[k] = base[k] * s
    if tmd_consistent and scales:
        for t in range(preset.platform.n_tmds):
            sfx = "" if t == 0 else f"@{t + 1}"  # the flat keys of TMD t + 1
            sK, sM, sC = (scales.get("KT" + sfx, 1.0), scales.get("mT" + sfx, 1.0),
                          scales.get("CT" + sfx, 1.0))
            flat["wT" + sfx] = flat["wT" + sfx] * math.sqrt(sK / sM)
            flat["xiT" + sfx] = flat["xiT" + sfx] * sC / math.sqrt(sK * sM)
    return Platform.from_flat(flat)


def design_key(cfg: SweepConfig, preset, inputs: dict[str, Any]) -> tuple | None:
    """(kind, design platform flat, mu, tau, solver) for a designed controller, else None."""
    kind = inputs["controller"]
    if kind not in DESIGNED:
        return None
    red = cfg.design.redesign
    plat = perturbed_platform(preset, inputs, cfg.monte_carlo.tmd_consistent) if "platform" in red \
        else preset.platform
    mu = inputs["mu"] if "mu" in red else (cfg.design.mu or preset.mu)
    tau = 0.0
    if kind == "ddsfc":
        tau = inputs["tau_s"] if "tau" in red else cfg.design.ddsfc_tau_s
    flat = plat.to_flat()
    flat.pop("floors", None)
    flat.pop("floor_names", None)
    return (kind, tuple(sorted(flat.items())), float(mu), float(tau), cfg.design.solver)
