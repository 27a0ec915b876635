"""``report.json``: the figures of a build, for people and for scripts."""

from __future__ import annotations

import json
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from pydantic_core import PydanticSerializationError

from fabgen.atomic import open_output
from fabgen.export.numbers_json import numbers_text

__all__ = ["report_text", "write_report_json"]

#: Elements of a list laid out at a time: the text of a large list (the colliding pairs of a
#: large sweep, 15 MB at 10,000 panels) is written in pieces of about 1 MB, never held whole.
_CHUNK = 8192


def write_report_json(path: Path, report: dict[str, Any]) -> None:
    """Write the report as indented JSON, streamed; NaN or infinity is an error, never written.

    The bytes are :func:`report_text`'s.
    """
    path = Path(path)
    try:
        with open_output(path, "w") as f:
            try:
                f.writelines(_pieces(report, 0))
            except _Unusual:  # keys that are no strings, tuples, ...: as json writes them
                f.seek(0)
                f.truncate()
                f.write(json.dumps(report, indent=2, allow_nan=False))
            f.write("\n")
    except BaseException:
        path.unlink(missing_ok=True)  # no half-written report
        raise


def report_text(report: dict[str, Any]) -> str:
    """``json.dumps(report, indent=2, allow_nan=False) + "\\n"``, the same bytes, faster.

    ``json`` indents with its pure-Python encoder: a second per million numbers (the
    colliding pairs of a large sweep). Here lists of numbers, and lists of such lists, are
    written by a compiled encoder (:func:`numbers_text`) and only then laid out one number a
    line, as ``json`` would.
    """
    try:
        return "".join(_pieces(report, 0)) + "\n"
    except _Unusual:
        return json.dumps(report, indent=2, allow_nan=False) + "\n"


class _Unusual(Exception):
    """A value :func:`_pieces` leaves to ``json`` itself."""


def _pieces(value: Any, level: int) -> Iterator[str]:
    """The indented text of ``value`` at nesting ``level``, in pieces."""
    inner, outer = "\n" + "  " * (level + 1), "\n" + "  " * level
    if type(value) is dict:
        if not value:
            yield "{}"
            return
        if not all(type(k) is str for k in value):
            raise _Unusual
        head = "{" + inner
        for k, v in value.items():
            yield head + json.dumps(k) + ": "
            yield from _pieces(v, level + 1)
            head = "," + inner
        yield outer + "}"
    elif type(value) is list:
        if not value:
            yield "[]"
            return
        head = "[" + inner
        for at in range(0, len(value), _CHUNK):
            yield head
            yield from _elements(value[at : at + _CHUNK], level)
            head = "," + inner
        yield outer + "]"
    elif isinstance(value, dict | list | tuple):
        raise _Unusual
    else:  # a str, number, bool or None (else TypeError)
        yield json.dumps(value, allow_nan=False)


def _elements(chunk: list, level: int) -> Iterator[str]:
    """Elements of a list at ``level``, each laid out at ``level + 1``, joined by commas."""
    inner = "\n" + "  " * (level + 1)
    fast = _numbers(chunk, inner)
    if fast is not None:
        yield fast
        return
    for j, v in enumerate(chunk):
        if j:
            yield "," + inner
        yield from _pieces(v, level + 1)


def _numbers(chunk: list, inner: str) -> str | None:
    """Numbers, or non-empty lists of numbers, laid out and joined; None if they are not.

    Told from the compact text: numbers only (no string, object, true, false or null), and
    one bracket per row (every row a list, none deeper).
    """
    try:
        compact = numbers_text(chunk)
    except (PydanticSerializationError, TypeError, UnicodeDecodeError):  # strings, odd types
        return None
    if any(c in compact for c in '"{tfn'):
        return None
    brackets = compact.count("[")
    if brackets == 1:
        return compact[1:-1].replace(",", "," + inner)
    rows_only = brackets == len(chunk) + 1 and set(map(type, chunk)) == {list}
    if not rows_only or "[]" in compact:
        return None
    deeper = inner + "  "
    body = compact[2:-2].replace("],[", "\0").replace(",", "," + deeper)
    body = body.replace("\0", inner + "]," + inner + "[" + deeper)
    return "[" + deeper + body + inner + "]"
