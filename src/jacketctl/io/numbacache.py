"""Where numba caches jacketctl's compiled functions: the user's cache, not the package.

numba's default for ``cache=True`` writes next to the source file (its ``__pycache__``): in
an installed package that is inside site-packages, and a reinstall deletes it. The
functions compiled by :mod:`jacketctl.simulation.kernel` and
:mod:`jacketctl.simulation.window_pass` are cached instead under
:func:`numba_cache_dir`, ``<cache root>/numba/<jacketctl version>-numba<numba version>-
<source digest>`` (cache root: :func:`jacketctl.io.cachedir.cache_base`, i.e.
``$JACKETCTL_CACHE`` or ``~/.cache/jacketctl``), one sub-directory per module. The key is the
content of the compiled modules and of the modules whose constants they compile in
(:data:`COMPILED_SOURCES`), never a path or a file time: a reinstall of the same sources, at
the same or another path, re-uses the compiled code; any change of those sources compiles
anew (numba's own index would miss a change in a callee's module).

A user's ``NUMBA_CACHE_DIR`` wins (numba's own locator then applies), and so does
``NUMBA_CACHE_LOCATOR_CLASSES``. An unwritable cache directory leaves the choice to numba's
defaults.

This module is the only one touching numba's private caching API
(``numba.core.caching._CacheLocator``, ``CacheImpl._locator_classes``, stable since numba
0.49). Without it, :func:`install_cache_locator` returns False and numba's default applies;
the tests fail on the pinned numba if that happens.
"""

from __future__ import annotations

import functools
import hashlib
from pathlib import Path

import numba

from .. import __version__
from .cachedir import cache_root
from .compilenotice import announce

__all__ = ["COMPILE_NOTICES", "COMPILED_SOURCES", "install_cache_locator", "numba_cache_dir",
           "source_digest"]

try:  # numba's private caching API (see the module docstring)
    from numba.core import config as _config
    from numba.core.caching import CacheImpl as _CacheImpl
    from numba.core.caching import _CacheLocator
except ImportError:  # pragma: no cover - the fallback: numba's default locators
    _CacheImpl = _CacheLocator = None

_PACKAGE = Path(__file__).resolve().parent.parent

# The package's modules with compiled (cache=True) functions, and the modules whose
# module-level constants those functions freeze into the compiled code (relative to the
# package; tests/io/test_numbacache.py checks the list against the sources).
COMPILED_SOURCES = (
    "simulation/kernel.py",
    "simulation/window_pass.py",
    "simulation/delay_profiles.py",
    "model/forces.py",
)


# The compiled entry points the CLI announces before they compile (a cache miss): what to
# call them and the first compile's CPU time on the development machine (2 cores, shared;
# benchmarks/bench_cold_start.py), seconds. Their callees compile inside them, unannounced.
COMPILE_NOTICES = {
    "compiled_kernel": ("the simulation kernel", 4.0),
    "compiled_window_pass": ("the window statistics", 3.0),
    "compiled_sample_stats": ("the response statistics", 2.0),
}


@functools.lru_cache(maxsize=1)
def source_digest() -> str:
    """16 hex digits of SHA-256 over the paths and contents of :data:`COMPILED_SOURCES`."""
    h = hashlib.sha256()
    for rel in COMPILED_SOURCES:
        h.update(rel.encode() + b"\0")
        h.update((_PACKAGE / rel).read_bytes())
        h.update(b"\0")
    return h.hexdigest()[:16]


def numba_cache_dir() -> Path:
    """The directory of jacketctl's compiled code for these sources, this jacketctl and this
    numba (created on the first compile)."""
    return cache_root("numba") / f"{__version__}-numba{numba.__version__}-{source_digest()}"


if _CacheLocator is not None:

    class JacketctlCacheLocator(_CacheLocator):
        """numba cache locator for the package's own modules (see the module docstring)."""

        def __init__(self, py_func, py_file: str, rel: Path):
            self._lineno = py_func.__code__.co_firstlineno
            # a directory per module: numba names its files by module basename and function
            self._cache_path = str(numba_cache_dir() / ".".join(rel.with_suffix("").parts))

        def get_cache_path(self) -> str:
            return self._cache_path

        def get_source_stamp(self) -> str:
            return source_digest()  # content, never mtime (a reinstall rewrites every file)

        def get_disambiguator(self) -> str:
            return str(self._lineno)

        @classmethod
        def from_function(cls, py_func, py_file):
            if _config.CACHE_DIR:  # the user's NUMBA_CACHE_DIR: numba's own locator
                return None
            try:
                rel = Path(py_file).resolve().relative_to(_PACKAGE)
            except (OSError, ValueError):
                return None  # not one of jacketctl's modules
            try:
                self = cls(py_func, py_file, rel)  # reads the sources (their digest)
                self.ensure_cache_path()
            except OSError:
                return None  # sources unreadable or cache unwritable: numba's defaults decide
            return self

else:  # pragma: no cover
    JacketctlCacheLocator = None


def _on_compile(py_func) -> None:
    """A compile of ``py_func`` is about to start (numba found no cached code)."""
    if getattr(py_func, "__module__", "").startswith("jacketctl."):
        what = COMPILE_NOTICES.get(py_func.__name__)
        if what is not None:
            announce(*what)


try:  # numba's event API (public: numba.core.event, documented since numba 0.53)
    from numba.core import event as _event

    class _CompileListener(_event.Listener):
        def on_start(self, event) -> None:
            disp = event.data.get("dispatcher") if isinstance(event.data, dict) else None
            _on_compile(getattr(disp, "py_func", None))

        def on_end(self, event) -> None:
            pass

except ImportError:  # pragma: no cover - no notice
    _event = None

_LISTENING: list = []


def install_cache_locator() -> bool:
    """Put :class:`JacketctlCacheLocator` first in numba's locator list and listen to numba's
    compile events for :mod:`jacketctl.io.compilenotice` (idempotent; call it before the
    ``cache=True`` decorators run). False when numba lacks the locator API (then numba's
    default locators apply)."""
    if _event is not None and not _LISTENING:
        _LISTENING.append(_CompileListener())
        _event.register("numba:compile", _LISTENING[0])
    if JacketctlCacheLocator is None:  # pragma: no cover
        return False
    classes = getattr(_CacheImpl, "_locator_classes", None)
    if not isinstance(classes, list):  # pragma: no cover
        return False
    if JacketctlCacheLocator not in classes:
        classes.insert(0, JacketctlCacheLocator)
    return True
