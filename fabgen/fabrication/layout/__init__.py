"""Where the parts go: pieces on laser sheets, and separate printed parts on the plate.

The crease pattern's pieces (:mod:`~fabgen.fabrication.layout.pieces`) are turned and packed
onto laser sheets (:func:`~fabgen.fabrication.layout.sheets.layout_sheets`, the result a
:class:`~fabgen.fabrication.layout.placement.SheetLayout`), a band along the top of every
sheet kept free for the parts list on request; a piece that overlaps itself in the plane
(:mod:`~fabgen.fabrication.layout.overlap`) or is larger than the sheet is refused with a
:class:`~fabgen.fabrication.layout.placement.LayoutError` that says what would work. Printed
parts are spread a print gap apart (:func:`~fabgen.fabrication.layout.spread.spread_apart`).

Numpy and shapely only. This package re-exports the public names of its modules.
"""

from __future__ import annotations

from fabgen.fabrication.layout.overlap import OVERLAP_AREA_TOL, SelfOverlap, self_overlap
from fabgen.fabrication.layout.pieces import find_pieces, piece_columns, piece_outline
from fabgen.fabrication.layout.placement import (
    DEFAULT_MARGIN,
    DEFAULT_SPACING,
    MITRE_LIMIT,
    LayoutError,
    Placement,
    SheetLayout,
    kerf_offset,
    kerf_offsets,
)
from fabgen.fabrication.layout.sheets import layout_sheets
from fabgen.fabrication.layout.spread import spread_apart

__all__ = [
    "DEFAULT_MARGIN",
    "DEFAULT_SPACING",
    "MITRE_LIMIT",
    "OVERLAP_AREA_TOL",
    "LayoutError",
    "Placement",
    "SheetLayout",
    "SelfOverlap",
    "find_pieces",
    "kerf_offset",
    "kerf_offsets",
    "layout_sheets",
    "piece_columns",
    "piece_outline",
    "self_overlap",
    "spread_apart",
]
