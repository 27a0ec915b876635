"""Pydantic's validation errors worded for the designer who wrote the file.

:func:`_model_issues` turns the errors of a model (a config, or a sweep file) into issues:
:func:`_locate` follows the schema to strip discriminated-union tags from pydantic's location
and find the field, and :func:`_message` words the error by its type: the value found as it
reads in the YAML, the whole allowed range of a number, the keys allowed where one is unknown
and the closest of them.
"""

from __future__ import annotations

import datetime as _dt
import difflib
import types
import typing
from collections.abc import Iterable
from typing import Any, NamedTuple

from pydantic import BaseModel, ValidationError
from pydantic.fields import FieldInfo

from fabgen.config.errors import (
    MAX_ISSUES,
    ConfigIssue,
    KeyPath,
    _dotted,
    _line_for,
    short_repr,
)
from fabgen.config.models import Config

# Package-internal: loader and the sweep modules import its helpers by name.
__all__: list[str] = []

_POINT_LISTS = frozenset({"points", "control_points"})
# Error types raised by validators in `models`, whose message is already worded for designers.
_OWN_ERRORS = frozenset({"empty_dir", "too_few_control_points"})


def _describe(value: Any) -> str:
    """The found value as a designer would recognise it from the YAML."""
    if value is None:
        return "nothing (an empty value)"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int | float):
        return repr(value)
    if isinstance(value, str):
        return short_repr(value)
    if isinstance(value, dict):
        keys = ", ".join(str(k) for k in value)
        return f"a mapping (keys: {short_repr(keys)[1:-1]})" if keys else "an empty mapping"
    if isinstance(value, list):
        return f"a list {short_repr(value)}" if value else "an empty list"
    if isinstance(value, _dt.date):
        return f"the date {value.isoformat()}"
    return short_repr(value)


def _num(value: Any) -> str:
    """A bound from pydantic's ctx, without the ``.0`` that pydantic adds to float bounds."""
    if isinstance(value, float) and value.is_integer() and abs(value) < 1e15:
        return str(int(value))
    return str(value)


def _allowed_range(field: FieldInfo | None, ctx: dict[str, Any]) -> str:
    """The whole allowed range of a bounded number, not only the bound that was broken."""
    bounds = dict(ctx)
    for meta in field.metadata if field is not None else ():
        for name in ("gt", "ge", "lt", "le"):
            if getattr(meta, name, None) is not None:
                bounds.setdefault(name, getattr(meta, name))
    low = (
        f"greater than {_num(bounds['gt'])}"
        if "gt" in bounds
        else f"at least {_num(bounds['ge'])}"
        if "ge" in bounds
        else ""
    )
    high = (
        f"less than {_num(bounds['lt'])}"
        if "lt" in bounds
        else f"at most {_num(bounds['le'])}"
        if "le" in bounds
        else ""
    )
    if low and high:
        lo = _num(bounds.get("gt", bounds.get("ge")))
        hi = _num(bounds.get("lt", bounds.get("le")))
        left = "(exclusive)" if "gt" in bounds else "(inclusive)"
        right = "(exclusive)" if "lt" in bounds else "(inclusive)"
        if left == right:
            return f"between {lo} and {hi} {left}"
        return f"{low} and {high}"
    return low or high


def _as_number_hint(value: Any) -> str:
    if isinstance(value, str):
        try:
            float(value)
        except ValueError:
            return ""
        return " (a number in quotes is text: remove the quotes)"
    return ""


def _hint(word: Any, options: Iterable[str]) -> str:
    if not isinstance(word, str):
        return ""
    match = difflib.get_close_matches(word, list(options), n=1, cutoff=0.6)
    return f" (did you mean '{match[0]}'?)" if match else ""


def _models_in(annotation: Any) -> list[type[BaseModel]]:
    """Model classes named by an annotation: a model, an optional model or a union of models."""
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return [annotation]
    origin = typing.get_origin(annotation)
    if origin is typing.Union or origin is types.UnionType or origin is typing.Annotated:
        found: list[type[BaseModel]] = []
        for arg in typing.get_args(annotation):
            found.extend(_models_in(arg))
        return found
    return []


def _tags(field: FieldInfo) -> dict[str, type[BaseModel]]:
    """Tag value of each member of a discriminated-union field, in declaration order."""
    disc = field.discriminator
    assert isinstance(disc, str)
    tags: dict[str, type[BaseModel]] = {}
    for model in _models_in(field.annotation):
        for tag in typing.get_args(model.model_fields[disc].annotation):
            tags[tag] = model
    return tags


class _Where(NamedTuple):
    path: KeyPath  # loc without union tags
    container: type[BaseModel] | None  # model of the mapping holding the last key
    field: FieldInfo | None  # field of the last key


def _locate(loc: tuple[str | int, ...], root: type[BaseModel] = Config) -> _Where:
    """Strip discriminated-union tags from a pydantic ``loc``, following the schema of ``root``."""
    path: list[str | int] = []
    annotation: Any = root
    container: type[BaseModel] | None = None
    field: FieldInfo | None = None
    i = 0
    while i < len(loc):
        seg = loc[i]
        i += 1
        path.append(seg)
        if isinstance(seg, int):
            if typing.get_origin(annotation) is typing.Annotated:
                annotation = typing.get_args(annotation)[0]
            args = typing.get_args(annotation) if typing.get_origin(annotation) is list else ()
            annotation = args[0] if args else None
            container = None
            # An item of a list of bounded numbers (a coordinate): keep its bounds for messages.
            field = FieldInfo.from_annotation(annotation) if annotation is not None else None
            continue
        models = _models_in(annotation)
        container = models[0] if len(models) == 1 else None
        field = container.model_fields.get(seg) if container is not None else None
        if field is None:
            annotation = None
            continue
        annotation = field.annotation
        if isinstance(field.discriminator, str) and i < len(loc):
            tags = _tags(field)
            if loc[i] in tags:
                annotation = tags[loc[i]]  # type: ignore[index]
                i += 1
    return _Where(tuple(path), container, field)


#: Key path and message for one pydantic error, or None for an error of other kinds.
_Worded = tuple[KeyPath, str] | None


def _message(err: dict[str, Any], where: _Where) -> tuple[KeyPath, str]:
    """Key path and designer-facing message for one pydantic error."""
    for wording in (_key_message, _own_message, _number_message, _text_message, _list_message):
        worded = wording(err, where)
        if worded is not None:
            return worded
    return where.path, f"{err['msg']}; found {_describe(err.get('input'))}"


def _key_message(err: dict[str, Any], where: _Where) -> _Worded:
    """A key missing or unknown, or the tag key of a union (``curve.type``) missing or unknown."""
    kind: str = err["type"]
    path = where.path
    last = path[-1] if path else ""
    if kind == "missing":
        return path, f"required key '{last}' is missing"
    if kind == "extra_forbidden":
        allowed = sorted(where.container.model_fields) if where.container else []
        msg = f"unknown key '{last}'"
        if allowed:
            msg += f"; allowed here: {', '.join(allowed)}{_hint(last, allowed)}"
        return path, msg
    if kind in ("union_tag_not_found", "union_tag_invalid") and where.field is not None:
        disc = str(where.field.discriminator)
        tags = list(_tags(where.field))
        tag_path = path + (disc,)
        if kind == "union_tag_not_found":
            return tag_path, f"{_dotted(tag_path)} is required; one of: {', '.join(tags)}"
        value = err.get("input")
        ctx: dict[str, Any] = err.get("ctx") or {}
        tag = value.get(disc) if isinstance(value, dict) else ctx.get("tag")
        return tag_path, (
            f"{_describe(tag)} is not a {last} type; allowed: {', '.join(tags)}{_hint(tag, tags)}"
        )
    return None


def _own_message(err: dict[str, Any], where: _Where) -> _Worded:
    """An error of a validator in ``models``, whose message is already worded for designers."""
    ctx: dict[str, Any] = err.get("ctx") or {}
    if isinstance(ctx.get("field"), str):
        # Our model validators name the field they are about (see models.BsplineCurve).
        return where.path + (ctx["field"],), err["msg"]
    if err["type"] in _OWN_ERRORS:
        return where.path, err["msg"]
    return None


def _number_message(err: dict[str, Any], where: _Where) -> _Worded:
    """A number expected but something else found, or a number out of its range."""
    kind: str = err["type"]
    value = err.get("input")
    found = _describe(value)
    path = where.path
    if kind in ("float_type", "float_parsing"):
        return path, f"expected a number, found {found}{_as_number_hint(value)}"
    if kind in ("int_type", "int_parsing", "int_from_float"):
        return path, f"expected a whole number, found {found}{_as_number_hint(value)}"
    if kind == "bool_not_number" and where.field is not None:
        options = typing.get_args(where.field.annotation)
        if options:
            return path, f"must be {' or '.join(repr(o) for o in options)}, found {found}"
        return path, f"expected a number, found {found}"
    if kind == "finite_number":
        return path, f"must be a finite number, found {found}"
    if kind in ("greater_than", "greater_than_equal", "less_than", "less_than_equal"):
        return path, f"must be {_allowed_range(where.field, err.get('ctx') or {})}, found {found}"
    return None


def _text_message(err: dict[str, Any], where: _Where) -> _Worded:
    """Text (or a folder path, or one of some words) expected, or text of the wrong form."""
    kind: str = err["type"]
    ctx: dict[str, Any] = err.get("ctx") or {}
    found = _describe(err.get("input"))
    path = where.path
    if kind == "literal_error":
        return path, f"must be {ctx['expected']}, found {found}"
    if kind == "string_type":
        return path, f"expected text, found {found}"
    if kind == "string_pattern_mismatch":
        if path == ("name",):
            return path, (
                "must be usable as a file name: letters, digits, '_', '-' and '.', "
                f"not starting with '.'; found {found}"
            )
        return path, f"has an invalid form, found {found}"
    if kind == "string_too_short":
        return path, "must not be empty"
    if kind == "string_too_long":
        return path, f"must be at most {ctx['max_length']} characters long"
    if kind == "path_type":
        return path, f"expected a folder path, found {found}"
    return None


def _list_message(err: dict[str, Any], where: _Where) -> _Worded:
    """A list (of points, or a point) or a mapping expected, or a list of the wrong length."""
    kind: str = err["type"]
    ctx: dict[str, Any] = err.get("ctx") or {}
    found = _describe(err.get("input"))
    path = where.path
    last = path[-1] if path else ""
    if kind in ("too_short", "too_long"):
        n = ctx.get("actual_length")
        if isinstance(last, int):
            return path, f"a point needs exactly 3 numbers [x, y, z], found {n}"
        bound = ctx.get("min_length") if kind == "too_short" else ctx.get("max_length")
        noun = "points" if last in _POINT_LISTS else "items"
        limit = "at least" if kind == "too_short" else "at most"
        return path, f"needs {limit} {bound} {noun}, found {n}"
    if kind == "list_type":
        if isinstance(last, int) or last in _POINT_LISTS:
            what = "a point [x, y, z]" if isinstance(last, int) else "a list of points [x, y, z]"
            return path, f"expected {what}, found {found}"
        return path, f"expected a list, found {found}"
    if kind in ("model_type", "model_attributes_type", "dict_type"):
        return path, f"expected a mapping of keys, found {found}"
    return None


def _model_issues(
    exc: ValidationError, file: str, lines: dict[KeyPath, int], root: type[BaseModel] = Config
) -> list[ConfigIssue]:
    """The first :data:`MAX_ISSUES` pydantic errors of a ``root`` model (a config, or a sweep
    file) as issues: worded, with key and line."""
    issues = []
    for err in exc.errors(include_url=False)[:MAX_ISSUES]:
        key_path, message = _message(dict(err), _locate(tuple(err["loc"]), root))
        issues.append(ConfigIssue(file, _line_for(key_path, lines), _dotted(key_path), message))
    return issues
