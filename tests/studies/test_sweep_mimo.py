"""Sweeps of a several-actuator platform (the 4-mode, 2-TMD test preset, 12 states): m x n
gains as gain_<r>_<c> columns, per-actuator act<j>_ metrics beside the one-actuator names
(which hold the largest actuator's), the exact MIMO margin per case, per-TMD Monte Carlo
rescaling, case ids that hold the second TMD and the gain file, resumption, figures. The
oracles are the Python API (simulate + measure, delay_analysis) run independently of the
sweep, the mesh samples of the run and the physics of a consistent TMD (KT = mT wT^2)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from jacketctl.analysis.margin import delay_analysis
from jacketctl.io.designfile import save_design
from jacketctl.io.gains import GainError
from jacketctl.model.forces import NoForce
from jacketctl.model.platform import ConsistencyWarning
from jacketctl.model.presets import get_preset
from jacketctl.simulation.kernel import simulate
from jacketctl.simulation.metrics import measure
from jacketctl.studies.sweep import (
    SweepConfigError,
    build_cases,
    config_from_dict,
    read_results,
    run_sweep,
)
from jacketctl.studies.sweep.cases import perturbed_platform
from jacketctl.studies.sweep.storage import figure_columns
from jacketctl.synthesis.sfc import design_sfc

DATA = Path(__file__).resolve().parents[1] / "_data"
PRESET = str(DATA / "platform4_2tmd.toml")
DURATION, WINDOW = 4.0, (2.0, 4.0)


@pytest.fixture(scope="module")
def setup(tmp_path_factory):
    """(directory, preset, platform, SFC gain (2, 12), its gain file)."""
    d = tmp_path_factory.mktemp("mimo")
    preset = get_preset(PRESET)
    P = preset.platform
    K = design_sfc(P, mu=0.8).gain
    assert K.shape == (2, 12) and not np.allclose(K[0], K[1])
    path = d / "k2.toml"
    save_design(path, gain=K, kind="sfc", mu=0.8)
    return d, preset, P, K, path


def _cfg(gain_file, **changes):
    data = {"name": "mimo", "preset": PRESET, "duration_s": DURATION,
            "window_s": list(WINDOW), "batch_size": 2,
            "grid": {"controller": [str(gain_file), "passive"], "tau_s": [0.0, 0.01]}}
    data.update(changes)
    return config_from_dict(data)


@pytest.fixture(scope="module")
def swept(setup):
    d, preset, P, K, path = setup
    out = d / "out"
    res = run_sweep(_cfg(path), out, n_jobs=1, figures=True)
    return res, out


def test_columns_gains_and_metrics_equal_the_python_api(setup, swept):
    _, preset, P, K, path = setup
    res, out = swept
    assert res.n_cases == 4 and res.n_failed == 0
    rows = read_results(out).to_pylist()
    cols = set(rows[0])
    gains = {f"gain_{r}_{c}" for r in (1, 2) for c in range(1, 13)}
    assert gains <= cols and not any(c.startswith("gain_") and c.count("_") == 1
                                     for c in cols)  # no ambiguous gain_12
    per = {f"act{j}_{k}" for j in (1, 2) for k in (
        "control_range_n", "control_rms_n", "stroke_range_m", "stroke_rms_m")}
    assert per <= cols and "act3_control_range_n" not in cols
    assert {"control_range_n", "control_rms_n", "stroke_range_m", "stroke_rms_m",
            "delay_margin_s", "stable"} <= cols
    row = next(r for r in rows if r["controller"] == str(path) and r["tau_s"] == 0.01)
    for r, c in np.ndindex(K.shape):  # row r + 1, column c + 1 of the matrix
        assert row[f"gain_{r + 1}_{c + 1}"] == K[r, c]
    # the oracle: the Python API, independently of the sweep
    A, B, D = P.matrices()
    run = simulate(A, B, D, K, 0.01, duration=DURATION, force=preset.wave_force(P))
    S = P.stroke_matrix()
    met = measure(run, P.output_matrix(), S, WINDOW)
    for j in range(2):
        for name, arr in (("control_range_n", met.control_range_by_actuator),
                          ("control_rms_n", met.control_rms_by_actuator),
                          ("stroke_range_m", met.stroke_range_by_actuator),
                          ("stroke_rms_m", met.stroke_rms_by_actuator)):
            assert row[f"act{j + 1}_{name}"] == pytest.approx(float(arr[j]), rel=1e-12)
    # the one-actuator names hold the largest actuator's (docs/sweep.md)
    for name in ("control_range_n", "control_rms_n", "stroke_range_m", "stroke_rms_m"):
        assert row[name] == pytest.approx(max(row[f"act1_{name}"], row[f"act2_{name}"]),
                                          rel=1e-12)
    for j, name in enumerate(P.floor_names):
        assert row[f"{name}_pp_m"] == pytest.approx(float(met.floors_pp[j]), rel=1e-12)
    # which TMD is which: the mesh samples of each stroke (a lower bound of the exact range)
    t = run.t
    win = (t >= WINDOW[0]) & (t <= WINDOW[1])
    for j in range(2):
        z = run.x[win] @ S[j]
        mesh = float(z.max() - z.min())
        assert mesh <= row[f"act{j + 1}_stroke_range_m"] * (1 + 1e-12)
        assert mesh == pytest.approx(row[f"act{j + 1}_stroke_range_m"], rel=1e-2)
    # the exact MIMO delay margin of the case's loop
    margin = delay_analysis(A, B, K).delay_margin
    assert row["delay_margin_s"] == pytest.approx(margin, rel=1e-12)
    assert row["stable"] is (0.01 < margin)
    passive = next(r for r in rows if r["controller"] == "passive")
    assert all(passive[g] == 0.0 for g in gains)
    assert passive["act1_control_range_n"] == 0.0 == passive["act2_control_range_n"]
    assert passive["act1_stroke_range_m"] > 0.0 and passive["act2_stroke_range_m"] > 0.0


def test_rerun_reuses_every_case(setup, swept):
    d, *_, path = setup
    res, out = swept
    again = run_sweep(_cfg(path), out, n_jobs=1, figures=False)
    assert again.n_run == 0 and again.n_reused == res.n_cases
    drop = ("wall_s",)
    assert [{k: v for k, v in r.items() if k not in drop} for r in again.rows] == \
        [{k: v for k, v in r.items() if k not in drop} for r in res.rows]


def test_figures_have_one_force_map_per_actuator(swept):
    res, out = swept
    for j in (1, 2):
        assert Path(res.files[f"figure_force_range_map_act{j}"]).stat().st_size > 0
    names = read_results(out).column_names
    keep = figure_columns(names)
    assert {"act1_control_range_n", "act2_control_range_n", "control_range_n"} <= set(keep)
    assert "act1_stroke_range_m" not in keep  # the figures' columns only


def test_designed_sfc_is_the_m_input_design(setup, tmp_path):
    _, preset, P, K, path = setup
    cfg = _cfg(path, grid={"controller": ["sfc"], "tau_s": [0.005]},
               design={"cache_dir": str(tmp_path / "cache")})
    res = run_sweep(cfg, tmp_path / "out", n_jobs=1, figures=False)
    row = res.rows[0]
    assert not row["error"]
    G = np.array([[row[f"gain_{r}_{c}"] for c in range(1, 13)] for r in (1, 2)])
    assert np.allclose(G, K, rtol=1e-6, atol=1e-6 * np.abs(K).max())  # design_sfc(P)
    A, B, _ = P.matrices()
    assert row["delay_margin_s"] == pytest.approx(delay_analysis(A, B, G).delay_margin,
                                                  rel=1e-12)


def test_case_ids_hold_the_second_tmd_and_the_gain(setup, tmp_path):
    _, preset, P, K, path = setup
    ids = [c.case_id for c in build_cases(_cfg(path))]
    assert ids == [c.case_id for c in build_cases(_cfg(path))]  # deterministic
    # TMD 2's mass edited in place in a copy of the preset file (the same preset name):
    # every case is another case
    text = Path(PRESET).read_text(encoding="utf-8")
    assert text.count("mT = 234.7415") == 2
    head, tail = text.rsplit("mT = 234.7415", 1)
    (tmp_path / "jacket4.toml").write_text((DATA / "jacket4.toml").read_text())
    copy = tmp_path / "p.toml"
    copy.write_text(text, encoding="utf-8")
    unchanged = [c.case_id for c in build_cases(_cfg(path, preset=str(copy)))]
    assert unchanged == [c.case_id for c in build_cases(_cfg(path, preset=str(copy)))]
    copy.write_text(head + "mT = 250.0" + tail, encoding="utf-8")
    assert get_preset(str(copy)).platform.tmds[1].mT == 250.0
    moved = [c.case_id for c in build_cases(_cfg(path, preset=str(copy)))]
    assert not set(moved) & set(unchanged)
    # the gain file's values are part of the id: edited in place, its cases run again
    g = tmp_path / "k.toml"
    save_design(g, gain=K, kind="sfc", mu=0.8)
    before = build_cases(_cfg(g))
    K2 = K.copy()
    K2[1, 3] *= 1.5  # one entry of the second row
    save_design(g, gain=K2, kind="sfc", mu=0.8)
    after = build_cases(_cfg(g))
    for b, a in zip(before, after, strict=True):
        assert (b.case_id == a.case_id) is (b.inputs["controller"] == "passive")


def test_perturbing_the_second_tmd(setup):
    _, preset, P, K, path = setup
    assert not P.check_consistency()  # both TMDs consistent: KT = mT wT^2, CT = 2 xiT wT mT
    inputs = {"scale_mT@2": 1.2, "scale_KT@2": 0.9, "scale_CT@2": 1.1, "scale_mT": 1.05}
    q = perturbed_platform(preset, inputs, tmd_consistent=True)
    t1, t2 = q.tmds
    assert t2.mT == pytest.approx(1.2 * P.tmds[1].mT, rel=1e-15)
    assert t2.KT == pytest.approx(0.9 * P.tmds[1].KT, rel=1e-15)
    # wT, xiT of each TMD follow its own drawn mT, KT, CT: every TMD stays consistent
    assert not q.check_consistency()
    assert t2.wT == pytest.approx(math.sqrt(t2.KT / t2.mT), rel=1e-3)
    assert t1.wT == pytest.approx(P.tmds[0].wT / math.sqrt(1.05), rel=1e-15)
    loose = perturbed_platform(preset, inputs, tmd_consistent=False)
    assert loose.tmds[1].wT == P.tmds[1].wT
    with pytest.warns(ConsistencyWarning):
        assert any("KT@2" in w for w in loose.check_consistency())
    # a Monte Carlo draw of mT@2 reaches the cases (a column) and their platforms
    cfg = _cfg(path, monte_carlo={"samples": 2, "seed": 1, "include_nominal": False,
                                  "perturb": {"mT@2": 0.2}})
    cases = build_cases(cfg)
    s = {c.inputs["scale_mT@2"] for c in cases}
    assert len(s) == 2 and all(abs(v - 1) <= 0.2 for v in s)
    c = cases[0]
    q = perturbed_platform(preset, c.inputs, False)
    assert q.tmds[1].mT == pytest.approx(c.inputs["scale_mT@2"] * P.tmds[1].mT, rel=1e-15)
    assert q.tmds[0] == P.tmds[0]


def test_spectral_and_one_actuator_gains_are_refused(setup, tmp_path):
    *_, path = setup
    cfg = config_from_dict({"preset": PRESET, "method": "spectral",
                            "wave": {"kind": "jonswap", "hs_m": 8.0, "tp_s": 3.5},
                            "grid": {"controller": [str(path)], "tau_s": [0.01]}})
    with pytest.raises(SweepConfigError, match="2 actuators") as e:
        run_sweep(cfg, tmp_path / "s", n_jobs=1)
    assert "\n" not in str(e.value)
    for ctl in ("paper-sfc", ",".join(["1"] * 12)):
        with pytest.raises(GainError, match="2 actuators"):
            build_cases(_cfg(path, grid={"controller": [ctl], "tau_s": [0.0]}))


# the one-actuator case ids of a sweep made before the several-actuator path (the same
# config gives the same ids: a resumed one-actuator sweep reuses its parts)
M1_IDS = ["a4fb7cb7aa6917f050a3", "fd048caca69f1c320803", "ba4760ca11d37e8eda2e",
          "52b62e3b8d604719f51c", "c2dc9806d738a64a9dd7", "b39f0a632595f4f000e0",
          "f81b370b4f85af9ba2e3", "62f75976410ccf9b644d", "2e07b4729c707af01356",
          "1ffe9e8eb5f1faacd89b", "0777a0f7c8b9ba17cf40", "9329446ff6af9bf02894"]


def test_one_actuator_case_ids_unchanged():
    cfg = config_from_dict({
        "name": "m1", "grid": {"controller": ["paper-sfc", "passive", "sfc"],
                               "tau_s": [0.0, 0.02]},
        "monte_carlo": {"samples": 2, "seed": 3, "tmd_consistent": True,
                        "perturb": {"mT": 0.1, "KT": 0.05, "w1": 0.02}}})
    assert [c.case_id for c in build_cases(cfg)] == M1_IDS
    spectral = config_from_dict({"name": "m1s", "method": "spectral",
                                 "wave": {"kind": "jonswap", "hs_m": 8.0, "tp_s": 3.5},
                                 "grid": {"controller": ["paper-sfc"], "tau_s": [0.01]}})
    assert [c.case_id for c in build_cases(spectral)] == ["931a3e2a6ed7ea26c3de"]


def test_delay_vectors_reach_each_channel(setup, tmp_path):
    _, preset, P, K, path = setup
    cfg = _cfg(path, grid={"controller": [str(path)],
                           "delays_s": [[0.0, 0.02], [0.02, 0.0], [0.03, 0.0]]})
    res = run_sweep(cfg, tmp_path / "out", n_jobs=1, figures=False)
    assert res.n_failed == 0
    rows = {(r["tau1_s"], r["tau2_s"]): r for r in res.rows}
    assert [r["tau_s"] for r in res.rows] == [0.02, 0.02, 0.03]  # the largest delay
    A, B, D = P.matrices()
    force = preset.wave_force(P)

    def api(taus):
        run = simulate(A, B, D, K, taus, duration=DURATION, force=force)
        return measure(run, P.output_matrix(), P.stroke_matrix(), WINDOW)

    met, swapped = api([0.0, 0.02]), api([0.02, 0.0])
    row = rows[(0.0, 0.02)]
    for j in range(2):
        assert row[f"act{j + 1}_control_range_n"] == pytest.approx(
            float(met.control_range_by_actuator[j]), rel=1e-12)
        assert row[f"act{j + 1}_control_range_n"] != pytest.approx(
            float(swapped.control_range_by_actuator[j]), rel=1e-6)
    margin = delay_analysis(A, B, K).delay_margin  # the common-delay margin, ~0.0233 s
    assert 0.02 < margin < 0.03
    assert all(r["delay_margin_s"] == pytest.approx(margin, rel=1e-12) for r in res.rows)
    # tau_1 = 0.03 s beyond the common margin: unstable; the rightmost root's real part is
    # the growth rate of an unforced run (an oracle independent of the collocation)
    bad = rows[(0.03, 0.0)]
    assert bad["stable"] is False and bad["rightmost_root_re_1_s"] > 0.05
    x0 = np.zeros(P.n_states)
    x0[0] = 0.01
    free = simulate(A, B, D, K, [0.03, 0.0], duration=30.0, force=NoForce(), x0=x0)
    nrm = np.linalg.norm(free.x, axis=1)

    def peak(a, b):
        return nrm[(free.t >= a) & (free.t < b)].max()

    growth = math.log(peak(20.0, 30.0) / peak(10.0, 20.0)) / 10.0
    assert growth == pytest.approx(bad["rightmost_root_re_1_s"], rel=0.02)
    assert rows[(0.0, 0.02)]["stable"] is True
    assert rows[(0.0, 0.02)]["rightmost_root_re_1_s"] < 0.0


@pytest.mark.parametrize("grid, extra, match", [
    ({"delays_s": [[0.0, 0.01, 0.02]]}, {}, r"grid.delays_s\[0\]: expected 2 delays"),
    ({"delays_s": [[0.0, 0.01]], "tau_s": [0.02]}, {}, "replace tau_s"),
    ({"delays_s": [[0.0, 0.01], [0.0]]}, {}, "the same length"),
    ({"delays_s": [[0.0, -0.01]]}, {}, r"grid.delays_s\[0\]\[1\]"),
    ({"delays_s": [[0.0, 0.01]]}, {"design": {"redesign": ["tau"]}}, "design.redesign"),
    ({"delays_s": [[0.0, 0.01]]}, {"monte_carlo": {"samples": 2, "ranges": {
        "tau_s": [0.0, 0.1]}}}, "monte_carlo.ranges.tau_s"),
    ({"delays_s": [[0.0, 0.01]]}, {"preset": "paper-calibrated"}, "one actuator"),
])
def test_delay_vector_errors_are_one_line(setup, grid, extra, match):
    *_, path = setup
    with pytest.raises(SweepConfigError, match=match) as e:
        build_cases(_cfg(path, grid={"controller": ["passive"], **grid}, **extra))
    assert "\n" not in str(e.value)
