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

Floor accelerations (absolute: the base is fixed, so absolute = relative) come from the
state derivative, not from differencing: with the state layout x = [z1, z1', ..., zN, zN',
zT, zT'] the floor velocity is v = Cv x, Cv the mode-shape weights of C moved from the
displacement to the velocity columns (:func:`floor_velocity_matrix`), and the acceleration
is a = Cv x', x' the exact right-hand side A x + B u(t - tau) + D f of eq. (3) that the
kernel stores at both ends of every step (``dx_left``: right limit at the step's left end,
``dx_right``: left limit at its right end). At t = tau, where u(t - tau) jumps from 0 to
K x0, both one-sided values are kept: the step ending at tau has a(tau-) with u = 0, the
one starting there a(tau+) = a(tau-) + Cv B K x0. Between mesh points the acceleration is
the derivative of the velocity's cubic Hermite interpolant (values v, slopes a at both ends,
the same interpolant as the states'): a quadratic on each step that takes the stored
one-sided values at the step's ends, so it is exact when the acceleration is a quadratic
polynomial of t on each step (the velocity a cubic); otherwise its pointwise error between
mesh points is O(h^3), while the mesh values are the right-hand side at the 4th-order
states (for exact data of a sine the peak and RMS errors fall ~16x per halved step). Peaks
are the exact max |a| of that quadratic (ends and vertex, both sides of every mesh point);
RMS values integrate its square exactly (the same 4-point Gauss-Legendre rule).

Several actuators (a run with m > 1 input channels, ``result.u`` (M, m)): channel c's force
u_c(t) = K[c] x(t - tau_c) is measured on its own window [a - tau_c, b - tau_c] (and 0 on
[a, min(b, tau_c))), its stroke on row c of an (m, n) stroke matrix s, its power
u_c (sv[c] . x) on row c of sv; :class:`Metrics` then carries the per-actuator arrays
(``*_by_actuator``) and its scalar fields are the largest actuator's. A one-channel run is
measured exactly as before (the per-actuator fields are None).

:func:`measure` computes all of this by one compiled pass over the stored steps in the window
(:mod:`jacketctl.simulation.window_pass`, numba, cached on disk and separate from the
simulation kernel: it compiles on the first ``measure``, not on the first ``simulate``);
:func:`measure_reference` is the same computation in plain numpy, kept as the reference the
compiled pass is tested against (equal to 1e-12 relative; in practice ~1e-15).
:func:`window_statistics` returns ``measure`` and the random-response statistics of
:func:`jacketctl.model.seas.response_statistics` from the same pass (what a sweep case
needs).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np

from ..io.tables import floor_frame
from ..model.seas import ResponseStatistics
from ..model.waves import G_STANDARD
from .kernel import SimulationResult
from .window_pass import compiled_sample_stats, compiled_window_pass

__all__ = ["G0", "Metrics", "acceleration_stats", "floor_velocity_matrix", "measure",
           "measure_reference", "window_statistics"]

G0 = G_STANDARD  # standard gravity 9.80665 m/s^2 (accelerations "in g" divide by it)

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
    floors_accel_peak : (n_out,) max |a| of each floor's absolute acceleration a = Cv x' over
        the window, m/s^2 (module docstring: both one-sided values at the jump at tau);
        None when C reads velocity states (no acceleration matrix can be derived)
    floors_accel_rms : (n_out,) time-weighted RMS of each floor's acceleration, m/s^2
        (None likewise);  ``floors_accel_peak_g`` / ``floors_accel_rms_g``: the same in g
    control_range_by_actuator, control_rms_by_actuator : (m,) the applied force of each
        actuator (input channel c: u_c(t - tau_c)), N; None for a one-channel run. With
        m > 1 channels ``control_range`` / ``control_rms`` are the largest of these.
    stroke_range_by_actuator, stroke_rms_by_actuator : (m,) each TMD's stroke (row c of
        the stroke matrix s), m; None for a one-channel run (``stroke_*``: the largest)
    power_peak_by_actuator : (m,) max |u_c(t - tau_c) (sv[c] . x)| at the mesh points, W;
        None for one channel or without ``sv`` (``power_peak``: the largest)
    """

    window: tuple[float, float]
    floors_pp: np.ndarray
    floors_rms: np.ndarray
    control_range: float
    control_rms: float
    stroke_range: float
    stroke_rms: float
    power_peak: float | None = None
    floors_accel_peak: np.ndarray | None = None
    floors_accel_rms: np.ndarray | None = None
    control_range_by_actuator: np.ndarray | None = None
    control_rms_by_actuator: np.ndarray | None = None
    stroke_range_by_actuator: np.ndarray | None = None
    stroke_rms_by_actuator: np.ndarray | None = None
    power_peak_by_actuator: np.ndarray | None = None

    @property
    def floors_accel_peak_g(self) -> np.ndarray | None:
        """(n_out,) ``floors_accel_peak`` in g (9.80665 m/s^2), or None."""
        return None if self.floors_accel_peak is None else self.floors_accel_peak / G0

    @property
    def floors_accel_rms_g(self) -> np.ndarray | None:
        """(n_out,) ``floors_accel_rms`` in g (9.80665 m/s^2), or None."""
        return None if self.floors_accel_rms is None else self.floors_accel_rms / G0

    def to_dataframe(self, floor_names: Sequence[str] | None = None):
        """The floor measures as a ``pandas.DataFrame``, one row per output of y = C x.

        Columns: ``floor`` (``floor_names``, default 1, 2, ...), ``peak_to_peak_m``
        (= ``floors_pp``), ``rms_m`` (= ``floors_rms``), and with accelerations
        ``accel_peak_m_s2``, ``accel_peak_g``, ``accel_rms_m_s2``, ``accel_rms_g``. The
        scalar measures (control range, stroke) stay attributes. Raises
        :class:`jacketctl.io.tables.PandasMissingError` (an ``ImportError``) without pandas.
        """
        return floor_frame(self.floors_pp, floor_names, floors_rms=self.floors_rms,
                           accel_peak=self.floors_accel_peak, accel_rms=self.floors_accel_rms,
                           g=G0)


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


def floor_velocity_matrix(C) -> np.ndarray | None:
    """Cv (n_out, n): floor velocities v = Cv x (m/s) from floor displacements y = C x (m).

    The state layout pairs each displacement with its velocity (x = [z1, z1', ..., zT, zT'],
    possibly followed by controller or actuator states), so Cv carries C's column 2k in
    column 2k + 1. None when C reads a velocity (odd) column: C is then not a displacement
    output and no acceleration matrix follows from it.
    """
    C = np.atleast_2d(np.asarray(C, dtype=float))
    if np.any(C[:, 1::2] != 0.0):
        return None
    Cv = np.zeros_like(C)
    n_pairs = C.shape[1] // 2
    Cv[:, 1 : 2 * n_pairs : 2] = C[:, 0 : 2 * n_pairs : 2]
    if C.shape[1] % 2 and np.any(C[:, -1] != 0.0):  # an unpaired last state: no velocity
        return None
    return Cv


def _quad_stats(h, s_lo, s_hi, y0, d0, y1, d1) -> tuple[np.ndarray, np.ndarray]:
    """Max |a| and integral of a^2 of a = d/dt of the Hermite cubic over sub-steps, (k, p)."""
    hh = h[:, None]
    lo = s_lo[:, None]
    hi = s_hi[:, None]
    # h a(s) = dy/ds = qa s^2 + qb s + qc: a(0) = d0, a(1) = d1 exactly.
    qa = 6.0 * (y0 - y1) + 3.0 * hh * (d0 + d1)
    qb = -6.0 * (y0 - y1) - hh * (4.0 * d0 + 2.0 * d1)
    qc = hh * d0

    def acc(sc):
        return (qa * sc * sc + qb * sc + qc) / hh

    with np.errstate(divide="ignore", invalid="ignore"):
        sv = -qb / (2.0 * qa)  # the vertex
    ok = np.isfinite(sv) & (sv >= lo) & (sv <= hi)
    sv = np.where(ok, sv, lo)
    peak = np.maximum(np.maximum(np.abs(acc(lo)), np.abs(acc(hi))), np.abs(acc(sv)))
    sq = np.zeros_like(y0)
    for sg, wg in zip(_GL_S, _GL_W, strict=True):
        v = acc(lo + (hi - lo) * sg)
        sq = sq + wg * v * v
    return peak, sq * (hi - lo) * hh


def acceleration_stats(result: SimulationResult, Cv, a: float, b: float
                       ) -> tuple[np.ndarray, np.ndarray]:
    """Peak |a| (m/s^2) and RMS (m/s^2), (p,) each, of a = Cv x' over [a, b] (s).

    Cv (p, n) the velocity output matrix (:func:`floor_velocity_matrix`); a = Cv x' on the
    derivative of the velocity's Hermite interpolant (module docstring). Needs
    ``result.t[0] <= a < b <= result.t[-1]``.
    """
    Cv = np.atleast_2d(np.asarray(Cv, dtype=float))
    t = result.t
    j0 = int(np.clip(np.searchsorted(t, a, side="right") - 1, 0, t.size - 2))
    j1 = int(np.clip(np.searchsorted(t, b, side="left") - 1, j0, t.size - 2))
    js = np.arange(j0, j1 + 1)
    h = t[js + 1] - t[js]
    s_lo = np.clip((a - t[js]) / h, 0.0, 1.0)
    s_hi = np.clip((b - t[js]) / h, 0.0, 1.0)
    keep = s_hi > s_lo  # a window edge on a mesh point: the step beyond it is not seen
    if np.any(keep):
        js, h, s_lo, s_hi = js[keep], h[keep], s_lo[keep], s_hi[keep]
    peak, sq = _quad_stats(h, s_lo, s_hi, result.x[js] @ Cv.T, result.dx_left[js] @ Cv.T,
                           result.x[js + 1] @ Cv.T, result.dx_right[js] @ Cv.T)
    return peak.max(axis=0), np.sqrt(sq.sum(axis=0) / (b - a))


def _channels(result: SimulationResult) -> int:
    """Number of input channels (actuators) of a run: 1 when ``result.u`` is (M,), else
    its columns."""
    return 1 if np.ndim(result.u) == 1 else int(np.shape(result.u)[1])


def _rows(name: str, v, n: int, nu: int) -> np.ndarray:
    """A vector (n,) (one channel; with several channels: the same for each) or a matrix
    (nu, n) of per-channel rows (for one channel (1, n) too, so that
    ``Platform.stroke_matrix()`` serves every m), validated; (n,) for one channel, else
    (nu, n)."""
    v = np.asarray(v, dtype=float)
    if nu == 1:
        if v.shape == (1, n):  # Platform.stroke_matrix() of a one-TMD platform
            v = v[0]
        if v.shape != (n,):
            raise ValueError(f"{name}: expected shape ({n},) or (1, {n}), got {v.shape}")
        return v
    if v.shape == (n,):
        return np.tile(v, (nu, 1))
    if v.shape != (nu, n):
        raise ValueError(f"{name}: expected shape ({n},) or ({nu}, {n}) (one row per "
                         f"actuator), got {v.shape}")
    return v


def _inputs(result: SimulationResult, C, s, window, sv, Cv):
    """Validated (C (n_out, n), s (n,), a, b, sv (n,) or None, Cv (n_out, n) or None) of
    :func:`measure`: the window cut at the last computed time, Cv defaulted. For a run with
    m > 1 input channels s and sv are (m, n)."""
    n = result.x.shape[1]
    nu = _channels(result)
    C = np.asarray(C, dtype=float)
    if C.ndim == 1:
        C = C[None, :]
    if C.ndim != 2 or C.shape[1] != n:
        raise ValueError(f"C: expected shape (n_out, {n}), got {np.shape(C)}")
    s = _rows("s", s, n, nu)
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
    if sv is not None:
        sv = _rows("sv", sv, n, nu)
        if not np.all(np.isfinite(sv)):
            raise ValueError("sv: entries must be finite")
    if Cv is None:
        Cv = floor_velocity_matrix(C)
    elif np.shape(Cv) != C.shape or not np.all(np.isfinite(Cv)):
        raise ValueError(f"Cv: expected finite entries of shape {C.shape}, got {np.shape(Cv)}")
    else:
        Cv = np.asarray(Cv, dtype=float)
    return C, s, a, b, sv, Cv


def measure(
    result: SimulationResult,
    C,
    s,
    window: tuple[float, float] | None = None,
    sv=None,
    Cv=None,
) -> Metrics:
    """Peak-to-peak / RMS of floors, control force and stroke over ``window``.

    Computed by the compiled one-pass statistics
    (:func:`jacketctl.simulation.window_pass.compiled_window_pass`): the same numbers as the
    Python reference :func:`measure_reference` up to rounding (the snapshot test holds them
    to 1e-12 relative).

    Parameters
    ----------
    result : the run (its Hermite interpolant is used between mesh points)
    C : (n_out, n) output matrix, floors y = C x (m) (``Platform.output_matrix``)
    s : (n,) stroke vector, zT - xd = s @ x (m) (``Platform.stroke_vector``); for a run
        with m > 1 input channels an (m, n) stroke matrix, row c the stroke of actuator c's
        TMD (an (n,) vector is used for every actuator); ``Platform.stroke_matrix()`` fits
        every m (its (1, n) for one channel is the vector)
    window : (a, b) in s with 0 <= a < b <= duration; default the whole run.
        For a diverged run the window is cut at the last computed time.
    sv : (n,) relative TMD velocity vector (``Platform.stroke_velocity_vector``): with it,
        the peak actuator power is measured too; (m, n) for m > 1 channels, as ``s``.
    Cv : (n_out, n) floor velocity matrix for the accelerations a = Cv x' (m/s^2); default
        :func:`floor_velocity_matrix` of C (no accelerations when C reads velocities).
    """
    C, s, a, b, sv, Cv = _inputs(result, C, s, window, sv, Cv)
    return _compiled(result, C, s, a, b, sv, Cv, 0)[0]


def window_statistics(
    result: SimulationResult,
    C,
    s,
    window: tuple[float, float] | None = None,
    sv=None,
    Cv=None,
) -> tuple[Metrics, ResponseStatistics]:
    """:func:`measure` and :func:`jacketctl.model.seas.response_statistics` of the floors
    y = C x over ``window`` (s), in one compiled pass over the run's steps.

    Parameters as :func:`measure`; ``window`` is cut at the last computed time of a
    diverged run for both (the statistics' ``window`` keeps the one asked for, as
    ``response_statistics`` reports it). Returns (metrics, response statistics).
    """
    C, s, a, b, sv, Cv = _inputs(result, C, s, window, sv, Cv)
    m, st = _compiled(result, C, s, a, b, sv, Cv, C.shape[0])
    if window is not None:  # response_statistics reports the window asked for
        st = replace(st, window=(float(window[0]), float(window[1])))
    return m, st


def _compiled(result: SimulationResult, C, s, a: float, b: float, sv, Cv, n_stats: int):
    """(Metrics, ResponseStatistics of the first ``n_stats`` rows of C or None) by the
    compiled pass; the inputs validated by :func:`_inputs`."""
    if _channels(result) > 1:
        return _compiled_channels(result, C, s, a, b, sv, Cv, n_stats)
    n = result.x.shape[1]
    P = np.ascontiguousarray(np.vstack([C, s[None, :]]))
    tau = float(result.tau)
    K = np.ascontiguousarray(result.gain, dtype=float)
    lo = max(a, tau)
    do_u = lo < b
    ua, ub = (lo - tau, b - tau) if do_u else (a, b)
    Cvm = np.zeros((0, n)) if Cv is None else np.ascontiguousarray(Cv, dtype=float)
    svv = np.zeros(n) if sv is None else np.ascontiguousarray(sv, dtype=float)
    c = np.ascontiguousarray
    pmax, pmin, psq, umax, umin, u2, apk, asq, power, i0, ys = compiled_window_pass(
        c(result.t, dtype=float), c(result.x, dtype=float), c(result.dx_left, dtype=float),
        c(result.dx_right, dtype=float), c(result.u, dtype=float), P, K, Cvm, svv,
        float(a), float(b), float(ua), float(ub), bool(do_u), int(n_stats), sv is not None,
        _GL_S, _GL_W)
    pp = pmax - pmin
    rms = np.sqrt(psq / (b - a))
    if a < tau:
        umax, umin = max(umax, 0.0), min(umin, 0.0)
    m = Metrics(
        floors_accel_peak=None if Cv is None else apk,
        floors_accel_rms=None if Cv is None else np.sqrt(asq / (b - a)),
        power_peak=None if sv is None else float(power),
        window=(a, b),
        floors_pp=pp[:-1].copy(),
        floors_rms=rms[:-1].copy(),
        control_range=umax - umin,
        control_rms=math.sqrt(u2 / (b - a)),
        stroke_range=float(pp[-1]),
        stroke_rms=float(rms[-1]),
    )
    if not n_stats:
        return m, None
    k = ys.shape[1]
    if k < 2:
        raise ValueError(f"window: fewer than two samples in [{a:g}, {b:g}] s")
    frms, sig, fmax, fpp, cyc, urms, urange = compiled_sample_stats(
        ys, c(result.u[i0 : i0 + k], dtype=float))
    st = ResponseStatistics(window=(a, b),
                            floors_rms=frms, floors_sig_pp=sig, floors_max=fmax,
                            floors_pp=fpp, control_rms=float(urms),
                            control_range=float(urange), n_cycles=cyc)
    return m, st


def _channel_pass(result: SimulationResult, P, c: int, a: float, b: float, sv, Cvm,
                  n_stats: int):
    """The compiled pass of a multi-channel run for channel ``c``: the signals P x over
    [a, b], channel c's force K[c] x(t - tau_c) (its own window) and power u_c (sv[c] . x).
    Returns (the pass's outputs, force range, force RMS)."""
    n = result.x.shape[1]
    tau = float(result.taus[c])
    lo = max(a, tau)
    do_u = lo < b
    ua, ub = (lo - tau, b - tau) if do_u else (a, b)
    svv = np.zeros(n) if sv is None else np.ascontiguousarray(sv[c], dtype=float)
    ct = np.ascontiguousarray
    out = compiled_window_pass(
        ct(result.t, dtype=float), ct(result.x, dtype=float), ct(result.dx_left, dtype=float),
        ct(result.dx_right, dtype=float), ct(result.u[:, c], dtype=float), ct(P, dtype=float),
        ct(result.gain[c], dtype=float), Cvm, svv, float(a), float(b), float(ua), float(ub),
        bool(do_u), int(n_stats), sv is not None, _GL_S, _GL_W)
    umax, umin, u2 = out[3], out[4], out[5]
    if a < tau:
        umax, umin = max(umax, 0.0), min(umin, 0.0)
    return out, umax - umin, math.sqrt(u2 / (b - a))


def _compiled_channels(result: SimulationResult, C, s, a: float, b: float, sv, Cv,
                       n_stats: int):
    """:func:`_compiled` for m > 1 input channels: one compiled pass per channel (the
    floors, accelerations and samples with channel 0's), s and sv (m, n)."""
    n = result.x.shape[1]
    nu = _channels(result)
    cr, crms, sr, srms, pw = (np.empty(nu) for _ in range(5))
    Cvm = np.zeros((0, n)) if Cv is None else np.ascontiguousarray(Cv, dtype=float)
    for c in range(nu):
        P = np.vstack([C, s[c][None, :]]) if c == 0 else s[c][None, :]
        out, cr[c], crms[c] = _channel_pass(result, P, c, a, b, sv,
                                            Cvm if c == 0 else np.zeros((0, n)),
                                            n_stats if c == 0 else 0)
        pmax, pmin, psq = out[0], out[1], out[2]
        sr[c] = pmax[-1] - pmin[-1]
        srms[c] = math.sqrt(psq[-1] / (b - a))
        pw[c] = out[8]
        if c == 0:
            floors_pp = (pmax - pmin)[:-1].copy()
            floors_rms = np.sqrt(psq / (b - a))[:-1].copy()
            apk, asq, i0, ys = out[6], out[7], out[9], out[10]
    m = Metrics(
        floors_accel_peak=None if Cv is None else apk,
        floors_accel_rms=None if Cv is None else np.sqrt(asq / (b - a)),
        power_peak=None if sv is None else float(pw.max()),
        window=(a, b),
        floors_pp=floors_pp,
        floors_rms=floors_rms,
        control_range=float(cr.max()),
        control_rms=float(crms.max()),
        stroke_range=float(sr.max()),
        stroke_rms=float(srms.max()),
        control_range_by_actuator=cr,
        control_rms_by_actuator=crms,
        stroke_range_by_actuator=sr,
        stroke_rms_by_actuator=srms,
        power_peak_by_actuator=None if sv is None else pw,
    )
    if not n_stats:
        return m, None
    k = ys.shape[1]
    if k < 2:
        raise ValueError(f"window: fewer than two samples in [{a:g}, {b:g}] s")
    u = result.u[i0 : i0 + k]
    frms, sig, fmax, fpp, cyc, urms, urange = compiled_sample_stats(
        ys, np.ascontiguousarray(u[:, 0], dtype=float))
    for c in range(1, nu):  # the sampled force statistics of the other actuators
        st_c = compiled_sample_stats(np.zeros((0, k)), np.ascontiguousarray(u[:, c]))
        urms, urange = max(urms, st_c[5]), max(urange, st_c[6])
    st = ResponseStatistics(window=(a, b),
                            floors_rms=frms, floors_sig_pp=sig, floors_max=fmax,
                            floors_pp=fpp, control_rms=float(urms),
                            control_range=float(urange), n_cycles=cyc)
    return m, st


def _reference_channels(result: SimulationResult, C, s, a: float, b: float, sv, Cv
                        ) -> Metrics:
    """:func:`measure_reference` for m > 1 input channels (s, sv (m, n))."""
    nu = _channels(result)
    P = np.vstack([C, s])  # floors, then one stroke row per actuator
    ymax, ymin, y2 = _window_stats(result, P, a, b)
    pp = ymax - ymin
    rms = np.sqrt(y2 / (b - a))
    nC = C.shape[0]
    cr, crms, pw = np.empty(nu), np.empty(nu), np.empty(nu)
    t = result.t
    sel = (t >= a) & (t <= b)
    for c in range(nu):
        # u_c(t) = K[c] x(t - tau_c) on [max(a, tau_c), b], zero on [a, min(b, tau_c))
        tau = float(result.taus[c])
        lo = max(a, tau)
        if lo < b:
            umax, umin, u2 = _window_stats(result, np.asarray(result.gain)[c][None, :],
                                           lo - tau, b - tau)
            umax, umin, u2 = float(umax[0]), float(umin[0]), float(u2[0])
        else:
            umax, umin, u2 = -math.inf, math.inf, 0.0
        if a < tau:
            umax, umin = max(umax, 0.0), min(umin, 0.0)
        cr[c] = umax - umin
        crms[c] = math.sqrt(u2 / (b - a))
        if sv is not None:
            pw[c] = float(np.max(np.abs(result.u[sel, c] * (result.x[sel] @ sv[c])),
                                 initial=0.0))
    acc_peak = acc_rms = None
    if Cv is not None:
        acc_peak, acc_rms = acceleration_stats(result, Cv, a, b)
    return Metrics(
        floors_accel_peak=acc_peak,
        floors_accel_rms=acc_rms,
        power_peak=None if sv is None else float(pw.max()),
        window=(a, b),
        floors_pp=pp[:nC].copy(),
        floors_rms=rms[:nC].copy(),
        control_range=float(cr.max()),
        control_rms=float(crms.max()),
        stroke_range=float(pp[nC:].max()),
        stroke_rms=float(rms[nC:].max()),
        control_range_by_actuator=cr,
        control_rms_by_actuator=crms,
        stroke_range_by_actuator=pp[nC:].copy(),
        stroke_rms_by_actuator=rms[nC:].copy(),
        power_peak_by_actuator=None if sv is None else pw,
    )


def measure_reference(
    result: SimulationResult,
    C,
    s,
    window: tuple[float, float] | None = None,
    sv=None,
    Cv=None,
) -> Metrics:
    """:func:`measure` in plain numpy: the reference the compiled pass is tested against.

    Same parameters, same result up to rounding (vectorised over the steps; slower).
    """
    C, s, a, b, sv, Cv = _inputs(result, C, s, window, sv, Cv)
    if _channels(result) > 1:
        return _reference_channels(result, C, s, a, b, sv, Cv)
    t = result.t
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
        sel = (t >= a) & (t <= b)
        power = float(np.max(np.abs(result.u[sel] * (result.x[sel] @ sv)), initial=0.0))

    acc_peak = acc_rms = None
    if Cv is not None:
        acc_peak, acc_rms = acceleration_stats(result, Cv, a, b)

    return Metrics(
        floors_accel_peak=acc_peak,
        floors_accel_rms=acc_rms,
        power_peak=power,
        window=(a, b),
        floors_pp=pp[:-1].copy(),
        floors_rms=rms[:-1].copy(),
        control_range=umax - umin,
        control_rms=math.sqrt(u2 / (b - a)),
        stroke_range=float(pp[-1]),
        stroke_rms=float(rms[-1]),
    )
