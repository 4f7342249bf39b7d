"""Results as pandas tables: the one helper behind every ``to_dataframe()``.

pandas is optional (the ``pandas`` extra: ``pip install 'jacketctl[pandas]'``): it is imported
only when a table is asked for, and its absence is a one-line :class:`PandasMissingError`.
Column names carry their SI unit as a suffix (``tau_s``, ``floor1_pp_m``, ``control_range_n``,
``omega_rad_s``); a column without one is a name, a count, a flag or a ratio.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from typing import Any

__all__ = ["MISSING_PANDAS", "PandasMissingError", "require_pandas", "frame", "flat_rows",
           "floor_frame"]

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


def floor_frame(floors_pp, floor_names=None, *, floors_rms=None, accel_peak=None,
                accel_rms=None, g: float | None = None) -> Any:
    """The per-floor measures as a ``pandas.DataFrame``, one row per output of y = C x.

    floors_pp (n_out,) m; floor_names (default 1, 2, ...); floors_rms (n_out,) m or None;
    accel_peak, accel_rms (n_out,) m/s^2 or None (both given: four acceleration columns, in
    m/s^2 and in g, ``g`` m/s^2 then required). Columns: ``floor``, ``peak_to_peak_m``
    [, ``rms_m``] [, ``accel_peak_m_s2``, ``accel_peak_g``, ``accel_rms_m_s2``,
    ``accel_rms_g``]. A ValueError when the names do not match the outputs.
    """
    n = len(floors_pp)
    names = list(range(1, n + 1)) if floor_names is None else list(floor_names)
    if len(names) != n:
        raise ValueError(f"floor_names: {n} outputs, got {len(names)} names")
    rows: list[dict[str, Any]] = [{"floor": f, "peak_to_peak_m": float(p)}
                                  for f, p in zip(names, floors_pp, strict=True)]
    cols = ["floor", "peak_to_peak_m"]
    if floors_rms is not None:
        for row, r in zip(rows, floors_rms, strict=True):
            row["rms_m"] = float(r)
        cols.append("rms_m")
    if accel_peak is not None and accel_rms is not None:
        if g is None:
            raise ValueError("g: required with accelerations (m/s^2)")
        for row, ap, ar in zip(rows, accel_peak, accel_rms, strict=True):
            row.update(accel_peak_m_s2=float(ap), accel_peak_g=float(ap) / g,
                       accel_rms_m_s2=float(ar), accel_rms_g=float(ar) / g)
        cols += ["accel_peak_m_s2", "accel_peak_g", "accel_rms_m_s2", "accel_rms_g"]
    return frame(rows, cols)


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
