"""State-feedback gains: named gains, gain files and the ``--gain`` spelling.

With one actuator a gain is a row K (length n = 2 N + 2) with ``u = K x`` (N per unit state).
With m actuators it is an (m, n) matrix, one row per actuator, read from a gain file
(``gain = [[...], [...]]`` in TOML or JSON, an (m, n) array in .mat): comma-separated
numbers and the named (published) gains are one actuator's row only.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from .designfile import FORMATS, DesignFileError, load_design
from .shapes import gain_array

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10
    import tomli as tomllib

__all__ = ["NAMED_GAINS", "GainError", "parse_gain", "load_gain_file"]


class GainError(ValueError):
    """A gain specification that cannot be read or has the wrong shape."""


#: Published gains (input data, not results). ``paper-sfc`` is the SFC gain the
#: source's LMI solver returned for eq. (8), Section 5.2: for the 2-mode paper model only
#: (6 states); :func:`parse_gain` refuses it, saying so, for another number of modes.
NAMED_GAINS: dict[str, tuple[float, ...]] = {
    "paper-sfc": (-12218.0, 1066.0, 44527.0, 1782.0, -4894.0, -11949.0),
}


def _check(values, n: int | None, where: str, m: int = 1) -> np.ndarray:
    if m == 1:
        k = np.asarray(values, dtype=float)
        if k.ndim == 2 and k.shape[0] > 1:
            raise GainError(f"{where}: a gain for {k.shape[0]} actuators ({k.shape[0]} rows); "
                            "this platform has one actuator: give one row")
        k = k.ravel()
        if n is not None and k.size != n:
            raise GainError(f"{where}: expected {n} gain entries (2 N + 2, one per state, for "
                            f"N = {(n - 2) // 2} modes), got {k.size}")
    else:
        k = np.asarray(values, dtype=float)
        if k.ndim != 2 or k.shape[0] != m:
            got = "one row" if k.ndim < 2 else f"{k.shape[0]} rows"
            raise GainError(f"{where}: expected an {m} x {n if n is not None else 'n'} gain "
                            f"matrix (one row per actuator), got {got}")
        if n is not None and k.shape[1] != n:
            raise GainError(f"{where}: expected {n} gain entries per row (one per state), "
                            f"got {k.shape[1]}")
    if not np.all(np.isfinite(k)):
        raise GainError(f"{where}: gain entries must be finite numbers")
    return k


def _check_m(m) -> int:
    if isinstance(m, bool) or not isinstance(m, (int, np.integer)) or m < 1:
        raise GainError(f"m: expected a positive number of actuators, got {m!r}")
    return int(m)


def load_gain_file(path: str | Path, n: int | None = None, m: int = 1) -> np.ndarray:
    """The gain of a saved design (.toml, .json or .mat, see :mod:`jacketctl.io.designfile`)
    or of any TOML file with ``gain = [...]``: (n,) for ``m = 1``, (m, n) for m actuators."""
    m = _check_m(m)
    p = Path(path)
    try:
        design = load_design(p) if p.suffix.lower() in FORMATS else _load_toml_gain(p)
    except DesignFileError as e:
        raise GainError(str(e)) from None
    return _check(design["gain"], n, str(p), m)


def _load_toml_gain(p: Path) -> dict:
    try:
        data = tomllib.loads(p.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise GainError(f"gain file not found: {p}") from None
    except (OSError, UnicodeDecodeError) as e:
        raise GainError(f"cannot read gain file {p}: {e}") from None
    except tomllib.TOMLDecodeError as e:
        raise GainError(f"{p}: not valid TOML ({e})") from None
    if "gain" not in data:
        raise GainError(f"{p}: no 'gain = [...]' entry")
    g = data["gain"]

    def numbers(row) -> bool:
        return isinstance(row, list) and bool(row) and all(
            isinstance(v, (int, float)) and not isinstance(v, bool) for v in row)

    rows = g if isinstance(g, list) and g and all(isinstance(r, list) for r in g) else [g]
    if not all(numbers(r) for r in rows) or len({len(r) for r in rows}) != 1:
        raise GainError(f"{p}: 'gain' must be a list of numbers, or a list of m equal-length "
                        "lists of numbers (one row per actuator)")
    return {**data, "gain": gain_array(g)}


def parse_gain(spec: str, n: int | None = None, m: int = 1) -> np.ndarray:
    """A gain from a name (``paper-sfc``), a gain or design file, or comma-separated numbers.

    ``n`` states (checked when given); ``m`` actuators: (n,) for ``m = 1`` (today's shape),
    an (m, n) matrix otherwise, which only a file can give (names and comma lists are one
    actuator's row: refused, saying so).
    """
    m = _check_m(m)
    s = spec.strip()
    if not s:
        raise GainError("empty gain specification")
    if m > 1 and (s in NAMED_GAINS or "," in s or _is_number(s)):
        what = "a published one-actuator gain" if s in NAMED_GAINS else "one actuator's row"
        raise GainError(f"gain {s!r}: {what}; this platform has {m} actuators: give a gain "
                        f"file with an {m} x {n if n is not None else 'n'} matrix (gain = "
                        "[[...], [...]], one row per actuator) or a saved design")
    if Path(s).exists() and m > 1:
        return load_gain_file(s, n, m)
    if s in NAMED_GAINS:
        k = NAMED_GAINS[s]
        if n is not None and len(k) != n:
            # a published gain belongs to its model: say which, not just the size
            modes = (len(k) - 2) // 2
            raise GainError(f"{s}: is for the {modes}-mode paper model ({len(k)} states); "
                            f"this platform has {(n - 2) // 2} modes ({n} states): give "
                            f"{n} numbers, a gain file or a design (jacketctl design sfc "
                            "--save)")
        return _check(k, n, s)
    if "," in s or _is_number(s):
        parts = [t.strip() for t in s.split(",")]
        try:
            vals = [float(t) for t in parts]
        except ValueError:
            bad = next(t for t in parts if not _is_number(t))
            raise GainError(f"gain: {bad!r} is not a number") from None
        return _check(vals, n, "gain")
    if Path(s).exists():
        return load_gain_file(s, n)
    raise GainError(
        f"gain {s!r} is neither a named gain ({', '.join(NAMED_GAINS)}), "
        "an existing file, nor comma-separated numbers"
    )


def _is_number(t: str) -> bool:
    try:
        float(t)
    except ValueError:
        return False
    return True
