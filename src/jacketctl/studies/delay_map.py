"""The (tau_1, tau_2) stability map of a loop with two actuators, one delay per channel.

For x' = A x + B_1 K_1 x(t - tau_1) + B_2 K_2 x(t - tau_2) (u_i = K_i x(t - tau_i), eq. (3)
with one delay per input channel) the study puts together, in one figure and one data
object:

* the stable region: every point of a grid in the (tau_1, tau_2) plane labelled by the sign
  of the rightmost characteristic root (collocation of the multi-delay equation, Newton
  refined, :func:`jacketctl.analysis.margin.stability_map`);
* the exact crossing curves, the delay pairs at which a root pair sits on the imaginary
  axis (closed form in z_1 = e^{-j w tau_1} for each w,
  :func:`jacketctl.analysis.margin.crossing_curves_2`): the boundary of the stable region
  lies on them;
* the common-delay line tau_1 = tau_2 with its exact margin
  (:func:`jacketctl.analysis.margin.delay_analysis`, from det(I - L(s) e^{-s tau}) = 0), and
  the point where that line first meets a crossing curve, computed from the curves alone (an
  independent check: both must agree);
* the loop-at-a-time margins on the axes (channel i delayed alone, the other delay-free,
  :func:`jacketctl.analysis.margin.loop_at_a_time_margins`): the points (m_1, 0) and
  (0, m_2) where the boundary meets the axes.

Entry points: :func:`compute_delay_map` (the numbers), :func:`delay_map_figure` (the figure
of those numbers), :func:`delay_map` (both), :func:`write_delay_map` (PNG, JSON and CSV into
a directory, as ``jacketctl margin --map ... --out DIR`` writes them).
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass
from typing import Any

import numpy as np
from threadpoolctl import threadpool_limits

from .. import __version__
from ..analysis import margin as delay
from ..io.jsonsafe import jsonable

__all__ = ["MapRangeError", "DEFAULT_GRID", "CURVE_POINTS", "MAX_NODES", "DelayMapData",
           "compute_delay_map", "delay_map_figure", "delay_map", "write_delay_map",
           "ray_boundary", "curve_pieces", "auto_nodes", "gain_top_frequency"]

#: Default number of grid points per delay axis.
DEFAULT_GRID = 21
#: :func:`crossing_curves_2`'s ``n_omega``: its coarse log scan of the crossing bands (whose
#: edges it also computes without a grid) and 16 times the frequencies sampled per band.
CURVE_POINTS = 20000
#: Most Chebyshev intervals of a grid point's collocation with ``n_nodes="auto"`` (3 per
#: radian of w tau: the box may reach w tau = 21 for the highest axis frequency w). It bounds
#: the cost of a point (an eigenproblem of size n (MAX_NODES + 1)); the adaptive collocation
#: (``n_nodes=None``) goes further, more slowly.
MAX_NODES = 64


class MapRangeError(ValueError):
    """The box asks for delays beyond what the collocation resolves (:func:`auto_nodes`)."""


@dataclass(frozen=True)
class DelayMapData:
    """The stability map of a two-actuator loop over (tau_1, tau_2) (s).

    Attributes
    ----------
    tau1, tau2 : ndarray (n1,), (n2,)
        Grid delays (s) of channel 1 (x axis) and channel 2 (y axis).
    abscissa : ndarray (n2, n1)
        Real part (1/s) of the rightmost characteristic root at (tau1[j], tau2[i]) in row i,
        column j.
    stable : ndarray of bool (n2, n1)
        ``abscissa < 0``: the grid labels.
    curves : ndarray (p, 3)
        Crossing-curve points (tau1 s, tau2 s, omega rad/s) inside the box, rows of NaN
        between pieces.
    common_margin : float or None
        Exact common-delay margin (s): the loop is stable for tau_1 = tau_2 < it. None:
        delay-independent along the line.
    common_crossover : float or None
        Its crossover frequency (rad/s).
    ray_boundary : float or None
        The smallest tau (s) at which the line tau_1 = tau_2 meets a crossing curve, from the
        sampled curves alone (linear interpolation on the segment that crosses the line);
        None if the line meets no curve inside the box.
    ray_tolerance : float or None
        Length (s) of that curve segment: the resolution of ``ray_boundary``.
    channel_margins : tuple of (float or None)
        Loop-at-a-time margins (s): channel i delayed alone, the other delay-free.
    channel_crossovers : tuple of (float or None)
        Their crossover frequencies (rad/s).
    difference : float or None
        min(channel_margins) - common_margin (s); > 0: the loop-at-a-time figure overstates
        the tolerable common delay.
    n_nodes : int or None
        Chebyshev intervals per grid point (None: adaptive per point).
    warnings : tuple of str
        What the figure cannot be trusted for: today, a common margin inside the box that
        the sampled curves do not reach (a safety net: the curves compute their crossing
        bands' edges exactly, so it should not happen; the grid labels are unaffected).
    """

    tau1: np.ndarray
    tau2: np.ndarray
    abscissa: np.ndarray
    stable: np.ndarray
    curves: np.ndarray
    common_margin: float | None
    common_crossover: float | None
    ray_boundary: float | None
    ray_tolerance: float | None
    channel_margins: tuple[float | None, ...]
    channel_crossovers: tuple[float | None, ...]
    difference: float | None
    n_nodes: int | None
    warnings: tuple[str, ...] = ()

    @property
    def stable_fraction(self) -> float:
        """Fraction (-) of the grid points labelled stable."""
        return float(np.mean(self.stable))

    @property
    def grid_shape(self) -> tuple[int, int]:
        """(n1, n2): grid points along tau_1 and along tau_2."""
        return (int(self.tau1.size), int(self.tau2.size))

    def summary(self) -> dict[str, Any]:
        """The scalar results (strict JSON): box, grid size, stable fraction, the
        common margin and where the line tau_1 = tau_2 meets the curves, the loop-at-a-time
        margins."""
        return jsonable({
            "tau1_max_s": float(self.tau1.max()),
            "tau2_max_s": float(self.tau2.max()),
            "grid": list(self.grid_shape),
            "collocation_nodes": self.n_nodes,
            "stable_fraction": self.stable_fraction,
            "common_margin_s": self.common_margin,
            "common_crossover_rad_s": self.common_crossover,
            "ray_boundary_s": self.ray_boundary,
            "ray_tolerance_s": self.ray_tolerance,
            "loop_at_a_time_s": list(self.channel_margins),
            "loop_at_a_time_crossovers_rad_s": list(self.channel_crossovers),
            "difference_s": self.difference,
            "curve_points": int(np.isfinite(self.curves[:, 0]).sum()),
            "warnings": list(self.warnings),
        })

    def to_dict(self) -> dict[str, Any]:
        """Everything as strict JSON (``schema``, ``version``, the summary, the grid and
        labels, the curves as a list of pieces of [tau1, tau2, omega] points)."""
        return {"schema": 1, "version": __version__, **self.summary(),
                "tau1_s": jsonable(self.tau1), "tau2_s": jsonable(self.tau2),
                "abscissa_per_s": jsonable(self.abscissa),
                "stable": jsonable(self.stable),
                "curves": [jsonable(p) for p in curve_pieces(self.curves)]}


def curve_pieces(curves: np.ndarray) -> list[np.ndarray]:
    """The NaN-separated pieces of a crossing-curve array (p, 3), each (q, 3), q >= 1."""
    c = np.asarray(curves, dtype=float).reshape(-1, 3)
    cut = ~np.isfinite(c[:, 0])
    out, start = [], 0
    for i in [*np.nonzero(cut)[0], c.shape[0]]:
        if i > start:
            out.append(c[start:i])
        start = i + 1
    return out


def ray_boundary(curves: np.ndarray) -> tuple[float | None, float | None]:
    """Where the line tau_1 = tau_2 first meets the crossing curves (s), and the length of
    the curve segment it meets (s, the resolution of the answer); (None, None) if it meets
    none. On a piece, d = tau_1 - tau_2 changes sign between consecutive points (or is 0
    at one); the meeting point is interpolated linearly on that segment."""
    best: tuple[float, float] | None = None
    for p in curve_pieces(curves):
        d = p[:, 0] - p[:, 1]
        for k in np.nonzero(d == 0.0)[0]:
            if best is None or p[k, 0] < best[0]:
                best = (float(p[k, 0]), 0.0)
        for k in np.nonzero(d[:-1] * d[1:] < 0.0)[0]:
            f = d[k] / (d[k] - d[k + 1])
            t = float(p[k, 0] + f * (p[k + 1, 0] - p[k, 0]))
            seg = float(np.hypot(*(p[k + 1, :2] - p[k, :2])))
            if best is None or t < best[0]:
                best = (t, seg)
    return (None, None) if best is None else best


def auto_nodes(w_top: float, tau_max: float) -> int:
    """Chebyshev intervals (an integer in [16, :data:`MAX_NODES`]) that resolve the roots
    which matter for the labels over delays up to ``tau_max`` (s; :class:`MapRangeError`
    when more than :data:`MAX_NODES` would be needed): the collocation of [-tau_max, 0]
    resolves a root of imaginary part w when w tau_max is well below the node count, and
    ``w_top`` (rad/s, :func:`gain_top_frequency` and the delay-free poles) bounds the roots
    that can reach the axis. Three intervals per radian of w_top tau_max."""
    need = 3.0 * float(w_top) * float(tau_max)
    if need > MAX_NODES:
        raise MapRangeError(f"at most {MAX_NODES / (3.0 * w_top):.4g} s for this loop (roots "
                            f"on the axis up to {w_top:.4g} rad/s; the collocation resolves "
                            f"w tau <= {MAX_NODES // 3}), got {tau_max:g} s")
    return int(max(16, math.ceil(need)))


def gain_top_frequency(A, B, K) -> float:
    """An upper bound (rad/s) on the frequency of any root pair on the imaginary axis, for
    any delays: the largest w with sigma_max(L(j w)) = 1 (the imaginary eigenvalues of the
    bounded-real Hamiltonian [[A, B B^T], [-K^T K, -A^T]]; det(I - L Z) = 0 with Z unitary
    needs sigma_max(L) >= 1, and sigma_max(L) -> 0 as w -> infinity); 0 if there is none."""
    A, B, K = (np.asarray(v, dtype=float) for v in (A, B, K))
    H = np.block([[A, B @ B.T], [-K.T @ K, -A.T]])
    ev = np.linalg.eigvals(H)
    scale = np.linalg.norm(H, 1)
    on = [abs(z.imag) for z in ev if abs(z.real) <= 1e-6 * (abs(z) + scale)]
    return float(max(on, default=0.0))


def _check_loop(A, B, K) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    A = np.asarray(A, dtype=float)
    B = np.asarray(B, dtype=float)
    K = np.asarray(K, dtype=float)
    if B.ndim != 2 or B.shape[1] != 2 or K.shape != (2, B.shape[0]) \
            or A.shape != (B.shape[0], B.shape[0]):
        raise ValueError("the (tau_1, tau_2) map needs a loop with exactly two actuators: "
                         f"A (n, n), B (n, 2), K (2, n); got A {A.shape}, B {B.shape}, "
                         f"K {K.shape}")
    return A, B, K


def _box(value, name: str) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number (s), got {value!r}") from None
    if not math.isfinite(v) or v <= 0.0:
        raise ValueError(f"{name} must be a finite delay > 0 (s), got {value!r}")
    return v


def compute_delay_map(A, B, K, tau1_max: float, tau2_max: float,
                      grid: int | tuple[int, int] = DEFAULT_GRID, *,
                      n_nodes: int | str | None = "auto",
                      curve_points: int = CURVE_POINTS) -> DelayMapData:
    """The (tau_1, tau_2) stability map of u_i(t) = K_i x(t - tau_i), i = 1, 2.

    Parameters
    ----------
    A, B, K : arrays (n, n), (n, 2), (2, n)
        State matrix (1/s), input matrix (one column per actuator), gain (N per unit state,
        one row per actuator); A + B K Hurwitz.
    tau1_max, tau2_max : float
        The box [0, tau1_max] x [0, tau2_max] (s).
    grid : int or (int, int)
        Grid points along tau_1 and tau_2 (each >= 2), equally spaced from 0.
    n_nodes : ``"auto"``, int or None
        Chebyshev intervals of each grid point's collocation: ``"auto"`` (default,
        :func:`auto_nodes`), a fixed count, or None (adaptive per point, slower). The
        rightmost roots are Newton-refined in every case.
    curve_points : int
        :func:`crossing_curves_2`'s ``n_omega`` (its band scan; 16 times the frequencies
        sampled per band).

    Returns
    -------
    DelayMapData

    Raises
    ------
    ValueError
        Not two actuators, a bad box or grid, A + B K not Hurwitz
        (:class:`jacketctl.analysis.margin.NotStabilisingError`), a box beyond what the
        collocation resolves (:class:`MapRangeError`, :func:`auto_nodes`), or A with an
        imaginary-axis eigenvalue.
    """
    A, B, K = _check_loop(A, B, K)
    t1m, t2m = _box(tau1_max, "tau1_max"), _box(tau2_max, "tau2_max")
    n1, n2 = (grid, grid) if np.ndim(grid) == 0 else tuple(grid)
    for g in (n1, n2):
        if isinstance(g, bool) or int(g) != g or g < 2:
            raise ValueError(f"grid must be integers >= 2, got {grid!r}")
    if not (isinstance(curve_points, int) and curve_points >= 100):
        raise ValueError(f"curve_points must be an integer >= 100, got {curve_points!r}")
    closed = np.linalg.eigvals(A + B @ K)
    if np.any(closed.real >= 0.0):
        raise delay.NotStabilisingError(
            f"A + B K has {int(np.sum(closed.real >= 0.0))} eigenvalue(s) with Re >= 0: the "
            "delay-free loop is unstable, there is no stable region to map")
    # the range check before the curves, whose cost grows with the box (2 pi / w copies)
    w_top = max(gain_top_frequency(A, B, K), float(np.max(np.abs(closed.imag))))
    auto = auto_nodes(w_top, max(t1m, t2m))
    common = delay.delay_analysis(A, B, K, tau_max=max(t1m, t2m))
    lat = delay.loop_at_a_time_margins(A, B, K)
    curves = delay.crossing_curves_2(A, B, K, t1m, t2m, n_omega=curve_points)
    if n_nodes == "auto":
        nodes: int | None = auto
    elif n_nodes is None:
        nodes = None
    elif isinstance(n_nodes, bool) or not isinstance(n_nodes, (int, np.integer)) \
            or n_nodes < 2:
        raise ValueError(f"n_nodes must be 'auto', None or an integer >= 2, got {n_nodes!r}")
    else:
        nodes = int(n_nodes)
    tau1 = np.linspace(0.0, t1m, int(n1))
    tau2 = np.linspace(0.0, t2m, int(n2))
    # Small dense eigenproblems, one per grid point: BLAS threads only contend (and on a
    # loaded machine slow each one down by 10x), so one thread.
    with threadpool_limits(limits=1):
        smap = delay.stability_map(A, B, K, tau1, tau2, n_nodes=nodes, curves=False)
    ray, tol = ray_boundary(curves)
    notes = []
    tm = common.delay_margin
    if tm is not None and tm <= min(t1m, t2m) and ray is None:
        # a safety net: crossing_curves_2 finds its bands' edges without a grid (and from
        # seeds such as this very crossover), so a miss means a band it did not resolve
        notes.append(f"the line tau_1 = tau_2 meets no sampled crossing curve although the "
                     f"common margin {tm:.6g} s (at {common.crossover:.6g} rad/s) is inside "
                     f"the box: the curves did not resolve its crossing band in omega "
                     f"(n_omega = {curve_points}); the grid labels are unaffected")
    return DelayMapData(tau1=tau1, tau2=tau2, abscissa=smap.abscissa,
                        stable=smap.abscissa < 0.0, curves=curves,
                        common_margin=common.delay_margin, common_crossover=common.crossover,
                        ray_boundary=ray, ray_tolerance=tol,
                        channel_margins=lat.channel_margins,
                        channel_crossovers=lat.channel_crossovers,
                        difference=lat.difference, n_nodes=nodes, warnings=tuple(notes))


def delay_map_figure(data: DelayMapData, *, title: str | None = None, ax=None):
    """The figure of a :class:`DelayMapData`: grid cells shaded where the loop is stable,
    the crossing curves (black), the line tau_1 = tau_2 with its exact margin (a red dot),
    the loop-at-a-time margins on the axes (triangles). Delays in ms.

    Parameters
    ----------
    data : DelayMapData
    title : str, optional
    ax : matplotlib Axes, optional
        Draw into it (default: a new :class:`~matplotlib.figure.Figure`, no pyplot state).

    Returns
    -------
    matplotlib.figure.Figure
    """
    from matplotlib.colors import ListedColormap
    from matplotlib.figure import Figure

    if ax is None:
        fig = Figure(figsize=(6.4, 6.0))
        ax = fig.add_subplot()
    else:
        fig = ax.figure
    ms = 1e3
    ax.pcolormesh(data.tau1 * ms, data.tau2 * ms, data.stable.astype(float), shading="nearest",
                  cmap=ListedColormap(["#f4d7d7", "#cfe3f3"]), vmin=0.0, vmax=1.0)
    first = True
    for p in curve_pieces(data.curves):
        ax.plot(p[:, 0] * ms, p[:, 1] * ms, "k-", lw=1.2,
                label="crossing curves (a root on the axis)" if first else None)
        first = False
    top = min(data.tau1.max(), data.tau2.max()) * ms
    ax.plot([0.0, top], [0.0, top], "--", color="C3", lw=1.0, label="common delay tau1 = tau2")
    tm = data.common_margin
    if tm is not None and tm * ms <= top:
        ax.plot([tm * ms], [tm * ms], "o", color="C3", ms=7,
                label=f"exact common margin {tm * ms:.3f} ms")
    marks = (("v", lambda v: ([v], [0.0])), ("<", lambda v: ([0.0], [v])))
    for i, (mk, xy) in enumerate(marks):
        v = data.channel_margins[i]
        if v is None:
            ax.plot([], [], mk, color="C2", label=f"loop at a time, channel {i + 1}: none")
        elif v <= (data.tau1, data.tau2)[i].max():
            x, y = xy(v * ms)
            ax.plot(x, y, mk, color="C2", ms=8, clip_on=False,
                    label=f"loop at a time, channel {i + 1}: {v * ms:.3f} ms")
        else:  # the axis ends before the margin: named, not drawn
            ax.plot([], [], mk, color="C2", mfc="none",
                    label=f"loop at a time, channel {i + 1}: {v * ms:.3f} ms (beyond the box)")
    ax.set_xlim(0.0, data.tau1.max() * ms)
    ax.set_ylim(0.0, data.tau2.max() * ms)
    ax.set_xlabel("tau_1, actuator 1 delay (ms)")
    ax.set_ylabel("tau_2, actuator 2 delay (ms)")
    ax.set_title(title or f"Stable region (blue, {data.grid_shape[0]} x "
                 f"{data.grid_shape[1]} grid, {100 * data.stable_fraction:.0f} % stable)")
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.13), ncol=2, fontsize=7)
    return fig


def delay_map(A, B, K, tau1_max: float, tau2_max: float,
              grid: int | tuple[int, int] = DEFAULT_GRID, **kw):
    """:func:`compute_delay_map` and its :func:`delay_map_figure`: returns
    ``(figure, data)``; keywords as :func:`compute_delay_map` (and ``title``)."""
    title = kw.pop("title", None)
    data = compute_delay_map(A, B, K, tau1_max, tau2_max, grid, **kw)
    return delay_map_figure(data, title=title), data


def write_delay_map(data: DelayMapData, out_dir: str | os.PathLike) -> dict[str, str]:
    """Write ``delay_map.png`` (the figure), ``delay_map.json`` (:meth:`DelayMapData.to_dict`)
    and ``delay_map.csv`` (one row per grid point: tau1_s, tau2_s, abscissa_per_s, stable)
    into ``out_dir`` (created if missing). Returns the paths by kind (``figure``, ``json``,
    ``csv``)."""
    os.makedirs(out_dir, exist_ok=True)
    paths = {k: os.path.join(os.fspath(out_dir), f"delay_map.{ext}")
             for k, ext in (("figure", "png"), ("json", "json"), ("csv", "csv"))}
    fig = delay_map_figure(data)
    fig.tight_layout()
    fig.savefig(paths["figure"], dpi=110)
    with open(paths["json"], "w", encoding="utf-8") as fh:
        json.dump(data.to_dict(), fh, allow_nan=False, indent=1)
        fh.write("\n")
    with open(paths["csv"], "w", encoding="utf-8") as fh:
        fh.write("tau1_s,tau2_s,abscissa_per_s,stable\n")
        for i, t2 in enumerate(data.tau2):
            for j, t1 in enumerate(data.tau1):
                fh.write(f"{float(t1)!r},{float(t2)!r},{float(data.abscissa[i, j])!r},"
                         f"{int(data.stable[i, j])}\n")
    return paths
