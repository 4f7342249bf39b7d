"""The sweep package's layout: its modules (config, cases, worker, backends, storage) behind
the names ``jacketctl.studies.sweep`` has always exported, loaded without the heavy
dependencies, and the batching of simulations into backend tasks."""

from __future__ import annotations

import subprocess
import sys

from hypothesis import given
from hypothesis import strategies as st

from jacketctl.studies import sweep
from jacketctl.studies.sweep import backends, cases, config, storage, worker

#: name -> the module that defines it: what callers (the CLI, scripts, the README) import
#: from ``jacketctl.studies.sweep``.
HOME = {
    "SweepConfigError": config, "WaveAxes": config, "MonteCarlo": config,
    "DesignSettings": config, "SpectralSettings": config, "METHODS": config,
    "SweepConfig": config, "load_config": config,
    "config_from_dict": config, "resolve_preset_path": config, "WAVE_KINDS": config,
    "REDESIGN": config, "DESIGNED": config, "RANGE_AXES": config,
    "Case": cases, "build_cases": cases, "MAX_CASES": cases,
    "read_results": storage, "copy_config": storage,
    "SweepResult": sweep, "run_sweep": sweep,
}


def test_the_package_keeps_every_public_name():
    assert set(sweep.__all__) <= set(HOME)
    for name, home in HOME.items():
        assert getattr(sweep, name) is getattr(home, name), name
    # the exact stability check the tests of the delay margin compare against
    assert sweep._stability is worker.stability


def test_importing_the_sweep_loads_no_heavy_dependency():
    heavy = ("pyarrow", "pandas", "dask", "distributed", "joblib", "tqdm", "matplotlib",
             "numba", "cvxpy", "scipy", "tomli_w", "threadpoolctl")
    code = ("import sys, jacketctl.studies.sweep\n"
            f"print(','.join(m for m in {heavy!r} if m in sys.modules))\n")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert r.stdout.strip() == "", r.stdout


@given(st.lists(st.integers(), max_size=60), st.integers(1, 12))
def test_batches_cover_the_tasks_in_order(tasks, size):
    chunks = list(backends.batches(iter(tasks), size))  # lazy: any iterable, chunk lists
    assert all(isinstance(c, list) for c in chunks)
    assert [t for c in chunks for t in c] == tasks
    assert all(len(c) == size for c in chunks[:-1])
    assert all(1 <= len(c) <= size for c in chunks)
    assert len(chunks) == -(-len(tasks) // size)


def test_assembled_table_later_part_wins_case_order_and_column_order(tmp_path):
    from jacketctl.studies.sweep import storage

    parts = tmp_path / "parts"
    storage.write_part(parts, [{"case_id": "b", "tau_s": 0.1, "error": "boom"},
                               {"case_id": "z", "tau_s": 9.0, "error": None}])  # not wanted
    storage.write_part(parts, [{"case_id": "a", "tau_s": 0.0, "floor1_pp_m": 1.0,
                                "error": None, "wall_s": 0.5}])
    storage.write_part(parts, [{"case_id": "b", "tau_s": 0.1, "floor1_pp_m": 2.0,
                                "error": None, "wall_s": 0.25}])  # the retry: wins
    (parts / "part-99999999999999999999-1.parquet").write_text("damaged")  # ignored
    table = storage.assemble_table(parts, {"a": 0, "b": 1})
    rows = table.to_pylist()
    assert [r["case_id"] for r in rows] == ["a", "b"]
    assert [r["case_index"] for r in rows] == [0, 1]
    assert rows[1]["floor1_pp_m"] == 2.0 and rows[1]["error"] is None
    assert table.column_names == storage.column_order(
        [{"case_id": "a", "tau_s": 0.0, "floor1_pp_m": 1.0, "error": None, "wall_s": 0.5}])
    assert storage.finished_cases(parts) == {"a": False, "b": False, "z": False}
