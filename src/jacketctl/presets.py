"""Built-in parameter sets (presets) and TOML configuration overrides.

A preset is a :class:`~jacketctl.platform.Platform` plus the measuring choices a
study needs (simulation length). ``--config FILE`` overrides the preset's values
for the flat keys it names (``w1, w2, xi1, xi2, wT, xiT, mT, KT, CT, phi1, phi2``,
optionally ``floors`` and ``floor_names``).
"""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass, field
from importlib import resources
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
    window_s : (a, b) or None
        Default measuring window (s) for peak-to-peak and ranges; None: the whole run.
    wave : dict
        Settings of the ``wave`` force for this preset: ``source`` (packaged jacket
        file name, or None for the default) and overrides (``cd``, ``cm``,
        ``kinematics``, ...) of :meth:`jacketctl.forces.MorisonWave.from_source`.
    calibration : dict or None
        Provenance of calibrated values (targets, residuals, method), if any.
    """

    name: str
    platform: Platform
    duration_s: float
    mu: float
    description: str
    window_s: tuple[float, float] | None = None
    wave: dict = field(default_factory=dict)
    calibration: dict | None = None

    def window_for(self, duration_s: float | None = None) -> tuple[float, float] | None:
        """Measuring window (s) of a run of ``duration_s`` (s; None: the preset's own length).

        The preset's window scaled with the run length: ``window_s`` covers the same
        fractions of any run as of ``duration_s`` (paper-calibrated, [200, 300] s of 300 s:
        the last third of every run), so a longer run is measured at its end, after the
        start-up transient, and a shorter one keeps its share of settled motion. None when
        the preset has no window (the caller's default applies: the whole run for
        ``simulate``, the last third for ``compare``).
        """
        if self.window_s is None:
            return None
        if duration_s is None or duration_s == self.duration_s:
            return self.window_s
        if not (math.isfinite(duration_s) and duration_s > 0):
            raise ValueError(f"duration must be a finite number > 0 (s), got {duration_s!r}")
        f = duration_s / self.duration_s
        return (self.window_s[0] * f, min(self.window_s[1] * f, duration_s))

    def wave_force(self, platform: Platform | None = None):
        """The preset's Morison wave force (:class:`~jacketctl.forces.MorisonWave`)."""
        from .forces import MorisonWave

        plat = self.platform if platform is None else platform
        settings = dict(self.wave)
        source = settings.pop("source", None)
        path = None if source is None else str(resources.files("jacketctl") / "data" / source)
        return MorisonWave.for_platform(plat, path, **settings)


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


#: Presets stored as TOML in the package (written by ``jacketctl calibrate``).
PRESET_FILES: dict[str, str] = {"paper-calibrated": "preset_paper_calibrated.toml"}


def preset_from_dict(data: dict[str, Any], src: str = "<dict>") -> Preset:
    """A preset from its TOML layout: ``base`` preset + ``[platform]`` flat overrides,
    ``duration_s``, ``window_s``, ``mu``, ``[wave]`` settings, ``[calibration]``."""
    try:
        base = PRESETS[data.get("base", "paper")]
        flat = base.platform.to_flat()
        flat.update(data.get("platform", {}))
        platform = Platform.from_flat(flat)
        window = data.get("window_s")
        return Preset(
            name=str(data["name"]),
            platform=platform,
            duration_s=float(data.get("duration_s", base.duration_s)),
            mu=float(data.get("mu", base.mu)),
            description=str(data.get("description", "")),
            window_s=None if window is None else (float(window[0]), float(window[1])),
            wave=dict(data.get("wave", {})),
            calibration=data.get("calibration"),
        )
    except (KeyError, TypeError, ValueError, IndexError) as e:
        raise ConfigError(f"{src}: not a valid preset file ({e})") from None


def load_preset_file(path: str | Path) -> Preset:
    """Read a preset TOML file (the layout of :func:`preset_from_dict`)."""
    p = Path(path)
    try:
        data = tomllib.loads(p.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise ConfigError(f"preset file not found: {p}") from None
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as e:
        raise ConfigError(f"{p}: cannot read preset ({e})") from None
    return preset_from_dict(data, str(p))


def preset_path(name: str) -> Path:
    """Where the packaged preset file ``name`` lives (it may not exist yet)."""
    return Path(str(resources.files("jacketctl") / "data" / PRESET_FILES[name]))


def available_presets() -> list[str]:
    return sorted(set(PRESETS) | set(PRESET_FILES))


def get_preset(name: str) -> Preset:
    if name in PRESETS:
        return PRESETS[name]
    if name in PRESET_FILES:
        p = preset_path(name)
        if not p.exists():
            raise ConfigError(f"preset {name!r} has not been generated yet: run `jacketctl "
                              "calibrate`")
        return load_preset_file(p)
    raise ConfigError(
        f"unknown preset {name!r} (available: {', '.join(available_presets())})"
    )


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
