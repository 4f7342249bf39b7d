"""The controller protocol and its compiled simulation (plant of eq. (3) under actuator delay).

Every controller of :mod:`jacketctl.controllers` is a :class:`ControllerLaw`: a finite-
dimensional law on measured outputs ``y = Cy x`` (what the controller measures, named by
``measures``), with internal state ``xc`` (nc,, possibly nc = 0)::

    xc' = Ac xc + Bc y,                     xc(0) = E y(0)           (reset)
    u_c = Cc xc + Dc y + a sat(sigma / phi),  sigma = Sy y + Sc xc      (output, N)

``sat`` is the unit saturation: ``a sat(sigma / phi)`` is a switching term with a boundary
layer of half-width ``phi`` (ISMC, NLC), absent when a = 0. State feedback ``u = K x`` is
the special case nc = 0, Cy = I, Dc = K.

The actuator delay acts on the controller output: the structure receives
``u(t) = u_c(t - tau)`` (u = 0 for t < tau, the actuator starts at t = 0), eq. (3).

Simulation (:func:`simulate_controller`). Plant and controller together are one delayed
system in the augmented state X = [x; xc] (n + nc)::

    X' = [[A, 0], [Bc Cy, Ac]] X + [B; 0] u_c(t - tau) + [D; 0] f(x, t),
    u_c = [Dc Cy, Cc] X + a sat([Sy Cy, Sc] X / phi),

so it runs in the existing compiled kernel of :mod:`jacketctl.simulation.kernel` (batch, delay,
wave force, no Python call per step); the plant state comes first, so the force models
read it unchanged. State feedback through this path equals
:func:`jacketctl.simulation.kernel.simulate` bit for bit. Actuator limits
(:class:`ActuatorLimits`) are applied in the kernel:
saturation of the applied force, and a force-rate limit modelled as a rate-limited
actuator state (u_a' = clip(k_r (u_d - u_a), +-r)); the TMD stroke limit is reported only
(no end-stop model).

Several actuators (m > 1 input channels): ``Cc`` (m, nc), ``Dc`` (m, p), the output u_c
(m,), ``B`` (n, m), ``Ba`` (n + nc, m), ``Ka`` (m, n + nc), and each channel may have its
own delay tau_i (u_i(t) = u_c,i(t - tau_i)). A several-actuator law is linear (no switching
term: ISMC/NLC stay one-actuator designs); with m = 1 every shape is as above.

Exact delay margin of a linear law (a = 0): the loop transfer is
L(s) = C(s) G(s) with G(s) = Cy (sI - A)^-1 B and C(s) = Cc (sI - Ac)^-1 Bc + Dc; it equals
Ka (sI - Aa)^-1 Ba of the augmented realisation above, so
:func:`jacketctl.analysis.margin.delay_analysis_loop` is exact for it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from ..analysis.margin import delay_analysis, delay_analysis_loop
from ..io.tables import floor_frame
from ..model.waves import G_STANDARD

__all__ = [
    "ControllerLaw",
    "ActuatorLimits",
    "ControlledRun",
    "ControlMetrics",
    "state_feedback",
    "state_labels",
    "simulate_controller",
    "simulate_controller_batch",
    "measure_controller",
    "controller_delay_analysis",
    "require_one_actuator",
]


def require_one_actuator(what: str, B=None, platform=None) -> None:
    """One-line ValueError when ``platform`` has m > 1 TMDs or ``B`` has m > 1 input
    columns: ``what`` (ISMC, NLC, the predictor, DOFC) is a one-actuator design."""
    m = 1
    if platform is not None:
        m = int(getattr(platform, "n_tmds", 1))
    if B is not None and np.ndim(B) == 2:
        m = max(m, int(np.shape(B)[1]))
    if m > 1:
        raise ValueError(f"{what}: implemented for one actuator only, the plant has {m} "
                         f"(use LQR, H-infinity state feedback, SFC or DDSFC)")


def _arr(name: str, v, ndim: int) -> np.ndarray:
    try:
        a = np.array(v, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name}: expected a numeric array") from None
    if a.ndim != ndim:
        raise ValueError(f"{name}: expected {ndim} dimensions, got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name}: entries must be finite")
    a.setflags(write=False)
    return a


@dataclass(frozen=True, eq=False)
class ControllerLaw:
    """A controller: internal state, output from the measured signals, reset (see module).

    Attributes
    ----------
    name : short name (``"LQR"``, ``"DOFC"``, ...)
    measures : (p,) names of the measured signals y (e.g. ``"floor1 displacement"``)
    Cy : (p, n) measurement matrix, y = Cy x (SI units of the signals)
    Ac : (nc, nc), Bc : (nc, p), Cc : (nc,), Dc : (p,) linear part (N per unit y); for
        m > 1 actuators Cc (m, nc), Dc (m, p) (m is read from Dc's rows)
    switch_gain : a, N (0: no switching term)
    switch_y : (p,) Sy, switch_c : (nc,) Sc: sigma = Sy y + Sc xc (units of phi)
    boundary : phi > 0, half-width of the boundary layer (units of sigma)
    reset_gain : (nc, p) E: xc(0) = E y(0) (default 0)
    reference : the design's literature reference and equations
    info : design data (gains, certificates, weights), for reports
    """

    name: str
    measures: tuple[str, ...]
    Cy: np.ndarray
    Ac: np.ndarray
    Bc: np.ndarray
    Cc: np.ndarray
    Dc: np.ndarray
    switch_gain: float = 0.0
    switch_y: np.ndarray | None = None
    switch_c: np.ndarray | None = None
    boundary: float = 1.0
    reset_gain: np.ndarray | None = None
    reference: str = ""
    info: dict = field(default_factory=dict, repr=False)

    def __post_init__(self) -> None:
        Cy = _arr("Cy", self.Cy, 2)
        p, n = Cy.shape
        Ac = _arr("Ac", self.Ac, 2) if np.size(self.Ac) else np.zeros((0, 0))
        nc = Ac.shape[0]
        if Ac.shape != (nc, nc):
            raise ValueError(f"Ac: expected a square matrix, got {Ac.shape}")
        Bc = _arr("Bc", np.reshape(self.Bc, (nc, p)), 2)
        m = _inputs_of(self.Dc, p)
        if m == 1:
            Cc = _arr("Cc", np.reshape(self.Cc, (nc,)), 1)
            Dc = _arr("Dc", np.reshape(self.Dc, (p,)), 1)
        else:
            if np.size(self.Cc) != m * nc:
                raise ValueError(f"Cc: expected shape ({m}, {nc}) for {m} actuators, got "
                                 f"{np.shape(self.Cc)}")
            Cc = _arr("Cc", np.reshape(self.Cc, (m, nc)), 2)
            Dc = _arr("Dc", self.Dc, 2)
        if len(self.measures) != p:
            raise ValueError(f"measures: expected {p} names (rows of Cy), got {len(self.measures)}")
        a = float(self.switch_gain)
        phi = float(self.boundary)
        if not (math.isfinite(a) and math.isfinite(phi) and phi > 0.0):
            raise ValueError("switch_gain must be finite and boundary finite and > 0")
        if m > 1 and a != 0.0:
            raise ValueError(f"switch_gain: a switching term is implemented for one actuator "
                             f"only, the law has {m}")
        Sy = _arr("switch_y", np.zeros(p) if self.switch_y is None else
                  np.reshape(self.switch_y, (p,)), 1)
        Sc = _arr("switch_c", np.zeros(nc) if self.switch_c is None else
                  np.reshape(self.switch_c, (nc,)), 1)
        E = _arr("reset_gain", np.zeros((nc, p)) if self.reset_gain is None else
                 np.reshape(self.reset_gain, (nc, p)), 2)
        for k, v in (("Cy", Cy), ("Ac", Ac), ("Bc", Bc), ("Cc", Cc), ("Dc", Dc),
                     ("switch_gain", a), ("boundary", phi), ("switch_y", Sy),
                     ("switch_c", Sc), ("reset_gain", E), ("measures", tuple(self.measures))):
            object.__setattr__(self, k, v)

    # ------------------------------------------------------------------ sizes
    @property
    def n_plant(self) -> int:
        return self.Cy.shape[1]

    @property
    def n_states(self) -> int:
        """Controller order nc."""
        return self.Ac.shape[0]

    @property
    def n_inputs(self) -> int:
        """m, the number of actuators the law drives (rows of Dc; 1 for a (p,) Dc)."""
        return 1 if self.Dc.ndim == 1 else self.Dc.shape[0]

    @property
    def is_linear(self) -> bool:
        return self.switch_gain == 0.0

    # ------------------------------------------------------- reference evaluation
    def reset(self, x0) -> np.ndarray:
        """Initial controller state xc(0) = E Cy x0 (nc,)."""
        return self.reset_gain @ (self.Cy @ np.asarray(x0, dtype=float))

    def output(self, xc, y) -> float | np.ndarray:
        """u_c (N) from the controller state xc (nc,) and the measurements y (p,): a float
        for one actuator, (m,) for m > 1."""
        xc = np.asarray(xc, dtype=float)
        y = np.asarray(y, dtype=float)
        if self.n_inputs > 1:
            return self.Cc @ xc + self.Dc @ y
        u = float(self.Cc @ xc + self.Dc @ y)
        if self.switch_gain:
            s = float(self.switch_y @ y + self.switch_c @ xc) / self.boundary
            u += self.switch_gain * min(max(s, -1.0), 1.0)
        return u

    def sigma(self, xc, y) -> float:
        """The switching variable sigma = Sy y + Sc xc."""
        return float(self.switch_y @ np.asarray(y, float) + self.switch_c @ np.asarray(xc, float))

    def derivative(self, xc, y) -> np.ndarray:
        """xc' (nc,)."""
        return self.Ac @ np.asarray(xc, dtype=float) + self.Bc @ np.asarray(y, dtype=float)

    # ------------------------------------------------------------- realisation
    def augmented(self, A, B, D):
        """(Aa, Ba, Da, Ka, cs) of the plant + controller in X = [x; xc] (module docstring).

        One actuator: Ba, Ka, cs (n + nc,). m > 1: B (n, m), Ba (n + nc, m), Ka and cs
        (m, n + nc) (cs zero: no switching term)."""
        A = np.asarray(A, dtype=float)
        D = np.asarray(D, dtype=float)
        n = A.shape[0]
        if n != self.n_plant:
            raise ValueError(f"controller {self.name}: measures a {self.n_plant}-state plant, "
                             f"A is {n} x {n}")
        nc = self.n_states
        m = self.n_inputs
        B = np.asarray(B, dtype=float)
        mb = B.shape[1] if B.ndim == 2 else 1
        if mb != m:
            raise ValueError(f"controller {self.name}: drives {m} actuator(s), B has {mb} "
                             f"input column(s)")
        if m > 1:
            Aa = np.zeros((n + nc, n + nc))
            Aa[:n, :n] = A
            Aa[n:, :n] = self.Bc @ self.Cy
            Aa[n:, n:] = self.Ac
            Ba = np.vstack([B, np.zeros((nc, m))])
            Da = np.vstack([D, np.zeros((nc, D.shape[1]))])
            Ka = np.hstack([self.Dc @ self.Cy, self.Cc])
            return Aa, Ba, Da, Ka, np.zeros((m, n + nc))
        B = B.reshape(-1)
        Aa = np.zeros((n + nc, n + nc))
        Aa[:n, :n] = A
        Aa[n:, :n] = self.Bc @ self.Cy
        Aa[n:, n:] = self.Ac
        Ba = np.concatenate([B, np.zeros(nc)])
        Da = np.vstack([D, np.zeros((nc, D.shape[1]))])
        Ka = np.concatenate([self.Dc @ self.Cy, self.Cc])
        cs = np.concatenate([self.switch_y @ self.Cy, self.switch_c])
        return Aa, Ba, Da, Ka, cs

    def linearised(self) -> ControllerLaw:
        """The law inside its boundary layer (sat(s) = s): linear, same state."""
        if self.is_linear:
            return self
        k = self.switch_gain / self.boundary
        return ControllerLaw(
            name=f"{self.name} (linearised)", measures=self.measures, Cy=self.Cy, Ac=self.Ac,
            Bc=self.Bc, Cc=self.Cc + k * self.switch_c, Dc=self.Dc + k * self.switch_y,
            reset_gain=self.reset_gain, reference=self.reference,
        )

    def closed_loop(self, A, B) -> np.ndarray:
        """Delay-free closed-loop matrix of the linear law (linearised if it is not)."""
        lin = self.linearised()
        Aa, Ba, _, Ka, _ = lin.augmented(A, B, np.zeros((np.shape(A)[0], 1)))
        return Aa + (Ba @ Ka if Ba.ndim == 2 else np.outer(Ba, Ka))


def _inputs_of(Dc, p: int) -> int:
    """The number of actuators m of a law from its Dc: 1 for (p,) or (1, p), else rows."""
    shape = np.shape(Dc)
    if len(shape) == 2 and shape[0] > 1:
        if shape[1] != p:
            raise ValueError(f"Dc: expected shape (m, {p}), got {shape}")
        return shape[0]
    return 1


def state_feedback(K, name: str = "SF", reference: str = "", info: dict | None = None
                   ) -> ControllerLaw:
    """u = K x (K (n,), N per unit state): no internal state, measures the full state.

    Several actuators: K (m, n), m > 1 (u (m,)); ``info["gain"]`` is then the nested list
    of its rows."""
    K = np.asarray(K, dtype=float)
    if K.ndim == 2 and K.shape[0] > 1:
        m, n = K.shape
        return ControllerLaw(name=name, measures=state_labels(n, m), Cy=np.eye(n),
                             Ac=np.zeros((0, 0)), Bc=np.zeros((0, n)), Cc=np.zeros((m, 0)),
                             Dc=K, reference=reference,
                             info=dict(info or {}, gain=K.tolist()))
    K = K.reshape(-1)
    n = K.size
    labels = state_labels(n)
    return ControllerLaw(name=name, measures=labels, Cy=np.eye(n), Ac=np.zeros((0, 0)),
                         Bc=np.zeros((0, n)), Cc=np.zeros(0), Dc=K, reference=reference,
                         info=dict(info or {}, gain=K.tolist()))


def state_labels(n: int, m: int = 1) -> tuple[str, ...]:
    """Names of the n states of the platform model: z1, z1', ..., then the TMD's (zT, zT'
    for one TMD; zT1, zT1', ..., zTm, zTm' for m > 1)."""
    nm = (n - 2 * m) // 2
    out = []
    for i in range(nm):
        out += [f"z{i + 1}", f"z{i + 1}'"]
    if m == 1:
        return tuple(out + ["zT", "zT'"])
    for j in range(m):
        out += [f"zT{j + 1}", f"zT{j + 1}'"]
    return tuple(out)


# ------------------------------------------------------------------ actuator limits
@dataclass(frozen=True)
class ActuatorLimits:
    """Limits of the built actuator (None: no limit).

    Attributes
    ----------
    force_max : |u| <= force_max, N (saturation of the applied force)
    rate_max : |du/dt| <= rate_max, N/s. Modelled as an actuator state that tracks the
        delayed command with bandwidth ``rate_bandwidth`` (1/s) and a slew limit: the
        bandwidth should be far above the loop's (default 400 1/s: 2.5 ms lag). The
        simulation step is then bounded by 1 / rate_bandwidth (RK4 on this stiff state:
        k_r h <= 1 keeps it monotone, no overshoot of the command).
    stroke_max : |zT - xd| <= stroke_max, m: reported when exceeded (no end-stop model)

    Several actuators (the kernel's m > 1 input channels): ``force_max``, ``rate_max``
    and ``stroke_max`` may be sequences of m values, one per channel / TMD (None entries:
    no limit there); a number applies to every channel (:meth:`per_channel`,
    :meth:`stroke_limits`).
    """

    force_max: float | tuple[float | None, ...] | None = None
    rate_max: float | tuple[float | None, ...] | None = None
    rate_bandwidth: float = 400.0
    stroke_max: float | tuple[float | None, ...] | None = None

    def __post_init__(self) -> None:
        for k in ("force_max", "rate_max", "stroke_max"):
            v = getattr(self, k)
            if v is not None and not isinstance(v, (int, float)) \
                    and np.ndim(v) == 1:  # one limit per channel
                v = tuple(None if e is None else float(e) for e in v)
                if not v or all(e is None for e in v):
                    raise ValueError(f"{k}: expected at least one limit, got {v!r}")
                for e in v:
                    if e is not None and not (math.isfinite(e) and e > 0.0):
                        raise ValueError(f"{k}: limits must be finite numbers > 0 or None, "
                                         f"got {v!r}")
                object.__setattr__(self, k, v[0] if len(v) == 1 else v)  # one: a number
                continue
            if v is not None and not (math.isfinite(float(v)) and float(v) > 0.0):
                raise ValueError(f"{k}: must be a finite number > 0 or None, got {v!r}")
        if not (math.isfinite(self.rate_bandwidth) and self.rate_bandwidth > 0):
            raise ValueError("rate_bandwidth: must be finite and > 0 (1/s)")

    @property
    def any(self) -> bool:
        return self.force_max is not None or self.rate_max is not None

    def per_channel(self, m: int) -> tuple[np.ndarray, np.ndarray]:
        """(force limits (m,) N, rate limits (m,) N/s) per input channel, 0 for no limit; a
        number applies to every channel. ValueError when a sequence is not of length m."""
        out = []
        for k in ("force_max", "rate_max"):
            v = getattr(self, k)
            if isinstance(v, tuple):
                if len(v) != m:
                    raise ValueError(f"{k}: expected {m} limits (one per actuator), got "
                                     f"{len(v)}")
                out.append(np.array([0.0 if e is None else e for e in v]))
            else:
                out.append(np.full(m, 0.0 if v is None else float(v)))
        return out[0], out[1]

    def stroke_limits(self, m: int) -> np.ndarray | None:
        """Stroke limits (m,) m per TMD (inf for no limit), or None without any; a number
        applies to every TMD. ValueError when a sequence is not of length m."""
        v = self.stroke_max
        if v is None:
            return None
        if isinstance(v, tuple):
            if len(v) != m:
                raise ValueError(f"stroke_max: expected {m} limits (one per TMD), got {len(v)}")
            return np.array([math.inf if e is None else e for e in v])
        return np.full(m, float(v))

    def kernel_ctl(self, switch_gain: float = 0.0, boundary: float = 1.0, m: int = 1
                   ) -> np.ndarray:
        """The compiled kernel's ``ctl`` (6,) = [a, phi, umax, rate, kr, inst] for these
        limits and a switching term a sat(sigma / phi) (a in N, phi in units of sigma; 0: no
        limit; see :func:`jacketctl.simulation.kernel.compiled_kernel`); (m, 6), one row per
        channel, for m > 1 input channels."""
        if m == 1 and not isinstance(self.force_max, tuple) \
                and not isinstance(self.rate_max, tuple):
            return np.array([switch_gain, boundary, self.force_max or 0.0,
                             self.rate_max or 0.0, self.rate_bandwidth, 0.0])
        fm, rm = self.per_channel(m)
        ctl = np.zeros((m, 6))
        ctl[:, 0], ctl[:, 1], ctl[:, 2], ctl[:, 3], ctl[:, 4] = (
            switch_gain, boundary, fm, rm, self.rate_bandwidth)
        return ctl if m > 1 else ctl[0]

    def with_actuator_state(self, A, B, D, K, cs, x0):
        """(A, B, D, K, cs, x0) with the rate-limited actuator's force u_a appended as the last
        state (zero row and column, zero input and gain entries, u_a(0) = 0; the kernel
        integrates it), or unchanged without a rate limit. A (n, n), B, K, cs, x0 (n,),
        D (n, N); returns contiguous float arrays.

        m > 1 input channels: B (n, m), K and cs (m, n); one actuator state per
        rate-limited channel, appended in channel order (the kernel's layout)."""
        A, B, D, K, cs, x0 = (np.asarray(v, dtype=float) for v in (A, B, D, K, cs, x0))
        if B.ndim == 2 and B.shape[1] > 1:
            nr = int(np.count_nonzero(self.per_channel(B.shape[1])[1]))
            A = np.pad(A, ((0, nr), (0, nr)))
            D = np.pad(D, ((0, nr), (0, 0)))
            B = np.pad(B, ((0, nr), (0, 0)))
            K, cs = (np.pad(v, ((0, 0), (0, nr))) for v in (K, cs))
            x0 = np.pad(x0, (0, nr))
        elif self.rate_max is not None:
            A = np.pad(A, ((0, 1), (0, 1)))
            D = np.pad(D, ((0, 1), (0, 0)))
            B, K, cs, x0 = (np.concatenate([v, [0.0]]) for v in (B, K, cs, x0))
        return tuple(np.ascontiguousarray(v) for v in (A, B, D, K, cs, x0))

    def step_bound(self, dt: float) -> float:
        """The step bound dt (s) capped by 1 / rate_bandwidth with a rate limit (RK4 on the
        stiff actuator state: k_r h <= 1 keeps it monotone)."""
        return min(dt, 1.0 / self.rate_bandwidth) if self.rate_max is not None else dt


# ------------------------------------------------------------------ simulation
@dataclass(frozen=True, eq=False)
class ControlledRun:
    """A simulation with a :class:`ControllerLaw`.

    Attributes
    ----------
    result : the kernel's :class:`~jacketctl.simulation.kernel.SimulationResult` in the augmented
        state X = [x; xc; (u_a if rate limited)]; ``result.u`` is the force on the structure
    controller, limits, n : the law, the limits, the plant order n
    """

    result: object
    controller: ControllerLaw
    limits: ActuatorLimits
    n: int

    @property
    def t(self) -> np.ndarray:
        return self.result.t

    @property
    def x(self) -> np.ndarray:
        """(m, n) plant states."""
        return self.result.x[:, : self.n]

    @property
    def xc(self) -> np.ndarray:
        """(m, nc) controller states."""
        return self.result.x[:, self.n : self.n + self.controller.n_states]

    @property
    def u(self) -> np.ndarray:
        """(m,) force applied to the structure, N."""
        return self.result.u

    @property
    def sigma(self) -> np.ndarray:
        """(m,) switching variable sigma at the mesh points."""
        c = self.controller
        return self.x @ (c.Cy.T @ c.switch_y) + self.xc @ c.switch_c

    @property
    def diverged(self) -> bool:
        return bool(self.result.diverged)


def _prepare(A, B, D, controller: ControllerLaw, limits: ActuatorLimits, x0, n: int):
    """The kernel's arrays (Aa, Ba, Da, Ka, cs, ctl, X0) of plant + controller (+ actuator)."""
    x0 = np.zeros(n) if x0 is None else np.asarray(x0, dtype=float).reshape(-1)
    if x0.shape != (n,) or not np.all(np.isfinite(x0)):
        raise ValueError(f"x0: expected {n} finite numbers")
    Aa, Ba, Da, Ka, cs = controller.augmented(A, B, D)
    X0 = np.concatenate([x0, controller.reset(x0)])
    Aa, Ba, Da, Ka, cs, X0 = limits.with_actuator_state(Aa, Ba, Da, Ka, cs, X0)
    m = controller.n_inputs
    if m == 1:
        return Aa, Ba, Da, Ka, cs, limits.kernel_ctl(controller.switch_gain,
                                                     controller.boundary), X0
    return Aa, Ba, Da, Ka, cs, limits.kernel_ctl(0.0, 1.0, m=m), X0


def simulate_controller(A, B, D, controller: ControllerLaw, tau: float, *, duration: float,
                        x0=None, force=None, dt: float | None = None,
                        limits: ActuatorLimits | None = None) -> ControlledRun:
    """Simulate eq. (3) with u(t) = u_c(t - tau) from ``controller`` (module docstring).

    A (n, n), B (n,), D (n, N): plant, eq. (4); tau >= 0 s; duration > 0 s; x0 (n,) plant
    initial state (the controller is reset from it); force: a ForceModel or spec string;
    dt: step bound, s; limits: :class:`ActuatorLimits`.

    m > 1 actuators: B (n, m), a law with m outputs, tau a number (common delay) or m delays
    (s, one per channel: u_i(t) = u_c,i(t - tau_i)); ``run.u`` is then (M, m).
    """
    return simulate_controller_batch(A, B, D, [(controller, tau)], duration=duration, x0=x0,
                                     force=force, dt=dt, limits=limits, n_jobs=1)[0]


def simulate_controller_batch(A, B, D, cases: Sequence[tuple[ControllerLaw, float]], *,
                              duration: float, x0=None, force=None, dt: float | None = None,
                              limits: ActuatorLimits | None = None, n_jobs: int = -1
                              ) -> list[ControlledRun]:
    """:func:`simulate_controller` for each (controller, tau), on threads (all cores: -1)."""

    from ..simulation import kernel as sim  # heavy (numba): only when simulating

    limits = ActuatorLimits() if limits is None else limits
    A, B, D = sim.check_system(A, B, D)
    n = A.shape[0]
    prepared = []
    for i, case in enumerate(cases):
        try:
            ctrl, tau = case
        except (TypeError, ValueError):
            raise ValueError(f"cases[{i}]: expected a (controller, tau) pair") from None
        if not isinstance(ctrl, ControllerLaw):
            raise ValueError(f"cases[{i}]: expected a ControllerLaw, got {type(ctrl).__name__}")
        tau = sim.check_tau(tau, ctrl.n_inputs)
        Aa, Ba, Da, Ka, cs, ctl, X0 = _prepare(A, B, D, ctrl, limits, x0, n)
        dur, X0, frc, step = sim.check_common(Aa.shape[0], D.shape[1], duration, X0, force, dt)
        step = limits.step_bound(step)
        prepared.append((ctrl, tau, Aa, Ba, Da, Ka, cs, ctl, X0, dur, frc, step))

    def one(c):
        ctrl, tau, Aa, Ba, Da, Ka, cs, ctl, X0, dur, frc, step = c
        r = sim.run_kernel(Aa, Ba, Da, Ka, tau, dur, X0, frc, step, cs=cs, ctl=ctl)
        return ControlledRun(result=r, controller=ctrl, limits=limits, n=n)

    return sim.map_on_threads(one, prepared, n_jobs,
                              first_serial=not sim.compiled_kernel.signatures)


# ------------------------------------------------------------------ metrics
@dataclass(frozen=True)
class ControlMetrics:
    """Measures of a :class:`ControlledRun` over ``window`` (s).

    Attributes
    ----------
    floors_pp : (n_out,) peak to peak of each floor, m (exact on the Hermite interpolant)
    control_range : max - min of the force applied to the structure, N (exact on the
        interpolant for a linear law without limits, otherwise sampled at the mesh points)
    stroke_range : max - min of the TMD stroke, m;  stroke_peak : max |stroke|, m
    stroke_limit_hit : stroke_peak > limits.stroke_max (None without a stroke limit)
    saturated_fraction : share of mesh points at the force limit (None without one)
    rate_limited_fraction : share of mesh points at the rate limit (None without one)
    sigma_peak : max |sigma| of a switching law (None for a linear law)
    floors_accel_peak, floors_accel_rms : (n_out,) max |a| and RMS of the absolute floor
        accelerations a = Cv x', m/s^2, from the state derivative (the applied, limited
        force included); ``floors_accel_peak_g`` / ``floors_accel_rms_g`` in g
        (:mod:`jacketctl.simulation.metrics`; None when C reads velocity states)
    control_range_by_actuator, stroke_range_by_actuator, stroke_peak_by_actuator : (m,)
        the same measures per actuator (force of channel i, N; stroke of TMD i, m); None
        for one actuator. With m > 1 the scalar ``control_range``, ``stroke_range``,
        ``stroke_peak`` are the largest over the actuators.
    saturated_fraction_by_actuator, rate_limited_fraction_by_actuator : (m,) the limit
        shares per channel (None without a limit on any channel, or for one actuator; a
        channel without a limit gets 0); the scalar shares are then their largest.
    stroke_limit_hit_by_actuator : (m,) bool, TMD i's stroke peak above its own limit
        (None without a stroke limit, or for one actuator); ``stroke_limit_hit``: any.
    """

    window: tuple[float, float]
    floors_pp: np.ndarray
    control_range: float
    stroke_range: float
    stroke_peak: float
    stroke_limit_hit: bool | None
    saturated_fraction: float | None
    rate_limited_fraction: float | None
    sigma_peak: float | None
    floors_accel_peak: np.ndarray | None = None
    floors_accel_rms: np.ndarray | None = None
    control_range_by_actuator: np.ndarray | None = None
    stroke_range_by_actuator: np.ndarray | None = None
    stroke_peak_by_actuator: np.ndarray | None = None
    saturated_fraction_by_actuator: np.ndarray | None = None
    rate_limited_fraction_by_actuator: np.ndarray | None = None
    stroke_limit_hit_by_actuator: np.ndarray | None = None

    @property
    def floors_accel_peak_g(self) -> np.ndarray | None:
        """(n_out,) ``floors_accel_peak`` in g (9.80665 m/s^2), or None."""
        return None if self.floors_accel_peak is None else self.floors_accel_peak / G_STANDARD

    @property
    def floors_accel_rms_g(self) -> np.ndarray | None:
        """(n_out,) ``floors_accel_rms`` in g (9.80665 m/s^2), or None."""
        return None if self.floors_accel_rms is None else self.floors_accel_rms / G_STANDARD

    def to_dataframe(self, floor_names: Sequence[str] | None = None):
        """The floor measures as a ``pandas.DataFrame``, one row per output of y = C x.

        Columns: ``floor`` (``floor_names``, default 1, 2, ...), ``peak_to_peak_m``
        (= ``floors_pp``), with accelerations ``accel_peak_m_s2``, ``accel_peak_g``,
        ``accel_rms_m_s2``, ``accel_rms_g``. The scalar measures (control range, stroke,
        limit shares) stay attributes. Raises :class:`jacketctl.io.tables.PandasMissingError` (an
        ``ImportError``) without pandas.
        """
        return floor_frame(self.floors_pp, floor_names, accel_peak=self.floors_accel_peak,
                           accel_rms=self.floors_accel_rms, g=G_STANDARD)


def measure_controller(run: ControlledRun, C, s, window: tuple[float, float] | None = None
                       ) -> ControlMetrics:
    """Measures of ``run`` over ``window`` (default: the whole run; cut where a diverged run
    stopped). C (n_out, n) floors, s (n,) stroke vector (``Platform.output_matrix`` /
    ``stroke_vector``). Several actuators (m > 1): s (m, n), the stroke matrix
    (``Platform.stroke_matrix``), row i TMD i's stroke; the measures per actuator are in the
    ``*_by_actuator`` fields."""
    from ..simulation.metrics import measure

    if run.controller.n_inputs > 1:
        return _measure_channels(run, C, s, window, measure)
    r = run.result
    N = r.x.shape[1]
    C = np.atleast_2d(np.asarray(C, dtype=float))
    s = np.asarray(s, dtype=float)
    Cp = np.pad(C, ((0, 0), (0, N - C.shape[1])))
    sp = np.pad(s, (0, N - s.size))
    a, b = _window(r, window)
    m = measure(r, Cp, sp, (a, b))
    sel = (r.t >= a) & (r.t <= b)
    lim = run.limits
    ctrl = run.controller
    if ctrl.is_linear and not lim.any:
        u_range = float(m.control_range)  # u = Ka X(t - tau): exact on the interpolant
    else:
        u = r.u[sel]
        u_range = float(u.max() - u.min()) if u.size else math.nan
    stroke = r.x[sel] @ sp
    peak = float(np.max(np.abs(stroke), initial=0.0))
    sat = None
    if lim.force_max is not None:
        sat = float(np.mean(np.abs(r.u[sel]) >= lim.force_max * (1 - 1e-12)))
    rate = None
    if lim.rate_max is not None:
        d = r.dx_left[np.flatnonzero(sel[:-1]), N - 1]
        rate = float(np.mean(np.abs(d) >= lim.rate_max * (1 - 1e-9))) if d.size else 0.0
    sig = None if ctrl.is_linear else float(np.max(np.abs(run.sigma[sel]), initial=0.0))
    return ControlMetrics(
        window=(a, b), floors_pp=np.asarray(m.floors_pp), control_range=u_range,
        stroke_range=float(m.stroke_range), stroke_peak=peak,
        stroke_limit_hit=None if lim.stroke_max is None else bool(peak > lim.stroke_max),
        saturated_fraction=sat, rate_limited_fraction=rate, sigma_peak=sig,
        floors_accel_peak=m.floors_accel_peak, floors_accel_rms=m.floors_accel_rms,
    )


def _window(r, window) -> tuple[float, float]:
    """The measuring window (a, b), s: the whole run by default; a diverged run's keeps its
    length and ends where the run stopped."""
    if window is None:
        window = (0.0, float(r.duration))
    a, b = float(window[0]), float(window[1])
    end = float(r.t[-1])
    if end < b:  # diverged: the same window length, ending where the run stopped
        a, b = max(0.0, end - (b - a)), end
    return a, b


def _measure_channels(run: ControlledRun, C, s, window, measure) -> ControlMetrics:
    """:func:`measure_controller` of an m-actuator run (s (m, n), one stroke row per TMD)."""
    r = run.result
    N = r.x.shape[1]
    m = run.controller.n_inputs
    C = np.atleast_2d(np.asarray(C, dtype=float))
    s = np.asarray(s, dtype=float)
    if s.ndim != 2 or s.shape[0] != m:
        raise ValueError(f"s: expected the ({m}, n) stroke matrix (one row per TMD), got "
                         f"shape {s.shape}")
    Cp = np.pad(C, ((0, 0), (0, N - C.shape[1])))
    sp = np.pad(s, ((0, 0), (0, N - s.shape[1])))
    a, b = _window(r, window)
    mt = measure(r, Cp, sp, (a, b))
    sel = (r.t >= a) & (r.t <= b)
    lim = run.limits
    if not lim.any:
        u_by = np.asarray(mt.control_range_by_actuator, dtype=float)  # exact on the interpolant
    else:
        u = r.u[sel]
        u_by = np.ptp(u, axis=0) if u.size else np.full(m, math.nan)
    stroke = r.x[sel] @ sp.T  # (M, m): column i is TMD i's stroke
    peak_by = np.max(np.abs(stroke), axis=0, initial=0.0)
    fm, rm = lim.per_channel(m)
    sat = None
    if lim.force_max is not None:
        usel = r.u[sel]
        sat = np.array([float(np.mean(np.abs(usel[:, i]) >= fm[i] * (1 - 1e-12)))
                        if fm[i] > 0 else 0.0 for i in range(m)])
    rate = None
    if lim.rate_max is not None:
        # the actuator states are the last columns, one per rate-limited channel, in order
        cols = np.flatnonzero(rm)
        first = N - cols.size
        rows = np.flatnonzero(sel[:-1])
        rate = np.zeros(m)
        for k, i in enumerate(cols):
            d = r.dx_left[rows, first + k]
            rate[i] = float(np.mean(np.abs(d) >= rm[i] * (1 - 1e-9))) if d.size else 0.0
    stroke_by = np.asarray(mt.stroke_range_by_actuator, dtype=float)
    smax = lim.stroke_limits(m)
    hit_by = None if smax is None else peak_by > smax
    return ControlMetrics(
        window=(a, b), floors_pp=np.asarray(mt.floors_pp), control_range=float(np.max(u_by)),
        stroke_range=float(np.max(stroke_by)), stroke_peak=float(np.max(peak_by)),
        stroke_limit_hit=None if hit_by is None else bool(np.any(hit_by)),
        saturated_fraction=None if sat is None else float(np.max(sat)),
        rate_limited_fraction=None if rate is None else float(np.max(rate)),
        sigma_peak=None,
        floors_accel_peak=mt.floors_accel_peak, floors_accel_rms=mt.floors_accel_rms,
        control_range_by_actuator=u_by, stroke_range_by_actuator=stroke_by,
        stroke_peak_by_actuator=peak_by, saturated_fraction_by_actuator=sat,
        rate_limited_fraction_by_actuator=rate, stroke_limit_hit_by_actuator=hit_by,
    )


def controller_delay_analysis(A, B, controller: ControllerLaw, tau_max: float = 1.0):
    """Exact delay analysis (:class:`jacketctl.analysis.margin.DelayAnalysis`) of a linear law.

    One common delay on every actuator channel. For m > 1 actuators (B (n, m)): the
    m-input :func:`jacketctl.analysis.margin.delay_analysis` of the augmented realisation
    (Aa, Ba, Ka) (:meth:`ControllerLaw.augmented`; det(I - L(s) e^{-s tau}), L (m, m)).
    Raises ValueError for a switching law (use ``controller.linearised()`` for its
    small-signal loop inside the boundary layer).
    """
    if not controller.is_linear:
        raise ValueError(f"{controller.name}: not a linear law; no exact delay margin")
    c = controller
    if c.n_inputs > 1:
        Aa, Ba, _, Ka, _ = c.augmented(A, B, np.zeros((np.shape(A)[0], 1)))
        return delay_analysis(Aa, Ba, Ka, tau_max=tau_max)
    return delay_analysis_loop(A, B, c.Cy, c.Ac, c.Bc, c.Cc, c.Dc, tau_max=tau_max)
