"""DXF files for the laser: one file per laser sheet, one layer per operation.

What is on a sheet depends on how the structure is made (``fabrication.hinge``):

- *scored sheet* (``scored``, and ``flexure``): each piece of the crease pattern is cut
  out whole (``CUT``: its outline, moved outwards by kerf/2); valley creases are scored on
  the front, the side that faces the laser (``SCORE_VALLEY``, one line per crease); mountain
  creases would need the score on the back, so they are perforated instead: through-cut
  dashes with uncut bridges, one at each end (``PERFORATE``). With ``mountain="score"``
  they are whole lines on ``SCORE_MOUNTAIN`` instead, to be scored from the back (turn the
  sheet over and mirror that layer in the laser software).
- *rigid panels* (``membrane`` and ``none``, or ``cut_panels=True``): every panel is cut
  on its own from board (``CUT``: one closed contour per panel, the back face of the
  tapered panel, i.e. the straight prism a vertical beam can cut that clears every taper,
  moved outwards by kerf/2); there is no outline and nothing is scored, the creases lie in
  the gaps.
- ``membrane`` adds ``<name>_membrane_NN.dxf``, one per laser sheet: the hinge sheet's
  outline (``MEMBRANE``, kerf-compensated) of every piece at the same place, and on
  ``ENGRAVE`` each panel's place (its outline, one closed contour per panel, and with
  ``labels`` its id) so that every panel is glued on where it belongs. Both sheets of a
  membrane build are drawn as seen from the back, the side the panels go on (mirrored
  left to right on the sheet, text still readable, fold marks as seen from that side): the
  membrane is engraved on the face the panels are glued to, and the boards on the panels'
  outer faces, so nothing is turned over and no mark is hidden under glue.

``ENGRAVE`` (with ``labels``) carries single-stroke panel ids (the crease pattern's face
ids) and fold marks, a small upright ``M`` or ``V`` beside the crease it names: one per crease
on a scored sheet, one on each side of every crease on loose panels.

Files follow GEOMETRY.md section 7: R2010, millimetres (``$INSUNITS`` 4, ``$MEASUREMENT``
1), closed LWPOLYLINE for every contour, LINE for every score or dash, explicit colours on
every entity, no SPLINE, no segment twice. Output depends only on the inputs.
"""

from __future__ import annotations

import io
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Literal

import ezdxf
import ezdxf.units
import numpy as np
import shapely
from ezdxf.sections.classes import REQ_R2004, REQUIRED_CLASSES
from shapely.geometry import Polygon
from shapely.geometry.polygon import orient

from fabgen.fabrication.layout import Placement, SheetLayout, kerf_offset
from fabgen.fabrication.panels import PanelSolids, degenerate_panels
from fabgen.geometry.errors import GeometryError
from fabgen.geometry.mesh import CreasePattern, topology

__all__ = [
    "GLYPHS",
    "LAYERS",
    "LAYER_RGB",
    "PERF_BRIDGE",
    "PERF_DASH",
    "SheetDrawing",
    "Stroke",
    "dxf_document",
    "dxf_text",
    "perforation",
    "sheet_drawings",
    "text_strokes",
    "write_dxf",
    "write_laser_files",
]

#: ACI colour of each layer (entities carry the same colour explicitly).
LAYERS: dict[str, int] = {
    "CUT": 1,  # red
    "SCORE_VALLEY": 5,  # blue
    "SCORE_MOUNTAIN": 6,  # magenta
    "PERFORATE": 3,  # green
    "ENGRAVE": 7,  # black (white on a dark CAD background)
    "MEMBRANE": 4,  # cyan
}
#: The same colours for SVG previews (ACI 7 as black on paper).
LAYER_RGB: dict[str, str] = {
    "CUT": "#ff0000",
    "SCORE_VALLEY": "#0000ff",
    "SCORE_MOUNTAIN": "#ff00ff",
    "PERFORATE": "#00c000",
    "ENGRAVE": "#000000",
    "MEMBRANE": "#00b0ff",
}
#: Drawing order: engrave and score before anything is cut loose, inner contours first.
_ORDER = ("ENGRAVE", "SCORE_VALLEY", "SCORE_MOUNTAIN", "PERFORATE", "MEMBRANE", "CUT")

#: mm, length of a perforation dash (cut through) ...
PERF_DASH = 2.0
#: ... and the least uncut bridge between dashes and at both ends of a mountain crease.
PERF_BRIDGE = 1.0

_PAD = 0.4  # mm from a crease or contour to any label
_ID_HEIGHTS = (3.0, 2.5, 2.0, 1.6, 1.3, 1.0, 0.8)  # mm, tried in turn for panel ids
_MARK_HEIGHTS = (1.2, 1.0, 0.8, 0.6)  # mm, for fold marks
_TRACKING = 0.25  # em between glyphs
_UNIT_BOX = np.array([[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]])  # times half sizes

#: Single-stroke glyphs, height 1 em: advance width and strokes (polylines of (x, y)).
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
}


@dataclass(frozen=True)
class Stroke:
    """One entity: a polyline on a layer.

    Attributes:
        layer: one of :data:`LAYERS`.
        points: ``(k, 2) float, mm`` on the sheet, ``k >= 2``; a closed contour does not
            repeat its first point.
        closed: a contour (written as a closed LWPOLYLINE).
    """

    layer: str
    points: np.ndarray
    closed: bool = False


@dataclass(frozen=True)
class SheetDrawing:
    """Everything on one laser sheet, in drawing order.

    Attributes:
        stem: file stem, e.g. ``helix_strip_sheet_01``.
        size: ``(width, height)`` mm; the origin is the sheet's lower-left corner, y up.
        strokes: the entities.
    """

    stem: str
    size: tuple[float, float]
    strokes: list[Stroke]

    def layer(self, name: str) -> list[Stroke]:
        """The strokes on one layer."""
        return [s for s in self.strokes if s.layer == name]

    @property
    def layers(self) -> list[str]:
        """Layers that carry strokes, in :data:`LAYERS` order."""
        used = {s.layer for s in self.strokes}
        return [name for name in LAYERS if name in used]


@lru_cache(maxsize=4096)
def _local_text(text: str, height: float) -> tuple[tuple[np.ndarray, ...], np.ndarray]:
    """Strokes and box of :func:`text_strokes` before the turn and the shift (cached).

    Returns:
        Read-only polylines ``(k, 2) mm`` and the box ``(4, 2) mm``, both about the box's
        middle.
    """
    chars = [c for c in text if c in GLYPHS]
    width = _text_width(text)
    origin = np.array([width / 2, 0.5])
    out, x = [], 0.0
    for c in chars:
        advance, strokes = GLYPHS[c]
        for line in strokes:
            out.append((np.asarray(line, dtype=float) + [x, 0.0] - origin) * height)
        x += advance + _TRACKING
    box = (np.array([[0, 0], [width, 0], [width, 1], [0, 1]], dtype=float) - origin) * height
    for a in (*out, box):
        a.flags.writeable = False
    return tuple(out), box


def _text_width(text: str) -> float:
    """Width of a text of height 1 (em)."""
    chars = [c for c in text if c in GLYPHS]
    return sum(GLYPHS[c][0] for c in chars) + _TRACKING * max(len(chars) - 1, 0)


def _rotation(angle: float) -> np.ndarray:
    return np.array([[np.cos(angle), -np.sin(angle)], [np.sin(angle), np.cos(angle)]])


def _placed_text(text: str, centre: np.ndarray, angle: float, height: float) -> list[np.ndarray]:
    """The polylines of :func:`text_strokes` without the box."""
    lines, _ = _local_text(text, height)
    if angle == 0.0:  # upright: the turn is the identity (exactly, so skip it)
        return [p + centre for p in lines]
    rot = _rotation(angle)
    return [p @ rot.T + centre for p in lines]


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
    _, box = _local_text(text, height)
    return _placed_text(text, centre, angle, height), Polygon(box @ _rotation(angle).T + centre)


def perforation(a: np.ndarray, b: np.ndarray) -> list[np.ndarray]:
    """Dashes along a crease from ``a`` to ``b`` (mm), evenly spread, bridges at both ends.

    As many :data:`PERF_DASH` dashes as leave bridges of at least :data:`PERF_BRIDGE`; a
    crease too short for one gets a single dash of a third of its length in its middle.

    Returns:
        ``(2, 2)`` segments, mm.
    """
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    return list(_perforations(a[None], b[None]))


def _length(v: np.ndarray) -> np.float64:
    """``np.linalg.norm`` of one vector (the same dot, so the same round-off), cheaper."""
    return np.sqrt(v.dot(v))


def _perforations(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """:func:`perforation` of many creases ``a -> b`` ``(k, 2) mm``: ``(m, 2, 2)``, in order."""
    if len(a) == 0:
        return np.zeros((0, 2, 2))
    length = np.array([_length(v) for v in b - a])
    n = np.floor((length - PERF_BRIDGE) / (PERF_DASH + PERF_BRIDGE))
    long = n >= 1
    dash = np.where(long, PERF_DASH, length / 3)
    gap = np.where(long, (length - n * PERF_DASH) / (n + 1), length / 3)
    n = np.where(long, n, 1).astype(int)
    crease = np.repeat(np.arange(len(a)), n)
    k = np.arange(len(crease)) - np.repeat(np.cumsum(n) - n, n)  # dash number on its crease
    s = gap[crease] + k * (dash + gap)[crease]
    d = (b - a)[crease] / length[crease, None]
    start = a[crease] + s[:, None] * d
    end = a[crease] + (s + dash[crease])[:, None] * d
    return np.stack([start, end], axis=1)


def _readable(angle):
    """The same line direction turned into ``(-90, 90]`` degrees, for text read from below.

    ``angle``: rad, a float or an array (returned as the same).
    """
    out = np.pi / 2 - np.remainder(np.pi / 2 - angle, np.pi)
    return float(out) if np.ndim(out) == 0 else out


#: mm: a box corner this close to the inset's side (or a box this close to _PAD from
#: another) is decided by shapely, so that round-off decides as it always did.
_UNSURE = 1e-9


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
        margin = np.einsum("pci,pki->pck", corners, self.normal[idx]) - self.level[idx][:, None]
        worst = margin.min(axis=(1, 2))
        ok = worst > _UNSURE
        unsure = (np.abs(worst) <= _UNSURE) | ~self.convex[idx]
        if unsure.any():
            ok[unsure] = shapely.contains(
                self.polygons[idx[unsure]], shapely.polygons(corners[unsure])
            )
        return ok


def _first_fit(
    inner: _Inset, avoid: list[np.ndarray], tries: list[np.ndarray], todo: np.ndarray
) -> np.ndarray:
    """Index of the first box of each panel that fits, -1 where none does.

    Args:
        inner: where boxes must lie.
        avoid: ``(f,)`` shapely polygons (or None) each box must keep :data:`_PAD` from.
        tries: boxes ``(f, 4, 2) mm`` to try in turn.
        todo: ``(f,) bool``: panels that want a box.
    """
    chosen = np.full(len(todo), -1)
    pending = np.flatnonzero(todo)
    for k, corners in enumerate(tries):
        if len(pending) == 0:
            break
        ok = inner.contains(pending, corners[pending])
        inside = np.flatnonzero(ok)  # only those can still clash with the earlier boxes
        if avoid and len(inside):
            box = shapely.polygons(corners[pending[inside]])
            for other in avoid:
                # NaN (no box there) compares False: nothing to avoid
                ok[inside] &= ~(shapely.distance(box, other[pending[inside]]) < _PAD)
        chosen[pending[ok]] = k
        pending = pending[~ok]
    return chosen


def _mark_centre(a: np.ndarray, b: np.ndarray, letter: str, h: float) -> np.ndarray:
    """Middle of an upright mark of height ``h`` beside side ``a -> b``, inside the panel."""
    d = (b - a) / _length(b - a)
    n = np.array([-d[1], d[0]])  # inwards for counter-clockwise panels
    half = 0.5 * h * np.array([GLYPHS[letter][0], 1.0])
    reach = float(np.abs(n) @ half)  # the upright box's half-extent along n
    return 0.5 * (a + b) + n * (_PAD + reach)


def _mark_tries(quads: np.ndarray, j: int, letters: np.ndarray) -> list[np.ndarray]:
    """Boxes ``(f, 4, 2)`` of the mark beside side ``j`` of every panel, one per height."""
    a, b = quads[:, j], quads[:, (j + 1) % quads.shape[1]]
    d = (b - a) / np.linalg.norm(b - a, axis=1, keepdims=True)
    n = np.stack([-d[:, 1], d[:, 0]], axis=1)
    advance = np.array([GLYPHS[c][0] if c else 1.0 for c in letters])
    tries = []
    for h in _MARK_HEIGHTS:
        half = 0.5 * h * np.stack([advance, np.ones(len(a))], axis=1)  # (f, 2)
        reach = np.abs(n[:, 0]) * half[:, 0] + np.abs(n[:, 1]) * half[:, 1]
        centre = 0.5 * (a + b) + n * (_PAD + reach)[:, None]
        tries.append(centre[:, None] + _UNIT_BOX * half[:, None])
    return tries


def _id_tries(
    quads: np.ndarray, texts: list[str], centre: np.ndarray
) -> tuple[list[np.ndarray], list[tuple[float, int]], np.ndarray]:
    """Boxes ``(f, 4, 2)`` of every panel's id in the order they are tried.

    Returns:
        The boxes, ``(height, 0 | 1)`` of each try (1: turned a quarter), and the base angle
        ``(f,)`` rad (along the longest side, readable from below).
    """
    side = np.roll(quads, -1, axis=1) - quads
    longest = side[np.arange(len(quads)), np.argmax(np.linalg.norm(side, axis=2), axis=1)]
    base = _readable(np.arctan2(longest[:, 1], longest[:, 0]))
    angles = (base, _readable(base + np.pi / 2))
    half = 0.5 * np.stack([[_text_width(t) for t in texts], np.ones(len(texts))], axis=1)
    unit = _UNIT_BOX * half[:, None]  # (f, 4, 2): the box of height 1 about its middle
    tries, which = [], []
    for h in _ID_HEIGHTS:
        for q, ang in enumerate(angles):
            c, s = np.cos(ang)[:, None], np.sin(ang)[:, None]
            local = unit * h
            x = local[..., 0] * c - local[..., 1] * s
            y = local[..., 0] * s + local[..., 1] * c
            tries.append(np.stack([x, y], axis=-1) + centre[:, None])
            which.append((h, q))
    return tries, which, base


def _labels(quads: np.ndarray, letters: np.ndarray, ids: np.ndarray) -> list[list[np.ndarray]]:
    """Fold marks and ids inside counter-clockwise panels, every panel at once.

    Each mark (an upright ``M`` or ``V``: a turned ``M`` reads as ``W`` or a sigma, a turned
    ``V`` as an arrow) stands beside the middle of its side, at the largest of
    :data:`_MARK_HEIGHTS` that keeps :data:`_PAD` / 2 inside the panel and :data:`_PAD` from
    the panel's earlier marks; then the panel's id, as large as fits :data:`_PAD` inside the
    panel and from its marks, along its longest side or across it.

    Args:
        quads: ``(f, 4, 2) mm`` panel corners on the sheet.
        letters: ``(f, 4) str``: ``"M"``, ``"V"`` or ``""`` for side ``j`` (corner ``j`` to
            ``j + 1``).
        ids: ``(f,) int``, the engraved ids.

    Returns:
        Per panel: the marks' polylines ``(k, 2) mm`` in side order, then the id's.
    """
    f = len(quads)
    out: list[list[np.ndarray]] = [[] for _ in range(f)]
    if f == 0:
        return out
    polys = shapely.polygons(quads)
    inner_mark = _Inset.of(quads, polys, 0.5 * _PAD)
    inner_id = _Inset.of(quads, polys, _PAD)
    boxes: list[np.ndarray] = []  # one (f,) array of polygons (None: no mark) per side
    for j in range(quads.shape[1]):
        todo = letters[:, j] != ""
        if not todo.any():
            continue
        tries = _mark_tries(quads, j, letters[:, j])
        chosen = _first_fit(inner_mark, boxes, tries, todo)
        got = np.flatnonzero(chosen >= 0)
        corners = np.empty((len(got), 4, 2))
        for k, i in enumerate(got):
            letter, h = str(letters[i, j]), _MARK_HEIGHTS[chosen[i]]
            a, b = quads[i, j], quads[i, (j + 1) % quads.shape[1]]
            centre = _mark_centre(a, b, letter, h)
            out[i] += _placed_text(letter, centre, 0.0, h)
            corners[k] = _local_text(letter, h)[1] + centre
        placed = np.full(f, None, dtype=object)
        placed[got] = shapely.polygons(corners)
        boxes.append(placed)
    texts = [str(int(i)) for i in ids]
    has_room = ~shapely.is_empty(inner_id.polygons)
    centre = shapely.get_coordinates(shapely.centroid(inner_id.polygons))
    full = np.full((f, 2), np.nan)
    full[has_room] = centre
    tries, which, base = _id_tries(quads, texts, np.where(has_room[:, None], full, 0.0))
    chosen = _first_fit(inner_id, boxes, tries, has_room)
    for i in np.flatnonzero(chosen >= 0):
        h, q = which[chosen[i]]
        ang = _id_angle(quads[i])
        if q:
            ang = _readable(ang + np.pi / 2)
        out[i] += _placed_text(texts[i], full[i], ang, h)
    return out


def _id_angle(quad: np.ndarray) -> float:
    """Direction of a panel's longest side, readable from below (rad)."""
    side = np.roll(quad, -1, axis=0) - quad
    longest = side[np.argmax(np.linalg.norm(side, axis=1))]
    return _readable(float(np.arctan2(longest[1], longest[0])))


def _contour_strokes(poly: Polygon, layer: str) -> list[Stroke]:
    """Holes first, then the exterior: one closed stroke per ring."""
    rings = [*poly.interiors, poly.exterior]
    return [Stroke(layer, np.asarray(r.coords)[:-1], closed=True) for r in rings]


def sheet_drawings(
    cp: CreasePattern,
    layout: SheetLayout,
    name: str,
    hinge: Literal["membrane", "scored", "flexure", "none"] = "membrane",
    labels: bool = True,
    panels: PanelSolids | None = None,
    cut_panels: bool | None = None,
    mountain: Literal["perforate", "score"] = "perforate",
) -> tuple[list[SheetDrawing], list[SheetDrawing]]:
    """What goes on every laser sheet (and every membrane sheet).

    Args:
        cp: the crease pattern the layout was made for.
        layout: from :func:`fabgen.fabrication.layout.layout_sheets`; its kerf is used.
        name: design name, the start of every file stem.
        hinge: ``fabrication.hinge``.
        labels: engrave panel ids and fold marks.
        panels: the panels (``(f, 8, 3) mm``, tapered or straight: their back quads are
            cut); needed when panels are cut.
        cut_panels: cut every panel on its own; default for ``membrane`` and ``none``.
        mountain: ``perforate`` (default) or ``score`` (whole lines, from the back).

    Returns:
        The sheets (``<name>_sheet_NN``) and, for ``membrane``, the membrane sheets
        (``<name>_membrane_NN``), one per laser sheet.

    Raises:
        ValueError: ``cut_panels`` or ``membrane`` without ``panels``, or an unknown
            ``mountain``.
        GeometryError: a panel too thick to keep a back face, or panel contours that run
            into each other after the kerf offset (the hinge gap is not wider than the kerf).
    """
    if mountain not in ("perforate", "score"):
        raise ValueError(f"mountain must be 'perforate' or 'score', got {mountain!r}")
    cut_panels = hinge in ("membrane", "none") if cut_panels is None else cut_panels
    if (cut_panels or hinge == "membrane") and panels is None:
        raise ValueError("cutting panels or marking them on a membrane needs panels=...")
    kerf = layout.kerf
    topo = topology(cp.faces, cp.n_vertices)
    side_assign = cp.assignment[_edge_index(cp.edges, topo.edges)][topo.face_edges]
    if cut_panels:
        assert panels is not None
        bad = np.flatnonzero(degenerate_panels(panels))
        if len(bad):
            raise GeometryError(
                "fabrication.thickness",
                f"{len(bad)} panels (first: {int(bad[0])}) are too thick for their taper: the "
                "back face vanishes; use thinner panels or a smaller max_fold_angle",
            )
    xy_all, _ = layout.vertex_positions(cp)
    sheets: list[list[Stroke]] = [[] for _ in range(layout.n_sheets)]
    membranes: list[list[Stroke]] = [[] for _ in range(layout.n_sheets)]
    for k, (faces, place) in enumerate(zip(layout.pieces, layout.placements, strict=True)):
        out = sheets[place.sheet]
        outline = kerf_offset(layout.outlines[k], kerf)
        if hinge == "membrane":  # the membrane and its panels seen from the panels' side
            back = _FromBack(place, layout.sheet_size[0])
            assert panels is not None
            membranes[place.sheet] += _membrane_strokes(faces, back, outline, panels, labels)
        if cut_panels:
            assert panels is not None
            if hinge == "membrane":
                out += _panel_strokes(
                    cp, faces, back, panels, kerf, _seen_from_back(side_assign), labels
                )
            else:
                out += _panel_strokes(cp, faces, place, panels, kerf, side_assign, labels)
            continue
        out += _crease_strokes(cp, faces, xy_all, mountain)
        if labels:
            out += _scored_labels(cp, faces, xy_all, topo, side_assign)
        out += _contour_strokes(place.apply_polygon(outline), "CUT")

    def drawing(kind: str, i: int, strokes: list[Stroke]) -> SheetDrawing:
        ordered = sorted(strokes, key=lambda s: _ORDER.index(s.layer))  # stable
        return SheetDrawing(f"{name}_{kind}_{i + 1:02d}", layout.sheet_size, ordered)

    main = [drawing("sheet", i, s) for i, s in enumerate(sheets)]
    extra = [drawing("membrane", i, s) for i, s in enumerate(membranes)]
    if hinge != "membrane":
        extra = []
    return main, extra


@dataclass(frozen=True)
class _FromBack:
    """A placement followed by the mirror ``x -> width - x`` of its sheet: the sheet seen
    from the back. Contours come out counter-clockwise again, as on any sheet."""

    place: Placement
    width: float

    @property
    def sheet(self) -> int:
        return self.place.sheet

    def apply(self, xy: np.ndarray) -> np.ndarray:
        """Crease-pattern points ``(..., 2) mm`` -> mirrored sheet points (clockwise now)."""
        out = self.place.apply(xy)
        out[..., 0] = self.width - out[..., 0]
        return out

    def apply_polygon(self, poly: Polygon) -> Polygon:
        return orient(shapely.transform(poly, self.apply), 1.0)


def _seen_from_back(side_assign: np.ndarray) -> np.ndarray:
    """Crease letters as seen from the back: a mountain there is a valley."""
    return np.where(side_assign == "M", "V", np.where(side_assign == "V", "M", side_assign))


def _placed_quads(place, quads: np.ndarray) -> np.ndarray:
    """``(f, 4, 2)`` crease-pattern quads on the sheet, counter-clockwise (a mirrored
    placement reverses them: corner order ``3, 2, 1, 0``, so side ``j`` is old ``2 - j``)."""
    out = place.apply(quads)
    return out[:, ::-1] if isinstance(place, _FromBack) else out


def _placed_letters(place, letters: np.ndarray) -> np.ndarray:
    """Side letters ``(f, 4)`` in the side order of :func:`_placed_quads`."""
    return letters[:, [2, 1, 0, 3]] if isinstance(place, _FromBack) else letters


def _membrane_strokes(
    faces: np.ndarray, place, outline: Polygon, panels: PanelSolids, labels: bool
) -> list[Stroke]:
    """A membrane piece: where each panel goes (``ENGRAVE``: its outline, one closed
    contour per panel, exactly the panel as cut, and its id), then the outline to cut
    (``MEMBRANE``, kerf-compensated)."""
    quads = _placed_quads(place, panels.vertices[faces, 4:, :2])
    out = [Stroke("ENGRAVE", q, closed=True) for q in quads]
    if labels:
        lines = _labels(quads, np.full(quads.shape[:2], "", dtype=str), faces)
        out += [Stroke("ENGRAVE", p) for panel in lines for p in panel]
    return out + _contour_strokes(place.apply_polygon(outline), "MEMBRANE")


def _edge_index(edges: np.ndarray, wanted: np.ndarray) -> np.ndarray:
    """``(k,) int``: the row of ``edges`` ``(e, 2)`` that is each row of ``wanted`` ``(k, 2)``.

    Raises:
        KeyError: a wanted edge is not among ``edges`` (in that direction).
    """
    scale = int(max(edges.max(initial=0), wanted.max(initial=0))) + 1
    key = edges[:, 0].astype(np.int64) * scale + edges[:, 1]
    want = wanted[:, 0].astype(np.int64) * scale + wanted[:, 1]
    order = np.argsort(key, kind="stable")
    at = np.minimum(np.searchsorted(key, want, sorter=order), len(key) - 1)
    found = order[at]
    if len(want) and not np.array_equal(key[found], want):
        raise KeyError("an edge of the topology is not an edge of the crease pattern")
    return found


def _crease_strokes(
    cp: CreasePattern, faces: np.ndarray, xy: np.ndarray, mountain: str
) -> list[Stroke]:
    """Every mountain and valley crease of a piece once."""
    verts = np.zeros(cp.n_vertices, dtype=bool)
    verts[cp.faces[faces].ravel()] = True
    mine = verts[cp.edges[:, 0]] & verts[cp.edges[:, 1]]
    valley = cp.edges[mine & (cp.assignment == "V")]
    mount = cp.edges[mine & (cp.assignment == "M")]
    out = [Stroke("SCORE_VALLEY", p) for p in xy[valley]]
    if mountain == "score":
        return out + [Stroke("SCORE_MOUNTAIN", p) for p in xy[mount]]
    dashes = _perforations(xy[mount[:, 0]], xy[mount[:, 1]])
    return out + [Stroke("PERFORATE", d) for d in dashes]


def _scored_labels(
    cp: CreasePattern, faces: np.ndarray, xy: np.ndarray, topo, side_assign: np.ndarray
) -> list[Stroke]:
    """Panel ids, and one fold mark per crease, on the face to its left."""
    quads = xy[cp.faces[faces]]
    own = topo.left_face[topo.face_edges[faces]] == faces[:, None]
    letters = np.where(own & np.isin(side_assign[faces], ("M", "V")), side_assign[faces], "")
    lines = _labels(quads, letters.astype(str), faces)
    return [Stroke("ENGRAVE", p) for panel in lines for p in panel]


def _panel_strokes(
    cp: CreasePattern,
    faces: np.ndarray,
    place,
    panels: PanelSolids,
    kerf: float,
    side_assign: np.ndarray,
    labels: bool,
) -> list[Stroke]:
    """Every panel of a piece cut on its own, with its id and a fold mark on each crease."""
    contours = []
    for f in faces:
        back = Polygon(panels.vertices[f, 4:, :2])
        contours.append(place.apply_polygon(kerf_offset(back, kerf)))
    arr = np.array(contours, dtype=object)
    tree = shapely.STRtree(arr)
    i, j = tree.query(arr, predicate="intersects")
    hit = i < j
    if np.any(hit):
        a, b = int(faces[i[hit][0]]), int(faces[j[hit][0]])
        raise GeometryError(
            "fabrication.hinge_gap",
            f"the cut contours of panels {a} and {b} run into each other: with panels cut one "
            f"by one the hinge gap must be wider than the kerf ({kerf:g} mm)",
        )
    cuts = [s for contour in contours for s in _contour_strokes(contour, "CUT")]
    if not labels:
        return cuts
    quads = _placed_quads(place, panels.vertices[faces, 4:, :2])
    marked = np.isin(side_assign[faces], ("M", "V"))
    letters = _placed_letters(place, np.where(marked, side_assign[faces], "").astype(str))
    lines = _labels(quads.reshape(len(faces), 4, 2), letters, faces)
    return [Stroke("ENGRAVE", p) for panel in lines for p in panel] + cuts


@contextmanager
def _fixed_metadata() -> Iterator[None]:
    """Fixed dates and GUIDs in the header, so that equal inputs give equal files."""
    before = ezdxf.options.write_fixed_meta_data_for_testing
    ezdxf.options.write_fixed_meta_data_for_testing = True
    try:
        yield
    finally:
        ezdxf.options.write_fixed_meta_data_for_testing = before


def _new_document(drawing: SheetDrawing):
    """An ezdxf document of one sheet (R2010, mm) with its layers and no entities yet."""
    with _fixed_metadata():  # ezdxf stamps its creation time into the file
        doc = ezdxf.new("R2010", units=ezdxf.units.MM)
    doc.header["$INSUNITS"] = ezdxf.units.MM
    doc.header["$MEASUREMENT"] = 1  # metric
    for layer in drawing.layers:
        doc.layers.add(layer, color=LAYERS[layer])
    return doc


def _finish_document(doc, drawing: SheetDrawing) -> None:
    w, h = drawing.size
    doc.set_modelspace_vport(height=1.05 * h, center=(w / 2, h / 2))
    _register_classes(doc)


def dxf_document(drawing: SheetDrawing):
    """The ezdxf document of one sheet (R2010, mm), not yet saved.

    :func:`write_dxf` writes the same bytes without building an ezdxf entity per stroke.
    """
    doc = _new_document(drawing)
    msp = doc.modelspace()
    for s in drawing.strokes:
        attrs = {"layer": s.layer, "color": LAYERS[s.layer]}
        pts = [(float(x), float(y)) for x, y in s.points]
        if s.closed:
            msp.add_lwpolyline(pts, close=True, dxfattribs=attrs)
        elif len(pts) == 2:
            msp.add_line(pts[0], pts[1], dxfattribs=attrs)
        else:
            msp.add_lwpolyline(pts, close=False, dxfattribs=attrs)
    _finish_document(doc, drawing)
    return doc


#: The ENTITIES section of a document without entities, as ezdxf writes it.
_EMPTY_ENTITIES = "  0\nSECTION\n  2\nENTITIES\n  0\nENDSEC\n"


def dxf_text(drawing: SheetDrawing) -> str:
    """The DXF file of one sheet, as :func:`dxf_document` would be saved by ezdxf.

    ezdxf writes the header, tables, blocks and objects; the entities (a LINE or an
    LWPOLYLINE per stroke, in the tags and handles ezdxf gives them) are formatted here, a
    few microseconds each instead of ezdxf's entity objects and attribute export.
    """
    doc = _new_document(drawing)
    handles = doc.entitydb.handles
    first = int(str(handles), 16)
    handles.reset(f"{first + len(drawing.strokes):X}")  # the entities' handles, in order
    _finish_document(doc, drawing)
    stream = io.StringIO()
    with _fixed_metadata():
        doc.write(stream)
    text = stream.getvalue()
    if text.count(_EMPTY_ENTITIES) != 1:  # pragma: no cover - a different ezdxf layout
        raise RuntimeError("unexpected ENTITIES section from ezdxf")
    owner = doc.modelspace().block_record_handle
    body = _entity_tags(drawing.strokes, first, owner)
    head, tail = text.split(_EMPTY_ENTITIES)
    return "".join([head, _EMPTY_ENTITIES[: -len("  0\nENDSEC\n")], body, "  0\nENDSEC\n", tail])


def _entity_tags(strokes: list[Stroke], first: int, owner: str) -> str:
    """DXF tags of the strokes: handles from ``first`` on, owned by the model space."""
    out = []
    for k, s in enumerate(strokes):
        common = f"  5\n{first + k:X}\n330\n{owner}\n100\nAcDbEntity\n  8\n{s.layer}\n 62\n"
        pts = s.points.tolist()
        if not s.closed and len(pts) == 2:
            (x0, y0), (x1, y1) = pts
            out.append(
                f"  0\nLINE\n{common}{LAYERS[s.layer]}\n100\nAcDbLine\n"
                f" 10\n{x0!r}\n 20\n{y0!r}\n 30\n0.0\n 11\n{x1!r}\n 21\n{y1!r}\n 31\n0.0\n"
            )
            continue
        xy = "".join(f" 10\n{x!r}\n 20\n{y!r}\n" for x, y in pts)
        out.append(
            f"  0\nLWPOLYLINE\n{common}{LAYERS[s.layer]}\n100\nAcDbPolyline\n"
            f" 90\n{len(pts)}\n 70\n{int(s.closed)}\n{xy}"
        )
    return "".join(out)


def _register_classes(doc) -> None:
    """The CLASS entries of the document, in a fixed order.

    On saving, ezdxf adds its fixed list of classes and then one per entity type in use,
    iterating a ``set`` of type names: their order (``ACDBPLACEHOLDER``, ``LAYOUT``) followed
    the string hash, i.e. ``PYTHONHASHSEED``, so two runs could write different bytes.
    Registered here first, the fixed list and then the types sorted, ezdxf adds nothing.
    """
    for name in REQUIRED_CLASSES.get(doc.dxfversion, REQ_R2004):
        doc.classes.add_class(name)
    for name in sorted(doc.entitydb.dxf_types_in_use()):
        doc.classes.add_class(name)


def write_dxf(path: Path, drawing: SheetDrawing) -> Path:
    """Write one sheet as DXF; returns the path."""
    path = Path(path)
    path.write_text(dxf_text(drawing), encoding="utf-8")
    return path


def write_laser_files(
    directory: Path,
    cp: CreasePattern,
    layout: SheetLayout,
    name: str,
    hinge: Literal["membrane", "scored", "flexure", "none"] = "membrane",
    labels: bool = True,
    panels: PanelSolids | None = None,
    cut_panels: bool | None = None,
    mountain: Literal["perforate", "score"] = "perforate",
    svg: bool = True,
) -> list[Path]:
    """Write ``<name>_sheet_NN.dxf`` and ``<name>_membrane_NN.dxf`` (and their ``.svg``).

    Arguments as for :func:`sheet_drawings`; ``svg`` adds a 1:1 preview of each sheet.

    Returns:
        The files written, in order.
    """
    from fabgen.export.sheet_svg import sheet_svg

    directory = Path(directory)
    sheets, membranes = sheet_drawings(
        cp, layout, name, hinge, labels, panels, cut_panels, mountain
    )
    written = []
    for d in sheets:
        written.append(write_dxf(directory / f"{d.stem}.dxf", d))
        if svg:
            path = directory / f"{d.stem}.svg"
            path.write_text(sheet_svg(d), encoding="utf-8")
            written.append(path)
    for d in membranes:
        written.append(write_dxf(directory / f"{d.stem}.dxf", d))
        if svg:
            path = directory / f"{d.stem}.svg"
            path.write_text(sheet_svg(d), encoding="utf-8")
            written.append(path)
    return written
