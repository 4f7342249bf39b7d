"""Results as pandas tables: the one helper behind every ``to_dataframe()``.

pandas is optional (the ``pandas`` extra: ``pip install 'jacketctl[pandas]'``): it is imported
only when a table is asked for, and its absence is a one-line :class:`PandasMissingError`.
Column names carry their SI unit as a suffix (``tau_s``, ``floor1_pp_m``, ``control_range_n``,
``omega_rad_s``); a column without one is a name, a count, a flag or a ratio.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from typing import Any

__all__ = ["MISSING_PANDAS", "PandasMissingError", "require_pandas", "frame", "flat_rows"]

#: The one-line message of :class:`PandasMissingError`.
MISSING_PANDAS = "to_dataframe() needs pandas: pip install 'jacketctl[pandas]'"


class PandasMissingError(ImportError):
    """``to_dataframe()`` needs pandas, an optional dependency (the ``pandas`` extra)."""


def require_pandas() -> Any:
    """The ``pandas`` module; :class:`PandasMissingError` (one line naming the extra) when it
    is not installed."""
    try:
        import pandas  # heavy, optional: imported only when a table is asked for
    except ImportError:
        raise PandasMissingError(MISSING_PANDAS) from None
    return pandas


def frame(rows: Iterable[Mapping[str, Any]], columns: Sequence[str]) -> Any:
    """A ``pandas.DataFrame`` of ``rows`` (dicts) with exactly ``columns``, in that order
    (None becomes NaN in a numeric column)."""
    pd = require_pandas()
    return pd.DataFrame.from_records([[r.get(c) for c in columns] for r in rows],
                                     columns=list(columns))


def flat_rows(rows: Iterable[Mapping[str, Any]],
              spec: Sequence[tuple[str, str]]) -> tuple[list[dict[str, Any]], list[str]]:
    """Flatten nested result rows to scalar columns, by ``spec``: (key, column) pairs.

    A scalar value goes to ``column``; a list to one column per entry, ``column`` with
    ``{i}`` replaced by 1, 2, ... (``("floors_pp_m", "floor{i}_pp_m")``); a dict to one column
    per key, ``{k}`` replaced by the key with ``-`` as ``_``
    (``("certified_delay_s", "certified_{k}_s")``). Returns (rows, column names in order).
    """
    rows = list(rows)
    columns: list[str] = []
    out: list[dict[str, Any]] = [{} for _ in rows]
    for key, col in spec:
        for r, o in zip(rows, out, strict=True):
            v = r.get(key)
            if "{i}" in col:
                names = [col.format(i=i + 1) for i in range(len(v or ()))]
                values = list(v or ())
            elif "{k}" in col:
                names = [col.format(k=str(k).replace("-", "_")) for k in (v or {})]
                values = list((v or {}).values())
            else:
                names, values = [col], [v]
            for n, x in zip(names, values, strict=True):
                o[n] = x
                if n not in columns:
                    columns.append(n)
    return out, columns
