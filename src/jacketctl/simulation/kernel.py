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
  tiny steps); the neighbouring step is then up to (1 + _DROP_FRACTION) h long
  ((1 + 2 _DROP_FRACTION) h when breakpoints drop the grid points at both its ends).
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
or ||x||_inf > 1e6 * max(||x0||_inf, ||f||, 1) (the scale is the initial state or the
excitation's size ``force.magnitude()``, or 1 in state units when both are zero); the
result then says ``diverged`` and ``diverged_at``.

Time-varying delay (``tau`` a :class:`~.delay_profiles.DelayProfile`): the input is
u(t - tau(t)) with a rate bound |tau'| <= d < 1 (larger rates are rejected with ValueError),
so the delayed argument t - tau(t) is strictly increasing: the monotone pointer and the
in-step fixed point work unchanged (overlap is tested at the step's right end, where
t - tau(t) is largest). The breakpoints are no longer k tau: the start-up instant t_1
(t_1 = tau(t_1), where u switches on from 0 to K x0) and its successors t_{k+1} - tau(t_{k+1})
= t_k (k < 4) are found by Brent's method (to ~1e-15 s) and put on the mesh, with the same
drop rule; the random walk's knots (kinks of tau(t)) are put on the mesh as well when the
knot spacing is at least 2 h. The start-up step is therefore not of reduced order; what
remains below 4th order is the random profile: a kink of tau at a knot makes u(t - tau(t))
non-smooth at the later instants whose delayed argument hits a knot or a kink of u (not on
the mesh), so 4th order is not guaranteed there (observed 5.2 and 3.7 for dt = 0.02 ->
0.01 -> 0.005 s on the paper model, random:0.01:0.04:0.3:1:0.05); the sinusoidal profile
keeps order 4 (tests/simulation/test_delay_profiles.py). tau(0) > 0 is
required. The delay is evaluated inside
the kernel (kind code + parameters, like the forces); the constant path is unchanged bit for
bit.

Predictor law (``jacketctl.controllers.predictor``, run by :func:`run_kernel` with
``weights``): the controller output at the mesh points t_k = k dt of a *uniform* mesh (the
*u history*) is

    u_k = Kp x_k + sum_{i=0}^{L} W[L, i] u_{k-i},   L = min(k, N),             (P)

with Kp = K e^{A h} and W the quadrature weights of the prediction integral (built in the
predictor module; W[L, 0] makes (P) implicit in u_k and is solved for exactly). The same
RK4 stages, force models, delay (constant or a profile) and actuator limits as above; the
delayed input at a stage time ts is the cubic Lagrange interpolant of the u history at
ts - tau (4 nodes around the point, shifted back so as to use only known values; when
tau < dt the step's own u_{k+1} enters and the step is iterated to a fixed point from the
history's cubic extrapolation). The mesh stays uniform (the quadrature runs on it), so the
onset (t = tau, or t* = tau(t*) for a profile), where u(t - tau) jumps from 0 to u_0, is
not put on it: if it is a mesh point, which side a step sees is decided by index;
otherwise the step containing it is split there into two RK4 sub-steps, so the
right-hand side is smooth on every (sub-)step.

Several actuators (m > 1 input channels): B (n, m), K (m, n), and a delay per channel,

    x'(t) = A x(t) + sum_c B[:, c] u_c(t - tau_c) + D f(x(t), t),   u_c(t) = K[c] x(t),

with u_c = 0 before t = 0 (a common delay is the special case). The solution's derivatives
jump at every sum of up to 4 delays (u_c jumps at tau_c; a jump of x^(q) at t reaches
x^(q+1) at t + tau_i through every channel), so all of
{sum_i k_i tau_i : 1 <= sum_i k_i <= 4} (:func:`delay_breakpoints`; k tau for a common
delay, exactly today's mesh) are put on the mesh with the same drop rule, and the method
keeps 4th order. Each channel has its own onset index, monotone pointer and Hermite
interpolant of K[c] x; a step reaching into its own delayed window on any channel is iterated
to one joint fixed point. A zero-delay linear channel is folded into A. For m = 1 the same
loops run the single-channel arithmetic in the same order (bit-identical results), and
``SimulationResult.u`` keeps its (M,) shape; for m > 1 it is (M, m). The predictor law and
time-varying delays (a profile common to all channels) are as above.

The hot loop is one numba function (:func:`compiled_kernel`) compiled with ``cache=True``
(on disk) and ``nogil=True`` (so :func:`simulate_batch` runs cases on threads); the
built-in forces are evaluated inside it (:func:`force_eval`), no Python call per step.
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

from ..io.numbacache import install_cache_locator
from ..model.forces import (
    KIND_HARMONIC,
    KIND_MORISON,
    KIND_NONE,
    KIND_SEA,
    KIND_SURFACE,
    ForceModel,
    NoForce,
    parse_force,
)
from .delay_profiles import DelayProfile

install_cache_locator()  # before the cache=True decorators: the cache outside the package

__all__ = ["DEFAULT_DT", "MAX_STEPS", "DelayProfile", "SimulationResult", "auto_step",
           "check_steps", "simulate", "simulate_batch",
           # the entry points and validators the controllers' runners share
           "check_system", "check_tau", "check_common", "run_kernel", "compiled_kernel",
           "force_constants", "delay_breakpoints",
           "force_eval", "surface_force_eval"]

#: Default step bound, s. Measured on the paper model (paper-sfc gain, 200 s, x0 != 0,
#: harmonic force 0.5 sin(1.8 t) on mode 1) against a dt = 0.0005 s reference, error
#: max_t |x_i - x_ref,i| / max_t |x_ref,i| (worst state i):
#: dt = 0.005: 2.7e-7 (tau = 0), 5.1e-7 (0.0234 s), 1.5e-6 (0.04 s);
#: dt = 0.0025: 1.6e-8, 3.0e-8, 9.4e-8. The lightly damped loop near the delay
#: margin needs the smaller step for 1e-6, so the default is 0.0025 s
#: (tests/simulation/test_kernel.py::test_default_dt_accuracy checks it).
DEFAULT_DT = 0.0025

#: Radius of the half-disk {|z| <= r, Re z <= 0} inside the stability region of classical
#: RK4, |1 + z + z^2/2 + z^3/6 + z^4/24| <= 1 (computed: 2.6157; the region reaches 2.785
#: on the real axis, 2.828 on the imaginary one).
RK4_STABLE_RADIUS = 2.6
#: Safety factor on that radius for the automatic step (:func:`auto_step`).
STEP_SAFETY = 0.5
#: Steps per period of the fastest oscillatory mode for the automatic step (RK4 phase error
#: ~ (w h)^5 / 120 per step: ~8e-5 rad per period at 32 steps).
STEPS_PER_PERIOD = 32

#: Most mesh steps of one run (each mesh point stores x, x' left and right, u, f: about
#: 180 bytes for the 6-state model, so ~0.36 GB); a longer run is refused (ValueError).
MAX_STEPS = 2_000_000

_DROP_FRACTION = 0.1  # grid points this close (in units of h) to a breakpoint are dropped
_DIVERGENCE_FACTOR = 1e6
_FIXED_POINT_TOL = 1e-13
_FIXED_POINT_MAXIT = 60
_MAX_HALVINGS = 6

_STATUS_OK = 0
_STATUS_DIVERGED = 1
_STATUS_NOT_CONVERGED = 2


# --------------------------------------------------------------------------- kernel
@numba.njit(cache=True, nogil=True, error_model="numpy")
def force_eval(kind, p, x, t, out):
    """The external force f(x, t) of eq. (3) into ``out`` (N,), for the force ``kind`` (int
    code of jacketctl.model.forces) with the float parameters ``p`` (``ForceModel.params()``),
    at the state ``x`` (n,) and time ``t`` (s).

    One branch per kind; a motion-dependent force (Morison on the relative velocity) reads
    ``x`` here. The kind ``KIND_SURFACE`` is :func:`surface_force_eval`'s (here: NaN).
    """
    for i in range(out.size):
        out[i] = 0.0
    if kind == KIND_NONE:
        return
    elif kind == KIND_HARMONIC:
        out[int(p[2])] = p[0] * math.sin(p[1] * t)
    elif kind == KIND_MORISON:
        # Morison on the relative velocity, projected on the modes; p = [w, U_ow], then
        # entries (member group x Gauss node) of stride 6 + N: count * weight, U(s), cos kX,
        # sin kX, rho Cd D/2, rho Cm (pi D^2/4) w, Phi_i(s) (waves.pack_params): the
        # coefficients per node (members of different D, Cd, Cm, marine growth). One flat
        # loop: each extra loop adds compile time.
        nm = out.size
        cw = math.cos(p[0] * t)
        sw = math.sin(p[0] * t)
        for e in range(2, p.size, 6 + nm):
            vr = p[1] + p[e + 1] * (cw * p[e + 2] + sw * p[e + 3])  # water - structure
            for i in range(nm):
                vr -= p[e + 6 + i] * x[2 * i + 1]
            fq = p[e] * (p[e + 4] * abs(vr) * vr
                         - p[e + 5] * p[e + 1] * (sw * p[e + 2] - cw * p[e + 3]))
            for i in range(nm):
                out[i] += p[e + 6 + i] * fq
    elif kind == KIND_SEA:
        # Irregular sea (waves.pack_irregular_params): [M, E, U_ow, w_1..w_M], then E
        # entries of stride 3 + N + 2 M: count * weight, rho Cd D/2, rho Cm pi D^2/4 (per
        # node), Phi_i, (P_m, Q_m). One cos/sin per component (scratch cs), then u, a per
        # entry by trig addition.
        nm = out.size
        nc = int(p[0])
        cs = np.empty(2 * nc)
        for c in range(nc):
            cs[2 * c] = math.cos(p[3 + c] * t)
            cs[2 * c + 1] = math.sin(p[3 + c] * t)
        stride = 3 + nm + 2 * nc
        for e in range(3 + nc, p.size, stride):
            vr = p[2]
            acc = 0.0
            q = e + 3 + nm
            for c in range(nc):
                pc = p[q + 2 * c]
                qc = p[q + 2 * c + 1]
                vr += pc * cs[2 * c] - qc * cs[2 * c + 1]
                acc -= p[3 + c] * (pc * cs[2 * c + 1] + qc * cs[2 * c])
            for i in range(nm):
                vr -= p[e + 3 + i] * x[2 * i + 1]
            fq = p[e] * (p[e + 1] * abs(vr) * vr + p[e + 2] * acc)
            for i in range(nm):
                out[i] += p[e + 3 + i] * fq
    else:  # KIND_SURFACE is surface_force_eval's: never a silent zero here
        out[0] = math.nan


@numba.njit(cache=True, nogil=True, error_model="numpy")
def surface_force_eval(p, x, t, out):
    """The force of kind ``KIND_SURFACE`` (jacketctl.model.forces) into ``out`` (N,): the
    members wetted to the instantaneous surface h + eta (``kinematics_above_swl`` =
    ``"wheeler"`` or ``"extrapolation"``), at the state ``x`` (n,) and time ``t`` (s), with
    the parameters ``p`` of waves.pack_surface_params / pack_irregular_surface_params.

    A function of its own, reached through :func:`compiled_kernel`'s ``spar`` argument
    (None otherwise: the branch is pruned), so the runs without it never compile it.
    Safety net: a trough at the seabed or a node above the mode table (which the drivers
    refuse before a run, ``ForceModel.check_run``) gives NaN, never a wrong number.
    """
    for i in range(out.size):
        out[i] = 0.0
    # Members wetted to the instantaneous surface h + eta (Wheeler or extrapolation), a
    # regular wave (one component) or an irregular sea (waves.pack_surface_params,
    # pack_irregular_surface_params): [M, E, U_ow, h, method, G, B, N], w, k, a, c,
    # e^{-2kh} (M each), the mode table (grid G + 1, cubics G N 4), blocks (cos, sin
    # psi_m) per member position, E node entries of 7. One flat loop over the nodes;
    # eta and cos/sin(w_m t + psi_m) are recomputed when the node's block changes.
    nm = out.size
    nc = int(p[0])
    h = p[3]
    ng = int(p[5])
    og = 8 + 5 * nc  # grid
    oc = og + ng + 1  # cubic coefficients
    sc = np.empty(4 * nc + nm)  # cos/sin(w_m t) | cos/sin(w_m t + psi_m) | Phi(s)
    for c in range(nc):
        sc[2 * c] = math.cos(p[8 + c] * t)
        sc[2 * c + 1] = math.sin(p[8 + c] * t)
    last = -1
    eta = 0.0
    for e in range(oc + ng * nm * 4 + int(p[6]) * 2 * nc, p.size, 7):
        b = int(p[e + 6])
        if b != last:  # a new member position: its phases and elevation
            last = b
            eta = 0.0
            for c in range(nc):
                ca = sc[2 * c] * p[b + 2 * c] - sc[2 * c + 1] * p[b + 2 * c + 1]
                sa = sc[2 * c + 1] * p[b + 2 * c] + sc[2 * c] * p[b + 2 * c + 1]
                sc[2 * nc + 2 * c] = ca
                sc[2 * nc + 2 * c + 1] = sa
                eta += p[8 + 2 * nc + c] * ca
        surf = h + eta
        top = min(p[e + 3], surf)
        ln = top - p[e + 2]  # wetted length
        if ln <= 0.0:
            continue
        sq = p[e + 2] + p[e + 1] * ln
        if surf <= 0.0 or sq > p[og + ng]:  # the caller checks these before a run
            for i in range(nm):
                out[i] = math.nan
            return
        sk = sq * h / surf if p[4] == 1.0 else min(sq, h)  # where the kinematics are read
        vr = p[2]
        acc = 0.0
        for c in range(nc):
            e1 = math.exp(p[8 + nc + c] * (sk - h))  # cosh(k s)/sinh(k h) without overflow
            r = p[8 + 3 * nc + c] * (e1 + (p[8 + 4 * nc + c] / e1 if e1 > 0.0 else 0.0))
            vr += r * sc[2 * nc + 2 * c]
            acc -= p[8 + c] * r * sc[2 * nc + 2 * c + 1]
        lo = 0  # the table interval holding sq (bisection)
        hi = ng
        while hi - lo > 1:
            mid = (lo + hi) // 2
            if p[og + mid] <= sq:
                lo = mid
            else:
                hi = mid
        tt = (sq - p[og + lo]) / (p[og + lo + 1] - p[og + lo])
        q = oc + lo * nm * 4
        for i in range(nm):
            ph = p[q + 4 * i] + tt * (p[q + 4 * i + 1] + tt * (p[q + 4 * i + 2]
                                                              + tt * p[q + 4 * i + 3]))
            sc[4 * nc + i] = ph
            vr -= ph * x[2 * i + 1]
        fq = p[e] * ln * (p[e + 4] * abs(vr) * vr + p[e + 5] * acc)
        for i in range(nm):
            out[i] += sc[4 * nc + i] * fq


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _ctl_out(K, cs, ctl, xv, dv, c):
    """Channel ``c``'s controller output u_c = K[c] xv + a_c sat(cs[c] xv / phi_c) (N) and its
    rate along dv (= xv', N/s); K, cs (m, n), xv, dv (n,).

    ``ctl`` (m, 6) = [a, phi, ...] per channel (see :func:`compiled_kernel`); a = 0 is plain
    state feedback and gives exactly the sums K[c] xv, K[c] dv (same order: bit-identical
    to the linear path).
    """
    u = 0.0
    du = 0.0
    for i in range(K.shape[1]):
        u += K[c, i] * xv[i]
        du += K[c, i] * dv[i]
    if ctl is None:  # plain state feedback: pruned at compile time
        return u, du
    a = ctl[c, 0]
    if a != 0.0:  # switching term with boundary layer (ISMC, NLC: jacketctl.controllers)
        sg = 0.0
        sd = 0.0
        for i in range(K.shape[1]):
            sg += cs[c, i] * xv[i]
            sd += cs[c, i] * dv[i]
        q = sg / ctl[c, 1]
        if q >= 1.0:
            u += a
        elif q <= -1.0:
            u -= a
        else:
            u += a * q
            du += a * sd / ctl[c, 1]
    return u, du


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _tau_eval(tkind, tp, t):
    """Time-varying delay tau(t) (s) of kind ``tkind`` (simulation.delay_profiles): 1 sinusoidal
    tp = [tau0, a, w]; 2 piecewise linear on uniform knots tp = [dt_k, tau_0, ...]."""
    if tkind == 1:
        return tp[0] + tp[1] * math.sin(tp[2] * t)
    s = t / tp[0]
    i = int(s)
    if i > tp.size - 3:
        i = tp.size - 3
    fr = min(s - i, 1.0)
    return tp[i + 1] + fr * (tp[i + 2] - tp[i + 1])


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _predictor_out(K, W, kx, xv, k):
    """Predictor output u_k of (P) at mesh index ``k`` (module docstring, "Predictor law"):
    Kp x_k (``K`` (1, n) = Kp, ``xv`` = x_k) plus the quadrature over the history ``kx``
    (column 0), with the implicit own term W[L, 0] u_k solved for exactly; N."""
    N = W.shape[0] - 1
    L = k if k < N else N
    acc = 0.0
    for i in range(K.shape[1]):
        acc += K[0, i] * xv[i]
    for i in range(1, L + 1):
        acc += W[L, i] * kx[k - i, 0]
    return acc / (1.0 - W[L, 0])


@numba.njit(cache=True, nogil=True, error_model="numpy")
def compiled_kernel(
    A, B, D, K, cs, ctl, W, tau, tkind, tpar, tm, idx_tau, ksplit, t_on, x0, fkind, fpar,
    spar, fstatic, limit, tol, maxit, x, dxl, dxr, um, kx, fm,
):  # fmt: skip
    """RK4 over the mesh ``tm`` (M,) for x' = A x + sum_c B[:, c] u_c(t - tau_c) + D f, eq. (3),
    with m input channels: B (n, m), K (m, n), tau (m,) (s); fills x (M, n), dxl, dxr
    (M - 1, n), um (M, m), kx (M, m) and fm (M, N) (see :func:`run_kernel`).

    Returns (n_valid, status, index of the offending mesh point); status 0 ok, 1 diverged,
    2 in-step fixed point not converged.

    ``idx_tau`` (m,) holds each channel's mesh index of its onset t = tau_c: steps
    j < idx_tau[c] see u_c = 0 along their whole delayed window, steps j >= idx_tau[c] see
    the delayed controller output of channel c (decided by index, not by comparing floats).
    idx_tau[c] = M for no delayed input on channel c (a tau = 0 linear channel is folded
    into A by the caller). ``kx`` receives the controller outputs at the mesh points. With
    m = 1 the loops below run the single-channel arithmetic in the same order.

    Written as one function with the right-hand side, the interpolants and the stage
    loop inline: each separate jitted helper and each array expression adds
    type-inference time to the first (uncached) compile. Three arguments may be None, and
    each None compiles a specialisation with the branches it turns off pruned:

    ``spar``: the parameters of a force of kind ``KIND_SURFACE`` (members wetted to the
    instantaneous surface, :func:`surface_force_eval`), None for the other kinds
    (:func:`force_eval` with ``fkind``, ``fpar``): the surface code is compiled only by
    the runs that use it.

    ``ctl`` (m, 6) (controller and actuator per channel, ``jacketctl.controllers``): the
    delayed scalar of channel c is the controller output u_c = K[c] x + a sat(cs[c] x / phi)
    (:func:`_ctl_out`; x may be the plant state augmented by the controller's), row c =
    [a, phi, umax, rate, kr, inst]: umax > 0 saturates the applied force at +-umax (N);
    rate > 0 makes a state the actuator force u_a with u_a' = clip(kr (u_d - u_a), +-rate)
    (a rate-limited actuator tracking the delayed command u_d, N/s, 1/s) and the plant sees
    u_a: the rate-limited channels' actuator states are the last states, in channel order
    (m = 1: the last state); inst = 1 applies u_c(t) undelayed (tau_c = 0 with a nonlinear
    law or limits). None: plain state feedback u = K x.

    ``W`` (the predictor law, module docstring; m = 1 only): None for the laws above, whose
    output is interpolated by Hermite cubics (K x and K x' at the mesh points). Otherwise the
    (N + 1, N + 1) weights of (P), ``K`` = Kp, and the mesh is uniform (tm[k] = k dt): the
    output u_k (the *u history*, in ``kx``) comes from the recursion (P), the delayed input
    from the cubic Lagrange interpolant of that history, stage 1 is recomputed every step
    (no FSAL: it reads the updated history), and the onset is not a mesh point: step
    ``ksplit`` (-1: none) is split at ``t_on`` into two RK4 sub-steps.
    """
    nu = K.shape[0]  # input channels
    # per-channel scratch as rows of one float and one int array (each numpy constructor
    # overload is a compile of its own)
    fw = np.zeros((8, nu))
    iw = np.zeros((6, nu), dtype=np.int64)
    umax = fw[0]
    rate = fw[1]
    kr = fw[2]
    sw = fw[3]
    ud = fw[4]  # delayed command per channel (after saturation)
    ua = fw[5]  # force acting on the structure per channel
    pkx = fw[6]  # provisional K x(t1), K x'(t1-) of the current step (tau_c < step)
    pkf = fw[7]
    inst = iw[0]  # 1: channel applies its output undelayed
    ast = iw[1]  # actuator state of a rate-limited channel
    onv = iw[2]  # 1: channel's delayed input switched on in this step
    ovv = iw[3]  # 1: channel's delayed arguments reach into this step
    ptr = iw[4]  # monotone pointers: past step of the delayed argument
    ptr0 = iw[5]
    m = tm.size
    n = x0.size
    # ctl = None (plain state feedback) compiles a specialisation with the controller
    # branches pruned: a faster first compile and a faster loop for the common case.
    if ctl is not None:
        nr = 0
        for c in range(nu):
            if ctl[c, 3] > 0.0:
                nr += 1
        r0 = n - nr
        for c in range(nu):
            umax[c] = ctl[c, 2]
            rate[c] = ctl[c, 3]
            kr[c] = ctl[c, 4]
            inst[c] = 1 if ctl[c, 5] != 0.0 else 0
            sw[c] = abs(ctl[c, 0])
            if rate[c] > 0.0:
                ast[c] = r0
                r0 += 1
    nf = fm.shape[1]
    kfl = np.zeros((m, nu))  # K x' at each step's left end (right limit)
    kfr = np.zeros((m, nu))  # K x' at each step's right end (left limit)
    ks = np.zeros((5, n))  # RK4 stages k1..k4, then x'(t1-) at the new point (zeroed: see st = 0)
    xs = np.empty(n)
    fb = np.empty(nf)
    if W is not None:
        dtp = tm[1] - tm[0]  # the predictor's uniform step
        xm = np.empty(n)  # state at a split step's onset t_on
        k0 = np.empty(n)  # x'(t0+) of the first part of a split step

    for i in range(n):
        x[0, i] = x0[i]
    if W is None:
        for c in range(nu):
            kx[0, c], acc = _ctl_out(K, cs, ctl, x0, x0, c)
    else:
        kx[0, 0] = _predictor_out(K, W, kx, x0, 0)

    for j in range(m - 1):
        t0 = tm[j]
        t1 = tm[j + 1]
        h = t1 - t0
        overlap = False
        if W is None:
            # k1 is x'(t0+) = the previous step's x'(t1-) (FSAL) except at t = 0 and at
            # every t = tau_c, where u_c(t - tau_c) switches on.
            first = 0 if j == 0 else 1
            for c in range(nu):
                onv[c] = 1 if j >= idx_tau[c] else 0
                if j == idx_tau[c]:
                    first = 0
                if tkind == 0:  # some delayed arguments fall inside this step
                    ov = onv[c] != 0 and t1 - tau[c] > t0
                else:  # t - tau(t) is increasing (rate bound < 1): its largest value is at t1
                    ov = onv[c] != 0 and t1 - _tau_eval(tkind, tpar, t1) > t0
                ovv[c] = 1 if ov else 0
                overlap = overlap or ov
            if first == 1:
                for i in range(n):
                    ks[0, i] = ks[4, i]
                for c in range(nu):
                    kfl[j, c] = kfr[j - 1, c]
            for c in range(nu):
                if ovv[c] != 0:
                    # Start the fixed point from the previous step's interpolant extrapolated.
                    hp = tm[j] - tm[j - 1]
                    sx = 1.0 + h / hp
                    s2 = sx * sx
                    s3 = s2 * sx
                    y0 = kx[j - 1, c]
                    y1 = kx[j, c]
                    d0 = kfl[j - 1, c]
                    d1 = kfr[j - 1, c]
                    pkx[c] = (2.0 * s3 - 3.0 * s2 + 1.0) * y0 + (3.0 * s2 - 2.0 * s3) * y1 + hp * (
                        (s3 - 2.0 * s2 + sx) * d0 + (s3 - s2) * d1
                    )
                    pkf[c] = (6.0 * s2 - 6.0 * sx) * (y0 - y1) / hp + (
                        3.0 * s2 - 4.0 * sx + 1.0) * d0 + (3.0 * s2 - 2.0 * sx) * d1
        else:
            on = j >= idx_tau[0]
            first = 0  # no FSAL: stage 1 reads the history, updated at t0
            split = j == ksplit
            a1 = t1 - tau[0] if tkind == 0 else t1 - _tau_eval(tkind, tpar, t1)
            # does this step read its own (not yet known) right-end output u_{j+1}?
            overlap = (on or split) and a1 / dtp > j + 1e-12
            if overlap:  # start from the cubic extrapolation of the history
                if j >= 3:
                    kx[j + 1, 0] = (4.0 * kx[j, 0] - 6.0 * kx[j - 1, 0] + 4.0 * kx[j - 2, 0]
                                    - kx[j - 3, 0])
                else:
                    kx[j + 1, 0] = kx[j, 0]
        for c in range(nu):
            ptr0[c] = ptr[c]
        it = 0
        sub = 0  # a split step's part (0, then 1); the fixed point repeats both
        while True:
            if W is None:
                for c in range(nu):
                    ptr[c] = ptr0[c]
                xa = x[j]
                ta = t0
                hs = h
                tend = t1
                last = True
            elif sub == 0:
                xa = x[j]
                ta = t0
                hs = h
                tend = t1
                onv[0] = 1 if on else 0
                last = not split
                if split:  # the predictor's onset step: off before t_on, on after
                    hs = t_on - t0
                    tend = t_on
                    onv[0] = 0
            else:
                ta = t_on
                hs = t1 - t_on
                tend = t1
                onv[0] = 1
                last = True
            for st in range(first, 5):  # first = 0 for the predictor (both parts)
                # stage state and time
                if st < 4:
                    cc = 0.0 if st == 0 else (0.5 if st < 3 else 1.0)
                    hc = hs * cc
                    for i in range(n):
                        xs[i] = xa[i] + hc * ks[st - 1, i]  # st = 0: hc = 0, ks[-1] finite
                else:
                    cc = 1.0
                    for i in range(n):
                        xs[i] = xa[i] + hs / 6.0 * (
                            ks[0, i] + 2.0 * ks[1, i] + 2.0 * ks[2, i] + ks[3, i]
                        )
                ts = tend if cc == 1.0 else ta + cc * hs
                for c in range(nu):
                    # delayed input: the controller output interpolated at ts - tau_c
                    udc = 0.0
                    if onv[c] != 0:
                        a = ts - tau[c] if tkind == 0 else ts - _tau_eval(tkind, tpar, ts)
                        if W is None:  # Hermite cubic of K x on the mesh
                            if ovv[c] != 0 and a >= t0:
                                hp = h
                                y0 = kx[j, c]
                                d0 = kfl[j, c]
                                y1 = pkx[c]
                                d1 = pkf[c]
                                sa = (a - t0) / h
                            else:
                                p = ptr[c]
                                while p < j - 1 and a > tm[p + 1]:
                                    p += 1
                                ptr[c] = p
                                hp = tm[p + 1] - tm[p]
                                y0 = kx[p, c]
                                d0 = kfl[p, c]
                                y1 = kx[p + 1, c]
                                d1 = kfr[p, c]
                                sa = (a - tm[p]) / hp
                            s2 = sa * sa
                            s3 = s2 * sa
                            udc = (
                                (2.0 * s3 - 3.0 * s2 + 1.0) * y0 + (3.0 * s2 - 2.0 * s3) * y1
                                + hp * ((s3 - 2.0 * s2 + sa) * d0 + (s3 - s2) * d1)
                            )
                        else:  # cubic Lagrange of the u history: 4 nodes around the
                            # point, shifted back so as to use only known values
                            rk = a / dtp  # mesh coordinate of the delayed argument
                            if rk < 0.0:  # rounding at the onset sub-step's left end
                                rk = 0.0
                            kmax = j if rk <= j + 1e-12 else j + 1
                            if kmax <= 0:
                                udc = kx[0, 0]
                            else:
                                p = min(max(int(math.floor(rk)), 0), kmax - 1)
                                lo = max(min(p - 1, kmax - 3), 0)
                                hi = min(lo + 3, kmax)
                                for i in range(lo, hi + 1):
                                    w = 1.0
                                    for q in range(lo, hi + 1):
                                        if q != i:
                                            w *= (rk - q) / (i - q)
                                    udc += w * kx[i, 0]
                    ud[c] = udc
                    ua[c] = udc  # force acting on the structure
                    if ctl is not None:  # limits (pruned for plain state feedback)
                        if W is None:
                            if inst[c] != 0:  # undelayed output (tau_c = 0, nonlinear law
                                # or limits)
                                udc, acc = _ctl_out(K, cs, ctl, xs, xs, c)
                        if umax[c] > 0.0:  # force saturation
                            udc = min(max(udc, -umax[c]), umax[c])
                        ud[c] = udc
                        ua[c] = udc
                        if rate[c] > 0.0:  # rate-limited actuator: its force is a state
                            ua[c] = xs[ast[c]]
                # external force: a time-only force is the same at stages 2 and 3 and
                # at stage 4 and the end point
                if not (fstatic and (st == 2 or st == 4)):
                    if spar is None:
                        force_eval(fkind, fpar, xs, ts, fb)
                    else:  # members wetted to the instantaneous surface
                        surface_force_eval(spar, xs, ts, fb)
                # right-hand side, eq. (3)
                for i in range(n):
                    r = B[i, 0] * ua[0]
                    for c in range(1, nu):
                        r += B[i, c] * ua[c]
                    for q in range(n):
                        r += A[i, q] * xs[q]
                    for q in range(nf):
                        r += D[i, q] * fb[q]
                    ks[st, i] = r
                if ctl is not None:
                    for c in range(nu):
                        if rate[c] > 0.0:
                            ks[st, ast[c]] = min(max(kr[c] * (ud[c] - ua[c]), -rate[c]),
                                                 rate[c])
                if st == 0 and sub == 0:
                    for c in range(nu):
                        if W is None:
                            acc, kfl[j, c] = _ctl_out(K, cs, ctl, x[j], ks[0], c)
                        um[j, c] = ua[c]
                    for i in range(nf):
                        fm[j, i] = fb[i]
                if st == 4 and last:
                    for c in range(nu):
                        um[j + 1, c] = ua[c]
            if W is not None:
                if not last:  # the end of a split step's first part starts the second
                    for i in range(n):
                        k0[i] = ks[0, i]
                        xm[i] = xs[i]
                    xa = xm
                    sub = 1
                    continue
                sub = 0
            if not overlap:
                break
            # fixed point on this step's own right-end values (every overlapping channel)
            if W is None:
                scale = 1e-300
                err = 0.0
                for c in range(nu):
                    if ovv[c] != 0:
                        nkx, nkf = _ctl_out(K, cs, ctl, xs, ks[4], c)
                        scale += sw[c]
                        for i in range(n):
                            scale += abs(K[c, i]) * (abs(xs[i]) + h * abs(ks[4, i]))
                        err += abs(nkx - pkx[c]) + h * abs(nkf - pkf[c])
                        pkx[c] = nkx
                        pkf[c] = nkf
            else:
                nkx = _predictor_out(K, W, kx, xs, j + 1)
                scale = 1e-300 + abs(nkx)
                for i in range(n):
                    scale += abs(K[0, i] * xs[i])
                err = abs(nkx - kx[j + 1, 0])
                kx[j + 1, 0] = nkx
            it += 1
            if err <= tol * scale:
                break
            if it >= maxit:
                return j + 1, 2, j

        if W is not None:
            if split:  # x'(t0+) is the first part's
                for i in range(n):
                    ks[0, i] = k0[i]
        big = 0.0
        finite = True
        for i in range(n):
            v = xs[i]
            x[j + 1, i] = v
            dxl[j, i] = ks[0, i]
            dxr[j, i] = ks[4, i]
            av = abs(v)
            if not (av < np.inf):  # catches inf and nan
                finite = False
            elif av > big:
                big = av
        if W is None:
            for c in range(nu):
                kx[j + 1, c], kfr[j, c] = _ctl_out(K, cs, ctl, xs, ks[4], c)
        else:
            kx[j + 1, 0] = _predictor_out(K, W, kx, xs, j + 1)
        for i in range(nf):
            fm[j + 1, i] = fb[i]
        if not finite:
            return j + 1, 1, j + 1
        if big > limit:
            return j + 2, 1, j + 1
    return m, 0, m


# --------------------------------------------------------------------------- mesh
def auto_step(A, B, K, dt: float = DEFAULT_DT) -> tuple[float, str | None]:
    """The step bound (s) for ``dt`` (default :data:`DEFAULT_DT`) capped by the system.

    Over the eigenvalues lambda (1/s) of A (the plant before the delayed control acts) and
    of A + B K (the delay-free loop): stability of classical RK4,
    |lambda| h <= STEP_SAFETY * RK4_STABLE_RADIUS, and accuracy, STEPS_PER_PERIOD steps per
    period 2 pi / |Im lambda| of the fastest oscillatory mode. Never larger than ``dt``, so
    a system slow enough for ``dt`` (the paper model: |lambda| <= 17.1 1/s, 10.9 rad/s) keeps
    it exactly. Returns (step, why it is capped or None). A (n, n), B (n,) and K (n,), or
    B (n, m) and K (m, n) for m inputs.
    """
    A = np.asarray(A, dtype=float)
    B = np.asarray(B, dtype=float)
    K = np.asarray(K, dtype=float)
    with np.errstate(over="ignore", invalid="ignore"):
        BK = (B @ K if B.ndim == 2 and B.shape[1] > 1
              else np.outer(B.reshape(-1), K.reshape(-1)))
        ev = np.concatenate([np.linalg.eigvals(A), np.linalg.eigvals(A + BK)])
    ev = ev[np.isfinite(ev)]
    rho = float(np.max(np.abs(ev), initial=0.0))
    w = float(np.max(np.abs(ev.imag), initial=0.0))
    h_stab = STEP_SAFETY * RK4_STABLE_RADIUS / rho if rho > 0 else math.inf
    h_acc = 2.0 * math.pi / (STEPS_PER_PERIOD * w) if w > 0 else math.inf
    h = min(dt, h_stab, h_acc)
    if h == dt:
        return dt, None
    if h_stab <= h_acc:
        why = (f"RK4 stability: |lambda| h <= {STEP_SAFETY * RK4_STABLE_RADIUS:g} for the "
               f"fastest eigenvalue of A and A + B K, |lambda| = {rho:.4g} 1/s")
    else:
        why = (f"accuracy: {STEPS_PER_PERIOD} steps per period of the fastest oscillatory "
               f"mode of A and A + B K, {w:.4g} rad/s")
    return h, f"automatic step {h:.4g} s (the default {dt:g} s capped by {why})"


def check_steps(duration: float, dt: float, what: str = "simulate", step: str = "step") -> int:
    """Number of mesh steps of a run of ``duration`` s with step bound ``dt`` s; ValueError
    (naming :data:`MAX_STEPS`) above the limit, before anything is allocated."""
    n = math.ceil(duration / dt * (1.0 - 1e-12))
    if not n <= MAX_STEPS:
        raise ValueError(
            f"{what}: duration {duration:g} s with {step} {dt:g} s needs {float(n):.3g} steps, "
            f"above the limit of {MAX_STEPS:.0e} steps per run (memory): shorten the duration "
            f"or give a larger {'dt' if step == 'step' else step}")
    return max(1, n)


def delay_breakpoints(taus) -> np.ndarray:
    """The sorted instants (s) where the solution of eq. (3) may lose smoothness up to the
    4th derivative: {sum_i k_i tau_i : k_i >= 0, 1 <= sum_i k_i <= 4} over the distinct
    positive delays tau_i (s) of the input channels (u_i jumps at tau_i, and a jump of
    x^(q) at t propagates to x^(q+1) at t + tau_i on every channel). One delay tau gives
    tau, 2 tau, 3 tau, 4 tau (computed as k * tau); at most C(d + 4, 4) - 1 points for d
    distinct delays."""
    d = np.unique(np.asarray(taus, dtype=float).reshape(-1))
    d = d[d > 0.0]
    if d.size == 1:
        return np.array([k * d[0] for k in range(1, 5)])
    pts = [0.0]
    sums = {(): 0.0}
    for _level in range(4):  # sums of one more delay, each multiset once
        nxt = {}
        for key, v in sums.items():
            lo = key[-1] if key else 0
            for i in range(lo, d.size):
                nxt[key + (i,)] = v + d[i]
        pts.extend(nxt.values())
        sums = nxt
    return np.unique(np.array(pts[1:]))


def _mesh(duration: float, dt: float, tau) -> tuple[np.ndarray, np.ndarray | int]:
    """Mesh times (M,) and the index of t = tau in it (M when tau is not reached); ``tau`` a
    float, or (m,) delays of the input channels: then the index per channel (m,) (int64,
    0 for a zero delay) and every channel's breakpoints (:func:`delay_breakpoints`)."""
    n_steps = max(1, math.ceil(duration / dt * (1.0 - 1e-12)))
    h = duration / n_steps
    grid = np.arange(n_steps + 1) * h
    grid[-1] = duration
    lim = duration - 1e-9 * h
    if np.ndim(tau) == 0:
        bps = np.array([k * tau for k in range(1, 5) if tau > 0.0 and k * tau < lim])
    else:
        bps = delay_breakpoints(tau)
        bps = bps[bps < lim]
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
    if np.ndim(tau) != 0:
        idx = np.array([0 if t == 0.0 else (int(np.searchsorted(tm, t)) if t < lim else tm.size)
                        for t in tau], dtype=np.int64)
    elif tau == 0.0:
        idx = 0
    elif bps.size:
        idx = int(np.searchsorted(tm, bps[0]))
    else:
        idx = tm.size  # the delayed force never starts within the run
    return tm, idx


def _mesh_tv(duration: float, dt: float, chain: np.ndarray, kinks: np.ndarray
             ) -> tuple[np.ndarray, int]:
    """Mesh for a time-varying delay: the uniform grid plus the start-up chain ``chain``
    (t_1 < t_2 < ..., s; :meth:`DelayProfile.breakpoints`) and the profile's kinks ``kinks``
    (s). Grid points and kinks within ``_DROP_FRACTION * h`` of a kept breakpoint are
    dropped. Returns the mesh and the index of t_1 (m when the run ends before it)."""
    n_steps = max(1, math.ceil(duration / dt * (1.0 - 1e-12)))
    h = duration / n_steps
    grid = np.arange(n_steps + 1) * h
    grid[-1] = duration
    lim = duration - 1e-9 * h
    chain = chain[(chain > 0) & (chain < lim)]
    kinks = kinks[(kinks > 0) & (kinks < lim)]
    if kinks.size and h < 0.5 * float(np.min(np.diff(kinks), initial=np.inf)):
        if chain.size:  # a kink next to a start-up breakpoint is dropped
            j = np.clip(np.searchsorted(chain, kinks), 1, chain.size) - 1
            j2 = np.clip(j + 1, 0, chain.size - 1)
            dk = np.minimum(np.abs(kinks - chain[j]), np.abs(kinks - chain[j2]))
            kinks = kinks[dk >= _DROP_FRACTION * h]
        bps = np.unique(np.concatenate((chain, kinks)))
    else:
        bps = chain
    if bps.size:
        keep = np.ones(grid.size, dtype=bool)
        if n_steps >= 2:
            j = np.clip(np.searchsorted(bps, grid), 1, bps.size) - 1
            j2 = np.clip(j + 1, 0, bps.size - 1)
            dg = np.minimum(np.abs(grid - bps[j]), np.abs(grid - bps[j2]))
            keep[1:-1] = dg[1:-1] >= _DROP_FRACTION * h
        kept = grid[keep]
        tm = np.insert(kept, np.searchsorted(kept, bps), bps)
        tm = tm[np.concatenate(([True], np.diff(tm) > 0))]
    else:
        tm = grid
    idx = int(np.searchsorted(tm, chain[0])) if chain.size else tm.size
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
        (right limit: 0 before tau, K x0 at t = tau); (m, n_u) with n_u > 1 input
        channels, column c the force u_c(t - tau_c) of channel c
    f : (m, N) external force f(x, t) at the mesh times (units of f in eq. (3))
    tau : delay, s;  dt : step bound used, s;  duration : requested length, s
    diverged : whether the run stopped early;  diverged_at : time it stopped, s
    wall_s : wall time of the run, s
    dx_left, dx_right : (m - 1, n) x' at each step's left end (right limit) and
        right end (left limit): with ``x`` they define the Hermite interpolant.
    gain : (n,) the feedback gain K: the applied force is u(t) = K x(t - tau) for
        t >= tau and 0 before; (n_u, n) with n_u > 1 input channels.
    profile : the time-varying delay (:class:`~.delay_profiles.DelayProfile`) or None
        for a constant one; with a profile ``tau`` is its upper bound (s) and u(t) =
        K x(t - tau(t)) from the start-up instant t* (t* = tau(t*)) on, 0 before.
    grid_step : the uniform grid step h = duration / ceil(duration / dt) <= dt, s (h =
        duration when dt > duration); None if unknown
    fixed_point_halvings : how many times ``dt`` was halved because the in-step fixed
        point (tau shorter than the step) did not converge (``dt`` is the halved bound)
    output : (m,) controller output at the mesh points, N, for the predictor law (its u
        history, eq. (P) of the module docstring; ``gain`` is then zero); None for the laws
        whose output is K x (+ a switching term)
    taus : (n_u,) the delay of each input channel, s (u_c(t) = K[c] x(t - tau_c)); with
        n_u > 1 channels ``tau`` is the largest of them. None for one channel (``tau``).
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
    gain: np.ndarray = field(repr=False)
    profile: DelayProfile | None = None
    grid_step: float | None = None
    fixed_point_halvings: int = 0
    output: np.ndarray | None = field(default=None, repr=False)
    taus: np.ndarray | None = None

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


def check_system(A, B, D) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Validated, contiguous float copies of the plant of eq. (3): A (n, n), B (n,), D (n, N).

    B may be given as (n,) or (n, 1) (per N), returned (n,); or (n, m) for m > 1 input
    channels, returned (n, m). D's N >= 1 columns are the force inputs.
    ValueError (one line naming the argument) on a wrong shape or non-finite entries.
    """
    A = _as_matrix("A", A)
    if A.ndim != 2 or A.shape[0] != A.shape[1] or A.shape[0] == 0:
        raise ValueError(f"A: expected a square (n, n) matrix, got shape {A.shape}")
    n = A.shape[0]
    B = _as_matrix("B", B)
    if B.ndim != 2 or B.shape[0] != n or B.shape[1] == 0:
        if B.shape != (n,):
            raise ValueError(f"B: expected shape ({n},) or ({n}, m), got {B.shape}")
    if B.ndim == 2 and B.shape[1] == 1:
        B = np.ascontiguousarray(B.reshape(n))
    D = _as_matrix("D", D)
    if D.ndim != 2 or D.shape[0] != n or D.shape[1] == 0:
        raise ValueError(f"D: expected shape ({n}, N) with N >= 1, got {D.shape}")
    return A, B, D


def _check_gain(K, n: int, m: int = 1) -> np.ndarray:
    K = _as_matrix("K", K)
    if m == 1:
        if K.shape not in ((n,), (1, n)):
            raise ValueError(f"K: expected shape ({n},) or (1, {n}), got {K.shape}")
        return np.ascontiguousarray(K.reshape(n))
    if K.shape != (m, n):
        raise ValueError(f"K: expected shape ({m}, {n}) for {m} input channels, got {K.shape}")
    return K


def check_tau(tau, m: int = 1) -> float | DelayProfile | np.ndarray:
    """A constant delay (s, float >= 0) or a time-varying :class:`DelayProfile` (a constant
    profile becomes its float, so the constant path is used). ValueError otherwise.

    With m > 1 input channels ``tau`` may also be a sequence of m delays (s, >= 0), one per
    channel, returned as an (m,) array; a float or a profile is the common delay of every
    channel. For m = 1 a one-element sequence is its float.
    """
    if isinstance(tau, DelayProfile):
        return float(tau.params[0]) if tau.is_constant else tau
    if not isinstance(tau, str) and np.ndim(tau) == 1:
        try:
            v = np.array(tau, dtype=float)
        except (TypeError, ValueError):
            raise ValueError(f"tau: expected numbers, got {tau!r}") from None
        if v.size != m:
            raise ValueError(f"tau: expected a number or {m} delays (one per input "
                             f"channel), got {v.size}")
        if not np.all(np.isfinite(v) & (v >= 0.0)):
            raise ValueError(f"tau: delays must be finite numbers >= 0 s, got {tau!r}")
        return float(v[0]) if m == 1 else v
    try:
        t = float(tau)
    except (TypeError, ValueError):
        raise ValueError(f"tau: expected a number, got {tau!r}") from None
    if not (math.isfinite(t) and t >= 0.0):
        raise ValueError(f"tau: must be a finite number >= 0 s, got {tau!r}")
    return t


def check_common(n: int, n_modes: int, duration, x0, force, dt
                 ) -> tuple[float, np.ndarray, ForceModel, float]:
    """(duration, x0, force, dt) validated for an n-state run with ``n_modes`` force inputs.

    duration > 0 s; x0 (n,) (None: zeros); force a ForceModel, a spec string (``parse_force``)
    or None (no force); dt > 0 s (None: :data:`DEFAULT_DT`). ValueError otherwise, also when
    the force cannot be evaluated over the run (``ForceModel.check_run``: a sea's trough at
    the seabed or crest above the mode shapes, with ``kinematics_above_swl``).
    """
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
    # the predictor's uniform mesh may end up to one step past duration
    force.check_run(duration + dt)
    return duration, x0, force, dt


#: ``ctl`` of plain state feedback: no switching term, no actuator limits (see compiled_kernel).
_CTL_LINEAR = np.array([0.0, 1.0, 0.0, 0.0, 0.0, 0.0])
_NO_TPAR = np.zeros(1)  # delay-profile parameters of a constant delay (unused)
_NO_SPLIT = np.int64(-1)  # no split onset step (the Hermite laws put the onset on the mesh)


def _onset(t_on: float, step: float, m: int) -> tuple[int, int]:
    """(k_on, k_split) of the predictor's uniform mesh t_k = k step (m points) for the onset
    t_on (s): steps k >= k_on see the delayed input; step k_split (-1: none) holds t_on
    strictly inside and is split there. An onset within 1e-9 steps of a mesh point is on it."""
    if not t_on < step * m:  # never within the run (also t_on = inf)
        return m, -1
    r = t_on / step
    if t_on == 0.0:
        return 0, -1
    if abs(r - round(r)) <= 1e-9 * max(1.0, r):
        return int(round(r)), -1
    k = int(math.floor(r))
    return k + 1, k


def run_kernel(A, B, D, K, tau, duration, x0, force, dt, cs=None, ctl=None, weights=None
               ) -> SimulationResult:
    """One run of :func:`compiled_kernel` on validated input (:func:`check_system`,
    :func:`check_tau`, :func:`check_common`); the drivers of :func:`simulate` and of the
    controllers (``jacketctl.controllers``).

    A (n, n), B (n,), D (n, N): the plant, eq. (3) (possibly augmented by controller and
    actuator states, the plant's first); K (n,): the gain of the controller output (N per
    unit state); tau: a float (s) or a non-constant :class:`DelayProfile`; duration, s;
    x0 (n,); force: a ForceModel; dt: step bound, s.

    cs (n,), ctl (6,): the controller's switching term and the actuator limits (layout in
    :func:`compiled_kernel`), default plain state feedback u = K x.

    Several input channels: B (n, m), K (m, n), tau a float or profile (common) or (m,)
    delays (one per channel), cs (m, n), ctl (m, 6) (or (6,): the same for every channel).
    A zero-delay linear channel is folded into A (A + B_c K[c]).

    weights (N + 1, N + 1): the predictor law instead (module docstring, "Predictor law"):
    K is then Kp = K e^{A h}, ``dt`` is the predictor's step (exactly; the mesh is t_k = k dt
    up to the first point >= duration, no breakpoints, no step halving: RuntimeError when
    the in-step fixed point does not converge), and the result's ``output`` holds the u
    history and its ``gain`` is zero.
    """
    start = time.perf_counter()
    setup = _setup_run(A, B, D, K, tau, duration, x0, force, dt, cs, ctl, weights)
    h_bound = dt
    for halvings in range(_MAX_HALVINGS + 1):  # noqa: B007 - reported in the result
        run = _prepare_attempt(setup, h_bound)
        out = _launch(run)
        if out[1] != _STATUS_NOT_CONVERGED:
            break
        h_bound = _halved(setup, h_bound)
    else:
        raise RuntimeError(
            f"simulate: in-step fixed point did not converge for tau = "
            f"{_tau_text(setup)} s even with dt = {h_bound * 2:g} s"
        )
    return _result(setup, run, out, halvings, start)


class _Setup:
    """Everything of one run that does not depend on the step bound (validated input in,
    kernel arguments out): built once per run, in the caller's thread."""

    __slots__ = ("A_run", "B", "D", "K", "cs", "ctl_arg", "W", "tau", "tkind", "tpar",
                 "x0", "fkind", "fpar", "spar", "fstatic", "limit", "profile", "pred",
                 "direct", "chain", "kinks", "duration", "dt", "n", "nf",
                 "nu", "B2", "K2", "taus", "fold")


class _Attempt:
    """One kernel call's arguments (mesh and output buffers for one step bound)."""

    __slots__ = ("h_bound", "tm", "m", "args")


def force_constants(force: ForceModel) -> tuple[np.ndarray, float]:
    """(parameters packed for the kernel, ``force.magnitude()``) of a validated force: the
    per-force constants of a run, computed once per distinct force by :func:`simulate_batch`
    (the same values :func:`run_kernel` computes per run)."""
    return np.ascontiguousarray(force.params(), dtype=float), force.magnitude()


def _setup_run(A, B, D, K, tau, duration, x0, force, dt, cs, ctl, weights,
               consts: tuple[np.ndarray, float] | None = None) -> _Setup:
    s = _Setup()
    profile = tau if isinstance(tau, DelayProfile) else None
    pred = weights is not None
    check_steps(duration, dt)
    chain = kinks = None
    if profile is not None:
        if profile.kind == "random":  # its knots are generated (and stored) for the run
            check_steps(duration, float(profile.params[4]), "tau profile", "knot spacing")
        # the predictor's uniform mesh may end up to one step past duration
        tkind, tpar = profile.pack(duration + dt if pred else duration)
        tkind = np.int64(tkind)
        chain = profile.breakpoints(duration)
        kinks = profile.knot_times(duration)
        if not float(profile.value(0.0, duration)) > 0.0:
            raise ValueError("tau profile: tau(0) must be > 0 s")
        tau = profile.tau_max
    else:
        tkind, tpar = np.int64(0), _NO_TPAR
    n, nf = D.shape
    nu = 1 if B.ndim == 1 else B.shape[1]  # input channels
    if pred and nu > 1:
        raise ValueError("predictor: one input channel only")
    if profile is not None or np.ndim(tau) == 0:
        taus = np.full(nu, float(tau))
    else:
        taus = np.array(tau, dtype=float)
    fpar, magnitude = force_constants(force) if consts is None else consts
    limit = _DIVERGENCE_FACTOR * max(float(np.max(np.abs(x0))), magnitude, 1.0)
    # the surface kind runs its own function (a kernel specialisation of its own)
    spar = fpar if force.KIND == KIND_SURFACE else None
    ctl = _CTL_LINEAR if ctl is None else np.array(ctl, dtype=float)
    ctl = np.ascontiguousarray(np.broadcast_to(ctl, (nu, 6)), dtype=float).copy()
    cs = np.zeros((nu, n)) if cs is None else np.ascontiguousarray(
        np.asarray(cs, dtype=float).reshape(nu, n))
    W = np.ascontiguousarray(weights, dtype=float) if pred else None
    lin = (ctl[:, 0] == 0.0) & (ctl[:, 2] == 0.0) & (ctl[:, 3] == 0.0)
    zero = taus == 0.0
    fold = zero & lin & (not pred)
    direct = bool(fold[0]) if nu == 1 else bool(np.any(fold))
    # tau = 0 with a nonlinear law or limits: the kernel applies u_c(t) undelayed (the
    # predictor's tau = 0 is its recursion with the current output, never undelayed K x).
    ctl[:, 5] = np.where(zero & ~lin & (not pred), 1.0, 0.0)
    # runs the ctl = None specialisation
    plain = bool(np.all(lin) and np.all(ctl[:, 5] == 0.0) and np.all(ctl[:, 4] == 0.0))
    K2 = K.reshape(nu, n)
    # tau = 0: u(t) = K x(t) is the ODE with A + B K (no delayed input in the kernel); with
    # several channels the zero-delay linear ones are folded in.
    with np.errstate(over="ignore", invalid="ignore"):  # a huge K just diverges
        if not direct:
            s.A_run = A
        elif nu == 1:
            s.A_run = np.ascontiguousarray(A + np.outer(B, K))
        else:  # one outer product per channel, in channel order (an idle column adds 0)
            s.A_run = A
            for c in np.flatnonzero(fold):
                s.A_run = s.A_run + np.outer(B[:, c], K2[c])
            s.A_run = np.ascontiguousarray(s.A_run)
    s.nu, s.B2, s.K2, s.taus, s.fold = nu, B.reshape(n, nu), K2, taus, fold
    s.B, s.D, s.K, s.cs, s.ctl_arg, s.W = B, D, K, cs, None if plain else ctl, W
    s.tau, s.tkind, s.tpar, s.x0 = tau, tkind, tpar, x0
    s.fkind, s.fpar, s.spar = np.int64(force.KIND), fpar, spar
    s.fstatic, s.limit = not force.DEPENDS_ON_STATE, limit
    s.profile, s.pred, s.direct, s.chain, s.kinks = profile, pred, direct, chain, kinks
    s.duration, s.dt, s.n, s.nf = duration, dt, n, nf
    return s


def _prepare_attempt(s: _Setup, h_bound: float) -> _Attempt:
    """Mesh and output buffers for one kernel call with step bound ``h_bound``."""
    duration, dt, tau = s.duration, s.dt, s.tau
    ksplit, t_on = _NO_SPLIT, 0.0
    if s.pred:
        m = check_steps(duration, dt) + 1
        tm = np.arange(m) * dt
        chain = s.chain
        t_on = tau if s.profile is None else (float(chain[0]) if chain.size else math.inf)
        idx, k = _onset(t_on, dt, m)
        ksplit = np.int64(k)
    elif s.profile is None:
        tm, idx = _mesh(duration, h_bound, tau if s.nu == 1 else s.taus)
    else:
        tm, idx = _mesh_tv(duration, h_bound, s.chain, s.kinks)
    m = tm.size
    idx = np.array(np.broadcast_to(idx, (s.nu,)), dtype=np.int64)
    if not s.pred:
        idx[s.taus == 0.0] = m  # no delayed input: folded or applied undelayed (inst)
    n, nf = s.n, s.nf
    a = _Attempt()
    a.h_bound, a.tm, a.m = h_bound, tm, m
    a.args = (
        s.A_run, s.B2, s.D, s.K2, s.cs, s.ctl_arg, s.W, s.taus, s.tkind, s.tpar, tm,
        idx, ksplit, t_on, s.x0,
        s.fkind, s.fpar, s.spar, s.fstatic, s.limit,
        _FIXED_POINT_TOL, np.int64(_FIXED_POINT_MAXIT),
        np.empty((m, n)), np.empty((m - 1, n)), np.empty((m - 1, n)), np.empty((m, s.nu)),
        np.zeros((m, s.nu)), np.empty((m, nf)),
    )  # fmt: skip
    return a


def _launch(a: _Attempt):
    """The kernel call alone (releases the GIL): (n_valid, status, bad)."""
    return compiled_kernel(*a.args)


def _tau_text(s: _Setup) -> str:
    if s.profile:
        return s.profile.spec
    return f"{s.tau:g}" if np.ndim(s.tau) == 0 else ",".join(f"{t:g}" for t in s.tau)


def _halved(s: _Setup, h_bound: float) -> float:
    """The next step bound after a non-converged in-step fixed point (or the error)."""
    if s.pred:  # the weights belong to the step: no halving
        raise RuntimeError(f"predictor: in-step fixed point did not converge (tau = "
                           f"{_tau_text(s)} s < step {s.dt:g} s)")
    # The in-step fixed point (tau < h) did not contract: halve the step.
    h_bound *= 0.5
    try:
        check_steps(s.duration, h_bound)
    except ValueError as e:
        raise RuntimeError(f"simulate: in-step fixed point did not converge; halving "
                           f"the step further: {e}") from None
    return h_bound


def _result(s: _Setup, a: _Attempt, out, halvings: int, start: float, extra_s: float = 0.0
            ) -> SimulationResult:
    """The result of a finished kernel call; ``wall_s`` = now - ``start`` + ``extra_s``."""
    n_valid, status, bad = out
    tm, m, h_bound, K = a.tm, a.m, a.h_bound, s.K
    x, dxl, dxr, um, kx, fm = a.args[-6:]
    if s.nu == 1:
        um, kx = um.reshape(m), kx.reshape(m)
    if s.direct:
        with np.errstate(over="ignore", invalid="ignore"):  # a diverged run's last point
            if s.nu == 1:
                um = x @ K  # the applied force is the undelayed K x
            else:
                for c in np.flatnonzero(s.fold):  # as the one-channel x @ K, per column
                    um[:, c] = x @ np.ascontiguousarray(s.K2[c])
    diverged = status == _STATUS_DIVERGED
    k = n_valid  # points kept: all finite ones (a too-large finite point is kept)
    at = float(tm[bad]) if diverged else None
    if k < m:  # keep only what was computed (copies, so the big buffers can go)
        tm, x, um, fm = tm[:k].copy(), x[:k].copy(), um[:k].copy(), fm[:k].copy()
        kx = kx[:k].copy()
        dxl, dxr = dxl[: max(k - 1, 0)].copy(), dxr[: max(k - 1, 0)].copy()
    pred, dt = s.pred, s.dt
    a.args = None  # the buffers now belong to the result only
    return SimulationResult(
        t=tm,
        x=x,
        u=um,
        f=fm,
        tau=s.tau if s.nu == 1 else float(np.max(s.taus)),
        dt=h_bound,
        duration=s.duration,
        diverged=diverged,
        diverged_at=at,
        wall_s=time.perf_counter() - start + extra_s,
        dx_left=dxl,
        dx_right=dxr,
        gain=np.zeros(s.n) if pred else K.copy(),
        profile=s.profile,
        grid_step=dt if pred else s.duration / check_steps(s.duration, h_bound),
        fixed_point_halvings=halvings,
        output=kx if pred else None,
        taus=None if s.nu == 1 else s.taus.copy(),
    )


def simulate(
    A,
    B,
    D,
    K,
    tau: float | DelayProfile,
    *,
    duration: float,
    x0=None,
    force: ForceModel | str | None = None,
    dt: float | None = None,
) -> SimulationResult:
    """Simulate x' = A x + B u(t - tau) + D f(x, t), u = K x, u = 0 before t = 0 (eq. (3)).

    With a time-varying delay (``tau`` a :class:`~.delay_profiles.DelayProfile`) the
    input is u(t - tau(t)) (module docstring, "Time-varying delay").

    Parameters
    ----------
    A : (n, n) state matrix, 1/s and 1/s^2 entries (eq. (4))
    B : (n,) or (n, 1) input vector (per N), or (n, m) for m input channels (actuators)
    D : (n, N) force input matrix
    K : (n,) or (1, n) state-feedback gain, u = K x (N per unit state); (m, n) for m
        channels, u_c(t) = K[c] x(t - tau_c)
    tau : actuator delay, s (>= 0; 0 gives the ODE with A + B K), or a DelayProfile
        (constant: the same run as the float; sinusoidal / random: tau(t), rate bound < 1);
        for m channels also (m,) delays, one per channel (every channel's breakpoints,
        :func:`delay_breakpoints`, on the mesh; a float or a profile is common)
    duration : length of the run, s (> 0)
    x0 : (n,) initial state (default 0)
    force : a :class:`~jacketctl.model.forces.ForceModel`, a spec string
        (``parse_force``) or None (no force)
    dt : step bound, s (default :data:`DEFAULT_DT`)

    Returns a :class:`SimulationResult`. Invalid input raises ``ValueError``.
    """
    A, B, D = check_system(A, B, D)
    n = A.shape[0]
    nu = 1 if B.ndim == 1 else B.shape[1]
    K = _check_gain(K, n, nu)
    tau = check_tau(tau, nu)
    duration, x0, force, dt = check_common(n, D.shape[1], duration, x0, force, dt)
    return run_kernel(A, B, D, K, tau, duration, x0, force, dt)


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
    """Run :func:`simulate` for each ``(K, tau)`` in ``cases`` on a thread pool
    (``tau`` a float, s, or a :class:`~.delay_profiles.DelayProfile`; with B (n, m), K is
    (m, n) and ``tau`` may be m delays, one per channel).

    The compiled kernel releases the GIL, so cases run in parallel on
    ``n_jobs`` threads (-1: all cores). Results are in the order of ``cases`` and
    bit-identical to serial runs (each case is independent and deterministic).

    Only the kernel calls run on the threads: the per-run Python work (validation, the
    force's packed parameters and magnitude, once for the batch, the mesh and the output
    buffers) is done in the calling thread, each case's just before it is queued, so it
    overlaps with the kernels already running instead of holding the GIL against them;
    each result is completed (trimmed, wrapped) in the calling thread as well. A case whose
    in-step fixed point does not converge at ``dt`` is re-run alone, as :func:`simulate`
    runs it (step halving). ``wall_s`` of a result: its preparation, kernel and completion
    times (not the time spent queued).
    """
    A, B, D = check_system(A, B, D)
    n = A.shape[0]
    duration, x0, force, dt = check_common(n, D.shape[1], duration, x0, force, dt)
    checked = []
    for i, case in enumerate(cases):
        try:
            K, tau = case
        except (TypeError, ValueError):
            raise ValueError(f"cases[{i}]: expected a (K, tau) pair") from None
        nu = 1 if B.ndim == 1 else B.shape[1]
        checked.append((_check_gain(K, n, nu), check_tau(tau, nu)))
    if isinstance(n_jobs, bool) or not isinstance(n_jobs, (int, np.integer)) or n_jobs == 0:
        raise ValueError(f"n_jobs: expected a nonzero integer, got {n_jobs!r}")
    if not checked:
        return []

    def whole(c):  # one case exactly as simulate runs it
        return run_kernel(A, B, D, c[0], c[1], duration, x0, force, dt)

    workers = (os.cpu_count() or 1) if n_jobs < 0 else max(1, int(n_jobs))
    workers = min(workers, len(checked))
    out = []
    if not compiled_kernel.signatures:  # compile (or load the cache) once, before the threads
        out.append(whole(checked[0]))
    rest = checked[len(out):]
    if workers == 1 or not rest:
        out.extend(whole(c) for c in rest)
        return out
    consts = force_constants(force)  # the same for every case: once
    with ThreadPoolExecutor(max_workers=workers) as pool:
        pending = []
        for K, tau in rest:
            t0 = time.perf_counter()
            setup = _setup_run(A, B, D, K, tau, duration, x0, force, dt, None, None, None,
                               consts)
            run = _prepare_attempt(setup, dt)
            pending.append((setup, run, time.perf_counter() - t0,
                            pool.submit(_timed_launch, run)))
        for i, (setup, run, prep_s, fut) in enumerate(pending):
            res, kernel_s = fut.result()
            pending[i] = None  # let the buffers go with the result
            if res[1] == _STATUS_NOT_CONVERGED:  # rare: re-run with step halving
                out.append(whole(rest[i]))
            else:
                out.append(_result(setup, run, res, 0, time.perf_counter(), prep_s + kernel_s))
    return out


def _timed_launch(a: _Attempt):
    t0 = time.perf_counter()
    res = _launch(a)
    return res, time.perf_counter() - t0


def map_on_threads(one, items: Sequence, n_jobs: int = -1, *, first_serial: bool = False
                   ) -> list:
    """``[one(i) for i in items]`` on ``n_jobs`` threads (-1: all cores), in order.

    For runners whose compiled kernel releases the GIL. ``first_serial``: run the first
    item alone first, so that the kernel compiles (or loads from the cache) once before
    the threads start.
    """
    items = list(items)
    if not items:
        return []
    workers = (os.cpu_count() or 1) if n_jobs < 0 else max(1, int(n_jobs))
    workers = min(workers, len(items))
    out = [one(items[0])] if first_serial else []
    rest = items[len(out):]
    if workers == 1:
        out.extend(one(c) for c in rest)
    else:
        with ThreadPoolExecutor(max_workers=workers) as pool:
            out.extend(pool.map(one, rest))
    return out

