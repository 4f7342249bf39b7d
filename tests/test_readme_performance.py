"""README's performance section is rendered from the committed benchmark documents and cannot
drift: its ``perf-*`` blocks must equal what scripts/render_performance.py makes of
benchmarks/results/*.json, and every committed document must be a well-formed benchmark
document (benchmarks/machine.py). No timing is asserted."""

from __future__ import annotations

import argparse
import copy
import importlib.util
import json
import math
import shutil
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results"


def _load(name: str, path: Path):
    spec = importlib.util.spec_from_file_location(name, path)
    mod = importlib.util.module_from_spec(spec)
    sys.modules.setdefault(name, mod)
    spec.loader.exec_module(mod)
    return mod


@pytest.fixture(scope="module")
def rr():
    return _load("render_readme", ROOT / "scripts" / "render_readme.py")


@pytest.fixture(scope="module")
def machine():
    return _load("machine", ROOT / "benchmarks" / "machine.py")


def _strict(text: str):
    def bad(c):
        raise ValueError(f"non-strict JSON constant {c}")
    return json.loads(text, parse_constant=bad)


def _docs() -> dict[str, dict]:
    return {p.stem: _strict(p.read_text(encoding="utf-8")) for p in sorted(RESULTS.glob("*.json"))}


def _targets(obj, path=""):
    """Every target entry ({"value", "target", "sense", "met"}) inside ``obj``."""
    if isinstance(obj, dict):
        if {"value", "target", "sense", "met"} <= set(obj):
            yield path, obj
        for k, v in obj.items():
            yield from _targets(v, f"{path}.{k}")
    elif isinstance(obj, list):
        for i, v in enumerate(obj):
            yield from _targets(v, f"{path}[{i}]")


def test_readme_performance_blocks_match_the_committed_runs(rr):
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    assert rr.render_performance_blocks(readme) == readme, (
        "README.md's performance blocks are stale: run python scripts/render_readme.py")
    for name in ["perf-machine", *rr.performance.BLOCKS]:
        assert f"<!-- {name}:begin -->" in readme, name


def test_benchmarks_readme_lists_the_commands(rr):
    text = rr.performance.BENCH_README.read_text(encoding="utf-8")
    assert rr.render_bench_readme(text) == text, (
        "benchmarks/README.md's command list is stale: run python scripts/render_readme.py")


def test_committed_documents_are_benchmark_documents(rr):
    docs = _docs()
    assert docs, "no committed benchmark run"
    perf = rr.performance
    read = {s for b in perf.BLOCKS.values() for s in b.sources}
    for name, d in docs.items():
        assert d["schema"] == "jacketctl.benchmark" and d["version"] == 1, name
        assert name in read, f"{name}.json is rendered by no block"
        assert name in perf.COMMANDS, f"{name}.json has no command in COMMANDS"
        assert isinstance(d["argv"], list) and d["argv"][0].startswith("bench_"), name
        assert f"benchmarks/results/{name}.json" in d["argv"], name  # written where it lives
        assert set(d["machine"]) >= {"cpu", "logical_cpus", "platform", "python"}, name
        assert set(d["versions"]) >= {"jacketctl", "numpy", "scipy", "numba", "cvxpy"}, name
        assert d["versions"]["numpy"] and d["versions"]["jacketctl"], name
        assert isinstance(d["results"], dict) and d["results"], name
        assert d["finished_utc"].endswith("Z"), name


def test_every_target_verdict_follows_from_its_numbers():
    """A hand-edited value or verdict in a committed document is caught."""
    n = 0
    for name, d in _docs().items():
        for path, t in _targets(d["results"]):
            n += 1
            v, g = t["value"], t["target"]
            if v is None:
                assert t["met"] is None, (name, path)
                continue
            ok = v <= g if t["sense"] == "<=" else v >= g
            # a design that is not certified meets no target (bench_ccl)
            assert t["met"] in (ok, False), (name, path)
            if t["met"] is False and ok:
                assert name.startswith("ccl"), (name, path)
            assert math.isclose(t["ratio"], v / g, rel_tol=1e-12), (name, path)
    assert n >= 8


def test_a_changed_number_is_caught(rr, tmp_path):
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    for p in RESULTS.glob("*.json"):
        shutil.copy(p, tmp_path / p.name)
    assert rr.render_performance_blocks(readme, tmp_path) == readme
    d = json.loads((tmp_path / "sweep_per_case.json").read_text(encoding="utf-8"))
    d["results"]["per_case"]["case_over_kernel_before"] *= 1.01
    (tmp_path / "sweep_per_case.json").write_text(json.dumps(d), encoding="utf-8")
    assert rr.render_performance_blocks(readme, tmp_path) != readme


def test_a_missing_run_renders_a_line_not_a_crash(rr, tmp_path):
    blocks = rr.performance.render_blocks(tmp_path)
    assert "no recorded run" in blocks["perf-simulate"]
    assert "recorded run" in blocks["perf-machine"]
    shutil.copy(RESULTS / "ccl.json", tmp_path / "ccl.json")  # one of the block's two files
    text = rr.performance.render_block("perf-ccl", tmp_path)
    assert "tau = " in text and "ccl_tau005.json` is missing" in text


def test_a_missed_target_says_by_how_much(rr, machine):
    perf = rr.performance
    assert perf.verdict(machine.target(1.46, 0.5), ".2f", " s") == (
        "target <= 0.5 s: **missed** by 0.96 s (2.92x the target)")
    assert perf.verdict(machine.target(18.6, 60.0, at_most=False), ".1f", "x") == (
        "target >= 60x: **missed** by 41.4x (31 % of the target)")
    assert perf.verdict(machine.target(0.4, 0.5)) == "target <= 0.5: met"
    assert perf.verdict(machine.target(float("nan"), 0.5)) == "not measured"


def test_a_quick_run_is_labelled(rr):
    perf = rr.performance
    d = {"argv": ["bench_margin.py", "--json-out", "benchmarks/results/margin.json"]}
    assert perf.is_full_run("margin", d)
    d["argv"].insert(1, "--n")
    d["argv"].insert(2, "5")
    assert not perf.is_full_run("margin", d)
    assert "not the full command" in perf.run_lines({"margin": d})


def test_record_is_strict_json(machine, tmp_path):
    import numpy as np

    args = argparse.Namespace(n=3, out=tmp_path / "x.json")
    doc = machine.record("t", {"a": float("nan"), "b": np.float64(2.0), "c": np.arange(2),
                               "t": machine.target(float("inf"), 1.0)}, args)
    machine.write_json(tmp_path / "x.json", doc)
    back = _strict((tmp_path / "x.json").read_text(encoding="utf-8"))
    assert back["schema"] == "jacketctl.benchmark" and back["version"] == 1
    assert back["results"] == {"a": None, "b": 2.0, "c": [0, 1],
                               "t": {"value": None, "target": 1.0, "sense": "<=", "met": None,
                                     "ratio": None}}
    assert back["options"] == {"n": 3, "out": str(tmp_path / "x.json")}
    assert set(back["versions"]) == set(machine.PACKAGES)
    assert back["versions"]["numpy"] == np.__version__
    assert copy.deepcopy(back) == doc


def test_every_command_runs_a_benchmark_with_its_flags(rr):
    """The listed commands name an existing benchmark and only flags it defines (read from
    its source: nothing is run)."""
    import re
    import shlex

    for name, cmd in rr.performance.COMMANDS.items():
        words = shlex.split(cmd)
        assert words[0] == "python" and words[1].startswith("benchmarks/bench_"), name
        src = (ROOT / words[1]).read_text(encoding="utf-8")
        for flag in (w for w in words[2:] if w.startswith("--")):
            assert re.search(rf"add_argument\(\s*\"{re.escape(flag)}\"", src), (name, flag)
        assert words[-2:] == ["--json-out", f"benchmarks/results/{name}.json"], name


def test_the_full_runs_branches_render(rr, tmp_path):
    """What only the full commands write (bench_ccl's user loop, variants and --max-tau;
    bench_simulate without its cold runs) renders, with the verdicts of the numbers."""
    perf = rr.performance
    d = json.loads((RESULTS / "ccl.json").read_text(encoding="utf-8"))
    r = d["results"]
    ccl = next(row for row in r["rows"] if row["options"] == {"method": "ccl"})
    r["rows"] += [dict(ccl, options={"relax": 0.0}, iterations=141),
                  dict(ccl, options=None, wall_s=60 * ccl["wall_s"] + 1.0, iterations=185)]
    for t in r["targets"].values():
        t["naive_over_method"] = (60 * ccl["wall_s"] + 1.0) / t["wall_s"]
        t["ratio_target"] = {"value": t["naive_over_method"], "target": 60.0, "sense": ">=",
                             "met": t["naive_over_method"] >= 60.0, "ratio": None}
    r["max_tau"] = {"ccl": {"wall_s": 9.0, "max_certified_tau_s": 0.1234, "attempts": 7,
                            "ratio_to_ccl": 1.0}}
    (tmp_path / "ccl.json").write_text(json.dumps(d), encoding="utf-8")
    text = perf.render_block("perf-ccl", tmp_path)
    assert "plain CCL" in text and "| 141 |" in text and "| 185 |" in text
    assert "0.1234 s in 9.00 s (7 designs" in text and "ccl_tau005.json` is missing" in text
    assert "user loop not run" not in text.split("At tau = 0.05")[0]
    s = json.loads((RESULTS / "simulate.json").read_text(encoding="utf-8"))
    s["results"]["cold"] = None
    (tmp_path / "simulate.json").write_text(json.dumps(s), encoding="utf-8")
    assert "cold start not measured" in perf.render_block("perf-simulate", tmp_path)
