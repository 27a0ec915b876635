"""Compact JSON of large number arrays, byte for byte as ``json.dumps`` writes them, fast."""

from __future__ import annotations

import json
import re
from typing import Any

import numpy as np
import orjson
from pydantic_core import to_json

from fabgen.export.float_text import unlike_repr

__all__ = ["dumps_compact", "numbers_bytes", "numbers_text"]


def dumps_compact(value: Any) -> str:
    """``json.dumps`` without spaces; NaN or infinity is an error."""
    return json.dumps(value, separators=(",", ":"), allow_nan=False)


# pydantic_core writes the floats that Python writes in exponent form below 1e-4 otherwise:
# 1e-05 as 0.00001 and 2e-07 as 2e-7 (its digits are the same shortest round trip as repr)
_UNLIKE_REPR = re.compile(rb"(?<![\d.])-?(?:0\.0000\d+|\d(?:\.\d+)?e-\d(?!\d))")


def numbers_text(value: Any) -> str:
    """Compact JSON of a (nested) list or array of numbers, as ``json.dumps`` writes it.

    ``json.dumps`` formats each float with ``repr`` (about half a microsecond each, most of
    the time of a large FOLD file); a float array is printed by orjson straight from its
    buffer (no list), other values by pydantic's Rust encoder: the same digits ten to thirty
    times faster, and the few floats below 1e-4 or from 1e16 on that they write
    differently are written with ``repr``.

    Raises:
        ValueError: a NaN or infinity (as ``json.dumps(..., allow_nan=False)``).
    """
    return numbers_bytes(value).decode("ascii")


def numbers_bytes(value: Any) -> bytes:
    """:func:`numbers_text` as its ASCII bytes: the encoder's own output, no copy to ``str``.

    Raises:
        ValueError: a NaN or infinity (as ``json.dumps(..., allow_nan=False)``).
    """
    if isinstance(value, np.ndarray) and value.ndim and value.dtype.kind == "f":
        return _float_array_json(value)
    if isinstance(value, np.ndarray) and value.ndim and value.dtype.kind in "iu":
        return _numpy_json(value)  # whole numbers: the digits of int's str
    if isinstance(value, np.ndarray):
        value = value.tolist()
    text = to_json(value)
    if b"N" in text or b"I" in text:  # NaN, Infinity
        return dumps_compact(value).encode("ascii")  # raises
    if b"0.0000" in text or b"e-" in text:
        text = _UNLIKE_REPR.sub(lambda m: repr(float(m.group())).encode("ascii"), text)
    return text


def _numpy_json(a: np.ndarray) -> bytes:
    """orjson's text of an int array, or of a float one with no value that
    :func:`~fabgen.export.float_text.unlike_repr` marks: ``json.dumps`` of its ``tolist()``.

    orjson prints a float64 with the same shortest round-trip digits as ``repr`` and, for
    magnitudes from 1e-4 to below 1e16 and zeros, in the same form (tested on millions of
    random floats: tests/test_fold_file.py); it reads the array's buffer, a third of the
    time of ``tolist()`` and an encoder.
    """
    if a.dtype.kind == "f":
        a = a.astype(np.float64, copy=False)  # a float32 as its float64 value, as tolist()
    try:
        return orjson.dumps(np.ascontiguousarray(a), option=orjson.OPT_SERIALIZE_NUMPY)
    except orjson.JSONEncodeError:  # a dtype it does not take (another byte order)
        return to_json(a.tolist())


def _float_array_json(a: np.ndarray) -> bytes:
    """:func:`numbers_bytes` of a float array: rows with a value the encoder may write unlike
    ``repr`` (:func:`~fabgen.export.float_text.unlike_repr`) by ``json``."""
    if a.size and _all_alike_repr(a):  # the common case, told by two reductions
        return _numpy_json(a)
    if not np.isfinite(a).all():
        bad = float(a[~np.isfinite(a)][0])
        raise ValueError(f"Out of range float values are not JSON compliant: {bad!r}")
    odd = unlike_repr(a)
    rows = np.flatnonzero(odd.reshape(len(a), -1).any(axis=1)) if a.size else []
    if not len(rows):
        return _numpy_json(a)
    pieces, at = [], 0
    for r in rows.tolist():  # rows with round-off zeros: few, and each one json call
        if r > at:
            pieces.append(_numpy_json(a[at:r])[1:-1])
        pieces.append(dumps_compact(a[r].tolist()).encode("ascii"))
        at = r + 1
    if at < len(a):
        pieces.append(_numpy_json(a[at:])[1:-1])
    return b"[" + b",".join(pieces) + b"]"


def _all_alike_repr(a: np.ndarray) -> bool:
    """Whether no value of a non-empty ``a`` is one of
    :func:`~fabgen.export.float_text.unlike_repr`'s: every magnitude is 0 or in
    ``[1e-4, 1e16)`` (a NaN fails both comparisons: False)."""
    mag = np.abs(a)
    smallest = np.min(mag, where=mag != 0, initial=np.inf)
    return bool(smallest >= 1e-4 and mag.max() < 1e16)
