"""The drawing of every laser sheet: its strokes, one layer per operation.

A :class:`SheetDrawing` is what one file for the laser holds, as polylines in mm on the
sheet; :mod:`fabgen.export.dxf` writes it as DXF and :mod:`fabgen.export.sheet_svg` as its
SVG preview.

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
ids) and fold marks, an upright ``M`` or ``V`` beside the crease it names: one per crease on a
scored sheet (on the face to its left, else on the other), one on each side of every crease on
loose panels. Every label lies inside its panel, clear of the lines the laser cuts or scores,
and apart from the others (:mod:`fabgen.export.labels`); a panel too small for its id at a
legible height carries a ring instead, and its id goes into the sheet's parts list beside the
pieces (:func:`~fabgen.export.sheet_layout.laser_layout` lays the sheets out with room for it).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from functools import cached_property
from itertools import chain, repeat
from typing import Literal, NamedTuple

import numpy as np
import shapely
from shapely.geometry import Polygon

from fabgen.export.labels import label_frame, place_labels
from fabgen.export.laser_style import DEFAULT_STYLE, LAYERS, LaserStyle
from fabgen.export.parts_list import PartsEntry, parts_list_lines, parts_list_strokes
from fabgen.export.sheet_layout import list_spot
from fabgen.export.sheet_panels import (
    FromBack,
    crease_twins,
    cuts_panels,
    fold_letters,
    parts_entries,
    placed_letters,
    placed_quads,
    seen_from_back,
    side_assignment,
)
from fabgen.fabrication.layout import (
    LayoutError,
    Placement,
    SheetLayout,
    kerf_offset,
    kerf_offsets,
)
from fabgen.fabrication.panels import PanelSolids, degenerate_panels
from fabgen.fabrication.threads import run_parts, sweep_threads
from fabgen.geometry.errors import GeometryError
from fabgen.geometry.locate import face_span
from fabgen.geometry.mesh import CreasePattern, Topology, topology

__all__ = [
    "PERF_BRIDGE",
    "PERF_DASH",
    "SheetDrawing",
    "Stroke",
    "cut_contours",
    "perforation",
    "sheet_drawings",
]

#: Drawing order: engrave and score before anything is cut loose, inner contours first.
_ORDER = ("ENGRAVE", "SCORE_VALLEY", "SCORE_MOUNTAIN", "PERFORATE", "MEMBRANE", "CUT")

#: mm, length of a perforation dash (cut through) ...
PERF_DASH = 2.0
#: ... and the least uncut bridge between dashes and at both ends of a mountain crease.
PERF_BRIDGE = 1.0


class Stroke(NamedTuple):
    """One entity: a polyline on a layer.

    A named tuple, not a dataclass: a sheet holds some 10^4 of them (one per glyph line),
    made three times faster so.

    Attributes:
        layer: one of :data:`~fabgen.export.laser_style.LAYERS`.
        points: ``(k, 2) float, mm`` on the sheet, ``k >= 2``; a closed contour does not
            repeat its first point.
        closed: a contour (written as a closed LWPOLYLINE).
    """

    layer: str
    points: np.ndarray
    closed: bool = False


def _strokes(layer: str, points, closed: bool = False) -> list[Stroke]:
    """``[Stroke(layer, p, closed) for p in points]``, made without a Python call each."""
    return list(map(tuple.__new__, repeat(Stroke), zip(repeat(layer), points, repeat(closed))))


@dataclass(frozen=True)
class SheetDrawing:
    """Everything on one laser sheet, in drawing order.

    Attributes:
        stem: file stem, e.g. ``helix_strip_sheet_01``.
        size: ``(width, height)`` mm; the origin is the sheet's lower-left corner, y up.
        strokes: the entities.
        style: the layer name and colours of each operation, and the DXF version.
    """

    stem: str
    size: tuple[float, float]
    strokes: list[Stroke]
    style: LaserStyle = DEFAULT_STYLE

    @cached_property
    def _by_layer(self) -> dict[str, list[Stroke]]:
        """The strokes of each layer, in order (one pass over some 10^4 strokes)."""
        out: dict[str, list[Stroke]] = {}
        for s in self.strokes:
            out.setdefault(s.layer, []).append(s)
        return out

    def with_style(self, style: LaserStyle) -> SheetDrawing:
        """The same drawing in another style (its strokes by layer kept, not redone)."""
        out = replace(self, style=style)
        if "_by_layer" in self.__dict__:
            out.__dict__["_by_layer"] = self.__dict__["_by_layer"]
        return out

    @classmethod
    def of_runs(cls, stem: str, size, runs: list[list[Stroke]]) -> SheetDrawing:
        """The drawing of ``runs`` of strokes, each on one layer, put in drawing order
        (:data:`_ORDER`; in run order on each layer) a run at a time."""
        by_layer: dict[str, list[Stroke]] = {}
        for run in runs:
            if run:
                by_layer.setdefault(run[0].layer, []).extend(run)
        order = [layer for layer in _ORDER if layer in by_layer]
        out = cls(stem, size, list(chain.from_iterable(by_layer[x] for x in order)))
        out.__dict__["_by_layer"] = {x: by_layer[x] for x in order}
        return out

    def layer(self, name: str) -> list[Stroke]:
        """The strokes on one layer."""
        return list(self._by_layer.get(name, ()))

    @property
    def layers(self) -> list[str]:
        """Layers that carry strokes, in :data:`~fabgen.export.laser_style.LAYERS` order."""
        return [name for name in LAYERS if name in self._by_layer]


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


def _contour_strokes(poly: Polygon, layer: str) -> list[Stroke]:
    """Holes first, then the exterior: one closed stroke per ring."""
    rings = [*poly.interiors, poly.exterior]
    return _strokes(layer, [np.asarray(r.coords)[:-1] for r in rings], True)


def _contours_strokes(polys: list[Polygon], layer: str) -> list[Stroke]:
    """:func:`_contour_strokes` of every polygon, in order; their coordinates read at once
    where none has a hole."""
    arr = np.array(polys, dtype=object)
    if len(arr) == 0 or shapely.get_num_interior_rings(arr).any():
        return [s for poly in polys for s in _contour_strokes(poly, layer)]
    counts = shapely.get_num_coordinates(arr)
    coords = shapely.get_coordinates(arr)
    if np.all(counts == counts[0]):  # e.g. all quads: no split needed
        rings = list(coords.reshape(len(arr), int(counts[0]), 2)[:, :-1])
    else:
        rings = [r[:-1] for r in np.split(coords, np.cumsum(counts)[:-1])]
    return _strokes(layer, rings, True)


def sheet_drawings(
    cp: CreasePattern,
    layout: SheetLayout,
    name: str,
    hinge: Literal["membrane", "scored", "flexure", "none"] = "membrane",
    labels: bool = True,
    panels: PanelSolids | None = None,
    cut_panels: bool | None = None,
    mountain: Literal["perforate", "score"] = "perforate",
    contours: list[list[Polygon]] | None = None,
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
        contours: :func:`cut_contours` of these arguments, if the caller has checked them
            already (computed here otherwise).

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
    cut_panels = cuts_panels(hinge, cut_panels)
    if (cut_panels or hinge == "membrane") and panels is None:
        raise ValueError("cutting panels or marking them on a membrane needs panels=...")
    kerf = layout.kerf
    # the incidences only serve the labels (and a scored sheet's)
    topo = topology(cp.faces, cp.n_vertices) if labels else None
    side_assign = side_assignment(cp, topo) if topo is not None else None
    back_sides = seen_from_back(side_assign) if side_assign is not None else None
    if cut_panels and contours is None:
        contours = cut_contours(cp, layout, hinge, panels, cut_panels)
    xy_all = None if cut_panels else layout.vertex_positions(cp)[0]
    # per sheet its runs of strokes, each run on one layer
    sheets: list[list[list[Stroke]]] = [[] for _ in range(layout.n_sheets)]
    membranes: list[list[list[Stroke]]] = [[] for _ in range(layout.n_sheets)]
    listed: list[list[PartsEntry]] = [[] for _ in range(layout.n_sheets)]  # parts lists
    for k, (faces, place) in enumerate(zip(layout.pieces, layout.placements, strict=True)):
        out = sheets[place.sheet]
        outline = kerf_offset(layout.outlines[k], kerf)
        frame = None  # the boards and their places on the membrane: the same panels
        if hinge == "membrane":  # the membrane and its panels seen from the panels' side
            back = FromBack(place, layout.sheet_size[0])
            assert panels is not None
            if labels and cut_panels:
                frame = label_frame(placed_quads(back, panels.vertices[faces, 4:, :2]), faces)
            membranes[place.sheet] += _membrane_strokes(faces, back, outline, panels, labels, frame)
        if cut_panels:
            assert panels is not None
            assert contours is not None
            placed = back if hinge == "membrane" else place
            sides = back_sides if hinge == "membrane" else side_assign
            out += _panel_strokes(
                cp,
                faces,
                placed,
                panels,
                contours[k],
                sides,
                labels,
                topo,
                listed[place.sheet],
                frame,
            )
            continue
        out += _crease_strokes(cp, faces, xy_all, mountain)
        if labels:
            out.append(_scored_labels(cp, faces, xy_all, topo, side_assign, listed[place.sheet]))
        out.append(_contour_strokes(place.apply_polygon(outline), "CUT"))
    for s, entries in enumerate(listed):
        from_back = hinge == "membrane" and cut_panels
        sheets[s].append(_parts_list(entries, layout, s, from_back))

    def drawing(kind: str, i: int, runs: list[list[Stroke]]) -> SheetDrawing:
        return SheetDrawing.of_runs(f"{name}_{kind}_{i + 1:02d}", layout.sheet_size, runs)

    main = [drawing("sheet", i, s) for i, s in enumerate(sheets)]
    extra = [drawing("membrane", i, s) for i, s in enumerate(membranes)]
    if hinge != "membrane":
        extra = []
    return main, extra


def _membrane_strokes(
    faces: np.ndarray,
    place: Placement | FromBack,
    outline: Polygon,
    panels: PanelSolids,
    labels: bool,
    frame=None,
) -> list[list[Stroke]]:
    """A membrane piece: where each panel goes (``ENGRAVE``: its outline, one closed
    contour per panel, exactly the panel as cut, and its id), then the outline to cut
    (``MEMBRANE``, kerf-compensated); ``frame``: the panels' :func:`label_frame`, if
    made already."""
    quads = placed_quads(place, panels.vertices[faces, 4:, :2])
    out = [_strokes("ENGRAVE", quads, True)]
    if labels:
        # a panel too small for its id gets the ring, as on its board: the board's parts
        # list gives the id at the same sheet coordinates
        found = place_labels(quads, np.full(quads.shape[:2], "", dtype=str), faces, None, frame)
        out.append(_strokes("ENGRAVE", chain.from_iterable(found.strokes)))
    return [*out, _contour_strokes(place.apply_polygon(outline), "MEMBRANE")]


def _crease_strokes(
    cp: CreasePattern, faces: np.ndarray, xy: np.ndarray, mountain: str
) -> list[list[Stroke]]:
    """Every mountain and valley crease of a piece once."""
    verts = np.zeros(cp.n_vertices, dtype=bool)
    verts[cp.faces[faces].ravel()] = True
    mine = verts[cp.edges[:, 0]] & verts[cp.edges[:, 1]]
    valley = cp.edges[mine & (cp.assignment == "V")]
    mount = cp.edges[mine & (cp.assignment == "M")]
    out = _strokes("SCORE_VALLEY", xy[valley])
    if mountain == "score":
        return [out, _strokes("SCORE_MOUNTAIN", xy[mount])]
    dashes = _perforations(xy[mount[:, 0]], xy[mount[:, 1]])
    return [out, _strokes("PERFORATE", dashes)]


def _scored_labels(
    cp: CreasePattern,
    faces: np.ndarray,
    xy: np.ndarray,
    topo: Topology,
    side_assign: np.ndarray,
    listed: list[PartsEntry],
) -> list[Stroke]:
    """Panel ids, and one fold mark per crease, on the face to its left.

    The panels too small for their id are added to ``listed``.
    """
    quads = xy[cp.faces[faces]]
    letters = fold_letters(cp, faces, topo, side_assign, True)
    found = place_labels(quads, letters, faces, crease_twins(topo, faces))
    listed += parts_entries(faces, found, topo)
    return _strokes("ENGRAVE", chain.from_iterable(found.strokes))


def _panel_strokes(
    cp: CreasePattern,
    faces: np.ndarray,
    place: Placement | FromBack,
    panels: PanelSolids,
    contours: list[Polygon],
    side_assign: np.ndarray | None,
    labels: bool,
    topo: Topology | None,
    listed: list[PartsEntry],
    frame=None,
) -> list[list[Stroke]]:
    """Every panel of a piece cut on its own (its ``contours``, from :func:`cut_contours`),
    with its id and a fold mark on each crease.

    The panels too small for their id are added to ``listed``; ``side_assign`` and
    ``topo`` are needed with ``labels`` only; ``frame``: the panels' :func:`label_frame`,
    if made already.
    """
    cuts = _contours_strokes(contours, "CUT")
    if not labels:
        return [cuts]
    assert side_assign is not None and topo is not None
    quads = placed_quads(place, panels.vertices[faces, 4:, :2])
    letters = placed_letters(place, fold_letters(cp, faces, topo, side_assign, False))
    found = place_labels(quads.reshape(len(faces), 4, 2), letters, faces, None, frame)
    listed += parts_entries(faces, found, topo)
    return [_strokes("ENGRAVE", chain.from_iterable(found.strokes)), cuts]


def cut_contours(
    cp: CreasePattern,
    layout: SheetLayout,
    hinge: Literal["membrane", "scored", "flexure", "none"] = "membrane",
    panels: PanelSolids | None = None,
    cut_panels: bool | None = None,
) -> list[list[Polygon]] | None:
    """The kerf-compensated cut contour of every panel as placed on its sheet, checked: the
    refusals of :func:`sheet_drawings`, which need no drawing.

    Args:
        cp, layout, hinge, panels, cut_panels: as for :func:`sheet_drawings`.

    Returns:
        Per piece of the layout, one polygon (mm, on the sheet) per panel in piece order;
        None where panels are not cut one by one (the pieces are cut whole).

    Raises:
        ValueError: panels cut without ``panels``.
        GeometryError: a panel too thick to keep a back face, or two panel contours that
            run into each other after the kerf offset (the hinge gap is not wider than the
            kerf).
    """
    if not cuts_panels(hinge, cut_panels):
        return None
    if panels is None:
        raise ValueError("cutting panels needs the panel solids (panels=...)")
    bad = np.flatnonzero(degenerate_panels(panels))
    if len(bad):
        raise GeometryError(
            "fabrication.thickness",
            f"{len(bad)} panels (first: {int(bad[0])}) are too thick for their taper: the "
            "back face vanishes",  # which thickness works takes the trim: made.py says
            span=face_span(cp, bad),
        )
    out = []
    for faces, place in zip(layout.pieces, layout.placements, strict=True):
        placed = FromBack(place, layout.sheet_size[0]) if hinge == "membrane" else place
        # FromBack orients after its mirror: the same rings as oriented before and after
        backs = _kerf_backs(panels.vertices[faces, 4:, :2], layout.kerf, hinge != "membrane")
        contours = list(placed.apply_polygons(backs))
        _refuse_touching(cp, contours, faces, layout.kerf)
        out.append(contours)
    return out


#: Panels a thread offsets at least (GEOS's buffer runs without the interpreter lock; below
#: some thousands a thread's start and the split cost more than they save).
_OFFSET_BLOCK = 2000


def _kerf_backs(rings: np.ndarray, kerf: float, oriented: bool) -> np.ndarray:
    """:func:`~fabgen.fabrication.layout.kerf_offsets` of ``rings`` ``(k, m, 2)``, blocks of
    panels in the sweep's threads: each polygon is offset on its own, so the same polygons
    (and the same error, of the first block in order that has one)."""
    threads = min(sweep_threads(), len(rings) // _OFFSET_BLOCK)
    if threads <= 1:
        return kerf_offsets(rings, kerf, oriented)
    bounds = np.linspace(0, len(rings), threads + 1).astype(int)
    # no part stops early on another's failure: the error raised is the first block's
    done = run_parts(
        lambda lo_hi, stop: kerf_offsets(rings[lo_hi[0] : lo_hi[1]], kerf, oriented),
        list(zip(bounds[:-1], bounds[1:], strict=True)),
    )
    return np.concatenate(done)


def _refuse_touching(
    cp: CreasePattern, contours: list[Polygon], faces: np.ndarray, kerf: float
) -> None:
    """Refuse panel contours of one piece that run into each other (hinge gap <= kerf)."""
    arr = np.array(contours, dtype=object)
    i, j = shapely.STRtree(arr).query(arr)  # boxes that meet; each pair once, then exactly
    keep = i < j
    i, j = i[keep], j[keep]
    shapely.prepare(arr)
    try:
        hit = shapely.intersects(arr[i], arr[j])
    finally:
        shapely.destroy_prepared(arr)
    if np.any(hit):
        a, b = int(faces[i[hit][0]]), int(faces[j[hit][0]])
        raise GeometryError(
            "fabrication.hinge_gap",
            f"the cut contours of panels {a} and {b} run into each other: with panels cut one "
            f"by one the hinge gap must be wider than the kerf ({kerf:g} mm)",
            span=face_span(cp, [a, b]),
        )


def _parts_list(
    entries: list[PartsEntry], layout: SheetLayout, sheet: int, from_back: bool = False
) -> list[Stroke]:
    """The parts list of one sheet in a free corner of it (no entries: nothing);
    ``from_back``: the sheet is drawn seen from the back (membrane boards).

    Raises:
        LayoutError: no room for it on the sheet
            (:func:`~fabgen.export.sheet_layout.laser_layout` leaves room).
    """
    lines = parts_list_lines(entries)
    if not lines:
        return []
    near = np.mean([e.point for e in entries], axis=0)  # beside the panels it names
    corner, n_cols = list_spot(lines, layout, sheet, near, from_back)
    if corner is None:
        raise LayoutError(
            "fabrication.sheet",
            f"sheet {sheet + 1} has no room for the parts list of the {len(entries)} panels "
            "too small for their ids; use a larger sheet (or lay the sheets out with "
            "fabgen.export.sheet_layout.laser_layout, which keeps room for it)",
        )
    return _strokes("ENGRAVE", parts_list_strokes(lines, corner, n_cols))
