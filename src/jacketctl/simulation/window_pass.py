"""The compiled window statistics: one pass over the stored steps of a run.

:func:`compiled_window_pass` computes in one loop over the mesh steps that overlap a window
everything :func:`jacketctl.simulation.metrics.measure` reports and the mesh samples that
:func:`jacketctl.model.seas.response_statistics` reads; :func:`compiled_sample_stats` turns
those samples into the response statistics. Both are numba functions compiled with
``cache=True`` and ``nogil=True``, separate from the simulation kernel
(:func:`jacketctl.simulation.kernel.compiled_kernel`): the kernel's first compile does not
include them, they compile (or load from the on-disk cache) on the first ``measure``.

The arithmetic is the Python reference's (``metrics.measure_reference``), operation for
operation, on the same cubic Hermite interpolant:

* each signal y = p . x (the rows of P: floors and stroke; K for the applied force; the
  velocity matrix Cv for the accelerations) is projected at the step's ends (values and
  the stored one-sided slopes ``dx_left``, ``dx_right``);
* the extremes of each step's cubic are the values at the covered sub-step's ends and at
  the real roots of its derivative inside it (the same root formulas and the same
  degenerate-quadratic rule). A step whose Bezier control points (the cubic lies in their
  convex hull) cannot beat the running extreme by more than the evaluation's rounding bound
  is not solved: it cannot change the result;
* the integral of y^2 is the same 4-point Gauss-Legendre sum per step (exact for the
  degree-6 integrand), accumulated step by step in the reference's order;
* accelerations are the derivative of the velocity's Hermite cubic (a quadratic per step):
  peak at the ends and the vertex (again skipped when the quadratic's control points bound
  it below the running peak), the same Gauss-Legendre integral of its square.

Differences from the reference are rounding only: the projections are dot products in a
fixed order where numpy uses BLAS; the response statistics' sums are sequential or
pairwise as numpy's reductions are. The snapshot test bounds them at 1e-12 relative.
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numba.extending import register_jitable

from ..io.numbacache import install_cache_locator

install_cache_locator()  # before the cache=True decorators: the cache outside the package

__all__ = ["compiled_window_pass", "compiled_sample_stats", "pairwise_sum", "step_range"]

# Relative rounding margin of the skip tests: a step is solved unless its hull bound is
# below the running extreme by this much of the size of its terms (the reference's
# evaluation errs by a few ulps of that size: 1e-13 is ~500 ulps).
_SKIP_MARGIN = 1e-13
_THIRD = 1.0 / 3.0


@register_jitable
def _search(t, v, right):
    """np.searchsorted(t, v, side="right" if right else "left") for a sorted t."""
    lo, hi = 0, t.size
    while lo < hi:
        mid = (lo + hi) // 2
        if (t[mid] <= v) if right else (t[mid] < v):
            lo = mid + 1
        else:
            hi = mid
    return lo


@register_jitable
def _step_range(t, a, b):
    last = t.size - 2
    j0 = min(max(_search(t, a, True) - 1, 0), last)
    j1 = min(max(_search(t, b, False) - 1, j0), last)
    return j0, j1


@numba.njit(cache=True, nogil=True, error_model="numpy")
def step_range(t, a, b):
    """(j0, j1): the first and last step of mesh ``t`` overlapping [a, b] (the reference's
    ``searchsorted`` and ``clip``)."""
    return _step_range(t, a, b)


@register_jitable
def _filled(n, v):
    """np.full(n, v) for a float v (one allocation overload for every array of the pass:
    each numpy constructor overload is a compile of its own)."""
    out = np.empty(n)
    for i in range(n):
        out[i] = v
    return out


@register_jitable
def _herm(s, h, y0, d0, y1, d1):
    s2 = s * s
    s3 = s2 * s
    return ((2.0 * s3 - 3.0 * s2 + 1.0) * y0 + (-2.0 * s3 + 3.0 * s2) * y1
            + h * ((s3 - 2.0 * s2 + s) * d0 + (s3 - s2) * d1))


@register_jitable
def _nanmax(cur, v):
    """np.maximum semantics: a NaN sticks."""
    if cur != cur:
        return cur
    return v if not (v <= cur) else cur


@register_jitable
def _nanmin(cur, v):
    if cur != cur:
        return cur
    return v if not (v >= cur) else cur


@register_jitable
def _sub(t, j, lo_w, hi_w, h):
    """(s_lo, s_hi): the covered fraction of step j by [lo_w, hi_w] (the reference's
    clip((a - t_j) / h, 0, 1)); exactly (0, 1) for a step inside the window."""
    if lo_w <= t[j]:
        s_lo = 0.0
    else:
        s_lo = min(max((lo_w - t[j]) / h, 0.0), 1.0)
    if t[j + 1] <= hi_w:
        s_hi = 1.0
    else:
        s_hi = min(max((hi_w - t[j]) / h, 0.0), 1.0)
    return s_lo, s_hi


@register_jitable
def _cubic_ext(h, lo, hi, y0, d0, y1, d1, cmax, cmin):
    """Running (max, min) after this step (the extremes of the reference's
    ``_cubic_stats`` for one step and one signal)."""
    hd0 = h * d0
    hd1 = h * d1
    scale = _SKIP_MARGIN * (abs(y0) + abs(y1) + abs(hd0) + abs(hd1))
    # the cubic's Bezier control points bound it on the whole step
    p1 = y0 + hd0 * _THIRD  # (a bound only: its rounding is inside the margin)
    p2 = y1 - hd1 * _THIRD
    bmax = max(max(y0, y1), max(p1, p2))
    bmin = min(min(y0, y1), min(p1, p2))
    want_max = not (bmax + scale <= cmax)
    want_min = not (bmin - scale >= cmin)
    if want_max or want_min:
        qa = 6.0 * (y0 - y1) + 3.0 * h * (d0 + d1)
        qb = -6.0 * (y0 - y1) - h * (4.0 * d0 + 2.0 * d1)
        qc = h * d0
        v = _herm(lo, h, y0, d0, y1, d1)
        vmax = v
        vmin = v
        v = _herm(hi, h, y0, d0, y1, d1)
        vmax = _nanmax(vmax, v)
        vmin = _nanmin(vmin, v)
        disc = qb * qb - 4.0 * qa * qc
        sq = math.sqrt(disc) if disc >= 0.0 else math.nan
        if abs(qa) > 1e-14 * (abs(qb) + abs(qc)):
            r1 = (-qb + sq) / (2.0 * qa)
            r2 = (-qb - sq) / (2.0 * qa)
        else:
            r1 = -qc / qb
            r2 = math.nan
        for r in (r1, r2):
            rr = r if (math.isfinite(r) and r >= lo and r <= hi) else lo
            v = _herm(rr, h, y0, d0, y1, d1)
            vmax = _nanmax(vmax, v)
            vmin = _nanmin(vmin, v)
        if want_max:
            cmax = _nanmax(cmax, vmax)
        if want_min:
            cmin = _nanmin(cmin, vmin)
    return cmax, cmin


@register_jitable
def _cubic_sq(h, lo, hi, y0, d0, y1, d1, gls, glw):
    """The integral of y^2 over the covered part [lo, hi] of the step (Gauss-Legendre)."""
    sq_int = 0.0
    for g in range(gls.size):
        v = _herm(lo + (hi - lo) * gls[g], h, y0, d0, y1, d1)
        sq_int = sq_int + glw[g] * v * v
    return sq_int * ((hi - lo) * h)


@register_jitable
def _quad_ext(h, lo, hi, qa, qb, qc, cpk):
    """Running max |a| after this step, h a(s) = qa s^2 + qb s + qc on [lo, hi] (the peak
    of the reference's ``_quad_stats`` for one step and one signal)."""
    # Bernstein control points of h a(s): qc, qc + qb / 2, qa + qb + qc bound it
    bnd = max(max(abs(qc), abs(qc + 0.5 * qb)), abs(qa + qb + qc))
    bnd = bnd + 1e3 * _SKIP_MARGIN * (abs(qa) + abs(qb) + abs(qc))
    if not (bnd <= cpk * h * (1.0 - 1e3 * _SKIP_MARGIN)):
        pk = abs((qa * lo * lo + qb * lo + qc) / h)
        pk = _nanmax(pk, abs((qa * hi * hi + qb * hi + qc) / h))
        sv = -qb / (2.0 * qa)
        if not (math.isfinite(sv) and sv >= lo and sv <= hi):
            sv = lo
        pk = _nanmax(pk, abs((qa * sv * sv + qb * sv + qc) / h))
        cpk = _nanmax(cpk, pk)
    return cpk


@register_jitable
def _quad_sq(h, lo, hi, qa, qb, qc, gls, glw):
    """The integral of a^2 over [lo, hi] of the step (Gauss-Legendre)."""
    sq = 0.0
    for g in range(gls.size):
        s = lo + (hi - lo) * gls[g]
        v = (qa * s * s + qb * s + qc) / h
        sq = sq + glw[g] * v * v
    return sq * (hi - lo) * h


@register_jitable
def _gl4_cubic(h, y0, d0, y1, d1, B0, B1, B2, B3, w):
    """``_cubic_sq`` on a whole step (s = s_g exactly), the 4 nodes unrolled: the basis at
    the nodes precomputed by the reference's expressions, the sum in its order."""
    v0 = B0[0] * y0 + B1[0] * y1 + h * (B2[0] * d0 + B3[0] * d1)
    v1 = B0[1] * y0 + B1[1] * y1 + h * (B2[1] * d0 + B3[1] * d1)
    v2 = B0[2] * y0 + B1[2] * y1 + h * (B2[2] * d0 + B3[2] * d1)
    v3 = B0[3] * y0 + B1[3] * y1 + h * (B2[3] * d0 + B3[3] * d1)
    sq = w[0] * v0 * v0
    sq = sq + w[1] * v1 * v1
    sq = sq + w[2] * v2 * v2
    sq = sq + w[3] * v3 * v3
    return sq * h  # the span (1 - 0) h


@register_jitable
def _gl4_quad(h, qa, qb, qc, s, w):
    """``_quad_sq`` on a whole step, the 4 nodes unrolled (the same operations)."""
    v0 = (qa * s[0] * s[0] + qb * s[0] + qc) / h
    v1 = (qa * s[1] * s[1] + qb * s[1] + qc) / h
    v2 = (qa * s[2] * s[2] + qb * s[2] + qc) / h
    v3 = (qa * s[3] * s[3] + qb * s[3] + qc) / h
    sq = w[0] * v0 * v0
    sq = sq + w[1] * v1 * v1
    sq = sq + w[2] * v2 * v2
    sq = sq + w[3] * v3 * v3
    return sq * 1.0 * h  # the span (1 - 0), then h


@register_jitable
def _project3(S, idx, cnt, x, dxl, dxr, j, yr, d0, d1):
    """yr = S @ x[j + 1], d0 = S @ dxl[j], d1 = S @ dxr[j] in one sweep of the nonzero
    columns (each sum in the order of :func:`_project`)."""
    for r in range(S.shape[0]):
        ax = 0.0
        al = 0.0
        ar = 0.0
        for c in range(cnt[r]):
            i = idx[r, c]
            w = S[r, i]
            ax += w * x[j + 1, i]
            al += w * dxl[j, i]
            ar += w * dxr[j, i]
        yr[r] = ax
        d0[r] = al
        d1[r] = ar


@register_jitable
def _project(S, idx, cnt, x, j, out):
    """out = S @ x[j] over the nonzero columns of each row (idx, cnt)."""
    for r in range(S.shape[0]):
        acc = 0.0
        for c in range(cnt[r]):
            i = idx[r, c]
            acc += S[r, i] * x[j, i]
        out[r] = acc


@numba.njit(cache=True, nogil=True, error_model="numpy")
def compiled_window_pass(t, x, dxl, dxr, u, P, K, Cv, sv, a, b, ua, ub, do_u, n_stats,
                         do_power, gls, glw):
    """One pass over the steps of a run overlapping [a, b] (and [ua, ub] for the force).

    Parameters
    ----------
    t, x, dxl, dxr, u : the run's mesh (m,), states (m, n), one-sided derivatives (m - 1, n)
        and applied force at the mesh points (m,) (``SimulationResult``)
    P : (p, n) signals y = P x measured over [a, b] (floors, stroke), m
    K : (n,) gain: the force K x(t) measured over [ua, ub] = [max(a, tau) - tau, b - tau]
        when ``do_u``
    Cv : (q, n) velocity matrix: accelerations Cv x' over [a, b] (q = 0: none)
    sv : (n,) relative velocity vector: peak |u (sv . x)| at the mesh points in [a, b] when
        ``do_power``
    n_stats : the first ``n_stats`` rows of P are sampled at the mesh points in [a, b] (for
        :func:`compiled_sample_stats`)
    gls, glw : the Gauss-Legendre nodes and weights on [0, 1]

    Returns
    -------
    (pmax, pmin, psq) (p,) each: max, min and integral of y^2 over [a, b];
    (umax, umin, usq) of the force over [ua, ub] (-inf, inf, 0 without ``do_u``);
    (apk, asq) (q,) each: max |a| and integral of a^2; the power peak (0 without
    ``do_power``); i0, the index of the first mesh point in [a, b]; ys (n_stats, k), the
    sampled signals at the k mesh points in [a, b].
    """
    n = x.shape[1]
    p = P.shape[0]
    q = Cv.shape[0]
    ng = gls.size
    if ng != 4:
        raise ValueError("compiled_window_pass: the whole-step rule is 4-point")
    # all signals in one matrix: rows [0, p) P, row p the gain, rows (p, p + q] Cv
    nr = p + 1 + q
    # (element loops, not slice assignments: those compile numba's shape-mismatch error
    # message, string formatting included, ~3.5 s of the first compile)
    S = np.empty((nr, n))
    for i in range(n):
        for r in range(p):
            S[r, i] = P[r, i]
        S[p, i] = K[i]
        for r in range(q):
            S[p + 1 + r, i] = Cv[r, i]
    idx = np.empty((nr, n + 1), dtype=np.int64)  # column n: the count of the row
    cnt = idx[:, n]
    for r in range(nr):
        cnt[r] = 0
        for i in range(n):
            if S[r, i] != 0.0:
                idx[r, cnt[r]] = i
                cnt[r] += 1
    # the Hermite basis at the Gauss-Legendre nodes of a whole step (the reference's
    # expressions at s = 0 + (1 - 0) s_g = s_g: the same bits)
    B0 = np.empty(ng)
    B1 = np.empty(ng)
    B2 = np.empty(ng)
    B3 = np.empty(ng)
    for g in range(ng):
        sg = gls[g]
        s2 = sg * sg
        s3 = s2 * sg
        B0[g] = 2.0 * s3 - 3.0 * s2 + 1.0
        B1[g] = -2.0 * s3 + 3.0 * s2
        B2[g] = s3 - 2.0 * s2 + sg
        B3[g] = s3 - s2
    j0, j1 = _step_range(t, a, b)
    if do_u:
        k0, k1 = _step_range(t, ua, ub)
        lo_j, hi_j = min(j0, k0), max(j1, k1)
    else:
        k0, k1 = j0, j0 - 1
        lo_j, hi_j = j0, j1
    apk = _filled(q, -np.inf)
    asq = _filled(q, 0.0)
    power = 0.0
    # the reference drops acceleration steps an edge leaves empty, unless all are
    # (a step strictly inside [a, b] is always kept: only the edge steps can be empty)
    keep_all = j1 - j0 < 2
    for j in (j0, j1):
        h = t[j + 1] - t[j]
        s_lo, s_hi = _sub(t, j, a, b, h)
        if s_hi > s_lo:
            keep_all = False
    ys = np.empty((n_stats, j1 - j0 + 2))
    k = 0
    i0 = -1
    yl = np.empty(nr)  # projections at the step's left end (carried over)
    yr = np.empty(nr)
    d0 = np.empty(nr)
    d1 = np.empty(nr)
    _project(S, idx, cnt, x, lo_j, yl)
    # the cubic rows: P's (over [a, b]) and the gain's (over [ua, ub]), one code for both
    cmax = _filled(p + 1, -np.inf)
    cmin = _filled(p + 1, np.inf)
    csq = _filled(p + 1, 0.0)
    for j in range(lo_j, hi_j + 1):
        h = t[j + 1] - t[j]
        in_p = j0 <= j <= j1
        in_u = do_u and k0 <= j <= k1
        _project3(S, idx, cnt, x, dxl, dxr, j, yr, d0, d1)
        s_lo, s_hi = _sub(t, j, a, b, h)
        u_lo, u_hi = _sub(t, j, ua, ub, h) if in_u else (0.0, 1.0)
        for r in range(p + 1):
            if (in_p and r < p) or (in_u and r == p):
                lo, hi = (s_lo, s_hi) if r < p else (u_lo, u_hi)
                cmax[r], cmin[r] = _cubic_ext(h, lo, hi, yl[r], d0[r], yr[r], d1[r],
                                              cmax[r], cmin[r])
                if lo == 0.0 and hi == 1.0:
                    csq[r] += _gl4_cubic(h, yl[r], d0[r], yr[r], d1[r], B0, B1, B2, B3, glw)
                else:
                    csq[r] += _cubic_sq(h, lo, hi, yl[r], d0[r], yr[r], d1[r], gls, glw)
        if in_p:
            full = s_lo == 0.0 and s_hi == 1.0
            if q and (keep_all or s_hi > s_lo):
                for r in range(q):
                    c = p + 1 + r
                    qa = 6.0 * (yl[c] - yr[c]) + 3.0 * h * (d0[c] + d1[c])
                    qb = -6.0 * (yl[c] - yr[c]) - h * (4.0 * d0[c] + 2.0 * d1[c])
                    qc = h * d0[c]
                    apk[r] = _quad_ext(h, s_lo, s_hi, qa, qb, qc, apk[r])
                    if full:
                        asq[r] += _gl4_quad(h, qa, qb, qc, gls, glw)
                    else:
                        asq[r] += _quad_sq(h, s_lo, s_hi, qa, qb, qc, gls, glw)
            # the mesh samples in [a, b]: the step's left end (the last step adds its right)
            for jj in range(j, j + 2 if j == j1 else j + 1):
                if a <= t[jj] <= b:
                    if i0 < 0:
                        i0 = jj
                    for r in range(n_stats):
                        ys[r, k] = yl[r] if jj == j else yr[r]
                    k += 1
                    if do_power:
                        w = 0.0
                        for i in range(n):
                            w += sv[i] * x[jj, i]
                        power = _nanmax(power, abs(u[jj] * w))
        for r in range(nr):
            yl[r] = yr[r]
    pmax, pmin, psq = _filled(p, 0.0), _filled(p, 0.0), _filled(p, 0.0)
    for r in range(p):
        pmax[r] = cmax[r]
        pmin[r] = cmin[r]
        psq[r] = csq[r]
    umax, umin, usq = cmax[p], cmin[p], csq[p]
    return pmax, pmin, psq, umax, umin, usq, apk, asq, power, i0, ys[:, :k]


@register_jitable
def _pairwise_block(a, lo, n):
    """numpy's pairwise summation of a block of n <= 128 values a[lo:lo + n]."""
    if n < 8:
        res = 0.0
        for i in range(lo, lo + n):
            res += a[i]
        return res
    r0, r1, r2, r3 = a[lo], a[lo + 1], a[lo + 2], a[lo + 3]
    r4, r5, r6, r7 = a[lo + 4], a[lo + 5], a[lo + 6], a[lo + 7]
    i = 8
    while i < n - (n % 8):
        r0 += a[lo + i]
        r1 += a[lo + i + 1]
        r2 += a[lo + i + 2]
        r3 += a[lo + i + 3]
        r4 += a[lo + i + 4]
        r5 += a[lo + i + 5]
        r6 += a[lo + i + 6]
        r7 += a[lo + i + 7]
        i += 8
    res = ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7))
    while i < n:
        res += a[lo + i]
        i += 1
    return res


@numba.njit(cache=True, nogil=True, error_model="numpy")
def pairwise_sum(a, lo, n):
    """numpy's pairwise summation of a[lo:lo + n] (its ``add.reduce`` of a 1-d array: blocks
    of <= 128 values, halves rounded to multiples of 8), without recursion (numba's on-disk
    cache does not reload recursive functions reliably): an explicit post-order stack."""
    if n <= 128:
        return _pairwise_block(a, lo, n)
    los = np.empty(64, dtype=np.int64)
    ns = np.empty(64, dtype=np.int64)
    stage = np.zeros(64, dtype=np.int64)
    left = np.empty(64)
    los[0], ns[0], stage[0] = lo, n, 0
    top = 0
    result = 0.0
    while top >= 0:
        nn = ns[top]
        if nn <= 128 or stage[top] == 2:
            if nn <= 128:
                v = _pairwise_block(a, los[top], nn)
            else:
                v = left[top] + result  # result: the right half just finished
            top -= 1
            if top < 0:
                return v
            if stage[top] == 1:  # the parent's left half is done: start its right half
                left[top] = v
                stage[top] = 2
                n2 = ns[top] // 2
                n2 -= n2 % 8
                top += 1
                los[top], ns[top], stage[top] = los[top - 1] + n2, ns[top - 1] - n2, 0
            else:
                result = v
            continue
        # an inner node, first visit: descend into its left half
        stage[top] = 1
        n2 = nn // 2
        n2 -= n2 % 8
        top += 1
        los[top], ns[top], stage[top] = los[top - 1], n2, 0
    return result


@register_jitable
def _sort_descending(v):
    """In-place Shell sort, largest first (np.sort's values reversed; a few lines to compile,
    not numba's generic sort)."""
    n = v.size
    gap = 1
    while gap < n // 3:
        gap = 3 * gap + 1
    while gap >= 1:
        for i in range(gap, n):
            x = v[i]
            j = i
            while j >= gap and v[j - gap] < x:
                v[j] = v[j - gap]
                j -= gap
            v[j] = x
        gap //= 3


@numba.njit(cache=True, nogil=True, error_model="numpy")
def compiled_sample_stats(ys, u):
    """The response statistics of mesh samples (``seas.response_statistics``' arithmetic).

    Parameters
    ----------
    ys : (p, k) sampled floors (m); u : (k,) the applied force at the same points (N)

    Returns
    -------
    rms (p,) about the mean, sig_pp (p,) significant peak-to-peak (mean of the highest
    third of the zero-up-crossing cycle heights; the max - min without two up-crossings),
    ymax (p,) max |y|, pp (p,) max - min, n_cycles (p,), control_rms, control_range
    """
    p, k = ys.shape
    rms = np.empty(p)
    sig = np.empty(p)
    ymax = np.empty(p)
    pp = np.empty(p)
    cyc = np.zeros(p, dtype=np.int64)
    up = np.empty(k, dtype=np.int64)
    y = np.empty(k)
    for r in range(p):
        # one sweep: the copy, the extremes and the sequential sum (numpy's axis-0
        # reduction: the std's mean)
        hi, lo, am = ys[r, 0], ys[r, 0], abs(ys[r, 0])
        s = 0.0
        for i in range(k):
            v = ys[r, i]
            y[i] = v
            hi = _nanmax(hi, v)
            lo = _nanmin(lo, v)
            am = _nanmax(am, abs(v))
            s += v
        pp[r] = hi - lo
        ymax[r] = am
        mean = s / k
        # zero-up-crossings of y - mean (the 1-d mean: pairwise) and the std's squares
        mu = pairwise_sum(y, 0, k) / k
        nu = 0
        s = 0.0
        below = (y[0] - mu) < 0.0
        for i in range(k):
            d = y[i] - mean
            s += d * d
            if i:
                above = (y[i] - mu) >= 0.0
                if below and above:
                    up[nu] = i
                    nu += 1
                below = not above
        rms[r] = math.sqrt(s / k)
        cyc[r] = max(nu - 1, 0)
        if k < 3 or nu < 2:
            sig[r] = hi - lo
            continue
        heights = np.empty(nu - 1)
        for c in range(nu - 1):
            cmax, cmin = y[up[c]], y[up[c]]
            for i in range(up[c] + 1, up[c + 1]):
                cmax = _nanmax(cmax, y[i])
                cmin = _nanmin(cmin, y[i])
            heights[c] = cmax - cmin
        _sort_descending(heights)
        n3 = max(1, heights.size // 3)
        sig[r] = pairwise_sum(heights, 0, n3) / n3  # the highest third, largest first
    uu = np.empty(k)
    for i in range(k):
        uu[i] = u[i] * u[i]
    urms = math.sqrt(pairwise_sum(uu, 0, k) / k)
    uhi, ulo = u[0], u[0]
    for i in range(1, k):
        uhi = _nanmax(uhi, u[i])
        ulo = _nanmin(ulo, u[i])
    return rms, sig, ymax, pp, cyc, urms, uhi - ulo
