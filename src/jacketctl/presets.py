"""Built-in parameter sets (presets) and TOML configuration overrides.

A preset is a :class:`~jacketctl.platform.Platform` plus the measuring choices a
study needs (simulation length). ``--config FILE`` overrides the preset's values
for the flat keys it names (``w1, w2, xi1, xi2, wT, xiT, mT, KT, CT, phi1, phi2``,
optionally ``floors`` and ``floor_names``).
"""

from __future__ import annotations

import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .platform import ParameterError, Platform

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10
    import tomli as tomllib

__all__ = ["Preset", "PRESETS", "get_preset", "load_config", "resolve_platform", "ConfigError"]


class ConfigError(ValueError):
    """A configuration file that is missing, unreadable or not valid."""


@dataclass(frozen=True)
class Preset:
    """A named parameter set.

    Attributes
    ----------
    name : str
    platform : Platform
    duration_s : float
        Default simulation length (s) for ``simulate`` (the measuring choice).
    mu : float
        Bound of the motion-dependent force, eq. (5) (used by the designs).
    description : str
    """

    name: str
    platform: Platform
    duration_s: float
    mu: float
    description: str


# Section 5.1 of the source (spec table "Parameters"). KT is the corrected 1551.5 N/m.
_PAPER = Platform(
    w=(1.818, 10.8683),
    xi=(0.005, 0.005),
    phi=(-0.003445, 0.00344628),
    wT=1.818,
    xiT=0.15,
    mT=469.483,
    KT=1551.5,
    CT=256.0,
)

PRESETS: dict[str, Preset] = {
    "paper": Preset(
        name="paper",
        platform=_PAPER,
        # Our choice (the source gives none): 200 s covers > 50 periods of mode 1
        # (3.46 s) and is long enough that a loop just past its delay margin grows
        # visibly.
        duration_s=200.0,
        mu=0.8,
        description="Zhang, Hu & Tang (2012), Section 5.1: two modes, TMD tuned to mode 1; "
        "one output, the structure at the TMD.",
    ),
}


def get_preset(name: str) -> Preset:
    try:
        return PRESETS[name]
    except KeyError:
        raise ConfigError(
            f"unknown preset {name!r} (available: {', '.join(sorted(PRESETS))})"
        ) from None


def load_config(path: str | Path) -> dict[str, Any]:
    """Read a flat TOML file into a dict (errors are :class:`ConfigError`)."""
    p = Path(path)
    try:
        text = p.read_bytes()
    except FileNotFoundError:
        raise ConfigError(f"config file not found: {p}") from None
    except OSError as e:
        raise ConfigError(f"cannot read config file {p}: {e.strerror}") from None
    try:
        data = tomllib.loads(text.decode("utf-8"))
    except (UnicodeDecodeError, tomllib.TOMLDecodeError) as e:
        raise ConfigError(f"{p}: not valid TOML ({e})") from None
    for k, v in data.items():
        if isinstance(v, dict):
            raise ConfigError(f"{p}: {k}: tables are not allowed, use flat top-level keys")
    return data


def resolve_platform(preset: str = "paper", config: str | Path | None = None) -> Platform:
    """The preset's platform with the config file's keys overriding it."""
    base = get_preset(preset).platform
    if config is None:
        return base
    overrides = load_config(config)
    flat = base.to_flat()
    n = base.n_modes
    for k in overrides:
        if k not in flat and k not in ("floors", "floor_names"):
            if k.startswith(("w", "xi", "phi")) and k[-1:].isdigit():
                raise ParameterError(
                    f"{k}: unknown parameter (preset {preset!r} has {n} modes)"
                )
            raise ParameterError(f"{k}: unknown parameter (known: {', '.join(flat)})")
    flat.update(overrides)
    return Platform.from_flat(flat)
