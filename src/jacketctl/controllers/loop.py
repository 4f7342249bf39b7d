"""The closed loop as one object: platform + controller + actuator delay.

:class:`ClosedLoop` puts the library's functions behind one object, in the spirit of
python-control: ``ClosedLoop(platform, K, tau).margin()`` is
:func:`jacketctl.analysis.margin.delay_margin` of the platform's A, B (eq. (4)) and K,
``.simulate(...)`` is :func:`jacketctl.simulation.kernel.simulate` (or
:func:`~jacketctl.controllers.simulate_controller` for a controller law), and the
:class:`LoopResult` it returns knows its platform, so ``result.metrics(window)`` is
:func:`jacketctl.simulation.metrics.measure` without the matrices C, s. Nothing is computed
here that the functions do not compute: the objects only hold the arguments.

The controller is a static gain K (n,) (u = K x, N per unit state), a
:class:`~jacketctl.controllers.base.ControllerLaw` (LQR, H-infinity, DOFC, ISMC, NLC: the
exact analyses use the augmented realisation X = [x; xc] of :mod:`.base`, exact for a
linear law) or a :class:`~jacketctl.controllers.predictor.PredictorController`
(simulation only).

Several actuators (a platform with m > 1 TMDs): K (m, n), a law with m outputs, and tau a
number (the common delay) or m delays (s, one per channel, u_i(t) = K_i x(t - tau_i)). The
margin is the simultaneous common-delay one (:meth:`ClosedLoop.margin`),
:meth:`ClosedLoop.loop_at_a_time` gives the per-channel margins beside it; the stability and
roots at a delay vector are by collocation. A predictor stays a one-actuator law.

The designs of :mod:`jacketctl.synthesis` return this object from ``design.loop(tau)``
(the factory mechanism of :mod:`jacketctl.synthesis.designs`, docs/architecture.md).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..analysis import frequency as fr
from ..analysis.margin import (
    NotStabilisingError,
    characteristic_roots,
    characteristic_roots_delays,
    delay_margin,
    loop_at_a_time_margins,
    loop_stability,
    loop_stability_delays,
)
from ..io.tables import PandasMissingError, require_pandas
from ..model.forces import ForceModel, MorisonWave
from ..model.platform import Platform
from ..model.presets import Preset, force_from_spec, get_preset
from ..model.seas import SeaState
from .base import (
    ActuatorLimits,
    ControlledRun,
    ControllerLaw,
    controller_delay_analysis,
    measure_controller,
    simulate_controller,
    state_feedback,
    state_labels,
)
from .predictor import (
    PredictorController,
    PredictorRun,
    measure_predictor,
    mismatch_analysis,
    simulate_predictor,
)
from .seastate import linearise_sea, sea_input, small_amplitude_input, spectral_response

__all__ = ["ClosedLoop", "LoopResult", "PandasMissingError", "loop_from_design"]

#: The collocation's reach (|s| tau) for the H-infinity sweep's root hints (m > 1).
_ROOT_REACH = 96.0


def _delay(tau: Any, m: int = 1) -> float | tuple[float, ...]:
    """A delay (s, float >= 0); with m > 1 actuators also m delays, one per channel
    (a tuple of floats)."""
    if m > 1 and not isinstance(tau, (str, bytes)) and np.ndim(tau) == 1:
        vals = list(tau)
        if len(vals) != m:
            raise ValueError(f"tau: expected a delay in s or {m} delays (one per actuator), "
                             f"got {len(vals)}")
        return tuple(_delay(v) for v in vals)
    if isinstance(tau, bool):
        raise ValueError(f"tau: expected a delay in s, got {tau!r}")
    try:
        t = float(tau)
    except (TypeError, ValueError):
        raise ValueError(f"tau: expected a delay in s, got {tau!r}") from None
    if not (math.isfinite(t) and t >= 0.0):
        raise ValueError(f"tau: must be a finite delay >= 0 s, got {tau!r}")
    return t


@dataclass(frozen=True, eq=False)
class ClosedLoop:
    """The platform under a controller with actuator delay tau, eq. (3).

    ``ClosedLoop(platform, controller, tau)``; frozen, validated at construction (one-line
    ``ValueError``).

    Parameters
    ----------
    platform : Platform, Preset or str
        The plant (eqs. (1)-(4)): a :class:`~jacketctl.model.platform.Platform`, a
        :class:`~jacketctl.model.presets.Preset` or a preset name (``"paper"``,
        ``"paper-calibrated"``, a preset file). With a preset, ``simulate`` takes its run
        length and ``force="wave"`` its wave force. Stored as the Platform; the preset in
        ``preset``.
    controller : array (n,) or (m, n), ControllerLaw or PredictorController
        A static gain K, u = K x (N per unit state, n = 2 N + 2 m states; (m, n) for a
        platform with m > 1 TMDs), or a controller law of :mod:`jacketctl.controllers`
        (its plant order must be n, its outputs m).
    tau : float or sequence of m floats
        Actuator delay, s (>= 0): the structure receives u(t - tau). With m > 1 actuators
        a number is the common delay, m numbers one delay per channel (stored as a tuple).
    preset : Preset or None
        Set from ``platform`` when that is a preset or a preset name.
    limits : ActuatorLimits or None
        Actuator limits applied in ``simulate`` (:class:`~jacketctl.controllers.ActuatorLimits`;
        not with a predictor). The exact analyses are the unlimited linear loop's.
    """

    platform: Platform
    controller: Any
    tau: float | tuple[float, ...]
    preset: Preset | None = None
    limits: ActuatorLimits | None = None
    _gain: np.ndarray | None = field(default=None, init=False, repr=False)

    def __post_init__(self) -> None:
        plat, preset = self.platform, self.preset
        if isinstance(plat, str):
            preset = get_preset(plat)  # ConfigError (a ValueError) for an unknown name
            plat = preset.platform
        elif isinstance(plat, Preset):
            preset, plat = plat, plat.platform
        if not isinstance(plat, Platform):
            raise ValueError(f"platform: expected a Platform, a Preset or a preset name, got "
                             f"{type(plat).__name__}")
        if preset is not None and not isinstance(preset, Preset):
            raise ValueError(f"preset: expected a Preset or None, got {type(preset).__name__}")
        n = plat.n_states
        m = plat.n_tmds
        ctrl = self.controller
        gain = None
        if isinstance(ctrl, ControllerLaw):
            if ctrl.n_plant != n:
                raise ValueError(f"controller {ctrl.name}: measures a {ctrl.n_plant}-state "
                                 f"plant, the platform has {n} states")
            if ctrl.n_inputs != m:
                raise ValueError(f"controller {ctrl.name}: drives {ctrl.n_inputs} "
                                 f"actuator(s), the platform has {m}")
        elif isinstance(ctrl, PredictorController):
            if m > 1:
                raise ValueError(f"controller {ctrl.name}: a predictor drives one actuator, "
                                 f"the platform has {m}")
            if ctrl.gain.size != n:
                raise ValueError(f"controller {ctrl.name}: a {ctrl.gain.size}-state model, "
                                 f"the platform has {n} states")
        else:
            try:
                gain = np.array(ctrl, dtype=float)
            except (TypeError, ValueError):
                raise ValueError(f"controller: expected a gain K ({n},), a ControllerLaw or a "
                                 f"PredictorController, got {type(ctrl).__name__}") from None
            if m > 1:
                if gain.shape != (m, n):
                    raise ValueError(f"controller: a gain K needs shape ({m}, {n}) for {m} "
                                     f"actuators, got {gain.shape}")
            elif gain.shape not in ((n,), (1, n)):
                raise ValueError(f"controller: a gain K needs shape ({n},), got {gain.shape}")
            else:
                gain = gain.reshape(n)
            if not np.all(np.isfinite(gain)):
                raise ValueError("controller: gain entries must be finite")
            gain.setflags(write=False)
            ctrl = gain
        if self.limits is not None and not isinstance(self.limits, ActuatorLimits):
            raise ValueError(f"limits: expected ActuatorLimits or None, got "
                             f"{type(self.limits).__name__}")
        object.__setattr__(self, "platform", plat)
        object.__setattr__(self, "preset", preset)
        object.__setattr__(self, "controller", ctrl)
        object.__setattr__(self, "_gain", gain)
        object.__setattr__(self, "tau", _delay(self.tau, m))

    # ------------------------------------------------------------------ views
    @classmethod
    def from_design(cls, design: Any, tau: float | None = None, platform: Any = None
                    ) -> ClosedLoop:
        """The loop of a design's gain (``design.gain`` (n,)) at delay ``tau`` (s).

        tau None: the design's own delay (``design.tau``; an SFC design has none). platform
        None: the design's (``design.platform``, set when it was designed from a Platform).
        """
        return loop_from_design(design, tau, platform)

    @property
    def gain(self) -> np.ndarray | None:
        """K (n,) ((m, n) for m > 1 actuators), N per unit state, of a static-gain loop;
        None for a controller law."""
        return self._gain

    @property
    def n_actuators(self) -> int:
        """m, the platform's number of TMDs / actuators."""
        return self.platform.n_tmds

    @property
    def taus(self) -> np.ndarray:
        """(m,) the delay of each actuator channel, s (the common delay repeated)."""
        return np.broadcast_to(np.asarray(self.tau, dtype=float),
                               (self.n_actuators,)).copy()

    @property
    def common_delay(self) -> bool:
        """True when every channel has the same delay (always for one actuator)."""
        return bool(np.all(self.taus == self.taus[0]))

    def _stroke(self) -> np.ndarray:
        """The stroke vector s (n,) for one TMD, the stroke matrix (m, n) for m."""
        p = self.platform
        return p.stroke_vector() if p.n_tmds == 1 else p.stroke_matrix()

    @property
    def n_states(self) -> int:
        """n = 2 N + 2, the plant's state count."""
        return self.platform.n_states

    def with_delay(self, tau: float | tuple[float, ...]) -> ClosedLoop:
        """The same loop at another delay ``tau`` (s; m delays for m > 1 actuators)."""
        return ClosedLoop(self.platform, self.controller, tau, preset=self.preset,
                          limits=self.limits)

    def _linear_realisation(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(A, B, K) of x' = A x + B K x(t - tau) whose characteristic function is the loop's:
        the plant's for a gain, the augmented X = [x; xc] of a linear law (.base)."""
        A, B, D = self.platform.matrices()
        if self._gain is not None:
            return A, B, self._gain
        c = self.controller
        if isinstance(c, PredictorController):
            raise ValueError("a predictor loop has no finite-dimensional realisation here: use "
                             "jacketctl.controllers.mismatch_analysis for its exact stability")
        if not c.is_linear:
            raise ValueError(f"{c.name}: a switching law has no exact delay analysis; use "
                             f"ClosedLoop(platform, law.linearised(), tau) for its small-"
                             "signal loop")
        Aa, Ba, _, Ka, _ = c.augmented(A, B, D)
        return Aa, Ba, Ka

    # ------------------------------------------------------------------ analyses
    def margin(self) -> float | None:
        """Exact delay margin, s: the loop is stable for every delay 0 <= tau < margin.

        :func:`jacketctl.analysis.margin.delay_margin` (eq. (22)'s exact counterpart) of
        A, B, K, or of the augmented realisation of a linear law
        (:func:`~jacketctl.controllers.controller_delay_analysis`). None: stable for every
        delay. Independent of ``tau``. Raises ``NotStabilisingError`` (a ``ValueError``) when
        the delay-free loop is not Hurwitz, ``ValueError`` for a switching law or a
        predictor. With m > 1 actuators: the simultaneous margin, the same delay on every
        channel (det(I - L(s) e^{-s tau}), L (m, m)); see :meth:`loop_at_a_time`.
        """
        A, B, K = self._linear_realisation()
        if self._gain is not None:
            return delay_margin(A, B, K)
        res = controller_delay_analysis(*self.platform.matrices()[:2], self.controller)
        if not res.stable_at_zero:
            alpha = float(np.max(np.linalg.eigvals(A + _bk(B, K)).real))
            raise NotStabilisingError(
                f"the delay-free loop is not Hurwitz (spectral abscissa {alpha:.6g} 1/s >= 0): "
                "no delay margin")
        return res.delay_margin

    def loop_at_a_time(self):
        """Loop-at-a-time delay margins (channel i delayed alone, the others closed
        delay-free, as MATLAB's ``allmargin``) beside the simultaneous one:
        :func:`jacketctl.analysis.margin.loop_at_a_time_margins` of the loop's (A, B, K)
        (the augmented realisation for a linear law), a
        :class:`~jacketctl.analysis.margin.LoopAtATimeMargins`. Independent of ``tau``."""
        return loop_at_a_time_margins(*self._linear_realisation())

    def stability(self):
        """Stability at ``tau``: :class:`jacketctl.analysis.margin.LoopStability`
        (``stable``, ``delay_margin`` s, ``rightmost_root`` 1/s) of
        :func:`~jacketctl.analysis.margin.loop_stability` (exact) for a common delay; for
        m > 1 distinct channel delays the
        :class:`~jacketctl.analysis.margin.DelayVectorStability` of
        :func:`~jacketctl.analysis.margin.loop_stability_delays` (rightmost root by
        collocation)."""
        if not self.common_delay:
            return loop_stability_delays(*self._linear_realisation(), self.taus)
        return loop_stability(*self._linear_realisation(), float(self.taus[0]))

    def roots(self, n_roots: int = 6) -> np.ndarray:
        """Rightmost characteristic roots (1/s) at ``tau``, by real part descending.

        :func:`jacketctl.analysis.margin.characteristic_roots` of
        det(sI - A - B K e^{-s tau}) = 0 (of the augmented realisation for a linear law);
        for m > 1 distinct channel delays
        :func:`~jacketctl.analysis.margin.characteristic_roots_delays`.
        Returns a complex array of shape (min(n_roots, available),).
        """
        if not self.common_delay:
            return characteristic_roots_delays(*self._linear_realisation(), self.taus,
                                               n_roots=n_roots)
        return characteristic_roots(*self._linear_realisation(), float(self.taus[0]),
                                    n_roots=n_roots)

    def statespace(self):
        """The delay-free loop (tau = 0) as a python-control ``StateSpace``.

        States: x (n,) for a gain, [x; xc] (n + nc,) for a linear law; dynamics A + B K
        (augmented: Aa + Ba Ka). Inputs: the external force f (N,) through D (eq. (3));
        outputs: the floor displacements y = C x (n_out,), m. Its poles are eig(A + B K).
        """
        import control  # lazy: python-control is only needed here

        A, B, K = self._linear_realisation()
        _, _, D = self.platform.matrices()
        C = self.platform.output_matrix()
        extra = A.shape[0] - D.shape[0]  # the controller's states
        Dp = np.vstack([D, np.zeros((extra, D.shape[1]))])
        Cp = np.hstack([C, np.zeros((C.shape[0], extra))])
        return control.ss(A + _bk(B, K), Dp, Cp, np.zeros((C.shape[0], D.shape[1])))

    # ------------------------------------------------------------------ frequency domain
    def _frequency_args(self):
        """(kind, A, B, D, C, s) with kind "gain", "law" or "predictor"; one-line ValueError
        for a switching law (no FRF)."""
        A, B, D = self.platform.matrices()
        C, s = self.platform.output_matrix(), self._stroke()
        c = self.controller
        if self._gain is not None:
            return "gain", A, B, D, C, s
        if isinstance(c, PredictorController):
            return "predictor", A, B, D, C, s
        if not c.is_linear:
            raise ValueError(f"{c.name}: a switching/nonlinear law has no frequency response "
                             "(use law.linearised() for its small-signal loop)")
        return "law", A, B, D, C, s

    def frequency_response(self, omega, outputs=None, inputs=None, *, sea=None, base=None):
        """Exact closed-loop frequency responses at ``tau`` (the delay as e^{-j w tau}).

        :mod:`jacketctl.analysis.frequency`: from each modal force f_j and from the wave
        elevation ``eta`` (per metre of wave amplitude: the RAO) to the floor displacements
        (``floors``, m), absolute floor accelerations (``accel``, m/s^2), the applied control
        force (``control``, N) and the TMD stroke (``stroke``, m), per unit input.

        Parameters
        ----------
        omega : (m,) frequencies, rad/s
        outputs : a subset of ``floors``, ``accel``, ``control``, ``stroke`` (default all)
        inputs : the inputs to keep: 1-based force components (``1`` or ``"f1"``) and/or
            ``"eta"`` (default all the force components, no ``eta``)
        sea : None (default) or a :class:`~jacketctl.model.seas.SeaState`: the linearisation
            point of the wave force for ``eta`` (:meth:`elevation_input`): None the
            small-amplitude limit, a sea state the Borgman fixed point of
            :meth:`spectral`'s linearisation with this loop's controller
        base : the regular-wave force whose jacket and water ``eta`` loads (None: the
            preset's wave force, else the packaged description scaled to the platform)

        Returns a :class:`~jacketctl.analysis.frequency.FrequencyResponse` (its
        ``linearisation`` names the linearisation when ``eta`` is an input). The ``f_j``
        channels are the plant's (f is eq. (3)'s total modal force, drag included); the
        ``eta`` channels carry the linearised drag's equivalent damping. ValueError for
        ISMC/NLC.
        """
        kind, A, B, D, C, s = self._frequency_args()
        forces, eta = self._parse_inputs(inputs, D.shape[1], sea, base)
        parts = []
        if forces:
            names = tuple(f"f{i}" for i in forces)
            Df = D[:, [i - 1 for i in forces]]
            parts.append(self._frf(kind, A, B, Df, C, s, omega, outputs, names, None))
        el = None
        if eta:
            el = self.elevation_input(sea, base)
            parts.append(self._frf(kind, el.A_eq, B, el.columns, C, s, omega, outputs,
                                   ("eta",), A))
        if len(parts) == 1:
            r = parts[0]
        else:
            r = dataclasses.replace(
                parts[0], groups={g: np.concatenate([p.groups[g] for p in parts], axis=2)
                                  for g in parts[0].groups},
                input_names=tuple(nm for p in parts for nm in p.input_names))
        return dataclasses.replace(r, linearisation=None if el is None else el.linearisation)

    def _frf(self, kind, A, B, D, C, s, omega, outputs, names, A_model):
        c = self.controller
        kw = {"C": C, "s": s, "outputs": outputs, "input_names": names}
        if kind == "gain":
            return fr.frequency_response(A, B, D, self._gain, self._tau_arg(), omega, **kw)
        if self.n_actuators > 1:  # a linear law: the m-input response of its realisation
            Aa, Ba, Da, Ka, C2, s2 = self._augmented_frf(A, B, D, C, s)
            return fr.frequency_response(Aa, Ba, Da, Ka, self._tau_arg(), omega,
                                         **{**kw, "C": C2, "s": s2})
        if kind == "predictor":
            model = None if A_model is None else (A_model, B)
            return fr.frequency_response_predictor(A, B, D, c.gain, c.h, self.tau, omega,
                                                   model=model, **kw)
        return fr.frequency_response_loop(A, B, D, c.Cy, c.Ac, c.Bc, c.Cc, c.Dc, self.tau,
                                          omega, **kw)

    def _tau_arg(self):
        """tau as the analysis functions take it: a float, or (m,) delays for m > 1."""
        return self.tau if isinstance(self.tau, float) else self.taus

    def _augmented_frf(self, A, B, D, C, s):
        """(Aa, Ba, Da, Ka, C, s) of an m-output linear law in X = [x; xc], the outputs
        padded with zero columns for the controller's states. D: constant (n, N) only."""
        if callable(D) or np.ndim(D) == 3:
            raise ValueError(f"{self.controller.name}: the wave-elevation input of a "
                             "several-actuator law is not implemented (use a static gain)")
        Aa, Ba, Da, Ka, _ = self.controller.augmented(A, B, D)
        extra = Aa.shape[0] - A.shape[0]
        pad = ((0, 0), (0, extra))
        return Aa, Ba, Da, Ka, np.pad(C, pad), np.pad(np.atleast_2d(s), pad)

    @staticmethod
    def _parse_inputs(inputs, n_forces: int, sea=None, base=None) -> tuple[list[int], bool]:
        """(1-based force components, whether ``eta`` is asked for); ``sea``/``base`` only
        with ``eta`` (they would be ignored otherwise)."""
        forces, eta = ClosedLoop._inputs_of(inputs, n_forces)
        if not eta and (sea is not None or base is not None):
            raise ValueError("sea, base: they linearise the wave elevation's input; add 'eta' "
                             "to inputs")
        return forces, eta

    @staticmethod
    def _inputs_of(inputs, n_forces: int) -> tuple[list[int], bool]:
        if inputs is None:
            return list(range(1, n_forces + 1)), False
        if isinstance(inputs, (str, int, np.integer)):
            inputs = [inputs]
        try:
            inputs = list(inputs)
        except TypeError:
            raise ValueError(f"inputs: expected a list of force components and/or 'eta', "
                             f"got {inputs!r}") from None
        forces: list[int] = []
        eta = False
        bad = f"inputs: distinct 1-based force components 1..{n_forces} (or f1..f{n_forces}) " \
              f"and/or 'eta', got {inputs}"
        for item in inputs:
            if isinstance(item, str):
                txt = item.strip()
                if txt == "eta":
                    if eta:
                        raise ValueError(bad)
                    eta = True
                    continue
                digits = txt[1:] if txt.startswith("f") else txt  # "f2" or "2"
                if not digits.isdigit():
                    raise ValueError(bad)
                j = int(digits)
            elif isinstance(item, (int, np.integer)) and not isinstance(item, bool):
                j = int(item)
            else:
                raise ValueError(bad)
            if j < 1 or j > n_forces or j in forces:
                raise ValueError(bad)
            forces.append(j)
        if not forces and not eta:
            raise ValueError(bad)
        return forces, eta

    def _wave_base(self, base):
        """The regular-wave force whose jacket and water the wave loads."""
        if base is None:
            if self.preset is not None:
                return self.preset.wave_force(self.platform)
            return MorisonWave.for_platform(self.platform)
        if not isinstance(base, MorisonWave):
            raise ValueError(f"base: expected a MorisonWave (jacket and water), got "
                             f"{type(base).__name__}")
        base.validate(self.platform.n_modes)
        return base

    def elevation_input(self, sea=None, base=None):
        """The wave elevation as a linear input:
        :class:`~jacketctl.controllers.seastate.ElevationInput` (G(w), the equivalent damping
        C, A_eq = A - D C S_v) linearised in the small-amplitude limit (``sea`` None: the drag
        about the current only, c_q = 2 |U|) or at the Borgman fixed point of ``sea`` (a
        :class:`~jacketctl.model.seas.SeaState`;
        :func:`~jacketctl.controllers.seastate.linearise_sea` with this loop's controller; its
        equivalent loop may be unstable: the RAO's stability is then reported, not raised).
        Raises ``SpectralError`` when the linearisation does not converge."""
        plat = self.platform
        b = self._wave_base(base)
        if sea is None:
            return small_amplitude_input(plat, b)
        if not isinstance(sea, SeaState):
            raise ValueError(f"sea: expected a SeaState or None, got {type(sea).__name__}")
        ctrl = self._gain if self._gain is not None else self.controller
        lin = linearise_sea(plat, ctrl, self.tau, sea, b, require_stable=False)
        return sea_input(plat, lin)

    def hinf_norm(self, outputs=None, inputs=None, points: int | None = None, *, sea=None,
                  base=None, band: tuple[float, float] | None = None):
        """H-infinity norms at ``tau`` of every SISO channel and MIMO block of
        :meth:`frequency_response` (same ``outputs``, ``inputs``, ``sea``, ``base``;
        :class:`~jacketctl.analysis.frequency.HinfNorms`; peaks None when the loop is
        unstable at ``tau``). A predictor's stability is its exact
        :func:`~jacketctl.controllers.mismatch_analysis` interval. The ``eta`` channels'
        stability is that of their equivalent loop (A_eq: ``rao_stable``; for a predictor
        :func:`~jacketctl.analysis.frequency.predictor_loop_stable`). ``band`` (w_min,
        w_max), rad/s: the sweep (default :func:`~jacketctl.analysis.frequency.default_band`
        of A and A + B K)."""
        kind, A, B, D, C, s = self._frequency_args()
        forces, eta = self._parse_inputs(inputs, D.shape[1], sea, base)
        kw: dict[str, Any] = {"C": C, "s": s, "outputs": outputs, "band": band}
        if points is not None:
            kw["points"] = points
        res = None
        if forces:
            names = tuple(f"f{i}" for i in forces)
            res = self._hinf(kind, A, B, D[:, [i - 1 for i in forces]], names, None, kw)
        if not eta:
            return res
        el = self.elevation_input(sea, base)
        r_eta = self._hinf(kind, el.A_eq, B, el.columns, ("eta",), A, kw)
        if res is None:
            return dataclasses.replace(r_eta, linearisation=el.linearisation,
                                       rao_stable=r_eta.stable)
        return dataclasses.replace(res, peaks={**res.peaks, **r_eta.peaks},
                                   linearisation=el.linearisation, rao_stable=r_eta.stable)

    def _hinf(self, kind, A, B, D, names, A_model, kw):
        c = self.controller
        kw = {**kw, "input_names": names}
        if self.n_actuators > 1:
            if kind == "gain" and self.common_delay:  # the analysis layer's m-input norms
                return fr.hinf_norms(A, B, D, self._gain, float(self.taus[0]), **kw)
            return self._hinf_mimo(kind, A, B, D, kw)
        if kind == "gain":
            return fr.hinf_norms(A, B, D, self._gain, self.tau, **kw)
        if kind == "predictor":
            if A_model is not None:  # the plant with the wave's damping, the nominal model
                stable = fr.predictor_loop_stable(A, B, c.gain, c.h, self.tau,
                                                  model=(A_model, B))
                return fr.hinf_norms_predictor(A, B, D, c.gain, c.h, self.tau, stable=stable,
                                               model=(A_model, B), **kw)
            try:
                res = mismatch_analysis(A, B, c.gain, c.h, tau_max=max(1.0, 2 * self.tau))
                stable = any(a <= self.tau < b for a, b in res.stable_intervals) or (
                    res.stable_range[0] <= self.tau < res.stable_range[1])
            except ValueError:  # A + B K not Hurwitz: unstable at tau = h
                stable = False
            return fr.hinf_norms_predictor(A, B, D, c.gain, c.h, self.tau, stable=stable,
                                           **kw)
        return fr.hinf_norms_loop(A, B, D, c.Cy, c.Ac, c.Bc, c.Cc, c.Dc, self.tau, **kw)

    def _hinf_mimo(self, kind, A, B, D, kw):
        """:meth:`hinf_norm` for m > 1 actuators with a delay per channel or a dynamic law
        (a static gain at a common delay is :func:`~jacketctl.analysis.frequency.hinf_norms`):
        the peaks of the m-input
        :func:`~jacketctl.analysis.frequency.frequency_response` by
        :func:`~jacketctl.analysis.frequency.peak_gains`, stability from :meth:`stability`
        of this loop (exact for a common delay; collocation for a delay vector)."""
        C, s = kw["C"], kw["s"]
        if kind == "gain":
            Ar, Br, Dr, Kr, C2, s2 = A, B, D, self._gain, C, s
        else:
            Ar, Br, Dr, Kr, C2, s2 = self._augmented_frf(A, B, D, C, s)
        if self.common_delay:
            stable = bool(loop_stability(Ar, Br, Kr, float(self.taus[0]), root=False).stable)
        else:
            stable = bool(loop_stability_delays(Ar, Br, Kr, self.taus).stable)
        hints: list[float] = []
        if stable:
            ev, eA = np.linalg.eigvals(Ar + Br @ Kr), np.linalg.eigvals(Ar)
            hints = [float(abs(z.imag)) for z in (*ev, *eA)]
            # the rightmost roots' frequencies, where the collocation resolves them cheaply
            # (as analysis.frequency.hinf_norms does for one actuator)
            w_top = float(max(np.max(np.abs(eA)), np.max(np.abs(ev))))
            t_max = float(self.taus.max())
            if np.any(Kr) and w_top * t_max <= _ROOT_REACH:
                nodes = int(min(_ROOT_REACH, max(24.0, 2.0 * w_top * t_max)))
                try:
                    hints += [float(abs(z.imag)) for z in characteristic_roots_delays(
                        Ar, Br, Kr, self.taus, n_roots=8, n_nodes=nodes, refine=False)]
                except (ValueError, np.linalg.LinAlgError):  # the sweep alone still applies
                    pass
        band = kw["band"]
        if band is None:
            b1, b2 = fr.default_band(Ar), fr.default_band(Ar + Br @ Kr)
            band = (min(b1[0], b2[0]), max(b1[1], b2[1]))
        tau = self._tau_arg()
        extra = {"points": kw["points"]} if "points" in kw else {}
        return fr.peak_gains(
            lambda w: fr.frequency_response(Ar, Br, Dr, Kr, tau, w, C=C2, s=s2,
                                            outputs=kw["outputs"],
                                            input_names=kw["input_names"]),
            band=band, stable=stable, tau=float(self.taus.max()), hints=hints, **extra)

    # ------------------------------------------------------------------ spectral
    def spectral(self, sea, *, duration: float = 3 * 3600.0, base=None, tol: float = 1e-6,
                 max_iter: int = 100, relax: float = 1.0, floors=None):
        """Spectral (stochastically linearised) response to the irregular sea ``sea``
        (a :class:`~jacketctl.model.seas.SeaState`): exactly
        :func:`jacketctl.studies.spectral.spectral_analysis` of the platform, gain and delay
        (:func:`~jacketctl.controllers.seastate.spectral_response`), returning a
        :class:`~jacketctl.controllers.seastate.SpectralResult`.

        ``duration`` storm length of the expected maxima, s; ``base`` the regular-wave force
        whose jacket and water the sea loads (None: the preset's wave force, else the
        packaged description); ``tol``, ``max_iter``, ``relax`` the fixed point's; ``floors``
        the floors reported (default the platform's; ``"jacket"`` the jacket
        description's, :func:`~jacketctl.controllers.seastate.floor_rows`). Static
        gains only (ValueError otherwise); ``SpectralError`` when the linearisation does not
        converge or the equivalent loop is unstable at ``tau``.
        """
        if self._gain is None:
            raise ValueError(f"spectral: implemented for static gains u = K x, not for "
                             f"{getattr(self.controller, 'name', 'this controller')}")
        if not isinstance(sea, SeaState):
            raise ValueError(f"sea: expected a SeaState, got {type(sea).__name__}")
        return spectral_response(self.platform, self._gain, self.tau, sea,
                                 self._wave_base(base), duration=duration, tol=tol,
                                 max_iter=max_iter, relax=relax, floors=floors)

    # ------------------------------------------------------------------ simulation
    def force(self, force: Any = None) -> ForceModel:
        """The force model of ``force`` for this platform: a ForceModel, a spec string
        (``"none"``, ``"harmonic:AMP:FREQ:MODE"``, ``"wave"`` (the preset's wave force),
        ``"wave:..."``, ``"sea:..."``) or None (no force);
        :func:`jacketctl.model.presets.force_from_spec`."""
        return force_from_spec(force, self.platform, self.preset)

    def simulate(self, duration: float | None = None, *, force: Any = None, x0: Any = None,
                 dt: float | None = None) -> LoopResult:
        """Simulate eq. (3) with this controller and delay.

        Parameters
        ----------
        duration : float or None
            Run length, s (> 0). None: the preset's (``preset.duration_s``); required
            without a preset.
        force : ForceModel, str or None
            External force (:meth:`force`): e.g. ``"wave"`` or ``"harmonic:0.5:1.8:1"``.
        x0 : array (n,) or None
            Initial plant state (m, m/s per the state layout; default 0).
        dt : float or None
            Step bound, s (default :data:`jacketctl.simulation.kernel.DEFAULT_DT`).

        Returns
        -------
        LoopResult
            The run, bit for bit that of :func:`jacketctl.simulation.kernel.simulate`
            (a gain), :func:`~jacketctl.controllers.simulate_controller` (a law) or
            :func:`~jacketctl.controllers.simulate_predictor` (a predictor).
        """
        if duration is None:
            if self.preset is None:
                raise ValueError("duration: required (s) when the loop has no preset")
            duration = self.preset.duration_s
        frc = self.force(force)
        A, B, D = self.platform.matrices()
        c = self.controller
        run: Any
        if self._gain is not None and self.limits is None:
            from ..simulation.kernel import simulate  # heavy (numba): only when simulating

            run = simulate(A, B, D, self._gain, self._tau_arg(), duration=duration, x0=x0,
                           force=frc, dt=dt)
        elif isinstance(c, PredictorController):
            run = simulate_predictor(A, B, D, c, self.tau, duration=duration, x0=x0,
                                     force=frc, dt=dt, limits=self.limits)
        else:
            law = state_feedback(self._gain) if self._gain is not None else c
            run = simulate_controller(A, B, D, law, self._tau_arg(), duration=duration,
                                      x0=x0, force=frc, dt=dt, limits=self.limits)
        return LoopResult(loop=self, run=run, force=frc)


def loop_from_design(design: Any, tau: float | None = None, platform: Any = None
                     ) -> ClosedLoop:
    """:meth:`ClosedLoop.from_design` (also the factory behind ``design.loop``)."""
    gain = getattr(design, "gain", None)
    if gain is None:
        controller = getattr(design, "controller", None)  # DOFC, ISMC, H-infinity designs
        if controller is None:
            raise ValueError(f"{type(design).__name__}: has no gain or controller")
        gain = controller
    if tau is None:
        tau = getattr(design, "tau", None)
        if tau is None:
            raise ValueError(f"{type(design).__name__}.loop: give tau (s); the design has no "
                             "delay of its own")
    if platform is None:
        platform = getattr(design, "platform", None)
        if platform is None:
            raise ValueError(f"{type(design).__name__}.loop: give platform=; the design was "
                             "made from bare matrices")
    return ClosedLoop(platform, gain, tau)


@dataclass(frozen=True, eq=False)
class LoopResult:
    """One run of a :class:`ClosedLoop`: the kernel's result plus the loop that made it.

    Attributes
    ----------
    loop : ClosedLoop
    run : SimulationResult, ControlledRun or PredictorRun
        What the simulation function returned (``result`` is the kernel's record).
    force : ForceModel
        The force the run used.
    """

    loop: ClosedLoop
    run: Any
    force: ForceModel

    @property
    def result(self):
        """The kernel's :class:`~jacketctl.simulation.kernel.SimulationResult` (or the
        predictor's run), in the augmented state for a controller law."""
        return self.run.result if isinstance(self.run, (ControlledRun, PredictorRun)) \
            else self.run

    @property
    def platform(self) -> Platform:
        return self.loop.platform

    @property
    def t(self) -> np.ndarray:
        """(m,) mesh times, s."""
        return self.result.t

    @property
    def x(self) -> np.ndarray:
        """(m, n) plant states (m, m/s per the state layout of the platform)."""
        return self.result.x[:, : self.loop.n_states]

    @property
    def u(self) -> np.ndarray:
        """(M,) force applied to the structure u(t - tau), N; (M, m) for m > 1 actuators
        (column i: u_i(t - tau_i))."""
        return self.result.u

    @property
    def f(self) -> np.ndarray:
        """(m, N) external force f(x, t) (units of f in eq. (3))."""
        return self.result.f

    @property
    def floors(self) -> np.ndarray:
        """(m, n_out) floor displacements y = C x, m (``platform.floor_names``)."""
        return self.x @ self.platform.output_matrix().T

    @property
    def stroke(self) -> np.ndarray:
        """(M,) TMD stroke zT - xd, m; (M, m) for m > 1 TMDs (column j: TMD j's stroke,
        from ``platform.stroke_matrix()``)."""
        if self.platform.n_tmds > 1:
            return self.x @ self.platform.stroke_matrix().T
        return self.x @ self.platform.stroke_vector()

    @property
    def diverged(self) -> bool:
        return bool(self.result.diverged)

    def metrics(self, window: tuple[float, float] | None = None):
        """Response measures over ``window`` = (a, b), s (default: the whole run).

        A gain or a linear law without limits:
        :func:`jacketctl.simulation.metrics.measure` with the platform's C and s
        (:class:`~jacketctl.simulation.metrics.Metrics`: floors_pp (n_out,) m, control_range
        N, stroke_range m, RMS values, floors_accel_peak / floors_accel_rms (n_out,) m/s^2 and
        their ``_g`` forms). A switching law or limits:
        :func:`~jacketctl.controllers.measure_controller`; a predictor:
        :func:`~jacketctl.controllers.predictor.measure_predictor`
        (:class:`~jacketctl.controllers.ControlMetrics`).
        """
        from ..simulation.metrics import measure

        C, s = self.platform.output_matrix(), self.loop._stroke()
        run = self.run
        if isinstance(run, PredictorRun):
            return measure_predictor(run, C, s, window)
        if isinstance(run, ControlledRun):
            if not run.controller.is_linear or run.limits.any:
                return measure_controller(run, C, s, window)
            N = run.result.x.shape[1]  # the law's states: zero columns in C, s
            C = np.pad(C, ((0, 0), (0, N - C.shape[1])))
            s = np.pad(s, [(0, 0)] * (s.ndim - 1) + [(0, N - s.shape[-1])])
            return measure(run.result, C, s, window)
        return measure(run, C, s, window)

    def to_dataframe(self):
        """The run as a ``pandas.DataFrame``, one row per mesh time.

        Columns: ``t`` (s), the states (``z1``, ``z1'``, ..., ``zT``, ``zT'``), ``u`` (N),
        ``f1`` .. ``fN``, one ``y_<floor name>`` (m) per floor and ``stroke`` (m). With
        m > 1 TMDs the states end ``zT1``, ``zT1'``, ..., ``u`` and ``stroke`` become
        ``u1`` .. ``um`` and ``stroke1`` .. ``strokem``. Raises
        :class:`~jacketctl.io.tables.PandasMissingError` (an ``ImportError``) without pandas.
        """
        pd = require_pandas()
        plat = self.platform
        cols: dict[str, np.ndarray] = {"t": self.t}
        m = plat.n_tmds
        for j, name in enumerate(state_labels(plat.n_states, m)):
            cols[name] = self.x[:, j]
        if m == 1:
            cols["u"] = self.u
        else:
            for i in range(m):
                cols[f"u{i + 1}"] = self.u[:, i]
        for j in range(self.f.shape[1]):
            cols[f"f{j + 1}"] = self.f[:, j]
        y = self.floors
        for j, name in enumerate(plat.floor_names):
            cols[f"y_{name}"] = y[:, j]
        if m == 1:
            cols["stroke"] = self.stroke
        else:
            for i in range(m):
                cols[f"stroke{i + 1}"] = self.stroke[:, i]
        return pd.DataFrame(cols)


def _bk(B, K) -> np.ndarray:
    """B K (n, n): the outer product for one input (the m = 1 operations), B @ K for m."""
    B = np.asarray(B)
    return B @ K if B.ndim == 2 else np.outer(B, K)
