"""On-disk cache of designs and analyses, keyed by inputs, design code and solver versions.

A cached entry is found by a key made of its kind, its inputs (plant arrays, mu, delay,
solver, method settings), :func:`jacketctl.io.provenance.code_hash` (the design code) and
:func:`jacketctl.io.provenance.library_versions` (numpy, scipy, cvxpy, SCS, Clarabel, numba,
jacketctl): a change of code or of a solver version misses the cache and redesigns. A hit is
also re-verified by the caller's ``verify`` (e.g. the numpy check of its certificate) before
it is used; a bad entry is recomputed. Caching is an optimisation only: an unwritable
directory is ignored.

Location: ``cache_dir`` if given, else ``$JACKETCTL_CACHE``, else
``$XDG_CACHE_HOME/jacketctl`` (``~/.cache/jacketctl``), then a sub-directory per user
(``designs``, ``delays``): :func:`jacketctl.io.cachedir.cache_root` (re-exported here).
"""

from __future__ import annotations

import hashlib
import json
import os
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..io.cachedir import cache_root
from ..io.jsonsafe import jsonable
from ..io.provenance import code_hash, environment, library_versions

__all__ = ["cache_root", "cache_key", "cached"]


def cache_key(kind: str, arrays: Sequence[Any], **inputs: Any) -> str:
    """24 hex digits of SHA-256 over kind, inputs, the design code's hash, the library
    versions and the bytes of ``arrays`` (float64, C order)."""
    h = hashlib.sha256()
    h.update(f"{kind}|{code_hash()}|{sorted(library_versions().items())!r}|"
             f"{sorted(inputs.items())!r}".encode())
    for M in arrays:
        h.update(np.ascontiguousarray(M, dtype=float).tobytes())
    return h.hexdigest()[:24]


def cached(kind: str, directory: str | os.PathLike, arrays: Sequence[Any],
           make: Callable[[], dict], verify: Callable[[dict], bool], *, use_cache: bool = True,
           **inputs: Any) -> tuple[dict, bool]:
    """``(design, hit)``: the cached JSON-able dict if present and ``verify`` accepts it,
    else ``make()`` (stored). ``design`` is JSON-able either way (arrays as lists)."""
    path = Path(directory) / f"{kind}-{cache_key(kind, arrays, **inputs)}.json"
    if use_cache and path.exists():
        try:
            doc = json.loads(path.read_text(encoding="utf-8"))
            d = doc["design"]
            if verify(d):
                return d, True
        except (OSError, ValueError, KeyError, TypeError, IndexError):
            pass  # a bad entry is recomputed
    d = jsonable(make())
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        doc = {"schema": 1, "kind": kind, "environment": environment(),
               "inputs": jsonable({k: (v if isinstance(v, (int, float, str, bool)) or v is None
                                       else repr(v)) for k, v in inputs.items()}),
               "design": d}
        path.write_text(json.dumps(doc, allow_nan=False), encoding="utf-8")
    except (OSError, ValueError):
        pass  # caching is an optimisation only
    return d, False
