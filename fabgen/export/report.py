"""``report.json``: the figures of a build, for people and for scripts."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

__all__ = ["report_text", "write_report_json"]


def write_report_json(path: Path, report: dict[str, Any]) -> None:
    """Write the report as indented JSON; NaN or infinity is an error, never written."""
    Path(path).write_text(report_text(report), encoding="utf-8")


def report_text(report: dict[str, Any]) -> str:
    """``json.dumps(report, indent=2, allow_nan=False) + "\\n"``, the same bytes, faster.

    ``json`` indents with its pure-Python encoder: a second per million numbers (the
    colliding pairs of a large sweep). Here lists of numbers, and lists of such lists, are
    written by its C encoder and only then laid out one number a line, as it would.
    """
    try:
        return _indented(report, 0) + "\n"
    except _Unusual:  # keys that are no strings, tuples, ...: as json writes them
        return json.dumps(report, indent=2, allow_nan=False) + "\n"


class _Unusual(Exception):
    """A value :func:`_indented` leaves to ``json`` itself."""


def _indented(value: Any, level: int) -> str:
    inner, outer = "\n" + "  " * (level + 1), "\n" + "  " * level
    if type(value) is dict:
        if not value:
            return "{}"
        if not all(type(k) is str for k in value):
            raise _Unusual
        items = (f"{json.dumps(k)}: {_indented(v, level + 1)}" for k, v in value.items())
        return "{" + inner + ("," + inner).join(items) + outer + "}"
    if type(value) is list:
        if not value:
            return "[]"
        fast = _numbers(value, inner, outer)
        if fast is not None:
            return fast
        return (
            "[" + inner + ("," + inner).join(_indented(v, level + 1) for v in value) + outer + "]"
        )
    if isinstance(value, dict | list | tuple):
        raise _Unusual
    return json.dumps(value, allow_nan=False)  # a str, number, bool or None (else TypeError)


def _numbers(value: list, inner: str, outer: str) -> str | None:
    """A list of numbers, or of non-empty lists of numbers, laid out; None if it is not.

    Told from the compact text: numbers only (no string, object, true, false or null), and
    one bracket per row (every row a list, none deeper).
    """
    compact = json.dumps(value, separators=(",", ":"), allow_nan=False)
    if any(c in compact for c in '"{tfn'):
        return None
    brackets = compact.count("[")
    if brackets == 1:
        return "[" + inner + compact[1:-1].replace(",", "," + inner) + outer + "]"
    rows_only = brackets == len(value) + 1 and all(type(row) is list for row in value)
    if not rows_only or "[]" in compact:
        return None
    deeper = inner + "  "
    body = compact[2:-2].replace("],[", "\0").replace(",", "," + deeper)
    body = body.replace("\0", inner + "]," + inner + "[" + deeper)
    return "[" + inner + "[" + deeper + body + inner + "]" + outer + "]"
