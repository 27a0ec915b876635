"""Engraved labels of the laser sheets: where panel ids and fold marks go on their panels.

Everything engraved is single-stroke text (:mod:`fabgen.export.stroke_font`) placed by its
box. Every box lies inside its panel at least :data:`EDGE_MARGIN` from the panel's sides (the
cut, score and perforation lines all run along them) and :data:`LABEL_GAP` from every other
box of the panel, so no two labels touch and none runs into a line the laser cuts or scores.

- *Fold marks*: an upright ``M`` or ``V`` (turned, an ``M`` reads as ``W`` and a ``V`` as an
  arrow) beside the side it names, its middle first and then along it, :data:`MARK_HEIGHTS`.
  A mark wanted once per crease (a scored sheet) that finds no room goes to the panel on the
  other side; one with no room there either is left out (the crease's line type says the
  same on a scored sheet; loose panels carry one on each side of a crease).
- *Panel ids*: along the panel's longest side or across it, at its middle or beside it, as
  large as fits, never below :data:`MIN_TEXT_HEIGHT`. A panel too small for its id at that
  height even on its own gets a ring (``o``, the marker) and its id goes into the sheet's
  parts list (:mod:`fabgen.export.parts_list`).

Panels are placed all at once (numpy, shapely's vectorised predicates); the order of the
tries and the tie-breaks are fixed, so the same panels get the same labels.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import shapely
from shapely.geometry import Polygon

from fabgen.export.stroke_font import GLYPHS, placed_texts, text_width

__all__ = [
    "EDGE_MARGIN",
    "ID_HEIGHTS",
    "LABEL_GAP",
    "MARKER_SIZES",
    "MARK_HEIGHTS",
    "MIN_TEXT_HEIGHT",
    "Labels",
    "ids_fit",
    "label_frame",
    "place_labels",
]

#: mm from a panel's sides (cut, score or perforation lines) to any engraved box: the
#: engraved line is 0.1 to 0.2 mm wide and the beam lands within about 0.1 mm.
EDGE_MARGIN = 0.5
#: mm between the boxes of two labels of one panel.
LABEL_GAP = 0.4
#: mm: the smallest cap height engraved. Below about 1.5 mm the strokes of single-stroke
#: digits (0.1 to 0.2 mm wide) run together and a maker misreads 3, 8 and 9.
MIN_TEXT_HEIGHT = 1.5
#: mm, panel id heights tried in turn (the largest that fits is engraved).
ID_HEIGHTS = (3.0, 2.5, 2.0, MIN_TEXT_HEIGHT)
#: mm, fold mark heights: a lone capital reads down to 1.2 mm.
MARK_HEIGHTS = (1.5, 1.2)
#: mm, diameters of the ring that marks a panel whose id is in the parts list.
MARKER_SIZES = (1.5, 1.0, 0.6)
_UNIT_BOX = np.array([[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]])  # times half sizes
#: mm: a box corner this close to the inset's side is decided by shapely.
_UNSURE = 1e-9


def _readable(angle):
    """The same line direction turned into ``(-90, 90]`` degrees, for text read from below.

    ``angle``: rad, a float or an array (returned as the same).
    """
    out = np.pi / 2 - np.remainder(np.pi / 2 - angle, np.pi)
    return float(out) if np.ndim(out) == 0 else out


@dataclass(frozen=True)
class _Inset:
    """Panels moved inwards by ``offset``, as shapely polygons and as half-planes.

    Attributes:
        polygons: ``(f,)`` shapely polygons (the mitre buffer, as ``Polygon.buffer``).
        normal: ``(f, k, 2)`` inward unit normals of the panel's sides.
        level: ``(f, k) mm``: inside where ``normal . x >= level`` for every side.
        convex: ``(f,) bool``: strictly convex panels, where the half-planes are the inset.
    """

    polygons: np.ndarray
    normal: np.ndarray
    level: np.ndarray
    convex: np.ndarray

    @classmethod
    def of(cls, quads: np.ndarray, polys: np.ndarray, offset: float) -> _Inset:
        inner = shapely.buffer(polys, -offset, quad_segs=16, join_style="mitre")
        d = np.roll(quads, -1, axis=1) - quads
        length = np.linalg.norm(d, axis=2, keepdims=True)
        normal = np.stack([-d[..., 1], d[..., 0]], axis=-1) / np.where(length > 0, length, 1.0)
        level = np.einsum("fki,fki->fk", normal, quads) + offset
        turn = (
            d[..., 0] * np.roll(d, -1, axis=1)[..., 1] - d[..., 1] * np.roll(d, -1, axis=1)[..., 0]
        )
        return cls(
            inner, normal, level, np.all(turn > 0, axis=1) & np.all(length[..., 0] > 0, axis=1)
        )

    def contains(self, idx: np.ndarray, corners: np.ndarray) -> np.ndarray:
        """``(p,) bool``: inset ``idx`` holds the box ``corners`` ``(p, 4, 2)``.

        Convex panels by their half-planes; a corner within :data:`_UNSURE` of a side, and
        other panels, by shapely's ``contains`` (the box on the boundary is inside).
        """
        n = self.normal[idx][:, None]  # (p, 1, k, 2) against corners (p, 4, 1, 2)
        c = corners[:, :, None]
        margin = c[..., 0] * n[..., 0] + c[..., 1] * n[..., 1] - self.level[idx][:, None]
        worst = margin.min(axis=(1, 2))
        ok = worst > _UNSURE
        unsure = (np.abs(worst) <= _UNSURE) | ~self.convex[idx]
        if unsure.any():
            ok[unsure] = shapely.contains(
                self.polygons[idx[unsure]], shapely.polygons(corners[unsure])
            )
        return ok


def _near_boxes(lo: np.ndarray, hi: np.ndarray, bounds: np.ndarray) -> np.ndarray:
    """``(..., p) bool``: the boxes with corners from ``lo`` to ``hi`` ``(p, 2) mm`` that may
    lie closer than :data:`LABEL_GAP` to those of ``bounds`` ``(..., p, 4) mm`` (NaN: no box).

    Their distance is at least the gap between their bounding boxes along x or y: farther
    than the gap (and round-off) there, shapely's distance needs not be asked.
    """
    far = LABEL_GAP + _UNSURE
    with np.errstate(invalid="ignore"):
        apart = (
            (bounds[..., 0] - hi[:, 0] > far)
            | (lo[:, 0] - bounds[..., 2] > far)
            | (bounds[..., 1] - hi[:, 1] > far)
            | (lo[:, 1] - bounds[..., 3] > far)
        )
    return ~apart & ~np.isnan(bounds[..., 0])


def _first_fit(
    inner: _Inset,
    avoid: list[np.ndarray],
    tries: Callable[[int, np.ndarray], np.ndarray],
    n_tries: int,
    todo: np.ndarray,
) -> np.ndarray:
    """Index of the first box of each panel that fits, -1 where none does.

    Args:
        inner: where boxes must lie.
        avoid: ``(f,)`` object arrays of shapely polygons (None: no box), the rounds of
            boxes each box must keep :data:`LABEL_GAP` from.
        tries: ``tries(k, rows)``, the ``k``-th boxes ``(p, 4, 2) mm`` of panels ``rows``
            ``(p,)``, made only for the panels still without a box.
        n_tries: how many there are, tried in turn.
        todo: ``(f,) bool``: panels that want a box.
    """
    chosen = np.full(len(todo), -1)
    pending = np.flatnonzero(todo)
    if avoid:  # every round's boxes and bounds once, all rounds asked at once per try
        others = np.stack(avoid)  # (r, f) object
        bounds = shapely.bounds(others)  # (r, f, 4), NaN where no box
    for k in range(n_tries):
        if len(pending) == 0:
            break
        corners = tries(k, pending)
        ok = inner.contains(pending, corners)
        inside = np.flatnonzero(ok)  # only those can still clash with the earlier boxes
        if avoid and len(inside):
            at, mine = pending[inside], corners[inside]
            near = _near_boxes(mine.min(axis=1), mine.max(axis=1), bounds[:, at])  # (r, q)
            r, q = np.nonzero(near)
            if len(q):
                close = np.flatnonzero(near.any(axis=0))  # the only boxes shapely is asked of
                box = shapely.polygons(mine[close])[np.searchsorted(close, q)]
                clash = shapely.distance(box, others[r, at[q]]) < LABEL_GAP
                ok[inside[q[clash]]] = False
        chosen[pending[ok]] = k
        pending = pending[~ok]
    return chosen


#: mm from a mark's box to the side it names: a little more than EDGE_MARGIN, so that whether
#: the box fits never hangs on round-off at that side.
_MARK_OFFSET = EDGE_MARGIN + 0.1
#: Where along its side a mark is tried, in turn at each height: the middle first.
_MARK_PLACES = (0.5, 0.3, 0.7, 0.15, 0.85)
#: The height of each try of :func:`_mark_centres`.
_MARK_TRY_HEIGHTS = tuple(h for h in MARK_HEIGHTS for _ in _MARK_PLACES)


def _mark_centres(a: np.ndarray, b: np.ndarray, width: np.ndarray) -> list[np.ndarray]:
    """Middles ``(f, 2) mm`` of upright marks beside sides ``a -> b``, at each of
    :data:`MARK_HEIGHTS` and then each of :data:`_MARK_PLACES` along the side.

    Args:
        a, b: ``(f, 2) mm`` the sides' ends (counter-clockwise panels: inwards is left).
        width: ``(f,)`` em, the marks' widths.
    """
    ab = b - a
    d = ab / np.linalg.norm(ab, axis=1, keepdims=True)
    n = np.stack([-d[:, 1], d[:, 0]], axis=1)
    across = np.abs(n[:, 0]) * width + np.abs(n[:, 1])
    out = []
    for h in MARK_HEIGHTS:
        reach = 0.5 * h * across  # half-extent along n
        off = n * (_MARK_OFFSET + reach)[:, None]
        out += [a + t * ab + off for t in _MARK_PLACES]
    return out


@dataclass(frozen=True)
class Labels:
    """What :func:`place_labels` engraved on each panel.

    Attributes:
        strokes: per panel, polylines ``(k, 2) mm``: its marks (in side order), then its id
            or marker.
        texts: per panel, the text of each label (``"M"``, ``"V"``, the id, or ``"o"``).
        boxes: per panel, each label's box (shapely polygons, mm), as ``texts``.
        sides: per panel, the side each label names (a mark: ``j`` for corner ``j`` to
            ``j + 1``; an id or a marker: -1), as ``texts``.
        on_panel: ``(f,) bool``: the id is engraved on the panel; elsewhere it belongs in
            the parts list.
        point: ``(f, 2) mm``: where the id or the marker sits (the panel's middle where
            neither fits).
    """

    strokes: list[list[np.ndarray]]
    texts: list[list[str]]
    boxes: list[list[Polygon]]
    sides: list[list[int]]
    on_panel: np.ndarray
    point: np.ndarray

    @property
    def listed(self) -> np.ndarray:
        """``(l,) int``: panels (local indices) whose ids go into the parts list."""
        return np.flatnonzero(~self.on_panel)


@dataclass
class _Board:
    """Labels as they are placed: strokes, texts and boxes per panel, boxes per round."""

    strokes: list[list[np.ndarray]]
    texts: list[list[str]]
    boxes: list[list[Polygon]]
    sides: list[list[int]]
    rounds: list[np.ndarray]  # (f,) object arrays of boxes (None: nothing), for _first_fit

    @classmethod
    def empty(cls, f: int) -> _Board:
        return cls(*([[] for _ in range(f)] for _ in range(4)), [])

    def add_round(self, idx, texts, centres, angles, heights, side: int = -1) -> np.ndarray:
        """Add one label to each panel of ``idx`` (texts, middles ``(p, 2)`` mm, angles rad
        and heights mm per panel) as :meth:`add` would, their boxes made in one call; the
        round's ``(f,)`` object array of boxes (None where nothing was added)."""
        placed = np.full(len(self.boxes), None, dtype=object)
        if len(idx) == 0:
            return placed
        lines, corners = placed_texts(texts, np.asarray(centres), np.asarray(angles), heights)
        boxes = shapely.polygons(corners)
        for i, t, ln, box in zip(idx, texts, lines, boxes, strict=True):
            self.strokes[i] += ln
            self.texts[i].append(t)
            self.boxes[i].append(box)
            self.sides[i].append(side)
        placed[idx] = boxes
        return placed

    def clear(self, i: int) -> None:
        self.strokes[i], self.texts[i], self.boxes[i], self.sides[i] = [], [], [], []

    def every_box(self) -> list[np.ndarray]:
        """Rounds that hold every box placed so far (the m-th box of each panel in round m)."""
        most = max((len(b) for b in self.boxes), default=0)
        out = []
        for m in range(most):
            r = np.full(len(self.boxes), None, dtype=object)
            for i, b in enumerate(self.boxes):
                if m < len(b):
                    r[i] = b[m]
            out.append(r)
        return out


def _marks(
    board: _Board,
    quads: np.ndarray,
    letters: np.ndarray,
    inner: _Inset,
    todo: np.ndarray,
    done: np.ndarray,
) -> None:
    """Fold marks of the ``todo`` panels, side by side, each clear of the boxes so far.

    ``done`` ``(f, k) bool`` is set where a mark is placed.
    """
    f, k = letters.shape
    for j in range(k):
        want = todo & (letters[:, j] != "")
        if not want.any():
            continue
        a, b = quads[:, j], quads[:, (j + 1) % k]
        kinds, kind = np.unique(letters[:, j], return_inverse=True)
        width = np.array([GLYPHS[c][0] if c else 1.0 for c in kinds.tolist()])[kind]
        centres = _mark_centres(a, b, width)
        size = np.stack([width, np.ones(f)], axis=1)
        half = {h: _UNIT_BOX * (0.5 * h * size)[:, None] for h in MARK_HEIGHTS}

        def tries(k: int, rows: np.ndarray, centres=centres, half=half) -> np.ndarray:
            return centres[k][rows][:, None] + half[_MARK_TRY_HEIGHTS[k]][rows]

        chosen = _first_fit(inner, board.rounds, tries, len(centres), want)
        idx = np.flatnonzero(chosen >= 0).tolist()
        board.rounds.append(
            board.add_round(
                idx,
                [str(letters[i, j]) for i in idx],
                [centres[chosen[i]][i] for i in idx],
                [0.0] * len(idx),
                [_MARK_TRY_HEIGHTS[chosen[i]] for i in idx],
                j,
            )
        )
        done[idx, j] = True


#: Where an id is tried about the middle of its panel, in text heights (along its
#: baseline, across it): the middle first, then off it so that the marks keep their room.
_ID_SHIFTS = ((0.0, 0.0), (0.0, 0.7), (0.0, -0.7), (0.7, 0.0), (-0.7, 0.0))


class _TextTries:
    """Boxes of a text per panel at each height, angle and shift, in turn (as
    :func:`_first_fit` asks for them: the ``k``-th of some panels).

    Args:
        texts: ``f`` texts; centre: ``(f, 2) mm``; angles: ``(f,) rad`` each;
        heights: mm; shifts: in text heights (along the baseline, across it).
    """

    def __init__(self, texts, centre, angles, heights, shifts=((0.0, 0.0),)) -> None:
        half = 0.5 * np.stack([[text_width(t) for t in texts], np.ones(len(texts))], axis=1)
        self.unit = _UNIT_BOX * half[:, None]  # (f, 4, 2): the box of height 1, its middle 0
        self.centre = centre
        self.turns = [(np.cos(a)[:, None], np.sin(a)[:, None]) for a in angles]
        self.specs = [
            (h, q, du, dv) for h in heights for q in range(len(angles)) for du, dv in shifts
        ]

    def mid(self, k: int, rows: np.ndarray) -> np.ndarray:
        """``(p, 2) mm``: the middles of the ``k``-th boxes of panels ``rows``."""
        h, q, du, dv = self.specs[k]
        if not (du or dv):
            return self.centre[rows]
        c, s = self.turns[q][0][rows], self.turns[q][1][rows]
        return self.centre[rows] + h * np.concatenate([du * c - dv * s, du * s + dv * c], axis=1)

    def __call__(self, k: int, rows: np.ndarray) -> np.ndarray:
        h, q, _, _ = self.specs[k]
        c, s = self.turns[q][0][rows], self.turns[q][1][rows]
        local = self.unit[rows] * h
        x = local[..., 0] * c - local[..., 1] * s
        y = local[..., 0] * s + local[..., 1] * c
        return np.stack([x, y], axis=-1) + self.mid(k, rows)[:, None]


def _primary(
    board: _Board,
    texts: list[str],
    centre: np.ndarray,
    angles: tuple[np.ndarray, ...],
    heights,
    inner: _Inset,
    todo: np.ndarray,
    shifts=((0.0, 0.0),),
) -> np.ndarray:
    """The id (or marker) of the ``todo`` panels, clear of the boxes so far; ``(f,) bool``."""
    tries = _TextTries(texts, centre, angles, heights, shifts)
    chosen = _first_fit(inner, board.rounds, tries, len(tries.specs), todo)
    idx = np.flatnonzero(chosen >= 0)
    mids = np.empty((len(idx), 2))
    for k in np.unique(chosen[idx]).tolist():
        at = chosen[idx] == k
        mids[at] = tries.mid(k, idx[at])
    spec = [tries.specs[k] for k in chosen[idx].tolist()]
    board.rounds.append(
        board.add_round(
            idx.tolist(),
            [texts[i] for i in idx.tolist()],
            mids,
            [float(angles[q][i]) for i, (_, q, _, _) in zip(idx.tolist(), spec, strict=True)],
            [h for h, _, _, _ in spec],
        )
    )
    return chosen >= 0


@dataclass(frozen=True)
class _Frame:
    """What every label of a panel is placed by: its inset, middles, id angles and texts.

    Attributes:
        inner: the panels moved in by :data:`EDGE_MARGIN`.
        has_room: ``(f,) bool``: the inset is not empty.
        middle: ``(f, 2) mm``: the panels' centroids.
        centre: ``(f, 2) mm``: the insets' centroids (``middle`` where empty).
        angles: two ``(f,) rad``: along the longest side and across it.
        texts: the ids as text.
        fits: ``(f,) bool``: the id fits on its own at :data:`MIN_TEXT_HEIGHT`.
    """

    inner: _Inset
    has_room: np.ndarray
    middle: np.ndarray
    centre: np.ndarray
    angles: tuple[np.ndarray, np.ndarray]
    texts: list[str]
    fits: np.ndarray

    @classmethod
    def of(cls, quads: np.ndarray, ids: np.ndarray) -> _Frame:
        f = len(quads)
        polys = shapely.polygons(quads)
        inner = _Inset.of(quads, polys, EDGE_MARGIN)
        has_room = ~shapely.is_empty(inner.polygons)
        middle = shapely.get_coordinates(shapely.centroid(polys))
        centre = middle.copy()
        centre[has_room] = shapely.get_coordinates(shapely.centroid(inner.polygons[has_room]))
        side = np.roll(quads, -1, axis=1) - quads
        longest = side[np.arange(f), np.argmax(np.linalg.norm(side, axis=2), axis=1)]
        base = _readable(np.arctan2(longest[:, 1], longest[:, 0]))
        angles = (base, _readable(base + np.pi / 2))
        texts = [str(int(i)) for i in ids]
        alone = _TextTries(texts, centre, angles, (MIN_TEXT_HEIGHT,))
        fits = _first_fit(inner, [], alone, len(alone.specs), has_room) >= 0
        return cls(inner, has_room, middle, centre, angles, texts, fits)


def label_frame(quads: np.ndarray, ids: np.ndarray) -> _Frame:
    """What :func:`place_labels` places the labels of these panels by (arguments as
    there), to place two sets of labels on the same panels (a membrane board and its
    place on the membrane) from one."""
    return _Frame.of(quads, ids)


def ids_fit(quads: np.ndarray, ids: np.ndarray) -> np.ndarray:
    """``(f,) bool``: the panels whose id fits on its own, i.e. the ``on_panel`` of
    :func:`place_labels` (which does not depend on the marks), without placing anything.

    Args:
        quads: ``(f, k, 2) mm`` counter-clockwise panel corners.
        ids: ``(f,) int``.
    """
    if len(quads) == 0:
        return np.zeros(0, dtype=bool)
    return _Frame.of(quads, ids).fits


def place_labels(
    quads: np.ndarray,
    letters: np.ndarray,
    ids: np.ndarray,
    twins: np.ndarray | None = None,
    frame: _Frame | None = None,
) -> Labels:
    """Fold marks and ids inside counter-clockwise panels, every panel at once.

    A panel whose id fits on its own at :data:`MIN_TEXT_HEIGHT` (at least
    :data:`EDGE_MARGIN` inside it) gets it: first its marks and then the id, as large as
    fits :data:`LABEL_GAP` from them (at the middle or beside it); where the marks leave no
    room, the id at the least
    height first and then the marks that still fit. Any other panel gets the marker ring at
    its middle, as large as fits, and then its marks; its id goes into the parts list. Ids
    stand at the middle of the inset panel, along the longest side or across it; whether an
    id fits does not depend on how the panel is turned on the sheet (the marks, upright on
    the sheet, do). Last, a mark with no room on its panel goes to the other side of its
    crease (``twins``), where that has room.

    Args:
        quads: ``(f, k, 2) mm`` panel corners on the sheet.
        letters: ``(f, k) str``: ``"M"``, ``"V"`` or ``""`` for side ``j`` (corner ``j`` to
            ``j + 1``).
        ids: ``(f,) int``, the engraved ids.
        twins: ``(f, k, 2) int``: the panel and side across side ``j`` (-1: none), for
            marks wanted once per crease; None: no second try.
        frame: :func:`label_frame` of ``quads`` and ``ids``, if made already.

    Returns:
        The labels of every panel.
    """
    f = len(quads)
    board = _Board.empty(f)
    if f == 0:
        return Labels([], [], [], [], np.zeros(0, dtype=bool), np.zeros((0, 2)))
    if frame is None:
        frame = _Frame.of(quads, ids)
    inner, has_room, centre, angles, texts = (
        frame.inner,
        frame.has_room,
        frame.centre,
        frame.angles,
        frame.texts,
    )
    fits = frame.fits
    done = np.zeros(letters.shape, dtype=bool)
    # ids that fit: marks first, then the id as large as fits between them
    _marks(board, quads, letters, inner, fits, done)
    got = _primary(board, texts, centre, angles, ID_HEIGHTS, inner, fits, _ID_SHIFTS)
    # where the marks crowd the id out: the id at the least height, then the marks again
    again = fits & ~got
    for i in np.flatnonzero(again):
        board.clear(i)
    done[again] = False
    board.rounds = []
    _primary(board, texts, centre, angles, (MIN_TEXT_HEIGHT,), inner, again)
    # panels too small for their id: the marker, then the marks
    rings = ["o"] * f
    ring = _primary(board, rings, centre, (np.zeros(f),), MARKER_SIZES, inner, has_room & ~fits)
    _marks(board, quads, letters, inner, again | ~fits, done)
    if twins is not None:
        # marks with no room on their panel, on the other side of the crease
        i, j = np.nonzero((letters != "") & ~done & (twins[..., 0] >= 0))
        p, k = twins[i, j, 0], twins[i, j, 1]
        free = letters[p, k] == ""  # that side wants no mark of its own
        other = np.full(letters.shape, "", dtype=letters.dtype)
        other[p[free], k[free]] = letters[i[free], j[free]]
        board.rounds = board.every_box()
        _marks(board, quads, other, inner, (other != "").any(axis=1), np.zeros_like(done))
    point = np.where((fits | ring)[:, None], centre, frame.middle)
    return Labels(board.strokes, board.texts, board.boxes, board.sides, fits, point)
