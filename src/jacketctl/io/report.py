"""Report writing: tables (CSV, Markdown, HTML), figures (PNG) and one report per run.

A :class:`Report` collects sections of text, tables and figures and writes::

    DIR/report.md        readable on its own, figures by relative path
    DIR/report.html      self-contained (figures embedded as base64 PNG)
    DIR/tables/*.csv     one file per table
    DIR/figures/*.png    one file per figure

matplotlib is imported only when a figure is added (Agg backend, no screen).
"""

from __future__ import annotations

import base64
import csv
import html
import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

__all__ = ["Table", "Figure", "Report", "fmt"]


def fmt(v: Any, digits: int = 5) -> str:
    """A number for a table cell: ``digits`` significant digits, '-' for None/NaN."""
    if v is None:
        return "-"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, (int,)) and not isinstance(v, bool):
        return str(v)
    if isinstance(v, float):
        if not math.isfinite(v):
            return "-"
        return f"{v:.{digits}g}"
    if isinstance(v, (list, tuple)):
        return ", ".join(fmt(x, digits) for x in v)
    return str(v)


@dataclass
class Table:
    """A table: ``columns`` are (key, heading) pairs; ``rows`` are dicts by key."""

    name: str
    title: str
    columns: list[tuple[str, str]]
    rows: list[dict[str, Any]] = field(default_factory=list)
    note: str = ""
    flag: str = ""  # a key whose truthy value marks the row as flagged (shown with "!")

    def cell(self, row: dict[str, Any], key: str) -> str:
        return fmt(row.get(key))

    def to_csv(self, path: Path) -> None:
        with path.open("w", newline="", encoding="utf-8") as fh:
            w = csv.writer(fh)
            w.writerow([k for k, _ in self.columns])
            for r in self.rows:
                w.writerow([_csv_value(r.get(k)) for k, _ in self.columns])

    def to_markdown(self) -> str:
        head = "| " + " | ".join(h for _, h in self.columns) + " |"
        sep = "|" + "|".join("---" for _ in self.columns) + "|"
        lines = [f"**{self.title}**", "", head, sep]
        for r in self.rows:
            cells = [self.cell(r, k) for k, _ in self.columns]
            if self.flag and r.get(self.flag):
                cells[0] = "! " + cells[0]
            lines.append("| " + " | ".join(c.replace("|", "/") for c in cells) + " |")
        if self.note:
            lines += ["", self.note]
        return "\n".join(lines)

    def to_html(self) -> str:
        head = "".join(f"<th>{html.escape(h)}</th>" for _, h in self.columns)
        body = []
        for r in self.rows:
            cls = ' class="flag"' if self.flag and r.get(self.flag) else ""
            cells = "".join(f"<td>{html.escape(self.cell(r, k))}</td>" for k, _ in self.columns)
            body.append(f"<tr{cls}>{cells}</tr>")
        note = f"<p class='note'>{html.escape(self.note)}</p>" if self.note else ""
        return (f"<h3>{html.escape(self.title)}</h3><table><thead><tr>{head}</tr></thead>"
                f"<tbody>{''.join(body)}</tbody></table>{note}")


def _csv_value(v: Any) -> Any:
    if v is None:
        return ""
    if isinstance(v, float) and not math.isfinite(v):
        return ""
    if isinstance(v, (list, tuple)):
        return ";".join(str(_csv_value(x)) for x in v)
    return v


@dataclass
class Figure:
    """A matplotlib figure to be written as ``figures/<name>.png``."""

    name: str
    caption: str
    fig: Any  # matplotlib.figure.Figure


class Report:
    """Sections of Markdown text, tables and figures, written to a directory."""

    def __init__(self, title: str) -> None:
        self.title = title
        self.items: list[tuple[str, Any]] = []

    def heading(self, text: str) -> None:
        self.items.append(("h", text))

    def text(self, md: str) -> None:
        self.items.append(("p", md))

    def table(self, table: Table) -> None:
        self.items.append(("t", table))

    def figure(self, fig: Figure) -> None:
        self.items.append(("f", fig))

    def write(self, out: str | Path) -> dict[str, Path]:
        """Write report.md, report.html, tables/, figures/; returns the paths."""
        out = Path(out)
        (out / "tables").mkdir(parents=True, exist_ok=True)
        (out / "figures").mkdir(parents=True, exist_ok=True)
        md = [f"# {self.title}", ""]
        body = [f"<h1>{html.escape(self.title)}</h1>"]
        for kind, item in self.items:
            if kind == "h":
                md += [f"## {item}", ""]
                body.append(f"<h2>{html.escape(item)}</h2>")
            elif kind == "p":
                md += [item, ""]
                body.append(_md_paragraphs_to_html(item))
            elif kind == "t":
                item.to_csv(out / "tables" / f"{item.name}.csv")
                md += [item.to_markdown(), "", f"(CSV: `tables/{item.name}.csv`)", ""]
                body.append(item.to_html())
            else:
                png = out / "figures" / f"{item.name}.png"
                item.fig.savefig(png, dpi=110, bbox_inches="tight",
                                 metadata={"Software": None})  # deterministic bytes
                import matplotlib.pyplot as plt

                plt.close(item.fig)
                md += [f"![{item.caption}](figures/{item.name}.png)", "", f"*{item.caption}*", ""]
                b64 = base64.b64encode(png.read_bytes()).decode("ascii")
                body.append(f"<figure><img alt='{html.escape(item.caption)}' "
                            f"src='data:image/png;base64,{b64}'/><figcaption>"
                            f"{html.escape(item.caption)}</figcaption></figure>")
        (out / "report.md").write_text("\n".join(md), encoding="utf-8")
        page = (
            "<!DOCTYPE html><html><head><meta charset='utf-8'>"
            f"<title>{html.escape(self.title)}</title><style>{_CSS}</style></head><body>"
            + "\n".join(body)
            + "</body></html>"
        )
        (out / "report.html").write_text(page, encoding="utf-8")
        return {"md": out / "report.md", "html": out / "report.html"}


_CSS = (
    "body{font-family:sans-serif;max-width:70em;margin:2em auto;line-height:1.4}"
    "table{border-collapse:collapse;margin:.5em 0}td,th{border:1px solid #bbb;"
    "padding:.2em .5em;text-align:right}th{background:#eee}tr.flag td{background:#fee}"
    "img{max-width:100%}.note{font-size:.9em;color:#444}code{background:#f4f4f4}"
)


def _md_paragraphs_to_html(md: str) -> str:
    out = []
    for para in md.split("\n\n"):
        lines = para.strip().splitlines()
        if lines and all(ln.lstrip().startswith("- ") for ln in lines):
            items = "".join(f"<li>{_inline(ln.lstrip()[2:])}</li>" for ln in lines)
            out.append(f"<ul>{items}</ul>")
        elif lines:
            out.append(f"<p>{_inline(' '.join(lines))}</p>")
    return "\n".join(out)


def _inline(text: str) -> str:
    t = html.escape(text)
    t = re.sub(r"`([^`]+)`", r"<code>\1</code>", t)
    t = re.sub(r"\*\*([^*]+)\*\*", r"<b>\1</b>", t)
    return t
