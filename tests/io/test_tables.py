"""``to_dataframe()`` of the results (jacketctl.io.tables): the frames hold the results' own
numbers under unit-suffixed columns, and without pandas there is one line naming the extra."""

import json
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

import jacketctl
from jacketctl.analysis.margin import delay_analysis
from jacketctl.io.gains import NAMED_GAINS
from jacketctl.io.tables import MISSING_PANDAS, PandasMissingError, flat_rows, require_pandas
from jacketctl.model.presets import get_preset
from jacketctl.simulation.metrics import Metrics
from jacketctl.studies import compare, delay_conditions, reproduce
from jacketctl.studies.sweep import SweepResult, config_from_dict, read_results, run_sweep

RESULTS = Path(__file__).resolve().parents[2] / "docs" / "results"
PLAT = get_preset("paper").platform
A, B, _ = PLAT.matrices()
K = np.asarray(NAMED_GAINS["paper-sfc"], dtype=float)

METRICS = Metrics(window=(10.0, 20.0), floors_pp=np.array([0.1, 0.2, 0.3]),
                  floors_rms=np.array([0.04, 0.07, 0.11]), control_range=5e4,
                  control_rms=1e4, stroke_range=2.0, stroke_rms=0.6)
COMPARE = {"rows": [
    {"controller": "LQR", "tau_s": 0.0, "floors_pp_m": [0.1, 0.2, 0.3],
     "control_range_n": 4e4, "diverged": False, "delay_margin_s": 0.09,
     "stroke_range_m": 1.5, "sigma_peak": None, "boundary_layer": None,
     "diverged_at_s": None, "stroke_limit_hit": None, "saturated_fraction": None},
    {"controller": "ISMC", "tau_s": 0.05, "floors_pp_m": [0.4, 0.5, 0.6],
     "control_range_n": 6e4, "diverged": True, "delay_margin_s": None,
     "stroke_range_m": 2.5, "sigma_peak": 3.0, "boundary_layer": 0.2,
     "diverged_at_s": 12.5, "stroke_limit_hit": True, "saturated_fraction": 0.25},
]}


def _json(name):
    return json.loads((RESULTS / name).read_text())


# ------------------------------------------------------------------ the helper
def test_flat_rows_spreads_lists_and_dicts():
    rows, cols = flat_rows(
        [{"a": 1.0, "f": [2.0, 3.0], "c": {"bessel-legendre": 4.0, "jensen": 5.0}},
         {"a": None, "f": [6.0, 7.0, 8.0], "c": {}}],
        [("a", "a_s"), ("f", "floor{i}_pp_m"), ("c", "certified_{k}_s")])
    assert cols == ["a_s", "floor1_pp_m", "floor2_pp_m", "floor3_pp_m",
                    "certified_bessel_legendre_s", "certified_jensen_s"]  # in spec order
    assert rows[0] == {"a_s": 1.0, "floor1_pp_m": 2.0, "floor2_pp_m": 3.0,
                       "certified_bessel_legendre_s": 4.0, "certified_jensen_s": 5.0}
    assert rows[1] == {"a_s": None, "floor1_pp_m": 6.0, "floor2_pp_m": 7.0, "floor3_pp_m": 8.0}


@given(st.lists(st.lists(st.floats(allow_nan=False), max_size=5), max_size=6))
def test_flat_rows_keeps_every_list_entry_in_order(lists):
    rows, cols = flat_rows([{"v": v, "n": j} for j, v in enumerate(lists)],
                           [("n", "n"), ("v", "v{i}_m")])
    width = max((len(v) for v in lists), default=0)
    assert cols == (["n"] if lists else []) + [f"v{i + 1}_m" for i in range(width)]
    for j, (r, v) in enumerate(zip(rows, lists, strict=True)):
        assert r == {"n": j, **{f"v{i + 1}_m": x for i, x in enumerate(v)}}


def test_require_pandas_without_pandas_is_one_line_naming_the_extra(monkeypatch):
    monkeypatch.setitem(sys.modules, "pandas", None)  # import pandas -> ImportError
    with pytest.raises(ImportError) as e:
        require_pandas()
    assert isinstance(e.value, PandasMissingError)
    assert str(e.value) == MISSING_PANDAS and "\n" not in MISSING_PANDAS
    assert "pip install 'jacketctl[pandas]'" in MISSING_PANDAS


def test_the_pandas_extra_exists():
    text = (Path(__file__).resolve().parents[2] / "pyproject.toml").read_text()
    extras = text.split("[project.optional-dependencies]")[1].split("\n[")[0]
    assert any(line.startswith("pandas = [") and '"pandas>=' in line
               for line in extras.splitlines())


# ------------------------------------------------------------------ the results
def test_metrics_frame_is_the_floor_measures():
    df = METRICS.to_dataframe(["deck", "middle", "base"])
    assert list(df.columns) == ["floor", "peak_to_peak_m", "rms_m"]
    assert list(df["floor"]) == ["deck", "middle", "base"]
    assert np.array_equal(df["peak_to_peak_m"].to_numpy(), METRICS.floors_pp)
    assert np.array_equal(df["rms_m"].to_numpy(), METRICS.floors_rms)
    assert list(METRICS.to_dataframe()["floor"]) == [1, 2, 3]
    with pytest.raises(ValueError, match="3 outputs"):
        METRICS.to_dataframe(["a", "b"])


def test_delay_analysis_frame_is_the_crossings():
    res = delay_analysis(A, B, K, tau_max=1.0)
    assert len(res.crossings) >= 2
    df = res.to_dataframe()
    assert list(df.columns) == ["tau_s", "omega_rad_s", "direction"]
    assert list(df.itertuples(index=False, name=None)) == [
        (c.tau, c.omega, c.direction) for c in res.crossings]
    assert df["tau_s"].iloc[0] == res.delay_margin
    assert df["direction"].iloc[0] == "destabilising"


def test_compare_frame_is_the_rows():
    df = compare.to_dataframe(COMPARE)
    assert list(df.columns) == ["controller", "tau_s", "floor1_pp_m", "floor2_pp_m",
                                "floor3_pp_m", "control_range_n", "stroke_range_m",
                                "diverged", "delay_margin_s", "diverged_at_s", "sigma_peak",
                                "boundary_layer", "stroke_limit_hit", "saturated_fraction"]
    for (_, row), r in zip(df.iterrows(), COMPARE["rows"], strict=True):
        assert [row[f"floor{i + 1}_pp_m"] for i in range(3)] == r["floors_pp_m"]
        for k in ("controller", "tau_s", "control_range_n", "stroke_range_m", "diverged"):
            assert row[k] == r[k]
    assert np.isnan(df["delay_margin_s"].iloc[1]) and df["delay_margin_s"].iloc[0] == 0.09


def test_delay_conditions_frame_is_the_designs():
    res = _json("delays.json")
    df = delay_conditions.to_dataframe(res)
    assert len(df) == len(res["designs"])
    for (_, row), r in zip(df.iterrows(), res["designs"], strict=True):
        assert row["name"] == r["name"]
        assert row["delay_margin_s"] == r["delay_margin_s"]
        assert row["certified_bessel_legendre_s"] == r["certified_delay_s"]["bessel-legendre"]
        assert row["certified_mu0_jensen_s"] == r["certified_delay_mu0_s"]["jensen"]
        assert [row[f"tau0_floor{i}_pp_m"] for i in (1, 2, 3)] == r["tau0_floors_pp_m"]
        assert row["tau0_control_range_n"] == r["tau0_control_range_n"]


@pytest.mark.parametrize("table", sorted(reproduce.TABLE_COLUMNS))
def test_reproduce_frames_are_its_tables(table):
    res = _json("results.json")
    df = reproduce.to_dataframe(res, table)
    assert len(df) == len(res[table]) > 0
    assert all(c.islower() and " " not in c for c in df.columns)
    for (_, row), r in zip(df.iterrows(), res[table], strict=True):
        assert row["controller"] == r["controller"]
        if "floors_pp_m" in r:
            assert [row[f"floor{i + 1}_pp_m"] for i in range(3)] == r["floors_pp_m"]
            assert row["tau_s"] == r["tau_s"] and row["flagged"] == r["flagged"]
        if table == "certified_delays":
            assert row["certified_wirtinger_s"] == r["wirtinger"]
    with pytest.raises(ValueError, match="table"):
        reproduce.to_dataframe(res, "table9")


def test_sweep_frame_is_its_table(tmp_path):
    cfg = config_from_dict({"name": "t", "preset": "paper-calibrated", "duration_s": 5.0,
                            "grid": {"controller": ["passive"], "tau_s": [0.0, 0.05]},
                            "wave": {"kind": "none"}})
    res = run_sweep(cfg, tmp_path / "o", n_jobs=1, figures=False)
    df = res.to_dataframe()
    assert list(df.columns) == read_results(tmp_path / "o").column_names
    assert list(df["tau_s"]) == [r["tau_s"] for r in res.rows] == [0.0, 0.05]
    assert list(df["case_id"]) == [r["case_id"] for r in res.rows]


def test_loop_metrics_frame():
    run = jacketctl.ClosedLoop(PLAT, K, 0.02).simulate(5.0, force="harmonic:1e4:1.8:1")
    m = run.metrics()
    df = m.to_dataframe(PLAT.floor_names)
    assert np.array_equal(df["peak_to_peak_m"].to_numpy(), m.floors_pp)


@pytest.mark.parametrize("make", [
    lambda: METRICS.to_dataframe(),
    lambda: delay_analysis(A, B, K, tau_max=0.2).to_dataframe(),
    lambda: compare.to_dataframe(COMPARE),
    lambda: delay_conditions.to_dataframe(_json("delays.json")),
    lambda: reproduce.to_dataframe(_json("results.json"), "table2"),
    lambda: SweepResult(out=Path("."), n_cases=1, n_run=1, n_reused=0, n_failed=0,
                        n_designs=0, files={}, wall_s=0.0, backend="local",
                        rows=[{"case_index": 0, "tau_s": 0.0}]).to_dataframe(),
], ids=["metrics", "delay_analysis", "compare", "delays", "reproduce", "sweep"])
def test_every_frame_without_pandas_is_one_line(make, monkeypatch):
    make()  # works with pandas
    monkeypatch.setitem(sys.modules, "pandas", None)
    with pytest.raises(PandasMissingError, match=r"^to_dataframe\(\) needs pandas: pip install "
                                                 r"'jacketctl\[pandas\]'$"):
        make()
