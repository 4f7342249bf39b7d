"""Figure logic (Agg, no files): compare.png's colours, sweep maps' shared scales."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.collections import QuadMesh  # noqa: E402
from matplotlib.colors import to_rgba  # noqa: E402

from jacketctl.studies.compare import compare_figure  # noqa: E402
from jacketctl.studies.sweep_figures import (  # noqa: E402
    robustness_figure,
    stability_figure,
    value_map_figure,
)


def _compare_result():
    rows = []
    names = ["passive", "bare", "SFC (published)", "LQR", "Hinf-SF", "DOFC", "ISMC", "NLC",
             "Predictor SFC (h = tau)", "Predictor SFC (h = 0.1 s)"]
    for i, name in enumerate(names):
        for tau in (0.0, 0.02, 0.04):
            rows.append({"controller": name, "tau_s": tau, "diverged": False,
                         "floors_pp_m": [0.1 * (i + 1)], "control_range_n": 1e4 * (i + 1)})
    return {"rows": rows}, names


def test_compare_force_panel_uses_the_legend_colours():
    result, names = _compare_result()
    fig = compare_figure(result)
    ax1, ax2 = fig.axes[:2]
    legend = {t.get_text(): to_rgba(h.get_color())
              for t, h in zip(ax1.get_legend().get_texts(), ax1.get_legend().legend_handles,
                              strict=True)}
    assert set(legend) == set(names)
    force_lines = {ln.get_label(): to_rgba(ln.get_color()) for ln in ax2.get_lines()}
    assert set(force_lines) == set(names) - {"passive", "bare"}
    for name, colour in force_lines.items():
        assert colour == legend[name], name
    assert len(set(legend.values())) == len(names)  # distinct colours
    plt.close(fig)


def _sweep_rows(with_mu: bool = False):
    rows = []
    for ci, ctl in enumerate(("ddsfc", "paper-sfc", "passive")):
        for tau in (0.0, 0.02, 0.04):
            for w in (1.6, 1.8):
                for mu in ((0.4, 0.8) if with_mu else (0.8,)):
                    rows.append({"controller": ctl, "tau_s": tau, "frequency_rad_s": w,
                                 "mu": mu, "sample": 0, "diverged": False, "error": "",
                                 "stable": tau < 0.03 or ci == 0,
                                 # controllers' values differ by decades: a per-panel
                                 # scale would hide it
                                 "floor3_pp_m": (0.1 + tau + w) * 10.0 ** ci,
                                 "control_range_n": 0.0 if ctl == "passive" else 5e4 + tau})
    return rows


def _meshes(fig):
    """The data meshes (not the colour bar's)."""
    return [c for ax in fig.axes if ax.get_xlabel() == "tau (s)" for c in ax.collections
            if isinstance(c, QuadMesh)]


def test_sweep_maps_share_one_colour_scale_and_no_negative_delay():
    rows = _sweep_rows()
    for key in ("floor3_pp_m", "control_range_n"):
        fig = value_map_figure(rows, key, key, "unit")
        meshes = _meshes(fig)
        assert len(meshes) == 3
        clims = {m.get_clim() for m in meshes}
        assert len(clims) == 1, clims
        lo, hi = clims.pop()
        vals = [r[key] for r in rows]
        assert np.isclose(lo, min(vals)) and np.isclose(hi, max(vals))
        for ax in fig.axes:
            if ax.get_xlabel() == "tau (s)":
                assert ax.get_xlim()[0] >= 0.0
        for m in meshes:  # cells start at tau = 0, not before
            assert m.get_coordinates()[..., 0].min() >= 0.0
        plt.close(fig)


def test_sweep_line_figures_have_no_negative_delay_axis():
    rows = _sweep_rows(with_mu=True)
    for fig in (stability_figure(rows), robustness_figure(rows),
                value_map_figure([dict(r, frequency_rad_s=1.8) for r in rows],
                                 "floor3_pp_m", "amp", "m")):
        taxes = [ax for ax in fig.axes if ax.get_xlabel() == "tau (s)"]
        assert taxes
        for ax in taxes:
            assert ax.get_xlim()[0] >= 0.0
        for m in _meshes(fig):
            assert m.get_coordinates()[..., 0].min() >= 0.0
        plt.close(fig)
