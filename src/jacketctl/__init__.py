"""jacketctl: active vibration control of offshore jacket platforms with actuator delay.

The public API is small and loaded lazily, so that ``import jacketctl`` (and the
light CLI commands) never pay for numba or cvxpy.
"""

from __future__ import annotations

import importlib
from typing import Any

from . import _moved

_moved.install()  # the moved modules' old paths (jacketctl.simulate, ...) as deprecation shims

try:
    from importlib.metadata import PackageNotFoundError, version

    __version__ = version("jacketctl")
except PackageNotFoundError:  # pragma: no cover - running from a source tree
    __version__ = "0.0.0+unknown"

_API = {
    "Platform": "model.platform",
    "Preset": "model.presets",
    "PRESETS": "model.presets",
    "get_preset": "model.presets",
    "resolve_platform": "model.presets",
    "NAMED_GAINS": "io.gains",
    "parse_gain": "io.gains",
    "delay_margin": "analysis.margin",
    "delay_analysis": "analysis.margin",
    "characteristic_roots": "analysis.margin",
    "simulate": "simulation.kernel",
    "simulate_batch": "simulation.kernel",
    "measure": "simulation.metrics",
    "NoForce": "model.forces",
    "Harmonic": "model.forces",
    "MorisonWave": "model.forces",
    "parse_force": "model.forces",
    "design_sfc": "synthesis.sfc",
    "design_ddsfc": "synthesis.ddsfc",
    "check_sfc": "synthesis.certificates",
    "check_ddsfc": "synthesis.certificates",
    "ClosedLoop": "controllers.loop",
    "LoopResult": "controllers.loop",
    "ActuatorLimits": "controllers.base",
    "force_from_spec": "model.presets",
    # the errors a user catches: bad parameters or files, a design that failed, a
    # certificate that contradicts the exact margin
    "ParameterError": "model.platform",
    "ConfigError": "model.presets",
    "DesignError": "synthesis.errors",
    "InfeasibleError": "synthesis.errors",
    "SoundnessError": "synthesis.errors",
}

__all__ = ["__version__", *_API]


def __getattr__(name: str) -> Any:
    mod = _API.get(name)
    if mod is None:
        raise AttributeError(f"module 'jacketctl' has no attribute {name!r}")
    return getattr(importlib.import_module(f".{mod}", __name__), name)


def __dir__() -> list[str]:
    return sorted(__all__)


def _loop_of_design(design: Any, tau: Any, platform: Any) -> Any:
    # ``design.loop(tau)`` of the synthesis layer's designs: the root package is the
    # composition root, so it plugs the upper layer's ClosedLoop into the lower layer's hook
    # (jacketctl.synthesis.designs), resolved on first use like the curated API.
    return __getattr__("ClosedLoop").from_design(design, tau, platform)


importlib.import_module(".synthesis.designs", __name__).register_loop_factory(_loop_of_design)
