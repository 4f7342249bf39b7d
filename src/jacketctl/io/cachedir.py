"""The user's jacketctl cache directory (designs, analyses, compiled code).

``$JACKETCTL_CACHE`` if set, else ``$XDG_CACHE_HOME/jacketctl`` (``~/.cache/jacketctl``),
with one sub-directory per kind of entry (``designs``, ``delays``, ``numba``). Never inside
the installed package.
"""

from __future__ import annotations

import os
from pathlib import Path

__all__ = ["cache_base", "cache_root"]


def cache_base() -> Path:
    """``$JACKETCTL_CACHE``, else ``$XDG_CACHE_HOME/jacketctl`` (``~/.cache/jacketctl``)."""
    base = os.environ.get("JACKETCTL_CACHE") or os.path.join(
        os.environ.get("XDG_CACHE_HOME") or os.path.expanduser("~/.cache"), "jacketctl")
    return Path(base)


def cache_root(sub: str, cache_dir: str | os.PathLike | None = None) -> Path:
    """The cache directory: ``cache_dir`` as given, else ``<JACKETCTL_CACHE or ~/.cache/
    jacketctl>/<sub>``."""
    if cache_dir:
        return Path(cache_dir)
    return cache_base() / sub
