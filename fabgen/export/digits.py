"""Decimal text of many numbers at once, as numpy byte arrays.

A file of hundreds of thousands of records (a 3MF model's vertices and triangles) is printed
as rows of a ``(n, width) uint8`` array, each number right-aligned in its field with NUL
bytes (``0``) before it; :func:`packed` then drops every NUL, which leaves the text of the
rows one after the other. No Python loop per number: a pass per digit position.
:func:`float_rows` prints floats by their ``repr`` into such rows.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from fabgen.export.float_text import unlike_repr
from fabgen.export.numbers_json import numbers_bytes

__all__ = [
    "fixed6",
    "fixed6_keys",
    "fixed6_rows",
    "float_rows",
    "integers",
    "left_aligned",
    "naturals",
    "packed",
    "rows",
]

_ZERO, _MINUS, _POINT = ord("0"), ord("-"), ord(".")


def _digits(a: np.ndarray, width: int) -> np.ndarray:
    """``(n, width) uint8``: the decimal digits of ``a`` ``(n,) int >= 0``, right-aligned,
    NUL before the first (a zero is ``0``); ``width`` must hold the largest."""
    out = np.zeros((len(a), width), dtype=np.uint8)
    rest = a.copy()
    for col in range(width - 1, -1, -1):
        digit = (rest % 10).astype(np.uint8) + _ZERO
        out[:, col] = np.where((rest > 0) | (col == width - 1), digit, 0)
        rest //= 10
    return out


def _width(a: np.ndarray) -> int:
    """Digits of the largest of ``a`` ``(n,) int >= 0`` (1 for none or zeros)."""
    return len(str(int(a.max()))) if len(a) else 1


def integers(a: np.ndarray) -> np.ndarray:
    """``(n, w) uint8``: ``"%d" % a`` right-aligned (NUL-padded) for ``a`` ``(n,) int``."""
    a = np.asarray(a, dtype=np.int64)
    mag = np.abs(a)
    text = _digits(mag, _width(mag) + 1)  # one more column for a sign
    neg = np.flatnonzero(a < 0)
    if len(neg):
        first = np.argmax(text[neg] != 0, axis=1)  # the leading digit's column
        text[neg, first - 1] = _MINUS
    return text


def naturals(stop: int) -> np.ndarray:
    """``(stop, w) uint8``: the decimal text of ``0 .. stop - 1`` right-aligned (NUL-padded),
    a table to gather the text of many whole numbers from (``naturals(n)[a]``)."""
    stop = max(int(stop), 0)
    width = len(str(max(stop - 1, 0)))
    out = np.empty((stop, width), dtype=np.uint8)
    digit = np.arange(_ZERO, _ZERO + 10, dtype=np.uint8)
    for k in range(width):  # column width - 1 - k: the digit of 10**k, a repeating pattern
        step = 10**k
        cycle = np.repeat(digit, step)
        column = np.tile(cycle, -(-stop // len(cycle)))[:stop]
        column[: min(step, stop)] = 0 if k else _ZERO  # no leading zeros (but "0")
        out[:, width - 1 - k] = column
    return out


def float_rows(x: np.ndarray) -> np.ndarray:
    """``(n, w) uint8``: each row of ``x`` ``(n, k) float`` as ``",".join(map(repr, row))``
    (as ``json.dumps`` prints a list's items), left-aligned (NULs after it).

    :func:`~fabgen.export.numbers_json.numbers_bytes` prints the rows as JSON lists, with
    ``repr``'s shortest round-trip digits; rows holding a value its fast path may write
    otherwise (:func:`~fabgen.export.float_text.unlike_repr`) are printed by ``repr``.
    """
    x = np.asarray(x, dtype=float)
    if x.ndim != 2:
        raise ValueError(f"expected (n, k) values, got {x.shape}")
    if not x.size:
        return np.zeros((len(x), 1), dtype=np.uint8)
    odd = np.any(unlike_repr(x), axis=1)
    clean = np.where(odd[:, None], 0.0, x) if odd.any() else x
    text = numbers_bytes(clean)[2:-2].split(b"],[")
    if odd.any():
        for i in np.flatnonzero(odd).tolist():
            text[i] = ",".join(map(repr, x[i].tolist())).encode("ascii")
    out = np.array(text, dtype="S")
    return out.view(np.uint8).reshape(len(x), out.dtype.itemsize)


def fixed6(micro: np.ndarray) -> np.ndarray:
    """``(n, w) uint8``: ``"%.6f" % (micro / 1e6)`` NUL-padded (a sign in the first column,
    NULs between it and the digits), for whole numbers of millionths ``micro`` ``(n,) int``
    (the value ``"%.6f"`` prints for any double within half a millionth of them, below 4e9
    in size). The digits are gathered from tables (:func:`naturals`, three at a time)."""
    micro = np.asarray(micro, dtype=np.int64)
    whole, frac = np.divmod(np.abs(micro), 1_000_000)
    top = int(whole.max()) if len(whole) else 0
    head = naturals(top + 1)[whole] if top < _TABLE else _digits(whole, _width(whole))
    sign = np.where(micro < 0, _MINUS, 0).astype(np.uint8)[:, None]  # ("-0.000001" too)
    point = np.full((len(micro), 1), _POINT, dtype=np.uint8)
    three = _THREE[frac // 1000], _THREE[frac % 1000]  # six digits, leading zeros kept
    return np.concatenate([sign, head, point, *three], axis=1)


def fixed6_keys(micro: np.ndarray) -> np.ndarray:
    """``(n,)`` keys that sort as the texts of :func:`fixed6` do (ASCII, as Python sorts
    the strings): int64 (``"-"`` first, then the whole part's digits in string order, the
    fraction), or for wholes from ``10**7`` on the texts themselves (``S`` strings)."""
    micro = np.asarray(micro, dtype=np.int64)
    whole, frac = np.divmod(np.abs(micro), 1_000_000)
    top = int(whole.max()) if len(whole) else 0
    if top >= _TABLE:
        return np.array(["%.6f" % (m / 1e6) for m in micro.tolist()], dtype="S")  # noqa: UP031
    names = left_aligned(naturals(top + 1))
    order = np.argsort(names.view(f"S{names.shape[1]}").ravel(), kind="stable")
    rank = np.empty(top + 1, dtype=np.int64)
    rank[order] = np.arange(top + 1)  # each whole's place among the wholes' texts
    return (micro >= 0) * ((top + 1) * 1_000_000) + rank[whole] * 1_000_000 + frac


def fixed6_rows(micro: np.ndarray, between: Sequence[bytes]) -> np.ndarray:
    """``(n, W) uint8``: :func:`rows` of ``between[0]``, :func:`fixed6` of ``micro[:, 0]``,
    ``between[1]``, ... ``between[k]`` for ``micro`` ``(n, k) int``, the same array, printed
    into it column by column (no array per field, no copy of them side by side)."""
    micro = np.asarray(micro, dtype=np.int64)
    n, k = micro.shape
    whole, frac = np.divmod(np.abs(micro), 1_000_000)
    tops = [int(whole[:, c].max()) if n else 0 for c in range(k)]
    if max(tops, default=0) >= _TABLE:
        fields = [f for c in range(k) for f in (between[c], fixed6(micro[:, c]))]
        return rows(*fields, between[k])
    tables = [_as_items(naturals(top + 1)) for top in tops]
    widths = [len(b) for b in between] + [t.dtype.itemsize for t in tables]
    out = np.empty((n, sum(widths) + 8 * k), dtype=np.uint8)
    if not n:
        return out

    def field(at: int, width: int) -> np.ndarray:
        """``(n,) S<width>``: the bytes ``at .. at + width`` of every row of ``out``."""
        return np.ndarray((n,), f"S{width}", out, at, (out.shape[1],))

    # the constant bytes (the text between, the points) once per row, then the numbers
    row = np.zeros(out.shape[1], dtype=np.uint8)
    at = 0
    for c, table in enumerate(tables):
        row[at : at + len(between[c])] = np.frombuffer(between[c], dtype=np.uint8)
        at += len(between[c]) + 1 + table.dtype.itemsize
        row[at] = _POINT
        at += 7
    row[at:] = np.frombuffer(between[k], dtype=np.uint8)
    out[...] = row
    at = 0
    for c, table in enumerate(tables):
        at += len(between[c])
        out[:, at] = (micro[:, c] < 0).view(np.uint8) * np.uint8(_MINUS)
        w = table.dtype.itemsize
        field(at + 1, w)[...] = np.take(table, whole[:, c])  # whole rows of bytes at once
        high, low = np.divmod(frac[:, c], 1000)
        field(at + 2 + w, 3)[...] = np.take(_THREE_ITEMS, high)
        field(at + 5 + w, 3)[...] = np.take(_THREE_ITEMS, low)
        at += w + 8
    return out


#: Wholes up to which :func:`fixed6` gathers digits from a table (and keys are numbers).
_TABLE = 10**7

#: ``(1000, 3) uint8``: ``"%03d"`` of ``0 .. 999``.
_THREE = (np.arange(1000)[:, None] // [100, 10, 1] % 10 + _ZERO).astype(np.uint8)


#: :data:`_THREE` as ``(1000,) S3`` items.
_THREE_ITEMS = _THREE.view("S3").ravel()


def _as_items(text: np.ndarray) -> np.ndarray:
    """``(n,) S<w>``: the rows of ``text`` ``(n, w) uint8`` as byte-string items (a view)."""
    return np.ascontiguousarray(text).view(f"S{text.shape[1]}").ravel()


def rows(*fields: np.ndarray | bytes) -> np.ndarray:
    """``(n, W) uint8``: fields side by side, ``(n, w) uint8`` arrays or constant bytes."""
    n = next(len(f) for f in fields if isinstance(f, np.ndarray))
    parts = [
        np.broadcast_to(np.frombuffer(f, dtype=np.uint8), (n, len(f)))
        if isinstance(f, bytes)
        else f
        for f in fields
    ]
    return np.concatenate(parts, axis=1)


def packed(text: np.ndarray) -> tuple[bytes, np.ndarray]:
    """The rows of ``text`` ``(n, W) uint8`` without their NULs, one after the other, and
    each row's length ``(n,) int``."""
    # (bytes.replace drops the NULs some times faster than a boolean mask gathers the rest)
    return np.ascontiguousarray(text).tobytes().replace(b"\0", b""), np.count_nonzero(text, axis=1)


def left_aligned(text: np.ndarray) -> np.ndarray:
    """``(n, w) uint8``: each row's text moved to the left (NULs after it), for rows whose
    text is one run with only NULs before it (a right-aligned number), so that rows compare
    (``S`` dtype) as their texts do."""
    w = text.shape[1]
    lead = w - np.count_nonzero(text, axis=1)  # the NULs before each text
    out = np.zeros_like(text)
    for k in np.unique(lead).tolist():  # a few widths: each group moved at once
        at = np.flatnonzero(lead == k)
        out[at, : w - k] = text[at, k:]
    return out
