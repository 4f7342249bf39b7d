"""NumPy-style docstring sections (``Parameters``, ``Returns``, ``Attributes``, ...) for
autodoc, through napoleon's :class:`~sphinx.ext.napoleon.NumpyDocstring`.

As ``sphinx.ext.napoleon``, with two differences that suit jacketctl's prose docstrings:
types, in Parameters and Attributes alike, stay plain text (``ndarray (n,)``, ``callable
f(x, t)`` are prose, not names to link), and the docstrings of data and attributes (``#:``
comments) are not read as NumPy sections: napoleon would take the text before a first
colon ("x, u, f: about 180 bytes ...") for a type.

A ``|`` in a docstring is an absolute value or a norm (``|x|``, ``||f(x, t)||``): the
docstrings are read with ``help()`` as often as here, so they write math as plain text, and
the project uses no reST substitutions. :func:`escape_bars` escapes every ``|`` outside
inline literals, roles and literal blocks before the docstring is parsed.
"""

from __future__ import annotations

import re
from typing import Any

from sphinx.application import Sphinx
from sphinx.ext.napoleon import Config, NumpyDocstring

CONFIG = Config(napoleon_google_docstring=False, napoleon_numpy_docstring=True,
                napoleon_use_param=False, napoleon_use_rtype=False, napoleon_use_ivar=True,
                napoleon_preprocess_types=False)

#: autodoc object kinds whose docstring is prose, never a NumPy section layout.
PLAIN = ("data", "attribute", "property")


# inline literals (``...``), roles (:role:`...`) and interpreted text (`...`): kept as written
_VERBATIM = re.compile(r"``.+?``|(?::[\w:.+-]+:)?`[^`]+`_{0,2}")


def _escape_line(line: str) -> str:
    out, pos = [], 0
    for m in _VERBATIM.finditer(line):
        out.append(line[pos:m.start()].replace("|", "\\|"))
        out.append(m.group(0))
        pos = m.end()
    out.append(line[pos:].replace("|", "\\|"))
    return "".join(out)


def escape_bars(lines: list[str]) -> list[str]:
    """``lines`` with each ``|`` escaped (``\\|``), except inside inline literals, roles and
    literal blocks (the indented lines after a line ending in ``::``) and doctests."""
    out: list[str] = []
    block_indent: int | None = None  # indentation of the paragraph that opened a block
    for line in lines:
        stripped = line.lstrip()
        indent = len(line) - len(stripped)
        if block_indent is not None:
            if not stripped or indent > block_indent:
                out.append(line)
                continue
            block_indent = None
        if stripped.startswith(">>>") or stripped.startswith("..."):
            out.append(line)
            continue
        out.append(_escape_line(line))
        if stripped.endswith("::"):
            block_indent = indent
    return out


class ProseNumpyDocstring(NumpyDocstring):
    """Attributes as a field list, ``name : text`` as the name and one run of prose (the
    project writes shapes, units and bounds, often whole sentences, after the colon), not
    a type to cross-reference."""

    def _parse_attributes_section(self, section: str) -> list[str]:
        fields = [(name, "", [kind, *desc] if kind else desc)
                  for name, kind, desc in self._consume_fields()]
        return self._format_fields("Attributes", fields)


def process_docstring(app: Sphinx, what: str, name: str, obj: Any, options: Any,
                      lines: list[str]) -> None:
    lines[:] = escape_bars(lines)
    if what in PLAIN:
        return
    lines[:] = ProseNumpyDocstring(lines, CONFIG, app, what, name, obj, options).lines()


def setup(app: Sphinx) -> dict[str, Any]:
    app.setup_extension("sphinx.ext.autodoc")
    app.connect("autodoc-process-docstring", process_docstring)
    return {"version": "1", "parallel_read_safe": True, "parallel_write_safe": True}
