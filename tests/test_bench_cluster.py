"""CI's small cluster sweep: ``benchmarks/bench_cluster.py`` at a tiny size (the 10 000-run
measurement is run by hand). Checks its bookkeeping, never its timings: every case once,
distinct case hashes, no error, and the re-run of the same command resumes to the same table
with nothing to run."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("distributed")
pytest.importorskip("psutil")
ROOT = Path(__file__).resolve().parents[1]


def test_small_cluster_sweep_end_to_end(tmp_path):
    out = tmp_path / "cluster.json"
    env = {**os.environ, "PYTHONWARNINGS": "ignore"}
    r = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "bench_cluster.py"),
                        "--n", "30", "--baseline-n", "6", "--duration", "4", "--batch", "4",
                        "--no-figures", "--json-out", str(out)],
                       capture_output=True, text=True, env=env, cwd=tmp_path, timeout=600)
    assert r.returncode == 0, r.stderr[-2000:]
    doc = json.loads(out.read_text())
    assert doc["schema"] == "jacketctl.benchmark" and doc["benchmark"] == "cluster"
    res = doc["results"]
    n = res["simulations"]
    assert n >= 30
    c = res["cluster"]
    assert (c["rows"], c["distinct_case_ids"], c["errors"], c["ok"]) == (n, n, 0, True)
    assert res["baseline"]["ok"] and res["baseline"]["rows"] == res["baseline"]["simulations"]
    assert res["resume"] == {**res["resume"], "run": 0, "reused": n, "same_table": True}
