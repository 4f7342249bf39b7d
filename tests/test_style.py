"""The code is ruff clean (the project's standard): ``ruff check`` over the package, the
tests, the benchmarks and the scripts, with the configuration of pyproject.toml."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _ruff() -> list[str] | None:
    exe = shutil.which("ruff", path=str(Path(sys.executable).parent)) or shutil.which("ruff")
    return [exe] if exe else None


def test_ruff_clean():
    cmd = _ruff()
    if cmd is None:  # pragma: no cover - ruff is in the test extra
        pytest.skip("ruff is not installed")
    paths = [p for p in ("src", "tests", "benchmarks", "scripts") if (ROOT / p).is_dir()]
    r = subprocess.run([*cmd, "check", *paths], cwd=ROOT, capture_output=True, text=True)
    assert r.returncode == 0, r.stdout[-4000:] + r.stderr[-2000:]
