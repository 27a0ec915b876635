"""Single-stroke font of the engraved text: glyphs, widths and placed strokes.

Every glyph is a few polylines in a box one em high (:data:`GLYPHS`), drawn once by the laser
(no outlines, no fill). :func:`text_strokes` lays a text out centred on a point, turned and
scaled to a cap height in mm, with its box for the placement checks of
:mod:`fabgen.export.labels` and :mod:`fabgen.export.parts_list`.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
from shapely.geometry import Polygon

__all__ = [
    "GLYPHS",
    "placed_texts",
    "text_box_corners",
    "text_lines",
    "text_strokes",
    "text_width",
]

#: em between glyphs.
_TRACKING = 0.25


def _ring(n: int = 16) -> list[list[tuple[float, float]]]:
    t = np.linspace(0.0, 2 * np.pi, n + 1)
    return [[(0.5 + 0.5 * float(np.cos(a)), 0.5 + 0.5 * float(np.sin(a))) for a in t]]


#: Single-stroke glyphs, height 1 em: width and strokes (polylines of (x, y)). ``o`` is the
#: marker ring; letters are only those the parts list uses, drawn apart from the digits
#: (``O`` has bevelled corners, unlike ``0``; ``S`` rounded ones, unlike ``5``).
GLYPHS: dict[str, tuple[float, list[list[tuple[float, float]]]]] = {
    "0": (0.6, [[(0, 0), (0.6, 0), (0.6, 1), (0, 1), (0, 0)]]),
    "1": (0.6, [[(0.2, 0.85), (0.35, 1), (0.35, 0)]]),
    "2": (0.6, [[(0, 1), (0.6, 1), (0.6, 0.5), (0, 0.5), (0, 0), (0.6, 0)]]),
    "3": (0.6, [[(0, 1), (0.6, 1), (0.6, 0), (0, 0)], [(0.1, 0.5), (0.6, 0.5)]]),
    "4": (0.6, [[(0, 1), (0, 0.5), (0.6, 0.5)], [(0.6, 1), (0.6, 0)]]),
    "5": (0.6, [[(0.6, 1), (0, 1), (0, 0.5), (0.6, 0.5), (0.6, 0), (0, 0)]]),
    "6": (0.6, [[(0.6, 1), (0, 1), (0, 0), (0.6, 0), (0.6, 0.5), (0, 0.5)]]),
    "7": (0.6, [[(0, 1), (0.6, 1), (0.6, 0)]]),
    "8": (0.6, [[(0, 0), (0.6, 0), (0.6, 1), (0, 1), (0, 0)], [(0, 0.5), (0.6, 0.5)]]),
    "9": (0.6, [[(0.6, 0.5), (0, 0.5), (0, 1), (0.6, 1), (0.6, 0), (0, 0)]]),
    "M": (0.7, [[(0, 0), (0, 1), (0.35, 0.45), (0.7, 1), (0.7, 0)]]),
    "V": (0.7, [[(0, 1), (0.35, 0), (0.7, 1)]]),
    "-": (0.5, [[(0.1, 0.5), (0.4, 0.5)]]),
    " ": (0.35, []),
    "o": (1.0, _ring()),
    "A": (0.6, [[(0, 0), (0.3, 1), (0.6, 0)], [(0.12, 0.4), (0.48, 0.4)]]),
    "D": (0.6, [[(0, 0), (0, 1), (0.35, 1), (0.6, 0.75), (0.6, 0.25), (0.35, 0), (0, 0)]]),
    "E": (0.55, [[(0.55, 0), (0, 0), (0, 1), (0.55, 1)], [(0, 0.5), (0.4, 0.5)]]),
    "F": (0.55, [[(0, 0), (0, 1), (0.55, 1)], [(0, 0.5), (0.4, 0.5)]]),
    "H": (0.6, [[(0, 0), (0, 1)], [(0.6, 0), (0.6, 1)], [(0, 0.5), (0.6, 0.5)]]),
    "I": (0.2, [[(0.1, 0), (0.1, 1)]]),
    "L": (0.55, [[(0, 1), (0, 0), (0.55, 0)]]),
    "N": (0.6, [[(0, 0), (0, 1), (0.6, 0), (0.6, 1)]]),
    "O": (
        0.6,
        [
            [
                (0.15, 0),
                (0.45, 0),
                (0.6, 0.2),
                (0.6, 0.8),
                (0.45, 1),
                (0.15, 1),
                (0, 0.8),
                (0, 0.2),
                (0.15, 0),
            ]
        ],
    ),  # fmt: skip
    "P": (0.6, [[(0, 0), (0, 1), (0.6, 1), (0.6, 0.5), (0, 0.5)]]),
    "R": (0.6, [[(0, 0), (0, 1), (0.6, 1), (0.6, 0.5), (0, 0.5)], [(0.2, 0.5), (0.6, 0)]]),
    "S": (
        0.6,
        [
            [
                (0.6, 0.9),
                (0.5, 1),
                (0.1, 1),
                (0, 0.9),
                (0, 0.6),
                (0.1, 0.5),
                (0.5, 0.5),
                (0.6, 0.4),
                (0.6, 0.1),
                (0.5, 0),
                (0.1, 0),
                (0, 0.1),
            ]
        ],
    ),  # fmt: skip
    "T": (0.6, [[(0, 1), (0.6, 1)], [(0.3, 1), (0.3, 0)]]),
    "W": (0.8, [[(0, 1), (0.2, 0), (0.4, 0.6), (0.6, 0), (0.8, 1)]]),
    "X": (0.6, [[(0, 0), (0.6, 1)], [(0, 1), (0.6, 0)]]),
    "Y": (0.6, [[(0, 1), (0.3, 0.5), (0.6, 1)], [(0.3, 0.5), (0.3, 0)]]),
}


@lru_cache(maxsize=1 << 14)
def _glyph_lines(c: str, x: float, middle: float, height: float) -> tuple[np.ndarray, ...]:
    """The polylines of glyph ``c`` at ``x`` em in a text whose box's middle is at
    ``middle`` em, in mm about the box's middle (cached: ids of as many digits share
    them)."""
    origin = np.array([middle, 0.5])
    out = []
    for line in GLYPHS[c][1]:
        p = (np.asarray(line, dtype=float) + [x, 0.0] - origin) * height
        p.flags.writeable = False
        out.append(p)
    return tuple(out)


@lru_cache(maxsize=4096)
def _local_text(text: str, height: float) -> tuple[tuple[np.ndarray, ...], np.ndarray]:
    """Strokes and box of :func:`text_strokes` before the turn and the shift (cached).

    Returns:
        Read-only polylines ``(k, 2) mm`` and the box ``(4, 2) mm``, both about the box's
        middle.
    """
    chars = [c for c in text if c in GLYPHS]
    width = text_width(text)
    origin = np.array([width / 2, 0.5])
    out: list[np.ndarray] = []
    x = 0.0
    for c in chars:
        out += _glyph_lines(c, x, width / 2, height)
        x += GLYPHS[c][0] + _TRACKING
    box = (np.array([[0, 0], [width, 0], [width, 1], [0, 1]], dtype=float) - origin) * height
    box.flags.writeable = False
    return tuple(out), box


@lru_cache(maxsize=1 << 16)  # the parts list measures its lines once per column count tried
def text_width(text: str) -> float:
    """Width of a text of height 1 (em)."""
    chars = [c for c in text if c in GLYPHS]
    return sum(GLYPHS[c][0] for c in chars) + _TRACKING * max(len(chars) - 1, 0)


def _rotation(angle: float) -> np.ndarray:
    return np.array([[np.cos(angle), -np.sin(angle)], [np.sin(angle), np.cos(angle)]])


def text_lines(text: str, centre: np.ndarray, angle: float, height: float) -> list[np.ndarray]:
    """The polylines of :func:`text_strokes` without the box."""
    block, spans = _local_block(text, height)
    if angle == 0.0:  # upright: the turn is the identity (exactly, so skip it)
        pts = block + centre
    else:  # all lines in one product: each row is computed on its own, the same numbers
        pts = block @ _rotation(angle).T + centre
    return [pts[a:b] for a, b in spans]


def text_strokes(
    text: str, centre: np.ndarray, angle: float, height: float
) -> tuple[list[np.ndarray], Polygon]:
    """Single-stroke text centred on a point.

    Args:
        text: characters of :data:`GLYPHS` (others are skipped).
        centre: ``(2,) mm``: the middle of the text's box.
        angle: rad, direction of the baseline.
        height: mm, cap height.

    Returns:
        Polylines ``(k, 2) mm`` and the text's box (shapely polygon, mm).
    """
    box = text_box_corners(text, centre, angle, height)
    return text_lines(text, centre, angle, height), Polygon(box)


def text_box_corners(text: str, centre: np.ndarray, angle: float, height: float) -> np.ndarray:
    """The corners ``(4, 2) mm`` of the box of :func:`text_strokes` (arguments as there)."""
    _, box = _local_text(text, height)
    if angle == 0.0:  # upright: the turn is the identity (exactly, so skip it)
        return box + centre
    return box @ _rotation(angle).T + centre


@lru_cache(maxsize=4096)
def _local_block(text: str, height: float) -> tuple[np.ndarray, tuple[tuple[int, int], ...]]:
    """:func:`_local_text` as one array ``(q + 4, 2) mm``, the lines and then the box, and
    the rows of each line (cached)."""
    lines, box = _local_text(text, height)
    block = np.concatenate([*lines, box])
    block.flags.writeable = False
    ends = np.cumsum([len(p) for p in lines]).tolist()
    return block, tuple(zip([0, *ends][:-1], ends, strict=True))


def placed_texts(
    texts: list[str], centres: np.ndarray, angles: np.ndarray, heights: list[float]
) -> tuple[list[list[np.ndarray]], np.ndarray]:
    """:func:`text_lines` and :func:`text_box_corners` of many texts, the same numbers.

    The texts of as many points are turned in one stacked product, each by the same matrix
    (and memory layout) as :func:`text_lines` (each row of a product is computed on its
    own, whatever the other rows); upright ones are only shifted.

    Args:
        texts: ``p`` texts.
        centres: ``(p, 2) mm``; angles: ``(p,) rad``; heights: ``p`` mm.

    Returns:
        Per text its polylines ``(k, 2) mm`` (read-only views into one array), and the
        boxes' corners ``(p, 4, 2) mm``.
    """
    n = len(texts)
    centres = np.asarray(centres, dtype=float).reshape(n, 2)
    angles = np.asarray(angles, dtype=float).reshape(n)
    c, s = np.cos(angles), np.sin(angles)  # as np.cos of each (tested)
    rot_t = np.swapaxes(  # each a transposed view, as _rotation(angle).T
        np.stack([np.stack([c, -s], axis=1), np.stack([s, c], axis=1)], axis=1), 1, 2
    )
    blocks = [_local_block(t, h) for t, h in zip(texts, heights, strict=True)]
    boxes = np.empty((n, 4, 2))
    lines: list[list[np.ndarray]] = [[] for _ in range(n)]
    groups: dict[int, list[int]] = {}
    for i, (block, _) in enumerate(blocks):
        groups.setdefault(len(block), []).append(i)
    for members in groups.values():
        idx = np.array(members)
        local = np.stack([blocks[i][0] for i in members])  # (m, q + 4, 2)
        turned = angles[idx] != 0.0  # upright: the turn is the identity (exactly: skipped)
        pts = local.copy()
        if turned.any():
            pts[turned] = np.matmul(local[turned], rot_t[idx[turned]])
        pts += centres[idx][:, None]
        pts.flags.writeable = False
        boxes[idx] = pts[:, -4:]
        for i, p in zip(members, pts, strict=True):
            lines[i] = [p[a:b] for a, b in blocks[i][1]]
    return lines, boxes
