"""Closed-loop simulation of the delayed platform, eq. (3), with u(t) = K x(t).

Problem solved::

    x'(t) = A x(t) + B u(t - tau) + D f(x(t), t),   u(t) = K x(t) for t >= 0,
    u(t) = 0 for t < 0 (no force before the controller starts),   x(0) = x0.

Method (fixed mesh, 4th order):

* Classical RK4 on a mesh that is the union of a uniform grid of step
  h = duration / ceil(duration / dt) <= dt and the breakpoints tau, 2 tau, 3 tau,
  4 tau. u(t - tau) jumps at t = tau (when K x0 != 0) and the solution's k-th
  derivative jumps at (k + 1) tau; with those instants on the mesh every step sees a
  smooth right-hand side up to the order that matters for a 4th-order method.
  Grid points closer than ``_DROP_FRACTION * h`` to a breakpoint are dropped (no
  tiny steps); the neighbouring step is then up to (1 + _DROP_FRACTION) h long.
* Delayed values u(t_stage - tau) = K x(t_stage - tau) come from the piecewise
  cubic Hermite interpolant of the computed past. Each step stores the derivative
  at its left end (right limit) and at its right end (left limit), because x'
  jumps at tau. Only the scalars K x, K x'_left, K x'_right are needed per step, so
  a delayed value costs one scalar cubic; the past step is found by a monotone
  pointer.
* Which side of t = tau a step sees is decided by mesh index, not by comparing
  floats: steps before the breakpoint tau see u = 0 along their whole delayed
  window (including their right end), steps from it on see K x(. - tau).
* When a step is longer than tau (always when 0 < tau < h), some delayed
  arguments fall inside the current step: the step is iterated to a fixed point
  on the step's own provisional Hermite interpolant (started from the previous
  step's interpolant extrapolated), to 1e-13 relative. If that does not converge
  the whole run is repeated with half the step.
* tau = 0 is the ODE x' = (A + B K) x + D f, integrated by the same RK4.

Divergence: the run stops at the first mesh point where the state is not finite
or ||x||_inf > 1e6 * max(||x0||_inf, 1 m) (the scale is the initial state, or 1 in
state units when x0 = 0); the result then says ``diverged`` and ``diverged_at``.

The hot loop is one numba function compiled with ``cache=True`` (on disk) and
``nogil=True`` (so :func:`simulate_batch` runs cases on threads); the built-in
forces are evaluated inside it (``_force_eval``), no Python call per step.
"""

from __future__ import annotations

import math
import os
import time
from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field

import numba
import numpy as np

from .forces import KIND_HARMONIC, KIND_NONE, ForceModel, NoForce, parse_force

__all__ = ["DEFAULT_DT", "SimulationResult", "simulate", "simulate_batch"]

#: Default step bound, s. Measured on the paper model (paper-sfc gain, 200 s, x0 != 0,
#: harmonic force 0.5 sin(1.8 t) on mode 1) against a dt = 0.0005 s reference, error
#: max_t |x_i - x_ref,i| / max_t |x_ref,i| (worst state i):
#: dt = 0.005: 2.7e-7 (tau = 0), 5.1e-7 (0.0234 s), 1.5e-6 (0.04 s);
#: dt = 0.0025: 1.6e-8, 3.0e-8, 9.4e-8. The lightly damped loop near the delay
#: margin needs the smaller step for 1e-6, so the default is 0.0025 s
#: (tests/test_simulate.py::test_default_dt_accuracy checks it).
DEFAULT_DT = 0.0025

_DROP_FRACTION = 0.1  # grid points this close (in units of h) to a breakpoint are dropped
_DIVERGENCE_FACTOR = 1e6
_FIXED_POINT_TOL = 1e-13
_FIXED_POINT_MAXIT = 60
_MAX_HALVINGS = 6

_STATUS_OK = 0
_STATUS_DIVERGED = 1
_STATUS_NOT_CONVERGED = 2


# --------------------------------------------------------------------------- kernel
@numba.njit(cache=True, nogil=True)
def _force_eval(kind, p, x, t, out):
    """f(x, t) into ``out`` (N,) for the force ``kind`` with parameters ``p``.

    One branch per kind (codes in jacketctl.forces); a motion-dependent force
    (Morison) reads ``x`` here.
    """
    for i in range(out.size):
        out[i] = 0.0
    if kind == KIND_NONE:
        return
    elif kind == KIND_HARMONIC:
        out[int(p[2])] = p[0] * math.sin(p[1] * t)


@numba.njit(cache=True, nogil=True)
def _force_is_static(kind):
    """True when the kind's f does not depend on x (evaluate once per stage time)."""
    return kind == KIND_NONE or kind == KIND_HARMONIC


@numba.njit(cache=True, nogil=True)
def _rhs(A, B, D, xs, ud, fkind, fpar, t, fbuf, out, fresh):
    """out = A xs + B ud + D f(xs, t), eq. (3); f is (re)computed into ``fbuf`` if fresh."""
    if fresh:
        _force_eval(fkind, fpar, xs, t, fbuf)
    n = xs.size
    nf = fbuf.size
    for i in range(n):
        acc = B[i] * ud
        for j in range(n):
            acc += A[i, j] * xs[j]
        for j in range(nf):
            acc += D[i, j] * fbuf[j]
        out[i] = acc


@numba.njit(cache=True, nogil=True)
def _dot(a, b):
    acc = 0.0
    for i in range(a.size):
        acc += a[i] * b[i]
    return acc


@numba.njit(cache=True, nogil=True)
def _herm(s, h, y0, d0, y1, d1):
    """Cubic Hermite on a step of length h at fraction s: value from ends/slopes."""
    s2 = s * s
    s3 = s2 * s
    return (
        (2.0 * s3 - 3.0 * s2 + 1.0) * y0
        + (-2.0 * s3 + 3.0 * s2) * y1
        + h * ((s3 - 2.0 * s2 + s) * d0 + (s3 - s2) * d1)
    )


@numba.njit(cache=True, nogil=True)
def _herm_slope(s, h, y0, d0, y1, d1):
    s2 = s * s
    return (
        (6.0 * s2 - 6.0 * s) * (y0 - y1) / h
        + (3.0 * s2 - 4.0 * s + 1.0) * d0
        + (3.0 * s2 - 2.0 * s) * d1
    )


@numba.njit(cache=True, nogil=True)
def _kernel(
    A, B, D, K, tau, tm, idx_tau, x0, fkind, fpar, limit, tol, maxit,
    x, dxl, dxr, um, fm,
):  # fmt: skip
    """RK4 over the mesh ``tm``; fills x, dxl, dxr, um, fm.

    Returns (n_valid, status, index of the offending mesh point).

    ``idx_tau`` is the mesh index of t = tau (steps j < idx_tau see u = 0);
    tau == 0 means direct feedback (ODE).
    """
    m = tm.size
    n = x0.size
    nf = fm.shape[1]
    kx = np.empty(m)  # K x at mesh points
    kfl = np.empty(m)  # K x' at each step's left end (right limit)
    kfr = np.empty(m)  # K x' at each step's right end (left limit)
    Kabs = np.abs(K)
    k1 = np.empty(n)
    k2 = np.empty(n)
    k3 = np.empty(n)
    k4 = np.empty(n)
    xs = np.empty(n)
    xn = np.empty(n)
    fR = np.empty(n)
    fbuf = np.empty(nf)
    direct = tau == 0.0
    dyn = not _force_is_static(fkind)  # else f at t_mid and t1 is computed once

    for i in range(n):
        x[0, i] = x0[i]
    kx[0] = _dot(K, x0)
    # Stage 1 of step 0 (t = 0 is never after the delayed start unless tau = 0).
    ud0 = kx[0] if direct else (kx[0] if idx_tau == 0 else 0.0)
    _rhs(A, B, D, x0, ud0, fkind, fpar, tm[0], fbuf, k1, True)
    um[0] = ud0
    for i in range(nf):
        fm[0, i] = fbuf[i]
    ptr = 0  # monotone pointer: past step holding the current delayed argument

    for j in range(m - 1):
        t0 = tm[j]
        t1 = tm[j + 1]
        h = t1 - t0
        if j > 0:
            if (not direct) and j == idx_tau:
                # u(t - tau) switches on here: recompute the right-limit derivative.
                ud1 = kx[0]
                _rhs(A, B, D, x[j], ud1, fkind, fpar, t0, fbuf, k1, True)
            else:
                ud1 = um[j]
                for i in range(n):
                    k1[i] = dxr[j - 1, i]  # FSAL: x' is continuous here
            um[j] = ud1
        kfl[j] = _dot(K, k1)

        if direct:
            for i in range(n):
                xs[i] = x[j, i] + 0.5 * h * k1[i]
            _rhs(A, B, D, xs, _dot(K, xs), fkind, fpar, t0 + 0.5 * h, fbuf, k2, True)
            for i in range(n):
                xs[i] = x[j, i] + 0.5 * h * k2[i]
            _rhs(A, B, D, xs, _dot(K, xs), fkind, fpar, t0 + 0.5 * h, fbuf, k3, dyn)
            for i in range(n):
                xs[i] = x[j, i] + h * k3[i]
            _rhs(A, B, D, xs, _dot(K, xs), fkind, fpar, t1, fbuf, k4, True)
            for i in range(n):
                xn[i] = x[j, i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
            ude = _dot(K, xn)
            _rhs(A, B, D, xn, ude, fkind, fpar, t1, fbuf, fR, dyn)
        else:
            before = j < idx_tau  # whole delayed window in t < 0: u = 0
            overlap = (not before) and (t1 - tau > t0)
            # Delayed values at stage 2/3 (c = 1/2) and stage 4 / right end (c = 1)
            # from the past, when they lie there.
            udm = 0.0
            ude = 0.0
            mid_in_step = False
            end_in_step = False
            if not before:
                am = t0 + 0.5 * h - tau
                ae = t1 - tau
                if overlap and am >= t0:
                    mid_in_step = True
                else:
                    while ptr < j - 1 and am > tm[ptr + 1]:
                        ptr += 1
                    hp = tm[ptr + 1] - tm[ptr]
                    udm = _herm((am - tm[ptr]) / hp, hp, kx[ptr], kfl[ptr], kx[ptr + 1],
                                kfr[ptr])
                if overlap:
                    end_in_step = True
                else:
                    while ptr < j - 1 and ae > tm[ptr + 1]:
                        ptr += 1
                    hp = tm[ptr + 1] - tm[ptr]
                    ude = _herm((ae - tm[ptr]) / hp, hp, kx[ptr], kfl[ptr], kx[ptr + 1],
                                kfr[ptr])

            # Provisional right-end values (K x, K x') of this step for the fixed point,
            # from the previous step's interpolant extrapolated (O(h^4) start).
            if overlap:
                hp = tm[j] - tm[j - 1]
                sx = 1.0 + h / hp
                pkx = _herm(sx, hp, kx[j - 1], kfl[j - 1], kx[j], kfr[j - 1])
                pkf = _herm_slope(sx, hp, kx[j - 1], kfl[j - 1], kx[j], kfr[j - 1])
            else:
                pkx = 0.0
                pkf = 0.0
            converged = not overlap
            it = 0
            while True:
                if mid_in_step:
                    udm = _herm((0.5 * h - tau) / h, h, kx[j], kfl[j], pkx, pkf)
                if end_in_step:
                    ude = _herm((h - tau) / h, h, kx[j], kfl[j], pkx, pkf)
                for i in range(n):
                    xs[i] = x[j, i] + 0.5 * h * k1[i]
                _rhs(A, B, D, xs, udm, fkind, fpar, t0 + 0.5 * h, fbuf, k2, True)
                for i in range(n):
                    xs[i] = x[j, i] + 0.5 * h * k2[i]
                _rhs(A, B, D, xs, udm, fkind, fpar, t0 + 0.5 * h, fbuf, k3, dyn)
                for i in range(n):
                    xs[i] = x[j, i] + h * k3[i]
                _rhs(A, B, D, xs, ude, fkind, fpar, t1, fbuf, k4, True)
                for i in range(n):
                    xn[i] = x[j, i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
                if end_in_step:
                    # Right-end delayed value with the new K x(t1), then x'(t1-).
                    ude = _herm((h - tau) / h, h, kx[j], kfl[j], _dot(K, xn), pkf)
                _rhs(A, B, D, xn, ude, fkind, fpar, t1, fbuf, fR, dyn)
                if converged:
                    break
                nkx = _dot(K, xn)
                nkf = _dot(K, fR)
                scale = 1e-300
                for i in range(n):
                    scale += Kabs[i] * (abs(xn[i]) + h * abs(fR[i]))
                err = abs(nkx - pkx) + h * abs(nkf - pkf)
                pkx = nkx
                pkf = nkf
                it += 1
                if err <= tol * scale:
                    break
                if it >= maxit:
                    return j + 1, 2, j

        for i in range(n):
            x[j + 1, i] = xn[i]
            dxl[j, i] = k1[i]
            dxr[j, i] = fR[i]
        kx[j + 1] = _dot(K, xn)
        kfr[j] = _dot(K, fR)
        # Right-limit value of the applied force at t1 (continuous except at tau).
        if direct:
            um[j + 1] = ude
        elif j + 1 == idx_tau:
            um[j + 1] = kx[0]
        elif j + 1 < idx_tau:
            um[j + 1] = 0.0
        else:
            um[j + 1] = ude
        for i in range(nf):
            fm[j + 1, i] = fbuf[i]

        big = 0.0
        finite = True
        for i in range(n):
            v = abs(xn[i])
            if not (v < np.inf):  # catches inf and nan
                finite = False
            elif v > big:
                big = v
        if not finite:
            return j + 1, 1, j + 1
        if big > limit:
            return j + 2, 1, j + 1
    return m, 0, m


# --------------------------------------------------------------------------- mesh
def _mesh(duration: float, dt: float, tau: float) -> tuple[np.ndarray, int]:
    """Mesh times (m,) and the index of t = tau in it (m when tau is not reached)."""
    n_steps = max(1, math.ceil(duration / dt * (1.0 - 1e-12)))
    h = duration / n_steps
    grid = np.arange(n_steps + 1) * h
    grid[-1] = duration
    bps = np.array([k * tau for k in range(1, 5) if tau > 0.0 and k * tau < duration - 1e-9 * h])
    if bps.size:
        # Only the grid points next to a breakpoint can be within the drop distance.
        near = np.unique(np.clip(np.floor(bps / h).astype(np.int64)[:, None] + [0, 1], 1,
                                 n_steps - 1))
        d = np.min(np.abs(grid[near][:, None] - bps[None, :]), axis=1)
        keep = np.ones(grid.size, dtype=bool)
        if n_steps >= 2:  # a one-step grid has no interior point to drop
            keep[near[d < _DROP_FRACTION * h]] = False
        kept = grid[keep]
        tm = np.insert(kept, np.searchsorted(kept, bps), bps)
        tm = tm[np.concatenate(([True], np.diff(tm) > 0))]  # exact duplicates
    else:
        tm = grid
    if tau == 0.0:
        idx = 0
    elif bps.size:
        idx = int(np.searchsorted(tm, bps[0]))
    else:
        idx = tm.size  # the delayed force never starts within the run
    return tm, idx


# --------------------------------------------------------------------------- result
@dataclass(frozen=True, eq=False)
class SimulationResult:
    """One closed-loop run.

    Attributes
    ----------
    t : (m,) mesh times, s (non-uniform near the breakpoints k tau)
    x : (m, n) states at the mesh times (m, m/s per the state layout of platform.py)
    u : (m,) applied (delayed) actuator force u(t - tau) at the mesh times, N
        (right limit: 0 before tau, K x0 at t = tau)
    f : (m, N) external force f(x, t) at the mesh times (units of f in eq. (3))
    tau : delay, s;  dt : step bound used, s;  duration : requested length, s
    diverged : whether the run stopped early;  diverged_at : time it stopped, s
    wall_s : wall time of the run, s
    dx_left, dx_right : (m - 1, n) x' at each step's left end (right limit) and
        right end (left limit): with ``x`` they define the Hermite interpolant.
    """

    t: np.ndarray
    x: np.ndarray
    u: np.ndarray
    f: np.ndarray
    tau: float
    dt: float
    duration: float
    diverged: bool
    diverged_at: float | None
    wall_s: float
    dx_left: np.ndarray = field(repr=False)
    dx_right: np.ndarray = field(repr=False)

    def dense(self, t) -> np.ndarray:
        """Hermite-interpolated state at times ``t`` (s): (n,) for a scalar, else (k, n).

        4th-order accurate like the mesh values; at a mesh point returns the mesh value.
        """
        tq = np.asarray(t, dtype=float)
        scalar = tq.ndim == 0
        tq = np.atleast_1d(tq).ravel()
        if self.t.size < 2:
            raise ValueError("dense: the run has fewer than two mesh points")
        lo, hi = self.t[0], self.t[-1]
        if not np.all(np.isfinite(tq)) or np.any(tq < lo) or np.any(tq > hi):
            raise ValueError(f"dense: times must lie in [{lo:g}, {hi:g}] s")
        j = np.clip(np.searchsorted(self.t, tq, side="right") - 1, 0, self.t.size - 2)
        h = (self.t[j + 1] - self.t[j])[:, None]
        s = (tq - self.t[j])[:, None] / h
        s2 = s * s
        s3 = s2 * s
        out = (
            (2 * s3 - 3 * s2 + 1) * self.x[j]
            + (-2 * s3 + 3 * s2) * self.x[j + 1]
            + h * ((s3 - 2 * s2 + s) * self.dx_left[j] + (s3 - s2) * self.dx_right[j])
        )
        return out[0] if scalar else out


# --------------------------------------------------------------------------- API
def _as_matrix(name: str, a, shape: tuple[int, ...] | None = None) -> np.ndarray:
    try:
        arr = np.array(a, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name}: expected a numeric array") from None
    if shape is not None and arr.shape != shape:
        raise ValueError(f"{name}: expected shape {shape}, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name}: entries must be finite")
    return np.ascontiguousarray(arr)


def _positive(name: str, v) -> float:
    try:
        f = float(v)
    except (TypeError, ValueError):
        raise ValueError(f"{name}: expected a number, got {v!r}") from None
    if not (math.isfinite(f) and f > 0.0):
        raise ValueError(f"{name}: must be a finite number > 0, got {v!r}")
    return f


def _check_system(A, B, D):
    A = _as_matrix("A", A)
    if A.ndim != 2 or A.shape[0] != A.shape[1] or A.shape[0] == 0:
        raise ValueError(f"A: expected a square (n, n) matrix, got shape {A.shape}")
    n = A.shape[0]
    B = _as_matrix("B", B)
    if B.shape not in ((n,), (n, 1)):
        raise ValueError(f"B: expected shape ({n},) or ({n}, 1), got {B.shape}")
    D = _as_matrix("D", D)
    if D.ndim != 2 or D.shape[0] != n or D.shape[1] == 0:
        raise ValueError(f"D: expected shape ({n}, N) with N >= 1, got {D.shape}")
    return A, np.ascontiguousarray(B.reshape(n)), D


def _check_gain(K, n: int) -> np.ndarray:
    K = _as_matrix("K", K)
    if K.shape not in ((n,), (1, n)):
        raise ValueError(f"K: expected shape ({n},) or (1, {n}), got {K.shape}")
    return np.ascontiguousarray(K.reshape(n))


def _check_tau(tau) -> float:
    try:
        t = float(tau)
    except (TypeError, ValueError):
        raise ValueError(f"tau: expected a number, got {tau!r}") from None
    if not (math.isfinite(t) and t >= 0.0):
        raise ValueError(f"tau: must be a finite number >= 0 s, got {tau!r}")
    return t


def _check_common(n, n_modes, duration, x0, force, dt):
    duration = _positive("duration", duration)
    dt = DEFAULT_DT if dt is None else _positive("dt", dt)
    x0 = np.zeros(n) if x0 is None else _as_matrix("x0", x0, (n,))
    if force is None:
        force = NoForce()
    elif isinstance(force, str):
        force = parse_force(force, n_modes)
    elif not isinstance(force, ForceModel):
        raise ValueError(f"force: expected a ForceModel or a spec string, got {force!r}")
    force.validate(n_modes)
    return duration, x0, force, dt


def _run(A, B, D, K, tau, duration, x0, force, dt) -> SimulationResult:
    start = time.perf_counter()
    n, nf = D.shape
    limit = _DIVERGENCE_FACTOR * max(float(np.max(np.abs(x0))), 1.0)
    fpar = np.ascontiguousarray(force.params(), dtype=float)
    h_bound = dt
    for _ in range(_MAX_HALVINGS + 1):
        tm, idx = _mesh(duration, h_bound, tau)
        m = tm.size
        x = np.empty((m, n))
        dxl = np.empty((m - 1, n))
        dxr = np.empty((m - 1, n))
        um = np.empty(m)
        fm = np.empty((m, nf))
        n_valid, status, bad = _kernel(
            A, B, D, K, tau, tm, np.int64(idx), x0, np.int64(force.KIND), fpar, limit,
            _FIXED_POINT_TOL, np.int64(_FIXED_POINT_MAXIT), x, dxl, dxr, um, fm,
        )  # fmt: skip
        if status != _STATUS_NOT_CONVERGED:
            break
        # The in-step fixed point (tau < h) did not contract: halve the step.
        h_bound *= 0.5
    else:
        raise RuntimeError(
            f"simulate: in-step fixed point did not converge for tau = {tau:g} s "
            f"even with dt = {h_bound * 2:g} s"
        )
    diverged = status == _STATUS_DIVERGED
    k = n_valid  # points kept: all finite ones (a too-large finite point is kept)
    at = float(tm[bad]) if diverged else None
    if k < m:  # keep only what was computed (copies, so the big buffers can go)
        tm, x, um, fm = tm[:k].copy(), x[:k].copy(), um[:k].copy(), fm[:k].copy()
        dxl, dxr = dxl[: max(k - 1, 0)].copy(), dxr[: max(k - 1, 0)].copy()
    return SimulationResult(
        t=tm,
        x=x,
        u=um,
        f=fm,
        tau=tau,
        dt=h_bound,
        duration=duration,
        diverged=diverged,
        diverged_at=at,
        wall_s=time.perf_counter() - start,
        dx_left=dxl,
        dx_right=dxr,
    )


def simulate(
    A,
    B,
    D,
    K,
    tau: float,
    *,
    duration: float,
    x0=None,
    force: ForceModel | str | None = None,
    dt: float | None = None,
) -> SimulationResult:
    """Simulate x' = A x + B u(t - tau) + D f(x, t), u = K x, u = 0 before t = 0 (eq. (3)).

    Parameters
    ----------
    A : (n, n) state matrix, 1/s and 1/s^2 entries (eq. (4))
    B : (n,) or (n, 1) input vector (per N)
    D : (n, N) force input matrix
    K : (n,) or (1, n) state-feedback gain, u = K x (N per unit state)
    tau : actuator delay, s (>= 0; 0 gives the ODE with A + B K)
    duration : length of the run, s (> 0)
    x0 : (n,) initial state (default 0)
    force : a :class:`~jacketctl.forces.ForceModel`, a spec string
        (``parse_force``) or None (no force)
    dt : step bound, s (default :data:`DEFAULT_DT`)

    Returns a :class:`SimulationResult`. Invalid input raises ``ValueError``.
    """
    A, B, D = _check_system(A, B, D)
    n = A.shape[0]
    K = _check_gain(K, n)
    tau = _check_tau(tau)
    duration, x0, force, dt = _check_common(n, D.shape[1], duration, x0, force, dt)
    return _run(A, B, D, K, tau, duration, x0, force, dt)


def simulate_batch(
    A,
    B,
    D,
    cases: Sequence[tuple[object, float]],
    *,
    duration: float,
    x0=None,
    force: ForceModel | str | None = None,
    dt: float | None = None,
    n_jobs: int = -1,
) -> list[SimulationResult]:
    """Run :func:`simulate` for each ``(K, tau)`` in ``cases`` on a thread pool.

    The compiled kernel releases the GIL, so cases run in parallel on
    ``n_jobs`` threads (-1: all cores). Results are in the order of ``cases`` and
    bit-identical to serial runs (each case is independent and deterministic).
    """
    A, B, D = _check_system(A, B, D)
    n = A.shape[0]
    duration, x0, force, dt = _check_common(n, D.shape[1], duration, x0, force, dt)
    checked = []
    for i, case in enumerate(cases):
        try:
            K, tau = case
        except (TypeError, ValueError):
            raise ValueError(f"cases[{i}]: expected a (K, tau) pair") from None
        checked.append((_check_gain(K, n), _check_tau(tau)))
    if isinstance(n_jobs, bool) or not isinstance(n_jobs, (int, np.integer)) or n_jobs == 0:
        raise ValueError(f"n_jobs: expected a nonzero integer, got {n_jobs!r}")
    workers = (os.cpu_count() or 1) if n_jobs < 0 else int(n_jobs)
    workers = max(1, min(workers, len(checked)))
    if not checked:
        return []

    def one(case):
        return _run(A, B, D, case[0], case[1], duration, x0, force, dt)

    results = []
    rest = checked
    if not _kernel.signatures:
        # Compile (or load from the cache) once, serially, before threads start.
        results.append(one(checked[0]))
        rest = checked[1:]
    if workers == 1:
        results.extend(one(c) for c in rest)
    else:
        with ThreadPoolExecutor(max_workers=workers) as pool:
            results.extend(pool.map(one, rest))
    return results
