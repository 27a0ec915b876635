"""The parts list of a laser sheet: the ids of the panels too small to carry them.

Each panel whose id does not fit on it (:func:`fabgen.export.labels.place_labels`) is one
line, ``117 X52 Y131 NEXT TO 116 118``: its id, where its marker ring (or its middle) is, in
mm from the sheet's lower-left corner, and the ids of its neighbours across its creases, those
engraved on their panels where it has any. A heading says what the ring and the numbers mean.
The list is engraved in :data:`LIST_HEIGHT` single-stroke text, in as few columns as find
room, in the free corner of the sheet nearest the panels it names (:func:`free_spot`), at
least the layout's spacing from every piece.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np
import shapely
from shapely.geometry import Polygon

from fabgen.export.stroke_font import text_lines, text_width

#: :func:`text_width` of a line, kept: :func:`most_columns` and the placing of a list ask
#: every line's width once per number of columns tried (some fifty times).
_line_width = lru_cache(maxsize=1 << 14)(text_width)

__all__ = [
    "LIST_HEIGHT",
    "PartsEntry",
    "free_spot",
    "most_columns",
    "parts_list_lines",
    "parts_list_size",
    "parts_list_strokes",
]

#: mm, cap height of the parts list's text, and its line pitch in heights.
LIST_HEIGHT = 2.0
_LEADING = 1.6
_COLUMN_GAP = 2.0  # em between the list's columns
#: The heading, above the entries (``o`` is the marker ring).
_HEADING = ("o IDS NOT ON THEIR PANEL", "X Y MM FROM SHEET LOWER LEFT")


@dataclass(frozen=True)
class PartsEntry:
    """One line of a parts list: a panel whose id is not on it.

    Attributes:
        id: the panel's id.
        point: ``(2,) mm`` on the sheet: its marker (or its middle).
        neighbours: ids of the panels across its creases, those with their id engraved
            first (only those, where it has any).
    """

    id: int
    point: np.ndarray
    neighbours: tuple[int, ...]

    @property
    def text(self) -> str:
        x, y = (int(np.floor(v + 0.5)) for v in self.point)
        out = f"{self.id} X{x} Y{y}"
        if self.neighbours:
            out += " NEXT TO " + " ".join(str(n) for n in self.neighbours)
        return out


def parts_list_lines(entries: list[PartsEntry]) -> list[str]:
    """The heading and one line per entry, ids in increasing order (no entries: none)."""
    if not entries:
        return []
    return [*_HEADING, *(e.text for e in sorted(entries, key=lambda e: e.id))]


def _columns(lines: list[str], n_cols: int) -> tuple[list[list[str]], np.ndarray]:
    """The heading over the entries in ``n_cols`` columns; the block's ``(w, h) mm``."""
    head, body = lines[: len(_HEADING)], lines[len(_HEADING) :]
    rows = -(-len(body) // n_cols)
    cols = [body[c * rows : (c + 1) * rows] for c in range(n_cols)]
    each = list(map(_line_width, body))
    widths = [max(each[c * rows : (c + 1) * rows], default=0.0) for c in range(n_cols)]
    body_w = sum(widths) + _COLUMN_GAP * (n_cols - 1)
    w = max(body_w, max(_line_width(t) for t in head)) * LIST_HEIGHT
    h = ((len(head) + rows - 1) * _LEADING + 1) * LIST_HEIGHT
    return [head, *cols], np.array([w, h])


def parts_list_size(lines: list[str], n_cols: int) -> np.ndarray:
    """``(w, h) mm`` of the list with its entries in ``n_cols`` columns."""
    return _columns(lines, n_cols)[1] if lines else np.zeros(2)


def most_columns(lines: list[str], width: float) -> int:
    """The most columns the list's entries can take within ``width`` mm (at least 1)."""
    n = 1
    while n < len(lines) - len(_HEADING) and parts_list_size(lines, n + 1)[0] <= width:
        n += 1
    return n


def free_spot(
    size: np.ndarray,
    obstacles: list[Polygon],
    sheet: tuple[float, float],
    margin: float,
    spacing: float,
    near: np.ndarray | None = None,
) -> np.ndarray | None:
    """Lower-left corner ``(2,) mm`` of a free ``size`` rectangle on the sheet, or None.

    The rectangle keeps ``margin`` from the sheet's edges and ``spacing`` from every
    obstacle. Candidates are the corners the obstacles' boxes and the margins make; of the
    free ones, the one whose middle is nearest ``near`` (``(2,) mm``; None: the sheet's
    top left), ties to the topmost, then the leftmost.
    """
    w, h = (float(v) for v in size)
    sw, sh = sheet
    box = np.array([o.bounds for o in obstacles]).reshape(-1, 4)
    xs = np.concatenate([[margin, sw - margin - w], box[:, 2] + spacing, box[:, 0] - spacing - w])
    ys = np.concatenate([[margin, sh - margin - h], box[:, 3] + spacing, box[:, 1] - spacing - h])
    xs = np.unique(xs[(xs >= margin) & (xs + w <= sw - margin + 1e-9)])
    ys = np.unique(ys[(ys >= margin) & (ys + h <= sh - margin + 1e-9)])
    if len(xs) == 0 or len(ys) == 0:
        return None
    gx, gy = np.meshgrid(xs, ys[::-1])  # top rows first, then left to right
    corner = np.column_stack([gx.ravel(), gy.ravel()])
    if not obstacles:
        obstacles = [shapely.Point(-1e9, -1e9)]  # nothing to avoid
    rects = shapely.box(corner[:, 0], corner[:, 1], corner[:, 0] + w, corner[:, 1] + h)
    tree = shapely.STRtree(obstacles)
    # touching the spacing is fine; closer is not
    hit, _ = tree.query(rects, predicate="dwithin", distance=spacing * (1 - 1e-9))
    free = np.ones(len(rects), dtype=bool)
    free[hit] = False
    k = np.flatnonzero(free)
    if len(k) == 0:
        return None
    if near is None:
        return corner[k[0]]
    d = np.linalg.norm(corner[k] + 0.5 * np.array([w, h]) - near, axis=1)
    return corner[k[np.argmin(d)]]  # the first of equals: the order above


def parts_list_strokes(lines: list[str], corner: np.ndarray, n_cols: int) -> list[np.ndarray]:
    """Polylines ``(k, 2) mm`` of the list in ``n_cols`` columns, lower-left at ``corner``."""
    if not lines:
        return []
    cols, size = _columns(lines, n_cols)
    head, body = cols[0], cols[1:]
    out: list[np.ndarray] = []
    top = corner[1] + size[1] - 0.5 * LIST_HEIGHT  # middle of the first line
    pitch = _LEADING * LIST_HEIGHT

    def put(text: str, x: float, y: float) -> None:
        w = text_width(text) * LIST_HEIGHT
        out.extend(text_lines(text, np.array([x + w / 2, y]), 0.0, LIST_HEIGHT))

    for r, text in enumerate(head):
        put(text, corner[0], top - r * pitch)
    x = corner[0]
    for col in body:
        for r, text in enumerate(col):
            put(text, x, top - (len(head) + r) * pitch)
        x += (max((text_width(t) for t in col), default=0.0) + _COLUMN_GAP) * LIST_HEIGHT
    return out
