"""A sweep's files: the tidy table (Parquet and CSV), ``parts/`` (one Parquet file per
finished task, what a resumed sweep matches by case hash), the figures and the copied
configuration. pyarrow is imported only when used."""

from __future__ import annotations

import csv
import os
import sys
import time
from pathlib import Path
from typing import Any

from ..sweep_figures import write_figures

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10
    import tomli as tomllib

from .config import SweepConfig, resolve_preset_path

__all__ = ["write_part", "read_parts", "read_results", "write_outputs", "copy_config",
           "column_order"]

_STR_COLS = {"case_id", "controller", "wave_kind", "error", "method", "spectral_status",
             "spectral_reason"}
_INT_COLS = {"case_index", "sample", "sea_seed", "components", "steps", "iterations"}
_BOOL_COLS = {"diverged", "stable", "converged"}


def column_order(rows: list[dict[str, Any]]) -> list[str]:
    """The table's columns: the case's inputs first, then the rest as first seen, then
    ``error`` and ``wall_s`` (the order of ``results.parquet``)."""
    first = ["case_index", "case_id", "sample", "controller", "tau_s", "mu", "wave_kind",
             "height_m", "frequency_rad_s", "hs_m", "tp_s", "gamma", "sea_seed", "components"]
    seen = dict.fromkeys(first)
    for r in rows:
        for k in r:
            seen.setdefault(k, None)
    tail = ["error", "wall_s"]
    cols = [c for c in seen if c not in tail] + tail
    return cols


def _arrow_table(rows: list[dict[str, Any]], columns: list[str] | None = None):
    import pyarrow as pa

    cols = columns or column_order(rows)
    fields = []
    for c in cols:
        t = (pa.string() if c in _STR_COLS else pa.int64() if c in _INT_COLS else
             pa.bool_() if c in _BOOL_COLS else pa.float64())
        fields.append(pa.field(c, t))
    schema = pa.schema(fields)
    data = {c: [r.get(c) for r in rows] for c in cols}
    return pa.Table.from_pydict(data, schema=schema)


def write_part(parts: Path, rows: list[dict[str, Any]]) -> None:
    """One finished task's ``rows`` as a new Parquet file in ``parts/`` (atomically)."""
    import pyarrow.parquet as pq

    parts.mkdir(parents=True, exist_ok=True)
    name = f"part-{time.time_ns():020d}-{os.getpid()}"
    tmp = parts / f".{name}.tmp"
    pq.write_table(_arrow_table(rows), tmp)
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


def read_results(out: str | Path):
    """The sweep's tidy table (a ``pyarrow.Table``) from ``out/results.parquet``."""
    import pyarrow.parquet as pq

    return pq.read_table(Path(out) / "results.parquet")


def write_outputs(cfg: SweepConfig, out: Path, rows: list[dict[str, Any]],
                   figures: bool) -> dict[str, str]:
    """The tidy table ``rows`` as ``out/results.parquet`` and ``out/results.csv`` and, with
    ``figures``, the PNG figures; returns the written paths by role."""
    import pyarrow.parquet as pq

    table = _arrow_table(rows)
    pq.write_table(table, out / "results.parquet")
    # csv module rather than pyarrow's writer: a plain header, floats as repr (round-trip)
    with (out / "results.csv").open("w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        w.writerow(table.column_names)
        for r in table.to_pylist():
            w.writerow(["" if v is None else repr(v) if isinstance(v, float) else v
                        for v in r.values()])
    files = {"parquet": str(out / "results.parquet"), "csv": str(out / "results.csv")}
    if figures:
        for name, path in write_figures(rows, out / "figures").items():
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
