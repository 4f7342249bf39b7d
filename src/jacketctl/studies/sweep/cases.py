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

from ...model.platform import Platform
from ...model.presets import get_preset
from .config import DESIGNED, SweepConfig, SweepConfigError

__all__ = ["MAX_CASES", "Case", "run_settings", "measuring_window", "case_hash", "build_cases",
           "perturbed_platform", "design_key"]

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


def case_hash(inputs: dict[str, Any], settings: dict[str, Any]) -> str:
    """A case's id: 20 hex digits of the SHA-256 of its inputs and the run settings."""
    text = json.dumps({"inputs": inputs, "settings": settings}, sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:20]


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
    cases = []
    n_cases = (max(cfg.monte_carlo.samples, 1) * len(cfg.controller) * len(mus) * len(points)
               * len(cfg.tau_s))
    if n_cases > MAX_CASES:  # refuse before drawing: a huge sweep would hang here
        raise SweepConfigError(f"the sweep has {n_cases:.3g} cases, above the limit of "
                               f"{MAX_CASES:.0e}: fewer samples or grid points")
    grid = list(itertools.product(cfg.controller, mus, points, cfg.tau_s))
    for draw in cfg.monte_carlo.draws():
        for ctl, mu, wave, tau in grid:
            inputs: dict[str, Any] = {"sample": draw["sample"], "controller": ctl,
                                      "tau_s": float(tau), "mu": float(mu), **wave}
            for k, v in draw.items():
                if k != "sample":
                    inputs[k] = v
            cases.append(Case(len(cases), case_hash(inputs, settings), inputs))
    return cases


# ------------------------------------------------------------------ platform, designs
def perturbed_platform(preset, inputs: dict[str, Any], tmd_consistent: bool):
    """The case's (perturbed) platform."""
    base = preset.platform.to_flat()
    flat = dict(base)
    scales = {k[6:]: v for k, v in inputs.items() if k.startswith("scale_")}
    for k, s in scales.items():
        flat[k] = base[k] * s
    if tmd_consistent and scales:
        sK, sM, sC = scales.get("KT", 1.0), scales.get("mT", 1.0), scales.get("CT", 1.0)
        flat["wT"] = flat["wT"] * math.sqrt(sK / sM)
        flat["xiT"] = flat["xiT"] * sC / math.sqrt(sK * sM)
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
