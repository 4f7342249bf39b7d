"""The one-line notice before numba compiles (jacketctl.io.compilenotice): off by default,
once per compiled function, printed on a cache miss only."""

from __future__ import annotations

import io
import json
import os
import subprocess
import sys

from jacketctl.io import compilenotice


def test_announce_once_and_only_when_enabled():
    buf = io.StringIO()
    compilenotice.disable()
    compilenotice.announce("the thing", 3.0)
    assert not compilenotice.enabled()
    compilenotice.enable(buf)
    try:
        compilenotice.announce("the test kernel", 3.0)
        compilenotice.announce("the test kernel", 3.0)
        compilenotice.announce("the test window", 2.0)
    finally:
        compilenotice.disable()
    lines = buf.getvalue().splitlines()
    assert lines == [
        "jacketctl: compiling the test kernel once for this machine (~3 s; `jacketctl warmup` "
        "compiles everything ahead)...",
        "jacketctl: compiling the test window once for this machine (~2 s; `jacketctl warmup` "
        "compiles everything ahead)...",
    ]


_SCRIPT = r"""
import json, sys
import numpy as np
from jacketctl.io import compilenotice
from jacketctl.simulation import window_pass
compilenotice.enable(sys.stderr)
ys = np.array([[0.0, 1.0, -1.0, 2.0, -2.0, 1.0, 0.0]])
window_pass.compiled_sample_stats(ys, np.ones(7))
print(json.dumps({"misses": sum(window_pass.compiled_sample_stats.stats.cache_misses.values())}))
"""


def _run(cache):
    env = {k: v for k, v in os.environ.items() if k not in ("NUMBA_CACHE_DIR",)}
    env["JACKETCTL_CACHE"] = str(cache)
    out = subprocess.run([sys.executable, "-c", _SCRIPT], env=env, capture_output=True,
                         text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])["misses"], out.stderr


def test_notice_on_a_cache_miss_only(tmp_path):
    misses, err = _run(tmp_path)  # empty cache: compiles, says so first
    assert misses == 1
    notice = [ln for ln in err.splitlines() if ln.startswith("jacketctl: compiling")]
    assert notice == ["jacketctl: compiling the response statistics once for this machine "
                      "(~2 s; `jacketctl warmup` compiles everything ahead)..."]
    misses, err = _run(tmp_path)  # the cache filled: loads, silent
    assert misses == 0
    assert "jacketctl: compiling" not in err
