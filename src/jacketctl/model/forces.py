"""External (wave) force models f(x, t) of eq. (3).

A force model is a small object that plugs into the compiled simulation kernel
(:mod:`jacketctl.simulation.kernel`) through an integer ``kind`` code and a float64
parameter array; the kernel evaluates it with one if-chain over the kinds, so no
Python call happens per step. Each model also has a pure-Python ``__call__``
(the reference evaluation used by tests) and a ``spec`` string that
:func:`parse_force` reads back.

Units: ``f`` has one entry per structural mode and enters the modal acceleration
rows of eq. (3) through D, eq. (4), i.e. modal force per unit modal mass (m/s^2
per unit mass-normalised modal coordinate).

Kinds: ``none``, ``harmonic``, ``wave`` (:class:`MorisonWave`, the motion-dependent
Morison force that the spec's "self-excited" f(x, t) calls for; model in
:mod:`jacketctl.model.waves`) and ``sea`` (:class:`IrregularWave`: the same Morison force under
an irregular sea of :mod:`jacketctl.model.seas`); both with ``kinematics_above_swl`` =
``"wheeler"`` or ``"extrapolation"`` run the kind :data:`KIND_SURFACE` (members wetted to the
instantaneous surface). Adding a kind takes one subclass here (new
``KIND``, ``params()``, ``__call__``, ``spec``, a branch in :func:`parse_force`) and one branch in
``jacketctl.simulation.kernel.force_eval``; a motion-dependent kind sets
``DEPENDS_ON_STATE = True`` (otherwise the kernel reuses f between the RK4 stages
that share a time).

This module imports only numpy (and :mod:`jacketctl.model.waves`, numpy + tomllib): parsing a
``--force`` option must not pay for numba.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import replace as _dc_replace

import numpy as np

from . import seas as _seas
from . import waves as _waves

__all__ = [
    "ForceError",
    "ForceModel",
    "NoForce",
    "Harmonic",
    "MorisonWave",
    "IrregularWave",
    "parse_force",
    "wet_model",
    "apply_added_mass",
    "require_mean_level",
    "KIND_NONE",
    "KIND_HARMONIC",
    "KIND_MORISON",
    "KIND_SEA",
    "KIND_SURFACE",
]

#: Kind codes understood by the compiled kernel (``jacketctl.simulation.kernel.force_eval``).
KIND_NONE = 0
KIND_HARMONIC = 1
KIND_MORISON = 2
KIND_SEA = 3
#: Regular wave or irregular sea with the members wetted to the instantaneous surface
#: (``kinematics_above_swl`` = ``"wheeler"`` or ``"extrapolation"``).
KIND_SURFACE = 4


class ForceError(ValueError):
    """A force specification that cannot be read or does not fit the model."""


def _n_modes_of(x: np.ndarray) -> int:
    # The state is [z1, z1', ..., zN, zN', zT, zT'] (platform.py): n = 2 N + 2.
    n = np.asarray(x).shape[-1]
    if n < 4 or n % 2:
        raise ForceError(f"state of length {n} is not 2 N + 2 with N >= 1")
    return (n - 2) // 2


class ForceModel:
    """Base class of the force models: f(x, t) -> (N,) array (eq. (3)).

    Subclasses set ``KIND`` (the kernel's code), implement :meth:`params`,
    :meth:`__call__` and :attr:`spec`, and may override :meth:`validate`.
    """

    KIND: int = -1
    #: True when f depends on the state x (motion-dependent, e.g. Morison drag on the
    #: relative velocity); False lets the kernel reuse f between RK4 stages at one time.
    DEPENDS_ON_STATE: bool = False

    def params(self) -> np.ndarray:
        """Float64 parameter array read by the compiled kernel for this ``KIND``."""
        raise NotImplementedError

    def __call__(self, x: np.ndarray, t: float) -> np.ndarray:
        """Reference evaluation: state x (n,), time t (s) -> f (N,), N = (n - 2) / 2."""
        raise NotImplementedError

    @property
    def spec(self) -> str:
        """The string :func:`parse_force` turns back into an equal model."""
        raise NotImplementedError

    def validate(self, n_modes: int) -> None:
        """Raise :class:`ForceError` when the model does not fit N = ``n_modes`` modes."""

    def check_run(self, duration: float) -> None:
        """Raise :class:`ForceError` (one line) when the kernel cannot evaluate the force over
        t in [0, ``duration``] s (called by the simulation drivers before a run)."""

    def magnitude(self) -> float:
        """A bound of ||f(0, t)||_inf over time (units of f): the size of the excitation.

        Sets the scale against which a simulation is called diverged, so that a large
        but bounded forced response is not mistaken for instability.
        """
        return 0.0

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.spec!r})"

    def __eq__(self, other: object) -> bool:
        return (
            type(other) is type(self)
            and np.array_equal(self.params(), other.params())  # type: ignore[attr-defined]
        )

    def __hash__(self) -> int:
        return hash((type(self).__name__, self.params().tobytes()))


class NoForce(ForceModel):
    """f = 0 (free or purely controlled motion)."""

    KIND = KIND_NONE

    def params(self) -> np.ndarray:
        return np.zeros(1)

    def __call__(self, x: np.ndarray, t: float) -> np.ndarray:
        return np.zeros(_n_modes_of(x))

    @property
    def spec(self) -> str:
        return "none"


class Harmonic(ForceModel):
    """f_mode(t) = amp sin(freq t) on one mode, zero on the others.

    Parameters
    ----------
    amp : float
        Amplitude, in the units of f in eq. (3) (modal force per unit modal mass).
    freq : float
        Circular frequency, rad/s (>= 0). The paper's wave is 1.8 rad/s.
    mode : int
        1-based mode number (1..N).
    """

    KIND = KIND_HARMONIC

    def __init__(self, amp: float, freq: float, mode: int = 1) -> None:
        amp_f, freq_f = float(amp), float(freq)
        if not (math.isfinite(amp_f) and math.isfinite(freq_f)):
            raise ForceError(f"harmonic: amp and freq must be finite, got {amp!r}, {freq!r}")
        if freq_f < 0.0:
            raise ForceError(f"harmonic: freq must be >= 0 rad/s, got {freq_f:g}")
        if isinstance(mode, bool) or int(mode) != mode or int(mode) < 1:
            raise ForceError(f"harmonic: mode must be an integer >= 1, got {mode!r}")
        self.amp = amp_f
        self.freq = freq_f
        self.mode = int(mode)

    def params(self) -> np.ndarray:
        # The kernel reads the 0-based mode index from a float: exact for any sane N.
        return np.array([self.amp, self.freq, float(self.mode - 1)])

    def __call__(self, x: np.ndarray, t: float) -> np.ndarray:
        n_modes = _n_modes_of(x)
        self.validate(n_modes)
        f = np.zeros(n_modes)
        f[self.mode - 1] = self.amp * math.sin(self.freq * t)
        return f

    @property
    def spec(self) -> str:
        # repr() of a float round-trips exactly, so parse_force(spec) == self.
        return f"harmonic:{self.amp!r}:{self.freq!r}:{self.mode}"

    def magnitude(self) -> float:
        return abs(self.amp)

    def validate(self, n_modes: int) -> None:
        if not 1 <= self.mode <= n_modes:
            raise ForceError(
                f"harmonic: mode {self.mode} out of range 1..{n_modes} for this platform"
            )


#: Flat keys a ``wave`` spec can override (waves.with_overrides); the rest of a jacket
#: (mode shapes, floors, legs) lives in its TOML file.
_WAVE_SPEC_KEYS = ("height", "depth", "wavenumber", "frequency", "current", "rho", "g",
                   "kinematics", "diameter", "cd", "cm", "tmd_elevation", "quadrature_points",
                   "phi", "kinematics_above_swl")


class MorisonWave(ForceModel):
    """Self-excited wave force: Morison drag on the relative velocity + inertia, eq. (3).

    f_i(x, t) = sum_members count int_wet Phi_i(s) [rho Cd D |v_r| v_r / 2
    + rho Cm (pi D^2/4) a] ds, v_r = U_ow + U(s) cos(w t - k X) - sum_j Phi_j(s) z_j', over
    each vertical member's wetted part with its own X, D (marine growth included), Cd, Cm
    (the model, its named choices and the units: :mod:`jacketctl.model.waves`). Depends on
    the modal velocities of x, so the
    kernel evaluates it at every RK4 stage (``DEPENDS_ON_STATE``).

    Parameters
    ----------
    wave : :class:`~jacketctl.model.waves.WaveSpec`, or None for the one in ``source``
    jacket : :class:`~jacketctl.model.waves.Jacket`, or None for the one in ``source``
    source : path of the jacket TOML the description came from (None: the packaged
        ``data/jacket_paper.toml``); :attr:`spec` names it and the values that differ.
    """

    KIND = KIND_MORISON
    DEPENDS_ON_STATE = True

    def __init__(self, wave=None, jacket=None, *, source: str | None = None) -> None:
        if wave is None or jacket is None:
            try:
                w0, j0 = _waves.load_description(source)
            except _waves.WaveError as e:
                raise ForceError(f"wave: {e}") from None
            wave = w0 if wave is None else wave
            jacket = j0 if jacket is None else jacket
        if not isinstance(wave, _waves.WaveSpec) or not isinstance(jacket, _waves.Jacket):
            raise ForceError("wave: expected a waves.WaveSpec and a waves.Jacket")
        self.wave = wave
        self.jacket = jacket
        self.source = None if source is None else str(source)
        #: Outside linear theory's range (None: within): warned once, when the kernel
        #: first takes the parameters (a sea's base wave is never warned about).
        self.steepness_warning = _waves.check_wave_steepness(wave, warn=False)
        self._warned = False
        self._refusal: str | None = None
        if jacket.kinematics_above_swl == "none":
            self._params = _waves.pack_params(wave, jacket)
        else:  # wetted to the instantaneous surface: its own kernel kind
            self.KIND = KIND_SURFACE
            try:
                self._params = _waves.pack_surface_params(wave, jacket)
            except _waves.WaveError as e:
                # raised when this regular wave is to be run (params(), check_run()), not
                # here: a sea on this jacket and water may still be within the limits
                self._params, self._refusal = None, f"wave: {e}"

    @classmethod
    def from_source(cls, source: str | None = None, **overrides) -> MorisonWave:
        """The description in ``source`` (None: packaged) with flat keys replaced.

        Keys: height, depth, wavelength, wavenumber, frequency (None: from dispersion),
        current, rho, g, kinematics, diameter, cd, cm, tmd_elevation, quadrature_points, phi.
        With ``[[jacket.members]]``, diameter, cd and cm replace every member's value, and
        are refused in one line when the members do not share one.
        """
        try:
            wave, jacket = _waves.load_description(source)
            wave, jacket = _waves.with_overrides(wave, jacket, overrides)
        except _waves.WaveError as e:
            raise ForceError(f"wave: {e}") from None
        return cls(wave, jacket, source=source)

    @classmethod
    def for_platform(cls, platform, source: str | None = None, **overrides) -> MorisonWave:
        """As :meth:`from_source`, with the mode shapes scaled to ``platform.phi`` at the TMD."""
        overrides.setdefault("phi", tuple(platform.phi))
        force = cls.from_source(source, **overrides)
        force.validate(platform.n_modes)
        return force

    def params(self) -> np.ndarray:
        self.check_run(0.0)
        self._warn_steepness()
        return self._params.copy()

    def check_run(self, duration: float) -> None:
        """With ``kinematics_above_swl`` != ``"none"``: the trough h - H/2 must stay above
        the seabed and the crest h + H/2 within the mode shapes (one-line ForceError)."""
        if self._params is None:
            raise ForceError(self._refusal)

    def __eq__(self, other: object) -> bool:
        if self._params is None or getattr(other, "_params", 0) is None:
            return (type(other) is type(self) and self.wave == other.wave  # type: ignore
                    and self.jacket == other.jacket)  # type: ignore[attr-defined]
        return super().__eq__(other)

    def __hash__(self) -> int:
        if self._params is None:
            return hash((type(self).__name__, self.wave, self.jacket))
        return super().__hash__()

    def _warn_steepness(self) -> None:
        if self.steepness_warning is not None and not self._warned:
            self._warned = True  # once per force object: warn, never refuse
            warnings.warn(self.steepness_warning, _waves.WaveSteepnessWarning, stacklevel=3)

    def evaluate(self, t, x) -> np.ndarray:
        """f at many points: times t (m,) s and states x (m, n) -> (m, N), reference numpy."""
        x = np.atleast_2d(np.asarray(x, dtype=float))
        n_modes = _n_modes_of(x)
        self.validate(n_modes)
        return _waves.modal_force(self.wave, self.jacket, t, x[:, 1 : 2 * n_modes : 2])

    def __call__(self, x: np.ndarray, t: float) -> np.ndarray:
        return self.evaluate(np.array([float(t)]), np.asarray(x, dtype=float)[None, :])[0]

    def magnitude(self) -> float:
        return _waves.external_bound(self.wave, self.jacket)

    def validate(self, n_modes: int) -> None:
        if self.jacket.n_modes != n_modes:
            raise ForceError(f"wave: the jacket description has {self.jacket.n_modes} mode "
                             f"shapes, the platform {n_modes} modes")

    def floor_matrix(self) -> np.ndarray:
        """(n_floors, N) output map of the jacket's floors (Platform ``floors``)."""
        return self.jacket.floor_matrix()

    def _spec_values(self, wave, jacket) -> dict[str, object]:
        out: dict[str, object] = {}
        for key in _WAVE_SPEC_KEYS:
            if key in ("diameter", "cd", "cm"):  # the members' shared value (None: differ)
                out[key] = jacket.common(key)
                continue
            obj = wave if hasattr(wave, key) else jacket
            out[key] = getattr(obj, key)
        return out

    @property
    def spec(self) -> str:
        """``wave[:FILE][:key=value...]``: the source file and every value that differs."""
        w0, j0 = _waves.load_description(self.source)
        mine = self._spec_values(self.wave, self.jacket)
        base = self._spec_values(w0, j0)
        fields_ = ["wave"] + ([self.source] if self.source is not None else [])
        for key in _WAVE_SPEC_KEYS:
            v = mine[key]
            if v != base[key]:
                if v is None:
                    text = "none"
                elif key == "phi":
                    text = ",".join(repr(float(p)) for p in v)  # type: ignore[union-attr]
                elif isinstance(v, float):
                    text = repr(v)  # round-trips exactly
                else:
                    text = str(v)
                fields_.append(f"{key}={text}")
        spec = ":".join(fields_)
        # The rest (mode shapes, floors, legs) must come from the file as it is.
        try:
            back = _parse_wave(spec)
        except ForceError:
            back = None
        if back is None or back.wave != self.wave or back.jacket != self.jacket:
            raise ForceError("wave: this jacket differs from its source file in mode shapes, "
                             "floors or legs; write it to a TOML file to name it in a spec")
        return spec

    def __repr__(self) -> str:
        try:
            return f"MorisonWave({self.spec!r})"
        except ForceError:
            return f"MorisonWave(<custom jacket, source {self.source!r}>)"


def wet_model(platform, force: MorisonWave):
    """The platform and wave force with the submerged legs' added mass (``added_mass =
    "legs"``): the given modes are taken as dry, the returned ones are wet.

    The added mass M_a = Phi^T (rho (Cm - 1) pi D^2 / 4 per member and metre, over each
    member's wetted part, D with marine growth; the option keeps its name "legs") Phi
    (:func:`jacketctl.model.waves.added_mass_matrix`) joins the unit modal mass of eq. (3):
    (I + M_a) z'' + C z' + diag(w^2) z = ..., and the generalised eigenproblem
    diag(w^2) v = w_wet^2 (I + M_a) v (:func:`jacketctl.model.waves.wet_modes`) gives the
    wet modes, mass-normalised again, z = V q. Returned: the platform with w -> w_wet,
    phi -> V^T phi (the wet shapes at the TMD), floors -> floors V; and the force with
    the jacket's shapes Phi -> V^T Phi (``"combination"`` shapes), so the Morison load is
    projected on the wet modes. Our choices: the damping ratios xi_i stay those given
    (modal damping of the wet modes), the TMD is unchanged. The inertia term
    rho Cm (pi D^2/4) a of the force keeps Cm (water acceleration); only the
    structure-acceleration part -(Cm - 1) rho (pi D^2/4) x'' moves to the mass side.

    Parameters
    ----------
    platform : :class:`jacketctl.model.platform.Platform` (dry modes)
    force : :class:`MorisonWave` for that platform (its jacket's phi equals platform.phi)

    Returns (Platform, MorisonWave); raises :class:`ForceError` for Cm < 1 or a mismatch.
    """
    if not isinstance(force, MorisonWave):
        raise ForceError("added mass: expected a MorisonWave (its legs carry the added mass)")
    force.validate(platform.n_modes)
    phi = np.asarray(platform.phi, dtype=float)
    if not np.allclose(force.jacket.phi, phi, rtol=1e-12, atol=0.0):
        raise ForceError("added mass: the force's mode shapes are not scaled to this "
                         "platform's phi (build it with MorisonWave.for_platform)")
    try:
        ma = _waves.added_mass_matrix(force.wave, force.jacket)
    except _waves.WaveError as e:
        raise ForceError(f"added mass: {e}") from None
    w_wet, V = _waves.wet_modes(platform.w, ma)
    phi_wet = V.T @ phi
    floors = np.asarray(platform.floors, dtype=float) @ V
    jac = force.jacket
    shapes = []
    for i in range(platform.n_modes):
        # psi_i = sum_j V_ji Phi_j, Phi_j = phi_j psi_j / psi_j(s_TMD): exactly phi_wet_i at
        # the TMD, so Jacket's scaling to phi_wet leaves it as it is.
        coeffs = tuple(float(V[j, i] * phi[j] / float(m(jac.tmd_elevation)))
                       for j, m in enumerate(jac.modes))
        shapes.append(_waves.ModeShape("combination", values=coeffs, parts=tuple(jac.modes)))
    wet_jacket = _dc_replace(jac, modes=tuple(shapes), phi=tuple(float(p) for p in phi_wet))
    wet_platform = platform.replace(w=tuple(float(x) for x in w_wet),
                                    phi=tuple(float(p) for p in phi_wet),
                                    floors=tuple(tuple(float(v) for v in r) for r in floors),
                                    floor_names=platform.floor_names)
    return wet_platform, MorisonWave(force.wave, wet_jacket, source=force.source)


def apply_added_mass(platform, force, added_mass: str = "none"):
    """The ``added_mass`` option: ``"none"`` (default, the paper's: the given frequencies are
    the model's; returns (platform, force) unchanged) or ``"legs"`` (the given frequencies
    are dry: :func:`wet_model`). Returns (Platform, ForceModel)."""
    if added_mass == "none":
        return platform, force
    if added_mass == "legs":
        return wet_model(platform, force)
    raise ForceError(f"added_mass: expected one of {', '.join(_waves.ADDED_MASS)}, "
                     f"got {added_mass!r}")


def require_mean_level(force, what: str) -> None:
    """Raise :class:`ForceError` (one line) when ``force`` (a :class:`MorisonWave` or
    :class:`IrregularWave`) wets its members above the mean level (``kinematics_above_swl``
    != ``"none"``): for the analyses ``what`` linearised about the mean water level (the
    spectral method), which have no surface term and must not ignore the option."""
    option = getattr(getattr(force, "jacket", None), "kinematics_above_swl", "none")
    if option != "none":
        raise ForceError(f"{what}: kinematics_above_swl = {option!r} is not supported (the "
                         "linearisation is about the mean water level); use 'none', or "
                         "simulate for the load above it")


#: Fields of a ``sea`` spec that describe the sea state (the rest are ``wave`` keys).
_SEA_SPEC_KEYS = ("hs", "tp", "gamma", "seed", "components", "discretisation", "band_max")


class IrregularWave(ForceModel):
    """Self-excited Morison force under an irregular sea (random-phase Airy components).

    The force of :class:`MorisonWave` (relative-velocity drag + inertia on the legs,
    projected on the modes), with the water kinematics summed over the components of a
    :class:`jacketctl.model.seas.SeaState` (equal-energy discretisation, k from dispersion; see
    :mod:`jacketctl.model.seas`). The jacket (legs, Cd, Cm, mode shapes) and the water (depth,
    current, rho, g) come from ``base``, the regular-wave force whose wave it replaces: so a
    preset's calibrated force keeps its Cd, Cm (``base = preset.wave_force()``).

    Parameters
    ----------
    sea : :class:`jacketctl.model.seas.SeaState`
    base : :class:`MorisonWave` (None: the packaged description)
    """

    KIND = KIND_SEA
    DEPENDS_ON_STATE = True

    def __init__(self, sea, base: MorisonWave | None = None) -> None:
        if not isinstance(sea, _seas.SeaState):
            raise ForceError("sea: expected a seas.SeaState")
        base = MorisonWave() if base is None else base
        if not isinstance(base, MorisonWave):
            raise ForceError("sea: base must be a MorisonWave (jacket and water)")
        self.sea = sea
        self.base = base
        self.wave = base.wave
        self.jacket = base.jacket
        try:
            if base.jacket.kinematics_above_swl == "none":
                self._params = _waves.pack_irregular_params(sea, base.wave, base.jacket)
            else:  # wetted to the instantaneous surface: its own kernel kind
                self.KIND = KIND_SURFACE
                self._params = _waves.pack_irregular_surface_params(sea, base.wave,
                                                                    base.jacket)
        except _waves.WaveError as e:
            raise ForceError(f"sea: {e}") from None
        # warned once when the kernel takes the parameters; never refused
        self.steepness_warning = _waves.check_sea_steepness(sea, base.wave, warn=False)
        self._warned = False

    _warn_steepness = MorisonWave._warn_steepness

    def params(self) -> np.ndarray:
        self._warn_steepness()
        return self._params.copy()

    def check_run(self, duration: float) -> None:
        """With ``kinematics_above_swl`` != ``"none"``: the trough and crest over the run
        (:func:`jacketctl.model.waves.check_sea_surface`)."""
        if self.KIND != KIND_SURFACE:
            return
        try:
            _waves.check_sea_surface(self.sea, self.wave, self.jacket, duration)
        except _waves.WaveError as e:
            raise ForceError(f"sea: {e}") from None

    def evaluate(self, t, x) -> np.ndarray:
        """f at times t (m,) s and states x (m, n) -> (m, N), reference numpy."""
        x = np.atleast_2d(np.asarray(x, dtype=float))
        n_modes = _n_modes_of(x)
        self.validate(n_modes)
        return _waves.irregular_modal_force(self.sea, self.wave, self.jacket, t,
                                            x[:, 1 : 2 * n_modes : 2])

    def __call__(self, x: np.ndarray, t: float) -> np.ndarray:
        return self.evaluate(np.array([float(t)]), np.asarray(x, dtype=float)[None, :])[0]

    def magnitude(self) -> float:
        return _waves.irregular_external_bound(self.sea, self.wave, self.jacket)

    def validate(self, n_modes: int) -> None:
        self.base.validate(n_modes)

    def floor_matrix(self) -> np.ndarray:
        return self.jacket.floor_matrix()

    @property
    def spec(self) -> str:
        """``sea:SPECTRUM:hs=..:tp=..:gamma=..:seed=..:components=..[:FILE][:key=value]``
        (the ``wave`` part as in :attr:`MorisonWave.spec`)."""
        s = self.sea
        head = (f"sea:{s.spectrum}:hs={s.hs!r}:tp={s.tp!r}:gamma={s.gamma!r}:seed={s.seed}"
                f":components={s.components}")
        if s.discretisation != "equal-energy":  # the old specs stay as they were
            head += f":discretisation={s.discretisation}"
        if s.band_max is not None:
            head += f":band_max={s.band_max!r}"
        rest = self.base.spec.split(":", 1)
        return head + (f":{rest[1]}" if len(rest) > 1 else "")

    def __repr__(self) -> str:
        return f"IrregularWave({self.sea.label})"


def _parse_sea(spec: str, description=None) -> IrregularWave:
    parts = [p.strip() for p in spec.strip().split(":")]
    if len(parts) < 2 or "=" in parts[1]:
        raise ForceError(f"force {spec!r}: expected sea:SPECTRUM:hs=H:tp=T[:gamma=G][:seed=S]"
                         f"[:components=N][:FILE][:wave keys]")
    kw: dict[str, object] = {}
    rest: list[str] = []
    for field in parts[2:]:
        key, eq, text = (a.strip() for a in field.partition("="))
        if eq and key in _SEA_SPEC_KEYS:
            if key in kw:
                raise ForceError(f"force {spec!r}: {key} given twice")
            if key == "discretisation":
                kw[key] = text
            elif key in ("seed", "components"):
                try:
                    kw[key] = int(text)
                except ValueError:
                    raise ForceError(f"force {spec!r}: {key} is not an integer: "
                                     f"{text!r}") from None
            else:
                kw[key] = _number(key, text, spec)
        else:
            rest.append(field)
    for key in ("hs", "tp"):
        if key not in kw:
            raise ForceError(f"force {spec!r}: {key} is required")
    try:
        sea = _seas.SeaState(spectrum=parts[1].lower(), **kw)  # type: ignore[arg-type]
    except _seas.SeaError as e:
        raise ForceError(f"force {spec!r}: {e}") from None
    return IrregularWave(sea, _parse_wave(":".join(["wave", *rest]), description))


def _parse_wave(spec: str, description=None) -> MorisonWave:
    parts = [p.strip() for p in spec.strip().split(":")]
    source: str | None = None
    overrides: dict[str, object] = {}
    for i, field in enumerate(parts[1:], start=1):
        if "=" not in field:
            if i != 1 or not field:
                raise ForceError(f"force {spec!r}: expected wave[:FILE][:key=value...]")
            source = field
            continue
        key, _, text = (a.strip() for a in field.partition("="))
        if key not in _WAVE_SPEC_KEYS and key != "wavelength":
            raise ForceError(f"force {spec!r}: unknown wave key {key!r} "
                             f"(known: wavelength, {', '.join(_WAVE_SPEC_KEYS)})")
        if key in overrides:
            raise ForceError(f"force {spec!r}: {key} given twice")
        value: object
        if key in ("kinematics", "kinematics_above_swl"):
            value = text
        elif key == "phi":
            value = tuple(_number(f"phi[{j}]", p, spec) for j, p in enumerate(text.split(",")))
        elif key in ("wavenumber", "frequency", "wavelength") and text.lower() == "none":
            value = None
        elif key == "quadrature_points" and text.lower() == "auto":
            value = "auto"
        elif key == "quadrature_points":
            try:
                value = int(text)
            except ValueError:
                raise ForceError(f"force {spec!r}: quadrature_points is not an integer: "
                                 f"{text!r}") from None
        else:
            value = _number(key, text, spec)
        overrides[key] = value
    if source is None and description is not None:  # an in-memory (inline) description
        try:
            wave, jacket = _waves.with_overrides(*description, overrides)
        except _waves.WaveError as e:
            raise ForceError(f"wave: {e}") from None
        return MorisonWave(wave, jacket)
    return MorisonWave.from_source(source, **overrides)


def _number(field: str, text: str, spec: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise ForceError(f"force {spec!r}: {field} is not a number: {text!r}") from None
    if not math.isfinite(v):
        raise ForceError(f"force {spec!r}: {field} must be finite, got {text!r}")
    return v


def parse_force(spec: str, n_modes: int, description=None) -> ForceModel:
    """Read a force specification for a platform with ``n_modes`` modes.

    Accepted forms: ``none``, ``harmonic:AMP:FREQ:MODE`` (AMP in the units of f
    in eq. (3), FREQ in rad/s >= 0, MODE 1-based in 1..n_modes) and
    ``wave[:FILE][:key=value...]`` (:class:`MorisonWave`: the jacket TOML FILE, default the
    packaged ``data/jacket_paper.toml``, with flat values such as ``cd=0.8`` or
    ``kinematics=potential`` replaced; a FILE path must not contain ':') and
    ``sea:SPECTRUM:hs=H:tp=T[:gamma=G][:seed=S][:components=N][:discretisation=D]
    [:band_max=W][:FILE][:key=value...]``
    (:class:`IrregularWave`, SPECTRUM ``jonswap`` or ``pm``, Hs in m, Tp in s, then the
    ``wave`` part for the jacket and water). Raises
    :class:`ForceError` (a ``ValueError``) with a one-line message otherwise.

    ``description``: a (:class:`~jacketctl.model.waves.WaveSpec`,
    :class:`~jacketctl.model.waves.Jacket`) pair that a ``wave``/``sea`` spec naming no FILE
    starts from instead of the packaged file (a preset's inline description).
    """
    if not isinstance(spec, str):
        raise ForceError(f"force specification must be a string, got {type(spec).__name__}")
    s = spec.strip()
    parts = [p.strip() for p in s.split(":")]
    kind = parts[0].lower()
    if kind == "none":
        if len(parts) != 1:
            raise ForceError(f"force {spec!r}: 'none' takes no fields")
        return NoForce()
    if kind == "harmonic":
        if len(parts) != 4:
            raise ForceError(
                f"force {spec!r}: expected harmonic:AMP:FREQ:MODE (3 fields), "
                f"got {len(parts) - 1}"
            )
        amp = _number("AMP", parts[1], spec)
        freq = _number("FREQ", parts[2], spec)
        if freq < 0.0:
            raise ForceError(f"force {spec!r}: FREQ must be >= 0 rad/s, got {freq:g}")
        try:
            mode = int(parts[3])
        except ValueError:
            raise ForceError(f"force {spec!r}: MODE is not an integer: {parts[3]!r}") from None
        if not 1 <= mode <= n_modes:
            raise ForceError(f"force {spec!r}: MODE {mode} out of range 1..{n_modes}")
        return Harmonic(amp, freq, mode)
    if kind == "wave":
        force = _parse_wave(s, description)
        force.validate(n_modes)
        return force
    if kind == "sea":
        sea_force = _parse_sea(s, description)
        sea_force.validate(n_modes)
        return sea_force
    raise ForceError(
        f"unknown force {spec!r} (known: none, harmonic:AMP:FREQ:MODE, wave[:FILE][:key=value], "
        "sea:SPECTRUM:hs=H:tp=T[:key=value])"
    )
