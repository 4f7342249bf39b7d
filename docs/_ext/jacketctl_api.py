"""Sphinx directives for jacketctl's API reference, generated from the package itself.

``.. layer-modules:: jacketctl.model`` documents (autodoc) every public module of a layer,
found by walking the package, so a module added to a layer is in the reference without
anyone editing a page. Modules and packages whose name starts with ``_`` are private
(docs/architecture.md) and left out.

``.. curated-api:: jacketctl`` lists the curated namespace (``jacketctl.__all__``): each name,
a link to its documented home in a layer module, and the first paragraph of its docstring.

A reference to a name by another import path than its home (``jacketctl.ClosedLoop``,
``jacketctl.controllers.simulate_controller``: the curated namespace and the packages'
re-exports) resolves to the home's entry (:func:`resolve_alias`), so docstrings may name
any path a user imports from; a path that imports nothing stays unresolved, and with
``nitpicky`` the build fails on it.
"""

from __future__ import annotations

import importlib
import inspect
import pkgutil
import sys
from types import ModuleType
from typing import Any

from docutils import nodes
from docutils.statemachine import StringList
from sphinx.application import Sphinx
from sphinx.errors import ExtensionError
from sphinx.pycode import ModuleAnalyzer, PycodeError
from sphinx.util.docutils import SphinxDirective
from sphinx.util.nodes import nested_parse_with_titles


def public_modules(package: str) -> list[str]:
    """Full names of ``package`` and its public submodules, recursively, sorted (the
    package first)."""
    pkg = importlib.import_module(package)
    names = [package]
    if hasattr(pkg, "__path__"):
        for info in pkgutil.walk_packages(pkg.__path__, prefix=package + "."):
            parts = info.name.removeprefix(package + ".").split(".")
            if any(p.startswith("_") for p in parts):
                continue
            names.append(info.name)
    return [names[0], *sorted(names[1:])]


def reexports(module: str) -> dict[str, str]:
    """Classes and functions that ``module`` lists in ``__all__`` but defines elsewhere in
    the package: name -> defining module."""
    mod = importlib.import_module(module)
    out = {}
    for name in getattr(mod, "__all__", ()):
        obj = getattr(mod, name, None)
        home = getattr(obj, "__module__", None)
        if ((inspect.isclass(obj) or inspect.isfunction(obj)) and home != module
                and home and home.split(".")[0] == module.split(".")[0]):
            out[name] = home
    return out


def _summary(doc: str | None) -> str:
    """The first paragraph of a docstring, on one line."""
    if not doc:
        return ""
    lines = inspect.cleandoc(doc).splitlines()
    first: list[str] = []
    for line in lines:
        if not line.strip():
            break
        first.append(line.strip())
    return " ".join(first)


def home_of(namespace: ModuleType, name: str) -> tuple[str, str]:
    """(module, summary) of a curated name: the layer module that defines it (a class or
    function's ``__module__``; for data, the module whose ``__all__`` lists the same object)
    and the first paragraph of its docstring (for data, its ``#:`` comment)."""
    obj = getattr(namespace, name)
    home = getattr(obj, "__module__", None)
    if inspect.isclass(obj) or inspect.isfunction(obj):
        if home and home.startswith(namespace.__name__ + "."):
            return home, _summary(obj.__doc__)
    for mod_name, mod in sorted(sys.modules.items()):
        if (mod_name.startswith(namespace.__name__ + ".") and mod is not None
                and name in getattr(mod, "__all__", ()) and getattr(mod, name, None) is obj
                and getattr(mod, "__name__", mod_name) == mod_name):
            try:
                attr_docs = ModuleAnalyzer.for_module(mod_name).find_attr_docs()
            except PycodeError:
                attr_docs = {}
            doc = " ".join(attr_docs.get(("", name), [])).strip()
            return mod_name, doc or f"a ``{type(obj).__name__}``"
    raise ExtensionError(f"curated-api: cannot find the module defining {namespace.__name__}."
                         f"{name}")


class LayerModules(SphinxDirective):
    """One section per public module of a layer, each an ``automodule``."""

    required_arguments = 1

    def run(self) -> list[nodes.Node]:
        try:
            modules = public_modules(self.arguments[0])
        except ImportError as exc:
            raise ExtensionError(f"layer-modules: cannot import {self.arguments[0]}: "
                                 f"{exc}") from exc
        lines: list[str] = []
        for mod in modules:
            title = f"``{mod}``"
            lines += [title, "-" * len(title), "", f".. automodule:: {mod}"]
            moved = reexports(mod)
            if moved:  # documented once, at home: one target per object, no ambiguous links
                lines.append(f"   :exclude-members: {', '.join(moved)}")
            lines.append("")
            if moved:
                links = ", ".join(f":py:obj:`{name} <{home}.{name}>`"
                                  for name, home in moved.items())
                lines += [f"Also importable from ``{mod}``: {links}.", ""]
        content = StringList(lines, source=f"<layer-modules {self.arguments[0]}>")
        node = nodes.section()
        node.document = self.state.document
        nested_parse_with_titles(self.state, content, node)
        return list(node.children)


class CuratedApi(SphinxDirective):
    """A table of the names in a package's ``__all__``, linked to their documented homes."""

    required_arguments = 1

    def run(self) -> list[nodes.Node]:
        namespace = importlib.import_module(self.arguments[0])
        names = [n for n in namespace.__all__ if not n.startswith("__")]
        lines = [".. list-table::", "   :header-rows: 1", "   :widths: 25 75", "",
                 "   * - name", "     - what it is (defined in)"]
        for name in names:
            home, summary = home_of(namespace, name)
            lines += [f"   * - :py:obj:`{name} <{home}.{name}>`",
                      f"     - {summary} (``{home}``)"]
        content = StringList(lines, source=f"<curated-api {self.arguments[0]}>")
        node = nodes.container()
        self.state.nested_parse(content, 0, node)
        return list(node.children)


def home_path(target: str) -> str | None:
    """The full name at its defining module of the object that ``target`` (a dotted import
    path under jacketctl) names, or None if it imports nothing or is already there."""
    parts = target.split(".")
    for i in range(len(parts) - 1, 0, -1):
        try:
            obj: Any = importlib.import_module(".".join(parts[:i]))
        except ImportError:
            continue
        try:
            for attr in parts[i:]:
                obj = getattr(obj, attr)
        except AttributeError:
            return None
        module, qualname = getattr(obj, "__module__", None), getattr(obj, "__qualname__", None)
        if not (isinstance(module, str) and isinstance(qualname, str)):
            return None
        home = f"{module}.{qualname}"
        return None if home == target else home
    return None


def resolve_alias(app: Sphinx, env: Any, node: Any, contnode: Any) -> Any:
    """``missing-reference``: a jacketctl name by a re-export path -> its home's entry."""
    target = node.get("reftarget", "")
    if node.get("refdomain") != "py" or not target.startswith("jacketctl."):
        return None
    home = home_path(target)
    if home is None:
        return None
    return env.get_domain("py").resolve_xref(env, node["refdoc"], app.builder,
                                             node["reftype"], home, node, contnode)


def setup(app: Sphinx) -> dict[str, Any]:
    app.connect("missing-reference", resolve_alias)
    app.add_directive("layer-modules", LayerModules)
    app.add_directive("curated-api", CuratedApi)
    return {"version": "1", "parallel_read_safe": True, "parallel_write_safe": True}
