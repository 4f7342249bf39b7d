"""The (tau_1, tau_2) stability map of a two-actuator loop (4-mode, 2-TMD test preset, its
SFC gain). Oracles independent of the map's own code path: the line tau_1 = tau_2 meets the
sampled crossing curves at the exact common-delay margin of the m x m determinant; each curve
point is a root of det(j w I - A - B diag(e^{-j w tau_i}) K) (numpy, by its smallest singular
value); the grid labels agree with loop_stability_delays (adaptive collocation) at random
points of an asymmetric box, and along the axes with the loop-at-a-time margins."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from hypothesis import assume, given
from hypothesis import strategies as st
from threadpoolctl import threadpool_limits

from jacketctl.analysis.margin import (
    NotStabilisingError,
    delay_analysis,
    loop_at_a_time_margins,
    loop_stability_delays,
)
from jacketctl.model.presets import get_preset
from jacketctl.studies.delay_map import (
    MapRangeError,
    compute_delay_map,
    curve_pieces,
    delay_map,
    ray_boundary,
    write_delay_map,
)
from jacketctl.synthesis.sfc import design_sfc

PRESET = Path(__file__).resolve().parents[1] / "_data" / "platform4_2tmd.toml"
BOX = (0.05, 0.11)  # asymmetric: a transposed grid or swapped axes would show
GRID = (6, 5)


@pytest.fixture(scope="module")
def loop():
    P = get_preset(str(PRESET)).platform
    A, B, _ = P.matrices()
    K = design_sfc(P, mu=0.8).gain
    return A, B, K


@pytest.fixture(scope="module")
def data(loop):
    return compute_delay_map(*loop, *BOX, GRID)


def test_the_common_delay_line_meets_the_curves_at_the_exact_margin(loop, data):
    A, B, K = loop
    tm = delay_analysis(A, B, K).delay_margin
    assert data.common_margin == tm and tm < min(BOX)
    assert data.ray_boundary is not None
    # the curves' own resolution (the segment that crosses the line), and far finer in fact
    assert abs(data.ray_boundary - tm) <= data.ray_tolerance
    assert data.ray_boundary == pytest.approx(tm, rel=1e-5)


def test_every_curve_point_puts_a_root_on_the_imaginary_axis(loop, data):
    A, B, K = loop
    n = A.shape[0]
    pts = data.curves[np.isfinite(data.curves[:, 0])]
    assert len(pts) > 50
    scale = np.linalg.norm(A, 2) + np.linalg.norm(B @ K, 2)
    for t1, t2, w in pts[:: max(1, len(pts) // 40)]:
        Z = np.diag(np.exp(-1j * w * np.array([t1, t2])))
        M = 1j * w * np.eye(n) - A - B @ Z @ K
        smin = np.linalg.svd(M, compute_uv=False)[-1]
        assert smin <= 1e-9 * scale, (t1, t2, w, smin)
        assert 0.0 <= t1 <= BOX[0] and 0.0 <= t2 <= BOX[1]


def test_grid_labels_agree_with_the_delay_vector_stability(loop, data):
    A, B, K = loop
    assert data.tau1.size == GRID[0] and data.tau2.size == GRID[1]
    assert data.stable.shape == (GRID[1], GRID[0])
    assert 0.0 < data.stable_fraction < 1.0
    rng = np.random.default_rng(14)
    picks = {(int(i), int(j)) for i, j in zip(rng.integers(0, GRID[1], 6),
                                               rng.integers(0, GRID[0], 6), strict=True)}
    labels = set()
    for i, j in sorted(picks):
        with threadpool_limits(limits=1):  # small eigenproblems: threads only contend
            ref = loop_stability_delays(A, B, K, (data.tau1[j], data.tau2[i]))
        assert ref.settled
        assert bool(data.stable[i, j]) == ref.stable, (data.tau1[j], data.tau2[i])
        assert data.abscissa[i, j] == pytest.approx(ref.spectral_abscissa, abs=1e-9)
        labels.add(ref.stable)
    assert labels == {True, False}  # both kinds of point checked


def test_the_axes_follow_the_loop_at_a_time_margins(loop):
    A, B, K = loop
    lat = loop_at_a_time_margins(A, B, K)
    m1, m2 = lat.channel_margins
    d = compute_delay_map(A, B, K, 2.0 * m1, 1.3 * m2, (7, 5))
    assert d.channel_margins == (m1, m2) and d.difference == lat.difference
    for t, ok in zip(d.tau1, d.stable[0], strict=True):  # tau_2 = 0: channel 1 alone
        if abs(t - m1) > 0.02 * m1:
            assert ok == (t < m1), t
    for t, ok in zip(d.tau2, d.stable[:, 0], strict=True):  # tau_1 = 0: channel 2 alone
        if abs(t - m2) > 0.02 * m2:
            assert ok == (t < m2), t


def test_ray_boundary_of_hand_made_curves():
    nan = [np.nan] * 3
    c = np.array([[0.1, 0.3, 1.0], [0.3, 0.1, 1.0], nan, [0.05, 0.07, 2.0], [0.07, 0.03, 2.0],
                  nan, [0.02, 0.02, 3.0]])
    assert len(curve_pieces(c)) == 3
    t, seg = ray_boundary(c[:5])
    assert t == pytest.approx(0.05 + 0.02 / 3) and seg == pytest.approx(np.hypot(0.02, 0.04))
    assert ray_boundary(c) == (0.02, 0.0)
    assert ray_boundary(c[:1]) == (None, None)


def test_figure_and_files(loop, data, tmp_path):
    fig, d2 = delay_map(*loop, *BOX, (3, 3))
    ax = fig.axes[0]
    assert ax.get_xlabel().startswith("tau_1") and len(ax.get_lines()) >= 3
    assert d2.common_margin == data.common_margin
    paths = write_delay_map(data, tmp_path / "m")
    assert sorted(Path(p).name for p in paths.values()) == \
        ["delay_map.csv", "delay_map.json", "delay_map.png"]
    assert Path(paths["figure"]).stat().st_size > 5000

    def no_nan(x):
        raise AssertionError(f"non-strict JSON: {x}")

    doc = json.loads(Path(paths["json"]).read_text(), parse_constant=no_nan)
    assert doc["schema"] == 1 and "version" in doc
    assert doc["grid"] == list(GRID) and doc["stable_fraction"] == data.stable_fraction
    assert np.array_equal(np.array(doc["stable"]), data.stable)
    assert sum(len(p) for p in doc["curves"]) == np.isfinite(data.curves[:, 0]).sum()
    rows = Path(paths["csv"]).read_text().splitlines()
    assert rows[0] == "tau1_s,tau2_s,abscissa_per_s,stable" and len(rows) == 1 + 30
    t1, t2, ab, st = rows[-1].split(",")
    assert (float(t1), float(t2), float(ab), int(st)) == \
        (BOX[0], BOX[1], data.abscissa[-1, -1], int(data.stable[-1, -1]))


def test_bad_input(loop):
    A, B, K = loop
    with pytest.raises(ValueError, match="exactly two actuators"):
        compute_delay_map(A, B[:, 0], K[0], 0.1, 0.1)
    with pytest.raises(ValueError, match="tau1_max"):
        compute_delay_map(A, B, K, 0.0, 0.1)
    with pytest.raises(ValueError, match="grid"):
        compute_delay_map(A, B, K, 0.1, 0.1, 1)
    with pytest.raises(MapRangeError, match="at most"):
        compute_delay_map(A, B, K, 0.1, 5.0)
    with pytest.raises(NotStabilisingError):
        compute_delay_map(A, B, -K * 50.0, 0.1, 0.1, 2)


def test_a_coarse_curve_still_meets_the_line_within_its_stated_resolution(loop, data):
    coarse = compute_delay_map(*loop, *BOX, (2, 2), curve_points=100)
    assert coarse.ray_boundary != pytest.approx(data.common_margin, rel=1e-3)  # coarse indeed
    assert abs(coarse.ray_boundary - data.common_margin) <= coarse.ray_tolerance


def test_a_common_margin_the_curves_miss_is_flagged(loop, data, monkeypatch):
    import jacketctl.studies.delay_map as dm

    assert data.warnings == ()
    monkeypatch.setattr(dm.delay, "crossing_curves_2", lambda *a, **k: np.zeros((0, 3)))
    blind = dm.compute_delay_map(*loop, *BOX, (2, 2))
    assert blind.ray_boundary is None and blind.common_margin == data.common_margin
    assert len(blind.warnings) == 1 and "meets no sampled crossing curve" in blind.warnings[0]
    assert blind.summary()["warnings"] == list(blind.warnings)


# the paper's wave pair is off the dispersion relation (docs/model.md): warned, expected here
@pytest.mark.filterwarnings("ignore::jacketctl.model.waves.WaveSteepnessWarning")
def test_the_worked_example_preset_is_what_the_notebook_says():
    """docs/mimo_example.ipynb's premises: the packaged preset four-modes-two-tmds has two
    TMDs, at the deck tuned to mode 1 and on floor 1 tuned to mode 2, of the paper's TMD
    mass in total, so the one-TMD platform it is compared with has the same total mass."""
    from jacketctl.model.platform import Platform, Tmd

    pre = get_preset("four-modes-two-tmds")
    two = pre.platform
    assert two.n_actuators == 2 and two.n_states == 12 and two.n_modes == 4
    t1, t2 = two.tmds
    deck, floor1 = (two.floor_names.index(n) for n in ("deck", "floor1"))
    assert t1.phi == tuple(two.floors[deck]) and t2.phi == tuple(two.floors[floor1])
    assert (t1.wT, t2.wT) == (two.w[0], two.w[1])
    paper_mass = get_preset("paper").platform.mT
    assert t1.mT + t2.mT == pytest.approx(paper_mass, rel=1e-12)
    one = Platform.from_tmds(two.w, two.xi, [Tmd.tuned(t1.phi, mT=t1.mT + t2.mT, wT=t1.wT,
                                                       xiT=t1.xiT)],
                             floors=two.floors, floor_names=two.floor_names)
    assert one.n_actuators == 1 and one.mT == t1.mT + t2.mT
    # the same modes, so the same wave force on both (its modal shapes are the modes')
    assert pre.wave_force(platform=one) == pre.wave_force(platform=two)


@given(st.lists(st.floats(0.0, 1.0), min_size=4, max_size=4))
def test_ray_boundary_is_the_exact_meeting_point_of_a_straight_segment(xy):
    p, q = np.array(xy[:2]), np.array(xy[2:])
    dp, dq = p[0] - p[1], q[0] - q[1]
    assume(dp * dq < 0.0 and abs(dp - dq) > 1e-6)
    t, seg = ray_boundary(np.array([[*p, 1.0], [*q, 1.0]]))
    f = dp / (dp - dq)
    assert t == pytest.approx(p[0] + f * (q[0] - p[0]), abs=1e-12)
    assert t == pytest.approx(p[1] + f * (q[1] - p[1]), abs=1e-9)  # on the line t1 = t2
    assert min(p[0], q[0]) - 1e-12 <= t <= max(p[0], q[0]) + 1e-12
    assert seg == pytest.approx(np.hypot(*(q - p)))
