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
    chunks = backends.batches(tasks, size)
    assert [t for c in chunks for t in c] == tasks
    assert all(len(c) == size for c in chunks[:-1])
    assert all(1 <= len(c) <= size for c in chunks)
    assert len(chunks) == -(-len(tasks) // size)
