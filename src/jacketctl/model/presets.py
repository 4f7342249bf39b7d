"""Built-in parameter sets (presets) and TOML configuration overrides.

A preset is a :class:`~jacketctl.model.platform.Platform` plus the measuring choices a
study needs (simulation length). ``--config FILE`` overrides the preset's values
for the flat keys it names (``w1, w2, xi1, xi2, wT, xiT, mT, KT, CT, phi1, phi2``,
optionally ``floors`` and ``floor_names``; N modes: ``w<i>, xi<i>, phi<i>`` for mode i, or the
lists ``w = [...]``, ``xi = [...]``, ``phi = [...]`` giving all N; several TMDs: a ``[[tmd]]``
array of tables, ``[[platform.tmd]]`` in a preset file, giving every TMD, or the flat keys
``mT@j, KT@j, CT@j, wT@j, xiT@j, phi<i>@j`` of TMD j >= 2).

``--preset`` takes a built-in name or a preset TOML file (:func:`load_preset_file`;
layout and every field in docs/presets.md), such as the one ``jacketctl calibrate``
writes. Relative paths inside a preset file resolve against that file's directory.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from dataclasses import replace as _replace
from importlib import resources
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import BaseModel, BeforeValidator, ConfigDict, Field, field_validator, model_validator

from ..io.tomlfile import (
    NonNegative,
    Number,
    Positive,
    PositiveCount,
    Section,
    key_error,
    read_toml,
    validate,
)
from .forces import (
    ForceError,
    ForceModel,
    IrregularWave,
    MorisonWave,
    NoForce,
    parse_force,
    wet_model,
)
from .platform import ParameterError, Platform
from .waves import ADDED_MASS, WaveError, description_from_dict, with_overrides

__all__ = ["Preset", "PRESETS", "added_mass_echo", "get_preset", "load_config",
           "resolve_platform", "ConfigError",
           "load_preset_file", "preset_from_dict", "is_preset_file", "PRESET_SCHEMA",
           "force_from_spec", "PresetFileSchema", "OverrideSchema", "WaveSettings",
           "OverrideError", "WAVE_KEYS", "with_preset_jacket", "without_modes_beyond",
           "resolve_preset", "with_added_mass", "PresetWave", "ADDED_MASS",
           "parse_preset_spec", "DESCRIPTION_TABLES"]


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
        ``added_mass`` (``"none"``, absent, or ``"legs"``) is the wet-model option
        (:func:`with_added_mass`).
    calibration : dict or None
        Provenance of calibrated values (targets, residuals, method), if any.
    given_platform : Platform or None
        With ``added_mass = "legs"``: the platform as given (its frequencies dry), of which
        ``platform`` is the wet model (:func:`jacketctl.model.forces.wet_model`); None
        otherwise (``platform`` is as given).
    """

    name: str
    platform: Platform
    duration_s: float
    mu: float
    description: str
    window_s: tuple[float, float] | None = None
    wave: dict = field(default_factory=dict)
    calibration: dict | None = None
    given_platform: Platform | None = None

    @property
    def added_mass(self) -> str:
        """The added-mass option: ``"none"`` (the paper's: the given frequencies are the
        model's) or ``"legs"`` (the given ones are dry; ``platform`` is the wet model)."""
        return str(self.wave.get("added_mass", "none"))

    @property
    def dry_platform(self) -> Platform:
        """The platform as given (before any added mass): ``given_platform`` or ``platform``."""
        return self.platform if self.given_platform is None else self.given_platform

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

    def wave_force(self, platform: Platform | None = None, **overrides):
        """The preset's Morison wave force (:class:`~jacketctl.model.forces.MorisonWave`)
        for ``platform`` (None: the preset's own). With ``added_mass = "legs"`` it is the
        force on the wet modes, and only the preset's own platform has one (its dry modes
        are known): another platform is a :class:`ForceError`. ``overrides`` replace wave
        settings of the preset (``height`` m, ``frequency`` rad/s, ``wavenumber`` 1/m or
        None for the dispersion relation, any key of the ``[wave]`` table)."""
        plat = self.platform if platform is None else platform
        if self.added_mass == "legs":
            if plat != self.platform:
                raise ForceError("wave: added_mass = 'legs': the wave force is defined for the "
                                 "preset's own (wet) platform only; resolve overrides through "
                                 "the preset (presets.resolve_preset)")
            return self.model_force(self._given_wave_force(self.dry_platform, overrides))
        return self._given_wave_force(plat, overrides)

    def _given_wave_force(self, plat: Platform, overrides: dict | None = None) -> MorisonWave:
        """The wave force as the settings give it, its shapes scaled to ``plat.phi``."""
        settings = {**self.wave, **(overrides or {})}
        settings.pop("source", None)
        settings.pop("added_mass", None)
        if settings.pop("description", None) is None:
            return MorisonWave.for_platform(plat, self.wave_source(), **settings)
        base = self.inline_description()
        try:
            wave, jacket = with_overrides(*base, {**settings, "phi": tuple(plat.phi)})
        except WaveError as e:
            raise ForceError(f"wave: {e}") from None
        force = MorisonWave(wave, jacket)
        force.validate(plat.n_modes)
        return PresetWave(force, _inline_spec(force, base))

    def inline_description(self):
        """The (WaveSpec, Jacket) of the preset's inline ``[wave.description]`` tables
        (:func:`jacketctl.model.waves.description_from_dict`); None without them."""
        desc = self.wave.get("description")
        if desc is None:
            return None
        try:
            return description_from_dict(desc, "wave.description")
        except WaveError as e:
            raise ForceError(f"wave: {e}") from None

    def model_force(self, force: ForceModel) -> ForceModel:
        """``force``, built for the platform as given (``dry_platform``), as the model's
        force: unchanged with ``added_mass = "none"``; with ``"legs"`` a Morison force
        (regular or a sea's base) is projected on the wet modes
        (:func:`jacketctl.model.forces.wet_model`; its shapes rescaled to the given
        ``phi`` first). Harmonic and no forces act on the model's modes as they are."""
        if self.added_mass != "legs":
            return force
        if isinstance(force, IrregularWave):
            base = self.model_force(force.base)
            return force if base is force.base else IrregularWave(force.sea, base)
        if not isinstance(force, MorisonWave) or getattr(force, "wet", False):
            return force
        given = self.dry_platform
        try:
            spec = force.spec
        except ForceError:
            spec = "wave"
        if tuple(force.jacket.phi) != tuple(given.phi):
            force = MorisonWave(force.wave, _replace(force.jacket, phi=tuple(given.phi)),
                                source=force.source)
        _, wet = wet_model(given, force)
        return PresetWave(wet, f"{spec}:added_mass=legs", wet=True)

    def wave_source(self) -> str | None:
        """Path of the jacket description the wave force reads (None: the packaged
        default). A relative ``source`` is a file of the package's data directory (a
        preset file's loader has made its own relative paths absolute already)."""
        source = self.wave.get("source")
        if source is None:
            return None
        p = Path(source)
        return str(p if p.is_absolute() else Path(str(resources.files("jacketctl") / "data")) / p)


class PresetWave(MorisonWave):
    """A preset's Morison force whose jacket is not a source file as it is: the wet modes of
    ``added_mass = "legs"``, or an inline ``[wave.description]``. The same force, with a
    :attr:`spec` that names it as given (``wave:FILE:...:added_mass=legs``; inline:
    ``wave[:key=value...]`` relative to the inline description).
    :func:`force_from_spec` reads it back with that preset (the wet modes need the preset's
    dry platform, the inline description its tables);
    :func:`jacketctl.model.forces.parse_force` alone does not."""

    def __init__(self, force: MorisonWave, spec: str, *, wet: bool = False) -> None:
        super().__init__(force.wave, force.jacket, source=force.source)
        self._spec = spec
        #: the force is on the wet modes already (added mass applied)
        self.wet = wet

    @property
    def spec(self) -> str:
        return self._spec

    def __repr__(self) -> str:
        return f"PresetWave({self._spec!r})"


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
PRESET_FILES: dict[str, str] = {"paper-calibrated": "preset_paper_calibrated.toml",
                                # two TMDs on four modes, the worked example of docs/mimo.md
                                "four-modes-two-tmds": "preset_four_modes_two_tmds.toml"}

#: The ``schema`` value of a preset file (docs/presets.md).
PRESET_SCHEMA = "jacketctl.preset/1"


def force_from_spec(spec, platform: Platform, preset: Preset | None = None):
    """The force model a ``--force`` spec names, for ``platform`` (N modes).

    Parameters
    ----------
    spec : str, ForceModel or None
        ``None`` or ``"none"``: no force; plain ``"wave"``: the wave force of ``preset``
        (:meth:`Preset.wave_force`, its Morison constants and jacket description; no preset:
        the packaged jacket description, the ``paper`` preset's wave); any other spec string
        as :func:`jacketctl.model.forces.parse_force` reads it (``harmonic:AMP:FREQ:MODE``,
        ``wave:...``, ``sea:...``; these take the preset's jacket description when they
        name no FILE, :func:`with_preset_jacket`); a ``ForceModel`` is checked against the N
        modes and
        returned as is.
    platform : Platform
        The platform the force acts on (its ``phi`` scales the wave force's mode shapes).
    preset : Preset or None
        Where plain ``"wave"`` takes its settings from.

    With a preset of ``added_mass = "legs"`` (``platform`` its wet one) a ``wave`` or
    ``sea`` spec names the force as given and it is projected on the wet modes
    (:meth:`Preset.model_force`); a trailing ``added_mass=legs`` field (as
    :attr:`PresetWave.spec` writes it) is accepted, and refused with any other preset.

    Returns a :class:`~jacketctl.model.forces.ForceModel`; raises ``ForceError`` (a
    ``ValueError``) with a one-line message for a bad spec.
    """
    if spec is None:
        return NoForce()
    if isinstance(spec, ForceModel):
        spec.validate(platform.n_modes)
        return spec
    if not isinstance(spec, str):
        raise ForceError(f"force: expected a ForceModel, a spec string or None, got "
                         f"{type(spec).__name__}")
    spec = _without_added_mass_field(spec, preset)
    if spec.strip() == "wave":
        if preset is None:
            preset = PRESETS["paper"]
        try:
            return preset.wave_force(platform)
        except ForceError:
            raise
        except ValueError as e:
            raise ForceError(f"force wave: {e}") from None
    force = parse_preset_spec(spec, platform.n_modes, preset)
    if preset is not None and preset.added_mass == "legs":
        if platform != preset.platform:
            raise ForceError(f"force {spec!r}: added_mass = 'legs': the force is defined for "
                             "the preset's own (wet) platform only")
        force = preset.model_force(force)
    return force


def _without_added_mass_field(spec: str, preset: Preset | None) -> str:
    """``spec`` without an ``added_mass=VALUE`` field, which must state the preset's option."""
    parts = spec.strip().split(":")
    keep = [p for p in parts if p.partition("=")[0].strip() != "added_mass"]
    if len(keep) == len(parts):
        return spec
    given = {p.partition("=")[2].strip() for p in parts if p not in keep}
    mine = "none" if preset is None else preset.added_mass
    if given != {mine}:
        raise ForceError(f"force {spec!r}: added_mass={'/'.join(sorted(given))} does not match "
                         f"the preset's added_mass = {mine!r} (--added-mass, or the preset "
                         "file's [wave] added_mass)")
    return ":".join(keep)


def parse_preset_spec(spec: str, n_modes: int, preset: Preset | None) -> ForceModel:
    """The force a ``--force`` spec string names as given (before any added mass), a
    ``wave``/``sea`` spec naming no FILE taking the preset's jacket description: its
    ``[wave] source`` file (:func:`with_preset_jacket`) or its inline ``[wave.description]``
    (then a Morison force is a :class:`PresetWave` whose spec, relative to that description,
    :func:`force_from_spec` reads back with the preset)."""
    inline = None if preset is None else preset.inline_description()
    if inline is None:
        return parse_force(with_preset_jacket(spec, preset), n_modes)
    force = parse_force(spec, n_modes, description=inline)
    if isinstance(force, IrregularWave) and force.base.source is None:
        return IrregularWave(force.sea, PresetWave(force.base, _inline_spec(force.base, inline)))
    if isinstance(force, MorisonWave) and force.source is None:
        return PresetWave(force, _inline_spec(force, inline))
    return force


#: What the spec of a force on an inline description spells out (the [wave] keys a spec takes).
_SPEC_KEYS = ("height", "depth", "wavenumber", "frequency", "current", "rho", "g", "kinematics",
              "diameter", "cd", "cm", "tmd_elevation", "quadrature_points", "phi",
              "kinematics_above_swl")


def _inline_spec(force: MorisonWave, base) -> str:
    """``wave[:key=value...]``: the values of ``force`` that differ from the inline
    description ``base`` = (WaveSpec, Jacket), floats by ``repr`` (round-trips exactly)."""
    fields_ = ["wave"]
    for key in _SPEC_KEYS:
        mine, ref = (getattr(o if hasattr(o, key) else j, key)
                     for o, j in ((force.wave, force.jacket), base))
        if mine == ref:
            continue
        if mine is None:
            text = "none"
        elif key == "phi":
            text = ",".join(repr(float(p)) for p in mine)
        elif isinstance(mine, float):
            text = repr(mine)
        else:
            text = str(mine)
        fields_.append(f"{key}={text}")
    return ":".join(fields_)


def with_preset_jacket(spec: str, preset: Preset | None) -> str:
    """``spec`` with the preset's jacket description (``[wave] source``) as its FILE when a
    ``wave:...`` or ``sea:...`` spec names none: an N-mode preset's seas load its own N mode
    shapes, not the packaged 2-mode jacket. Unchanged otherwise."""
    source = None if preset is None else preset.wave_source()
    parts = spec.strip().split(":")
    kind = parts[0].strip()
    if source is None or kind not in ("wave", "sea") or (kind == "wave" and len(parts) == 1):
        return spec
    head = 2 if kind == "sea" else 1  # sea:SPECTRUM:..., wave:...
    if len(parts) < head or any("=" not in p for p in parts[head:]):
        return spec  # a FILE is named (or the spec is malformed: parse_force says so)
    return ":".join([*parts[:head], source, *parts[head:]])


def is_preset_file(name: str) -> bool:
    """True when ``--preset`` names a file (a path separator, or a ``.toml`` name)."""
    return "/" in name or "\\" in name or name.lower().endswith(".toml")


_MODE_KEY = re.compile(r"(w|xi|phi)[1-9][0-9]*")
_MODE_KEYS_HELP = "w<i>, xi<i>, phi<i> for mode i"
_MODE_LISTS = ("w", "xi", "phi")
#: flat keys of TMD j >= 2 (``mT@2``, ``phi1@2``): group 1 the key, group 2 j
_TMD_KEY = re.compile(r"(wT|xiT|mT|KT|CT|phi[1-9][0-9]*)@([2-9]|[1-9][0-9]+)")
_TMD_SCALARS = ("wT", "xiT", "mT", "KT", "CT")


class TmdSchema(Section):
    """One TMD of a ``[[tmd]]`` array (``[[platform.tmd]]`` in a preset file), SI units: its
    mass, attachment mode-shape values and either the stiffness/damping (``KT``, ``CT``) or
    the frequency/damping ratio (``wT``, ``xiT``), or both (then kept as given, like the
    single-TMD keys). A missing pair member is the consistent value: KT = mT wT^2,
    CT = 2 xiT wT mT, wT = sqrt(KT / mT), xiT = CT / (2 wT mT)."""

    mT: Positive = Field(description="TMD mass, kg (> 0)")
    phi: list[Number] = Field(
        description="mode-shape values at this TMD's attachment, one per mode, eq. (1), -")
    wT: Positive | None = Field(None, description="TMD natural frequency, rad/s (> 0); "
                                "default sqrt(KT / mT)")
    xiT: NonNegative | None = Field(None, description="TMD damping ratio, - (>= 0); default "
                                    "CT / (2 wT mT)")
    KT: Positive | None = Field(None, description="TMD stiffness as it enters the structure "
                                "rows of eq. (1), N/m (> 0); default mT wT^2")
    CT: NonNegative | None = Field(None, description="TMD damping as it enters the structure "
                                   "rows of eq. (1), N s/m (>= 0); default 2 xiT wT mT")

    @model_validator(mode="after")
    def _complete(self) -> TmdSchema:
        if self.wT is None and self.KT is None:
            raise key_error("wT", "missing (give wT, KT or both)")
        if self.xiT is None and self.CT is None:
            raise key_error("xiT", "missing (give xiT, CT or both)")
        if not self.phi:
            raise key_error("phi", "expected at least one value (one per mode)")
        return self

    def values(self) -> dict[str, Any]:
        """``wT, xiT, mT, KT, CT, phi`` with the missing ones made consistent."""
        mT = self.mT
        wT = math.sqrt(self.KT / mT) if self.wT is None else self.wT
        KT = mT * wT**2 if self.KT is None else self.KT
        xiT = self.CT / (2.0 * wT * mT) if self.xiT is None else self.xiT
        CT = 2.0 * xiT * wT * mT if self.CT is None else self.CT
        return {"wT": wT, "xiT": xiT, "mT": mT, "KT": KT, "CT": CT, "phi": list(self.phi)}


class OverrideError(ConfigError, ParameterError):
    """A value of a ``--config`` file (or a preset's ``[platform]``) that the schema refuses:
    both a bad configuration file and a bad parameter."""


class OverrideSchema(BaseModel):
    """A flat platform override: the ``--config FILE`` layout and a preset file's
    ``[platform]`` table (SI units). Per mode i: ``w<i>`` (rad/s, > 0), ``xi<i>`` (-, >= 0),
    ``phi<i>`` (-, finite); N, the number of modes, is the largest i with ``w<i>``. Every key
    is optional: what is not given keeps the preset's value. No tables; unknown keys are
    errors. Physical admissibility (docs/presets.md, "Admissible range") is checked when the
    platform is built."""

    model_config = ConfigDict(
        extra="allow", frozen=True,
        json_schema_extra={"patternProperties": {
            "^w[1-9][0-9]*$": {"type": "number", "exclusiveMinimum": 0,
                               "description": "natural frequency of mode i, rad/s"},
            "^xi[1-9][0-9]*$": {"type": "number", "minimum": 0,
                                "description": "damping ratio of mode i, -"},
            "^phi[1-9][0-9]*$": {"type": "number",
                                 "description": "mode-i shape value at the TMD, eq. (1), -"},
            "^(wT|xiT|mT|KT|CT|phi[1-9][0-9]*)@([2-9]|[1-9][0-9]+)$": {
                "type": "number",
                "description": "the key (wT, xiT, mT, KT, CT, phi<i>) of TMD j >= 2, as "
                "Platform.to_flat spells it; SI units and bounds as TMD 1's"},
        }})
    #: the per-mode keys ``w<i>``, ``xi<i>``, ``phi<i>`` (finite numbers)
    __pydantic_extra__: dict[str, Number] = Field(init=False)

    w: list[Positive] | None = Field(
        None, description="N-mode form: the natural frequencies of all N modes, rad/s (> 0); N = "
        "its length, replacing the base's modes (then xi and phi, as lists "
        "or w<i> keys, are needed for every mode)")
    xi: list[NonNegative] | None = Field(
        None, description="N-mode form: the damping ratios of all N modes, - (>= 0)")
    phi: list[Number] | None = Field(
        None, description="N-mode form: the mode-shape values at the TMD attachment of all N "
        "modes, eq. (1), -")
    wT: Positive | None = Field(None, description="TMD natural frequency, rad/s (> 0)")
    xiT: NonNegative | None = Field(None, description="TMD damping ratio, - (>= 0)")
    mT: Positive | None = Field(None, description="TMD mass, kg (> 0)")
    KT: Positive | None = Field(
        None, description="TMD stiffness as it enters the structure rows of eq. (1), N/m (> 0)")
    CT: NonNegative | None = Field(
        None, description="TMD damping as it enters the structure rows of eq. (1), N s/m (>= 0)")
    floors: list[list[Number]] | None = Field(
        None, description="output map, one row of N values per floor: floor j's displacement "
        "(m) is sum_i floors[j][i] z_i; default: one output, the structure at the TMD (phi)")
    floor_names: list[str] | None = Field(
        None, description="output names, one per row of floors")
    tmd: list[TmdSchema] | None = Field(
        None, description="several TMDs: one table per TMD ([[tmd]], in a preset file "
        "[[platform.tmd]]), in state order, giving every TMD of the platform (m = its "
        "length, replacing the base's TMDs); not with the single-TMD keys wT, xiT, mT, KT, "
        "CT, phi")
    added_mass: Literal["none", "legs"] | None = Field(
        None, description="--config only (a preset file sets it in [wave]): \"none\" (the "
        "given frequencies are the model's) or \"legs\" (they are dry; the submerged legs' "
        "added mass Ca = Cm - 1 lowers them); default: the preset's")

    @model_validator(mode="before")
    @classmethod
    def _flat_keys(cls, data: Any) -> Any:
        if isinstance(data, dict):
            for k, v in data.items():
                if isinstance(v, dict):
                    raise key_error(k, "tables are not allowed, use flat top-level keys")
                if (k not in cls.model_fields and not _MODE_KEY.fullmatch(str(k))
                        and not _TMD_KEY.fullmatch(str(k))):
                    known = ", ".join(f for f in cls.model_fields
                                      if f not in _MODE_LISTS and f not in ("added_mass",
                                                                            "tmd"))
                    raise key_error(k, f"unknown key (known: {known}, {_MODE_KEYS_HELP}); "
                                    "all N modes at once: lists w, xi, phi; several TMDs: "
                                    "[[tmd]] tables or wT@j, ..., phi<i>@j")
        return data

    @model_validator(mode="after")
    def _mode_values(self) -> OverrideSchema:
        for k, v in (self.__pydantic_extra__ or {}).items():
            if k.startswith("w") and v <= 0.0:
                raise key_error(k, f"must be > 0, got {v:g}")
            if k.startswith("xi") and v < 0.0:
                raise key_error(k, f"must be >= 0, got {v:g}")
            if k.startswith(("mT@", "KT@")) and v <= 0.0:
                raise key_error(k, f"must be > 0, got {v:g}")
            if k.startswith("CT@") and v < 0.0:
                raise key_error(k, f"must be >= 0, got {v:g}")
        return self

    @model_validator(mode="after")
    def _tmds(self) -> OverrideSchema:
        if self.tmd is None:
            return self
        if not self.tmd:
            raise key_error("tmd", "expected at least one TMD table")
        single = [k for k in (*_TMD_SCALARS, "phi") if getattr(self, k) is not None]
        single += [k for k in (self.__pydantic_extra__ or {})
                   if k.startswith("phi") or _TMD_KEY.fullmatch(k)]
        if single:
            raise key_error(single[0], "given twice: with a [[tmd]] array every TMD is "
                            "given there (drop the single-TMD keys)")
        n = len(self.w) if self.w is not None else len(self.tmd[0].phi)
        for k, t in enumerate(self.tmd):
            if len(t.phi) != n:
                raise key_error(f"tmd[{k}].phi", f"expected {n} values (one per mode"
                                f"{', as w' if self.w is not None else ', as tmd[0]'}), "
                                f"got {len(t.phi)}")
        return self

    @model_validator(mode="after")
    def _lists(self) -> OverrideSchema:
        n = None if self.w is None else len(self.w)
        for name in ("w", "xi", "phi"):
            vec = getattr(self, name)
            if vec is None:
                continue
            if not vec:
                raise key_error(name, "expected at least one value (one per mode)")
            if n is not None and len(vec) != n:
                raise key_error(name, f"expected {n} values (one per mode, as w), got "
                                f"{len(vec)}")
            for i in range(len(vec)):
                if f"{name}{i + 1}" in (self.__pydantic_extra__ or {}):
                    raise key_error(f"{name}{i + 1}", f"given twice (also as {name} = [...])")
        return self

    @property
    def n_modes(self) -> int | None:
        """N when the list form ``w = [...]`` gives every mode (None: key by key)."""
        return None if self.w is None else len(self.w)

    @property
    def n_tmds(self) -> int | None:
        """m when the ``[[tmd]]`` array gives every TMD (None: the base's TMDs)."""
        return None if self.tmd is None else len(self.tmd)

    def tmd_flat(self) -> dict[str, Any]:
        """The ``[[tmd]]`` array in :meth:`Platform.from_flat`'s spelling (TMD 1 ``wT, ...,
        phi<i>``, TMD j >= 2 ``wT@j, ..., phi<i>@j``); empty without it."""
        out: dict[str, Any] = {}
        for t, tmd in enumerate(self.tmd or ()):
            s = "" if t == 0 else f"@{t + 1}"
            vals = tmd.values()
            for k in _TMD_SCALARS:
                out[k + s] = vals[k]
            for i, v in enumerate(vals["phi"]):
                out[f"phi{i + 1}{s}"] = v
        return out

    def flat(self) -> dict[str, Any]:
        """The keys given, in :meth:`Platform.from_flat`'s spelling (the list form
        ``w = [...]`` spelled out as ``w1, w2, ...``, the ``[[tmd]]`` array as
        :meth:`tmd_flat`)."""
        out = self.model_dump(exclude_none=True)
        out.pop("added_mass", None)  # a model option, not a platform value
        out.pop("tmd", None)
        for name in ("w", "xi", "phi"):
            for i, v in enumerate(out.pop(name, ())):
                out[f"{name}{i + 1}"] = v
        out.update(self.tmd_flat())
        return out


class WaveSettings(Section):
    """A preset file's ``[wave]`` table: the Morison wave force of ``--force wave``
    (:meth:`jacketctl.model.forces.MorisonWave.from_source`); SI units; what is not given
    comes from the jacket description. The mode shapes' scale at the TMD comes from the
    platform's ``phi``."""

    source: str | None = Field(
        None, description="jacket/wave description TOML (path), relative to the preset file; "
        "default: the packaged jacket_paper.toml. Its [[modes]] must number N")
    description: dict[str, Any] | None = Field(
        None, description="the jacket/wave description inline instead of a source file: the "
        "same tables as such a file ([wave.description.wave], [wave.description.jacket], "
        "[[wave.description.modes]], [[wave.description.floors]], uncalibrated), read by "
        "jacketctl.model.waves.description_from_dict; not with source")
    kinematics: Literal["engineering", "potential"] | None = Field(
        None, description="form of the velocity amplitude U(s) (module jacketctl.model.waves)")
    height: Positive | None = Field(None, description="wave height H, m (> 0)")
    depth: Positive | None = Field(None, description="water depth h, m (> 0)")
    wavelength: Positive | None = Field(
        None, description="wavelength, m (> 0; sets k = 2 pi / wavelength)")
    wavenumber: Positive | None = Field(None, description="wave number k, 1/m (> 0)")
    frequency: Positive | None = Field(None, description="wave frequency w, rad/s (> 0)")
    current: Number | None = Field(None, description="uniform current U_ow, m/s")
    rho: Positive | None = Field(None, description="water density, kg/m^3 (> 0)")
    g: Positive | None = Field(None, description="gravity, m/s^2 (> 0)")
    diameter: Positive | None = Field(None, description="effective leg diameter D, m (> 0)")
    cd: NonNegative | None = Field(None, description="Morison drag coefficient, - (>= 0)")
    cm: NonNegative | None = Field(None, description="Morison inertia coefficient, - (>= 0)")
    tmd_elevation: Positive | None = Field(
        None, description="height of the TMD above the seabed, m (> 0; mode shapes are "
        "scaled to phi there)")
    quadrature_points: PositiveCount | Literal["auto"] | None = Field(
        None, description="Gauss-Legendre nodes over the depth (>= 1), or \"auto\": the "
        "count is chosen from the shortest wave component's decay length 1/(2 k_max), m")
    kinematics_above_swl: Literal["none", "wheeler", "extrapolation"] | None = Field(
        None, description="load above the still-water level: \"none\" (default: legs wetted "
        "to the mean level), \"wheeler\" (stretching to the instantaneous surface) or "
        "\"extrapolation\" (kinematics at the mean level held up to the surface); the last "
        "two are simulated (compiled surface force), the spectral method refuses them")
    added_mass: Literal["none", "legs"] | None = Field(
        None, description="\"none\" (default, the paper's: the given modal frequencies are "
        "the model's) or \"legs\" (they are dry: the submerged legs' added mass, Ca = Cm - "
        "1 of this force, is projected on the modes and lowers them; needs Cm >= 1)")


def _start_end(v: Any) -> Any:
    if not isinstance(v, (list, tuple)) or len(v) != 2:
        raise ValueError(f"expected [start, end] in s, got {v!r}")
    return v


class PresetFileSchema(Section):
    """A preset file (``jacketctl.preset/1``, docs/presets.md): a base preset, platform
    overrides, the measuring choices, the wave force's settings and calibration provenance.
    SI units. Unknown keys are errors at every level except ``[calibration]``."""

    schema_: Literal[PRESET_SCHEMA] = Field(  # type: ignore[valid-type]
        PRESET_SCHEMA, alias="schema", description="file format and version")
    name: str | None = Field(
        None, description="shown in outputs (\"preset\" in JSON); default: the file's stem")
    base: str = Field(
        "paper", description="built-in preset the file starts from: its platform, duration_s, "
        "mu, window_s apply unless the file gives them; \"none\": start from nothing (then "
        "[platform] must be complete and duration_s, mu are required)")
    description: str | None = Field(None, description="one line for humans")
    generated_by: str | None = Field(
        None, description="provenance, e.g. \"jacketctl 0.1.0 calibrate\"; not interpreted")
    duration_s: Positive | None = Field(
        None, description="default run length, s (> 0); required with base = \"none\"")
    window_s: Annotated[tuple[Number, Number], BeforeValidator(_start_end)] | None = Field(
        None, description="default measuring window [start, end], s, with 0 <= start < end "
        "<= duration_s; default: the base's (none: the whole run)")
    mu: Positive | None = Field(
        None, description="bound of the motion-dependent force, eq. (5), - (> 0); required "
        "with base = \"none\"")
    platform: OverrideSchema = Field(
        default_factory=OverrideSchema,
        description="platform values overriding the base's key by key (the --config keys)")
    wave: WaveSettings | None = Field(None, description="the wave force's settings")
    calibration: dict[str, Any] | None = Field(
        None, description="provenance of calibrated values; free form, not interpreted")

    @field_validator("base")
    @classmethod
    def _known_base(cls, v: str) -> str:
        if v != "none" and v not in PRESETS:
            raise ValueError(f"unknown preset {v!r} (built-in: {', '.join(PRESETS)}, or "
                             "'none')")
        return v

    @model_validator(mode="after")
    def _complete(self) -> PresetFileSchema:
        base = None if self.base == "none" else PRESETS[self.base]
        if base is None:
            for k in ("duration_s", "mu"):
                if getattr(self, k) is None:
                    raise key_error(k, "missing (required with base = 'none')")
        duration = self.duration_s if self.duration_s is not None else base.duration_s
        if self.window_s is not None:
            a, b = self.window_s
            if not 0.0 <= a < b <= duration:
                raise key_error("window_s", f"need 0 <= start < end <= duration_s "
                                f"({duration:g} s), got [{a:g}, {b:g}]")
        return self


#: ``[wave]`` keys of a preset file: ``source`` (a jacket description TOML) and the
#: overrides of :meth:`jacketctl.model.forces.MorisonWave.from_source` (``phi`` comes from the
#: platform).
WAVE_KEYS = tuple(WaveSettings.model_fields)


def preset_from_dict(data: dict[str, Any], src: str = "<dict>",
                     base_dir: str | Path | None = None, default_name: str = "preset") -> Preset:
    """A preset from its TOML layout (docs/presets.md, :class:`PresetFileSchema`): ``base``
    preset + ``[platform]`` flat overrides, ``duration_s``, ``window_s``, ``mu``, ``[wave]``
    settings, ``[calibration]`` provenance.

    ``base_dir``: where a relative ``wave.source`` is looked up (the preset file's
    directory; None: the package's data directory). Every error is a one-line
    :class:`ConfigError` naming ``src`` and the key.
    """
    doc = validate(PresetFileSchema, data, src, ConfigError)
    base = None if doc.base == "none" else PRESETS[doc.base]
    flat = {} if base is None else base.platform.to_flat()
    flat = without_modes_beyond(flat, doc.platform.n_modes, doc.platform.n_tmds)
    flat.update(doc.platform.flat())
    try:
        platform = Platform.from_flat(flat)
    except ParameterError as e:
        raise ConfigError(f"{src}: platform.{e}") from None
    duration = doc.duration_s if doc.duration_s is not None else base.duration_s  # type: ignore[union-attr]
    mu = doc.mu if doc.mu is not None else base.mu  # type: ignore[union-attr]
    window = doc.window_s if doc.window_s is not None else (
        None if base is None else base.window_s)
    wave = {} if doc.wave is None else doc.wave.model_dump(exclude_none=True)
    if "source" in wave:
        sp = Path(wave["source"]).expanduser()
        if not sp.is_absolute():
            root = (Path(str(resources.files("jacketctl") / "data")) if base_dir is None
                    else Path(base_dir))
            sp = root / sp
        if not sp.is_file():
            raise ConfigError(f"{src}: wave.source: jacket description not found: {sp}")
        wave["source"] = str(sp.resolve())
    if "description" in wave:
        if "source" in wave:
            raise ConfigError(f"{src}: wave.description: give the jacket description as a "
                              "file (wave.source) or inline (wave.description), not both")
        _check_description(wave["description"], src)
    preset = Preset(
        name=doc.name if doc.name is not None else default_name,
        platform=platform,
        duration_s=duration,
        mu=mu,
        description=doc.description or "",
        window_s=None if window is None else (float(window[0]), float(window[1])),
        wave=wave,
        calibration=None if doc.calibration is None else dict(doc.calibration),
    )
    if doc.platform.added_mass is not None:
        raise ConfigError(f"{src}: platform.added_mass: not a platform value; set it in the "
                          f"[wave] table (added_mass = {doc.platform.added_mass!r})")
    if doc.wave is not None:
        # Check the wave settings now, so that a typo fails here, naming the file (the
        # force as given: the added mass, if any, is checked next).
        try:
            preset._given_wave_force(preset.platform)
        except (ForceError, ValueError) as e:
            msg = str(e).splitlines()[0] if str(e) else type(e).__name__
            msg = msg[len("wave: "):] if msg.startswith("wave: ") else msg
            for prefix in ("wave.", "jacket."):  # the description's sections
                msg = msg[len(prefix):] if msg.startswith(prefix) else msg
            key = msg.split(":", 1)[0]
            if key == "phi":  # phi comes from the platform: a mode-count mismatch
                msg = (f"the jacket description's mode shapes do not match the platform's "
                       f"{platform.n_modes} modes ({msg})")
            # a value of the [wave] table, else something of the description (file or inline)
            where = "wave.description" if "description" in wave else "wave.source"
            msg = f"wave.{msg}" if key in WAVE_KEYS else f"{where}: {msg}"
            raise ConfigError(f"{src}: {msg}") from None
        if preset.added_mass == "legs":  # the platform as given is dry: the model is wet
            try:
                preset = with_added_mass(preset, "legs")
            except (ForceError, ValueError) as e:
                raise ConfigError(f"{src}: wave.added_mass: {str(e).splitlines()[0]}") from None
    return preset


#: Top-level entries of a jacket description (``data/jacket_paper.toml``'s layout), inline
#: in a preset as ``[wave.description]``: anything else there is a typo.
DESCRIPTION_TABLES = ("schema", "wave", "jacket", "modes", "floors", "uncalibrated")


def _check_description(desc: dict[str, Any], src: str) -> None:
    """An inline ``[wave.description]``, checked by the one reader of descriptions
    (:func:`jacketctl.model.waves.description_from_dict`); one-line :class:`ConfigError`."""
    for k in desc:
        if k not in DESCRIPTION_TABLES:
            raise ConfigError(f"{src}: wave.description.{k}: unknown key (known: "
                              f"{', '.join(DESCRIPTION_TABLES)})")
    try:
        description_from_dict(desc, "wave.description")
    except WaveError as e:
        msg = str(e).splitlines()[0]
        if not msg.startswith("wave.description"):
            msg = f"wave.description.{msg}"
        raise ConfigError(f"{src}: {msg}") from None
    except (TypeError, KeyError, AttributeError) as e:  # e.g. a table where a list belongs
        raise ConfigError(f"{src}: wave.description: not the layout of a jacket "
                          f"description ({type(e).__name__}: {e})") from None


def without_modes_beyond(flat: dict[str, Any], n_modes: int | None,
                         n_tmds: int | None = None) -> dict[str, Any]:
    """``flat`` without the per-mode keys of modes above ``n_modes`` (and without an output
    map of another size): the list form ``w = [...]`` of an override gives every mode, so
    the base's other modes go. Likewise ``n_tmds`` (a ``[[tmd]]`` array gives every TMD):
    without the keys ``...@j`` of TMDs j above it. None: that part unchanged."""
    if n_modes is None and n_tmds is None:
        return flat
    out = {}
    for k, v in flat.items():
        head, _, j = k.partition("@")
        if n_tmds is not None and j and _TMD_KEY.fullmatch(k) and int(j) > n_tmds:
            continue
        m = _MODE_KEY.fullmatch(head)
        if n_modes is not None and m and int(head[len(m.group(1)):]) > n_modes:
            continue
        out[k] = v
    if n_modes is None:
        return out
    if "floors" in out and any(len(r) != n_modes for r in out["floors"]):
        out.pop("floors")
        out.pop("floor_names", None)
    return out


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


def get_preset(name: str | Preset) -> Preset:
    """A built-in preset by name, or a preset file (``is_preset_file``) by path (a
    :class:`Preset` is returned as it is)."""
    if isinstance(name, Preset):
        return name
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
    """Read a flat TOML override file (:class:`OverrideSchema`) into a dict: the keys it
    gives, numbers as float. A value the schema refuses raises :class:`OverrideError` (a
    :class:`ConfigError` and a ``ParameterError``), a missing or invalid file
    :class:`ConfigError`; one line naming the file and the key."""
    p = Path(path)
    data = read_toml(p, ConfigError, "config file")
    return validate(OverrideSchema, data, str(p), OverrideError).flat()


def resolve_platform(preset: str | Preset = "paper", config: str | Path | None = None,
                     added_mass: str | None = None) -> Platform:
    """The preset's platform with the config file's keys overriding it: the model's
    platform, the wet one with ``added_mass = "legs"`` (:func:`resolve_preset`)."""
    return resolve_preset(preset, config, added_mass).platform


def added_mass_echo(preset: Preset | None, platform: Platform | None = None) -> dict[str, Any]:
    """The ``added_mass`` key of every command's JSON: ``{"added_mass": {"option",
    "w_rad_s", "given_w_rad_s"}}``, the option and the model's modal frequencies (rad/s)
    beside the given ones (equal with ``"none"``); without a preset, ``platform`` as given
    (option None)."""
    if preset is None:
        if platform is None:
            raise ValueError("added_mass_echo: needs a preset or a platform")
        return {"added_mass": {"option": None, "w_rad_s": list(platform.w),
                               "given_w_rad_s": list(platform.w)}}
    return {"added_mass": {"option": preset.added_mass, "w_rad_s": list(preset.platform.w),
                           "given_w_rad_s": list(preset.dry_platform.w)}}


def resolve_preset(preset: str | Preset = "paper", config: str | Path | None = None,
                   added_mass: str | None = None) -> Preset:
    """The preset as the commands use it: the ``--config`` file's keys override the
    platform as given (dry, with added mass), then the added-mass option applies
    (``added_mass``: ``"none"``, ``"legs"``, or None for the preset's own,
    :func:`with_added_mass`). Its ``platform`` is the model's, and its ``wave_force()``
    the force on that platform's modes: the one place where every command gets both."""
    pre = get_preset(preset)
    given, from_config = pre.dry_platform, None
    if config is not None:
        given, from_config = _with_config(given, config,
                                          pre.name if isinstance(preset, Preset) else preset)
    choice = added_mass or from_config or pre.added_mass
    if given is not pre.dry_platform or choice != pre.added_mass:
        pre = _replace(pre, platform=given, given_platform=None,
                       wave={k: v for k, v in pre.wave.items() if k != "added_mass"})
        pre = with_added_mass(pre, choice)
    return pre


def with_added_mass(preset: Preset, added_mass: str) -> Preset:
    """``preset`` with the added-mass option ``added_mass``: ``"none"`` (the platform as
    given is the model's) or ``"legs"`` (the given frequencies are dry: ``platform``
    becomes the wet model of :func:`jacketctl.model.forces.wet_model`, the submerged legs'
    added mass Ca = Cm - 1 of the preset's wave force projected on the modes;
    ``given_platform`` keeps the dry one). Raises :class:`ConfigError` for another value and
    :class:`ForceError` (one line) when the wet model cannot be built (e.g. Cm < 1)."""
    if added_mass not in ADDED_MASS:
        raise ConfigError(f"added_mass: expected one of {', '.join(ADDED_MASS)}, got "
                          f"{added_mass!r}")
    given = preset.dry_platform
    wave = {k: v for k, v in preset.wave.items() if k != "added_mass"}
    base = _replace(preset, platform=given, given_platform=None, wave=wave)
    if added_mass == "none":
        return base
    try:
        wet_platform, _ = wet_model(given, base.wave_force())
    except ForceError as e:
        raise ForceError(f"added_mass = 'legs' (preset {preset.name!r}): "
                         f"{str(e).removeprefix('added mass: ')}") from None
    return _replace(base, platform=wet_platform, given_platform=given,
                    wave={**wave, "added_mass": "legs"})


def _with_config(base: Platform, config: str | Path, preset: str) -> tuple[Platform,
                                                                           str | None]:
    """``base`` with the flat keys of the ``--config`` file ``config``, and the file's
    ``added_mass`` (None: not given)."""
    doc = validate(OverrideSchema, read_toml(Path(config), ConfigError, "config file"),
                   str(config), OverrideError)
    overrides = doc.flat()
    flat = without_modes_beyond(base.to_flat(), doc.n_modes, doc.n_tmds)
    n = base.n_modes if doc.n_modes is None else doc.n_modes
    known = set(flat) | {f"{p}{i + 1}" for p in ("w", "xi", "phi") for i in range(n)}
    known |= set(doc.tmd_flat())
    for k in overrides:
        if k not in known and k not in ("floors", "floor_names"):
            if k.startswith(("w", "xi", "phi")) and k[-1:].isdigit():
                raise ParameterError(
                    f"{k}: unknown parameter (preset {preset!r} has {n} modes)"
                )
            raise ParameterError(f"{k}: unknown parameter (known: {', '.join(flat)})")
    flat.update(overrides)
    return Platform.from_flat(flat), doc.added_mass
