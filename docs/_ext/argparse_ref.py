"""Sphinx directive ``argparse-reference``: the CLI reference, generated from the parser.

Usage (in MyST)::

    ```{argparse-reference} jacketctl.cli:build_parser
    ```

imports the module, calls the function (it must return an :class:`argparse.ArgumentParser`)
and emits one section per command, sub-commands included (``jacketctl design sfc``): its
summary, usage line, description, and every argument with its metavar, help, default and
choices. Nothing is written by hand, so the page cannot drift from the parser. A function
that cannot be imported fails the build.

argparse has no public API to walk a parser; like every argparse documenter, this reads its
``_actions`` and the ``_SubParsersAction`` choices.
"""

from __future__ import annotations

import argparse
import importlib
import os
from collections.abc import Iterator
from typing import Any

from docutils import nodes
from sphinx.application import Sphinx
from sphinx.errors import ExtensionError
from sphinx.util.docutils import SphinxDirective

#: Width of the generated usage lines (argparse otherwise wraps at the terminal's width).
USAGE_COLUMNS = 88


def load_parser(path: str) -> argparse.ArgumentParser:
    """The parser returned by ``module:function`` (``jacketctl.cli:build_parser``)."""
    mod_name, sep, func_name = path.partition(":")
    if not sep or not mod_name or not func_name:
        raise ExtensionError(f"argparse-reference: expected 'module:function', got {path!r}")
    try:
        func = getattr(importlib.import_module(mod_name), func_name)
    except (ImportError, AttributeError) as exc:
        raise ExtensionError(f"argparse-reference: cannot import {path}: {exc}") from exc
    parser = func()
    if not isinstance(parser, argparse.ArgumentParser):
        raise ExtensionError(f"argparse-reference: {path}() returned {type(parser).__name__}, "
                             "not an argparse.ArgumentParser")
    return parser


def _subparsers(parser: argparse.ArgumentParser) -> Iterator[tuple[str, str, Any]]:
    """(name, one-line help, sub-parser) of each sub-command, in the parser's order."""
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            helps = {a.dest: a.help for a in action._choices_actions}
            for name, sub in action.choices.items():
                yield name, _expand(helps.get(name) or "", {"prog": sub.prog}), sub


def _expand(text: str, params: dict[str, Any]) -> str:
    """argparse's ``%(default)s`` / ``%%`` expansion of a help string."""
    try:
        return text % params
    except (KeyError, TypeError, ValueError):
        return text


def _usage(parser: argparse.ArgumentParser) -> str:
    old = os.environ.get("COLUMNS")
    os.environ["COLUMNS"] = str(USAGE_COLUMNS)
    try:
        usage = parser.format_usage()
    finally:
        if old is None:
            del os.environ["COLUMNS"]
        else:
            os.environ["COLUMNS"] = old
    return usage.removeprefix("usage: ").rstrip()


def _term(action: argparse.Action) -> str:
    if not action.option_strings:  # a positional argument
        return str(action.metavar or action.dest)
    if action.nargs == 0:  # a flag
        return ", ".join(action.option_strings)
    meta = action.metavar or action.dest.upper()
    if isinstance(meta, tuple):
        meta = " ".join(meta)
    return ", ".join(f"{opt} {meta}" for opt in action.option_strings)


def _arguments(parser: argparse.ArgumentParser) -> nodes.definition_list | None:
    items = []
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction) or action.help == argparse.SUPPRESS:
            continue
        params = {**vars(action), "prog": parser.prog}
        if action.choices is not None:
            params["choices"] = ", ".join(map(str, action.choices))
        body = nodes.definition()
        help_ = _expand(action.help or "", params)
        body += nodes.paragraph(text=help_)
        facts = []
        if action.choices is not None:
            facts.append("choices: " + ", ".join(map(str, action.choices)))
        if (action.option_strings and action.nargs != 0 and action.default is not None
                and action.default != argparse.SUPPRESS and "default" not in help_.lower()):
            facts.append(f"default: {action.default}")
        if action.required and action.option_strings:
            facts.append("required")
        if facts:
            body += nodes.paragraph(text="(" + "; ".join(facts) + ")")
        term = nodes.term()
        term += nodes.literal(text=_term(action))
        items.append(nodes.definition_list_item("", term, body))
    if not items:
        return None
    return nodes.definition_list("", *items)


class ArgparseReference(SphinxDirective):
    """Emit the reference of a parser and all its sub-commands."""

    required_arguments = 1
    has_content = False

    def run(self) -> list[nodes.Node]:
        parser = load_parser(self.arguments[0])
        return self._parser_nodes(parser, summary="", top=True)

    def _parser_nodes(self, parser: argparse.ArgumentParser, summary: str,
                      top: bool = False) -> list[nodes.Node]:
        out: list[nodes.Node] = []
        if summary:
            out.append(nodes.paragraph(text=summary))
        if parser.description:
            out.append(nodes.paragraph(text=parser.description))
        out.append(nodes.literal_block(text=_usage(parser), language="text"))
        args = _arguments(parser)
        if args is not None:
            out.append(args)
        if parser.epilog:
            out.append(nodes.paragraph(text=parser.epilog))
        for name, help_, sub in _subparsers(parser):
            section = nodes.section(ids=[nodes.make_id("cli " + sub.prog)])
            section += nodes.title(text=sub.prog)
            section.extend(self._parser_nodes(sub, summary=help_ or name))
            out.append(section)
        return out


def setup(app: Sphinx) -> dict[str, Any]:
    app.add_directive("argparse-reference", ArgparseReference)
    return {"version": "1", "parallel_read_safe": True, "parallel_write_safe": True}
