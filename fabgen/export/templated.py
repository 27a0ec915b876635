"""Large texts printed from ``%`` templates in one formatting pass.

A document of many small records (a glTF accessor per panel, a 3MF triangle per row) costs
more in Python's per-record overhead than in printing: :func:`format_pieces` joins the
records' templates into one and formats it once with all values, so that the loop over
records runs in C. ``%r`` prints a float as ``repr`` (and so as ``json.dumps``), ``%d`` an
int, ``%s`` a string as given.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence

import numpy as np

__all__ = ["format_pieces", "iter_pieces", "slots"]


def slots(template: str) -> int:
    """The number of values a ``%`` template takes (no ``%%`` in it)."""
    if "%%" in template:
        raise ValueError("templates take no literal '%'")
    return template.count("%")


def format_pieces(
    templates: Sequence[str],
    kind: np.ndarray,
    values: Sequence[np.ndarray | None],
    chunk: int = 1 << 13,
) -> list[str]:
    """:func:`iter_pieces` as a list."""
    return list(iter_pieces(templates, kind, values, chunk))


def iter_pieces(
    templates: Sequence[str],
    kind: np.ndarray,
    values: Sequence[np.ndarray | None],
    chunk: int = 1 << 13,
) -> Iterator[str]:
    """``templates[kind[i]] % (values of piece i)`` for every piece ``i``, in text order,
    formatted ``chunk`` pieces at a time as they are asked for (the text of each chunk is
    one string, so that the temporaries of one pass stay small).

    Args:
        templates: ``k`` templates (:func:`slots` values each).
        kind: ``(p,) int``: each piece's template, in text order.
        values: per template, ``(n_k, slots) array`` (numbers, or ``object`` for strings):
            the values of the pieces of that kind, in text order (``None`` for none).
        chunk: pieces per string.

    Yields:
        The text, as consecutive strings (none for no pieces).
    """
    kind = np.asarray(kind, dtype=np.int64)
    n_slots = np.array([slots(t) for t in templates], dtype=np.int64)
    rank = np.empty(len(kind), dtype=np.int64)  # each piece's row in its kind's values
    for k in range(len(templates)):
        at = np.flatnonzero(kind == k)
        rank[at] = np.arange(len(at))
    table = np.asarray(templates, dtype=object)
    rows = [None if v is None else np.asarray(v) for v in values]
    for a in range(0, len(kind), chunk):
        part, part_rank = kind[a : a + chunk], rank[a : a + chunk]
        width = n_slots[part]
        start = np.cumsum(width) - width
        flat = np.empty(int(width.sum()), dtype=object)
        for k, vals in enumerate(rows):
            at = np.flatnonzero(part == k)
            if vals is not None and len(at) and n_slots[k]:
                flat[start[at, None] + np.arange(n_slots[k])] = vals[part_rank[at]]
        yield "".join(table[part].tolist()) % tuple(flat.tolist())
