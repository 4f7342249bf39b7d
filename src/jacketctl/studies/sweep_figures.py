"""Figures of a sweep's tidy table (:mod:`jacketctl.studies.sweep`): PNG files, matplotlib Agg.

* ``amplitude_map``: top-floor amplitude (peak-to-peak for a regular wave, significant
  peak-to-peak for an irregular sea) over tau x the wave axis (frequency, Tp or height), one
  panel per controller, mean over the other inputs (samples, seeds, mu); blank cells:
  every case there diverged or failed. Without a swept wave axis: amplitude vs tau.
* ``force_range_map``: the same for the control-force range u_r (N) (a spectral sweep,
  ``method = "spectral"``: its significant range 4 sigma). Several actuators: this map
  shows the largest actuator's range (the ``control_range_n`` column) and
  ``force_range_map_act<j>`` the range of actuator j (``act<j>_control_range_n``).
* ``stability_region``: fraction of cases whose linear loop is stable at tau (exact,
  ``stable`` column) over tau x controller, or tau x mu per controller when mu is swept.
* ``robustness``: fraction of (perturbed) platforms still stable vs tau, per controller.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["write_figures", "value_map_figure", "stability_figure", "robustness_figure"]


def _ok(r: dict[str, Any]) -> bool:
    return not r.get("error") and not r.get("diverged")


def _distinct(rows, key) -> list:
    return sorted({r.get(key) for r in rows if r.get(key) is not None})


def _wave_axis(rows) -> str | None:
    for key in ("frequency_rad_s", "tp_s", "hs_m", "height_m"):
        if len(_distinct(rows, key)) >= 2:
            return key
    return None


def _floor_names(rows) -> list[str]:
    for r in rows:
        names = [k[:-5] for k in r if k.endswith("_pp_m") and not k.endswith("_sig_pp_m")]
        if not names:  # a spectral sweep's rows: no ranges, every floor has an RMS accel
            names = [k[:-15] for k in r if k.endswith("_accel_rms_m_s2")]
        if names:
            return names
    return []


def _actuator_columns(rows) -> list[str]:
    """``act<j>_control_range_n`` for j = 1..m when the rows have them (m > 1), else []."""
    keys = {k for r in rows for k in r}
    cols = []
    while f"act{len(cols) + 1}_control_range_n" in keys:
        cols.append(f"act{len(cols) + 1}_control_range_n")
    return cols


def _mean_grid(rows, xkey, ykey, vkey, pred=_ok):
    xs, ys = _distinct(rows, xkey), _distinct(rows, ykey)
    acc = np.zeros((len(ys), len(xs)))
    cnt = np.zeros((len(ys), len(xs)))
    xi = {v: i for i, v in enumerate(xs)}
    yi = {v: i for i, v in enumerate(ys)}
    for r in rows:
        v = r.get(vkey)
        if pred(r) and v is not None and math.isfinite(float(v)):
            acc[yi[r[ykey]], xi[r[xkey]]] += float(v)
            cnt[yi[r[ykey]], xi[r[xkey]]] += 1
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.array(xs), np.array(ys), np.where(cnt > 0, acc / np.maximum(cnt, 1), np.nan)


_LABELS = {"tau_s": "tau (s)", "frequency_rad_s": "wave frequency (rad/s)", "tp_s": "Tp (s)",
           "hs_m": "Hs (m)", "height_m": "wave height H (m)", "mu": "mu"}


def _edges(v: np.ndarray, lower: float | None = None) -> np.ndarray:
    """Cell edges around the values ``v``; clipped at ``lower`` (the delay axis: >= 0)."""
    if v.size == 1:
        e = np.array([v[0] - 0.5, v[0] + 0.5]) if v[0] == 0 else v[0] * np.array([0.9, 1.1])
    else:
        mid = 0.5 * (v[1:] + v[:-1])
        e = np.concatenate([[v[0] - (mid[0] - v[0])], mid, [v[-1] + (v[-1] - mid[-1])]])
    return e if lower is None else np.maximum(e, lower)


def _tau_axis(ax) -> None:
    """Delays are >= 0: the tau axis starts at 0 at the lowest."""
    lo, hi = ax.get_xlim()
    ax.set_xlim(max(lo, 0.0), hi)


def value_map_figure(rows, vkey: str, title: str, unit: str):
    """Map of column ``vkey`` over tau x the swept wave axis, one panel per controller,
    all panels on ONE colour scale (same norm, one colour bar; logarithmic when the
    values span more than a decade); without a wave axis, lines vs tau on one shared
    y scale. Returns the matplotlib Figure."""
    import matplotlib.pyplot as plt
    from matplotlib.colors import LogNorm, Normalize

    ctls = _distinct(rows, "controller")
    yaxis = _wave_axis(rows)
    fig, axes = plt.subplots(1, len(ctls), figsize=(4.2 * len(ctls) + 1, 3.8), squeeze=False,
                             sharey=yaxis is None)
    grids = {}
    for ctl in ctls:
        mine = [r for r in rows if r["controller"] == ctl]
        grids[ctl] = _mean_grid(mine, "tau_s", "controller" if yaxis is None else yaxis, vkey)
    finite = np.concatenate([g[2][np.isfinite(g[2])] for g in grids.values()])
    log = bool(finite.size) and finite.min() > 0 and finite.max() > 10 * finite.min()
    pc = None
    for ax, ctl in zip(axes[0], ctls, strict=True):
        x, y, z = grids[ctl]
        if yaxis is None:
            ax.plot(x, z[0], "o-")
            ax.set_ylabel(f"{title} ({unit})")
            if log:
                ax.set_yscale("log")
        else:
            if finite.size:
                lo, hi = float(finite.min()), float(finite.max())
                norm = LogNorm(lo, hi) if log else Normalize(lo, hi if hi > lo else lo + 1.0)
            else:
                norm = None
            pc = ax.pcolormesh(_edges(x, lower=0.0), _edges(y), np.ma.masked_invalid(z),
                               norm=norm, shading="flat", cmap="viridis")
            ax.set_ylabel(_LABELS.get(yaxis, yaxis))
        ax.set_xlabel("tau (s)")
        ax.set_title(ctl, fontsize=10)
        ax.grid(True, lw=0.3)
        _tau_axis(ax)
    fig.suptitle(f"{title}: mean over the other inputs (blank: diverged or failed)",
                 fontsize=10)
    fig.tight_layout()
    if pc is not None:  # after tight_layout: one bar for all panels, same scale
        fig.colorbar(pc, ax=axes[0].tolist(), label=f"{unit}")
    return fig


def _map(plt, rows, vkey, title, unit, path):
    fig = value_map_figure(rows, vkey, title, unit)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _stable(r) -> bool:
    return bool(r.get("stable")) and not r.get("error")


def _fraction_grid(rows, xkey, ykey):
    valid = [r for r in rows if not r.get("error")]
    for r in valid:
        r["_s"] = 1.0 if r.get("stable") else 0.0
    x, y, z = _mean_grid(valid, xkey, ykey, "_s", pred=lambda r: True)
    for r in valid:
        del r["_s"]
    return x, y, z


def write_figures(rows: list[dict[str, Any]], out: str | Path) -> dict[str, Path]:
    """Write the figures for the table ``rows`` into ``out``; returns name -> path."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    rows = [dict(r) for r in rows]
    files: dict[str, Path] = {}
    good = [r for r in rows if not r.get("error")]
    if not good:
        return files
    floors = _floor_names(good)
    if floors:
        top = floors[-1]
        irregular = any(r.get("wave_kind") in ("jonswap", "pm") for r in good)
        key = f"{top}_sig_pp_m" if irregular else f"{top}_pp_m"
        what = "significant peak-to-peak" if irregular else "peak-to-peak"
        files["amplitude_map"] = out / "amplitude_map.png"
        _map(plt, good, key, f"{top} {what}", "m", files["amplitude_map"])
    files["force_range_map"] = out / "force_range_map.png"
    if any(r.get("control_range_n") is not None for r in good):
        _map(plt, good, "control_range_n", "control-force range u_r" + (
            " (largest actuator)" if _actuator_columns(good) else ""), "N",
            files["force_range_map"])
    else:  # a spectral sweep: the significant range 4 sigma instead
        _map(plt, good, "control_sig_pp_n", "control-force significant range (4 sigma)", "N",
             files["force_range_map"])
    for j in range(1, len(_actuator_columns(good)) + 1):  # several actuators: one map each
        files[f"force_range_map_act{j}"] = out / f"force_range_map_act{j}.png"
        _map(plt, good, f"act{j}_control_range_n", f"actuator {j} control-force range",
             "N", files[f"force_range_map_act{j}"])

    path = out / "stability_region.png"
    fig = stability_figure(good)
    fig.savefig(path, dpi=110, bbox_inches="tight")
    plt.close(fig)
    files["stability_region"] = path

    path = out / "robustness.png"
    fig = robustness_figure(good)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    files["robustness"] = path
    return files


def stability_figure(good):
    """Fraction of cases with the linear loop stable (exact) over tau x controller, or
    tau x mu per controller when mu is swept; colour scale 0..1. Returns the Figure."""
    import matplotlib.pyplot as plt

    mus = _distinct(good, "mu")
    ctls = _distinct(good, "controller")
    if len(mus) >= 2:
        fig, axes = plt.subplots(1, len(ctls), figsize=(4.2 * len(ctls) + 1, 3.8),
                                 squeeze=False)
        for ax, ctl in zip(axes[0], ctls, strict=True):
            x, y, z = _fraction_grid([r for r in good if r["controller"] == ctl], "tau_s", "mu")
            pc = ax.pcolormesh(_edges(x, lower=0.0), _edges(y), np.ma.masked_invalid(z),
                               vmin=0, vmax=1, cmap="RdYlGn", shading="flat")
            ax.set_title(ctl, fontsize=10)
            ax.set_xlabel("tau (s)")
            ax.set_ylabel("mu")
            _tau_axis(ax)
        fig.colorbar(pc, ax=axes[0].tolist(), label="fraction stable")
    else:
        fig, ax = plt.subplots(figsize=(7, 1.2 + 0.45 * len(ctls)))
        x, y, z = _fraction_grid(good, "tau_s", "controller")
        pc = ax.pcolormesh(_edges(x, lower=0.0), np.arange(len(y) + 1) - 0.5,
                           np.ma.masked_invalid(z), vmin=0, vmax=1, cmap="RdYlGn",
                           shading="flat")
        ax.set_yticks(range(len(y)), list(y))
        ax.set_xlabel("tau (s)")
        _tau_axis(ax)
        fig.colorbar(pc, ax=ax, label="fraction stable")
    fig.suptitle("stability region: fraction of cases with the linear loop stable at tau "
                 "(exact)", fontsize=9)
    return fig


def robustness_figure(good):
    """Fraction of (perturbed) platforms stable vs tau, one line per controller."""
    import matplotlib.pyplot as plt

    ctls = _distinct(good, "controller")
    fig, ax = plt.subplots(figsize=(6.5, 4))
    n_plat = len(_distinct(good, "sample"))
    for ctl in ctls:
        x, _, z = _fraction_grid([r for r in good if r["controller"] == ctl], "tau_s",
                                 "controller")
        ax.plot(x, z[0], "o-", label=ctl, ms=3)
    ax.set_xlabel("tau (s)")
    ax.set_ylabel("fraction stable")
    ax.set_ylim(-0.03, 1.03)
    ax.grid(True, lw=0.3)
    _tau_axis(ax)
    ax.legend(fontsize=8)
    ax.set_title(f"robustness: fraction of {n_plat} platform sample(s) stable vs delay",
                 fontsize=10)
    fig.tight_layout()
    return fig
