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

Morison force per unit length on one vertical member (N/m), drag on the relative velocity::

    F(s, t) = 1/2 rho Cd D |v_r| v_r + rho Cm (pi D^2 / 4) a(s, t),
    v_r = u(s, t) - sum_i Phi_i(s) z_i'                                       (structure velocity)

No added mass in f: the term -(Cm - 1) rho (pi D^2/4) x_struct'' belongs on the mass side of
the equations (it changes M); by default it is left out, and the option ``added_mass =
"legs"`` (:func:`added_mass_matrix`, :func:`wet_modes`,
:func:`jacketctl.model.forces.wet_model`) puts it there.

The jacket's geometry is a set of vertical members (:class:`Member`): each at its position
X along the wave direction, from its bottom to its top elevation (m above the seabed), with
its diameter D, Cd, Cm, marine growth t (hydrodynamic diameter D + 2 t for drag, inertia and
added mass) and a count of identical members. Each is wetted over [bottom, min(top, h)]
by default; ``kinematics_above_swl`` = ``"wheeler"`` or ``"extrapolation"`` wets it to
min(top, h + eta) (:func:`kinematics_above_swl`; in the numpy reference and in the compiled
kernel, :func:`pack_surface_params`, :func:`pack_irregular_surface_params`). The legacy form
(``n_legs`` identical legs of one diameter, Cd, Cm over [0, h] at ``leg_x``) is read as
n_legs such members. Inclined and horizontal braces are not modelled.

Modal force, in the units of eq. (3) (modal force per unit modal mass)::

    f_i(x, t) = sum_members count int_wet Phi_i(s) F(s, t) ds                      (3), (4)

Convention: the modal coordinates z_i are mass-normalised (Phi_i^T M Phi_i = 1), so the
projection needs no division by a modal mass. Each mode's shape is given as a function
psi_i(s) of any scale and scaled so that it matches the platform's value at the TMD:
Phi_i(s) = phi_i psi_i(s) / psi_i(s_TMD), hence Phi_i(s_TMD) = phi_i exactly (eq. (1)'s
phi1, phi2). Floor j's displacement is y_j = sum_i Phi_i(s_j) z_i (the output map).

The integral is evaluated by Gauss-Legendre quadrature with ``quadrature_points`` nodes on
[0, h] (``"auto"``: from the shortest component, :func:`auto_quadrature_points`), per
member on its wetted part (:meth:`Jacket.member_points`, :meth:`Jacket.nodes`).
Waves outside linear theory's range warn (:class:`WaveSteepnessWarning`), never refuse.
The integrand has a kink where v_r changes sign along the leg (|v_r| v_r), so the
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
import warnings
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
    "WaveSteepnessWarning",
    "BREAKING_STEEPNESS",
    "SEA_STEEPNESS_LIMIT",
    "wave_steepness",
    "sea_steepness",
    "check_wave_steepness",
    "check_sea_steepness",
    "QUADRATURE_AUTO_LADDER",
    "QUADRATURE_AUTO_RTOL",
    "auto_quadrature_points",
    "ADDED_MASS",
    "added_mass_matrix",
    "wet_modes",
    "ABOVE_SWL",
    "surface_elevation",
    "kinematics_above_swl",
    "ModeTable",
    "mode_table",
    "MODE_TABLE_RTOL",
    "MODE_TABLE_MAX_INTERVALS",
    "pack_surface_params",
    "pack_irregular_surface_params",
    "check_sea_surface",
    "SURFACE_CHECK_MISS",
]

KINEMATICS = ("engineering", "potential")
#: ``kinematics_above_swl`` choices (free-surface kinematics above the still-water level).
ABOVE_SWL = ("none", "wheeler", "extrapolation")
SHAPES = ("cantilever", "shear", "table", "combination")
G_STANDARD = 9.80665  # m/s^2; our choice (the source gives no g)
#: The packaged jacket description (``wave`` without a file).
DEFAULT_JACKET = "jacket_paper.toml"


class WaveError(ValueError):
    """A wave or jacket description that is not valid (the message names the field)."""


class WaveSteepnessWarning(UserWarning):
    """A wave or sea state outside the range of linear (Airy) theory: steeper than the
    breaking limit (regular wave) or than the observed limit of sea states (irregular sea).
    A warning, never a refusal: the source's own wave is one (module docstring)."""


#: Breaking limit of a regular wave's steepness H / L in deep water (Michell, 1893); in
#: finite depth Miche's form BREAKING_STEEPNESS tanh(k h) is used.
BREAKING_STEEPNESS = 1.0 / 7.0
#: Largest significant steepness Hs / Lp of observed wind seas (Lp the linear wavelength at
#: the peak period Tp), the limit DNV-RP-C205 (section 3.5.5) states for design sea states.
SEA_STEEPNESS_LIMIT = 1.0 / 15.0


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


def morison_per_length(v_rel, a_water, *, rho: float, cd: float | np.ndarray,
                       cm: float | np.ndarray, diameter: float | np.ndarray) -> np.ndarray:
    """Morison force per unit length on a cylinder, N/m (no added mass on the structure).

    F = 1/2 rho Cd D |v_rel| v_rel + rho Cm (pi D^2 / 4) a_water, with the relative velocity
    v_rel (m/s, water minus structure) and the water acceleration a_water (m/s^2); arrays
    broadcast, the coefficients and the diameter D (m) included (per node).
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
    s, values : table points (m, strictly increasing, from 0) and psi there; for
        ``"combination"`` (psi = sum_j values[j] parts[j](s), the wet modes of
        :func:`jacketctl.model.forces.wet_model`) the coefficients
    parts : the shapes a ``"combination"`` sums
    """

    shape: str
    order: int = 1
    length: float = 0.0
    s: tuple[float, ...] = ()
    values: tuple[float, ...] = ()
    parts: tuple[ModeShape, ...] = ()

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        if self.shape not in SHAPES:
            raise WaveError(f"mode.shape: expected one of {', '.join(SHAPES)}, "
                            f"got {self.shape!r}")
        if self.shape == "combination":
            parts = tuple(self.parts)
            v = _floats("mode.values", self.values)
            if not parts or len(v) != len(parts) or not all(
                    isinstance(p, ModeShape) for p in parts):
                raise WaveError("mode.parts: a combination needs ModeShape parts and one "
                                "coefficient (values) per part")
            set_(self, "parts", parts)
            set_(self, "values", v)
        elif self.shape == "table":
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
        if self.shape == "combination":
            return min(p.top for p in self.parts)
        return self.s[-1] if self.shape == "table" else self.length

    def __call__(self, s) -> np.ndarray:
        """psi at heights s (m, within [0, top]); same shape as s."""
        s = np.asarray(s, dtype=float)
        if self.shape == "combination":
            return sum(c * p(s) for c, p in zip(self.values, self.parts, strict=True))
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

    def breakpoints(self) -> tuple[float, ...]:
        """Heights (m) inside (0, top) where psi is not smooth: a table's interior points
        (a combination: its parts'); none for the analytic shapes."""
        if self.shape == "combination":
            return tuple(sorted({b for p in self.parts for b in p.breakpoints()}))
        return tuple(self.s[1:-1]) if self.shape == "table" else ()

    def fourth_derivative_bound(self) -> float:
        """A bound of |psi''''(s)| over [0, top] away from :meth:`breakpoints` (1/m^4 times
        psi's unit).

        Cantilever: psi'''' = b^4 psi (b = beta_n / length, Euler-Bernoulli), and
        |psi| <= max(1, |cosh(bL) - sig sinh(bL)|) + 1 + |sig| (cosh x - sig sinh x is
        convex or monotone, so its largest modulus on [0, bL] is at an end). Shear:
        ((2n - 1) pi / (2 length))^4. Table: 0 (linear between its points). Combination:
        sum_j |c_j| bound_j.
        """
        if self.shape == "combination":
            return float(sum(abs(c) * p.fourth_derivative_bound()
                             for c, p in zip(self.values, self.parts, strict=True)))
        if self.shape == "table":
            return 0.0
        L = self.length
        if self.shape == "shear":
            return ((2 * self.order - 1) * math.pi / (2.0 * L)) ** 4
        bl = _cantilever_beta_l(self.order)
        sig = (math.cosh(bl) + math.cos(bl)) / (math.sinh(bl) + math.sin(bl))
        amp = max(1.0, abs(math.cosh(bl) - sig * math.sinh(bl))) + 1.0 + abs(sig)
        return (bl / L) ** 4 * amp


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


#: Fewest Gauss nodes a member shorter than the water depth gets (``quadrature_points`` an
#: integer: the count is scaled by the member's wetted length, but never below this).
MIN_MEMBER_POINTS = 4


@dataclass(frozen=True, kw_only=True)
class Member:
    """A vertical member of the jacket as the wave force sees it (SI units).

    Only vertical members are modelled (legs, vertical piles, conductors, risers): the load
    is the Morison force per unit length on a vertical cylinder, integrated along its wetted
    height. Inclined and horizontal braces are out of scope (their load needs the velocity
    component normal to the member's axis and its projection on the horizontal).

    Attributes
    ----------
    x : position along the wave direction, m (the phase k X)
    bottom : lower end, m above the seabed (>= 0)
    top : upper end, m above the seabed (> bottom), or None: through the free surface.
        The wetted part is [bottom, min(top, h)] (clipped to [0, h]; with
        ``kinematics_above_swl`` it reaches to min(top, h + eta)); a member entirely
        above the water carries no load
    diameter : structural (outer) diameter D, m (> 0)
    cd, cm : drag and inertia coefficients (>= 0)
    marine_growth : thickness t of the marine growth, m (>= 0): the hydrodynamic diameter
        is D + 2 t, for drag (width), inertia and added mass (area)
    count : number of identical members at this position (>= 1): the load is multiplied
    name : label (error messages, tables)
    """

    x: float = 0.0
    bottom: float = 0.0
    top: float | None = None
    diameter: float
    cd: float
    cm: float
    marine_growth: float = 0.0
    count: int = 1
    name: str = ""

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        if not isinstance(self.name, str):
            raise WaveError(f"member.name: expected a string, got {self.name!r}")
        w = f"member {self.name}" if self.name else "member"
        set_(self, "x", _num(f"{w}.x", self.x))
        set_(self, "bottom", _nonneg(f"{w}.bottom", self.bottom, "m"))
        if self.top is not None:
            top = _num(f"{w}.top", self.top)
            if top <= self.bottom:
                raise WaveError(f"{w}.top: must be above the bottom ({self.bottom:g} m), "
                                f"got {top:g}")
            set_(self, "top", top)
        set_(self, "diameter", _pos(f"{w}.diameter", self.diameter, "m"))
        set_(self, "cd", _nonneg(f"{w}.cd", self.cd, ""))
        set_(self, "cm", _nonneg(f"{w}.cm", self.cm, ""))
        set_(self, "marine_growth", _nonneg(f"{w}.marine_growth", self.marine_growth, "m"))
        set_(self, "count", _int(f"{w}.count", self.count, 1))

    @property
    def diameter_eff(self) -> float:
        """Hydrodynamic diameter D + 2 t, m (drag width, inertia and added-mass area)."""
        return self.diameter + 2.0 * self.marine_growth

    def wetted(self, depth: float) -> tuple[float, float] | None:
        """The wetted interval [bottom, min(top, depth)] (m above the seabed), or None when
        the member lies above the mean water level."""
        b = depth if self.top is None else min(self.top, depth)
        return (self.bottom, b) if b > self.bottom else None

    def _key(self) -> tuple:
        # what makes two members load alike (count and name aside): merged in nodes()
        return (self.x, self.bottom, self.top, self.diameter, self.cd, self.cm,
                self.marine_growth)


class _LegacyMembers(tuple):
    """The members a Jacket derived from its legacy fields (n_legs, leg_x, diameter, cd, cm).

    A marker: ``dataclasses.replace(jacket, cd=...)`` passes the old members back to
    __init__, and this type tells __post_init__ to derive them again from the (changed)
    legacy fields instead of reading them as members given by the caller.
    """

    __slots__ = ()


@dataclass(frozen=True, eq=False)  # arrays: no element-wise == between node sets
class NodeSet:
    """The jacket's quadrature nodes for the wave force: one entry per (member group, Gauss
    node), plain float64 arrays of shape (Q,).

    The modal force of eq. (3) is sum_q weight_q Phi_i(s_q) F_q with the Morison load per
    unit length F_q at node q (:func:`morison_per_length` with the node's ``diameter``,
    ``cd``, ``cm``).

    Attributes
    ----------
    s : node heights, m above the seabed
    weight : Gauss weight times the member count, m
    x : member position along the wave direction, m
    diameter : hydrodynamic diameter D + 2 t, m
    cd, cm : drag and inertia coefficients
    member : index (into ``Jacket.members``) of the member the node belongs to (members
        that load alike are merged into the first one, their counts summed)
    """

    s: np.ndarray
    weight: np.ndarray
    x: np.ndarray
    diameter: np.ndarray
    cd: np.ndarray
    cm: np.ndarray
    member: np.ndarray

    @property
    def size(self) -> int:
        """Number of nodes Q."""
        return int(self.s.size)

    def drag(self, rho: float) -> np.ndarray:
        """rho Cd D / 2 per node, kg/m^2 (F_drag = drag |v_r| v_r per unit length)."""
        return 0.5 * rho * self.cd * self.diameter

    def inertia(self, rho: float) -> np.ndarray:
        """rho Cm pi D^2 / 4 per node, kg/m (F_inertia = inertia a per unit length)."""
        return rho * self.cm * 0.25 * math.pi * self.diameter**2

    def added_mass(self, rho: float) -> np.ndarray:
        """rho (Cm - 1) pi D^2 / 4 per node, kg/m (the added mass per unit length)."""
        return rho * (self.cm - 1.0) * 0.25 * math.pi * self.diameter**2

    def groups(self) -> list[tuple[float, np.ndarray]]:
        """[(X, node indices)] per distinct position X, in order of first appearance."""
        out: dict[float, list[int]] = {}
        for q, xq in enumerate(self.x.tolist()):
            out.setdefault(xq, []).append(q)
        return [(xq, np.array(idx, dtype=int)) for xq, idx in out.items()]


_LEGACY_KEYS = ("n_legs", "diameter", "cd", "cm")


@dataclass(frozen=True, kw_only=True)
class Jacket:
    """The jacket as the wave force sees it (SI units).

    The wave load acts on vertical members (:class:`Member`: position, elevations,
    diameter, Cd, Cm, marine growth, count). Two ways to give them:

    * ``members``: the members themselves (the legacy fields below are then left None, or
      must agree with them: ``n_legs`` the total count, ``leg_x`` the positions, one per
      member counted, ``diameter``/``cd``/``cm`` the value all members share);
    * the legacy fields ``n_legs``, ``leg_x``, ``diameter``, ``cd``, ``cm``: n_legs
      identical legs from the seabed through the surface (no marine growth), which become
      the members (one per distinct position, with its count).

    Inclined and horizontal braces are not modelled (vertical members only).

    Attributes
    ----------
    members : (M,) the vertical members (always set after construction)
    n_legs : number of vertical legs (>= 1), legacy form; None when ``members`` are given
    leg_x : (n_legs,) leg positions along the wave direction, m (phase k X per leg)
    diameter : effective diameter D, m (> 0): drag width and inertia area pi D^2 / 4
    cd, cm : drag and inertia coefficients (>= 0)
    tmd_elevation : height of the deck/TMD above the seabed, m
    modes : (N,) mode shapes psi_i(s), any scale
    phi : (N,) mode-shape values at the TMD (eq. (1)); Phi_i = phi_i psi_i / psi_i(s_TMD)
    floors : output levels (floor j: y_j = sum_i Phi_i(s_j) z_i)
    quadrature_points : Gauss-Legendre nodes on [0, h] (>= 1), or ``"auto"``: chosen from
        the shortest wave component's decay length (:func:`auto_quadrature_points`);
        per member as :meth:`member_points` says
    kinematics_above_swl : ``"none"`` (wetted to the mean level s = h, the default),
        ``"wheeler"`` or ``"extrapolation"``: wetted to the instantaneous surface h + eta
        (:func:`kinematics_above_swl`): the numpy reference (:func:`modal_force`,
        :func:`irregular_modal_force`) and the kernel (:func:`pack_surface_params`)
    uncalibrated : names of the values that are placeholders, not source values
    """

    tmd_elevation: float
    modes: tuple[ModeShape, ...]
    phi: tuple[float, ...]
    n_legs: int | None = None
    diameter: float | None = None
    cd: float | None = None
    cm: float | None = None
    floors: tuple[Floor, ...] = ()
    leg_x: tuple[float, ...] = ()
    members: tuple[Member, ...] = ()
    quadrature_points: int | str = 16
    kinematics_above_swl: str = "none"
    uncalibrated: tuple[str, ...] = field(default=(), compare=False)

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        if isinstance(self.members, _LegacyMembers) or not len(self.members):
            set_(self, "members", self._legacy_members())
        else:
            self._check_members()
        set_(self, "tmd_elevation", _pos("jacket.tmd_elevation", self.tmd_elevation, "m"))
        if self.quadrature_points != "auto":  # "auto": chosen per wave (quadrature())
            set_(self, "quadrature_points",
                 _int("jacket.quadrature_points", self.quadrature_points, 1))
        if self.kinematics_above_swl not in ABOVE_SWL:
            raise WaveError(f"jacket.kinematics_above_swl: expected one of "
                            f"{', '.join(ABOVE_SWL)}, got {self.kinematics_above_swl!r}")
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

    def _legacy_members(self) -> _LegacyMembers:
        """n_legs full-depth legs -> members (one per distinct position, with its count)."""
        set_ = object.__setattr__
        if self.n_legs is None or self.diameter is None or self.cd is None or self.cm is None:
            missing = [k for k in _LEGACY_KEYS if getattr(self, k) is None]
            raise WaveError(f"jacket.{missing[0]}: missing (give [[jacket.members]], or "
                            "n_legs, diameter, cd and cm for identical full-depth legs)")
        n_legs = _int("jacket.n_legs", self.n_legs, 1)
        set_(self, "n_legs", n_legs)
        set_(self, "diameter", _pos("jacket.diameter", self.diameter, "m"))
        set_(self, "cd", _nonneg("jacket.cd", self.cd, ""))
        set_(self, "cm", _nonneg("jacket.cm", self.cm, ""))
        leg_x = _floats("jacket.leg_x", self.leg_x) if len(self.leg_x) else (0.0,) * n_legs
        if len(leg_x) != n_legs:
            raise WaveError(f"jacket.leg_x: expected {n_legs} positions (one per leg), "
                            f"got {len(leg_x)}")
        set_(self, "leg_x", leg_x)
        groups: dict[float, int] = {}
        for xl in leg_x:  # legs at one position share the phase: one member, its count
            groups[xl] = groups.get(xl, 0) + 1
        return _LegacyMembers(
            Member(name=f"legs at x = {xl:g} m", x=xl, diameter=self.diameter, cd=self.cd,
                   cm=self.cm, count=cnt) for xl, cnt in groups.items())

    def _check_members(self) -> None:
        """Members given: the legacy fields must be unset or agree; then they are unset."""
        set_ = object.__setattr__
        members = tuple(self.members)
        for i, m in enumerate(members):
            if not isinstance(m, Member):
                raise WaveError(f"jacket.members[{i}]: expected a Member, got {m!r}")
        set_(self, "members", members)
        implied: dict[str, Any] = {"n_legs": sum(m.count for m in members)}
        for key in ("diameter", "cd", "cm"):
            implied[key] = self.common(key)
        for key in _LEGACY_KEYS:
            v = getattr(self, key)
            if v is not None and v != implied[key]:
                raise WaveError(f"jacket.{key}: {v!r} conflicts with the members (give "
                                f"[[jacket.members]] or the legacy {key}, not both)")
            set_(self, key, None)
        xs = tuple(m.x for m in members for _ in range(m.count))
        if len(self.leg_x) and tuple(float(x) for x in self.leg_x) != xs:
            raise WaveError("jacket.leg_x: conflicts with the members' positions (give "
                            "[[jacket.members]] or leg_x, not both)")
        set_(self, "leg_x", ())

    @property
    def n_modes(self) -> int:
        return len(self.modes)

    @property
    def legacy(self) -> bool:
        """True when the members were derived from n_legs, leg_x, diameter, cd, cm."""
        return isinstance(self.members, _LegacyMembers)

    def common(self, key: str) -> float | None:
        """The value of a member attribute (``"diameter"``, ``"cd"``, ``"cm"``,
        ``"marine_growth"``) that all members share, None when they differ."""
        vals = {getattr(m, key) for m in self.members}
        return vals.pop() if len(vals) == 1 else None

    def with_members(self, members) -> Jacket:
        """This jacket with other members (the legacy fields dropped)."""
        return replace(self, members=tuple(members), n_legs=None, leg_x=(), diameter=None,
                       cd=None, cm=None)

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

    def points_for(self, depth: float, k_max: float | None = None) -> int:
        """The Gauss node count on the full depth [0, h]: ``quadrature_points``, or with
        ``"auto"`` the count :func:`auto_quadrature_points` picks for the shortest
        component k_max (1/m)."""
        if self.quadrature_points != "auto":
            return int(self.quadrature_points)
        if k_max is None:
            raise WaveError("jacket.quadrature_points: 'auto' needs the wave's wave numbers")
        return auto_quadrature_points(k_max, depth)

    def member_points(self, bottom: float, top: float, depth: float,
                      k_max: float | None = None, points: int | None = None) -> int:
        """Gauss node count on a member's wetted interval [bottom, top] (m, within [0, h]).

        The full depth gets :meth:`points_for` (or ``points``). A shorter interval of
        length L: an integer count n is scaled to ceil(n L / h), at least
        min(n, :data:`MIN_MEMBER_POINTS`) (the node density of the full-depth rule);
        ``"auto"`` applies its rule to the interval itself (the smallest ladder count that
        integrates exp(2 k_max (s - h)) over [bottom, top] within its tolerance).
        """
        if bottom <= 0.0 and top >= depth:
            return int(points) if points is not None else self.points_for(depth, k_max)
        if points is None and self.quadrature_points == "auto":
            if k_max is None:
                raise WaveError("jacket.quadrature_points: 'auto' needs the wave's wave "
                                "numbers")
            return auto_quadrature_points(k_max, depth, interval=(bottom, top))
        n = int(points) if points is not None else int(self.quadrature_points)
        return max(min(n, MIN_MEMBER_POINTS), math.ceil(n * (top - bottom) / depth - 1e-9))

    def nodes(self, depth: float, k_max: float | None = None,
              points: int | None = None) -> NodeSet:
        """The quadrature nodes of the wave force over every member's wetted part.

        Gauss-Legendre on each member's wetted interval [bottom, min(top, h)] (m; h =
        ``depth``), with the count of :meth:`member_points` (``k_max``, 1/m: the shortest
        component's wave number, for ``"auto"``; ``points``: a full-depth count used
        instead of ``quadrature_points``). Members that load alike (same position,
        elevations, diameter, coefficients, growth) are merged, their counts summed.
        Returns a :class:`NodeSet` (plain numpy arrays).
        """
        depth = _pos("depth", depth, "m")
        merged: dict[tuple, list[int]] = {}
        for i, m in enumerate(self.members):
            if m._key() in merged:
                merged[m._key()][1] += m.count
            else:
                merged[m._key()] = [i, m.count]
        cols: list[list[np.ndarray]] = [[] for _ in range(7)]
        for i, count in merged.values():
            m = self.members[i]
            span = m.wetted(depth)
            if span is None:
                continue  # above the water: no load
            a, b = span
            xg, wg = np.polynomial.legendre.leggauss(
                self.member_points(a, b, depth, k_max, points))
            half = 0.5 * (b - a)
            n = xg.size
            for col, v in zip(cols, (a + half * (xg + 1.0), count * (half * wg),
                                     np.full(n, m.x), np.full(n, m.diameter_eff),
                                     np.full(n, m.cd), np.full(n, m.cm),
                                     np.full(n, i, dtype=float)), strict=True):
                col.append(v)
        if not cols[0]:
            raise WaveError(f"jacket.members: none is below the water level ({depth:g} m)")
        arr = [np.concatenate(c) for c in cols]
        return NodeSet(s=arr[0], weight=arr[1], x=arr[2], diameter=arr[3], cd=arr[4],
                       cm=arr[5], member=arr[6].astype(int))

    def quadrature(self, depth: float, k_max: float | None = None) -> tuple[np.ndarray,
                                                                           np.ndarray]:
        """Gauss-Legendre nodes s_q (m) and weights (m) on the full depth [0, depth], (nq,)
        each; k_max (1/m, the shortest component's wave number) sets the count under
        ``"auto"``. The wave force integrates over the members: :meth:`nodes`."""
        xg, wg = np.polynomial.legendre.leggauss(self.points_for(depth, k_max))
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
                "quadrature_points", "kinematics_above_swl", "members")
_MEMBER_KEYS = ("name", "x", "bottom", "top", "diameter", "cd", "cm", "marine_growth", "count")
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
    if "members" in jac:
        jac["members"] = _members_from_list(jac["members"])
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


def _members_from_list(raw: Any) -> tuple[Member, ...]:
    """The ``[[jacket.members]]`` tables -> Members (one-line errors naming the entry)."""
    if not isinstance(raw, list) or not raw or not all(isinstance(m, dict) for m in raw):
        raise WaveError("jacket.members: expected [[jacket.members]] tables")
    out = []
    for i, m in enumerate(raw):
        _no_unknown(m, _MEMBER_KEYS, f"jacket.members[{i}]")
        for key in ("diameter", "cd", "cm"):
            if key not in m:
                raise WaveError(f"jacket.members[{i}].{key}: missing")
        try:
            out.append(Member(**m))
        except WaveError as e:
            raise WaveError(f"jacket.members[{i}]: {e}") from None
    return tuple(out)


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

    Layout: [w, U_ow], then one entry of 6 + N values per node of :meth:`Jacket.nodes`
    (member group x Gauss node): [count * weight (m), U(s_q) (m/s), cos(k X), sin(k X),
    rho Cd D / 2 (kg/m^2), rho Cm (pi D^2 / 4) w (kg/(m s)), Phi_1(s_q) .. Phi_N(s_q)],
    with the node's member's hydrodynamic diameter D (marine growth included) and
    coefficients. The kernel gets cos/sin(w t - k X) from one cos/sin(w t) per call, so it
    needs no loop over members.
    """
    if jacket.kinematics_above_swl != "none":
        raise WaveError(f"jacket.kinematics_above_swl: {jacket.kinematics_above_swl!r} is "
                        "packed by pack_surface_params (this layout loads the members up to "
                        "the mean water level)")
    k = wave.k
    nd = jacket.nodes(wave.depth, k)
    nm = jacket.n_modes
    e = np.empty((nd.size, 6 + nm))
    e[:, 0] = nd.weight
    e[:, 1] = wave.velocity_amplitude(nd.s)
    e[:, 2] = np.cos(k * nd.x)
    e[:, 3] = np.sin(k * nd.x)
    e[:, 4] = nd.drag(wave.rho)
    e[:, 5] = nd.inertia(wave.rho) * wave.w
    e[:, 6:] = jacket.mode_shapes(nd.s).T
    return np.concatenate([[wave.w, wave.current], e.ravel()])


def modal_force(wave: WaveSpec, jacket: Jacket, t, zdot) -> np.ndarray:
    """Reference evaluation of f = [f_1..f_N] (units of eq. (3)) at times t and modal velocities.

    t : (m,) times, s;  zdot : (m, N) modal velocities z_i' (mass-normalised units).
    Returns (m, N). Plain numpy, written independently of the compiled kernel: the
    Morison load of each member (:meth:`Jacket.nodes`) at its own position.
    """
    t = np.atleast_1d(np.asarray(t, dtype=float))
    zdot = np.atleast_2d(np.asarray(zdot, dtype=float))
    if jacket.kinematics_above_swl != "none":
        return _modal_force_to_surface(wave, jacket, t, zdot)
    nd = jacket.nodes(wave.depth, wave.k)
    Phi = jacket.mode_shapes(nd.s)  # (N, Q)
    v_struct = zdot @ Phi  # (m, Q): structure velocity at the nodes
    th = wave.w * t[:, None] - wave.k * nd.x[None, :]  # (m, Q): each node's phase
    U = wave.velocity_amplitude(nd.s)[None, :]
    u = wave.current + U * np.cos(th)
    a = -wave.w * U * np.sin(th)
    F = morison_per_length(u - v_struct, a, rho=wave.rho, cd=nd.cd, cm=nd.cm,
                           diameter=nd.diameter)
    return (F * nd.weight) @ Phi.T


def external_bound(wave: WaveSpec, jacket: Jacket) -> float:
    """A bound of ||f(0, t)||_inf over t (units of f): |cos|, |sin| <= 1 node by node.

    Holds for the quadrature sum the kernel evaluates (Gauss-Legendre weights are > 0).
    """
    nd = jacket.nodes(wave.depth, wave.k)
    U = np.abs(wave.velocity_amplitude(nd.s))
    F = (nd.drag(wave.rho) * (abs(wave.current) + U) ** 2 + nd.inertia(wave.rho) * wave.w * U)
    Phi = np.abs(jacket.mode_shapes(nd.s))
    return float(np.max(Phi @ (nd.weight * F)))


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
        elif key in ("diameter", "cd", "cm") and not jacket.legacy:
            # members given: the value replaces every member's, if they share one
            if jacket.common(key) is None:
                raise WaveError(f"{key}: the jacket's members have different {key} values; "
                                "set them per member ([[jacket.members]])")
            members = jkw.get("members", jacket.members)
            jkw["members"] = tuple(replace(m, **{key: v}) for m in members)
        elif key in ("diameter", "cd", "cm", "tmd_elevation", "quadrature_points", "phi",
                     "kinematics_above_swl"):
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


def _mean_level_only(jacket: Jacket) -> None:
    if jacket.kinematics_above_swl != "none":
        raise WaveError(f"jacket.kinematics_above_swl: {jacket.kinematics_above_swl!r} is "
                        "packed by pack_irregular_surface_params (this layout loads the "
                        "members up to the mean water level)")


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

    Layout: [M, E, U_ow, w_1 .. w_M], then E entries, one per node of :meth:`Jacket.nodes`
    (member group x Gauss node), of stride 3 + N + 2 M: [count * weight (m),
    rho Cd D / 2 (kg/m^2), rho Cm pi D^2 / 4 (kg/m), Phi_1(s) .. Phi_N(s), (P_m, Q_m) for
    each component m], D the node's member's hydrodynamic diameter (marine growth
    included), with P_m + i Q_m = U_m(s) exp(i psi_m), U_m(s) = a_m w_m cosh(k_m s)/sinh(k_m h)
    and psi_m = phase_m - k_m X. The kernel then needs one cos/sin(w_m t) per component per
    call (trig addition), not one per entry:
    u = U_ow + sum_m (P_m cos w_m t - Q_m sin w_m t),
    a = -sum_m w_m (P_m sin w_m t + Q_m cos w_m t).
    """
    _mean_level_only(jacket)
    w, a, phase, k = sea_components(sea, wave)
    nd = jacket.nodes(wave.depth, float(np.max(k)))
    U = (a * w)[:, None] * _airy_ratio(k, nd.s, wave.depth)  # (M, Q)
    psi = phase[:, None] - k[:, None] * nd.x[None, :]  # (M, Q)
    M, nm = w.size, jacket.n_modes
    e = np.empty((nd.size, 3 + nm + 2 * M))
    e[:, 0] = nd.weight
    e[:, 1] = nd.drag(wave.rho)
    e[:, 2] = nd.inertia(wave.rho)
    e[:, 3 : 3 + nm] = jacket.mode_shapes(nd.s).T
    e[:, 3 + nm :: 2] = (U * np.cos(psi)).T
    e[:, 4 + nm :: 2] = (U * np.sin(psi)).T
    head = np.concatenate([[float(M), float(nd.size), wave.current], w])
    return np.concatenate([head, e.ravel()])


def irregular_modal_force(sea, wave: WaveSpec, jacket: Jacket, t, zdot) -> np.ndarray:
    """Reference f = [f_1..f_N] for an irregular sea at times t (m,) s and modal velocities
    zdot (m, N) -> (m, N). Plain numpy, summing cos(w t - k X + phase) directly (written
    independently of :func:`pack_irregular_params` and the compiled kernel), member
    position by member position (:meth:`Jacket.nodes`). With ``kinematics_above_swl`` =
    ``"wheeler"`` or ``"extrapolation"`` the members are wetted to min(top, h + eta(t, X)),
    eta the sea's elevation at the member (:func:`kinematics_above_swl`; compiled:
    :func:`pack_irregular_surface_params`)."""
    t = np.atleast_1d(np.asarray(t, dtype=float))
    zdot = np.atleast_2d(np.asarray(zdot, dtype=float))
    if jacket.kinematics_above_swl != "none":
        return _irregular_to_surface(sea, wave, jacket, t, zdot)
    w, a, phase, k = sea_components(sea, wave)
    nd = jacket.nodes(wave.depth, float(np.max(k)))
    Phi = jacket.mode_shapes(nd.s)
    ratio = np.array([[math.cosh(ki * si) / math.sinh(ki * wave.depth) if ki * wave.depth < 700
                       else math.exp(ki * (si - wave.depth)) for si in nd.s]
                      for ki in k])  # (M, Q)
    v_struct = zdot @ Phi
    F = np.empty((t.size, nd.size))
    for xl, q in nd.groups():
        th = w[None, :] * t[:, None] - k[None, :] * xl + phase[None, :]  # (m, M)
        u = wave.current + (np.cos(th) * (a * w)) @ ratio[:, q]  # (m, nq)
        acc = -(np.sin(th) * (a * w * w)) @ ratio[:, q]
        F[:, q] = morison_per_length(u - v_struct[:, q], acc, rho=wave.rho, cd=nd.cd[q],
                                     cm=nd.cm[q], diameter=nd.diameter[q])
    return (F * nd.weight) @ Phi.T


def irregular_external_bound(sea, wave: WaveSpec, jacket: Jacket) -> float:
    """A bound of ||f(0, t)||_inf over t for the irregular sea (units of f): every component
    at its crest at once (sum of the amplitudes), node by node."""
    w, a, _, k = sea_components(sea, wave)
    nd = jacket.nodes(wave.depth, float(np.max(k)))
    ratio = _airy_ratio(k, nd.s, wave.depth)
    Uv = (a * w) @ ratio
    Ua = (a * w * w) @ ratio
    F = nd.drag(wave.rho) * (abs(wave.current) + Uv) ** 2 + nd.inertia(wave.rho) * Ua
    Phi = np.abs(jacket.mode_shapes(nd.s))
    return float(np.max(Phi @ (nd.weight * F)))


# --------------------------------------------------------------------------- linear range
def wave_steepness(wave: WaveSpec) -> dict[str, float]:
    """Steepness H / L of a regular wave and the breaking limit it is judged against.

    Returns ``{"given", "dispersion", "limit"}``: H k / (2 pi) with the wave's own k
    (``given``) and with k from the dispersion relation at its frequency (``dispersion``:
    the length linear theory gives that frequency; the source's wave, H = 12.19 m at
    1.8 rad/s, is 0.64 there against 0.067 at its stated 182.88 m), and Miche's breaking
    limit BREAKING_STEEPNESS tanh(k h) at the dispersion wave number (1/7 in deep water).
    """
    kd = dispersion_k(wave.w, wave.depth, wave.g)
    return {"given": wave.height * wave.k / (2.0 * math.pi),
            "dispersion": wave.height * kd / (2.0 * math.pi),
            "limit": BREAKING_STEEPNESS * math.tanh(kd * wave.depth)}


def check_wave_steepness(wave: WaveSpec, stacklevel: int = 2, warn: bool = True) -> str | None:
    """Warn (:class:`WaveSteepnessWarning`) when the regular wave is steeper than the
    breaking limit at either of its lengths (:func:`wave_steepness`); returns the message
    (None when within the limit); ``warn=False``: the message only. Never raises: the
    reproduction needs such waves."""
    st = wave_steepness(wave)
    worst = max(st["given"], st["dispersion"])
    if worst <= st["limit"]:
        return None
    which = "its dispersion wavelength" if st["dispersion"] >= st["given"] else "its wavelength"
    msg = (f"regular wave H = {wave.height:g} m, w = {wave.w:g} rad/s: steepness H/L = "
           f"{worst:.3g} at {which}, above the breaking limit {st['limit']:.3g} "
           "(outside linear wave theory)")
    if warn:
        warnings.warn(msg, WaveSteepnessWarning, stacklevel=stacklevel + 1)
    return msg


def sea_steepness(sea, wave: WaveSpec) -> float:
    """Significant steepness Hs / Lp of a sea state (``seas.SeaState``), Lp the linear
    wavelength at the peak period Tp in the wave's depth (m / m)."""
    kp = dispersion_k(2.0 * math.pi / sea.tp, wave.depth, wave.g)
    return sea.hs * kp / (2.0 * math.pi)


def check_sea_steepness(sea, wave: WaveSpec, stacklevel: int = 2, warn: bool = True) -> str | None:
    """Warn (:class:`WaveSteepnessWarning`) when Hs / Lp exceeds :data:`SEA_STEEPNESS_LIMIT`
    (1/15); returns the message or None (``warn=False``: no warning). Never raises."""
    st = sea_steepness(sea, wave)
    if st <= SEA_STEEPNESS_LIMIT:
        return None
    msg = (f"sea Hs = {sea.hs:g} m, Tp = {sea.tp:g} s: significant steepness Hs/Lp = "
           f"{st:.3g}, above {SEA_STEEPNESS_LIMIT:.3g} (steeper than observed seas; "
           "outside linear wave theory)")
    if warn:
        warnings.warn(msg, WaveSteepnessWarning, stacklevel=stacklevel + 1)
    return msg


# --------------------------------------------------------------------------- quadrature
#: Node counts ``quadrature_points = "auto"`` chooses from (smallest that passes).
QUADRATURE_AUTO_LADDER = (16, 24, 32, 48, 64, 96, 128, 192, 256)
#: Relative accuracy ``"auto"`` asks of the Gauss rule on the decay profile (below).
QUADRATURE_AUTO_RTOL = 1e-6


def auto_quadrature_points(k_max: float, depth: float, rtol: float = QUADRATURE_AUTO_RTOL,
                           *, interval: tuple[float, float] | None = None) -> int:
    """Gauss-Legendre node count that follows the shortest wave component.

    The drag load goes as U(s)^2 ~ exp(2 k (s - h)): it decays over 1 / (2 k_max) below the
    surface for the shortest component (k_max, 1/m). The smallest count of
    :data:`QUADRATURE_AUTO_LADDER` whose rule integrates exp(2 k_max (s - h)) over [0, h]
    (or over ``interval`` = (a, b), m, a member's wetted part) within ``rtol`` of the
    exact value is returned (the last one if none does).
    """
    k = _pos("k_max", k_max, "1/m")
    h = _pos("depth", depth, "m")
    a, b = (0.0, h) if interval is None else (float(interval[0]), float(interval[1]))
    if not 0.0 <= a < b <= h:
        raise WaveError(f"quadrature interval: expected 0 <= a < b <= {h:g} m, got "
                        f"({a:g}, {b:g})")
    # int_a^b exp(2 k (s - h)) ds, written to keep its digits for large k h
    exact = math.exp(2.0 * k * (b - h)) * -math.expm1(-2.0 * k * (b - a)) / (2.0 * k)
    for n in QUADRATURE_AUTO_LADDER:
        xg, wg = np.polynomial.legendre.leggauss(n)
        s = a + 0.5 * (b - a) * (xg + 1.0)
        approx = float(np.sum(0.5 * (b - a) * wg * np.exp(2.0 * k * (s - h))))
        if abs(approx - exact) <= rtol * exact:
            return n
    return QUADRATURE_AUTO_LADDER[-1]


# --------------------------------------------------------------------------- added mass
#: ``added_mass`` choices: ``"none"`` (the paper's: the given frequencies are the model's),
#: ``"legs"`` (the given frequencies are dry; the submerged legs' added mass lowers them).
ADDED_MASS = ("none", "legs")
_ADDED_MASS_NODES = 64  # Gauss nodes for Phi_i Phi_j over [0, h]: smooth, polynomial-like


def added_mass_matrix(wave: WaveSpec, jacket: Jacket) -> np.ndarray:
    """Modal added mass of the submerged members, (N, N), in units of the modal mass (-).

    M_a = Phi^T M_a Phi with each member's added mass per unit length rho Ca pi D^2 / 4,
    Ca = Cm - 1 (the inertia coefficient minus its Froude-Krylov part), D its hydrodynamic
    diameter (marine growth included), over its wetted part [bottom, min(top, h)]::

        (M_a)_ij = sum_members count rho (Cm - 1) (pi D^2 / 4) int Phi_i(s) Phi_j(s) ds

    (n_legs legs over [0, h] in the legacy form). Gauss nodes of :meth:`Jacket.nodes` with
    64 on the full depth (the integrand is smooth). Phi mass-normalised (Phi^T M Phi = 1),
    so M_a is relative to the identity modal mass. Raises :class:`WaveError` when a wetted
    member has Cm < 1 (a negative added mass is not physical).
    """
    nd = jacket.nodes(wave.depth, points=_ADDED_MASS_NODES)
    for i in np.unique(nd.member):
        m = jacket.members[int(i)]
        if m.cm < 1.0:
            where = "jacket.cm" if jacket.legacy else f"jacket.members[{int(i)}].cm"
            raise WaveError(f"{where}: added mass needs Cm >= 1 (Ca = Cm - 1 >= 0), got "
                            f"Cm = {m.cm:g}")
    Phi = jacket.mode_shapes(nd.s)  # (N, Q)
    return (Phi * (nd.weight * nd.added_mass(wave.rho))) @ Phi.T


def wet_modes(w, ma) -> tuple[np.ndarray, np.ndarray]:
    """Wet modal frequencies and the change of modal coordinates.

    Solves diag(w^2) v = lambda (I + M_a) v (the dry modal stiffness against the dry unit
    modal mass plus the added mass ``ma``, (N, N)), with V^T (I + M_a) V = I so that the
    wet coordinates q (z = V q) are mass-normalised again. Returns (w_wet (N,) rad/s,
    ascending; V (N, N), column i the dry-coordinate content of wet mode i, sign chosen so
    that V_ii > 0).
    """
    w = np.asarray(w, dtype=float)
    ma = np.asarray(ma, dtype=float)
    n = w.size
    if ma.shape != (n, n):
        raise ValueError(f"added mass: expected ({n}, {n}), got {ma.shape}")
    L = np.linalg.cholesky(np.eye(n) + 0.5 * (ma + ma.T))
    Li = np.linalg.inv(L)
    lam, Y = np.linalg.eigh(Li @ np.diag(w**2) @ Li.T)
    V = Li.T @ Y
    V = V * np.where(np.diag(V) < 0.0, -1.0, 1.0)[None, :]
    return np.sqrt(lam), V


# --------------------------------------------------------------------------- above the SWL
def surface_elevation(wave: WaveSpec, t, x_leg: float = 0.0) -> np.ndarray:
    """eta(t) = (H/2) cos(w t - k X), m above the mean level (linear theory)."""
    th = wave.w * np.asarray(t, dtype=float) - wave.k * x_leg
    return 0.5 * wave.height * np.cos(th)


def kinematics_above_swl(method: str, s, eta, depth: float) -> tuple[np.ndarray, np.ndarray]:
    """Where the linear kinematics are read for a point at height s (m above the seabed)
    under the instantaneous surface h + eta (m), and whether the point is wet.

    ``"none"``: s itself, wet for s <= h (today's model: nothing above the mean level).
    ``"extrapolation"`` (vertical, constant): min(s, h), wet for s <= h + eta; the
    kinematics above the mean level are those at it.
    ``"wheeler"``: the stretched height s' = s h / (h + eta), i.e. in still-water-level
    coordinates z' = (z - eta) h / (h + eta) (z = s - h), wet for s <= h + eta: the surface
    reads the kinematics of z' = 0, the seabed those of z' = -h.

    Returns (s_kin, wet), arrays of the broadcast shape of s and eta.
    """
    s = np.asarray(s, dtype=float)
    eta = np.asarray(eta, dtype=float)
    top = depth + eta
    if method == "none":
        return np.broadcast_to(s, np.broadcast(s, eta).shape).copy(), np.broadcast_to(
            s <= depth, np.broadcast(s, eta).shape).copy()
    if np.any(top <= 0.0):
        raise WaveError("wave: a trough reaches the seabed (h + eta <= 0)")
    wet = s <= top
    if method == "extrapolation":
        return np.minimum(s, depth) + 0.0 * eta, wet
    if method == "wheeler":
        return s * depth / top, wet
    raise WaveError(f"kinematics_above_swl: expected one of {', '.join(ABOVE_SWL)}, "
                    f"got {method!r}")


def _modal_force_to_surface(wave: WaveSpec, jacket: Jacket, t: np.ndarray,
                            zdot: np.ndarray) -> np.ndarray:
    """modal_force with the members wetted to min(top, h + eta(t)) (Wheeler or
    extrapolation): Gauss nodes on each member's [bottom, min(top, h + eta(t))] at every
    time, the count of its interval at the mean level (:meth:`Jacket.member_points`; the
    fewest, :data:`MIN_MEMBER_POINTS`, for a member above it)."""
    out = np.zeros((t.size, jacket.n_modes))
    shape_top = min(m.top for m in jacket.modes)
    for m in jacket.members:
        span = m.wetted(wave.depth)
        n = (jacket.member_points(*span, wave.depth, wave.k) if span is not None
             else min(jacket.points_for(wave.depth, wave.k), MIN_MEMBER_POINTS))
        xg, wg = np.polynomial.legendre.leggauss(n)
        xi, wi = 0.5 * (xg + 1.0), 0.5 * wg  # on [0, 1]
        eta = surface_elevation(wave, t, m.x)[:, None]  # (m, 1)
        top = wave.depth + eta if m.top is None else np.minimum(m.top, wave.depth + eta)
        length = np.maximum(top - m.bottom, 0.0)  # (m, 1): 0 when dry at that time
        s = m.bottom + xi[None, :] * length  # (m, nq): nodes on the wetted length
        if np.any(top > shape_top):  # the wetted length reaches above the shapes
            raise WaveError("wave: the crest rises above the mode shapes' height")
        s_kin, _ = kinematics_above_swl(jacket.kinematics_above_swl, s, eta, wave.depth)
        th = wave.w * t[:, None] - wave.k * m.x
        U = wave.velocity_amplitude(s_kin)
        u = wave.current + U * np.cos(th)
        a = -wave.w * U * np.sin(th)
        Phi = jacket.mode_shapes(s)  # (N, m, nq)
        v_struct = np.einsum("mn,nmq->mq", zdot, Phi)
        F = morison_per_length(u - v_struct, a, rho=wave.rho, cd=m.cd, cm=m.cm,
                               diameter=m.diameter_eff)
        out += m.count * np.einsum("mq,mq,nmq->mn", F, wi[None, :] * length, Phi)
    return out


def _irregular_to_surface(sea, wave: WaveSpec, jacket: Jacket, t: np.ndarray,
                          zdot: np.ndarray) -> np.ndarray:
    """irregular_modal_force with the members wetted to min(top, h + eta(t, X)), eta =
    sum_m a_m cos(w_m t - k_m X + phase_m) (Wheeler or extrapolation): Gauss nodes on each
    member's wetted length at every time, the count of its interval at the mean level (as
    :func:`_modal_force_to_surface`); each component's cosh(k_m s)/sinh(k_m h) read at the
    stretched (or held) height, which never exceeds h, so no overflow."""
    w, a, phase, k = sea_components(sea, wave)
    k_max = float(np.max(k))
    h = wave.depth
    out = np.zeros((t.size, jacket.n_modes))
    shape_top = min(m.top for m in jacket.modes)
    for m in jacket.members:
        span = m.wetted(h)
        n = (jacket.member_points(*span, h, k_max) if span is not None
             else min(jacket.points_for(h, k_max), MIN_MEMBER_POINTS))
        xg, wg = np.polynomial.legendre.leggauss(n)
        xi, wi = 0.5 * (xg + 1.0), 0.5 * wg  # on [0, 1]
        th = w[None, :] * t[:, None] - k[None, :] * m.x + phase[None, :]  # (m, M)
        eta = (np.cos(th) @ a)[:, None]  # (m, 1): the sea's elevation at the member
        top = h + eta if m.top is None else np.minimum(m.top, h + eta)
        length = np.maximum(top - m.bottom, 0.0)  # (m, 1): 0 when dry at that time
        s = m.bottom + xi[None, :] * length  # (m, nq)
        if np.any(top > shape_top):  # the wetted length reaches above the shapes
            raise WaveError("sea: a crest rises above the mode shapes' height")
        s_kin, _ = kinematics_above_swl(jacket.kinematics_above_swl, s, eta, h)
        R = _airy_ratio(k, s_kin.ravel(), h).reshape(k.size, *s.shape)  # (M, m, nq)
        u = wave.current + np.einsum("tm,m,mtq->tq", np.cos(th), a * w, R)
        acc = -np.einsum("tm,m,mtq->tq", np.sin(th), a * w * w, R)
        Phi = jacket.mode_shapes(s)  # (N, m, nq)
        v_struct = np.einsum("tn,ntq->tq", zdot, Phi)
        F = morison_per_length(u - v_struct, acc, rho=wave.rho, cd=m.cd, cm=m.cm,
                               diameter=m.diameter_eff)
        out += m.count * np.einsum("tq,tq,ntq->tn", F, wi[None, :] * length, Phi)
    return out


# --------------------------------------------------------------------------- compiled surface
#: Relative accuracy :func:`mode_table` asks of its cubics (error bound over max |Phi_i|).
MODE_TABLE_RTOL = 1e-12
#: Most uniform intervals of a mode table (the breakpoints of tabulated shapes come on top).
MODE_TABLE_MAX_INTERVALS = 8192
_TABLE_NODES = np.array([0.0, 1.0 / 3.0, 2.0 / 3.0, 1.0])  # cubic nodes on each interval
_TABLE_VINV = np.linalg.inv(_TABLE_NODES[:, None] ** np.arange(4)[None, :])
#: (Delta / 3)^4 / 4! * max_t |t (t-1) (t-2) (t-3)| over [0, 3] (= 1): the cubic's error
#: constant, |Phi - p| <= Delta^4 / 1944 max |Phi''''| on an interval of length Delta.
_TABLE_CONST = 1.0 / 1944.0


@dataclass(frozen=True, eq=False)  # arrays: no element-wise ==
class ModeTable:
    """The mode shapes Phi_i(s) as piecewise cubics, for the compiled kernel (which cannot
    call :class:`ModeShape` objects).

    On each interval [g_j, g_j+1] of ``grid`` (uniform spacing plus every breakpoint of a
    tabulated shape, :meth:`ModeShape.breakpoints`), Phi_i is replaced by the cubic
    p(t) = c0 + c1 t + c2 t^2 + c3 t^3, t = (s - g_j) / (g_j+1 - g_j), interpolating Phi_i
    at t = 0, 1/3, 2/3, 1 (continuous at the grid points). Error, for each mode::

        |p - Phi_i| <= Delta^4 / 1944 * max |Phi_i''''|       (Delta the longest interval)

    with max |Phi_i''''| from :meth:`ModeShape.fourth_derivative_bound` (scaled to
    Phi_i); a tabulated shape is reproduced exactly (linear between its points, which are
    grid points), up to rounding. ``error_bound`` holds that bound per mode (units of Phi).
    Rounding comes on top: a few ulp of the terms a shape's formula sums (a cantilever's
    cancels terms of size cosh(beta_n) max |Phi_i|: ~1e-12 of max |Phi_i| for mode 4), and
    the default target :data:`MODE_TABLE_RTOL` is at that level.

    Attributes
    ----------
    grid : (G + 1,) interval ends, m above the seabed, from 0 to ``top``
    coeffs : (G, N, 4) c0..c3 per interval and mode
    error_bound : (N,) the a-priori bound above, per mode
    """

    grid: np.ndarray
    coeffs: np.ndarray
    error_bound: np.ndarray

    @property
    def top(self) -> float:
        """Highest height of the table, m."""
        return float(self.grid[-1])

    def __call__(self, s) -> np.ndarray:
        """The cubics at heights s (m, within [0, top]) -> (N, *s.shape) (numpy, as the
        kernel evaluates them)."""
        s = np.asarray(s, dtype=float)
        j = np.clip(np.searchsorted(self.grid, s, side="right") - 1, 0, self.grid.size - 2)
        t = (s - self.grid[j]) / (self.grid[j + 1] - self.grid[j])
        c = np.moveaxis(self.coeffs[j], -2, 0)  # (N, *s.shape, 4)
        return c[..., 0] + t * (c[..., 1] + t * (c[..., 2] + t * c[..., 3]))


def mode_table(jacket: Jacket, top: float | None = None,
               rtol: float = MODE_TABLE_RTOL) -> ModeTable:
    """:class:`ModeTable` of the jacket's mode shapes on [0, top] (m; None: the shapes'
    common height, min of :attr:`ModeShape.top`), the uniform spacing chosen so that the
    error bound is <= ``rtol`` max |Phi_i| for every mode (at most
    :data:`MODE_TABLE_MAX_INTERVALS` intervals: the bound then says what is reached)."""
    top = min(m.top for m in jacket.modes) if top is None else float(top)
    scale = np.array([abs(jacket.phi[i] / float(m(jacket.tmd_elevation)))
                      for i, m in enumerate(jacket.modes)])
    d4 = scale * np.array([m.fourth_derivative_bound() for m in jacket.modes])
    amp = np.max(np.abs(jacket.mode_shapes(np.linspace(0.0, top, 257))), axis=1)
    with np.errstate(divide="ignore"):
        delta = np.where(d4 > 0.0, (rtol * amp / (_TABLE_CONST * np.where(d4 > 0, d4, 1.0)))
                         ** 0.25, np.inf)
    n_u = int(min(max(math.ceil(top / float(np.min(delta))) if np.isfinite(np.min(delta))
                      else 1, 1), MODE_TABLE_MAX_INTERVALS))
    brk = np.array(sorted({b for m in jacket.modes for b in m.breakpoints() if 0.0 < b < top}))
    uni = np.linspace(0.0, top, n_u + 1)
    if brk.size:  # the breakpoints are grid points; uniform points too close to one go
        near = np.min(np.abs(uni[:, None] - brk[None, :]), axis=1) <= 1e-9 * top
        near[[0, -1]] = False
        uni = uni[~near]
    grid = np.unique(np.concatenate([uni, brk]))
    dg = np.diff(grid)
    pts = grid[:-1, None] + dg[:, None] * _TABLE_NODES[None, :]  # (G, 4)
    pts[:, -1] = grid[1:]  # the right end exactly (continuity)
    vals = jacket.mode_shapes(pts)  # (N, G, 4)
    coeffs = np.einsum("cr,ngr->gnc", _TABLE_VINV, vals)
    bound = _TABLE_CONST * float(np.max(dg)) ** 4 * d4
    return ModeTable(grid=grid, coeffs=np.ascontiguousarray(coeffs), error_bound=bound)


_SURFACE_METHOD = {"wheeler": 1.0, "extrapolation": 2.0}


def _surface_pack(w, a, phase, k, c, wave: WaveSpec, jacket: Jacket, k_max: float
                  ) -> np.ndarray:
    """The kernel layout of :func:`pack_surface_params` for components (w, a, phase, k, c)."""
    h = wave.depth
    M, nm = w.size, jacket.n_modes
    tab = mode_table(jacket, rtol=MODE_TABLE_RTOL)  # read at call time (tests coarsen it)
    blocks: dict[float, int] = {}
    block_rows: list[np.ndarray] = []
    rows: list[np.ndarray] = []
    for m in jacket.members:  # one by one, as the numpy reference (no merging)
        span = m.wetted(h)
        n = (jacket.member_points(*span, h, k_max) if span is not None
             else min(jacket.points_for(h, k_max), MIN_MEMBER_POINTS))
        xg, wg = np.polynomial.legendre.leggauss(n)
        if m.x not in blocks:
            blocks[m.x] = len(block_rows)
            psi = phase - k * m.x
            block_rows.append(np.column_stack([np.cos(psi), np.sin(psi)]).ravel())
        r = np.empty((n, 7))
        r[:, 0] = m.count * 0.5 * wg  # on [0, 1], times the wetted length in the kernel
        r[:, 1] = 0.5 * (xg + 1.0)
        r[:, 2] = m.bottom
        r[:, 3] = math.inf if m.top is None else m.top
        r[:, 4] = 0.5 * wave.rho * m.cd * m.diameter_eff
        r[:, 5] = wave.rho * m.cm * 0.25 * math.pi * m.diameter_eff**2
        r[:, 6] = blocks[m.x]  # block number: an index into p below
        rows.append(r)
    ent = np.concatenate(rows)
    G = tab.grid.size - 1
    head = np.array([float(M), float(ent.shape[0]), wave.current, h,
                     _SURFACE_METHOD[jacket.kinematics_above_swl], float(G),
                     float(len(block_rows)), float(nm)])
    o_blk = head.size + 5 * M + (G + 1) + G * nm * 4
    ent[:, 6] = o_blk + 2 * M * ent[:, 6]
    return np.concatenate([head, w, k, a, c, np.exp(-2.0 * k * h), tab.grid,
                           tab.coeffs.ravel(), np.concatenate(block_rows), ent.ravel()])


def _check_crest(wave: WaveSpec, jacket: Jacket, eta_max, eta_min, where: str = "") -> None:
    """WaveError when h + eta_min <= 0 or a member is wetted above the mode shapes' height
    under h + eta_max; eta_max, eta_min (m): numbers, or {X: value} per member position."""
    h = wave.depth
    lo = min(eta_min.values()) if isinstance(eta_min, dict) else eta_min
    if h + lo <= 0.0:
        raise WaveError(f"a trough reaches the seabed (h + eta = {h:g} {lo:+.4g} m <= "
                        f"0{where})")
    shape_top = min(mo.top for mo in jacket.modes)
    for m in jacket.members:
        e = eta_max[m.x] if isinstance(eta_max, dict) else eta_max
        high = h + e if m.top is None else min(m.top, h + e)
        if high > shape_top:
            raise WaveError(f"the crest rises above the mode shapes' height (wetted to "
                            f"{high:.6g} m > {shape_top:g} m{where}): give shapes that "
                            "reach it")


def pack_surface_params(wave: WaveSpec, jacket: Jacket) -> np.ndarray:
    """The float64 array read by ``jacketctl.simulation.kernel.force_eval`` (kind
    ``KIND_SURFACE``) for a regular wave with ``kinematics_above_swl`` = ``"wheeler"`` or
    ``"extrapolation"``: the regular wave as one component of :func:`_surface_pack`'s
    layout (documented at :func:`pack_irregular_surface_params`), a = H/2, phase 0, and
    U(s) = c (e^{k (s - h)} + e^{-k (s + h)}) with c = (H w / 2) / (1 - e^{-2 k h})
    (engineering) or (g k H / (2 w)) / (1 + e^{-2 k h}) (potential).

    Raises :class:`WaveError` (one line) when the trough h - H/2 reaches the seabed or a
    member through the surface is wetted above the mode shapes' height (the crest h + H/2).
    """
    if jacket.kinematics_above_swl not in _SURFACE_METHOD:
        raise WaveError("pack_surface_params: kinematics_above_swl must be 'wheeler' or "
                        "'extrapolation' (use pack_params for 'none')")
    H, h, k, w = wave.height, wave.depth, wave.k, wave.w
    _check_crest(wave, jacket, 0.5 * H, -0.5 * H)
    if wave.kinematics == "engineering":
        c = 0.5 * H * w / (1.0 - math.exp(-2.0 * k * h))
    else:
        c = 0.5 * wave.g * k * H / w / (1.0 + math.exp(-2.0 * k * h))
    one = np.ones(1)
    return _surface_pack(w * one, 0.5 * H * one, 0.0 * one, k * one, c * one, wave, jacket, k)


def pack_irregular_surface_params(sea, wave: WaveSpec, jacket: Jacket) -> np.ndarray:
    """The float64 array read by ``jacketctl.simulation.kernel.force_eval`` (kind
    ``KIND_SURFACE``): an irregular sea (``seas.SeaState``; depth, current, rho, g from
    ``wave``) loading each member to min(top, h + eta(t, X)), ``kinematics_above_swl`` =
    ``"wheeler"`` or ``"extrapolation"`` (the model of :func:`irregular_modal_force`).

    Layout (M components, N modes, G table intervals, B distinct member positions, E nodes):
    [M, E, U_ow, h, method (1 Wheeler, 2 extrapolation), G, B, N], then w_m, k_m, a_m,
    c_m = a_m w_m / (1 - e^{-2 k_m h}), e^{-2 k_m h} (M each), the :class:`ModeTable`
    grid (G + 1) and coefficients (G N 4), per position X the block (cos psi_m, sin psi_m)
    (2 M, psi_m = phase_m - k_m X), then E node entries of 7: [count * Gauss weight on
    [0, 1], Gauss node xi on [0, 1], bottom (m), top (m, inf: through the surface),
    rho Cd D / 2, rho Cm pi D^2 / 4, index of the block in the array]. Per call the kernel
    forms eta = sum_m a_m cos(w_m t + psi_m) once per block, the wetted length
    L = min(top, h + eta) - bottom (no load when <= 0), the node s = bottom + xi L, the
    kinematic height (Wheeler s h / (h + eta), extrapolation min(s, h): never above h, so
    the exponentials do not overflow) and Phi(s) from the table.

    The node counts are those of the numpy reference (:meth:`Jacket.member_points` of the
    member's interval at the mean level; :data:`MIN_MEMBER_POINTS` for a member above it).
    Trough and crest over a run are checked by :func:`check_sea_surface`.
    """
    if jacket.kinematics_above_swl not in _SURFACE_METHOD:
        raise WaveError("pack_irregular_surface_params: kinematics_above_swl must be "
                        "'wheeler' or 'extrapolation' (use pack_irregular_params for 'none')")
    w, a, phase, k = sea_components(sea, wave)
    c = a * w / (1.0 - np.exp(-2.0 * k * wave.depth))
    return _surface_pack(w, a, phase, k, c, wave, jacket, float(np.max(k)))


#: Largest amount (m) by which the sampled extremes of eta may miss the true ones in
#: :func:`check_sea_surface` (sets the sampling step).
SURFACE_CHECK_MISS = 0.01


def check_sea_surface(sea, wave: WaveSpec, jacket: Jacket, duration: float) -> None:
    """Raise :class:`WaveError` (one line) when, over t in [0, ``duration``] (s), the sea's
    trough reaches the seabed at a member (h + eta <= 0) or a member through the surface is
    wetted above the mode shapes' height (min(top, h + eta) > min of the shapes' tops).

    Nothing to check when the sum of the amplitudes cannot reach either. Otherwise eta is
    sampled at each member position with a step d such that d^2 / 8 sum_m a_m w_m^2 <=
    :data:`SURFACE_CHECK_MISS` (the most a sampled extremum misses the true one by), and
    the extremes widened by that amount are checked: conservative by at most 1 cm.
    """
    w, a, phase, k = sea_components(sea, wave)
    amp = float(np.sum(np.abs(a)))
    try:
        _check_crest(wave, jacket, amp, -amp)
        return
    except WaveError:
        pass
    curv = float(np.sum(np.abs(a) * w * w))
    n = max(int(math.ceil(duration / math.sqrt(8.0 * SURFACE_CHECK_MISS / curv))), 1) + 1
    miss = (duration / (n - 1)) ** 2 / 8.0 * curv
    hi: dict[float, float] = {}
    lo: dict[float, float] = {}
    for x in sorted({m.x for m in jacket.members}):
        hi[x], lo[x] = -math.inf, math.inf
        for start in range(0, n, 20000):
            t = np.arange(start, min(start + 20000, n)) * (duration / (n - 1))
            eta = np.cos(w[None, :] * t[:, None] - (k * x - phase)[None, :]) @ a
            hi[x] = max(hi[x], float(np.max(eta)) + miss)
            lo[x] = min(lo[x], float(np.min(eta)) - miss)
    _check_crest(wave, jacket, hi, lo, f" within t <= {duration:g} s")
