"""Fault injection on a Dask sweep: a worker process killed mid-sweep and the driver
interrupted; re-running the same sweep (resume is automatic) must end with the table of a
clean run: the same row count, the same set of case hashes, the same numbers, and no case
stored twice in ``parts/``.

The faults happen at fixed points of the driver (the 3rd and the 6th finished task), not at
wall-clock times, so the test is deterministic on any machine."""

from __future__ import annotations

import json
import os
import signal
import time

import pytest

import jacketctl.studies.sweep as sweep_pkg
from jacketctl.studies.sweep import build_cases, config_from_dict, read_results, run_sweep

distributed = pytest.importorskip("distributed")

CFG = {
    "name": "faults",
    "duration_s": 40.0,
    "window_s": [20.0, 40.0],
    "batch_size": 2,
    "grid": {"controller": ["paper-sfc", "passive"], "tau_s": [0.0, 0.02, 0.04]},
    "wave": {"kind": "regular", "frequency_rad_s": [1.7, 1.8]},
    "monte_carlo": {"samples": 2, "seed": 5, "perturb": {"w1": 0.05}},
}
KILL_AT, INTERRUPT_AT = 3, 6  # finished tasks (parts written) at which the faults happen


def _cfg():
    return config_from_dict(json.loads(json.dumps(CFG)))


def _rows(out):
    return {r["case_id"]: {k: v for k, v in r.items() if k != "wall_s"}
            for r in read_results(out).to_pylist()}


def _part_case_ids(out):
    import pyarrow.parquet as pq

    ids = []
    for p in sorted((out / "parts").glob("part-*.parquet")):
        ids += pq.read_table(p).column("case_id").to_pylist()
    return ids


def _scheduler_tasks(client) -> int:
    return client.run_on_scheduler(lambda dask_scheduler: len(dask_scheduler.tasks))


def _cluster():
    # real worker processes (a kill is a real SIGKILL of a process), restarted by their nanny
    return distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                    dashboard_address=":0")


def test_killed_worker_and_interrupted_client_resume_to_the_clean_table(tmp_path, monkeypatch):
    cfg = _cfg()
    n_cases = len(build_cases(cfg))
    n_tasks = -(-n_cases // cfg.batch_size)
    assert n_tasks > INTERRUPT_AT + 2  # tasks are left to run after the interrupt

    clean = run_sweep(cfg, tmp_path / "clean", backend="local", n_jobs=1, figures=False)
    assert clean.n_failed == 0 and clean.n_run == n_cases

    out = tmp_path / "faulty"
    real_write = sweep_pkg.write_part
    written = {"n": 0}
    killed: list[int] = []

    with _cluster() as cluster, distributed.Client(cluster) as client:
        pids = client.run(os.getpid)  # worker address -> pid

        def faulty_write(parts, rows):
            written["n"] += 1
            if written["n"] == INTERRUPT_AT:
                # the client dies with this task's rows in memory, not yet on disk
                raise KeyboardInterrupt
            real_write(parts, rows)
            if written["n"] == KILL_AT:
                pid = sorted(pids.values())[0]
                os.kill(pid, signal.SIGKILL)  # its running task is lost with it
                killed.append(pid)

        monkeypatch.setattr(sweep_pkg, "write_part", faulty_write)
        kept = None
        try:
            run_sweep(cfg, out, backend="dask", client=client, figures=False)
        except KeyboardInterrupt as e:
            # an interactive session keeps the traceback (sys.last_traceback), and with it
            # the driver's frames: the tasks must be released anyway, not at garbage collection
            kept = e
        assert isinstance(kept, KeyboardInterrupt)
        monkeypatch.setattr(sweep_pkg, "write_part", real_write)
        assert killed  # the kill happened before the interrupt
        # the interrupted driver cancelled its tasks: nothing of it is left on the cluster
        # the interrupted driver released its tasks: none is left on the scheduler (the
        # release is asynchronous: wait for it, boundedly; a leak never drains)
        deadline = time.monotonic() + 20.0
        while _scheduler_tasks(client) and time.monotonic() < deadline:
            time.sleep(0.05)
        assert _scheduler_tasks(client) == 0
        on_disk = len(_part_case_ids(out))
        assert on_disk == (INTERRUPT_AT - 1) * cfg.batch_size  # the 6th task's rows were lost

    # the same sweep again, on a new cluster (a new `jacketctl sweep` run): resumes
    with _cluster() as cluster, distributed.Client(cluster) as client:
        again = run_sweep(cfg, out, backend="dask", client=client, figures=False)
    assert (again.n_cases, again.n_reused, again.n_run) == (n_cases, on_disk,
                                                            n_cases - on_disk)
    assert again.n_failed == 0

    ids = _part_case_ids(out)
    assert len(ids) == len(set(ids)) == n_cases  # nothing stored twice, nothing lost
    a, b = _rows(tmp_path / "clean"), _rows(out)
    assert len(read_results(out).to_pylist()) == n_cases
    assert set(a) == set(b) == {c.case_id for c in build_cases(cfg)}
    for cid, ra in a.items():
        rb = b[cid]
        assert ra.keys() == rb.keys()
        for k, v in ra.items():
            if isinstance(v, float) and isinstance(rb[k], float):
                assert rb[k] == pytest.approx(v, rel=1e-12, abs=0.0), k
            else:
                assert rb[k] == v, k
