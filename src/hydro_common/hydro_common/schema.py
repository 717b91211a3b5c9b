"""Declared schemas of the configuration YAMLs: the shared machinery (pydantic v2, no rclpy).

A schema is a :class:`Schema` subclass (unknown keys forbidden, numbers finite); its fields are
declared with :func:`field` (default, range, unit, one-line description), which is also what
tools/gen_config_docs.py turns into docs/CONFIG.md. :func:`validate` checks a parsed YAML against a
schema and raises one :class:`~hydro_common.errors.ModelError` (a ValueError) naming the file and
the full key path, e.g. ::

    config/robots/hdhsm7.yaml: hydraulics.actuators.D2.discharge_coefficent: unknown key (did you mean 'discharge_coefficient'?)
    hdhsm7.hydraulics.actuators.D2.bore: must be > 0, got -1.0

A schema says which keys exist, their types, ranges and which keys exclude each other; relations
between values (``area_b ≤ area_a``, one limit per joint) stay with the code that uses them.
"""
from __future__ import annotations

import difflib
import functools
import types
import typing
from typing import Annotated, Any, Literal, Union

from pydantic import BaseModel, BeforeValidator, ConfigDict, Field, Tag, TypeAdapter, ValidationError
from pydantic_core import PydanticCustomError, PydanticUndefined

from .errors import ModelError

__all__ = ["Schema", "Number", "Vector", "field", "validate", "invalid", "given", "exclusive",
           "type_name", "reference_rows"]


class Schema(BaseModel):
    """Base of every config schema: unknown keys are errors, NaN and ±inf are not numbers."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False, validate_default=False)


def _number(value):
    """A YAML number: int or float, or a numeric string (YAML 1.1 reads ``1.5e9`` as a string);
    booleans are not numbers."""
    if isinstance(value, bool) or not isinstance(value, (int, float, str)):
        raise PydanticCustomError("number_type", "expected a number, got {got}", {"got": repr(value)})
    if isinstance(value, str):
        try:
            return float(value)
        except ValueError:
            raise PydanticCustomError("number_type", "expected a number, got {got}", {"got": repr(value)}) from None
    return float(value)


#: a finite float; ranges are added by :func:`field` (``field(1.0, gt=0)``) or ``Annotated[Number, Field(…)]``
Number = Annotated[float, BeforeValidator(_number)]


def Vector(n: int, item=Number):
    """A list of exactly ``n`` items (default: numbers)."""
    return Annotated[list[item], Field(min_length=n, max_length=n)]


def field(default: Any = PydanticUndefined, *, desc: str, unit: str = "", default_doc: str | None = None,
          range_doc: str | None = None, type_doc: str | None = None, **constraints):
    """A schema field: ``default`` (omit: required; None with ``default_doc``: a default computed by
    the code from other keys, described by ``default_doc``), ``unit`` and a one-line ``desc`` for the
    docs, and pydantic constraints (gt, ge, lt, le, min_length, max_length). ``range_doc`` and
    ``type_doc`` name the range and type in the docs where a validator function checks them."""
    extra = {"unit": unit}
    for key, value in (("default_doc", default_doc), ("range_doc", range_doc), ("type_doc", type_doc)):
        if value is not None:
            extra[key] = value
    if isinstance(default, (list, dict)):
        value = default
        return Field(default_factory=lambda: type(value)(value), description=desc, json_schema_extra=extra,
                     **constraints)
    return Field(default, description=desc, json_schema_extra=extra, **constraints)


def invalid(message: str, key: str | None = None) -> PydanticCustomError:
    """An error for a model validator: ``message`` as is, at the model's path (plus ``key``)."""
    return PydanticCustomError("hydro", message.replace("{", "(").replace("}", ")"), {"key": key} if key else None)


def given(model: BaseModel, *keys: str) -> list[str]:
    """The keys among ``keys`` that the YAML gave (not defaults)."""
    return [k for k in keys if k in model.model_fields_set]


def exclusive(model: BaseModel, forms: dict[str, tuple[str, ...]], required: bool = True) -> str | None:
    """The one form (name → its keys) whose keys the YAML uses; keys of two forms, or none (if
    ``required``), is an error naming them."""
    used = {name: given(model, *keys) for name, keys in forms.items()}
    used = {name: keys for name, keys in used.items() if keys}
    if len(used) > 1:
        a, b = list(used)[:2]
        raise invalid(f"give one of {' / '.join(forms)}: '{used[a][0]}' and '{used[b][0]}' are of different forms")
    if not used:
        if required:
            raise invalid("give one of " + "; ".join(f"{name} ({', '.join(keys)})" for name, keys in forms.items()))
        return None
    return next(iter(used))


# -- errors -----------------------------------------------------------------------------------------
def _unwrap(tp):
    """The type under Annotated and Optional."""
    while True:
        origin = typing.get_origin(tp)
        if origin is Annotated:
            tp = typing.get_args(tp)[0]
        elif origin in (Union, types.UnionType) and type(None) in typing.get_args(tp):
            rest = [a for a in typing.get_args(tp) if a is not type(None)]
            tp = rest[0] if len(rest) == 1 else Union[tuple(rest)]
        else:
            return tp


def _members(tp):
    """(tag, model) of each member of a tagged union (Tag metadata, or a Literal field's value)."""
    out = []
    for arg in typing.get_args(tp):
        tags = [m.tag for m in getattr(arg, "__metadata__", ()) if isinstance(m, Tag)]
        model = _unwrap(arg)
        if not tags and isinstance(model, type) and issubclass(model, BaseModel):
            for info in model.model_fields.values():
                if typing.get_origin(info.annotation) is Literal:
                    tags += [str(v) for v in typing.get_args(info.annotation)]
        out.append((tags, model))
    return out


def _is_model(tp) -> bool:
    return isinstance(tp, type) and issubclass(tp, BaseModel)


def _walk(model, loc):
    """(printable path items, type at the end of loc, its constraints) — a tagged union's tag in
    loc is dropped."""
    tp, parts, meta = model, [], ()
    for item in loc:
        tp = _unwrap(tp)
        origin = typing.get_origin(tp)
        if origin in (Union, types.UnionType):
            member = next((m for tags, m in _members(tp) if str(item) in tags), None)
            if member is not None:
                tp = member
                continue
        parts.append(item)
        if _is_model(tp):
            info = tp.model_fields.get(item)
            tp, meta = (info.annotation, tuple(info.metadata)) if info is not None else (Any, ())
        elif origin in (dict, list, tuple) and typing.get_args(tp):
            tp = typing.get_args(tp)[-1 if origin is dict else 0]
            meta = getattr(tp, "__metadata__", ())
        else:
            tp, meta = Any, ()
    return parts, _unwrap(tp), meta


def _path(parts) -> str:
    out = ""
    for p in parts:
        out += f"[{p}]" if isinstance(p, int) else (f".{p}" if out else str(p))
    return out


def _join(where: str, path: str) -> str:
    if not path:
        return where
    if not where:
        return path
    return f"{where}: {path}" if where.endswith((".yaml", ".yml")) else f"{where}.{path}"


def _keys(tp) -> list[str]:
    """The keys a mapping of this type allows (a model's fields; a tagged union's, all members')."""
    tp = _unwrap(tp)
    if _is_model(tp):
        return list(tp.model_fields)
    if typing.get_origin(tp) in (Union, types.UnionType):
        return sorted({k for _, m in _members(tp) if _is_model(m) for k in m.model_fields})
    return []


def _suggest(word: str, options) -> str:
    options = [str(o) for o in options]
    close = difflib.get_close_matches(str(word), options, n=1)
    if close:
        return f" (did you mean '{close[0]}'?)"
    return f" (allowed: {', '.join(options)})" if options else ""


def _close(word, options) -> str:
    """' (did you mean …?)' for a near miss among the allowed values, else ''."""
    close = difflib.get_close_matches(str(word), [str(o) for o in options], n=1)
    return f" (did you mean '{close[0]}'?)" if close else ""


def _g(value) -> str:
    return f"{value:g}" if isinstance(value, float) else str(value)


def _message(model, err: dict, where: str) -> str:
    kind, ctx, got = err["type"], err.get("ctx") or {}, err.get("input")
    parts, tp, meta = _walk(model, err["loc"])
    exact = _length(meta)
    if kind == "missing":
        return f"{_join(where, _path(parts[:-1]))}: missing key '{parts[-1]}'"
    if kind == "extra_forbidden":
        _, parent, _ = _walk(model, err["loc"][:-1])
        return f"{_join(where, _path(parts))}: unknown key{_suggest(parts[-1], _keys(parent))}"
    if kind == "union_tag_not_found":
        key = ctx.get("discriminator", "'type'").strip("'")
        key = key if key.isidentifier() else "type"
        return f"{_join(where, _path(parts))}: missing key '{key}'"
    if kind == "union_tag_invalid":
        key = ctx.get("discriminator", "'type'").strip("'")
        key = key if key.isidentifier() else "type"
        tags = [t.strip().strip("'") for t in ctx.get("expected_tags", "").split(",")]
        return (f"{_join(where, _path(parts + [key]))}: must be one of {', '.join(map(repr, tags))}, "
                f"got {ctx.get('tag')!r}{_close(ctx.get('tag'), tags)}")
    if kind == "literal_error":
        options = typing.get_args(tp) if typing.get_origin(tp) is Literal else ()
        return f"{_join(where, _path(parts))}: must be {ctx.get('expected')}, got {got!r}{_close(got, options)}"
    if kind == "hydro" and ctx.get("key"):
        parts = parts + [ctx["key"]]
    text = {
        "number_type": lambda: err["msg"],
        "float_parsing": lambda: f"expected a number, got {got!r}",
        "float_type": lambda: f"expected a number, got {got!r}",
        "finite_number": lambda: f"must be a finite number, got {got!r}",
        "greater_than": lambda: f"must be > {_g(ctx.get('gt'))}, got {got!r}",
        "greater_than_equal": lambda: f"must be ≥ {_g(ctx.get('ge'))}, got {got!r}",
        "less_than": lambda: f"must be < {_g(ctx.get('lt'))}, got {got!r}",
        "less_than_equal": lambda: f"must be ≤ {_g(ctx.get('le'))}, got {got!r}",
        "too_short": lambda: (f"need {exact} entries, got {ctx.get('actual_length')}" if exact else
                              f"need at least {ctx.get('min_length')} entries, got {ctx.get('actual_length')}"),
        "too_long": lambda: (f"need {exact} entries, got {ctx.get('actual_length')}" if exact else
                             f"need at most {ctx.get('max_length')} entries, got {ctx.get('actual_length')}"),
        "dict_type": lambda: f"expected a mapping, got {got!r}",
        "model_type": lambda: f"expected a mapping, got {got!r}",
        "model_attributes_type": lambda: f"expected a mapping, got {got!r}",
        "list_type": lambda: f"expected a list, got {got!r}",
        "string_type": lambda: f"expected a string, got {got!r}",
        "bool_type": lambda: f"expected true or false, got {got!r}",
        "bool_parsing": lambda: f"expected true or false, got {got!r}",
        "int_type": lambda: f"expected an integer, got {got!r}",
        "int_parsing": lambda: f"expected an integer, got {got!r}",
        "int_from_float": lambda: f"expected an integer, got {got!r}",
    }.get(kind, lambda: err["msg"].removeprefix("Value error, "))()
    return f"{_join(where, _path(parts))}: {text}"


@functools.lru_cache(maxsize=None)
def _adapter(tp) -> TypeAdapter:
    return TypeAdapter(tp)


def validate(model: type[Schema], data, where: str = "", error: type[Exception] = ModelError):
    """``data`` (a parsed YAML mapping) as an instance of ``model``; else raise ``error`` with one
    message for the first problem: ``where`` (a file: ``path.yaml: key.path``; else a dotted prefix
    ``name.key.path``), the key path and what is wrong — an unknown key with the nearest valid
    name (difflib), a missing key, a wrong type or an out-of-range value. ``model`` may also be a
    tagged union of schemas (``Annotated[Union[…], Field(discriminator=…)]``)."""
    if isinstance(data, BaseModel) and (not _is_model(model) or isinstance(data, model)):
        return data                                  # validated already (a member of a union model)
    try:
        return model.model_validate(data) if _is_model(model) else _adapter(model).validate_python(data)
    except ValidationError as exc:
        raise error(_message(model, exc.errors(include_url=False)[0], where)) from None


# -- reference docs ---------------------------------------------------------------------------------
def type_name(tp) -> str:
    """A short reader's name of a field type (number, [number × 3], 'a' | 'b', mapping, …)."""
    meta = [m for m in getattr(tp, "__metadata__", ())]
    tp_u = _unwrap(tp)
    origin = typing.get_origin(tp_u)
    if tp_u is float:
        return "number"
    if tp_u is bool:
        return "bool"
    if tp_u is str:
        return "string"
    if tp_u is int:
        return "integer"
    if tp_u is Any or tp_u is object:
        return "any"
    if origin is Literal:
        return " \\| ".join(repr(a) for a in typing.get_args(tp_u))
    if origin in (list, tuple):
        (item,) = typing.get_args(tp_u)[:1] or (Any,)
        n = _length(meta) or _length(getattr(tp, "__metadata__", ()))
        return f"[{type_name(item)} × {n}]" if n else f"[{type_name(item)}, …]"
    if origin is dict:
        return "mapping"
    if _is_model(tp_u) or origin in (Union, types.UnionType):
        return "mapping"
    return getattr(tp_u, "__name__", str(tp_u))


def _constraints(meta) -> dict:
    """gt/ge/lt/le/min_length/max_length of pydantic's constraint metadata (annotated_types
    objects, also inside a FieldInfo)."""
    out = {}
    for m in meta:
        for inner in (m, *getattr(m, "metadata", ())):
            for name in ("gt", "ge", "lt", "le", "min_length", "max_length"):
                value = getattr(inner, name, None)
                if value is not None and type(inner).__name__ != "FieldInfo":
                    out[name] = value
    return out


def _length(meta):
    c = _constraints(meta)
    return c["min_length"] if c.get("min_length") is not None and c.get("min_length") == c.get("max_length") else None


def _range(meta) -> str:
    bounds = _constraints(meta)
    lo = ("(", bounds["gt"]) if "gt" in bounds else ("[", bounds["ge"]) if "ge" in bounds else None
    hi = (")", bounds["lt"]) if "lt" in bounds else ("]", bounds["le"]) if "le" in bounds else None
    if lo and hi:
        return f"{lo[0]}{_g(float(lo[1]))}, {_g(float(hi[1]))}{hi[0]}"
    if lo:
        return f"{'>' if lo[0] == '(' else '≥'} {_g(float(lo[1]))}"
    if hi:
        return f"{'<' if hi[0] == ')' else '≤'} {_g(float(hi[1]))}"
    return ""


def _item_range(tp) -> str:
    """The range of a list's items (``list[Annotated[Number, Field(gt=0)]]``)."""
    tp = _unwrap(tp)
    if typing.get_origin(tp) in (list, tuple) and typing.get_args(tp):
        item = typing.get_args(tp)[0]
        return _range(getattr(item, "__metadata__", ())) or _item_range(item)
    return ""


def _default(info) -> str:
    extra = info.json_schema_extra or {}
    if "default_doc" in extra:
        return extra["default_doc"]
    if info.default_factory is not None:
        value = info.default_factory()
    elif info.default is PydanticUndefined:
        return "required"
    else:
        value = info.default
    if value is None:
        return "—"
    if isinstance(value, BaseModel):
        return "(defaults below)" if value.model_dump() else "{}"
    if isinstance(value, bool):
        return str(value).lower()
    if isinstance(value, float):
        return _g(value) if abs(value) < 1e4 and (value == 0 or abs(value) >= 1e-3) else f"{value:.6g}"
    if isinstance(value, (list, dict)) and not value:
        return "[]" if isinstance(value, list) else "{}"
    return repr(value) if isinstance(value, str) else str(value)


def reference_rows(model: type[BaseModel], prefix: str = "", stop=()):
    """Rows (key, type, default, range, unit, description) of a schema and its nested schemas
    (dotted keys from ``prefix``; ``<name>`` for the keys of a mapping, ``[]`` for list items; a
    tagged union's members as rows ``key (type: tag)``). Models in ``stop`` are not expanded
    (their own section documents them): the row's type names them."""
    rows = []
    for name, info in model.model_fields.items():
        key = f"{prefix}{name}"
        extra = info.json_schema_extra or {}
        ann = info.annotation
        meta = list(info.metadata)
        rng = extra.get("range_doc") or _range(meta) or _item_range(ann)
        kind = extra.get("type_doc") or type_name(Annotated[(ann, *meta)] if meta else ann)
        rows.append((key, kind, _default(info), rng, extra.get("unit", ""), info.description or ""))
        rows += _nested(ann, key, stop, rows)
    return rows


def _nested(ann, key, stop, rows):
    tp = _unwrap(ann)
    origin = typing.get_origin(tp)
    if _is_model(tp):
        if tp in stop:
            rows[-1] = rows[-1][:1] + (f"mapping: {stop[tp]}",) + rows[-1][2:]
            return []
        return reference_rows(tp, f"{key}.", stop)
    if origin is dict:
        value = typing.get_args(tp)[1]
        return _nested(value, f"{key}.<name>", stop, rows)
    if origin in (list, tuple) and typing.get_args(tp):
        item = _unwrap(typing.get_args(tp)[0])
        if _is_model(item) or typing.get_origin(item) in (Union, types.UnionType):
            return _nested(item, f"{key}[]", stop, rows)
        return []
    if origin in (Union, types.UnionType):
        out = []
        for tags, member in _members(tp):
            if _is_model(member):
                out.append((f"{key} ({', '.join(tags)})", "mapping", "", "", "", member.__doc__.strip().split("\n")[0]
                            if member.__doc__ else ""))
                rows_m = reference_rows(member, f"{key}.", stop)
                tag_keys = {f"{key}.{n}" for n, i in member.model_fields.items() if typing.get_origin(i.annotation) is Literal
                            and len(typing.get_args(i.annotation)) == 1}
                out += [r for r in rows_m if r[0] in tag_keys] + [r for r in rows_m if r[0] not in tag_keys]
        return out
    return []
