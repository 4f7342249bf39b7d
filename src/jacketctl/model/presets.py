"""Built-in parameter sets (presets) and TOML configuration overrides.

A preset is a :class:`~jacketctl.model.platform.Platform` plus the measuring choices a
study needs (simulation length). ``--config FILE`` overrides the preset's values
for the flat keys it names (``w1, w2, xi1, xi2, wT, xiT, mT, KT, CT, phi1, phi2``,
optionally ``floors`` and ``floor_names``).

``--preset`` takes a built-in name or a preset TOML file (:func:`load_preset_file`;
layout and every field in docs/presets.md), such as the one ``jacketctl calibrate``
writes. Relative paths inside a preset file resolve against that file's directory.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

from ..io.tomlfile import read_toml
from .platform import ParameterError, Platform

__all__ = ["Preset", "PRESETS", "get_preset", "load_config", "resolve_platform", "ConfigError",
           "load_preset_file", "preset_from_dict", "is_preset_file", "PRESET_SCHEMA",
           "force_from_spec"]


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
        Settings of the ``wave`` force for this preset: ``source`` (a jacket
        description: an absolute path or a file of the package's data directory; absent:
        the packaged default) and overrides (``cd``, ``cm``,
        ``kinematics``, ...) of :meth:`jacketctl.model.forces.MorisonWave.from_source`.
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

    @property
    def wave_calibrated(self) -> bool:
        """The preset's wave force constants were calibrated (``jacketctl calibrate``
        lists a ``wave.*`` entry under ``[calibration] calibrated``)."""
        cal = self.calibration or {}
        return any(str(c).startswith("wave.") for c in cal.get("calibrated", ()))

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
        """The preset's Morison wave force (:class:`~jacketctl.model.forces.MorisonWave`)."""
        from .forces import MorisonWave

        plat = self.platform if platform is None else platform
        settings = dict(self.wave)
        settings.pop("source", None)
        return MorisonWave.for_platform(plat, self.wave_source(), **settings)

    def wave_source(self) -> str | None:
        """Path of the jacket description the wave force reads (None: the packaged
        default). A relative ``source`` is a file of the package's data directory (a
        preset file's loader has made its own relative paths absolute already)."""
        source = self.wave.get("source")
        if source is None:
            return None
        p = Path(source)
        return str(p if p.is_absolute() else Path(str(resources.files("jacketctl") / "data")) / p)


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

#: The built-in presets, by name (``paper``: the source's Section 5.1); the presets stored
#: as files in the package (``paper-calibrated``) are in :data:`PRESET_FILES`.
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


#: Presets stored as TOML in the package (written by ``jacketctl calibrate --out``).
PRESET_FILES: dict[str, str] = {"paper-calibrated": "preset_paper_calibrated.toml"}

#: The ``schema`` value of a preset file (docs/presets.md).
PRESET_SCHEMA = "jacketctl.preset/1"

_TOP_KEYS = ("schema", "name", "base", "description", "generated_by", "duration_s",
             "window_s", "mu", "platform", "wave", "calibration")
#: ``[wave]`` keys of a preset file: ``source`` (a jacket description TOML) and the
#: overrides of :meth:`jacketctl.model.forces.MorisonWave.from_source` (``phi`` comes from the
#: platform).
WAVE_KEYS = ("source", "height", "depth", "wavelength", "wavenumber", "frequency", "current",
             "rho", "g", "kinematics", "diameter", "cd", "cm", "tmd_elevation",
             "quadrature_points")


def force_from_spec(spec, platform: Platform, preset: Preset | None = None):
    """The force model a ``--force`` spec names, for ``platform`` (N modes).

    Parameters
    ----------
    spec : str, ForceModel or None
        ``None`` or ``"none"``: no force; plain ``"wave"``: the wave force of ``preset``
        (:meth:`Preset.wave_force`, its Morison constants and jacket description; no preset:
        the packaged jacket description, the ``paper`` preset's wave); any other spec string
        as :func:`jacketctl.model.forces.parse_force` reads it (``harmonic:AMP:FREQ:MODE``,
        ``wave:...``, ``sea:...``); a ``ForceModel`` is checked against the N modes and
        returned as is.
    platform : Platform
        The platform the force acts on (its ``phi`` scales the wave force's mode shapes).
    preset : Preset or None
        Where plain ``"wave"`` takes its settings from.

    Returns a :class:`~jacketctl.model.forces.ForceModel`; raises ``ForceError`` (a
    ``ValueError``) with a one-line message for a bad spec.
    """
    from .forces import ForceError, ForceModel, NoForce, parse_force

    if spec is None:
        return NoForce()
    if isinstance(spec, ForceModel):
        spec.validate(platform.n_modes)
        return spec
    if isinstance(spec, str) and spec.strip() == "wave":
        if preset is None:
            preset = PRESETS["paper"]
        try:
            return preset.wave_force(platform)
        except ForceError:
            raise
        except ValueError as e:
            raise ForceError(f"force wave: {e}") from None
    if not isinstance(spec, str):
        raise ForceError(f"force: expected a ForceModel, a spec string or None, got "
                         f"{type(spec).__name__}")
    return parse_force(spec, platform.n_modes)


def is_preset_file(name: str) -> bool:
    """True when ``--preset`` names a file (a path separator, or a ``.toml`` name)."""
    return "/" in name or "\\" in name or name.lower().endswith(".toml")


def _number(src: str, key: str, v: Any, *, positive: bool = False) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise ConfigError(f"{src}: {key}: expected a number, got {v!r}")
    f = float(v)
    if not math.isfinite(f):
        raise ConfigError(f"{src}: {key}: must be a finite number, got {v!r}")
    if positive and f <= 0.0:
        raise ConfigError(f"{src}: {key}: must be > 0, got {f:g}")
    return f


def _table(src: str, data: dict[str, Any], key: str) -> dict[str, Any]:
    v = data.get(key, {})
    if not isinstance(v, dict):
        raise ConfigError(f"{src}: {key}: expected a table [{key}], got {v!r}")
    return dict(v)


def preset_from_dict(data: dict[str, Any], src: str = "<dict>",
                     base_dir: str | Path | None = None, default_name: str = "preset") -> Preset:
    """A preset from its TOML layout (docs/presets.md): ``base`` preset + ``[platform]``
    flat overrides, ``duration_s``, ``window_s``, ``mu``, ``[wave]`` settings,
    ``[calibration]`` provenance.

    ``base_dir``: where a relative ``wave.source`` is looked up (the preset file's
    directory; None: the package's data directory). Every error is a one-line
    :class:`ConfigError` naming ``src`` and the key.
    """
    if not isinstance(data, dict):
        raise ConfigError(f"{src}: expected a TOML table")
    for k in data:
        if k not in _TOP_KEYS:
            raise ConfigError(f"{src}: {k}: unknown key (known: {', '.join(_TOP_KEYS)})")
    schema = data.get("schema", PRESET_SCHEMA)
    if schema != PRESET_SCHEMA:
        raise ConfigError(f"{src}: schema: expected {PRESET_SCHEMA!r}, got {schema!r}")
    for k in ("name", "base", "description", "generated_by"):
        if k in data and not isinstance(data[k], str):
            raise ConfigError(f"{src}: {k}: expected a string, got {data[k]!r}")
    base_name = data.get("base", "paper")
    if base_name == "none":
        base = None
        for k in ("duration_s", "mu"):
            if k not in data:
                raise ConfigError(f"{src}: {k}: missing (required with base = 'none')")
    elif base_name in PRESETS:
        base = PRESETS[base_name]
    else:
        raise ConfigError(f"{src}: base: unknown preset {base_name!r} (built-in: "
                          f"{', '.join(PRESETS)}, or 'none')")
    plat_keys = _table(src, data, "platform")
    names = plat_keys.get("floor_names")
    if names is not None and (not isinstance(names, list)
                              or not all(isinstance(x, str) for x in names)):
        raise ConfigError(f"{src}: platform.floor_names: expected a list of strings, "
                          f"got {names!r}")
    flat = {} if base is None else base.platform.to_flat()
    flat.update(plat_keys)
    try:
        platform = Platform.from_flat(flat)
    except ParameterError as e:
        raise ConfigError(f"{src}: platform.{e}") from None
    duration = (_number(src, "duration_s", data["duration_s"], positive=True)
                if "duration_s" in data else base.duration_s)  # type: ignore[union-attr]
    mu = (_number(src, "mu", data["mu"], positive=True) if "mu" in data
          else base.mu)  # type: ignore[union-attr]
    window = None if base is None else base.window_s
    if "window_s" in data:
        w = data["window_s"]
        if not isinstance(w, list) or len(w) != 2:
            raise ConfigError(f"{src}: window_s: expected [start, end] in s, got {w!r}")
        a, b = (_number(src, "window_s", v) for v in w)
        if not 0.0 <= a < b <= duration:
            raise ConfigError(f"{src}: window_s: need 0 <= start < end <= duration_s "
                              f"({duration:g} s), got [{a:g}, {b:g}]")
        window = (a, b)
    wave = _table(src, data, "wave")
    for k, v in wave.items():
        if k not in WAVE_KEYS:
            raise ConfigError(f"{src}: wave.{k}: unknown key (known: {', '.join(WAVE_KEYS)})")
        if k in ("source", "kinematics"):
            if not isinstance(v, str):
                raise ConfigError(f"{src}: wave.{k}: expected a string, got {v!r}")
        else:
            _number(src, f"wave.{k}", v)
    if "source" in wave:
        sp = Path(wave["source"]).expanduser()
        if not sp.is_absolute():
            root = (Path(str(resources.files("jacketctl") / "data")) if base_dir is None
                    else Path(base_dir))
            sp = root / sp
        if not sp.is_file():
            raise ConfigError(f"{src}: wave.source: jacket description not found: {sp}")
        wave["source"] = str(sp.resolve())
    calibration = data.get("calibration")
    if calibration is not None and not isinstance(calibration, dict):
        raise ConfigError(f"{src}: calibration: expected a table [calibration]")
    preset = Preset(
        name=str(data.get("name", default_name)),
        platform=platform,
        duration_s=duration,
        mu=mu,
        description=str(data.get("description", "")),
        window_s=window,
        wave=wave,
        calibration=calibration,
    )
    if data.get("wave") is not None:
        # Check the wave settings now, so that a typo fails here, naming the file.
        from .forces import ForceError

        try:
            preset.wave_force()
        except (ForceError, ValueError) as e:
            msg = str(e).splitlines()[0] if str(e) else type(e).__name__
            msg = msg[len("wave: "):] if msg.startswith("wave: ") else msg
            for prefix in ("wave.", "jacket."):  # the description's sections
                msg = msg[len(prefix):] if msg.startswith(prefix) else msg
            key = msg.split(":", 1)[0]
            if key == "phi":  # phi comes from the platform: a mode-count mismatch
                msg = (f"the jacket description's mode shapes do not match the platform's "
                       f"{platform.n_modes} modes ({msg})")
            # a value of the [wave] table, else something of the description file
            msg = f"wave.{msg}" if key in WAVE_KEYS else f"wave.source: {msg}"
            raise ConfigError(f"{src}: {msg}") from None
    return preset


def load_preset_file(path: str | Path) -> Preset:
    """Read a preset TOML file (docs/presets.md); relative paths inside it resolve
    against the file's directory. Errors are one-line :class:`ConfigError`."""
    p = Path(path).expanduser()
    data = read_toml(p, ConfigError, "preset file")
    return preset_from_dict(data, str(p), base_dir=p.resolve().parent, default_name=p.stem)


def preset_path(name: str) -> Path:
    """Where the packaged preset file ``name`` lives (read-only: never written to)."""
    return Path(str(resources.files("jacketctl") / "data" / PRESET_FILES[name]))


def available_presets() -> list[str]:
    return sorted(set(PRESETS) | set(PRESET_FILES))


def get_preset(name: str) -> Preset:
    """A built-in preset by name, or a preset file (``is_preset_file``) by path."""
    if is_preset_file(name):
        return load_preset_file(name)
    if name in PRESETS:
        return PRESETS[name]
    if name in PRESET_FILES:
        p = preset_path(name)
        if not p.exists():
            raise ConfigError(f"preset {name!r} is missing from the installation ({p})")
        return load_preset_file(p)
    raise ConfigError(
        f"unknown preset {name!r} (available: {', '.join(available_presets())}, "
        "or a preset file FILE.toml)"
    )


def load_config(path: str | Path) -> dict[str, Any]:
    """Read a flat TOML file into a dict (errors are :class:`ConfigError`)."""
    p = Path(path)
    data = read_toml(p, ConfigError, "config file")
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
