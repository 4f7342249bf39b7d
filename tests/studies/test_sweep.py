"""Sweeps: configuration, cases, backends (local and Dask give the same table), resumption,
failure recording, outputs, CLI."""

from __future__ import annotations

import json
import math

import pytest

from jacketctl.studies.sweep import (
    SweepConfigError,
    build_cases,
    config_from_dict,
    read_results,
    run_sweep,
)

BASE = {
    "name": "t",
    "duration_s": 20.0,
    "window_s": [10.0, 20.0],
    "batch_size": 3,
    "grid": {"controller": ["paper-sfc", "passive"], "tau_s": [0.0, 0.05]},
    "wave": {"kind": "regular", "frequency_rad_s": [1.7, 1.8]},
    "monte_carlo": {"samples": 2, "seed": 3, "perturb": {"w1": 0.05, "mT": 0.1}},
}


def _cfg(**changes):
    data = json.loads(json.dumps(BASE))
    for k, v in changes.items():
        if isinstance(v, dict) and isinstance(data.get(k), dict):
            data[k].update(v)
        else:
            data[k] = v
    return config_from_dict(data)


def _table(out):
    return [{k: v for k, v in r.items() if k != "wall_s"} for r in read_results(out).to_pylist()]


def test_cases_grid_times_samples_and_stable_ids():
    cfg = _cfg()
    cases = build_cases(cfg)
    assert len(cases) == 2 * 2 * 2 * 2  # samples x controllers x frequencies x delays
    assert len({c.case_id for c in cases}) == len(cases)
    again = build_cases(_cfg())
    assert [c.case_id for c in cases] == [c.case_id for c in again]
    nominal = [c for c in cases if c.inputs["sample"] == 0]
    assert all(c.inputs["scale_w1"] == 1.0 and c.inputs["scale_mT"] == 1.0 for c in nominal)
    drawn = {c.inputs["scale_w1"] for c in cases if c.inputs["sample"] == 1}
    assert len(drawn) == 1 and abs(drawn.pop() - 1.0) <= 0.05  # one platform per sample
    assert all(c.inputs["height_m"] == pytest.approx(12.19) for c in cases)  # preset's H
    # a longer run is another case
    assert build_cases(_cfg(duration_s=30.0))[0].case_id != cases[0].case_id


@pytest.mark.parametrize("changes, match", [
    ({"bogus": 1}, "bogus: unknown key"),
    ({"grid": {"tau_s": [-0.1]}}, r"grid.tau_s\[0\]"),
    ({"grid": {"mu": [0.5, 0.8]}}, "grid.mu: mu enters the designs only"),
    ({"wave": {"kind": "jonswap"}}, "wave.hs_m"),
    ({"wave": {"kind": "swell"}}, "wave.kind"),
    ({"monte_carlo": {"distribution": "cauchy"}}, "monte_carlo.distribution"),
    ({"monte_carlo": {"perturb": {"w9": 0.1}}}, "monte_carlo.perturb.w9"),
    ({"design": {"redesign": ["platfrom"]}}, "design.redesign"),
    ({"window_s": [10.0, 50.0]}, "window_s: ends at 50"),
    ({"batch_size": 0}, "batch_size"),
])
def test_config_errors_name_the_field(changes, match):
    with pytest.raises(SweepConfigError, match=match) as e:
        build_cases(_cfg(**changes))
    assert "\n" not in str(e.value)


def test_dask_backend_equals_local(tmp_path):
    distributed = pytest.importorskip("distributed")
    cfg = _cfg()
    local = run_sweep(cfg, tmp_path / "local", backend="local", n_jobs=2, figures=False)
    assert local.n_failed == 0 and local.n_run == 16
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=False,
                                  dashboard_address=":0") as cluster, \
            distributed.Client(cluster) as client:
        dask = run_sweep(cfg, tmp_path / "dask", backend="dask", client=client, figures=False)
    assert dask.n_run == 16
    a, b = _table(tmp_path / "local"), _table(tmp_path / "dask")
    assert len(a) == len(b)
    for ra, rb in zip(a, b, strict=True):
        assert ra.keys() == rb.keys()
        for k in ra:
            if isinstance(ra[k], float) and isinstance(rb[k], float):
                # identical in practice; a last-bit LAPACK difference under heavy machine
                # load (threaded BLAS in the in-process workers) is tolerated, nothing more
                assert ra[k] == pytest.approx(rb[k], rel=1e-12, abs=0.0), k
            else:
                assert ra[k] == rb[k], k


def test_resume_skips_finished_cases(tmp_path):
    out = tmp_path / "out"
    first = run_sweep(_cfg(grid={"tau_s": [0.0]}), out, n_jobs=1, figures=False)
    assert (first.n_run, first.n_reused) == (8, 0)
    before = {r["case_id"]: r for r in _table(out)}
    # an extended configuration runs only the new delay's cases
    second = run_sweep(_cfg(), out, n_jobs=1, figures=False)
    assert (second.n_cases, second.n_run, second.n_reused) == (16, 8, 8)
    after = {r["case_id"]: r for r in _table(out)}
    for cid, r in before.items():
        assert {k: v for k, v in after[cid].items() if k != "case_index"} == \
            {k: v for k, v in r.items() if k != "case_index"}
    # an interrupted sweep (a task's part lost) re-runs exactly those cases
    parts = sorted((out / "parts").glob("part-*.parquet"))
    lost = len(read_rows(parts[-1]))
    parts[-1].unlink()
    third = run_sweep(_cfg(), out, n_jobs=1, figures=False)
    assert (third.n_run, third.n_reused) == (lost, 16 - lost)
    assert {r["case_id"] for r in _table(out)} == set(after)


def read_rows(path):
    import pyarrow.parquet as pq

    return pq.read_table(path).to_pylist()


def test_failing_case_is_recorded_and_the_others_run(tmp_path):
    # DDSFC redesigned at each delay cannot be designed at tau = 0: that case fails alone
    cfg = _cfg(grid={"controller": ["passive", "ddsfc"], "tau_s": [0.0]},
               design={"redesign": ["tau"], "cache_dir": str(tmp_path / "cache")},
               monte_carlo={"samples": 0}, wave={"frequency_rad_s": [1.8]})
    res = run_sweep(cfg, tmp_path / "out", n_jobs=1, figures=False)
    rows = {r["controller"]: r for r in res.rows}
    assert res.n_failed == 1
    assert "design delay must be > 0" in rows["ddsfc"]["error"]
    assert rows["passive"]["error"] is None and rows["passive"]["floor1_pp_m"] > 0
    again = run_sweep(cfg, tmp_path / "out", n_jobs=1, figures=False)
    assert again.n_run == 0  # recorded failures are not retried unless asked
    retry = run_sweep(cfg, tmp_path / "out", n_jobs=1, figures=False, retry_failed=True)
    assert retry.n_run == 1


def test_outputs_metrics_and_figures(tmp_path):
    # frequency_rad_s belongs to a regular wave
    with pytest.raises(SweepConfigError, match="wave.height_m"):
        _cfg(wave={"kind": "jonswap", "hs_m": [8.0], "tp_s": [3.5]})
    data = json.loads(json.dumps(BASE))
    data["wave"] = {"kind": "jonswap", "hs_m": [8.0], "tp_s": [3.5, 4.0], "seed": [1],
                    "components": 32}
    data["monte_carlo"] = {"samples": 0}
    res = run_sweep(config_from_dict(data), tmp_path / "o", n_jobs=1)
    table = read_results(tmp_path / "o")
    cols = set(table.column_names)
    for c in ("case_id", "controller", "tau_s", "hs_m", "tp_s", "gamma", "sea_seed",
              "floor1_pp_m", "floor3_sig_pp_m", "floor3_rms_m", "floor3_max_m",
              "control_range_n", "control_rms_n", "stable", "delay_margin_s", "error"):
        assert c in cols
    assert (tmp_path / "o" / "results.csv").read_text().splitlines()[0].startswith(
        "case_index,case_id")
    for name in ("amplitude_map", "force_range_map", "stability_region", "robustness"):
        assert (tmp_path / "o" / "figures" / f"{name}.png").stat().st_size > 1000
    sfc = [r for r in res.rows if r["controller"] == "paper-sfc"]
    # the published gain's exact delay margin is 0.0444 s: stable at 0 and 0.05 s is not
    assert all(r["delay_margin_s"] == pytest.approx(0.04442, abs=1e-4) for r in sfc)
    assert {r["tau_s"]: r["stable"] for r in sfc} == {0.0: True, 0.05: False}
    names = table.column_names  # the accelerations: new columns after the old ones
    assert names.index("floor1_accel_peak_m_s2") > names.index("stable")
    for r in res.rows:
        for f in ("floor1", "floor3"):
            assert 0 < r[f"{f}_accel_rms_m_s2"] <= r[f"{f}_accel_peak_m_s2"]
            assert r[f"{f}_accel_peak_g"] == pytest.approx(r[f"{f}_accel_peak_m_s2"] / 9.80665)
            assert r[f"{f}_accel_rms_g"] == pytest.approx(r[f"{f}_accel_rms_m_s2"] / 9.80665)
        assert r["floor3_sig_pp_m"] <= r["floor3_pp_m"] + 1e-12
        assert r["floor3_max_m"] <= r["floor3_pp_m"] + 1e-12 or r["floor3_max_m"] > 0
        assert math.isfinite(r["control_rms_n"])


def test_cli_sweep(tmp_path, capsys):
    from jacketctl.cli import main

    cfg = tmp_path / "s.toml"
    cfg.write_text('name = "c"\nduration_s = 10.0\nwindow_s = [5.0, 10.0]\n'
                   '[grid]\ncontroller = ["passive"]\ntau_s = [0.0, 0.01]\n[wave]\n'
                   'kind = "none"\n')
    out = tmp_path / "res"
    assert main(["sweep", str(cfg), "--out", str(out), "--json", "--no-figures",
                 "--jobs", "1"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["schema"] == 1 and "version" in doc
    assert (doc["cases"], doc["run"], doc["failed"]) == (2, 2, 0)
    assert (out / "config.toml").exists() and (out / "results.parquet").exists()
    bad = tmp_path / "b.toml"
    bad.write_text('[grid]\ntau_s = "x"\n')
    assert main(["sweep", str(bad), "--json"]) == 2
    lines = capsys.readouterr()
    assert json.loads(lines.out)["error"].startswith("jacketctl: error: grid.tau_s")
    assert len(lines.err.strip().splitlines()) == 1
    assert main(["sweep", str(cfg), "--scheduler", "tcp://x:1"]) == 2


def test_preset_file_relative_to_the_sweep_config(tmp_path, monkeypatch):
    """A sweep config may name a preset file, relative to the config; paths inside the
    preset file are relative to the preset file. Same rows as the packaged preset."""
    from importlib import resources

    from jacketctl.model.presets import preset_path
    from jacketctl.model.waves import DEFAULT_JACKET
    from jacketctl.studies.sweep import load_config

    (tmp_path / "cfg" / "presets").mkdir(parents=True)
    (tmp_path / "jackets").mkdir()
    (tmp_path / "jackets" / "j.toml").write_text(
        (resources.files("jacketctl") / "data" / DEFAULT_JACKET).read_text())
    text = preset_path("paper-calibrated").read_text()
    text = text.replace("[wave]\n", '[wave]\nsource = "../../jackets/j.toml"\n', 1)
    (tmp_path / "cfg" / "presets" / "p.toml").write_text(text)
    body = ('duration_s = 10.0\nwindow_s = [5.0, 10.0]\n[grid]\ncontroller = ["passive", '
            '"paper-sfc"]\ntau_s = [0.0]\n[wave]\nkind = "regular"\n')
    (tmp_path / "cfg" / "s.toml").write_text('preset = "presets/p.toml"\n' + body)
    (tmp_path / "cfg" / "ref.toml").write_text('preset = "paper-calibrated"\n' + body)
    run_dir = tmp_path / "elsewhere"
    run_dir.mkdir()
    monkeypatch.chdir(run_dir)
    cfg = load_config(tmp_path / "cfg" / "s.toml")
    assert cfg.preset == str((tmp_path / "cfg" / "presets" / "p.toml").resolve())
    rows = {}
    for name in ("s", "ref"):
        run_sweep(load_config(tmp_path / "cfg" / f"{name}.toml"), tmp_path / name, n_jobs=1,
                  figures=False)
        rows[name] = sorted((r["controller"], r["floor1_pp_m"], r["floor3_pp_m"],
                             r["control_range_n"], r["error"])
                            for r in read_results(tmp_path / name).to_pylist())
    assert rows["s"] == rows["ref"] and len(rows["s"]) == 2
    assert all(r[4] is None and r[1] > 0 for r in rows["s"])


def test_case_warnings_are_columns_and_printed_once(tmp_path, capfd):
    """A steep regular wave warns per case: the row records it (the same whichever worker
    ran the case), worker processes do not print it, the CLI prints each distinct one once."""
    from jacketctl.cli import main

    cfg = tmp_path / "w.toml"
    cfg.write_text('name = "w"\nduration_s = 4.0\nwindow_s = [2.0, 4.0]\nbatch_size = 1\n'
                   '[grid]\ncontroller = ["paper-sfc"]\ntau_s = [0.0, 0.01, 0.02]\n[wave]\n'
                   'kind = "regular"\nfrequency_rad_s = [1.7, 1.8]\n')
    assert main(["sweep", str(cfg), "--out", str(tmp_path / "o"), "--no-figures",
                 "--jobs", "2"]) == 0
    err = capfd.readouterr().err
    rows = read_results(tmp_path / "o").to_pylist()
    assert all("steepness" in r["warnings"] for r in rows)  # every case, not the first only
    assert len({r["warnings"] for r in rows}) == 2  # one message per wave frequency
    printed = [ln for ln in err.splitlines() if "steepness" in ln]
    assert len(printed) == 2 and all(ln.startswith("jacketctl: warning: ") for ln in printed)
    assert "WaveSteepnessWarning" not in err  # no worker's raw Python warning
