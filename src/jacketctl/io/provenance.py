"""What a result was made with: library versions and a hash of the design code.

:func:`library_versions` names the versions of the numerical stack a design or result depends
on (numpy, scipy, cvxpy, SCS, Clarabel, numba, jacketctl); :func:`code_hash` is a SHA-256 of
the sources that make and certify designs (``jacketctl/synthesis/*.py`` and the modules they
use: ``analysis/margin.py``, ``model/platform.py``). Both go into every saved design, every
``results.json`` and every design-cache key, so a change of code or solver never reuses a stale
design.
"""

from __future__ import annotations

import functools
import hashlib
from importlib import metadata
from pathlib import Path

from .. import __version__

__all__ = ["LIBRARIES", "library_versions", "code_hash", "environment", "DESIGN_MODULES"]

#: Distribution names whose versions are recorded (the numerical stack of a design).
LIBRARIES = ("numpy", "scipy", "cvxpy", "scs", "clarabel", "numba", "jacketctl")

#: Modules outside ``synthesis/`` whose code changes a design or its certificate (package
#: relative paths): the exact delay margin and the plant model.
DESIGN_MODULES = ("analysis/margin.py", "model/platform.py")


@functools.lru_cache(maxsize=1)
def library_versions() -> dict[str, str | None]:
    """``{name: version}`` for :data:`LIBRARIES` (None: not installed)."""
    out: dict[str, str | None] = {}
    for name in LIBRARIES:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = None
    if out["jacketctl"] is None:  # running from a source tree
        out["jacketctl"] = __version__
    return out


def _package_root() -> Path:
    """The ``jacketctl`` folder (this module lives in ``jacketctl/io/``)."""
    return Path(__file__).resolve().parent.parent


def _design_sources() -> list[Path]:
    pkg = _package_root()
    files = sorted((pkg / "synthesis").glob("*.py")) + [pkg / m for m in DESIGN_MODULES]
    return [f for f in files if f.is_file()]


@functools.lru_cache(maxsize=1)
def code_hash() -> str:
    """SHA-256 (hex, 16 digits) of the design code: each file's package path and bytes."""
    pkg = _package_root()
    h = hashlib.sha256()
    for f in _design_sources():
        h.update(f.relative_to(pkg).as_posix().encode() + b"\0")
        h.update(f.read_bytes() + b"\0")
    return h.hexdigest()[:16]


def environment() -> dict[str, object]:
    """``{"versions": library_versions(), "code_hash": code_hash()}`` (for provenance)."""
    return {"versions": dict(library_versions()), "code_hash": code_hash()}
