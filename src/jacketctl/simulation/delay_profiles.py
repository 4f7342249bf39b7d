"""Time-varying actuator delays tau(t) for the simulator
(:func:`jacketctl.simulation.kernel.simulate`).

Kinds (all in seconds; ``w`` in rad/s):

* ``constant``: tau(t) = tau (the constant-delay path of the simulator, bit-identical to
  passing the float);
* ``sinusoidal``: tau(t) = tau0 + a sin(w t), 0 <= |a| <= tau0, rate bound |a| w;
* ``random``: a seeded piecewise-linear random walk on knots t_i = i dt_k (default
  dt_k = 0.02 s): tau_0 ~ U[tau_min, tau_max], tau_{i+1} = tau_i + rate dt_k U[-1, 1], reflected
  into [tau_min, tau_max]; so tau(t) in [tau_min, tau_max] and |tau'(t)| <= rate. Deterministic
  given the seed (numpy ``default_rng(seed)``) and the knot spacing; the value at a given t
  does not depend on the run's length (the draws are sequential).

Requirement: the rate bound d = sup |tau'| must be < 1. Then s(t) = t - tau(t) has
s' >= 1 - d > 0: the delayed argument is strictly increasing, so the past is read in order,
each past instant is used once, and the start-up instant t* (the unique root of
t - tau(t) = 0, where u(t - tau(t)) switches on from 0 to K x(0)) and its successors
t_{k+1}: t_{k+1} - tau(t_{k+1}) = t_k are well defined. d >= 1 raises ``ValueError``.
Also tau(0) > 0 is required (the loop starts with no delayed input, as for a constant delay).

For the kernel a profile is packed as a kind code plus float parameters (like the forces):
code 0 constant [tau]; 1 sinusoidal [tau0, a, w]; 2 piecewise linear [dt_k, tau_0 ... tau_M].
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["DelayProfile", "parse_tau_profile", "TKIND_CONSTANT", "TKIND_SIN", "TKIND_PWL"]

TKIND_CONSTANT = 0
TKIND_SIN = 1
TKIND_PWL = 2

DEFAULT_KNOT_DT = 0.02  # s, knot spacing of the random walk


def _num(name: str, v, *, nonneg: bool = True) -> float:
    try:
        f = float(v)
    except (TypeError, ValueError):
        raise ValueError(f"{name}: expected a number, got {v!r}") from None
    if not math.isfinite(f) or (nonneg and f < 0):
        raise ValueError(f"{name}: must be finite{' and >= 0' if nonneg else ''}, got {v!r}")
    return f


def _check_rate(d: float) -> None:
    if not d < 1.0:
        raise ValueError(
            f"delay rate bound |tau'| <= {d:g} must be < 1: with tau' >= 1 the delayed "
            "argument t - tau(t) is not increasing (the past would be read backwards)")


@dataclass(frozen=True)
class DelayProfile:
    """A delay tau(t) >= 0 s with a rate bound < 1 (module docstring). Use the constructors.

    Attributes: ``kind`` ('constant', 'sinusoidal', 'random'), ``params`` (the constructor's
    arguments, s, rad/s, 1 (rate), seed).
    """

    kind: str
    params: tuple

    # ------------------------------------------------------------ constructors
    @classmethod
    def constant(cls, tau: float) -> DelayProfile:
        """tau(t) = tau (s, >= 0)."""
        return cls("constant", (_num("tau", tau),))

    @classmethod
    def sinusoidal(cls, tau0: float, amp: float, w: float) -> DelayProfile:
        """tau(t) = tau0 + amp sin(w t): tau0 >= |amp| (s), w (rad/s), |amp| w < 1."""
        tau0, amp, w = _num("tau0", tau0), _num("amp", amp, nonneg=False), _num("w", w)
        if abs(amp) > tau0:
            raise ValueError(f"sinusoidal delay: need |amp| <= tau0 (tau >= 0), got "
                             f"amp {amp:g} s, tau0 {tau0:g} s")
        if tau0 == 0.0:
            raise ValueError("sinusoidal delay: tau0 must be > 0 s")
        _check_rate(abs(amp) * w)
        return cls("sinusoidal", (tau0, amp, w))

    @classmethod
    def random(cls, tau_min: float, tau_max: float, rate: float, seed: int,
               knot_dt: float = DEFAULT_KNOT_DT) -> DelayProfile:
        """Seeded piecewise-linear random walk in [tau_min, tau_max] (s), |tau'| <= rate < 1.

        ``knot_dt`` (s, > 0): knot spacing; ``seed``: integer >= 0.
        """
        lo, hi, rate = _num("tau_min", tau_min), _num("tau_max", tau_max), _num("rate", rate)
        if hi < lo:
            raise ValueError(f"random delay: need tau_min <= tau_max, got {lo:g} > {hi:g}")
        if hi == 0.0:
            raise ValueError("random delay: tau_max must be > 0 s")
        _check_rate(rate)
        kdt = _num("knot_dt", knot_dt)
        if kdt <= 0:
            raise ValueError("random delay: knot_dt must be > 0 s")
        if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
            raise ValueError(f"random delay: seed must be an integer >= 0, got {seed!r}")
        return cls("random", (lo, hi, rate, int(seed), kdt))

    # ------------------------------------------------------------ properties
    @property
    def is_constant(self) -> bool:
        return self.kind == "constant"

    @property
    def rate_bound(self) -> float:
        """sup |tau'(t)| (dimensionless), < 1."""
        if self.kind == "sinusoidal":
            return abs(self.params[1]) * self.params[2]
        if self.kind == "random":
            return self.params[2]
        return 0.0

    @property
    def bounds(self) -> tuple[float, float]:
        """(lower, upper) bound of tau(t), s."""
        if self.kind == "sinusoidal":
            tau0, a, _ = self.params
            return tau0 - abs(a), tau0 + abs(a)
        if self.kind == "random":
            return self.params[0], self.params[1]
        return self.params[0], self.params[0]

    @property
    def tau_max(self) -> float:
        return self.bounds[1]

    @property
    def spec(self) -> str:
        """CLI spec (:func:`parse_tau_profile`)."""
        p = self.params
        if self.kind == "sinusoidal":
            return f"sin:{p[0]:g}:{p[1]:g}:{p[2]:g}"
        if self.kind == "random":
            s = f"random:{p[0]:g}:{p[1]:g}:{p[2]:g}:{p[3]}"
            return s if p[4] == DEFAULT_KNOT_DT else s + f":{p[4]:g}"
        return f"{p[0]:g}"

    def _knots(self, duration: float) -> np.ndarray:
        lo, hi, rate, seed, kdt = self.params
        m = int(math.ceil(duration / kdt)) + 2
        rng = np.random.default_rng(seed)
        v = np.empty(m + 1)
        v[0] = rng.uniform(lo, hi)
        steps = rate * kdt * rng.uniform(-1.0, 1.0, size=m)
        for i in range(m):
            y = v[i] + steps[i]
            if y > hi:
                y = 2.0 * hi - y
            if y < lo:
                y = 2.0 * lo - y
            v[i + 1] = min(max(y, lo), hi)  # step > range: clip (still |slope| <= rate)
        return v

    def value(self, t, duration: float | None = None) -> np.ndarray:
        """tau(t) (s) at times t (s, >= 0), vectorised. ``duration`` (s): knots to generate
        for a random profile (default max(t))."""
        tq = np.asarray(t, dtype=float)
        if self.kind == "sinusoidal":
            tau0, a, w = self.params
            return tau0 + a * np.sin(w * tq)
        if self.kind == "random":
            dur = float(np.max(tq)) if duration is None else max(duration, float(np.max(tq)))
            v = self._knots(max(dur, 0.0))
            kdt = self.params[4]
            return np.interp(tq, kdt * np.arange(v.size), v)
        return np.full_like(tq, self.params[0])

    # ------------------------------------------------------------ kernel interface
    def pack(self, duration: float) -> tuple[int, np.ndarray]:
        """(kind code, float parameters) for the kernel, knots covering [0, duration] s."""
        if self.kind == "sinusoidal":
            return TKIND_SIN, np.array(self.params, dtype=float)
        if self.kind == "random":
            return TKIND_PWL, np.concatenate(([self.params[4]], self._knots(duration)))
        return TKIND_CONSTANT, np.array([self.params[0]])

    def breakpoints(self, duration: float, levels: int = 4) -> np.ndarray:
        """The start-up chain t_1 < t_2 < ... (s) in (0, duration): t_1 - tau(t_1) = 0,
        t_{k+1} - tau(t_{k+1}) = t_k (k < levels), by Brent's method on the strictly
        increasing t - tau(t). For a constant delay t_k = k tau."""
        from scipy.optimize import brentq

        if self.is_constant:
            tau = self.params[0]
            return np.array([k * tau for k in range(1, levels + 1) if 0 < k * tau < duration])
        top = self.tau_max
        v = self._knots(duration + top) if self.kind == "random" else None
        kdt = self.params[4] if self.kind == "random" else 0.0

        def tau_of(t: float) -> float:
            if v is None:
                return float(self.value(t))
            return float(np.interp(t, kdt * np.arange(v.size), v))

        out = []
        c = 0.0
        for _ in range(levels):
            g0 = -tau_of(c)
            if g0 >= 0.0:  # tau(c) = 0: the root is c itself (no new breakpoint)
                break
            b = c + top * (1.0 + 1e-12) + 1e-300
            r = brentq(lambda s, c=c: s - tau_of(s) - c, c, b, xtol=1e-15, rtol=8.9e-16)
            if r >= duration:
                break
            out.append(r)
            c = r
        return np.array(out)

    def knot_times(self, duration: float) -> np.ndarray:
        """Kinks of tau(t) in (0, duration) (s): the random walk's knots, else empty."""
        if self.kind != "random":
            return np.empty(0)
        kdt = self.params[4]
        k = kdt * np.arange(1, int(math.ceil(duration / kdt)) + 1)
        return k[k < duration]


def parse_tau_profile(spec: str) -> DelayProfile:
    """``sin:TAU0:AMP:W`` (s, s, rad/s) or ``random:TAUMIN:TAUMAX:RATE:SEED[:KNOT_DT]``
    (s, s, 1, int, s), or a plain number (constant delay, s)."""
    if not isinstance(spec, str) or not spec.strip():
        raise ValueError("tau profile: expected a spec string")
    parts = [p.strip() for p in spec.strip().split(":")]
    kind = parts[0].lower()
    try:
        if kind in ("sin", "sinusoidal"):
            if len(parts) != 4:
                raise ValueError
            return DelayProfile.sinusoidal(*(float(p) for p in parts[1:]))
        if kind == "random":
            if len(parts) not in (5, 6):
                raise ValueError
            lo, hi, rate = (float(p) for p in parts[1:4])
            kdt = float(parts[5]) if len(parts) == 6 else DEFAULT_KNOT_DT
            return DelayProfile.random(lo, hi, rate, int(parts[4]), kdt)
        if len(parts) == 1:
            return DelayProfile.constant(float(parts[0]))
    except ValueError as e:
        if str(e):
            raise
    raise ValueError(f"tau profile {spec!r}: expected sin:TAU0:AMP:W or "
                     "random:TAUMIN:TAUMAX:RATE:SEED[:KNOT_DT] or a number")
