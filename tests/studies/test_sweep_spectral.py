"""Sweeps with ``method = "spectral"``: the schema's refusals, the case hash (unchanged for the
default method), rows against :func:`spectral_analysis` called directly, the platform's
floors from the jacket description's, statuses of cases without a stationary response,
backends, resumption and the CLI."""

from __future__ import annotations

import json
import math
import re
import sys
from pathlib import Path

import numpy as np
import pytest

from jacketctl.io.gains import parse_gain
from jacketctl.model.presets import get_preset
from jacketctl.model.seas import SeaState
from jacketctl.studies.spectral import spectral_analysis
from jacketctl.studies.sweep import (
    SweepConfigError,
    build_cases,
    config_from_dict,
    read_results,
    run_settings,
    run_sweep,
)

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10
    import tomli as tomllib

#: The sweep of tests/studies/test_sweep.py (method = "simulate", the default).
SIM = {
    "name": "t",
    "duration_s": 20.0,
    "window_s": [10.0, 20.0],
    "batch_size": 3,
    "grid": {"controller": ["paper-sfc", "passive"], "tau_s": [0.0, 0.05]},
    "wave": {"kind": "regular", "frequency_rad_s": [1.7, 1.8]},
    "monte_carlo": {"samples": 2, "seed": 3, "perturb": {"w1": 0.05, "mT": 0.1}},
}
SEA = {"kind": "jonswap", "hs_m": [6.0], "tp_s": [9.0]}
SPEC = {"name": "s", "method": "spectral", "batch_size": 2,
        "grid": {"controller": ["paper-sfc", "passive"], "tau_s": [0.0, 0.03]}, "wave": SEA}
P4 = str(Path(__file__).resolve().parents[1] / "_data" / "platform4.toml")  # 4 modes


def _cfg(base=SPEC, **changes):
    data = json.loads(json.dumps(base))
    for k, v in changes.items():
        if isinstance(v, dict) and isinstance(data.get(k), dict):
            data[k].update(v)
        else:
            data[k] = v
    return config_from_dict(data)


def _table(out):
    return [{k: v for k, v in r.items() if k != "wall_s"} for r in read_results(out).to_pylist()]


# ------------------------------------------------------------------ case hash
def test_simulate_case_hashes_are_unchanged():
    """The ids of method = "simulate" cases are the ones computed before the method key
    existed (hard-coded from that code): resumed sweeps and caches stay valid."""
    ids = [c.case_id for c in build_cases(_cfg(SIM))]
    assert (ids[0], ids[-1]) == ("abb14362831b430bec41", "a5f74b90353d30c997ba")
    sea = {"name": "j", "grid": {"controller": ["paper-sfc"], "tau_s": [0.02]},
           "wave": {"kind": "jonswap", "hs_m": [8.0], "tp_s": [3.5], "seed": [1]}}
    assert build_cases(_cfg(sea))[0].case_id == "ebd34e67e4bdfadedb58"
    # the default written out is the same configuration, the same ids
    assert [c.case_id for c in build_cases(_cfg(SIM, method="simulate"))] == ids
    cfg = _cfg(SIM)
    assert "method" not in run_settings(cfg, get_preset(cfg.preset))


def test_method_and_its_settings_are_in_the_hash():
    cfg = _cfg()
    settings = run_settings(cfg, get_preset(cfg.preset))
    assert settings["method"] == "spectral"
    assert not {"duration_s", "window_s", "dt"} & set(settings)  # no run: not in the id
    ids = {c.case_id for c in build_cases(cfg)}
    assert len(ids) == 4
    for change in ({"storm_duration_s": 3600.0}, {"max_iter": 50}, {"tol": 1e-8},
                   {"relax": 0.5}):
        other = {c.case_id for c in build_cases(_cfg(spectral=change))}
        assert not other & ids, change
    # the same grid simulated: other cases (a resumed directory never mixes them)
    sim = _cfg({**SPEC, "method": "simulate", "duration_s": 20.0})
    assert not {c.case_id for c in build_cases(sim)} & ids
    inputs = build_cases(cfg)[0].inputs
    assert "sea_seed" not in inputs and "components" not in inputs  # no phases


# ------------------------------------------------------------------ schema
@pytest.mark.parametrize("changes, match", [
    ({"method": "fdm"}, "method: "),
    ({"wave": {"kind": "regular", "hs_m": None, "tp_s": None}}, "method: \"spectral\" needs "
     "an irregular sea"),
    ({"wave": {"kind": "none", "hs_m": None, "tp_s": None}}, "got 'none'"),
    ({"duration_s": 300.0}, "duration_s: a time-domain setting"),
    ({"window_s": [0.0, 10.0]}, "window_s: a time-domain setting"),
    ({"dt": 0.001}, "dt: a time-domain setting"),
    ({"wave": {"seed": [1, 2]}}, "wave.seed: method = \"spectral\" integrates"),
    ({"wave": {"components": 32}}, "wave.components: "),
    ({"spectral": {"relax": 0.0}}, r"spectral.relax"),
    ({"spectral": {"max_iter": 0}}, r"spectral.max_iter"),
    ({"spectral": {"storm_duration_s": -1.0}}, r"spectral.storm_duration_s"),
    ({"spectral": {"bogus": 1}}, r"spectral.bogus: unknown key"),
    ({"method": "simulate", "spectral": {"max_iter": 5}}, "spectral: its settings need"),
])
def test_schema_refuses_in_one_line(changes, match):
    data = json.loads(json.dumps(SPEC))
    for k, v in changes.items():
        if isinstance(v, dict):
            data.setdefault(k, {}).update({a: b for a, b in v.items() if b is not None})
            for a in [a for a, b in v.items() if b is None]:
                data[k].pop(a, None)
        else:
            data[k] = v
    with pytest.raises(SweepConfigError, match=match) as e:
        config_from_dict(data, "s.toml")
    assert "\n" not in str(e.value) and "(in s.toml)" in str(e.value)


def test_the_python_configuration_is_checked_too():
    from jacketctl.studies.sweep import SpectralSettings, SweepConfig, WaveAxes

    with pytest.raises(SweepConfigError, match="method"):
        SweepConfig(name="x", method="spectral")  # the default wave is regular
    with pytest.raises(SweepConfigError, match="spectral.tol"):
        SpectralSettings(tol=0.0)
    cfg = SweepConfig(name="x", method="spectral", spectral=SpectralSettings(max_iter=7),
                      wave=WaveAxes(kind="pm", hs_m=(4.0,), tp_s=(9.0,)))
    assert build_cases(cfg)[0].inputs["gamma"] == 1.0 and cfg.spectral.max_iter == 7


# ------------------------------------------------------------------ rows
def _direct(preset_name, ctl, tau, hs, tp, gamma=3.3, kind="jonswap", **kw):
    preset = get_preset(preset_name)
    plat = preset.platform
    K = np.zeros(plat.n_states) if ctl == "passive" else parse_gain(ctl, plat.n_states)
    base = preset.wave_force(plat)
    return spectral_analysis(plat, K, tau, SeaState(kind, hs, tp, gamma), base, **kw), base


def test_rows_equal_spectral_analysis(tmp_path):
    """paper-calibrated (its calibrated floors are not the jacket description's): every
    column not about a floor is spectral_analysis's own number; floors below."""
    res = run_sweep(_cfg(spectral={"storm_duration_s": 3600.0}), tmp_path / "o", n_jobs=1,
                    figures=False)
    assert (res.n_cases, res.n_failed) == (4, 0)
    plat = get_preset("paper-calibrated").platform
    for r in res.rows:
        d, base = _direct("paper-calibrated", r["controller"], r["tau_s"], 6.0, 9.0,
                          duration=3600.0)
        # the floors: the platform's (calibrated mode-1 values), spectral_analysis's default
        jac = spectral_analysis(plat, np.asarray([r[f"gain_{i + 1}"] for i in range(6)]),
                                r["tau_s"], SeaState("jonswap", 6.0, 9.0), base,
                                duration=3600.0, floors="jacket")
        for j in range(3):
            f = f"floor{j + 1}"
            assert (r[f"{f}_std_m"], r[f"{f}_mean_m"], r[f"{f}_expected_max_m"],
                    r[f"{f}_zero_crossing_hz"], r[f"{f}_accel_rms_m_s2"],
                    r[f"{f}_accel_expected_max_m_s2"]) == (
                d.std["floors"][j], d.mean["floors"][j], d.expected_max["floors"][j],
                d.zero_crossing_hz["floors"][j], d.std["accel"][j], d.expected_max["accel"][j])
            assert r[f"{f}_std_m"] < 0.5 * jac.std["floors"][j]  # not the jacket's floor
        assert r["method"] == "spectral" and r["spectral_status"] == "converged"
        assert r["spectral_reason"] is None and r["error"] is None
        assert (r["iterations"], r["converged"]) == (d.iterations, True)
        assert r["power_mean_w"] == d.power_mean_w
        for name, unit in (("control", "n"), ("stroke", "m")):
            assert r[f"{name}_std_{unit}"] == d.std[name]
            assert r[f"{name}_mean_{unit}"] == d.mean[name]
            assert r[f"{name}_sig_pp_{unit}"] == d.significant[f"{name}_sig_pp"]
            assert r[f"{name}_expected_max_{unit}"] == d.expected_max[name]
            assert r[f"{name}_rms_{unit}"] == pytest.approx(
                math.hypot(d.mean[name], d.std[name]), rel=1e-15)
        for j in (1, 2, 3):
            f = f"floor{j}"
            assert r[f"{f}_sig_pp_m"] == pytest.approx(4.0 * r[f"{f}_std_m"], rel=1e-15)
            assert r[f"{f}_rms_m"] >= r[f"{f}_std_m"] > 0.0
            assert r[f"{f}_expected_max_m"] > 3.0 * r[f"{f}_std_m"]
            assert r[f"{f}_accel_rms_g"] == pytest.approx(r[f"{f}_accel_rms_m_s2"] / 9.80665)
        margin = 0.04442
        assert r["delay_margin_s"] == pytest.approx(margin, abs=1e-4) or r["controller"] == \
            "passive"
        assert r["stable"] is True
    cols = read_results(tmp_path / "o").column_names
    for c in ("floor1_rms_m", "floor3_sig_pp_m", "control_rms_n", "stroke_rms_m",
              "floor1_accel_rms_m_s2", "floor1_expected_max_m", "control_expected_max_n",
              "floor1_std_m", "power_mean_w", "iterations", "converged", "spectral_status",
              "delay_margin_s", "stable"):
        assert c in cols, c
    # a time-domain range or a measured maximum is not what the spectral method computes
    for c in ("floor1_pp_m", "floor1_max_m", "control_range_n", "steps", "diverged"):
        assert c not in cols, c


def test_floors_are_the_platforms(tmp_path):
    """Floor columns follow the platform's output map (what a simulated case measures):
    the paper preset's one floor is the TMD level (phi), the jacket description's floor 3."""
    res = run_sweep(_cfg(preset="paper", grid={"tau_s": [0.02]}), tmp_path / "o", n_jobs=1,
                    figures=False)
    for r in res.rows:
        d, base = _direct("paper", r["controller"], 0.02, 6.0, 9.0, floors="jacket")
        assert base.jacket.floors[2].elevation == base.jacket.tmd_elevation
        assert "floor1_std_m" not in r
        for key, col in (("std", "tmd_std_m"), ("expected_max", "tmd_expected_max_m"),
                         ("mean", "tmd_mean_m"), ("zero_crossing_hz", "tmd_zero_crossing_hz")):
            assert r[col] == pytest.approx(getattr(d, key)["floors"][2], rel=1e-9), col
        assert r["tmd_accel_rms_m_s2"] == pytest.approx(d.std["accel"][2], rel=1e-9)
        assert r["tmd_accel_expected_max_m_s2"] == pytest.approx(d.expected_max["accel"][2],
                                                                 rel=1e-9)


def test_floors_equal_to_the_jacket_description_are_taken_as_they_are(tmp_path):
    """A preset whose floors are the jacket description's (the same names, the same
    values): the rows carry spectral_analysis's floor numbers exactly."""
    paper = get_preset("paper")
    F = paper.wave_force(paper.platform).jacket.floor_matrix()
    (tmp_path / "p.toml").write_text(
        'schema = "jacketctl.preset/1"\nname = "p"\nbase = "paper"\n[platform]\nfloors = '
        f'{[[float(v) for v in row] for row in F]!r}\nfloor_names = ["floor1", "floor2", '
        '"floor3"]\n')
    res = run_sweep(_cfg(preset=str(tmp_path / "p.toml"), grid={"tau_s": [0.02]}),
                    tmp_path / "o", n_jobs=1, figures=False)
    assert res.n_failed == 0
    for r in res.rows:
        d, _ = _direct(str(tmp_path / "p.toml"), r["controller"], 0.02, 6.0, 9.0)
        for j in range(3):
            f = f"floor{j + 1}"
            assert r[f"{f}_std_m"] == d.std["floors"][j]
            assert r[f"{f}_mean_m"] == d.mean["floors"][j]
            assert r[f"{f}_sig_pp_m"] == d.significant["floors_sig_pp"][j]
            assert r[f"{f}_expected_max_m"] == d.expected_max["floors"][j]
            assert r[f"{f}_accel_rms_m_s2"] == d.std["accel"][j]
            assert r[f"{f}_accel_expected_max_m_s2"] == d.expected_max["accel"][j]


@pytest.mark.parametrize("preset", ["paper-calibrated", P4], ids=["2-mode", "4-mode"])
def test_floors_option_reports_any_floor_rows(preset):
    """spectral_analysis's ``floors``: the platform's by default; ``"jacket"`` the
    description's, equal to the same rows given explicitly; floors measure, they carry no
    load, so the loads (control force) are the same whatever the floors."""
    p = get_preset(preset)
    plat = p.platform
    base = p.wave_force(plat)
    K = np.zeros(plat.n_states)
    sea = SeaState("jonswap", 6.0, 9.0)
    default = spectral_analysis(plat, K, 0.02, sea, base)
    assert default.floor_names == plat.floor_names
    explicit = spectral_analysis(plat, K, 0.02, sea, base,
                                 floors=(plat.floors, plat.floor_names))
    assert explicit.std == default.std
    jac = spectral_analysis(plat, K, 0.02, sea, base, floors="jacket")
    rows = base.jacket.floor_matrix()
    same = spectral_analysis(plat, K, 0.02, sea, base, floors=(rows, ("a", "b", "c")[:len(rows)]))
    assert jac.std["floors"] == same.std["floors"] and jac.std["control"] == default.std["control"]
    assert jac.floor_names == base.jacket.floor_names
    with pytest.raises(ValueError, match="floors"):
        spectral_analysis(plat, K, 0.02, sea, base, floors=(rows[:, :1], ("x",) * len(rows)))


def test_four_mode_platform_sweep(tmp_path):
    res = run_sweep(_cfg(preset=P4, grid={
        "controller": ["passive"], "tau_s": [0.0]}), tmp_path / "o", n_jobs=1, figures=False)
    (r,) = res.rows
    assert r["error"] is None and r["spectral_status"] == "converged"
    d, base = _direct(P4, "passive", 0.0, 6.0, 9.0, floors="jacket")
    # its deck is the description's deck (the TMD level): the same number either way
    assert base.jacket.floor_names[1] == "deck"
    assert r["deck_std_m"] == pytest.approx(d.std["floors"][1], rel=1e-9)
    assert r["floor1_std_m"] > 0.0 and r["floor1_std_m"] != pytest.approx(
        d.std["floors"][0], rel=1e-3)  # the platform's floor 1 is another output


def test_no_stationary_response_is_a_row_not_a_failure(tmp_path):
    """Beyond the delay margin the equivalent loop is unstable; one iteration cannot
    converge: rows with their status and reason (as a diverged run is a row), nothing
    counted as failed, the other cases computed."""
    res = run_sweep(_cfg(grid={"controller": ["paper-sfc"], "tau_s": [0.0, 0.05]}),
                    tmp_path / "a", n_jobs=1)
    assert res.n_failed == 0
    rows = {r["tau_s"]: r for r in res.rows}
    assert rows[0.0]["spectral_status"] == "converged"
    bad = rows[0.05]
    assert bad["spectral_status"] == "unstable" and "unstable" in bad["spectral_reason"]
    assert bad["error"] is None and bad["stable"] is False and bad.get("floor1_std_m") is None
    (on_disk,) = [r for r in read_results(tmp_path / "a").to_pylist() if r["tau_s"] == 0.05]
    assert on_disk["floor1_std_m"] is None and on_disk["spectral_status"] == "unstable"
    assert rows[0.0]["stable"] is True
    assert (tmp_path / "a" / "figures" / "amplitude_map.png").stat().st_size > 1000
    one = run_sweep(_cfg(grid={"controller": ["paper-sfc"], "tau_s": [0.0]},
                         spectral={"max_iter": 1}), tmp_path / "b", n_jobs=1, figures=False)
    (r,) = one.rows
    assert (r["spectral_status"], r["converged"], r["iterations"]) == ("not_converged",
                                                                        False, 1)
    assert "did not converge" in r["spectral_reason"] and r["error"] is None
    assert one.n_failed == 0


def test_monte_carlo_samples_are_their_platforms(tmp_path):
    cfg = _cfg(grid={"controller": ["passive"], "tau_s": [0.0]},
               monte_carlo={"samples": 2, "seed": 1, "perturb": {"w1": 0.1}})
    res = run_sweep(cfg, tmp_path / "o", n_jobs=1, figures=False)
    assert res.n_failed == 0 and len(res.rows) == 2
    drawn = [r for r in res.rows if r["sample"] == 1][0]
    assert drawn["scale_w1"] != 1.0
    assert drawn["floor1_std_m"] != res.rows[0]["floor1_std_m"]


# ------------------------------------------------------------------ backends, resuming
def test_backends_give_the_same_table_and_resume(tmp_path):
    cfg = _cfg()
    serial = run_sweep(cfg, tmp_path / "serial", n_jobs=1, figures=False)
    joblib = run_sweep(cfg, tmp_path / "joblib", n_jobs=2, figures=False)
    assert serial.n_run == joblib.n_run == 4
    assert _table(tmp_path / "serial") == _table(tmp_path / "joblib")
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=False,
                                  dashboard_address=":0") as cluster, \
            distributed.Client(cluster) as client:
        dask = run_sweep(cfg, tmp_path / "dask", backend="dask", client=client, figures=False)
    assert dask.n_run == 4
    a, b = _table(tmp_path / "serial"), _table(tmp_path / "dask")
    for ra, rb in zip(a, b, strict=True):
        assert ra.keys() == rb.keys()
        for k in ra:
            if isinstance(ra[k], float):  # threaded BLAS of in-process workers: last bit
                assert ra[k] == pytest.approx(rb[k], rel=1e-12, abs=0.0), k
            else:
                assert ra[k] == rb[k], k
    again = run_sweep(cfg, tmp_path / "serial", n_jobs=1, figures=False)
    assert (again.n_run, again.n_reused) == (0, 4)
    assert _table(tmp_path / "serial") == a
    longer = run_sweep(_cfg(spectral={"storm_duration_s": 7200.0}), tmp_path / "serial",
                       n_jobs=1, figures=False)
    assert (longer.n_run, longer.n_reused) == (4, 0)


# ------------------------------------------------------------------ CLI
def test_cli_sweep_spectral(tmp_path, capsys):
    from jacketctl.cli import main

    cfg = tmp_path / "s.toml"
    cfg.write_text('name = "c"\nmethod = "spectral"\n[grid]\ncontroller = ["passive", '
                   '"paper-sfc"]\ntau_s = [0.01]\n[wave]\nkind = "pm"\nhs_m = 4.0\n'
                   'tp_s = [7.0, 9.0]\n[spectral]\nstorm_duration_s = 3600.0\n')
    out = tmp_path / "res"
    assert main(["sweep", str(cfg), "--out", str(out), "--json", "--no-figures",
                 "--jobs", "1"]) == 0
    doc = json.loads(capsys.readouterr().out)
    for key in ("schema", "version", "name", "method", "out", "backend", "cases", "run",
                "reused", "failed", "designs", "wall_s", "files", "errors", "warnings"):
        assert key in doc, key
    assert (doc["method"], doc["cases"], doc["run"], doc["failed"]) == ("spectral", 4, 4, 0)
    rows = read_results(out).to_pylist()
    assert {r["gamma"] for r in rows} == {1.0} and all(r["method"] == "spectral" for r in rows)
    d, _ = _direct("paper-calibrated", "paper-sfc", 0.01, 4.0, 7.0, gamma=1.0, kind="pm",
                   duration=3600.0)
    (r,) = [r for r in rows if r["controller"] == "paper-sfc" and r["tp_s"] == 7.0]
    assert r["control_expected_max_n"] == d.expected_max["control"]
    assert json.loads((out / "summary.json").read_text())["settings"]["method"] == "spectral"
    assert main(["sweep", str(out / "config.toml"), "--out", str(out), "--json",
                 "--no-figures", "--jobs", "1"]) == 0
    assert json.loads(capsys.readouterr().out)["reused"] == 4
    bad = tmp_path / "b.toml"
    bad.write_text('method = "spectral"\nduration_s = 300.0\n[wave]\nkind = "jonswap"\n'
                   'hs_m = 4.0\ntp_s = 9.0\n')
    assert main(["sweep", str(bad), "--json", "--out", str(tmp_path / "never")]) == 2
    lines = capsys.readouterr()
    assert json.loads(lines.out)["error"].startswith("jacketctl: error: duration_s: a "
                                                     "time-domain setting")
    assert len(lines.err.strip().splitlines()) == 1
    assert not (tmp_path / "never").exists()


def test_the_documented_example_is_a_valid_spectral_sweep():
    text = (Path(__file__).resolve().parents[2] / "docs" / "sweep.md").read_text()
    (block,) = [b for b in re.findall(r"```toml\n(.*?)```", text, re.S) if "spectral" in b]
    cfg = config_from_dict(tomllib.loads(block))
    assert cfg.method == "spectral" and len(build_cases(cfg)) == 2 * 5 * 3 * 4
