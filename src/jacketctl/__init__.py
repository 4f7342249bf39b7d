"""jacketctl: active vibration control of offshore jacket platforms with actuator delay.

The public API is small and loaded lazily, so that ``import jacketctl`` (and the
light CLI commands) never pay for numba or cvxpy.
"""

from __future__ import annotations

import importlib
from typing import Any

try:
    from importlib.metadata import PackageNotFoundError, version

    __version__ = version("jacketctl")
except PackageNotFoundError:  # pragma: no cover - running from a source tree
    __version__ = "0.0.0+unknown"

_API = {
    "Platform": "platform",
    "Preset": "presets",
    "PRESETS": "presets",
    "get_preset": "presets",
    "resolve_platform": "presets",
    "NAMED_GAINS": "gains",
    "parse_gain": "gains",
    "delay_margin": "delay",
    "delay_analysis": "delay",
    "characteristic_roots": "delay",
    "simulate": "simulate",
    "simulate_batch": "simulate",
    "measure": "metrics",
    "NoForce": "forces",
    "Harmonic": "forces",
    "MorisonWave": "forces",
    "parse_force": "forces",
    "design_sfc": "synthesis.sfc",
    "design_ddsfc": "synthesis.ddsfc",
    "check_sfc": "synthesis.certificates",
    "check_ddsfc": "synthesis.certificates",
}

__all__ = ["__version__", *_API]


def __getattr__(name: str) -> Any:
    mod = _API.get(name)
    if mod is None:
        raise AttributeError(f"module 'jacketctl' has no attribute {name!r}")
    return getattr(importlib.import_module(f".{mod}", __name__), name)


def __dir__() -> list[str]:
    return sorted(__all__)
