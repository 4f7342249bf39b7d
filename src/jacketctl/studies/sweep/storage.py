"""A sweep's files: the tidy table (Parquet and CSV), ``parts/`` (one Parquet file per
finished task, what a resumed sweep matches by case hash), the figures and the copied
configuration. pyarrow is imported only when used."""

from __future__ import annotations

import csv
import os
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from ..sweep_figures import write_figures

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10
    import tomli as tomllib

from .config import SweepConfig, resolve_preset_path

__all__ = ["TableRows", "arrow_table", "write_part", "read_parts", "finished_cases",
           "assemble_table", "read_results", "write_outputs", "copy_config", "column_order",
           "figure_columns"]

_STR_COLS = {"case_id", "controller", "wave_kind", "error", "method", "spectral_status",
             "spectral_reason", "warnings"}
_INT_COLS = {"case_index", "sample", "sea_seed", "components", "steps", "iterations"}
_BOOL_COLS = {"diverged", "stable", "converged"}


class TableRows(Sequence):
    """The rows of an Arrow table as a read-only sequence of dicts, built on access (a
    sweep's driver never holds the whole table as Python objects); ``table`` is the table."""

    def __init__(self, table) -> None:
        self.table = table

    def __len__(self) -> int:
        return self.table.num_rows

    def __getitem__(self, i):
        if isinstance(i, slice):
            return [self[k] for k in range(*i.indices(len(self)))]
        n = len(self)
        if not -n <= i < n:
            raise IndexError("row index out of range")
        return self.table.slice(i % n, 1).to_pylist()[0]

    def __iter__(self):
        for batch in self.table.to_batches(max_chunksize=1024):
            yield from batch.to_pylist()

    def __eq__(self, other: object) -> bool:
        return list(self) == list(other) if isinstance(other, Sequence) else NotImplemented

    def __repr__(self) -> str:
        return f"TableRows({len(self)} rows)"


def column_order(rows: list[dict[str, Any]]) -> list[str]:
    """The table's columns: the case's inputs first, then the rest as first seen, then
    ``error`` and ``wall_s`` (the order of ``results.parquet``)."""
    first = ["case_index", "case_id", "sample", "controller", "tau_s", "mu", "wave_kind",
             "height_m", "frequency_rad_s", "hs_m", "tp_s", "gamma", "sea_seed", "components"]
    seen = dict.fromkeys(first)
    for r in rows:
        for k in r:
            seen.setdefault(k, None)
    tail = ["warnings", "error", "wall_s"]
    cols = [c for c in seen if c not in tail] + tail
    return cols


def arrow_table(rows: list[dict[str, Any]], columns: list[str] | None = None):
    """``rows`` (dicts) as a ``pyarrow.Table`` with the typed columns of ``results.parquet``
    (``columns``, default :func:`column_order`)."""
    import pyarrow as pa

    cols = columns or column_order(rows)
    schema = pa.schema([pa.field(c, _column_type(c)) for c in cols])
    data = {c: [r.get(c) for r in rows] for c in cols}
    return pa.Table.from_pydict(data, schema=schema)


def write_part(parts: Path, rows: list[dict[str, Any]]) -> None:
    """One finished task's ``rows`` as a new Parquet file in ``parts/`` (atomically)."""
    import pyarrow.parquet as pq

    parts.mkdir(parents=True, exist_ok=True)
    name = f"part-{time.time_ns():020d}-{os.getpid()}"
    tmp = parts / f".{name}.tmp"
    pq.write_table(arrow_table(rows), tmp)
    os.replace(tmp, parts / f"{name}.parquet")  # atomic: an interrupted write leaves no part


def read_parts(parts: Path) -> dict[str, dict[str, Any]]:
    """Rows on disk by case id (a later part wins; unreadable parts are ignored)."""
    import pyarrow.parquet as pq

    done: dict[str, dict[str, Any]] = {}
    if not parts.is_dir():
        return done
    for p in sorted(parts.glob("part-*.parquet")):
        try:
            rows = pq.read_table(p).to_pylist()
        except Exception:  # noqa: BLE001 - a damaged part is re-run
            continue
        for r in rows:
            done[r["case_id"]] = r
    return done


def _parts_in_order(parts: Path) -> list:
    """The readable parts as Arrow tables, oldest first (names sort by creation time)."""
    import pyarrow.parquet as pq

    tables = []
    if not parts.is_dir():
        return tables
    for p in sorted(parts.glob("part-*.parquet")):
        try:
            tables.append(pq.read_table(p))
        except Exception:  # noqa: BLE001 - a damaged part is re-run
            continue
    return tables


def finished_cases(parts: Path) -> dict[str, bool]:
    """The cases on disk: case id -> whether its row records an error (a later part wins).
    Reads two columns only: a resumed driver does not load the finished rows."""
    import pyarrow.parquet as pq

    done: dict[str, bool] = {}
    if not parts.is_dir():
        return done
    for p in sorted(parts.glob("part-*.parquet")):
        try:
            t = pq.read_table(p, columns=["case_id", "error"])
        except Exception:  # noqa: BLE001 - a damaged part is re-run
            continue
        for cid, err in zip(t.column("case_id").to_pylist(), t.column("error").to_pylist(),
                            strict=True):
            done[cid] = bool(err)
    return done


def assemble_table(parts: Path, case_index: dict[str, int]):
    """The sweep's table (a ``pyarrow.Table``) from ``parts/``: one row per case of
    ``case_index`` (case id -> position), in case order, the latest part winning for a
    case stored twice, with a ``case_index`` column; columns as :func:`column_order` gives
    for the rows in case order. Columnar all the way: the driver never holds the rows as
    Python objects (8 bytes per number rather than a boxed float in a dict)."""
    import pyarrow as pa

    tables = _parts_in_order(parts)
    if not tables:
        return arrow_table([])
    # the column order of the rows in case order: parts by their first case, each part's
    # own (first-seen) order; equal to column_order() over the rows when parts are batches
    # of consecutive cases, and independent of the order the parts finished in
    def first_case(t) -> int:
        idx = [case_index[c] for c in t.column("case_id").to_pylist() if c in case_index]
        return min(idx) if idx else len(case_index)

    keys: dict[str, None] = {}
    for t in sorted(tables, key=first_case):
        keys.update(dict.fromkeys(t.column_names))
    cols = column_order([keys])
    aligned = []
    for t in tables:
        n = t.num_rows
        arrays = [t.column(c) if c in t.column_names else
                  pa.nulls(n, type=_column_type(c)) for c in cols]
        aligned.append(pa.table(arrays, names=cols))
    table = pa.concat_tables(aligned)  # parts oldest first: a later row of a case wins
    ids = table.column("case_id").to_pylist()
    last = {cid: row for row, cid in enumerate(ids) if cid in case_index}
    order = sorted(last.values(), key=lambda row: case_index[ids[row]])
    table = table.take(pa.array(order, pa.int64()))
    index = pa.array([case_index[c] for c in table.column("case_id").to_pylist()], pa.int64())
    return table.set_column(table.column_names.index("case_index"), "case_index", index)


def _column_type(c: str):
    import pyarrow as pa

    return (pa.string() if c in _STR_COLS else pa.int64() if c in _INT_COLS else
            pa.bool_() if c in _BOOL_COLS else pa.float64())


def read_results(out: str | Path):
    """The sweep's tidy table (a ``pyarrow.Table``) from ``out/results.parquet``."""
    import pyarrow.parquet as pq

    return pq.read_table(Path(out) / "results.parquet")


def figure_columns(names: list[str]) -> list[str]:
    """The columns the figures read (inputs, status, floor and force measures): the driver
    hands the figures only these, not the whole table."""
    keep = {"controller", "tau_s", "mu", "wave_kind", "frequency_rad_s", "tp_s", "hs_m",
            "height_m", "error", "diverged", "stable", "control_range_n", "control_sig_pp_n"}
    return [c for c in names if c in keep or c.endswith("_pp_m")
            or c.endswith("_accel_rms_m_s2")
            or (c.startswith("act") and c.endswith("_control_range_n"))]  # m > 1: per TMD


def write_outputs(cfg: SweepConfig, out: Path, rows, figures: bool) -> dict[str, str]:
    """The tidy table ``rows`` (a ``pyarrow.Table``, or a list of row dicts) as
    ``out/results.parquet`` and ``out/results.csv`` and, with ``figures``, the PNG figures;
    returns the written paths by role."""
    import pyarrow.parquet as pq

    table = rows if hasattr(rows, "column_names") else arrow_table(rows)
    pq.write_table(table, out / "results.parquet")
    # csv module rather than pyarrow's writer: a plain header, floats as repr (round-trip);
    # in record batches, so the rows never exist as Python objects all at once
    with (out / "results.csv").open("w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        w.writerow(table.column_names)
        for batch in table.to_batches(max_chunksize=1024):
            for r in batch.to_pylist():
                w.writerow(["" if v is None else repr(v) if isinstance(v, float) else v
                            for v in r.values()])
    files = {"parquet": str(out / "results.parquet"), "csv": str(out / "results.csv")}
    if figures:
        small = table.select(figure_columns(table.column_names)).to_pylist()
        for name, path in write_figures(small, out / "figures").items():
            files[f"figure_{name}"] = str(path)
    return files


def copy_config(src: str | Path, out: str | Path) -> None:
    """Keep the configuration next to its results (``out/config.toml``), written so that it
    re-runs identically from there: a relative preset file (relative to ``src``) and a
    relative ``design.cache_dir`` (relative to the working directory) become absolute, and
    the default ``name`` (the file's stem) is written out; everything else is kept (comments
    are not)."""
    import tomli_w

    dst = Path(out) / "config.toml"
    Path(out).mkdir(parents=True, exist_ok=True)
    data = tomllib.loads(Path(src).read_text(encoding="utf-8"))
    resolve_preset_path(data, src)
    data.setdefault("name", Path(src).stem)  # the default name is the file's stem
    design = data.get("design")
    if isinstance(design, dict) and isinstance(design.get("cache_dir"), str):
        design["cache_dir"] = str(Path(design["cache_dir"]).expanduser().resolve())
    text = (f"# jacketctl sweep: the configuration of this run, from {Path(src).name}; "
            "relative paths made absolute\n" + tomli_w.dumps(data))
    dst.write_text(text, encoding="utf-8")
