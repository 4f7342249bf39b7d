"""Sphinx directive ``pydantic-schema``: a pydantic model's fields as a table.

Usage (in MyST)::

    ```{pydantic-schema} jacketctl.model.presets:PresetFileSchema
    ```

imports the class, takes its ``model_json_schema()`` (the schema pydantic validates with,
so the page says what the code accepts) and renders one table per model, nested models
(``$defs``) included: field (the key a user writes, i.e. the alias), type (with its bounds),
default (or "required") and description. A class that cannot be imported, or that is not a
pydantic model, fails the build: the page never documents a schema the code does not have.
"""

from __future__ import annotations

import importlib
import json
from typing import Any

from docutils import nodes
from sphinx.application import Sphinx
from sphinx.errors import ExtensionError
from sphinx.util.docutils import SphinxDirective

_BOUNDS = (("exclusiveMinimum", ">"), ("minimum", ">="), ("exclusiveMaximum", "<"),
           ("maximum", "<="), ("minItems", "items >="), ("maxItems", "items <="),
           ("minLength", "length >="), ("maxLength", "length <="), ("pattern", "matches"))


def load_model(path: str) -> type:
    """The pydantic model class named ``module:Class``."""
    mod_name, sep, cls_name = path.partition(":")
    if not sep or not mod_name or not cls_name:
        raise ExtensionError(f"pydantic-schema: expected 'module:Class', got {path!r}")
    try:
        cls = getattr(importlib.import_module(mod_name), cls_name)
    except (ImportError, AttributeError) as exc:
        raise ExtensionError(f"pydantic-schema: cannot import {path}: {exc}") from exc
    if not (isinstance(cls, type) and callable(getattr(cls, "model_json_schema", None))):
        raise ExtensionError(f"pydantic-schema: {path} is not a pydantic model")
    return cls


def type_text(prop: dict[str, Any]) -> str:
    """A JSON-schema property's type in words: ``number (> 0)``, ``array of string``,
    ``Floor | null``."""
    if "$ref" in prop:
        text = prop["$ref"].rsplit("/", 1)[-1]
    elif "anyOf" in prop or "oneOf" in prop:
        text = " | ".join(type_text(p) for p in prop.get("anyOf", prop.get("oneOf")))
    elif "allOf" in prop and len(prop["allOf"]) == 1:
        text = type_text(prop["allOf"][0])
    elif "const" in prop:
        text = json.dumps(prop["const"])
    elif "enum" in prop:
        text = "one of " + ", ".join(json.dumps(v) for v in prop["enum"])
    else:
        kind = prop.get("type", "any")
        if isinstance(kind, list):
            kind = " | ".join(kind)
        if kind == "array":
            if "prefixItems" in prop:
                kind = "[" + ", ".join(type_text(p) for p in prop["prefixItems"]) + "]"
            elif "items" in prop:
                kind = f"array of {type_text(prop['items'])}"
        elif kind == "object" and isinstance(prop.get("additionalProperties"), dict):
            kind = f"table of {type_text(prop['additionalProperties'])}"
        text = kind
    skip = ("minItems", "maxItems") if "prefixItems" in prop else ()  # a fixed-length tuple
    bounds = [f"{op} {json.dumps(prop[key]) if key == 'pattern' else prop[key]}"
              for key, op in _BOUNDS if key in prop and key not in skip]
    return f"{text} ({', '.join(bounds)})" if bounds else text


def _table(rows: list[list[nodes.Node | str]], header: list[str]) -> nodes.table:
    table = nodes.table(classes=["pydantic-schema"])
    group = nodes.tgroup(cols=len(header))
    table += group
    for width in (20, 25, 15, 40):
        group += nodes.colspec(colwidth=width)
    head = nodes.thead()
    group += head
    head += _row(header)
    body = nodes.tbody()
    group += body
    for row in rows:
        body += _row(row)
    return table


def _row(cells: list[nodes.Node | str]) -> nodes.row:
    row = nodes.row()
    for cell in cells:
        entry = nodes.entry()
        entry += cell if isinstance(cell, nodes.Node) else nodes.paragraph(text=cell)
        row += entry
    return row


def _literal(text: str) -> nodes.paragraph:
    para = nodes.paragraph()
    para += nodes.literal(text=text)
    return para


def model_nodes(name: str, schema: dict[str, Any], defs: dict[str, Any]) -> list[nodes.Node]:
    """The description and field table of one (sub-)schema."""
    out: list[nodes.Node] = []
    if schema.get("description"):
        out.append(nodes.paragraph(text=schema["description"]))
    props = schema.get("properties", {})
    required = set(schema.get("required", []))
    rows: list[list[nodes.Node | str]] = []
    for field, prop in props.items():
        if "default" in prop:
            default: nodes.Node | str = _literal(json.dumps(prop["default"]))
        else:
            default = "required" if field in required else "(none)"
        rows.append([_literal(field), _literal(type_text(prop)), default,
                     prop.get("description", "")])
    if rows:
        out.append(_table(rows, ["field", "type", "default", "description"]))
    else:
        out.append(nodes.paragraph(text=f"{name} has no fields."))
    extra = schema.get("additionalProperties")
    if extra is False:
        out.append(nodes.paragraph(text="Unknown keys are rejected."))
    return out


class PydanticSchema(SphinxDirective):
    """Render ``module:Class``'s JSON schema: its table, then one per nested model."""

    required_arguments = 1
    has_content = False

    def run(self) -> list[nodes.Node]:
        path = self.arguments[0]
        cls = load_model(path)
        schema = cls.model_json_schema()
        defs = schema.get("$defs", {})
        out: list[nodes.Node] = [_literal(path)]
        out.extend(model_nodes(cls.__name__, schema, defs))
        for name, sub in defs.items():
            if sub.get("type") != "object" and "properties" not in sub:
                continue  # an enum: its values are written in the field's type
            out.append(nodes.rubric(text=f"{name} (in {cls.__name__})"))
            out.extend(model_nodes(name, sub, defs))
        return out


def setup(app: Sphinx) -> dict[str, Any]:
    app.add_directive("pydantic-schema", PydanticSchema)
    return {"version": "1", "parallel_read_safe": True, "parallel_write_safe": True}
