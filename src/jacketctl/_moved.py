"""The old module paths of the layered layout's moves (issue 11), as deprecation shims.

``jacketctl.simulate``, ``jacketctl.delay``, ... (every key of :data:`MOVED`) stay importable
for one release: importing one warns (a ``DeprecationWarning`` naming the new path) and binds
the old name to the new module object itself, so old imports, attribute access and
monkeypatching reach the same code. The shims have no files of their own (a file at the old
path would hide the move from git's rename detection): :func:`install`, called by
``jacketctl/__init__``, puts a finder on ``sys.meta_path`` that answers for the old names only.
Standard library only: ``import jacketctl`` stays light.
"""

from __future__ import annotations

import importlib
import importlib.abc
import importlib.machinery
import sys
import warnings
from types import ModuleType

#: old module (under ``jacketctl.``) -> new module (under ``jacketctl.``).
MOVED = {
    "calibrate": "studies.calibrate",
    "compare": "studies.compare",
    "delay": "analysis.margin",
    "delays": "studies.delay_conditions",
    "delays_tv": "simulation.delay_profiles",
    "designcache": "studies.designcache",
    "designfile": "io.designfile",
    "forces": "model.forces",
    "gains": "io.gains",
    "jsonsafe": "io.jsonsafe",
    "metrics": "simulation.metrics",
    "platform": "model.platform",
    "presets": "model.presets",
    "provenance": "io.provenance",
    "quiet": "io.quiet",
    "reference": "studies.reference",
    "report": "io.report",
    "reproduce": "studies.reproduce",
    "seas": "model.seas",
    "simbound": "studies.simbound",
    "simulate": "simulation.kernel",
    "sweep": "studies.sweep",
    "sweep_figures": "studies.sweep_figures",
    "waves": "model.waves",
}

_PREFIX = "jacketctl."


def new_path(old: str) -> str:
    """The new full module name of old full module name ``old`` (``jacketctl.simulate``)."""
    return _PREFIX + MOVED[old.removeprefix(_PREFIX)]


class _ShimLoader(importlib.abc.Loader):
    def create_module(self, spec: importlib.machinery.ModuleSpec) -> None:
        return None  # a plain module, replaced by the new one in exec_module

    def exec_module(self, module: ModuleType) -> None:
        old = module.__name__
        new = new_path(old)
        # stacklevel 2 from here lands on the importing code: importlib's frames are skipped
        warnings.warn(f"{old} is deprecated: import {new} instead (moved in the layered "
                      "layout; the old path goes in the next release)",
                      DeprecationWarning, stacklevel=2)
        # the import system returns what sys.modules holds once the loader has run
        sys.modules[old] = importlib.import_module(new)


class _ShimFinder(importlib.abc.MetaPathFinder):
    def find_spec(self, fullname: str, path, target=None):
        if fullname.startswith(_PREFIX) and fullname.removeprefix(_PREFIX) in MOVED:
            return importlib.machinery.ModuleSpec(fullname, _ShimLoader())
        return None


def install() -> None:
    """Put the shim finder on ``sys.meta_path`` (once)."""
    if not any(isinstance(f, _ShimFinder) for f in sys.meta_path):
        sys.meta_path.append(_ShimFinder())
