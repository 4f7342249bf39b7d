"""Response measures of a simulation: peak-to-peak floor amplitudes, control range, stroke.

The source's Section 5 tables report peak-to-peak floor displacements and the
control-force range u_r (spec section 3); this module computes those (and RMS
values) over a time window of a :class:`~jacketctl.simulation.kernel.SimulationResult`.

Floors y = C x and the TMD stroke zT - xd = s @ x are measured on the run's cubic
Hermite interpolant (the same one the solver uses for delayed values): extremes
are the exact extremes of the interpolant (roots of its derivative on each step),
RMS values integrate its square exactly (4-point Gauss-Legendre per step), so both
keep the solver's 4th order on the non-uniform mesh. The applied force is
u(t) = K x(t - tau) for t >= tau and 0 before (the actuator starts at t = 0 with no
past input): over a window [a, b] it is the same interpolant of K x over
[a - tau, b - tau], plus the value 0 on [a, min(b, tau)), measured the same way.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..io.tables import frame
from .kernel import SimulationResult

__all__ = ["Metrics", "measure"]

# 4-point Gauss-Legendre on [0, 1]: exact for degree 7 >= (cubic)^2.
_GL_X, _GL_W = np.polynomial.legendre.leggauss(4)
_GL_S = 0.5 * (_GL_X + 1.0)
_GL_W = 0.5 * _GL_W


@dataclass(frozen=True, eq=False)
class Metrics:
    """Measures over ``window`` (s).

    Attributes
    ----------
    window : (a, b), s
    floors_pp : (n_out,) max - min of each output y = C x over the window, m
    floors_rms : (n_out,) time-weighted RMS of each output, m
    control_range : max - min of the applied force u(t - tau), N
    control_rms : time-weighted RMS of u(t - tau), N
    stroke_range : max - min of the TMD stroke zT - xd = s @ x, m
    stroke_rms : time-weighted RMS of the stroke, m
    power_peak : max |u(t - tau) (zT' - xd')| over the window, W (actuator power; sampled at
        the mesh points; None unless the relative-velocity vector ``sv`` was given)
    """

    window: tuple[float, float]
    floors_pp: np.ndarray
    floors_rms: np.ndarray
    control_range: float
    control_rms: float
    stroke_range: float
    stroke_rms: float
    power_peak: float | None = None

    def to_dataframe(self, floor_names: Sequence[str] | None = None):
        """The floor measures as a ``pandas.DataFrame``, one row per output of y = C x.

        Columns: ``floor`` (``floor_names``, default 1, 2, ...), ``peak_to_peak_m``
        (= ``floors_pp``), ``rms_m`` (= ``floors_rms``). The scalar measures (control range,
        stroke) stay attributes. Raises :class:`jacketctl.io.tables.PandasMissingError` (an
        ``ImportError``) without pandas.
        """
        n = self.floors_pp.size
        names = list(range(1, n + 1)) if floor_names is None else list(floor_names)
        if len(names) != n:
            raise ValueError(f"floor_names: {n} outputs, got {len(names)} names")
        return frame([{"floor": f, "peak_to_peak_m": float(p), "rms_m": float(r)}
                      for f, p, r in zip(names, self.floors_pp, self.floors_rms, strict=True)],
                     ["floor", "peak_to_peak_m", "rms_m"])


def _hermite(s, h, y0, d0, y1, d1):
    s2 = s * s
    s3 = s2 * s
    return (
        (2 * s3 - 3 * s2 + 1) * y0
        + (-2 * s3 + 3 * s2) * y1
        + h * ((s3 - 2 * s2 + s) * d0 + (s3 - s2) * d1)
    )


def _cubic_stats(h, s_lo, s_hi, y0, d0, y1, d1) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Max, min and integral of y^2 of the Hermite interpolant over sub-steps.

    Arrays (k, p): k steps, p signals; step j covers s in [s_lo[j], s_hi[j]].
    """
    hh = h[:, None]
    lo = s_lo[:, None]
    hi = s_hi[:, None]
    # dy/ds = a s^2 + b s + c (Hermite basis derivatives).
    a = 6.0 * (y0 - y1) + 3.0 * hh * (d0 + d1)
    b = -6.0 * (y0 - y1) - hh * (4.0 * d0 + 2.0 * d1)
    c = hh * d0
    cands = [lo + 0 * y0, hi + 0 * y0]
    with np.errstate(divide="ignore", invalid="ignore"):
        disc = b * b - 4.0 * a * c
        sq = np.sqrt(np.where(disc >= 0, disc, np.nan))
        quad = np.abs(a) > 1e-14 * (np.abs(b) + np.abs(c))
        r1 = np.where(quad, (-b + sq) / (2.0 * a), -c / b)
        r2 = np.where(quad, (-b - sq) / (2.0 * a), np.nan)
    for r in (r1, r2):
        ok = np.isfinite(r) & (r >= lo) & (r <= hi)
        cands.append(np.where(ok, r, lo))  # lo is already a candidate: harmless filler
    vals = np.stack([_hermite(sc, hh, y0, d0, y1, d1) for sc in cands])
    span = (hi - lo) * hh
    sq_int = np.zeros_like(y0)
    for sg, wg in zip(_GL_S, _GL_W, strict=True):
        v = _hermite(lo + (hi - lo) * sg, hh, y0, d0, y1, d1)
        sq_int = sq_int + wg * v * v
    return vals.max(axis=0), vals.min(axis=0), sq_int * span


def _window_stats(result: SimulationResult, P: np.ndarray, a: float, b: float):
    """Max, min and integral of the square of each signal P @ x(t) over [a, b], (p,)."""
    t = result.t
    # Steps overlapping [a, b] and the covered fraction of each.
    j0 = int(np.clip(np.searchsorted(t, a, side="right") - 1, 0, t.size - 2))
    j1 = int(np.clip(np.searchsorted(t, b, side="left") - 1, j0, t.size - 2))
    js = np.arange(j0, j1 + 1)
    h = t[js + 1] - t[js]
    s_lo = np.clip((a - t[js]) / h, 0.0, 1.0)
    s_hi = np.clip((b - t[js]) / h, 0.0, 1.0)
    y0 = result.x[js] @ P.T
    y1 = result.x[js + 1] @ P.T
    d0 = result.dx_left[js] @ P.T
    d1 = result.dx_right[js] @ P.T
    ymax, ymin, y2 = _cubic_stats(h, s_lo, s_hi, y0, d0, y1, d1)
    return ymax.max(axis=0), ymin.min(axis=0), y2.sum(axis=0)


def measure(
    result: SimulationResult,
    C,
    s,
    window: tuple[float, float] | None = None,
    sv=None,
) -> Metrics:
    """Peak-to-peak / RMS of floors, control force and stroke over ``window``.

    Parameters
    ----------
    result : the run (its Hermite interpolant is used between mesh points)
    C : (n_out, n) output matrix, floors y = C x (m) (``Platform.output_matrix``)
    s : (n,) stroke vector, zT - xd = s @ x (m) (``Platform.stroke_vector``)
    window : (a, b) in s with 0 <= a < b <= duration; default the whole run.
        For a diverged run the window is cut at the last computed time.
    sv : (n,) relative TMD velocity vector (``Platform.stroke_velocity_vector``): with it,
        the peak actuator power is measured too.
    """
    n = result.x.shape[1]
    C = np.asarray(C, dtype=float)
    if C.ndim == 1:
        C = C[None, :]
    if C.ndim != 2 or C.shape[1] != n:
        raise ValueError(f"C: expected shape (n_out, {n}), got {np.shape(C)}")
    s = np.asarray(s, dtype=float)
    if s.shape != (n,):
        raise ValueError(f"s: expected shape ({n},), got {s.shape}")
    if not (np.all(np.isfinite(C)) and np.all(np.isfinite(s))):
        raise ValueError("C, s: entries must be finite")
    if window is None:
        a, b = 0.0, float(result.duration)
    else:
        try:
            a, b = (float(v) for v in window)
        except (TypeError, ValueError):
            raise ValueError(f"window: expected (a, b) in seconds, got {window!r}") from None
        if not (math.isfinite(a) and math.isfinite(b) and 0.0 <= a < b <= result.duration):
            raise ValueError(
                f"window: need 0 <= a < b <= duration = {result.duration:g} s, got ({a:g}, {b:g})"
            )
    t = result.t
    if t.size < 2:
        raise ValueError("measure: the run has fewer than two mesh points")
    b = min(b, float(t[-1]))  # a diverged run: measure what exists
    if not a < b:
        raise ValueError(f"window: starts at {a:g} s, after the run stopped ({t[-1]:g} s)")

    P = np.vstack([C, s[None, :]])  # all measured signals are linear in x
    ymax, ymin, y2 = _window_stats(result, P, a, b)
    pp = ymax - ymin
    rms = np.sqrt(y2 / (b - a))

    # Applied force u(t) = K x(t - tau) on [max(a, tau), b], zero on [a, min(b, tau)).
    tau = float(result.tau)
    K = np.asarray(result.gain, dtype=float)[None, :]
    lo = max(a, tau)
    if lo < b:
        umax, umin, u2 = _window_stats(result, K, lo - tau, b - tau)
        umax, umin, u2 = float(umax[0]), float(umin[0]), float(u2[0])
    else:
        umax, umin, u2 = -math.inf, math.inf, 0.0
    if a < tau:
        umax, umin = max(umax, 0.0), min(umin, 0.0)

    power = None
    if sv is not None:
        sv = np.asarray(sv, dtype=float)
        if sv.shape != (n,):
            raise ValueError(f"sv: expected shape ({n},), got {sv.shape}")
        sel = (t >= a) & (t <= b)
        power = float(np.max(np.abs(result.u[sel] * (result.x[sel] @ sv)), initial=0.0))

    return Metrics(
        power_peak=power,
        window=(a, b),
        floors_pp=pp[:-1].copy(),
        floors_rms=rms[:-1].copy(),
        control_range=umax - umin,
        control_rms=math.sqrt(u2 / (b - a)),
        stroke_range=float(pp[-1]),
        stroke_rms=float(rms[-1]),
    )
