"""Self-excited wave loading: Airy kinematics + Morison force on the jacket's legs.

This is the model behind the ``wave`` force kind (:class:`jacketctl.model.forces.MorisonWave`),
our reconstruction of the force f(x, t) of eq. (3) that the source takes from an appendix
we do not have (spec, section 1, "The nonlinear self-excited wave force").

Model (s = height above the seabed, m; the free surface at the mean level s = h)
--------------------------------------------------------------------------------
Kinematics, linear (Airy) regular wave of height H, depth h, wave number k, frequency w,
at a leg whose position along the wave direction is X (phase theta = w t - k X),
plus a uniform current U_ow::

    u(s, t) = U_ow + U(s) cos(theta)          horizontal particle velocity, m/s
    a(s, t) = -w U(s) sin(theta)              local acceleration, m/s^2

with the velocity amplitude U(s) in one of two named forms (``WaveSpec.kinematics``):

* ``"engineering"`` (default): U(s) = (H/2) w cosh(k s) / sinh(k h)   (the pi H / T form)
* ``"potential"``:             U(s) = (g k H / (2 w)) cosh(k s) / cosh(k h)

They agree when w^2 = g k tanh(k h). The source's pair (lambda = 182.88 m, w = 1.8 rad/s,
h = 76.2 m) is far off that relation (dispersion gives 0.5775 rad/s), so the two differ by
w^2 / (g k tanh(k h)) ~ 9.7 (spec, "Wave environment"). When only k (or the wavelength)
or only w is given, the other follows from the dispersion relation.

Morison force per unit length on one leg (N/m), drag on the relative velocity::

    F(s, t) = 1/2 rho Cd D |v_r| v_r + rho Cm (pi D^2 / 4) a(s, t),
    v_r = u(s, t) - sum_i Phi_i(s) z_i'                                       (structure velocity)

No added mass: the term -(Cm - 1) rho (pi D^2/4) x_struct'' would belong on the mass side of
the equations (it changes M), not in f; it is left out. The legs are vertical, of one
effective diameter D (drag width and inertia area alike), wetted from 0 to the mean water
level h (no stretching to the instantaneous surface).

Modal force, in the units of eq. (3) (modal force per unit modal mass)::

    f_i(x, t) = sum_legs int_0^h Phi_i(s) F(s, t) ds                                 (3), (4)

Convention: the modal coordinates z_i are mass-normalised (Phi_i^T M Phi_i = 1), so the
projection needs no division by a modal mass. Each mode's shape is given as a function
psi_i(s) of any scale and scaled so that it matches the platform's value at the TMD:
Phi_i(s) = phi_i psi_i(s) / psi_i(s_TMD), hence Phi_i(s_TMD) = phi_i exactly (eq. (1)'s
phi1, phi2). Floor j's displacement is y_j = sum_i Phi_i(s_j) z_i (the output map).

The integral is evaluated by Gauss-Legendre quadrature with ``quadrature_points`` nodes on
[0, h]. The integrand has a kink where v_r changes sign along the leg (|v_r| v_r), so the
convergence is exponential at phases without a sign change and algebraic at the others.

What the model satisfies (versus eq. (5))
-----------------------------------------
f(0, t) != 0: the external part (wave and current on a structure at rest) is not bounded by
mu ||x||, so (5) cannot hold for f itself. The motion-dependent part is bounded as
||f(x, t) - f(0, t)|| <= c1 ||x|| + c2 ||x||^2 (drag: | |a-b|(a-b) - |a|a | <= |b| (2|a| + |b|)),
which is <= mu ||x|| only on a bounded set of states and only if the linear hydrodynamic
damping c1 is below mu. :func:`self_excitation` measures the ratio along a trajectory.

This module imports only numpy (and tomllib, through jacketctl.io.tomlfile): parsing
``--force wave`` stays light.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields, replace
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from ..io.tomlfile import parse_toml

__all__ = [
    "WaveError",
    "WaveSpec",
    "ModeShape",
    "Floor",
    "Jacket",
    "KINEMATICS",
    "SHAPES",
    "DEFAULT_JACKET",
    "dispersion_k",
    "dispersion_w",
    "morison_per_length",
    "load_description",
    "description_from_dict",
    "self_excitation",
    "SelfExcitation",
    "pack_irregular_params",
    "irregular_modal_force",
    "irregular_external_bound",
    "sea_components",
]

KINEMATICS = ("engineering", "potential")
SHAPES = ("cantilever", "shear", "table")
G_STANDARD = 9.80665  # m/s^2; our choice (the source gives no g)
#: The packaged jacket description (``wave`` without a file).
DEFAULT_JACKET = "jacket_paper.toml"


class WaveError(ValueError):
    """A wave or jacket description that is not valid (the message names the field)."""


# --------------------------------------------------------------------------- validation
def _num(name: str, v: Any) -> float:
    if isinstance(v, bool):
        raise WaveError(f"{name}: expected a number, got {v!r}")
    try:
        f = float(v)
    except (TypeError, ValueError):
        raise WaveError(f"{name}: expected a number, got {v!r}") from None
    if not math.isfinite(f):
        raise WaveError(f"{name}: must be finite, got {v!r}")
    return f


def _pos(name: str, v: Any, unit: str) -> float:
    f = _num(name, v)
    if f <= 0.0:
        raise WaveError(f"{name}: must be > 0 {unit}, got {f:g}")
    return f


def _nonneg(name: str, v: Any, unit: str) -> float:
    f = _num(name, v)
    if f < 0.0:
        raise WaveError(f"{name}: must be >= 0 {unit}, got {f:g}")
    return f


def _int(name: str, v: Any, lo: int) -> int:
    if isinstance(v, bool) or not isinstance(v, (int, np.integer, float)) or int(v) != v:
        raise WaveError(f"{name}: expected an integer, got {v!r}")
    if int(v) < lo:
        raise WaveError(f"{name}: must be >= {lo}, got {int(v)}")
    return int(v)


def _floats(name: str, v: Any) -> tuple[float, ...]:
    if isinstance(v, (str, bytes)) or not hasattr(v, "__len__"):
        raise WaveError(f"{name}: expected a list of numbers, got {v!r}")
    return tuple(_num(f"{name}[{i}]", x) for i, x in enumerate(v))


# --------------------------------------------------------------------------- dispersion
def dispersion_w(k: float, depth: float, g: float = G_STANDARD) -> float:
    """Linear dispersion: w = sqrt(g k tanh(k h)), rad/s, for k (1/m) > 0 and h (m) > 0."""
    k = _pos("wavenumber", k, "1/m")
    depth = _pos("depth", depth, "m")
    return math.sqrt(g * k * math.tanh(k * depth))


def dispersion_k(w: float, depth: float, g: float = G_STANDARD) -> float:
    """Linear dispersion solved for k (1/m): w^2 = g k tanh(k h), w (rad/s) > 0, h (m) > 0.

    Newton on F(k) = g k tanh(k h) - w^2 (increasing and convex-then-linear in k) from
    the larger of the deep- and shallow-water limits, which lies above the root, so the
    iterates decrease monotonically to it.
    """
    w = _pos("frequency", w, "rad/s")
    depth = _pos("depth", depth, "m")
    k = max(w * w / g, w / math.sqrt(g * depth))
    for _ in range(100):
        th = math.tanh(k * depth)
        F = g * k * th - w * w
        dF = g * th + g * k * depth * (1.0 - th * th)
        step = F / dF
        k -= step
        if abs(step) <= 1e-15 * k:
            break
    return k


# --------------------------------------------------------------------------- wave
@dataclass(frozen=True)
class WaveSpec:
    """Regular Airy wave plus a uniform current (SI units).

    Attributes
    ----------
    height : H, crest to trough, m (> 0)
    depth : water depth h, m (> 0); the mean free surface is at s = h
    wavenumber : k, 1/m (> 0), or None to take it from dispersion (then ``frequency``
        is required)
    frequency : w, rad/s (> 0), or None to take it from dispersion
    current : uniform current U_ow along the wave direction, m/s
    rho : water density, kg/m^3 (> 0)
    g : gravity, m/s^2 (> 0; enters the ``potential`` form and dispersion only)
    kinematics : ``"engineering"`` or ``"potential"`` (module docstring)
    """

    height: float
    depth: float
    wavenumber: float | None = None
    frequency: float | None = None
    current: float = 0.0
    rho: float = 1025.0
    g: float = G_STANDARD
    kinematics: str = "engineering"

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        set_(self, "height", _pos("wave.height", self.height, "m"))
        set_(self, "depth", _pos("wave.depth", self.depth, "m"))
        set_(self, "current", _num("wave.current", self.current))
        set_(self, "rho", _pos("wave.rho", self.rho, "kg/m^3"))
        set_(self, "g", _pos("wave.g", self.g, "m/s^2"))
        if self.wavenumber is None and self.frequency is None:
            raise WaveError("wave.wavenumber: give the wave number (or wavelength), the "
                            "frequency, or both")
        if self.wavenumber is not None:
            set_(self, "wavenumber", _pos("wave.wavenumber", self.wavenumber, "1/m"))
        if self.frequency is not None:
            set_(self, "frequency", _pos("wave.frequency", self.frequency, "rad/s"))
        if self.kinematics not in KINEMATICS:
            raise WaveError(f"wave.kinematics: expected one of {', '.join(KINEMATICS)}, "
                            f"got {self.kinematics!r}")

    @property
    def k(self) -> float:
        """Wave number used, 1/m (given, or from dispersion with ``frequency``)."""
        if self.wavenumber is not None:
            return self.wavenumber
        return dispersion_k(self.frequency, self.depth, self.g)  # type: ignore[arg-type]

    @property
    def w(self) -> float:
        """Frequency used, rad/s (given, or from dispersion with ``wavenumber``)."""
        if self.frequency is not None:
            return self.frequency
        return dispersion_w(self.wavenumber, self.depth, self.g)  # type: ignore[arg-type]

    @property
    def wavelength(self) -> float:
        """2 pi / k, m."""
        return 2.0 * math.pi / self.k

    @property
    def dispersion_ratio(self) -> float:
        """w^2 / (g k tanh(k h)): 1 on the dispersion relation; potential/engineering
        velocity amplitude ratio is its inverse (~0.103 for the source's pair)."""
        k = self.k
        return self.w**2 / (self.g * k * math.tanh(k * self.depth))

    def velocity_amplitude(self, s) -> np.ndarray:
        """U(s), m/s, at heights s (m above the seabed; any shape): the wave part only."""
        s = np.asarray(s, dtype=float)
        k, w, h, H = self.k, self.w, self.depth, self.height
        if self.kinematics == "engineering":
            return 0.5 * H * w * np.cosh(k * s) / math.sinh(k * h)
        return 0.5 * self.g * k * H / w * np.cosh(k * s) / math.cosh(k * h)

    def velocity(self, s, t, x_leg: float = 0.0) -> np.ndarray:
        """u(s, t) = U_ow + U(s) cos(w t - k X), m/s (broadcast over s (m) and t (s))."""
        th = self.w * np.asarray(t, dtype=float) - self.k * x_leg
        return self.current + self.velocity_amplitude(s) * np.cos(th)

    def acceleration(self, s, t, x_leg: float = 0.0) -> np.ndarray:
        """a(s, t) = -w U(s) sin(w t - k X), m/s^2 (local, linear theory)."""
        th = self.w * np.asarray(t, dtype=float) - self.k * x_leg
        return -self.w * self.velocity_amplitude(s) * np.sin(th)


def morison_per_length(v_rel, a_water, *, rho: float, cd: float, cm: float, diameter: float):
    """Morison force per unit length on a cylinder, N/m (no added mass on the structure).

    F = 1/2 rho Cd D |v_rel| v_rel + rho Cm (pi D^2 / 4) a_water, with the relative velocity
    v_rel (m/s, water minus structure) and the water acceleration a_water (m/s^2); arrays
    broadcast.
    """
    v = np.asarray(v_rel, dtype=float)
    a = np.asarray(a_water, dtype=float)
    return 0.5 * rho * cd * diameter * np.abs(v) * v + rho * cm * 0.25 * math.pi * diameter**2 * a


# --------------------------------------------------------------------------- mode shapes
def _cantilever_beta_l(order: int) -> float:
    """n-th root of cos(x) cosh(x) = -1 (Euler-Bernoulli cantilever), in ((n-1) pi, n pi)."""
    lo, hi = (order - 1) * math.pi, order * math.pi

    def g(x: float) -> float:  # cos x + 1/cosh x: same roots, no overflow
        return math.cos(x) + 1.0 / math.cosh(x)

    glo = g(lo)
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        gm = g(mid)
        if (gm > 0.0) == (glo > 0.0):
            lo, glo = mid, gm
        else:
            hi = mid
        if hi - lo < 1e-15 * hi:
            break
    return 0.5 * (lo + hi)


@dataclass(frozen=True)
class ModeShape:
    """One mode's shape psi(s) along the height s (m above the seabed); any scale.

    Attributes
    ----------
    shape : ``"cantilever"`` (Euler-Bernoulli cantilever mode ``order``, clamped at s = 0,
        free at s = ``length``), ``"shear"`` (shear-beam cantilever,
        sin((2 order - 1) pi s / (2 length))) or ``"table"`` (``s``, ``values``
        interpolated linearly)
    order : mode number of the analytic shapes (>= 1)
    length : height of the analytic shapes' free end, m (> 0); psi is defined on [0, length]
    s, values : table points (m, strictly increasing, from 0) and psi there
    """

    shape: str
    order: int = 1
    length: float = 0.0
    s: tuple[float, ...] = ()
    values: tuple[float, ...] = ()

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        if self.shape not in SHAPES:
            raise WaveError(f"mode.shape: expected one of {', '.join(SHAPES)}, "
                            f"got {self.shape!r}")
        if self.shape == "table":
            s = _floats("mode.s", self.s)
            v = _floats("mode.values", self.values)
            if len(s) < 2 or len(v) != len(s):
                raise WaveError(f"mode.values: expected {len(s)} values for the {len(s)} "
                                "table points (at least 2)")
            if s[0] != 0.0 or np.any(np.diff(s) <= 0.0):
                raise WaveError("mode.s: table heights must start at 0 m and increase")
            set_(self, "s", s)
            set_(self, "values", v)
        else:
            set_(self, "order", _int("mode.order", self.order, 1))
            set_(self, "length", _pos("mode.length", self.length, "m"))

    @property
    def top(self) -> float:
        """Highest s (m) where psi is defined."""
        return self.s[-1] if self.shape == "table" else self.length

    def __call__(self, s) -> np.ndarray:
        """psi at heights s (m, within [0, top]); same shape as s."""
        s = np.asarray(s, dtype=float)
        if self.shape == "table":
            return np.interp(s, self.s, self.values)
        L = self.length
        if self.shape == "shear":
            return np.sin((2 * self.order - 1) * math.pi * s / (2.0 * L))
        bl = _cantilever_beta_l(self.order)
        b = bl / L
        sig = (math.cosh(bl) + math.cos(bl)) / (math.sinh(bl) + math.sin(bl))
        bs = b * s
        return np.cosh(bs) - np.cos(bs) - sig * (np.sinh(bs) - np.sin(bs))


@dataclass(frozen=True)
class Floor:
    """An output level: ``name`` and ``elevation`` (m above the seabed)."""

    name: str
    elevation: float

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name:
            raise WaveError(f"floor.name: expected a non-empty string, got {self.name!r}")
        object.__setattr__(self, "elevation",
                           _nonneg(f"floor {self.name}.elevation", self.elevation, "m"))


@dataclass(frozen=True)
class Jacket:
    """The jacket as the wave force sees it (SI units).

    Attributes
    ----------
    n_legs : number of vertical legs (>= 1)
    leg_x : (n_legs,) leg positions along the wave direction, m (phase k X per leg)
    diameter : effective diameter D, m (> 0): drag width and inertia area pi D^2 / 4
    cd, cm : drag and inertia coefficients (>= 0)
    tmd_elevation : height of the deck/TMD above the seabed, m
    modes : (N,) mode shapes psi_i(s), any scale
    phi : (N,) mode-shape values at the TMD (eq. (1)); Phi_i = phi_i psi_i / psi_i(s_TMD)
    floors : output levels (floor j: y_j = sum_i Phi_i(s_j) z_i)
    quadrature_points : Gauss-Legendre nodes on [0, h] (>= 1)
    uncalibrated : names of the values that are placeholders, not source values
    """

    n_legs: int
    diameter: float
    cd: float
    cm: float
    tmd_elevation: float
    modes: tuple[ModeShape, ...]
    phi: tuple[float, ...]
    floors: tuple[Floor, ...] = ()
    leg_x: tuple[float, ...] = ()
    quadrature_points: int = 16
    uncalibrated: tuple[str, ...] = field(default=(), compare=False)

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        n_legs = _int("jacket.n_legs", self.n_legs, 1)
        set_(self, "n_legs", n_legs)
        set_(self, "diameter", _pos("jacket.diameter", self.diameter, "m"))
        set_(self, "cd", _nonneg("jacket.cd", self.cd, ""))
        set_(self, "cm", _nonneg("jacket.cm", self.cm, ""))
        set_(self, "tmd_elevation", _pos("jacket.tmd_elevation", self.tmd_elevation, "m"))
        set_(self, "quadrature_points",
             _int("jacket.quadrature_points", self.quadrature_points, 1))
        leg_x = _floats("jacket.leg_x", self.leg_x) if len(self.leg_x) else (0.0,) * n_legs
        if len(leg_x) != n_legs:
            raise WaveError(f"jacket.leg_x: expected {n_legs} positions (one per leg), "
                            f"got {len(leg_x)}")
        set_(self, "leg_x", leg_x)
        modes = tuple(self.modes)
        if not modes or not all(isinstance(m, ModeShape) for m in modes):
            raise WaveError("jacket.modes: expected at least one ModeShape")
        set_(self, "modes", modes)
        phi = _floats("jacket.phi", self.phi)
        if len(phi) != len(modes):
            raise WaveError(f"jacket.phi: expected {len(modes)} values (one per mode), "
                            f"got {len(phi)}")
        set_(self, "phi", phi)
        floors = tuple(self.floors)
        if not all(isinstance(f, Floor) for f in floors):
            raise WaveError("jacket.floors: expected Floor entries")
        set_(self, "floors", floors)
        set_(self, "uncalibrated", tuple(str(u) for u in self.uncalibrated))
        top = max([self.tmd_elevation] + [f.elevation for f in floors])
        for i, m in enumerate(modes):
            if m.top < top:
                raise WaveError(f"jacket.modes[{i}]: shape defined up to {m.top:g} m, below "
                                f"the highest floor/TMD at {top:g} m")
            ref = float(m(self.tmd_elevation))
            big = float(np.max(np.abs(m(np.linspace(0.0, m.top, 201)))))
            if not abs(ref) > 1e-9 * big:
                raise WaveError(f"jacket.modes[{i}]: shape is zero at the TMD elevation "
                                f"{self.tmd_elevation:g} m (cannot match phi{i + 1})")

    @property
    def n_modes(self) -> int:
        return len(self.modes)

    def mode_shapes(self, s) -> np.ndarray:
        """Phi ``(N, *s.shape)``: mass-normalised shapes at heights s (m); Phi_i(s_TMD) = phi_i."""
        s = np.asarray(s, dtype=float)
        out = np.empty((self.n_modes, *s.shape))
        for i, m in enumerate(self.modes):
            out[i] = self.phi[i] * m(s) / float(m(self.tmd_elevation))
        return out

    def floor_matrix(self) -> np.ndarray:
        """(n_floors, N): floor j's displacement y_j = sum_i Phi_i(s_j) z_i (m)."""
        s = np.array([f.elevation for f in self.floors], dtype=float)
        return self.mode_shapes(s).T.copy()

    @property
    def floor_names(self) -> tuple[str, ...]:
        return tuple(f.name for f in self.floors)

    def quadrature(self, depth: float) -> tuple[np.ndarray, np.ndarray]:
        """Gauss-Legendre nodes s_q (m) and weights (m) on [0, depth], (nq,) each."""
        xg, wg = np.polynomial.legendre.leggauss(self.quadrature_points)
        return 0.5 * depth * (xg + 1.0), 0.5 * depth * wg


# --------------------------------------------------------------------------- TOML
def _section(data: dict, name: str, src: str) -> dict:
    sec = data.get(name)
    if not isinstance(sec, dict):
        raise WaveError(f"{src}: missing table [{name}]")
    return sec


_WAVE_KEYS = ("height", "depth", "wavelength", "wavenumber", "frequency", "current", "rho",
              "g", "kinematics")
_JACKET_KEYS = ("n_legs", "leg_x", "diameter", "cd", "cm", "tmd_elevation",
                "quadrature_points")
_MODE_KEYS = ("shape", "order", "length", "s", "values", "phi_tmd", "note")


def _no_unknown(sec: dict, known: tuple[str, ...], where: str) -> None:
    for k in sec:
        if k not in known:
            raise WaveError(f"{where}.{k}: unknown key (known: {', '.join(known)})")


def description_from_dict(data: dict, src: str = "<dict>") -> tuple[WaveSpec, Jacket]:
    """Build (WaveSpec, Jacket) from the parsed TOML layout of ``data/jacket_paper.toml``."""
    wave = dict(_section(data, "wave", src))
    _no_unknown(wave, _WAVE_KEYS, "wave")
    if "wavelength" in wave and "wavenumber" in wave:
        raise WaveError("wave.wavelength: give wavelength or wavenumber, not both")
    if "wavelength" in wave:
        wave["wavenumber"] = 2.0 * math.pi / _pos("wave.wavelength", wave.pop("wavelength"), "m")
    ws = WaveSpec(**wave)
    jac = dict(_section(data, "jacket", src))
    _no_unknown(jac, _JACKET_KEYS, "jacket")
    modes_raw = data.get("modes")
    if not isinstance(modes_raw, list) or not modes_raw:
        raise WaveError(f"{src}: missing [[modes]] entries")
    modes, phi = [], []
    for i, m in enumerate(modes_raw):
        m = dict(m)
        _no_unknown(m, _MODE_KEYS, f"modes[{i}]")
        if "phi_tmd" not in m:
            raise WaveError(f"modes[{i}].phi_tmd: missing (the mode's value at the TMD)")
        phi.append(m.pop("phi_tmd"))
        m.pop("note", None)
        try:
            modes.append(ModeShape(**m))
        except WaveError as e:
            raise WaveError(f"modes[{i}]: {e}") from None
    floors = []
    for i, f in enumerate(data.get("floors", [])):
        try:
            floors.append(Floor(name=f["name"], elevation=f["elevation"]))
        except KeyError as e:
            raise WaveError(f"floors[{i}].{e.args[0]}: missing") from None
    unc = data.get("uncalibrated", [])
    if not isinstance(unc, list):
        raise WaveError("uncalibrated: expected a list of names")
    jacket = Jacket(modes=tuple(modes), phi=tuple(phi), floors=tuple(floors),
                    uncalibrated=tuple(unc), **jac)
    return ws, jacket


def load_description(path: str | Path | None = None) -> tuple[WaveSpec, Jacket]:
    """Read a jacket/wave TOML file (None: the packaged :data:`DEFAULT_JACKET`)."""
    if path is None:
        src = f"jacketctl/data/{DEFAULT_JACKET}"
        text = (resources.files("jacketctl") / "data" / DEFAULT_JACKET).read_bytes()
    else:
        src = str(path)
        try:
            text = Path(path).read_bytes()
        except OSError as e:
            raise WaveError(f"cannot read jacket file {src}: {e.strerror}") from None
    return description_from_dict(parse_toml(text, src, WaveError), src)


# --------------------------------------------------------------------------- packing
def pack_params(wave: WaveSpec, jacket: Jacket) -> np.ndarray:
    """The float64 array read by ``jacketctl.simulation.kernel.force_eval`` (kind ``wave``).

    Layout: [w, U_ow, rho Cd D / 2, rho Cm (pi D^2 / 4) w], then one entry of 4 + N values
    per (leg group, Gauss node): [legs * weight (m), U(s_q) (m/s), cos(k X), sin(k X),
    Phi_1(s_q) .. Phi_N(s_q)]. Legs at the same position X form one group (the count
    multiplies the weight); the kernel gets cos/sin(w t - k X) from one cos/sin(w t) per
    call, so it needs no loop over groups.
    """
    s, wq = jacket.quadrature(wave.depth)
    k = wave.k
    groups: dict[float, int] = {}
    for xl in jacket.leg_x:
        groups[xl] = groups.get(xl, 0) + 1
    head = np.array([wave.w, wave.current, 0.5 * wave.rho * jacket.cd * jacket.diameter,
                     wave.rho * jacket.cm * 0.25 * math.pi * jacket.diameter**2 * wave.w])
    U = wave.velocity_amplitude(s)
    Phi = jacket.mode_shapes(s)  # (N, nq)
    entries = []
    for xl, cnt in groups.items():
        e = np.empty((s.size, 4 + jacket.n_modes))
        e[:, 0] = cnt * wq
        e[:, 1] = U
        e[:, 2] = math.cos(k * xl)
        e[:, 3] = math.sin(k * xl)
        e[:, 4:] = Phi.T
        entries.append(e.ravel())
    return np.concatenate([head, *entries])


def modal_force(wave: WaveSpec, jacket: Jacket, t, zdot) -> np.ndarray:
    """Reference evaluation of f = [f_1..f_N] (units of eq. (3)) at times t and modal velocities.

    t : (m,) times, s;  zdot : (m, N) modal velocities z_i' (mass-normalised units).
    Returns (m, N). Plain numpy, written independently of the compiled kernel.
    """
    t = np.atleast_1d(np.asarray(t, dtype=float))
    zdot = np.atleast_2d(np.asarray(zdot, dtype=float))
    s, wq = jacket.quadrature(wave.depth)
    Phi = jacket.mode_shapes(s)  # (N, nq)
    v_struct = zdot @ Phi  # (m, nq): structure velocity at the nodes
    out = np.zeros((t.size, jacket.n_modes))
    for xl in jacket.leg_x:
        u = wave.velocity(s[None, :], t[:, None], xl)
        a = wave.acceleration(s[None, :], t[:, None], xl)
        F = morison_per_length(u - v_struct, a, rho=wave.rho, cd=jacket.cd, cm=jacket.cm,
                               diameter=jacket.diameter)
        out += (F * wq) @ Phi.T
    return out


def external_bound(wave: WaveSpec, jacket: Jacket) -> float:
    """A bound of ||f(0, t)||_inf over t (units of f): |cos|, |sin| <= 1 node by node.

    Holds for the quadrature sum the kernel evaluates (Gauss-Legendre weights are > 0).
    """
    s, wq = jacket.quadrature(wave.depth)
    U = np.abs(wave.velocity_amplitude(s))
    F = (0.5 * wave.rho * jacket.cd * jacket.diameter * (abs(wave.current) + U) ** 2
         + wave.rho * jacket.cm * 0.25 * math.pi * jacket.diameter**2 * wave.w * U)
    Phi = np.abs(jacket.mode_shapes(s))
    return float(jacket.n_legs * np.max(Phi @ (wq * F)))


# --------------------------------------------------------------------------- diagnostic
@dataclass(frozen=True)
class SelfExcitation:
    """Size of the wave force's parts along a trajectory (2-norms, as in eq. (5)).

    Attributes
    ----------
    max_ratio : max_t ||f(x,t) - f(0,t)|| / ||x||, the motion-dependent part's gain
        (units of f per unit state), over the points with x != 0
    t_max_ratio : time of that maximum, s
    mu : the bound the controller was designed for (eq. (5)), or None
    within_mu : max_ratio <= mu (None without mu)
    external_max : max_t ||f(0, t)||, the external part (5) cannot cover (units of f)
    motion_max : max_t ||f(x,t) - f(0,t)|| (units of f)
    state_max : max_t ||x||
    n_points : number of (t, x) points evaluated
    """

    max_ratio: float
    t_max_ratio: float
    mu: float | None
    within_mu: bool | None
    external_max: float
    motion_max: float
    state_max: float
    n_points: int

    def summary(self) -> str:
        mu = "" if self.mu is None else (
            f" vs mu = {self.mu:g} ({'within' if self.within_mu else 'EXCEEDS'})")
        return (f"motion-dependent part: max ||f(x,t)-f(0,t)||/||x|| = {self.max_ratio:.4g} "
                f"at t = {self.t_max_ratio:g} s{mu}; external part max ||f(0,t)|| = "
                f"{self.external_max:.4g} (not covered by (5))")


def self_excitation(force, run, x=None, *, mu: float | None = None, stride: int = 1,
                    chunk: int = 20000) -> SelfExcitation:
    """Split the wave force along a trajectory into its external and motion-dependent parts.

    Parameters
    ----------
    force : a ``jacketctl.model.forces.MorisonWave``
    run : a ``SimulationResult`` (its t, x are used), or the times t (m,), s, with ``x``
    x : (m, n) states when ``run`` is the times
    mu : the bound of eq. (5) the controller was designed for (reported next to the ratio)
    stride : use every stride-th point

    What this shows: f(0, t) != 0, so ||f|| <= mu ||x|| (5) never holds for this force;
    the most it can satisfy is ||f(x,t) - f(0,t)|| <= mu ||x||, which the returned
    ``max_ratio <= mu`` checks on this trajectory only (drag grows quadratically in the
    structure's velocity, so no mu holds for all states).
    """
    if hasattr(run, "t") and hasattr(run, "x"):
        t, xs = run.t, run.x
    else:
        if x is None:
            raise ValueError("self_excitation: give a SimulationResult, or times t and states x")
        t, xs = run, x
    t = np.asarray(t, dtype=float)
    xs = np.asarray(xs, dtype=float)
    if t.ndim != 1 or xs.ndim != 2 or xs.shape[0] != t.size:
        raise ValueError(f"self_excitation: expected t (m,) and x (m, n), got {t.shape}, "
                         f"{xs.shape}")
    if isinstance(stride, bool) or int(stride) != stride or stride < 1:
        raise ValueError(f"stride: expected an integer >= 1, got {stride!r}")
    t, xs = t[::stride], xs[::stride]
    n_modes = force.jacket.n_modes
    best, t_best, ext, mot, smax = 0.0, float(t[0]) if t.size else 0.0, 0.0, 0.0, 0.0
    for a in range(0, t.size, chunk):
        tc, xc = t[a : a + chunk], xs[a : a + chunk]
        zdot = xc[:, 1 : 2 * n_modes : 2]
        f = force.evaluate(tc, xc)
        f0 = modal_force(force.wave, force.jacket, tc, np.zeros_like(zdot))
        dn = np.linalg.norm(f - f0, axis=1)
        xn = np.linalg.norm(xc, axis=1)
        ext = max(ext, float(np.max(np.linalg.norm(f0, axis=1))))
        mot = max(mot, float(np.max(dn)))
        smax = max(smax, float(np.max(xn)))
        ok = xn > 0.0
        if np.any(ok):
            r = np.where(ok, dn / np.where(ok, xn, 1.0), -1.0)
            i = int(np.argmax(r))
            if r[i] > best:
                best, t_best = float(r[i]), float(tc[i])
    within = None if mu is None else bool(best <= mu)
    return SelfExcitation(max_ratio=best, t_max_ratio=t_best, mu=mu, within_mu=within,
                          external_max=ext, motion_max=mot, state_max=smax, n_points=t.size)


def with_overrides(wave: WaveSpec, jacket: Jacket, overrides: dict[str, Any]):
    """(wave, jacket) with flat keys replaced (the ``wave:...:key=value`` spec fields)."""
    wkw: dict[str, Any] = {}
    jkw: dict[str, Any] = {}
    wave_fields = {f.name for f in fields(WaveSpec)}
    for key, v in overrides.items():
        if key == "wavelength":
            wkw["wavenumber"] = None if v is None else 2.0 * math.pi / _pos("wavelength", v, "m")
        elif key in wave_fields:
            wkw[key] = v
        elif key in ("diameter", "cd", "cm", "tmd_elevation", "quadrature_points", "phi"):
            jkw[key] = tuple(v) if key == "phi" else v
        else:
            raise WaveError(f"{key}: not an overridable wave/jacket value")
    return replace(wave, **wkw), replace(jacket, **jkw)


# --------------------------------------------------------------------------- irregular seas
def _airy_ratio(k: np.ndarray, s: np.ndarray, depth: float) -> np.ndarray:
    """cosh(k s) / sinh(k h) for k (M,) 1/m and heights s (Q,) m -> (M, Q), overflow-free.

    Written with exponentials of k (s - h) <= 0, because short components (k h ~ 800 at
    10 rad/s) overflow cosh and sinh separately.
    """
    k = np.asarray(k, dtype=float)[:, None]
    s = np.asarray(s, dtype=float)[None, :]
    return (np.exp(k * (s - depth)) + np.exp(-k * (s + depth))) / (1.0 - np.exp(-2.0 * k * depth))


def sea_components(sea, wave: WaveSpec) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(w, a, phase, k), each (M,): the sea's Airy components with k from dispersion at the
    wave's depth and g (rad/s, m, rad, 1/m)."""
    w, a, phase = sea.discretise()
    k = np.array([dispersion_k(float(wi), wave.depth, wave.g) for wi in w])
    return w, a, phase, k


def pack_irregular_params(sea, wave: WaveSpec, jacket: Jacket) -> np.ndarray:
    """The float64 array read by ``jacketctl.simulation.kernel.force_eval`` (kind ``sea``).

    ``sea`` is a :class:`jacketctl.model.seas.SeaState`; from ``wave`` only depth, current, rho
    and g are used (height, frequency and kinematics belong to the regular wave).

    Layout: [M, E, rho Cd D / 2, rho Cm pi D^2 / 4, U_ow, w_1 .. w_M], then E entries (leg
    group x Gauss node) of stride 1 + N + 2 M: [legs * weight (m), Phi_1(s) .. Phi_N(s),
    (P_m, Q_m) for each component m], with P_m + i Q_m = U_m(s) exp(i psi_m),
    U_m(s) = a_m w_m cosh(k_m s)/sinh(k_m h) and psi_m = phase_m - k_m X. The kernel then
    needs one cos/sin(w_m t) per component per call (trig addition), not one per entry:
    u = U_ow + sum_m (P_m cos w_m t - Q_m sin w_m t),
    a = -sum_m w_m (P_m sin w_m t + Q_m cos w_m t).
    """
    w, a, phase, k = sea_components(sea, wave)
    s, wq = jacket.quadrature(wave.depth)
    U = (a * w)[:, None] * _airy_ratio(k, s, wave.depth)  # (M, nq)
    Phi = jacket.mode_shapes(s)  # (N, nq)
    groups: dict[float, int] = {}
    for xl in jacket.leg_x:
        groups[xl] = groups.get(xl, 0) + 1
    M, nm = w.size, jacket.n_modes
    head = np.concatenate([[float(M), float(s.size * len(groups)),
                            0.5 * wave.rho * jacket.cd * jacket.diameter,
                            wave.rho * jacket.cm * 0.25 * math.pi * jacket.diameter**2,
                            wave.current], w])
    entries = []
    for xl, cnt in groups.items():
        psi = phase - k * xl
        e = np.empty((s.size, 1 + nm + 2 * M))
        e[:, 0] = cnt * wq
        e[:, 1 : 1 + nm] = Phi.T
        e[:, 1 + nm :: 2] = (U * np.cos(psi)[:, None]).T
        e[:, 2 + nm :: 2] = (U * np.sin(psi)[:, None]).T
        entries.append(e.ravel())
    return np.concatenate([head, *entries])


def irregular_modal_force(sea, wave: WaveSpec, jacket: Jacket, t, zdot) -> np.ndarray:
    """Reference f = [f_1..f_N] for an irregular sea at times t (m,) s and modal velocities
    zdot (m, N) -> (m, N). Plain numpy, summing cos(w t - k X + phase) directly (written
    independently of :func:`pack_irregular_params` and the compiled kernel)."""
    t = np.atleast_1d(np.asarray(t, dtype=float))
    zdot = np.atleast_2d(np.asarray(zdot, dtype=float))
    w, a, phase, k = sea_components(sea, wave)
    s, wq = jacket.quadrature(wave.depth)
    Phi = jacket.mode_shapes(s)
    ratio = np.array([[math.cosh(ki * si) / math.sinh(ki * wave.depth) if ki * wave.depth < 700
                       else math.exp(ki * (si - wave.depth)) for si in s] for ki in k])  # (M, nq)
    v_struct = zdot @ Phi
    out = np.zeros((t.size, jacket.n_modes))
    for xl in jacket.leg_x:
        th = w[None, :] * t[:, None] - k[None, :] * xl + phase[None, :]  # (m, M)
        u = wave.current + (np.cos(th) * (a * w)) @ ratio  # (m, nq)
        acc = -(np.sin(th) * (a * w * w)) @ ratio
        F = morison_per_length(u - v_struct, acc, rho=wave.rho, cd=jacket.cd, cm=jacket.cm,
                               diameter=jacket.diameter)
        out += (F * wq) @ Phi.T
    return out


def irregular_external_bound(sea, wave: WaveSpec, jacket: Jacket) -> float:
    """A bound of ||f(0, t)||_inf over t for the irregular sea (units of f): every component
    at its crest at once (sum of the amplitudes), node by node."""
    w, a, _, k = sea_components(sea, wave)
    s, wq = jacket.quadrature(wave.depth)
    ratio = _airy_ratio(k, s, wave.depth)
    Uv = (a * w) @ ratio
    Ua = (a * w * w) @ ratio
    F = (0.5 * wave.rho * jacket.cd * jacket.diameter * (abs(wave.current) + Uv) ** 2
         + wave.rho * jacket.cm * 0.25 * math.pi * jacket.diameter**2 * Ua)
    Phi = np.abs(jacket.mode_shapes(s))
    return float(jacket.n_legs * np.max(Phi @ (wq * F)))
