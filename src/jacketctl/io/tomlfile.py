"""Reading TOML files and checking them against their schemas, with one-line errors.

Preset files, flat configs, jacket descriptions and sweep configs share :func:`read_toml`.
The file layouts are pydantic models (``jacketctl.model.presets.PresetFileSchema``,
``OverrideSchema``, ``jacketctl.studies.sweep.config.SweepFileSchema``); :func:`validate`
checks a parsed document against one and turns pydantic's ``ValidationError`` into the
caller's error class with ONE line naming the file and the key path as the user wrote it
(``sweep.toml: grid.tau_s[2]: must be >= 0, got -0.1``; ``(and N more)`` when several keys
are wrong). The building blocks of the schemas (:data:`Number`, :data:`Positive`, ...,
:class:`Section`, :func:`key_error`) live here so both layouts speak the same language.
"""

from __future__ import annotations

import sys
import typing
from pathlib import Path
from typing import Annotated, Any, TypeVar

from pydantic import BaseModel, BeforeValidator, ConfigDict, Field, ValidationError
from pydantic_core import PydanticCustomError

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10
    import tomli as tomllib

__all__ = ["parse_toml", "read_toml", "validate", "key_error", "error_message", "Section",
           "Number", "Positive", "NonNegative", "Count", "PositiveCount", "one_or_more",
           "integral_to_int"]

M = TypeVar("M", bound=BaseModel)


def parse_toml(text: bytes, src: str, error: type[Exception]) -> dict[str, Any]:
    """The TOML document ``text`` (UTF-8 bytes) read from ``src``; a bad document raises
    ``error`` with one line naming ``src`` (the parser's first line of explanation)."""
    try:
        return tomllib.loads(text.decode("utf-8"))
    except (UnicodeDecodeError, tomllib.TOMLDecodeError) as e:
        why = (str(e).splitlines() or [type(e).__name__])[0]
        raise error(f"{src}: not valid TOML ({why})") from None


def read_toml(path: str | Path, error: type[Exception], what: str) -> dict[str, Any]:
    """The TOML file at ``path`` as a dict; a missing, unreadable or invalid file raises
    ``error`` with one line naming ``what`` (e.g. "preset file") and the path."""
    p = Path(path)
    try:
        text = p.read_bytes()
    except FileNotFoundError:
        raise error(f"{what} not found: {p}") from None
    except OSError as e:
        raise error(f"cannot read {what} {p}: {e.strerror}") from None
    return parse_toml(text, str(p), error)


# ------------------------------------------------------------------ schema building blocks
def integral_to_int(v: Any) -> Any:
    """An integral float (2.0) as the int 2, anything else unchanged: TOML and JSON writers
    may spell a count 2.0, and pydantic's strict int then checks the rest (a bool is never a
    count)."""
    if isinstance(v, float) and v.is_integer():
        return int(v)
    return v


#: A finite number (int or float; a bool or a string is refused).
Number = Annotated[float, Field(strict=True, allow_inf_nan=False)]
#: A finite number > 0.
Positive = Annotated[float, Field(strict=True, allow_inf_nan=False, gt=0)]
#: A finite number >= 0.
NonNegative = Annotated[float, Field(strict=True, allow_inf_nan=False, ge=0)]
#: An integer >= 0 (an integral float such as 2.0 passes; a bool does not).
Count = Annotated[int, BeforeValidator(integral_to_int), Field(strict=True, ge=0)]
#: An integer >= 1.
PositiveCount = Annotated[int, BeforeValidator(integral_to_int), Field(strict=True, ge=1)]


def _as_list(v: Any) -> Any:
    return list(v) if isinstance(v, (list, tuple)) else [v]


def one_or_more(item: Any, min_length: int = 1) -> Any:
    """A list of ``item`` (at least ``min_length``) where a single value stands for a list
    of one (``tau_s = 0.02`` is ``tau_s = [0.02]``)."""
    return Annotated[list[item], BeforeValidator(_as_list), Field(min_length=min_length)]


class Section(BaseModel):
    """A table of a configuration file: unknown keys are errors, values are not coerced
    (``mu = "0.8"`` is refused, not read as 0.8), the model is immutable."""

    model_config = ConfigDict(extra="forbid", frozen=True, populate_by_name=True)


def key_error(key: str, why: str) -> PydanticCustomError:
    """An error a schema's own check raises about ``key`` (relative to the table being
    checked; "" for the table itself), so the one-line message names that key."""
    return PydanticCustomError("jacketctl_key", "{key}: {why}", {"key": key, "why": why})


# ------------------------------------------------------------------ ValidationError -> one line
def _unwrap_model(ann: Any) -> type[BaseModel] | None:
    if isinstance(ann, type) and issubclass(ann, BaseModel):
        return ann
    for a in typing.get_args(ann):
        m = _unwrap_model(a)
        if m is not None:
            return m
    return None


def _model_at(schema: type[BaseModel], path: list[str]) -> type[BaseModel] | None:
    """The model class of the table at ``path`` (keys as written) under ``schema``."""
    model: type[BaseModel] | None = schema
    for key in path:
        if model is None:
            return None
        by_key = {(f.alias or n): f for n, f in model.model_fields.items()}
        if key not in by_key:
            return None
        model = _unwrap_model(by_key[key].annotation)
    return model


def _known(model: type[BaseModel] | None) -> str:
    if model is None:
        return ""
    return f" (known: {', '.join(f.alias or n for n, f in model.model_fields.items())})"


def _where(loc: tuple, data: Any) -> tuple[str, list[str]]:
    """The key path of ``loc`` as the user wrote it (``grid.tau_s[2]``) and its keys.

    Parts of pydantic's location that are not in the document are left out: the index 0 of
    a single value standing for a list, a dict key's "[key]" marker."""
    text, keys, cur, present = "", [], data, True
    for part in loc:
        if isinstance(part, int):
            if present and isinstance(cur, list):
                text += f"[{part}]"
                cur = cur[part] if part < len(cur) else None
            continue
        if present and not isinstance(cur, dict):
            continue  # not a key of the file (a marker of pydantic's)
        text += f".{part}" if text else str(part)
        keys.append(str(part))
        if present:
            present = part in cur
            cur = cur.get(part)
    return text, keys


def _got(v: Any) -> str:
    return f"{v:g}" if isinstance(v, float) else repr(v)


def _describe(err: dict[str, Any], keys: list[str], schema: type[BaseModel]) -> str:
    t, ctx, v = err["type"], err.get("ctx") or {}, err.get("input")
    if t == "extra_forbidden":
        return "unknown key" + _known(_model_at(schema, keys[:-1]))
    if t == "missing":
        return "missing"
    if t in ("float_type", "float_parsing"):
        return f"expected a number, got {v!r}"
    if t in ("int_type", "int_parsing", "int_from_float"):
        return f"expected an integer, got {v!r}"
    if t == "finite_number":
        return f"must be a finite number, got {v!r}"
    for kind, op in (("greater_than", ">"), ("greater_than_equal", ">="), ("less_than", "<"),
                     ("less_than_equal", "<=")):
        if t == kind:
            bound = next(iter(ctx.values()))
            return f"must be {op} {_got(bound)}, got {_got(v)}"
    if t in ("string_type", "string_sub_type"):
        return f"expected a string, got {v!r}"
    if t == "string_too_short":
        return "must not be empty"
    if t == "bool_type":
        return f"expected true or false, got {v!r}"
    if t in ("model_type", "dict_type", "model_attributes_type"):
        where = f" [{'.'.join(keys)}]" if keys else ""
        return f"expected a table{where}, got {v!r}"
    if t in ("list_type", "tuple_type"):
        return f"expected a list, got {v!r}"
    if t == "too_short":
        return "must not be empty" if ctx.get("min_length") == 1 else (
            f"expected at least {ctx.get('min_length')} values, got {ctx.get('actual_length')}")
    if t == "too_long":
        return f"expected at most {ctx.get('max_length')} values"
    if t == "literal_error":
        expected = str(ctx.get("expected", ""))
        one = " or " not in expected and "," not in expected
        return f"expected {'' if one else 'one of '}{expected}, got {v!r}"
    if t == "value_error":
        return str(ctx.get("error", err["msg"]))
    return str(err["msg"])


def error_message(exc: ValidationError, data: Any, schema: type[BaseModel],
                  src: str | None = None, at: str = "", src_last: bool = False) -> str:
    """One line for pydantic's ``exc`` raised checking ``data`` against ``schema``:
    ``SRC: KEY: WHAT`` for the first error, ``(and N more)`` when there are more
    (``src_last``: ``KEY: WHAT (in SRC)``, the message starting with the key). ``at``: the key
    path of ``data`` inside its file (``"wave"`` for a ``[wave]`` table checked on its own),
    put before every key."""
    errors = exc.errors(include_url=False)
    first = errors[0]
    path, keys = _where(tuple(first["loc"]), data)
    if at:
        path = f"{at}.{path}" if path else at
    if first["type"] == "jacketctl_key":
        ctx = first.get("ctx") or {}
        sub = str(ctx.get("key", ""))
        if sub:
            path = f"{path}{'' if sub.startswith('[') or not path else '.'}{sub}"
        what = str(ctx.get("why", ""))
    else:
        what = _describe(first, keys, schema)
    msg = f"{path}: {what}" if path else what
    notes = [f"and {len(errors) - 1} more"] if len(errors) > 1 else []
    if src and src_last:
        notes.append(f"in {src}")
    elif src:
        msg = f"{src}: {msg}"
    if notes:
        msg += f" ({', '.join(notes)})"
    return " ".join(msg.split("\n"))


def validate(schema: type[M], data: Any, src: str | None, error: type[Exception],
             at: str = "", src_last: bool = False) -> M:
    """``data`` (a parsed TOML document, or the table at key path ``at`` of one) checked
    against ``schema``; an invalid document raises ``error`` with one line naming ``src``
    and the key (:func:`error_message`)."""
    try:
        return schema.model_validate(data)
    except ValidationError as e:
        raise error(error_message(e, data, schema, src, at, src_last)) from None
