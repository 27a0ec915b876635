"""Where the pieces went: a :class:`SheetLayout` of :class:`Placement` s, and its refusal.

The layout's result, as the laser writers read it (which piece, on which sheet, turned and
moved how), the :class:`LayoutError` a layout that cannot be made raises, the default
margin and spacing, and the kerf-compensated contour of a part (:func:`kerf_offset`), whose
mitre limit bounds how far a contour moves.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import shapely
from shapely.geometry import Polygon
from shapely.geometry.polygon import orient

from fabgen.geometry.errors import GeometryError
from fabgen.geometry.mesh import CreasePattern
from fabgen.geometry.unique import sorted_unique

__all__ = [
    "DEFAULT_MARGIN",
    "DEFAULT_SPACING",
    "MITRE_LIMIT",
    "LayoutError",
    "Placement",
    "SheetLayout",
    "kerf_offset",
    "kerf_offsets",
]

#: mm between the sheet edge and any kerf-compensated contour.
DEFAULT_MARGIN = 5.0
#: mm between the bounding rectangles of two pieces' kerf-compensated contours.
DEFAULT_SPACING = 5.0
#: Mitre limit of kerf offsets (ratio of the mitre length to the offset, GEOS convention):
#: sharper corners are bevelled there, so no contour moves further than this times kerf/2.
MITRE_LIMIT = 5.0


class LayoutError(GeometryError):
    """A crease pattern that cannot be laid out on the configured sheets.

    Attributes:
        pieces_needed: for a self-overlapping piece, how many pieces a split along rulings
            needs (None for other refusals).
    """

    def __init__(
        self,
        key: str,
        message: str,
        pieces_needed: int | None = None,
        span: tuple[int, int] | None = None,
    ) -> None:
        super().__init__(key, message, span=span)
        self.pieces_needed = pieces_needed


@dataclass(frozen=True)
class Placement:
    """Where one piece goes: ``x_sheet = R(angle) @ x_cp + offset``, in mm.

    Attributes:
        piece: index into :attr:`SheetLayout.pieces`.
        sheet: laser sheet, 0-based (file ``_sheet_01`` is sheet 0).
        angle: rad, counter-clockwise rotation; never a reflection.
        offset: ``(2,) float, mm``.
    """

    piece: int
    sheet: int
    angle: float
    offset: np.ndarray

    @property
    def matrix(self) -> np.ndarray:
        """``(2, 2)`` rotation."""
        c, s = np.cos(self.angle), np.sin(self.angle)
        return np.array([[c, -s], [s, c]])

    def apply(self, xy: np.ndarray) -> np.ndarray:
        """Crease-pattern points ``(..., 2) mm`` -> sheet points ``(..., 2) mm``."""
        return np.asarray(xy, dtype=float) @ self.matrix.T + self.offset

    def apply_polygon(self, poly: Polygon) -> Polygon:
        """A shapely polygon moved onto the sheet."""
        return shapely.transform(poly, self.apply)

    def apply_polygons(self, polys: np.ndarray) -> np.ndarray:
        """:meth:`apply_polygon` of every polygon of ``polys`` ``(k,) object``, in one go."""
        return shapely.transform(polys, self.apply)


@dataclass(frozen=True)
class SheetLayout:
    """Pieces of a crease pattern placed on laser sheets.

    Attributes:
        pieces: face ids of each piece, ``(k_i,) int``.
        outlines: each piece's outline in crease-pattern coordinates (mm), exterior
            counter-clockwise, holes clockwise; not kerf-compensated.
        placements: one per piece, in piece order.
        sheet_size: ``(width, height)`` mm of one laser sheet.
        margin: mm kept free along the sheet edges.
        spacing: mm between pieces' bounding rectangles.
        kerf: mm, the kerf the layout left room for.
    """

    pieces: list[np.ndarray]
    outlines: list[Polygon]
    placements: list[Placement]
    sheet_size: tuple[float, float]
    margin: float
    spacing: float
    kerf: float

    @property
    def n_sheets(self) -> int:
        return 1 + max(p.sheet for p in self.placements) if self.placements else 0

    def on_sheet(self, sheet: int) -> list[int]:
        """Piece ids on laser sheet ``sheet`` (0-based)."""
        return [p.piece for p in self.placements if p.sheet == sheet]

    def vertex_positions(self, cp: CreasePattern) -> tuple[np.ndarray, np.ndarray]:
        """Every vertex on its laser sheet.

        Returns:
            ``xy`` ``(n, 2) float, mm`` (NaN for vertices of no face) and ``sheet``
            ``(n,) int`` (-1 for those).
        """
        xy = np.full((cp.n_vertices, 2), np.nan)
        sheet = np.full(cp.n_vertices, -1)
        for faces, place in zip(self.pieces, self.placements, strict=True):
            ids = sorted_unique(cp.faces[faces])
            xy[ids] = place.apply(cp.vertices_2d[ids])
            sheet[ids] = place.sheet
        return xy, sheet


def kerf_offset(poly: Polygon, kerf: float) -> Polygon:
    """The laser path around a part: its outline moved outwards by ``kerf / 2``.

    The exterior grows and holes shrink (the beam runs in the waste on both), with mitre
    joins so that corners stay sharp (bevelled beyond :data:`MITRE_LIMIT`).

    Args:
        poly: the part as designed, mm.
        kerf: mm, the width the beam burns away.

    Returns:
        The offset polygon, exterior counter-clockwise, holes clockwise.
    """
    if kerf <= 0:
        return orient(poly, 1.0)
    out = poly.buffer(kerf / 2, join_style="mitre", mitre_limit=MITRE_LIMIT)
    if not isinstance(out, Polygon):  # pragma: no cover - a valid polygon grows into one
        raise ValueError("the kerf offset of a contour split into several parts")
    return orient(out, 1.0)


def kerf_offsets(rings: np.ndarray, kerf: float, oriented: bool = True) -> np.ndarray:
    """:func:`kerf_offset` of many simple polygons at once (the same polygons).

    Args:
        rings: ``(k, m, 2) mm``, each polygon's corners (its ring, not closed).
        kerf: mm.
        oriented: turn them counter-clockwise (else as GEOS gives them, for a caller
            that orients them after a mirror: orienting twice reverses twice).

    Returns:
        ``(k,) object``: shapely polygons.
    """
    polys = shapely.polygons(np.asarray(rings, dtype=float))
    if kerf > 0:
        polys = shapely.buffer(polys, kerf / 2, join_style="mitre", mitre_limit=MITRE_LIMIT)
        if np.any(shapely.get_type_id(polys) != shapely.GeometryType.POLYGON):
            raise ValueError("the kerf offset of a contour split into several parts")
    return shapely.orient_polygons(polys) if oriented else polys
