"""Compiled fixed-step loop of the predictor-feedback closed loop (see :mod:`.predictor`).

Imported only by :func:`jacketctl.controllers.predictor.simulate_predictor` (numba is
loaded, and the kernel compiled or read from the on-disk cache, only when a predictor
is simulated).

Problem: x' = A x + B u(t - tau) + D f(x, t), u(s) = 0 for s < 0, and at the mesh points
t_k = k dt the controller output (the *u history*, stored on the mesh)

    u_k = Kp x_k + sum_{i=0}^{L} W[L, i] u_{k-i},   L = min(k, N),             (P)

with Kp = K e^{A h} and W the quadrature weights of the prediction integral (built in
:mod:`.predictor`; W[L, 0] makes (P) implicit in u_k and is solved for exactly).
Classical RK4 on the uniform mesh; the delayed input at a stage time ts is the cubic
Lagrange interpolant of the u history at ts - tau (4 nodes around the point, shifted
back so as to use only known values; when tau < dt the current step's own u_{k+1}
enters and the step is iterated to a fixed point). The actuator starts at t = tau,
where u(t - tau) jumps from 0 to u_0: if tau is a mesh point, which side a step sees is
decided by index; otherwise the step containing tau is split there into two RK4
sub-steps, so the right-hand side is smooth on every (sub-)step.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from ..simulation.kernel import force_eval


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _lagrange_u(uc, r, kmax):
    """u at mesh coordinate r (= time / dt) from the history uc[0..kmax]: cubic Lagrange."""
    if kmax <= 0:
        return uc[0]
    p = int(math.floor(r))
    if p > kmax - 1:
        p = kmax - 1
    if p < 0:
        p = 0
    lo = p - 1
    if lo > kmax - 3:
        lo = kmax - 3
    if lo < 0:
        lo = 0
    hi = lo + 3
    if hi > kmax:
        hi = kmax
    v = 0.0
    for i in range(lo, hi + 1):
        w = 1.0
        for q in range(lo, hi + 1):
            if q != i:
                w *= (r - q) / (i - q)
        v += w * uc[i]
    return v


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _delayed(uc, ts, tau, dt, k, on):
    """u(ts - tau) during step k (0 when the actuator is off for this (sub-)step)."""
    if not on:
        return 0.0
    r = (ts - tau) / dt
    if r < 0.0:  # rounding at the onset sub-step's left end
        r = 0.0
    kmax = k if r <= k + 1e-12 else k + 1
    return _lagrange_u(uc, r, kmax)


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _rhs(A, B, D, xs, ud, fb, out):
    n = xs.size
    for i in range(n):
        r = B[i] * ud
        for q in range(n):
            r += A[i, q] * xs[q]
        for q in range(fb.size):
            r += D[i, q] * fb[q]
        out[i] = r


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _ctl(Kp, W, N, uc, xk, k):
    """Controller output (P) at mesh index k from x_k and the stored history."""
    L = k if k < N else N
    acc = 0.0
    for i in range(Kp.size):
        acc += Kp[i] * xk[i]
    for i in range(1, L + 1):
        acc += W[L, i] * uc[k - i]
    return acc / (1.0 - W[L, 0])


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _substep(A, B, D, uc, tau, dt, k, on, ta, hs, xa, xb, fkind, fpar, ks, xs, fb):
    """One RK4 step from (ta, xa) over hs into xb; returns u(ta - tau) (the first stage)."""
    n = xa.size
    u0 = 0.0
    for st in range(4):
        c = 0.0 if st == 0 else (0.5 if st < 3 else 1.0)
        ts = ta + c * hs
        for i in range(n):
            xs[i] = xa[i] + (0.0 if st == 0 else c * hs * ks[st - 1, i])
        ud = _delayed(uc, ts, tau, dt, k, on)
        if st == 0:
            u0 = ud
        force_eval(fkind, fpar, xs, ts, fb)
        _rhs(A, B, D, xs, ud, fb, ks[st])
    for i in range(n):
        xb[i] = xa[i] + hs / 6.0 * (ks[0, i] + 2.0 * ks[1, i] + 2.0 * ks[2, i] + ks[3, i])
    return u0


@numba.njit(cache=True, nogil=True, error_model="numpy")
def predictor_kernel(
    A, B, D, Kp, W, dt, tau, k_on, k_split, x0, fkind, fpar, limit, tol, maxit,
    x, dxl, dxr, ua, uc, fm,
):  # fmt: skip
    """RK4 over t_k = k dt (k = 0 .. m-1) for the loop of the module docstring.

    Steps k < k_on see u(t - tau) = 0 (k_split, if >= 0, is split at t = tau: off, then
    on); fills x (m, n), dxl/dxr (m-1, n) (x' at each step's left / right end), ua (m,)
    (applied force u(t_k - tau), right limit), uc (m,) (controller output, the u history)
    and fm (m, nf). Returns (n_valid, status, bad): status 0 ok, 1 diverged (||x||_inf >
    limit or not finite at index bad), 2 in-step fixed point (tau < dt) did not converge.
    """
    m = x.shape[0]
    n = x0.size
    nf = fm.shape[1]
    N = W.shape[0] - 1
    ks = np.zeros((4, n))
    xs = np.empty(n)
    xm = np.empty(n)
    xe = np.empty(n)
    fb = np.empty(nf)
    dv = np.empty(n)
    for i in range(n):
        x[0, i] = x0[i]
    uc[0] = _ctl(Kp, W, N, uc, x0, 0)
    for k in range(m - 1):
        t0 = k * dt
        t1 = (k + 1) * dt
        on = k >= k_on
        split = k == k_split
        # does this step read its own (not yet known) right-end output u_{k+1}?
        fp = (on or split) and (t1 - tau) / dt > k + 1e-12
        if fp:  # start from the cubic extrapolation of the history
            if k >= 3:
                uc[k + 1] = 4.0 * uc[k] - 6.0 * uc[k - 1] + 4.0 * uc[k - 2] - uc[k - 3]
            else:
                uc[k + 1] = uc[k]
        it = 0
        while True:
            if split:
                hs = tau - t0
                u0 = _substep(A, B, D, uc, tau, dt, k, False, t0, hs, x[k], xm, fkind, fpar,
                              ks, xs, fb)
                for i in range(n):
                    dxl[k, i] = ks[0, i]
                _substep(A, B, D, uc, tau, dt, k, True, tau, t1 - tau, xm, xe, fkind, fpar,
                         ks, xs, fb)
            else:
                u0 = _substep(A, B, D, uc, tau, dt, k, on, t0, dt, x[k], xe, fkind, fpar,
                              ks, xs, fb)
                for i in range(n):
                    dxl[k, i] = ks[0, i]
            if not fp:
                break
            new = _ctl(Kp, W, N, uc, xe, k + 1)
            scale = 1e-300 + abs(new)
            for i in range(n):
                scale += abs(Kp[i] * xe[i])
            err = abs(new - uc[k + 1])
            uc[k + 1] = new
            it += 1
            if err <= tol * scale:
                break
            if it >= maxit:
                return k + 1, 2, k
        ua[k] = u0
        finite = True
        big = 0.0
        for i in range(n):
            v = xe[i]
            x[k + 1, i] = v
            av = abs(v)
            if not (av < np.inf):
                finite = False
            elif av > big:
                big = av
        if not finite:
            return k + 1, 1, k + 1
        uc[k + 1] = _ctl(Kp, W, N, uc, xe, k + 1)
        # x'(t1-) for the dense output
        ud = _delayed(uc, t1, tau, dt, k, on or split)
        force_eval(fkind, fpar, xe, t1, fb)
        _rhs(A, B, D, xe, ud, fb, dv)
        for i in range(n):
            dxr[k, i] = dv[i]
        for i in range(nf):
            fm[k + 1, i] = fb[i]
        ua[k + 1] = ud
        if k == 0:
            force_eval(fkind, fpar, x[0], 0.0, fb)
            for i in range(nf):
                fm[0, i] = fb[i]
        if big > limit:
            return k + 2, 1, k + 1
    return m, 0, m
