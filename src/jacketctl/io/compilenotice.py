"""The one-line notice before numba compiles jacketctl's code (a cache miss).

The compiled functions (:mod:`jacketctl.simulation.kernel`,
:mod:`jacketctl.simulation.window_pass`) compile on their first call in a fresh
environment, then load from the on-disk cache (:mod:`jacketctl.io.numbacache`). A compile
takes seconds: the command line says so on stderr before it starts, once per compiled
function and process::

    jacketctl: compiling the simulation kernel once for this machine (~2 s; `jacketctl
    warmup` compiles everything ahead)...

(one line on the terminal).
Off by default (a library does not print); the CLI turns it on (:func:`enable`). Standard
library only: the CLI imports it at its top, and :mod:`jacketctl.io.numbacache` reports the
compiles to it (numba's event API).
"""

from __future__ import annotations

import sys
from typing import TextIO

__all__ = ["announce", "disable", "enable", "enabled"]

_state: dict = {"stream": None, "said": set()}


def enable(stream: TextIO | None = None) -> None:
    """Print the notice on ``stream`` (default stderr) from now on."""
    _state["stream"] = stream if stream is not None else sys.stderr


def disable() -> None:
    """No notice (the default)."""
    _state["stream"] = None


def enabled() -> bool:
    """Whether the notice is on."""
    return _state["stream"] is not None


def announce(what: str, seconds: float) -> None:
    """The notice for ``what`` (e.g. "the simulation kernel") about to compile, ~``seconds``
    s: once per ``what`` and process, only when enabled."""
    stream = _state["stream"]
    if stream is None or what in _state["said"]:
        return
    _state["said"].add(what)
    print(f"jacketctl: compiling {what} once for this machine (~{seconds:.0f} s; "
          f"`jacketctl warmup` compiles everything ahead)...", file=stream, flush=True)
