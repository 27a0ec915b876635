"""Large texts printed from ``%`` templates in one formatting pass.

A document of many small records (a glTF accessor per panel, a 3MF triangle per row) costs
more in Python's per-record overhead than in printing: :func:`format_pieces` joins the
records' templates into one and formats it once with all values, so that the loop over
records runs in C. ``%r`` prints a float as ``repr`` (and so as ``json.dumps``), ``%d`` an
int, ``%s`` a string as given.

:class:`ByteRecord` is the same idea in numpy bytes: a record is literal bytes between
fixed-width fields, many records are rows of one ``uint8`` array filled a field kind at a
time, and the NUL bytes that pad the fields are dropped at the end (:func:`text_of`);
:func:`iter_records` prints ``%d``/``%s`` templates so, a chunk of records at a time.
"""

from __future__ import annotations

import re
from collections.abc import Iterator, Sequence

import numpy as np

from fabgen.export import digits

__all__ = ["ByteRecord", "format_pieces", "iter_pieces", "iter_records", "slots", "text_of"]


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


class ByteRecord:
    """One kind of record as a row of bytes: literals between fixed-width fields.

    Args:
        literals: ``k + 1`` byte strings (no NUL), around ``k`` fields.
        widths: ``(k,) int``: each field's width (bytes).
    """

    def __init__(self, literals: Sequence[bytes], widths: Sequence[int]) -> None:
        if len(literals) != len(widths) + 1:
            raise ValueError(f"{len(literals)} literals around {len(widths)} fields")
        pieces = [literals[0]]
        for width, text in zip(widths, literals[1:], strict=True):
            pieces += [bytes(int(width)), text]
        #: ``(W,) uint8``: the record with its fields all NUL.
        self.row = np.frombuffer(b"".join(pieces), dtype=np.uint8)
        self.widths = np.asarray(widths, dtype=np.int64)
        lengths = np.array([len(t) for t in literals], dtype=np.int64)
        #: ``(k,) int``: each field's first column.
        self.start = np.cumsum(lengths[:-1]) + np.cumsum(self.widths) - self.widths

    def rows(self, m: int) -> np.ndarray:
        """``(m, W) uint8``: ``m`` records, their fields still NUL (held in a bytearray,
        so that :func:`text_of` need not copy them first)."""
        out = np.frombuffer(bytearray(m * len(self.row)), dtype=np.uint8).reshape(m, -1)
        out[:] = self.row
        return out

    def put(
        self, rows: np.ndarray, fields: np.ndarray, source: np.ndarray, offsets: np.ndarray
    ) -> None:
        """Copy each of ``fields`` (field indices) of every row of ``rows`` ``(m, W)`` from
        ``source`` ``(m, S) uint8``: field ``fields[j]`` is its width of bytes from column
        ``offsets[j]`` (fields may read the same bytes).

        One structured assignment (numpy copies field by field, matched by position):
        faster than a fancy-index assignment of every byte.
        """
        fields = np.asarray(fields, dtype=np.int64)
        if not len(fields) or not len(rows):
            return
        source = np.ascontiguousarray(source, dtype=np.uint8).reshape(len(rows), -1)
        formats = [f"S{w}" for w in self.widths[fields].tolist()]
        names = [f"f{j}" for j in range(len(fields))]
        into = np.dtype(
            {
                "names": names,
                "formats": formats,
                "offsets": self.start[fields].tolist(),
                "itemsize": len(self.row),
            }
        )
        taken = np.dtype(
            {
                "names": names,
                "formats": formats,
                "offsets": np.asarray(offsets, dtype=np.int64).tolist(),
                "itemsize": source.shape[1],
            }
        )
        rows.view(into)[:, 0] = source.view(taken)[:, 0]


def text_of(rows: np.ndarray) -> bytes | bytearray:
    """The records of ``rows`` ``(m, W) uint8`` one after the other, every NUL dropped.

    ``bytes.replace`` costs a call per NUL and numpy's boolean selection a branch per byte:
    rows with many NULs (records of different widths padded to the widest: long runs of
    them) are selected, the rest replaced.
    """
    if 8 * (rows.size - np.count_nonzero(rows)) > rows.size:
        return rows[rows != 0].tobytes()
    owner = rows
    while isinstance(owner, np.ndarray):
        owner = owner.base
    if isinstance(owner, memoryview):
        owner = owner.obj
    if isinstance(owner, bytearray) and len(owner) == rows.nbytes and rows.flags.c_contiguous:
        return owner.replace(b"\0", b"")  # (the rows of ByteRecord.rows, as they are)
    return np.ascontiguousarray(rows).tobytes().replace(b"\0", b"")


def iter_records(
    templates: Sequence[str],
    kind: np.ndarray,
    values: Sequence[Sequence[np.ndarray]],
    chunk: int = 1 << 13,
) -> Iterator[bytes | bytearray]:
    """``templates[kind[i]] % (values of record i)`` for every record ``i``, in text order,
    as bytes, ``chunk`` records at a time (as :func:`iter_pieces`, but printed as byte rows).

    Args:
        templates: ``k`` ASCII templates whose fields are ``%d`` and ``%s`` only.
        kind: ``(p,) int``: each record's template, in text order.
        values: per template, a column per field: ``(n_k,) int`` for ``%d``, ``(n_k, w)
            uint8`` text (NUL-padded, e.g. :func:`fabgen.export.digits.float_rows`) for
            ``%s``; the rows of the records of that kind in text order.
    """
    kind = np.asarray(kind, dtype=np.int64)
    literals = [[x.encode("ascii") for x in re.split("%[ds]", t)] for t in templates]
    texts = []
    for t, columns in zip(templates, values, strict=True):
        wanted = re.findall("%[ds]", t)
        if len(wanted) != len(columns):
            raise ValueError(f"{len(columns)} columns for {len(wanted)} fields of {t!r}")
        texts.append(
            [digits.integers(c) if f == "%d" else c for f, c in zip(wanted, columns, strict=True)]
        )
    rank = np.empty(len(kind), dtype=np.int64)  # each record's row among its kind's
    for k in range(len(templates)):
        at = np.flatnonzero(kind == k)
        rank[at] = np.arange(len(at))
    records = [
        ByteRecord(lit, [c.shape[1] for c in cols])
        for lit, cols in zip(literals, texts, strict=True)
    ]
    for a in range(0, len(kind), chunk):
        part = kind[a : a + chunk]
        kinds = np.unique(part).tolist()
        parts = []
        for k in kinds:
            at = np.flatnonzero(part == k)
            picked = rank[a + at]
            record, cols = records[k], texts[k]
            rows = record.rows(len(at))
            if cols:
                source = np.concatenate([c[picked] for c in cols], axis=1)
                offsets = np.cumsum([0] + [c.shape[1] for c in cols[:-1]])
                record.put(rows, np.arange(len(cols)), source, offsets)
            parts.append((at, rows))
        if len(parts) == 1:
            yield text_of(parts[0][1])
            continue
        out = np.zeros((len(part), max(rows.shape[1] for _, rows in parts)), dtype=np.uint8)
        for at, rows in parts:  # records of different widths: NUL-padded to the widest
            out[at, : rows.shape[1]] = rows
        yield text_of(out)
