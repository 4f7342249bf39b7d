"""What every benchmark of this folder shares: the machine line it prints and the JSON it writes.

``record(name, results, args)`` builds the one benchmark document (schema
``jacketctl.benchmark``, version 1): the benchmark's name, its argv, the finish time, the
machine, the versions of the libraries that matter and the benchmark's ``results``.
``write_json(path, doc)`` writes it as strict JSON (NaN and infinities become ``null``).
``scripts/render_readme.py`` renders README's performance section from these documents.
"""

from __future__ import annotations

import datetime as _dt
import json
import math
import os
import platform
import sys
from importlib import metadata
from pathlib import Path
from typing import Any

import numpy as np

SCHEMA = "jacketctl.benchmark"
VERSION = 1

# Distribution names whose versions a benchmark document records (null when not installed).
PACKAGES = ("jacketctl", "numpy", "scipy", "numba", "cvxpy", "clarabel", "scs", "jitcdde",
            "dask", "distributed", "pyarrow", "control", "psutil")


def cpu_model() -> str:
    """The CPU model name (``/proc/cpuinfo`` on Linux, else ``platform.processor()``)."""
    cpu = platform.processor() or "?"
    try:
        with open("/proc/cpuinfo") as fh:
            for line in fh:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    return cpu


def describe(extra: str = "") -> str:
    """CPU model, logical CPUs, OS, Python and numpy versions, then ``extra``."""
    return (f"{cpu_model()}, {os.cpu_count()} logical CPUs; {platform.platform()}; Python "
            f"{platform.python_version()}, numpy {np.__version__}{extra}")


def machine_info() -> dict[str, Any]:
    """The ``"machine"`` object of a benchmark document: cpu, logical_cpus, platform, python."""
    return {"cpu": cpu_model(), "logical_cpus": os.cpu_count(),
            "platform": platform.platform(), "python": platform.python_version()}


def versions() -> dict[str, str | None]:
    """Installed versions of :data:`PACKAGES` (``None`` for a package that is not installed)."""
    out: dict[str, str | None] = {}
    for name in PACKAGES:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = None
    return out


def target(value: float | None, goal: float, *, at_most: bool = True) -> dict[str, Any]:
    """A target entry ``{"value", "target", "sense", "met", "ratio"}``.

    ``sense`` is ``"<="`` (``at_most``, e.g. a wall time) or ``">="`` (e.g. a speedup);
    ``ratio`` is value / target (how far above or below the target the value is). A missing
    or non-finite value gives ``met = None``.
    """
    ok = value is not None and math.isfinite(value)
    met = None if not ok else bool(value <= goal if at_most else value >= goal)
    ratio = value / goal if ok and goal else None
    return {"value": value, "target": goal, "sense": "<=" if at_most else ">=",
            "met": met, "ratio": ratio}


def _clean(obj: Any) -> Any:
    """``obj`` with numpy scalars/arrays made plain and NaN/inf replaced by ``None``."""
    if isinstance(obj, dict):
        return {str(k): _clean(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_clean(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _clean(obj.tolist())
    if isinstance(obj, np.generic):
        obj = obj.item()
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    if obj is None or isinstance(obj, (bool, int, float, str)):
        return obj
    return str(obj)  # a Path, an enum...: its text


def record(name: str, results: dict[str, Any], args: Any = None) -> dict[str, Any]:
    """The benchmark document of one run of benchmark ``name``.

    Parameters
    ----------
    name
        The benchmark's name (``"simulate"``, ``"sweep_per_case"``...): also the stem of its
        committed file ``benchmarks/results/<name>.json``.
    results
        The benchmark's numbers (seconds, ratios); targets as :func:`target` entries.
    args
        The parsed ``argparse.Namespace`` (recorded as ``"options"``) or ``None``.
        ``"argv"`` is always ``sys.argv`` so that a quick run is never taken for a full one.
    """
    options = None if args is None else dict(vars(args)) if hasattr(args, "__dict__") else args
    doc = {"schema": SCHEMA, "version": VERSION, "benchmark": name,
           "argv": [Path(sys.argv[0]).name, *sys.argv[1:]] if sys.argv else [],
           "options": options,
           "finished_utc": _dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ"),
           "machine": machine_info(), "versions": versions(), "results": results}
    return _clean(doc)


def write_json(path: str | os.PathLike[str], doc: dict[str, Any]) -> None:
    """Write ``doc`` (from :func:`record`) to ``path`` as strict, indented JSON."""
    p = Path(path)
    if p.parent != Path(""):
        p.parent.mkdir(parents=True, exist_ok=True)
    p.write_text(json.dumps(_clean(doc), indent=2, allow_nan=False) + "\n", encoding="utf-8")
    print(f"wrote {p}", file=sys.stderr)
