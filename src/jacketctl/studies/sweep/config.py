"""The sweep's configuration: the TOML layout (see :mod:`jacketctl.studies.sweep`), its
validation (every error a one-line :class:`SweepConfigError` naming the field) and loading."""

from __future__ import annotations

import itertools
import math
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ...io.tomlfile import read_toml

__all__ = [
    "WAVE_KINDS",
    "REDESIGN",
    "DESIGNED",
    "RANGE_AXES",
    "SweepConfigError",
    "WaveAxes",
    "MonteCarlo",
    "DesignSettings",
    "SweepConfig",
    "config_from_dict",
    "load_config",
    "resolve_preset_path",
]

WAVE_KINDS = ("regular", "jonswap", "pm", "none")
REDESIGN = ("mu", "platform", "tau")
DESIGNED = ("sfc", "ddsfc")
RANGE_AXES = ("tau_s", "height_m", "frequency_rad_s", "hs_m", "tp_s", "gamma")


class SweepConfigError(ValueError):
    """A sweep configuration that is not valid (the message names the field)."""


# ------------------------------------------------------------------ validation helpers
def _num(name: str, v: Any, *, lo: float | None = None, strict: bool = False) -> float:
    if isinstance(v, bool):
        raise SweepConfigError(f"{name}: expected a number, got {v!r}")
    try:
        f = float(v)
    except (TypeError, ValueError):
        raise SweepConfigError(f"{name}: expected a number, got {v!r}") from None
    if not math.isfinite(f):
        raise SweepConfigError(f"{name}: must be finite, got {v!r}")
    if lo is not None and (f <= lo if strict else f < lo):
        raise SweepConfigError(f"{name}: must be {'>' if strict else '>='} {lo:g}, got {f:g}")
    return f


def _int(name: str, v: Any, lo: int) -> int:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or int(v) != v:
        raise SweepConfigError(f"{name}: expected an integer, got {v!r}")
    if int(v) < lo:
        raise SweepConfigError(f"{name}: must be >= {lo}, got {int(v)}")
    return int(v)


def _list(name: str, v: Any) -> list:
    if isinstance(v, (list, tuple)):
        if not v:
            raise SweepConfigError(f"{name}: must not be empty")
        return list(v)
    return [v]


def _nums(name: str, v: Any, **kw) -> tuple[float, ...]:
    return tuple(_num(f"{name}[{i}]", x, **kw) for i, x in enumerate(_list(name, v)))


def _no_unknown(sec: dict, known: Iterable[str], where: str) -> None:
    known = tuple(known)
    for k in sec:
        if k not in known:
            prefix = f"{where}." if where else ""
            raise SweepConfigError(f"{prefix}{k}: unknown key (known: {', '.join(known)})")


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
        set_ = object.__setattr__
        if self.kind not in WAVE_KINDS:
            raise SweepConfigError(f"wave.kind: expected one of {', '.join(WAVE_KINDS)}, "
                                   f"got {self.kind!r}")
        for name in ("height_m", "frequency_rad_s", "hs_m", "tp_s"):
            vals = getattr(self, name)
            set_(self, name, _nums(f"wave.{name}", vals, lo=0.0, strict=True) if vals else ())
        set_(self, "gamma", _nums("wave.gamma", self.gamma, lo=1.0))
        set_(self, "seed", tuple(_int(f"wave.seed[{i}]", s, 0)
                                 for i, s in enumerate(_list("wave.seed", self.seed))))
        set_(self, "components", _int("wave.components", self.components, 1))
        if self.wavenumber not in ("preset", "dispersion"):
            raise SweepConfigError(f"wave.wavenumber: expected 'preset' or 'dispersion', got "
                                   f"{self.wavenumber!r}")
        if self.kind in ("jonswap", "pm") and not (self.hs_m and self.tp_s):
            raise SweepConfigError(f"wave.hs_m: an irregular sea ({self.kind}) needs hs_m and "
                                   "tp_s")
        if self.kind == "pm" and self.gamma != (3.3,) and set(self.gamma) != {1.0}:
            raise SweepConfigError("wave.gamma: Pierson-Moskowitz has no peak enhancement")
        if self.kind != "regular" and (self.height_m or self.frequency_rad_s):
            raise SweepConfigError(f"wave.height_m: only a regular wave has height_m and "
                                   f"frequency_rad_s (kind is {self.kind!r})")
        if self.kind in ("regular", "none") and (self.hs_m or self.tp_s):
            raise SweepConfigError(f"wave.hs_m: hs_m and tp_s belong to an irregular sea "
                                   f"(kind is {self.kind!r})")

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
        so the TMD row follows drawn mT, KT, CT (the model keeps them independent otherwise)
    """

    samples: int = 0
    seed: int = 0
    distribution: str = "uniform"
    perturb: tuple[tuple[str, float], ...] = ()
    ranges: tuple[tuple[str, float, float], ...] = ()
    include_nominal: bool = True
    tmd_consistent: bool = False

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        set_(self, "samples", _int("monte_carlo.samples", self.samples, 0))
        set_(self, "seed", _int("monte_carlo.seed", self.seed, 0))
        if self.distribution not in ("uniform", "normal"):
            raise SweepConfigError(f"monte_carlo.distribution: expected 'uniform' or 'normal', "
                                   f"got {self.distribution!r}")
        set_(self, "perturb", tuple(sorted(
            (str(k), _num(f"monte_carlo.perturb.{k}", r, lo=0.0, strict=True))
            for k, r in self.perturb)))
        rng = []
        for k, lo, hi in self.ranges:
            if k not in RANGE_AXES:
                raise SweepConfigError(f"monte_carlo.ranges.{k}: not a drawable axis (known: "
                                       f"{', '.join(RANGE_AXES)})")
            lo_, hi_ = _num(f"monte_carlo.ranges.{k}[0]", lo), _num(
                f"monte_carlo.ranges.{k}[1]", hi)
            if not lo_ <= hi_:
                raise SweepConfigError(f"monte_carlo.ranges.{k}: need lo <= hi, got "
                                       f"[{lo_:g}, {hi_:g}]")
            rng.append((str(k), lo_, hi_))
        set_(self, "ranges", tuple(sorted(rng)))
        for name in ("include_nominal", "tmd_consistent"):
            if not isinstance(getattr(self, name), bool):
                raise SweepConfigError(f"monte_carlo.{name}: expected true or false")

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
        set_ = object.__setattr__
        red = tuple(sorted(set(_list("design.redesign", self.redesign)))) if self.redesign \
            else ()
        for r in red:
            if r not in REDESIGN:
                raise SweepConfigError(f"design.redesign: {r!r} is not one of "
                                       f"{', '.join(REDESIGN)}")
        set_(self, "redesign", red)
        if self.mu is not None:
            set_(self, "mu", _num("design.mu", self.mu, lo=0.0, strict=True))
        set_(self, "ddsfc_tau_s", _num("design.ddsfc_tau_s", self.ddsfc_tau_s, lo=0.0,
                                       strict=True))
        if not isinstance(self.solver, str) or not self.solver:
            raise SweepConfigError("design.solver: expected a solver name")
        set_(self, "solver", self.solver.upper())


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

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        if not isinstance(self.name, str) or not self.name:
            raise SweepConfigError("name: expected a non-empty string")
        if "/" in self.name or "\\" in self.name or self.name in (".", ".."):
            # the default output directory is sweep-NAME: a path would write elsewhere
            raise SweepConfigError(f"name: expected a plain name (no path), got {self.name!r}")
        if self.duration_s is not None:
            set_(self, "duration_s", _num("duration_s", self.duration_s, lo=0.0, strict=True))
        if self.window_s is not None:
            w = _nums("window_s", self.window_s)
            if len(w) != 2 or not 0.0 <= w[0] < w[1]:
                raise SweepConfigError(f"window_s: expected [a, b] with 0 <= a < b, got "
                                       f"{list(w)}")
            set_(self, "window_s", (w[0], w[1]))
        if self.dt is not None:
            set_(self, "dt", _num("dt", self.dt, lo=0.0, strict=True))
        set_(self, "batch_size", _int("batch_size", self.batch_size, 1))
        for i, c in enumerate(_list("grid.controller", self.controller)):
            if not isinstance(c, str):
                raise SweepConfigError(
                    f"grid.controller[{i}]: expected a string (a name, a gain file or "
                    f"\"k1,...,k6\"), got {c!r}")
        ctl = tuple(c.strip() for c in _list("grid.controller", self.controller))
        if len(set(ctl)) != len(ctl):
            raise SweepConfigError("grid.controller: listed twice")
        set_(self, "controller", ctl)
        set_(self, "tau_s", _nums("grid.tau_s", self.tau_s, lo=0.0))
        if self.mu:
            set_(self, "mu", _nums("grid.mu", self.mu, lo=0.0, strict=True))
        if len(self.mu) > 1 and "mu" not in self.design.redesign:
            raise SweepConfigError("grid.mu: mu enters the designs only; sweeping it needs "
                                   "design.redesign to include \"mu\"")
        for k, _, _ in self.monte_carlo.ranges:
            if k == "tau_s" and self.tau_s != (0.0,):
                raise SweepConfigError("monte_carlo.ranges.tau_s: tau_s is also a grid axis")
            if k in ("height_m", "frequency_rad_s") and self.wave.kind != "regular":
                raise SweepConfigError(f"monte_carlo.ranges.{k}: needs wave.kind = 'regular'")
            if k in ("hs_m", "tp_s", "gamma") and self.wave.kind not in ("jonswap", "pm"):
                raise SweepConfigError(f"monte_carlo.ranges.{k}: needs an irregular sea")
            if k != "tau_s" and getattr(self.wave, k) not in ((), (3.3,)) and len(
                    getattr(self.wave, k)) > 1:
                raise SweepConfigError(f"monte_carlo.ranges.{k}: {k} is also a grid axis")


def config_from_dict(data: dict[str, Any], src: str = "<dict>",
                     default_name: str = "sweep") -> SweepConfig:
    """Build a :class:`SweepConfig` from the parsed TOML layout (module docstring)."""
    if not isinstance(data, dict):
        raise SweepConfigError(f"{src}: expected a TOML table")
    top = ("name", "preset", "duration_s", "window_s", "dt", "batch_size", "grid", "wave",
           "monte_carlo", "design")
    _no_unknown(data, top, "")

    def sec(name: str) -> dict:
        s = data.get(name, {})
        if not isinstance(s, dict):
            raise SweepConfigError(f"{name}: expected a table [{name}]")
        return dict(s)

    grid = sec("grid")
    _no_unknown(grid, ("controller", "tau_s", "mu"), "grid")
    wave = sec("wave")
    _no_unknown(wave, ("kind", "height_m", "frequency_rad_s", "wavenumber", "hs_m", "tp_s",
                       "gamma", "seed", "components"), "wave")
    for k in ("height_m", "frequency_rad_s", "hs_m", "tp_s", "gamma", "seed"):
        if k in wave:
            wave[k] = tuple(_list(f"wave.{k}", wave[k]))
    mc = sec("monte_carlo")
    _no_unknown(mc, ("samples", "seed", "distribution", "perturb", "ranges", "include_nominal",
                     "tmd_consistent"), "monte_carlo")
    perturb = mc.pop("perturb", {})
    ranges = mc.pop("ranges", {})
    if not isinstance(perturb, dict) or not isinstance(ranges, dict):
        raise SweepConfigError("monte_carlo.perturb: expected tables [monte_carlo.perturb] and "
                               "[monte_carlo.ranges]")
    rng = []
    for k, v in ranges.items():
        if not isinstance(v, (list, tuple)) or len(v) != 2:
            raise SweepConfigError(f"monte_carlo.ranges.{k}: expected [lo, hi]")
        rng.append((k, v[0], v[1]))
    design = sec("design")
    _no_unknown(design, ("redesign", "mu", "ddsfc_tau_s", "solver", "cache_dir"), "design")
    if "redesign" in design:
        design["redesign"] = tuple(_list("design.redesign", design["redesign"])) if \
            design["redesign"] != [] else ()
    try:
        return SweepConfig(
            name=data.get("name", default_name),
            preset=str(data.get("preset", "paper-calibrated")),
            duration_s=data.get("duration_s"),
            window_s=None if data.get("window_s") is None else tuple(data["window_s"]),
            dt=data.get("dt"),
            batch_size=data.get("batch_size", 25),
            controller=tuple(_list("grid.controller", grid.get("controller", "paper-sfc"))),
            tau_s=tuple(_list("grid.tau_s", grid.get("tau_s", 0.0))),
            mu=tuple(_list("grid.mu", grid["mu"])) if "mu" in grid else (),
            wave=WaveAxes(**wave),
            monte_carlo=MonteCarlo(perturb=tuple(perturb.items()), ranges=tuple(rng), **mc),
            design=DesignSettings(**design),
        )
    except TypeError as e:  # a wrongly typed table entry
        raise SweepConfigError(f"{src}: {e}") from None


def load_config(path: str | Path) -> SweepConfig:
    """Read a sweep TOML file (errors are :class:`SweepConfigError`, one line)."""
    p = Path(path)
    data = read_toml(p, SweepConfigError, "sweep config")
    resolve_preset_path(data, p)
    return config_from_dict(data, str(p), default_name=p.stem)


def resolve_preset_path(data: Any, path: str | Path) -> None:
    """In a sweep config's TOML ``data`` read from ``path``: a ``preset`` naming a preset
    file is made absolute, resolved from the config's directory (in place)."""
    from ...model.presets import is_preset_file

    preset = data.get("preset") if isinstance(data, dict) else None
    if isinstance(preset, str) and is_preset_file(preset):
        # a preset file named relative to the sweep config (absolute: workers may run
        # in another directory)
        pp = Path(preset).expanduser()
        data["preset"] = str((pp if pp.is_absolute() else
                              Path(path).resolve().parent / pp).resolve())
