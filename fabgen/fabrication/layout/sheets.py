"""Laser-sheet layout: the crease pattern's pieces placed on sheets of the laser bed.

A *piece* is one connected sheet of the crease pattern (``cp.face_sheet``): it is cut out
as one part. Pieces are turned (never mirrored: the front of the pattern stays up) to their
tightest bounding rectangle and packed in shelves onto as many laser sheets as they need,
inside a margin and apart by a spacing, both measured from the kerf-compensated contour.

Two designs are refused with a :class:`LayoutError` that says what would work: a piece
larger than the sheet, and a piece whose development overlaps itself in the plane (a long or
tightly wound curve develops into a spiral whose turns lie on top of each other,
docs/geometry.md §5.3). For the second, the number of pieces it needs is found by a
greedy split along the rulings (the quad columns across the curve); the split itself is
not made.

Numpy and shapely only; the writers read :class:`SheetLayout`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import shapely
from shapely.geometry import Polygon

from fabgen.fabrication.layout.overlap import SelfOverlap, self_overlap
from fabgen.fabrication.layout.pieces import find_pieces, piece_columns, piece_outline
from fabgen.fabrication.layout.placement import (
    DEFAULT_MARGIN,
    DEFAULT_SPACING,
    MITRE_LIMIT,
    LayoutError,
    Placement,
    SheetLayout,
)
from fabgen.geometry.locate import face_span
from fabgen.geometry.mesh import CreasePattern
from fabgen.geometry.unique import sorted_unique

__all__ = ["layout_sheets"]


@dataclass(frozen=True)
class _Orientation:
    angle: float
    lo: np.ndarray  # (2,) rotated bounding box corner, raw contour
    size: np.ndarray  # (2,) padded size: bounding box + 2 * clearance


def _orientations(hull: np.ndarray, clearance: float) -> list[_Orientation]:
    """Candidate turns of a piece: its tightest rectangle, principal axis, as is; +90 deg."""
    base = [0.0]
    rect = np.asarray(shapely.oriented_envelope(Polygon(hull)).exterior.coords)
    if len(rect) >= 3:
        d = rect[1] - rect[0]
        base.append(-float(np.arctan2(d[1], d[0])))
    c = hull - hull.mean(axis=0)
    _, vec = np.linalg.eigh(c.T @ c)
    base.append(-float(np.arctan2(vec[1, -1], vec[0, -1])))
    out = []
    for b in base:
        for quarter in range(2):
            # a half turn changes no bounding box: keep the angle within +-90 degrees
            ang = float(np.pi / 2 - np.remainder(np.pi / 2 - b - quarter * np.pi / 2, np.pi))
            rot = np.array([[np.cos(ang), -np.sin(ang)], [np.sin(ang), np.cos(ang)]])
            p = hull @ rot.T
            lo, hi = p.min(axis=0), p.max(axis=0)
            out.append(_Orientation(ang, lo, hi - lo + 2 * clearance))
    return out


def _split_for_size(
    cp: CreasePattern, faces: np.ndarray, usable: np.ndarray, clearance: float
) -> int:
    """Pieces a greedy split along rulings needs for every run to fit ``usable`` (0: never)."""
    cols = piece_columns(cp, faces)
    pts_by_col = [
        cp.vertices_2d[sorted_unique(cp.faces[faces[cols == c]])] for c in range(cols.max() + 1)
    ]

    def fits(pts: np.ndarray) -> bool:
        hull = np.asarray(shapely.convex_hull(shapely.multipoints(pts)).exterior.coords)
        return any(np.all(o.size <= usable) for o in _orientations(hull, clearance))

    count, run = 1, [pts_by_col[0]]
    if not fits(run[0]):
        return 0
    for pts in pts_by_col[1:]:
        if fits(np.vstack(run + [pts])):
            run.append(pts)
        elif fits(pts):
            count, run = count + 1, [pts]
        else:
            return 0
    return count


def layout_sheets(
    cp: CreasePattern,
    sheet: tuple[float, float] | list[float],
    kerf: float = 0.15,
    margin: float = DEFAULT_MARGIN,
    spacing: float = DEFAULT_SPACING,
    reserve: float = 0.0,
) -> SheetLayout:
    """Place every piece of a crease pattern on laser sheets.

    Each piece is turned to one of a few candidate angles (its tightest bounding rectangle,
    its principal axis, as it is, each also turned by 90 degrees) and packed in shelves:
    tallest pieces first, each into the first shelf of the first sheet it fits, else onto a
    new shelf, else onto a new sheet. Room is left for the kerf offset (up to
    ``MITRE_LIMIT * kerf / 2`` at sharp corners).

    Args:
        cp: the crease pattern; ``vertices_2d`` ``(n, 2) mm``, faces counter-clockwise.
        sheet: ``(width, height)`` mm of the laser bed.
        kerf: mm.
        margin: mm free along the sheet edges.
        spacing: mm between pieces.
        reserve: mm kept free along the top of every sheet (inside the margin, and
            ``spacing`` from the pieces), e.g. for an engraved parts list.

    Returns:
        The layout.

    Raises:
        LayoutError: a piece overlaps itself in the plane (``key == "curve"``; the message
            and ``pieces_needed`` say how many pieces a split along rulings needs), or a
            piece is larger than the sheet at every rotation (``key == "fabrication.sheet"``).
    """
    size = np.asarray(sheet, dtype=float)
    usable = size - 2 * margin
    if reserve > 0 and size.shape == (2,):
        usable = usable - [0.0, reserve + spacing]
    if size.shape != (2,) or np.any(usable <= 0):
        raise LayoutError(
            "fabrication.sheet",
            f"a {_dims(size)} mm sheet leaves no room inside {margin:g} mm margins"
            f"{_reserved(reserve)}",
        )
    pieces = find_pieces(cp)
    for faces in pieces:
        found = self_overlap(cp, faces)
        if found.overlaps:
            raise _overlap_error(cp, faces, found, len(pieces))
    clearance = MITRE_LIMIT * kerf / 2
    outlines = [piece_outline(cp, f) for f in pieces]
    options = []
    for k, poly in enumerate(outlines):
        hull = np.asarray(poly.convex_hull.exterior.coords)
        cands = [o for o in _orientations(hull, clearance) if np.all(o.size <= usable)]
        if not cands:
            raise _size_error(cp, k, pieces, hull, size, usable, margin, clearance, reserve)
        options.append(cands)
    placements = _pack(options, usable, margin, spacing, clearance)
    return SheetLayout(
        pieces, outlines, placements, (float(size[0]), float(size[1])), margin, spacing, kerf
    )


def _pack(
    options: list[list[_Orientation]],
    usable: np.ndarray,
    margin: float,
    spacing: float,
    clearance: float,
) -> list[Placement]:
    """Shelf packing of padded bounding rectangles; returns placements in piece order."""
    order = sorted(
        range(len(options)),
        key=lambda k: (-min(float(o.size[1]) for o in options[k]), k),
    )
    # per sheet: list of shelves [y, height, x_cursor]; and the y where the next shelf starts
    sheets: list[list[list[float]]] = []
    tops: list[float] = []
    placed: dict[int, Placement] = {}

    def put(k: int, o: _Orientation, s: int, x: float, y: float) -> None:
        corner = np.array([x, y]) + margin + clearance
        placed[k] = Placement(k, s, o.angle, corner - o.lo)

    for k in order:
        by_width = sorted(options[k], key=lambda o: (float(o.size[0]), float(o.size[1])))
        by_height = sorted(options[k], key=lambda o: (float(o.size[1]), float(o.size[0])))
        done = False
        for s, shelves in enumerate(sheets):
            for shelf in shelves:
                y, height, x = shelf
                gap = spacing if x > 0 else 0.0
                for o in by_width:
                    if o.size[1] <= height and x + gap + o.size[0] <= usable[0]:
                        put(k, o, s, x + gap, y)
                        shelf[2] = x + gap + float(o.size[0])
                        done = True
                        break
                if done:
                    break
            if done:
                break
            for o in by_height:
                y = tops[s] + (spacing if shelves else 0.0)
                if y + o.size[1] <= usable[1]:
                    put(k, o, s, 0.0, y)
                    shelves.append([y, float(o.size[1]), float(o.size[0])])
                    tops[s] = y + float(o.size[1])
                    done = True
                    break
            if done:
                break
        if not done:
            o = by_height[0]
            put(k, o, len(sheets), 0.0, 0.0)
            sheets.append([[0.0, float(o.size[1]), float(o.size[0])]])
            tops.append(float(o.size[1]))
    return [placed[k] for k in range(len(options))]


def _reserved(reserve: float) -> str:
    return f" and {reserve:.0f} mm for the parts list" if reserve > 0 else ""


def _dims(v: np.ndarray) -> str:
    return f"{v[0]:.1f} x {v[1]:.1f}"


def _overlap_error(
    cp: CreasePattern, faces: np.ndarray, found: SelfOverlap, n_pieces: int
) -> LayoutError:
    a, b = (int(x) for x in found.pairs[np.argmax(found.area)])
    where = "the crease pattern"
    if n_pieces > 1:
        where = f"sheet {int(cp.face_sheet[faces[0]])} of the crease pattern"
    text = (
        f"{where} overlaps itself in the plane: {len(found.pairs)} pairs of panels lie on "
        f"top of each other (panels {a} and {b} share {found.area.max():.1f} mm^2), so it "
        "cannot be cut from one sheet; the curve develops into a spiral whose turns cover "
        "each other. "
    )
    if found.pieces_needed > 1:
        text += (
            f"Split along rulings it needs {found.pieces_needed} pieces that do not overlap "
            f"(new pieces at panel columns {', '.join(str(c) for c in found.cuts)}): "
            f"make it from {found.pieces_needed} shorter curves split there"
        )
    else:  # fewer turns or a larger radius would be guesses: nothing here builds them
        text += "A split along rulings does not help: two panels of one column overlap"
    # the two panels that share the most: one place on the curve over another
    return LayoutError("curve", text, found.pieces_needed, span=face_span(cp, [a, b]))


def _size_error(
    cp: CreasePattern,
    k: int,
    pieces: list[np.ndarray],
    hull: np.ndarray,
    size: np.ndarray,
    usable: np.ndarray,
    margin: float,
    clearance: float,
    reserve: float = 0.0,
) -> LayoutError:
    best = min(_orientations(hull, clearance), key=lambda o: float(np.prod(o.size)))
    dims = np.sort(best.size)[::-1]
    need = dims + 2 * margin + [0.0, float(size[1] - 2 * margin - usable[1])]  # and the band
    name = f"piece {k + 1} of {len(pieces)}" if len(pieces) > 1 else "the crease pattern"
    text = (
        f"{name} measures {_dims(dims)} mm at its tightest rotation and does not fit the "
        f"{size[0]:g} x {size[1]:g} mm sheet ({_dims(usable)} mm inside {margin:g} mm "
        f"margins{_reserved(reserve)}) at any rotation; fabrication.sheet needs at least "
        f"[{np.ceil(need[0]):g}, {np.ceil(need[1]):g}]"
    )
    split = _split_for_size(cp, pieces[k], usable, clearance)
    if split > 1:
        text += f", or a shorter curve (split along rulings it would take {split} pieces)"
    return LayoutError("fabrication.sheet", text, span=face_span(cp, pieces[k]))
