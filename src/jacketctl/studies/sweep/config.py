"""The sweep's configuration: the TOML layout (see :mod:`jacketctl.studies.sweep`), its
schema (:class:`SweepFileSchema`, pydantic; every error a one-line :class:`SweepConfigError`
naming the file and the key) and the configuration objects built from it."""

from __future__ import annotations

import itertools
import typing
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Annotated, Any, Literal

import numpy as np
from pydantic import BeforeValidator, Field, StrictBool, field_validator, model_validator

from ...io.tomlfile import (
    Count,
    NonNegative,
    Number,
    Positive,
    PositiveCount,
    Section,
    key_error,
    one_or_more,
    read_toml,
    validate,
)
from ...model.presets import is_preset_file

__all__ = [
    "WAVE_KINDS",
    "REDESIGN",
    "DESIGNED",
    "RANGE_AXES",
    "METHODS",
    "SweepConfigError",
    "WaveAxes",
    "MonteCarlo",
    "DesignSettings",
    "SpectralSettings",
    "SweepConfig",
    "SweepFileSchema",
    "GridSchema",
    "WaveSchema",
    "MonteCarloSchema",
    "DesignSchema",
    "SpectralSchema",
    "config_from_dict",
    "load_config",
    "resolve_preset_path",
]

WaveKind = Literal["regular", "jonswap", "pm", "none"]
Redesign = Literal["mu", "platform", "tau"]
RangeAxis = Literal["tau_s", "height_m", "frequency_rad_s", "hs_m", "tp_s", "gamma"]
Method = Literal["simulate", "spectral"]
WAVE_KINDS: tuple[str, ...] = typing.get_args(WaveKind)
REDESIGN: tuple[str, ...] = typing.get_args(Redesign)
DESIGNED = ("sfc", "ddsfc")
RANGE_AXES: tuple[str, ...] = typing.get_args(RangeAxis)
#: How a case is evaluated: a time-domain run (the default) or the spectral analysis.
METHODS: tuple[str, ...] = typing.get_args(Method)
#: Irregular-sea defaults the spectral method leaves as they are (it has no phases).
_SEA_DEFAULTS = {"seed": [0], "components": 64}


class SweepConfigError(ValueError):
    """A sweep configuration that is not valid (the message names the field)."""


# ------------------------------------------------------------------ the file's schema
def _pair(what: str):
    def check(v: Any) -> Any:
        if not isinstance(v, (list, tuple)) or len(v) != 2:
            raise ValueError(f"expected {what}, got {v!r}")
        return v
    return BeforeValidator(check)


class GridSchema(Section):
    """``[grid]``: the Cartesian product of controllers, delays and design mu. A single
    value stands for a list of one."""

    controller: one_or_more(str) = Field(  # type: ignore[valid-type]
        ["paper-sfc"], description="controllers: paper-sfc, sfc, ddsfc, passive, a gain "
        "file or \"k1,...,k6\" (6 gains); several actuators: a gain file with an m x n "
        "matrix")
    tau_s: one_or_more(NonNegative) = Field(  # type: ignore[valid-type]
        [0.0], description="actuator delays, s (>= 0); with several actuators the common "
        "delay of every channel")
    delays_s: list[Annotated[list[NonNegative], Field(min_length=1)]] | None = Field(
        None, description="several actuators: delay vectors [tau_1, ..., tau_m], s (>= 0), "
        "one delay per actuator (channel), each vector a grid point in place of tau_s")
    mu: one_or_more(Positive) | None = Field(  # type: ignore[valid-type]
        None, description="bound of eq. (5), - (> 0): enters the designs only (default: "
        "the preset's)")

    @model_validator(mode="after")
    def _distinct(self) -> GridSchema:
        ctl = [c.strip() for c in self.controller]
        if len(set(ctl)) != len(ctl):
            raise key_error("controller", "listed twice")
        if self.delays_s is not None:
            if not self.delays_s:
                raise key_error("delays_s", "expected at least one delay vector")
            if self.tau_s != [0.0]:
                raise key_error("delays_s", "the delay vectors replace tau_s: give one "
                                "of them")
            if len({len(v) for v in self.delays_s}) != 1:
                raise key_error("delays_s", "every delay vector needs the same length "
                                "(one delay per actuator)")
            if len({tuple(v) for v in self.delays_s}) != len(self.delays_s):
                raise key_error("delays_s", "a delay vector listed twice")
        return self


class WaveSchema(Section):
    """``[wave]``: the sea-state axes of the grid (a single value stands for a list of
    one)."""

    kind: WaveKind = Field(
        "regular", description="regular: the preset's Morison wave with height_m, "
        "frequency_rad_s varied; jonswap / pm: an irregular sea (JONSWAP, Pierson-Moskowitz); "
        "none: no force")
    height_m: one_or_more(Positive) | None = Field(  # type: ignore[valid-type]
        None, description="regular wave heights H, m (> 0; default: the preset's)")
    frequency_rad_s: one_or_more(Positive) | None = Field(  # type: ignore[valid-type]
        None, description="regular wave frequencies w, rad/s (> 0; default: the preset's)")
    wavenumber: Literal["preset", "dispersion"] = Field(
        "preset", description="preset: keep the preset's wavelength (as the source pairs it); "
        "dispersion: k from linear dispersion for each frequency")
    hs_m: one_or_more(Positive) | None = Field(  # type: ignore[valid-type]
        None, description="irregular sea: significant wave heights Hs, m (> 0)")
    tp_s: one_or_more(Positive) | None = Field(  # type: ignore[valid-type]
        None, description="irregular sea: peak periods Tp, s (> 0)")
    gamma: one_or_more(Annotated[float, Field(strict=True, allow_inf_nan=False, ge=1)]) = \
        Field([3.3], description="JONSWAP peak enhancement factors, - (>= 1)")  # type: ignore[valid-type]
    seed: one_or_more(Count) = Field(  # type: ignore[valid-type]
        [0], description="phase seeds of the irregular seas (integers >= 0)")
    components: PositiveCount = Field(64, description="Airy components per irregular sea")

    @model_validator(mode="after")
    def _consistent(self) -> WaveSchema:
        irregular = self.kind in ("jonswap", "pm")
        if irregular and not (self.hs_m and self.tp_s):
            raise key_error("hs_m", f"an irregular sea ({self.kind}) needs hs_m and tp_s")
        if self.kind == "pm" and self.gamma != [3.3] and set(self.gamma) != {1.0}:
            raise key_error("gamma", "Pierson-Moskowitz has no peak enhancement")
        if self.kind != "regular" and (self.height_m or self.frequency_rad_s):
            raise key_error("height_m", f"only a regular wave has height_m and "
                            f"frequency_rad_s (kind is {self.kind!r})")
        if not irregular and (self.hs_m or self.tp_s):
            raise key_error("hs_m", f"hs_m and tp_s belong to an irregular sea (kind is "
                            f"{self.kind!r})")
        return self

    def values(self) -> dict[str, Any]:
        """The keyword arguments of :class:`WaveAxes`."""
        return {"kind": self.kind, "height_m": tuple(self.height_m or ()),
                "frequency_rad_s": tuple(self.frequency_rad_s or ()),
                "wavenumber": self.wavenumber, "hs_m": tuple(self.hs_m or ()),
                "tp_s": tuple(self.tp_s or ()), "gamma": tuple(self.gamma),
                "seed": tuple(self.seed), "components": self.components}


class MonteCarloSchema(Section):
    """``[monte_carlo]``: draws shared by every grid point (common random numbers)."""

    samples: Count = Field(0, description="perturbed platforms (0: none)")
    seed: Count = Field(0, description="seed of the draws (numpy's default_rng, PCG64)")
    distribution: Literal["uniform", "normal"] = Field(
        "uniform", description="uniform: factor 1 + r U[-1, 1]; normal: 1 + r N(0, 1)")
    perturb: dict[str, Positive] = Field(
        {}, description="[monte_carlo.perturb] NAME = r: relative size r (> 0) per platform "
        "parameter (flat names w1, xi1, mT, ...; TMD j >= 2: mT@j, KT@j, ...)")
    ranges: dict[RangeAxis, Annotated[tuple[Number, Number], _pair("[lo, hi]")]] = Field(
        {}, description="[monte_carlo.ranges] AXIS = [lo, hi]: a grid axis drawn uniformly "
        "per sample instead (tau_s in s, height_m in m, frequency_rad_s in rad/s, hs_m in m, "
        "tp_s in s, gamma)")
    include_nominal: StrictBool = Field(
        True, description="sample 0 is the unperturbed platform (ranges at mid-point)")
    tmd_consistent: StrictBool = Field(
        False, description="true: wT = wT0 sqrt(sK / sM), xiT = xiT0 sC / sqrt(sK sM) follow "
        "the drawn mT, KT, CT (each TMD j >= 2 its own: wT@j from mT@j, KT@j, CT@j)")

    @model_validator(mode="after")
    def _ordered(self) -> MonteCarloSchema:
        for k, (lo, hi) in self.ranges.items():
            if not lo <= hi:
                raise key_error(f"ranges.{k}", f"need lo <= hi, got [{lo:g}, {hi:g}]")
        return self

    def values(self) -> dict[str, Any]:
        """The keyword arguments of :class:`MonteCarlo`."""
        return {"samples": self.samples, "seed": self.seed, "distribution": self.distribution,
                "perturb": tuple(sorted(self.perturb.items())),
                "ranges": tuple(sorted((k, lo, hi) for k, (lo, hi) in self.ranges.items())),
                "include_nominal": self.include_nominal, "tmd_consistent": self.tmd_consistent}


class DesignSchema(Section):
    """``[design]``: which inputs trigger a redesign and how designs are made."""

    redesign: one_or_more(Redesign, min_length=0) = Field(  # type: ignore[valid-type]
        [], description="any of mu, platform, tau: redesign per grid point (default: none, "
        "designs at the nominal platform, mu and ddsfc_tau_s)")
    mu: Positive | None = Field(
        None, description="design mu, - (> 0), when mu is not redesigned (default: the "
        "preset's)")
    ddsfc_tau_s: Positive = Field(
        0.08, description="DDSFC design delay, s (> 0), when tau is not redesigned")
    solver: str = Field("CLARABEL", min_length=1, description="cvxpy solver name")
    cache_dir: str | None = Field(
        None, description="design cache directory (default: the shared jacketctl cache)")

    def values(self) -> dict[str, Any]:
        """The keyword arguments of :class:`DesignSettings`."""
        return {"redesign": tuple(sorted(set(self.redesign))), "mu": self.mu,
                "ddsfc_tau_s": self.ddsfc_tau_s, "solver": self.solver.upper(),
                "cache_dir": self.cache_dir}


class SpectralSchema(Section):
    """``[spectral]``: settings of ``method = "spectral"`` (the stochastically linearised
    analysis of :func:`jacketctl.studies.spectral.spectral_analysis`)."""

    storm_duration_s: Positive = Field(
        10800.0, description="storm duration T of the expected maxima, s (> 0; default 3 h)")
    max_iter: PositiveCount = Field(
        100, description="most fixed-point iterations of the linearisation")
    tol: Positive = Field(
        1e-6, description="relative change of the drag coefficients that ends the "
        "iteration, - (> 0)")
    relax: Annotated[float, Field(strict=True, allow_inf_nan=False, gt=0, le=1)] = Field(
        1.0, description="under-relaxation of the iteration, - (0 < relax <= 1)")

    def values(self) -> dict[str, Any]:
        """The keyword arguments of :class:`SpectralSettings`."""
        return {"storm_duration_s": float(self.storm_duration_s), "max_iter": self.max_iter,
                "tol": float(self.tol), "relax": float(self.relax)}


class SweepFileSchema(Section):
    """A sweep configuration file (``jacketctl sweep CONFIG.toml``; docs/sweep.md). SI
    units, frequencies in rad/s; every key optional; unknown keys are errors."""

    name: str | None = Field(
        None, description="the sweep's name (default: the file's stem); the default output "
        "directory is sweep-NAME")
    preset: str = Field(
        "paper-calibrated", description="platform, wave force, run length and window: a "
        "preset name or a preset file FILE.toml (relative to this file)")
    duration_s: Positive | None = Field(None, description="run length, s (default: the "
                                        "preset's)")
    window_s: Annotated[tuple[NonNegative, Number], _pair("[a, b] with 0 <= a < b")] | None \
        = Field(None, description="measuring window [a, b], s (default: the preset's window "
                "scaled with duration_s, else the whole run)")
    dt: Positive | None = Field(None, description="integration step bound, s (default: "
                                "simulate.DEFAULT_DT)")
    batch_size: PositiveCount = Field(25, description="simulations per task")
    method: Method = Field(
        "simulate", description="simulate: a time-domain run per case (the nonlinear "
        "model); spectral: the spectral sea-state analysis per case (an irregular sea, "
        "wave.kind jonswap or pm; no run length, window or step)")
    grid: GridSchema = Field(default_factory=GridSchema, description="[grid]")
    wave: WaveSchema = Field(default_factory=WaveSchema, description="[wave]")
    monte_carlo: MonteCarloSchema = Field(default_factory=MonteCarloSchema,
                                          description="[monte_carlo]")
    design: DesignSchema = Field(default_factory=DesignSchema, description="[design]")
    spectral: SpectralSchema = Field(default_factory=SpectralSchema,
                                     description="[spectral] (method = \"spectral\" only)")

    @field_validator("name", mode="before")
    @classmethod
    def _plain_name(cls, v: Any) -> Any:
        if not isinstance(v, str) or not v:
            raise ValueError(f"expected a non-empty string, got {v!r}")
        if "/" in v or "\\" in v or v in (".", ".."):
            # the default output directory is sweep-NAME: a path would write elsewhere
            raise ValueError(f"expected a plain name (no path), got {v!r}")
        return v

    @model_validator(mode="after")
    def _consistent(self) -> SweepFileSchema:
        if self.window_s is not None and not self.window_s[0] < self.window_s[1]:
            raise key_error("window_s", f"expected [a, b] with 0 <= a < b, got "
                            f"{list(self.window_s)}")
        if self.grid.mu and len(self.grid.mu) > 1 and "mu" not in self.design.redesign:
            raise key_error("grid.mu", "mu enters the designs only; sweeping it needs "
                            "design.redesign to include \"mu\"")
        wave = self.wave.values()
        if self.grid.delays_s and "tau" in self.design.redesign:
            raise key_error("design.redesign", "\"tau\" redesigns DDSFC per common delay; "
                            "grid.delays_s gives a delay per channel (use grid.tau_s)")
        for k in self.monte_carlo.ranges:
            if k == "tau_s" and (self.grid.tau_s != [0.0] or self.grid.delays_s):
                raise key_error("monte_carlo.ranges.tau_s", "tau_s is also a grid axis")
            if k in ("height_m", "frequency_rad_s") and self.wave.kind != "regular":
                raise key_error(f"monte_carlo.ranges.{k}", "needs wave.kind = 'regular'")
            if k in ("hs_m", "tp_s", "gamma") and self.wave.kind not in ("jonswap", "pm"):
                raise key_error(f"monte_carlo.ranges.{k}", "needs an irregular sea")
            if k != "tau_s" and len(wave[k]) > 1:
                raise key_error(f"monte_carlo.ranges.{k}", f"{k} is also a grid axis")
        if self.method == "spectral":
            self._spectral_consistent()
        elif self.spectral != SpectralSchema():
            raise key_error("spectral", "its settings need method = \"spectral\"")
        return self

    def _spectral_consistent(self) -> None:
        """The keys ``method = "spectral"`` refuses: what only a time-domain run has."""
        if self.wave.kind not in ("jonswap", "pm"):
            raise key_error("method", f"\"spectral\" needs an irregular sea: wave.kind = "
                            f"\"jonswap\" or \"pm\" with hs_m and tp_s (got "
                            f"{self.wave.kind!r})")
        for key in ("duration_s", "window_s", "dt"):
            if getattr(self, key) is not None:
                raise key_error(key, "a time-domain setting: method = \"spectral\" has no "
                                "run (its expected maxima use spectral.storm_duration_s)")
        for key, default in _SEA_DEFAULTS.items():
            if getattr(self.wave, key) != default:
                raise key_error(f"wave.{key}", "method = \"spectral\" integrates the "
                                "continuous spectrum: no phase seeds or components")
        # every controller of the grid is a static gain u = K x(t - tau) (a named gain, a
        # gain file, numbers, a design or passive): all of them have the spectral method

    def to_config(self, default_name: str = "sweep") -> SweepConfig:
        """The :class:`SweepConfig` this file describes (``name`` absent: ``default_name``)."""
        return SweepConfig(
            name=self.name if self.name is not None else default_name,
            preset=self.preset, duration_s=self.duration_s,
            window_s=None if self.window_s is None else tuple(self.window_s),
            dt=self.dt, batch_size=self.batch_size,
            controller=tuple(c.strip() for c in self.grid.controller),
            tau_s=tuple(self.grid.tau_s), mu=tuple(self.grid.mu or ()),
            delays_s=tuple(tuple(float(t) for t in v) for v in self.grid.delays_s or ()),
            wave=WaveAxes(**self.wave.values()),
            monte_carlo=MonteCarlo(**self.monte_carlo.values()),
            design=DesignSettings(**self.design.values()),
            method=self.method, spectral=SpectralSettings(**self.spectral.values()))


def _layout(obj: Any) -> dict[str, Any]:
    """A configuration object's fields in the file's spelling (tuples as lists; empty
    optional axes and None left out)."""
    out: dict[str, Any] = {}
    for f in fields(obj):
        v = getattr(obj, f.name)
        if v is None or (isinstance(v, tuple) and not v and f.default == ()):
            continue
        out[f.name] = [list(x) if isinstance(x, tuple) else x for x in v] \
            if isinstance(v, tuple) else v
    return out


def _sections_layout(obj: Any) -> dict[str, Any]:
    layout = _layout(obj)
    if isinstance(obj, MonteCarlo):  # stored as sorted pairs / triples, written as tables
        layout["perturb"] = dict(obj.perturb)
        layout["ranges"] = {k: [lo, hi] for k, lo, hi in obj.ranges}
    return layout


def _adopt(obj: Any, values: dict[str, Any]) -> None:
    for k, v in values.items():
        object.__setattr__(obj, k, v)


# ------------------------------------------------------------------ configuration
@dataclass(frozen=True)
class WaveAxes:
    """The sea-state axes of the grid.

    Attributes
    ----------
    kind : ``"regular"`` (the preset's Morison wave with height_m, frequency_rad_s varied),
        ``"jonswap"`` / ``"pm"`` (:class:`jacketctl.model.seas.SeaState`) or ``"none"`` (no force)
    height_m, frequency_rad_s : regular-wave H (m) and w (rad/s); () = the preset's
    wavenumber : ``"preset"`` (the preset's wavelength, as the source pairs it) or
        ``"dispersion"`` (k from linear dispersion for each frequency)
    hs_m, tp_s, gamma, seed : irregular-sea Hs (m), Tp (s), JONSWAP gamma, phase seeds
    components : Airy components per irregular sea
    """

    kind: str = "regular"
    height_m: tuple[float, ...] = ()
    frequency_rad_s: tuple[float, ...] = ()
    wavenumber: str = "preset"
    hs_m: tuple[float, ...] = ()
    tp_s: tuple[float, ...] = ()
    gamma: tuple[float, ...] = (3.3,)
    seed: tuple[int, ...] = (0,)
    components: int = 64

    def __post_init__(self) -> None:
        # checked (and normalized) by the file's schema, also when built directly in Python
        _adopt(self, validate(WaveSchema, _layout(self), None, SweepConfigError,
                              "wave").values())

    def points(self) -> list[dict[str, Any]]:
        """The wave part of each grid point (None where an axis does not apply)."""
        if self.kind == "none":
            return [{"wave_kind": "none"}]
        if self.kind == "regular":
            hs = self.height_m or (None,)
            ws = self.frequency_rad_s or (None,)
            return [{"wave_kind": "regular", "height_m": h, "frequency_rad_s": w}
                    for h, w in itertools.product(hs, ws)]
        gammas = (1.0,) if self.kind == "pm" else self.gamma
        return [{"wave_kind": self.kind, "hs_m": h, "tp_s": t, "gamma": g, "sea_seed": s,
                 "components": self.components}
                for h, t, g, s in itertools.product(self.hs_m, self.tp_s, gammas, self.seed)]


@dataclass(frozen=True)
class MonteCarlo:
    """Monte Carlo draws shared by every grid point (common random numbers).

    Attributes
    ----------
    samples : number of samples (0: none); seed : of numpy's default_rng
    distribution : ``"uniform"`` (factor 1 + r U[-1, 1]) or ``"normal"`` (1 + r N(0, 1))
    perturb : relative size r (> 0) per platform parameter (flat names w1, xi1, mT, ...)
    ranges : (lo, hi) per grid axis drawn uniformly per sample (tau_s, frequency_rad_s, ...)
    include_nominal : sample 0 is the nominal platform (factors 1, ranges at mid-point)
    tmd_consistent : after the draw, wT = wT0 sqrt(sK / sM), xiT = xiT0 sC / sqrt(sK sM),
        so the TMD row follows drawn mT, KT, CT (the model keeps them independent otherwise);
        every TMD j >= 2 likewise from its own ``mT@j``, ``KT@j``, ``CT@j``
    """

    samples: int = 0
    seed: int = 0
    distribution: str = "uniform"
    perturb: tuple[tuple[str, float], ...] = ()
    ranges: tuple[tuple[str, float, float], ...] = ()
    include_nominal: bool = True
    tmd_consistent: bool = False

    def __post_init__(self) -> None:
        layout = _layout(self)
        try:
            layout["perturb"] = dict(self.perturb)
            layout["ranges"] = {k: [lo, hi] for k, lo, hi in self.ranges}
        except (TypeError, ValueError):
            raise SweepConfigError("monte_carlo.perturb: expected (name, r) pairs and "
                                   "(axis, lo, hi) ranges") from None
        _adopt(self, validate(MonteCarloSchema, layout, None, SweepConfigError,
                              "monte_carlo").values())

    def draws(self) -> list[dict[str, Any]]:
        """One dict per sample: ``sample``, ``scale_<param>`` factors, drawn range axes."""
        if self.samples == 0:
            return [{"sample": -1}]
        rng = np.random.default_rng(self.seed)
        out = []
        for i in range(self.samples):
            d: dict[str, Any] = {"sample": i}
            nominal = i == 0 and self.include_nominal
            for k, r in self.perturb:
                z = rng.uniform(-1.0, 1.0) if self.distribution == "uniform" else rng.normal()
                d[f"scale_{k}"] = 1.0 if nominal else float(1.0 + r * z)
            for k, lo, hi in self.ranges:
                v = float(rng.uniform(lo, hi))
                d[k] = 0.5 * (lo + hi) if nominal else v
            out.append(d)
        return out


@dataclass(frozen=True)
class DesignSettings:
    """Which inputs trigger a redesign and how designs are made.

    Attributes
    ----------
    redesign : subset of ("mu", "platform", "tau"); mu : design mu when "mu" is not in it
        (None: the preset's); ddsfc_tau_s : DDSFC design delay (s) when "tau" is not in it;
    solver : cvxpy solver name; cache_dir : design cache (None: the shared jacketctl cache)
    """

    redesign: tuple[str, ...] = ()
    mu: float | None = None
    ddsfc_tau_s: float = 0.08
    solver: str = "CLARABEL"
    cache_dir: str | None = None

    def __post_init__(self) -> None:
        _adopt(self, validate(DesignSchema, _layout(self), None, SweepConfigError,
                              "design").values())


@dataclass(frozen=True)
class SpectralSettings:
    """Settings of the spectral method (``[spectral]``; :class:`SpectralSchema`).

    Attributes
    ----------
    storm_duration_s : storm duration T of the expected maxima, s
    max_iter : most fixed-point iterations;  tol : relative change that ends them, -
    relax : under-relaxation in (0, 1]
    """

    storm_duration_s: float = 10800.0
    max_iter: int = 100
    tol: float = 1e-6
    relax: float = 1.0

    def __post_init__(self) -> None:
        _adopt(self, validate(SpectralSchema, _layout(self), None, SweepConfigError,
                              "spectral").values())


@dataclass(frozen=True)
class SweepConfig:
    """A whole sweep (see the module docstring for the TOML layout)."""

    name: str
    preset: str = "paper-calibrated"
    duration_s: float | None = None
    window_s: tuple[float, float] | None = None
    dt: float | None = None
    batch_size: int = 25
    controller: tuple[str, ...] = ("paper-sfc",)
    tau_s: tuple[float, ...] = (0.0,)
    mu: tuple[float, ...] = ()
    wave: WaveAxes = field(default_factory=WaveAxes)
    monte_carlo: MonteCarlo = field(default_factory=MonteCarlo)
    design: DesignSettings = field(default_factory=DesignSettings)
    method: str = "simulate"
    spectral: SpectralSettings = field(default_factory=SpectralSettings)
    delays_s: tuple[tuple[float, ...], ...] = ()

    def __post_init__(self) -> None:
        top = {k: v for k, v in _layout(self).items()
               if k not in ("controller", "tau_s", "mu", "wave", "monte_carlo", "design",
                            "spectral", "delays_s")}
        top["grid"] = {"controller": list(self.controller), "tau_s": list(self.tau_s)}
        if self.mu:
            top["grid"]["mu"] = list(self.mu)
        if self.delays_s:
            try:
                top["grid"]["delays_s"] = [list(v) for v in self.delays_s]
            except TypeError:
                raise SweepConfigError("grid.delays_s: expected a sequence of delay "
                                       "vectors") from None
        for name in ("wave", "monte_carlo", "design", "spectral"):
            top[name] = _sections_layout(getattr(self, name))
        doc = validate(SweepFileSchema, top, None, SweepConfigError)
        _adopt(self, {"window_s": None if doc.window_s is None else tuple(doc.window_s),
                      "controller": tuple(c.strip() for c in doc.grid.controller),
                      "tau_s": tuple(doc.grid.tau_s), "mu": tuple(doc.grid.mu or ()),
                      "delays_s": tuple(tuple(float(t) for t in v)
                                        for v in doc.grid.delays_s or ())})


def config_from_dict(data: dict[str, Any], src: str = "<dict>",
                     default_name: str = "sweep") -> SweepConfig:
    """Build a :class:`SweepConfig` from the parsed TOML layout (:class:`SweepFileSchema`,
    docs/sweep.md); an invalid layout raises a one-line :class:`SweepConfigError` naming
    the key first, then ``src`` (``grid.tau_s[1]: must be >= 0, got -0.1 (in s.toml)``)."""
    where = None if src == "<dict>" else src
    return validate(SweepFileSchema, data, where, SweepConfigError,
                    src_last=True).to_config(default_name)


def load_config(path: str | Path) -> SweepConfig:
    """Read a sweep TOML file (errors are :class:`SweepConfigError`, one line)."""
    p = Path(path)
    data = read_toml(p, SweepConfigError, "sweep config")
    resolve_preset_path(data, p)
    return config_from_dict(data, str(p), default_name=p.stem)


def resolve_preset_path(data: Any, path: str | Path) -> None:
    """In a sweep config's TOML ``data`` read from ``path``: a ``preset`` naming a preset
    file is made absolute, resolved from the config's directory (in place)."""
    preset = data.get("preset") if isinstance(data, dict) else None
    if isinstance(preset, str) and is_preset_file(preset):
        # a preset file named relative to the sweep config (absolute: workers may run
        # in another directory)
        pp = Path(preset).expanduser()
        data["preset"] = str((pp if pp.is_absolute() else
                              Path(path).resolve().parent / pp).resolve())
