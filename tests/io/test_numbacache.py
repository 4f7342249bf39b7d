"""The numba cache of jacketctl's compiled functions: outside the package, keyed by content.

Each check runs a fresh interpreter on a fresh copy of the package (an "installed" copy)
and compiles one small cached function (``window_pass.step_range``: a fraction of a second),
reading numba's dispatcher statistics (cache hits and misses).
"""

from __future__ import annotations

import ast
import json
import os
import re
import shutil
import subprocess
import sys
import time
from pathlib import Path

import jacketctl
from jacketctl.io import numbacache

PACKAGE = Path(jacketctl.__file__).resolve().parent

_SCRIPT = r"""
import json
import numpy as np
from jacketctl.io import numbacache
from jacketctl.simulation import kernel, window_pass
window_pass.step_range(np.arange(5.0), 1.0, 2.0)
st = window_pass.step_range.stats
print(json.dumps({"installed": numbacache.install_cache_locator(),
                  "hits": sum(st.cache_hits.values()), "misses": sum(st.cache_misses.values()),
                  "path": st.cache_path, "kernel_path": kernel.compiled_kernel.stats.cache_path,
                  "expected": str(numbacache.numba_cache_dir())}))
"""


def _install(dest: Path) -> Path:
    """A fresh copy of the package's sources (new files and mtimes, no __pycache__)."""
    if (dest / "jacketctl").exists():
        shutil.rmtree(dest / "jacketctl")
    shutil.copytree(PACKAGE, dest / "jacketctl", copy_function=shutil.copy,
                    ignore=shutil.ignore_patterns("__pycache__"))
    later = time.time() + 100.0
    for f in (dest / "jacketctl").rglob("*.py"):
        os.utime(f, (later, later))
    return dest


def _run(site: Path, cache: Path, **extra: str) -> dict:
    env = {k: v for k, v in os.environ.items()
           if k not in ("NUMBA_CACHE_DIR", "NUMBA_CACHE_LOCATOR_CLASSES", "JACKETCTL_CACHE")}
    env.update(PYTHONPATH=str(site), JACKETCTL_CACHE=str(cache), **extra)
    out = subprocess.run([sys.executable, "-c", _SCRIPT], env=env, capture_output=True,
                         text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def _numba_files(root: Path) -> list[Path]:
    return sorted(p for p in root.rglob("*") if p.suffix in (".nbi", ".nbc"))


def test_cache_outside_the_package_survives_reinstalls(tmp_path):
    cache = tmp_path / "cache"
    site_a = _install(tmp_path / "site-a")
    first = _run(site_a, cache)
    # the pinned numba has the API: the fallback (numba's default) is not taken silently
    assert first["installed"] is True
    assert first["path"].startswith(first["expected"] + os.sep)
    assert first["kernel_path"].startswith(first["expected"] + os.sep)
    assert Path(first["expected"]).is_relative_to(cache / "numba")
    assert (first["misses"], first["hits"]) == (1, 0)
    assert _numba_files(cache)
    assert not _numba_files(site_a)  # nothing written into the installed package
    # a reinstall at the same path (new files, new mtimes): loads, no compile
    again = _run(_install(site_a), cache)
    assert (again["misses"], again["hits"]) == (1 - 1, 1)
    # a fresh copy at another path (a new environment): loads too
    other = _run(_install(tmp_path / "site-b"), cache)
    assert (other["misses"], other["hits"]) == (0, 1)
    assert not _numba_files(site_a) and not _numba_files(tmp_path / "site-b")


def test_changed_sources_compile_anew(tmp_path):
    cache = tmp_path / "cache"
    site = _install(tmp_path / "site")
    assert _run(site, cache)["misses"] == 1
    # a change of a module whose constants the compiled code freezes (not the function's
    # own file: numba's index alone would not see it)
    with open(site / "jacketctl" / "model" / "forces.py", "a") as f:
        f.write("\n# changed\n")
    changed = _run(site, cache)
    assert (changed["misses"], changed["hits"]) == (1, 0)
    assert changed["expected"] != _run(_install(tmp_path / "fresh"), cache)["expected"]


def test_user_numba_cache_dir_wins(tmp_path):
    site = _install(tmp_path / "site")
    mine = tmp_path / "numba-mine"
    got = _run(site, tmp_path / "cache", NUMBA_CACHE_DIR=str(mine))
    assert got["path"].startswith(str(mine))
    assert not (tmp_path / "cache" / "numba").exists() or not _numba_files(tmp_path / "cache")


def test_compiled_sources_list_is_complete():
    """Every module with cache=True functions, and every package module they import names
    from (whose constants they may compile in), is in the digest."""
    listed = set(numbacache.COMPILED_SOURCES)
    for rel in listed:
        assert (PACKAGE / rel).is_file(), rel
    for f in PACKAGE.rglob("*.py"):
        rel = f.relative_to(PACKAGE).as_posix()
        if not re.search(r"@numba\.(njit|jit)\([^)]*cache=True", f.read_text()):
            continue
        assert rel in listed, rel
        pkg = f.parent.relative_to(PACKAGE).parts
        for node in ast.walk(ast.parse(f.read_text())):
            if isinstance(node, ast.ImportFrom) and node.level and node.module:
                base = pkg[:len(pkg) - (node.level - 1)] if node.level > 1 else pkg
                target = "/".join((*base, *node.module.split("."))) + ".py"
                if not target.startswith("io/"):
                    assert target in listed, (rel, target)


def test_digest_is_content_only():
    d = numbacache.source_digest()
    assert len(d) == 16 and int(d, 16) >= 0
    assert numbacache.numba_cache_dir().name.endswith(d)
