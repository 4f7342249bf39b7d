"""Reading TOML files with one-line errors (preset files, flat configs, jacket descriptions,
sweep configs share it)."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10
    import tomli as tomllib

__all__ = ["parse_toml", "read_toml"]


def parse_toml(text: bytes, src: str, error: type[Exception]) -> dict[str, Any]:
    """The TOML document ``text`` (UTF-8 bytes) read from ``src``; a bad document raises
    ``error`` with one line naming ``src`` (the parser's first line of explanation)."""
    try:
        return tomllib.loads(text.decode("utf-8"))
    except (UnicodeDecodeError, tomllib.TOMLDecodeError) as e:
        why = (str(e).splitlines() or [type(e).__name__])[0]
        raise error(f"{src}: not valid TOML ({why})") from None


def read_toml(path: str | Path, error: type[Exception], what: str) -> dict[str, Any]:
    """The TOML file at ``path`` as a dict; a missing, unreadable or invalid file raises
    ``error`` with one line naming ``what`` (e.g. "preset file") and the path."""
    p = Path(path)
    try:
        text = p.read_bytes()
    except FileNotFoundError:
        raise error(f"{what} not found: {p}") from None
    except OSError as e:
        raise error(f"cannot read {what} {p}: {e.strerror}") from None
    return parse_toml(text, str(p), error)
