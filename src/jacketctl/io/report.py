"""Report writing: tables (CSV, Markdown, HTML), figures (PNG) and one report per run.

A :class:`Report` collects sections of text, tables and figures and writes::

    DIR/report.md        readable on its own, figures by relative path
    DIR/report.html      self-contained (figures embedded as base64 PNG)
    DIR/tables/*.csv     one file per table
    DIR/figures/*.png    one file per figure

The HTML page is the jinja2 template ``templates/report.html.j2`` (package data, autoescaped);
the Markdown of text sections is rendered by markdown-it-py (CommonMark, raw HTML escaped).
Both outputs are deterministic: the same report gives the same bytes. matplotlib is imported
only when a figure is written (the caller made it; Agg backend, no screen).
"""

from __future__ import annotations

import base64
import csv
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import jinja2
from markdown_it import MarkdownIt
from markupsafe import Markup

__all__ = ["Table", "Figure", "Report", "fmt", "markdown_html"]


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

    def view(self) -> dict[str, Any]:
        """What the HTML template shows: title, headings, rows of cell strings (flagged or
        not), note."""
        return {"kind": "table", "title": self.title, "note": self.note,
                "headings": [h for _, h in self.columns],
                "rows": [{"flag": bool(self.flag and r.get(self.flag)),
                          "cells": [self.cell(r, k) for k, _ in self.columns]}
                         for r in self.rows]}

    def to_html(self) -> str:
        """The table as an HTML fragment (the template's ``table`` macro; escaped)."""
        return _TEMPLATE.render(only_table=self.view())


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
        views: list[dict[str, Any]] = []
        for kind, item in self.items:
            if kind == "h":
                md += [f"## {item}", ""]
                views.append({"kind": "heading", "text": item})
            elif kind == "p":
                md += [item, ""]
                views.append({"kind": "text", "html": markdown_html(item)})
            elif kind == "t":
                item.to_csv(out / "tables" / f"{item.name}.csv")
                md += [item.to_markdown(), "", f"(CSV: `tables/{item.name}.csv`)", ""]
                views.append(item.view())
            else:
                png = out / "figures" / f"{item.name}.png"
                item.fig.savefig(png, dpi=110, bbox_inches="tight",
                                 metadata={"Software": None})  # deterministic bytes
                import matplotlib.pyplot as plt

                plt.close(item.fig)
                md += [f"![{item.caption}](figures/{item.name}.png)", "", f"*{item.caption}*", ""]
                views.append({"kind": "figure", "caption": item.caption,
                              "png_base64": base64.b64encode(png.read_bytes()).decode("ascii")})
        (out / "report.md").write_text("\n".join(md), encoding="utf-8")
        page = _TEMPLATE.render(title=self.title, css=Markup(_CSS), items=views)
        (out / "report.html").write_text(page, encoding="utf-8")
        return {"md": out / "report.md", "html": out / "report.html"}


_CSS = (
    "body{font-family:sans-serif;max-width:70em;margin:2em auto;line-height:1.4}"
    "table{border-collapse:collapse;margin:.5em 0}td,th{border:1px solid #bbb;"
    "padding:.2em .5em;text-align:right}th{background:#eee}tr.flag td{background:#fee}"
    "img{max-width:100%}.note{font-size:.9em;color:#444}code{background:#f4f4f4}"
)


#: CommonMark without raw HTML: a ``<`` in a report's text is shown, never interpreted.
_MARKDOWN = MarkdownIt("commonmark", {"html": False})


def markdown_html(md: str) -> Markup:
    """The HTML of a Markdown text section (paragraphs, lists, ``code``, **bold**)."""
    return Markup(_MARKDOWN.render(md))


_ENV = jinja2.Environment(
    loader=jinja2.PackageLoader("jacketctl.io", "templates"),
    autoescape=True,  # every value the template shows is escaped unless marked Markup
    undefined=jinja2.StrictUndefined,
    keep_trailing_newline=True,
)
_TEMPLATE = _ENV.get_template("report.html.j2")
