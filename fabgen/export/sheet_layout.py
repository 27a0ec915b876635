"""The laser sheets laid out with room for the parts list of each.

A panel too small for its id at a legible height carries a ring instead, and its id goes
into its sheet's parts list (:mod:`fabgen.export.parts_list`), engraved in a free corner of
the sheet. :func:`laser_layout` lays the pieces out so that every list finds one;
:func:`list_spot` finds it on a sheet.
"""

from __future__ import annotations

from typing import Literal

import numpy as np

from fabgen.export.labels import ids_fit
from fabgen.export.parts_list import (
    PartsEntry,
    free_spot,
    most_columns,
    parts_list_lines,
    parts_list_size,
)
from fabgen.export.sheet_panels import FromBack, cuts_panels, listed_entries, placed_quads
from fabgen.fabrication.layout import (
    LayoutError,
    Placement,
    SheetLayout,
    kerf_offset,
    layout_sheets,
)
from fabgen.fabrication.panels import PanelSolids
from fabgen.gc_pause import gc_paused
from fabgen.geometry.mesh import CreasePattern, topology

__all__ = ["laser_layout", "list_spot"]

#: The placement that leaves crease-pattern coordinates as they are.
_IDENTITY = Placement(0, 0, 0.0, np.zeros(2))


def list_spot(
    lines: list[str],
    layout: SheetLayout,
    sheet: int,
    near: np.ndarray | None = None,
    from_back: bool = False,
) -> tuple[np.ndarray | None, int]:
    """Where the list of ``lines`` goes on ``sheet``: its lower-left corner (None: nowhere)
    and its number of columns, the fewest that find room, nearest ``near`` ``(2,) mm``
    (the pieces mirrored where the sheet is drawn ``from_back``)."""
    width = layout.sheet_size[0]
    places = [layout.placements[k] for k in layout.on_sheet(sheet)]
    obstacles = [
        (FromBack(p, width) if from_back else p).apply_polygon(
            kerf_offset(layout.outlines[p.piece], layout.kerf)
        )
        for p in places
    ]
    for n in range(1, most_columns(lines, layout.sheet_size[0] - 2 * layout.margin) + 1):
        size = parts_list_size(lines, n)
        spot = free_spot(size, obstacles, layout.sheet_size, layout.margin, layout.spacing, near)
        if spot is not None:
            return spot, n
    return None, 1


def _listed(
    cp: CreasePattern,
    layout: SheetLayout,
    hinge: str,
    panels: PanelSolids | None,
    cut_panels: bool,
    big: float,
) -> dict[int, list[PartsEntry]]:
    """The parts-list entries of each piece of ``layout``, all at ``(big, big)`` mm.

    Raises:
        ValueError: ``cut_panels`` without ``panels``.
    """
    topo = topology(cp.faces, cp.n_vertices)
    lines: dict[int, list[PartsEntry]] = {}
    if cut_panels and panels is None:
        raise ValueError("cutting panels needs the panel solids (panels=...)")
    # which ids fit does not hang on the marks: only that is worked out here
    back = FromBack(_IDENTITY, 0.0) if hinge == "membrane" else _IDENTITY
    for k, faces in enumerate(layout.pieces):
        if cut_panels:  # as drawn: membrane boards are seen from the back
            quads = placed_quads(back, panels.vertices[faces, 4:, :2])
        else:
            quads = cp.vertices_2d[cp.faces[faces]]
        fits = ids_fit(quads, faces)
        at = np.full((len(faces), 2), big)
        lines[k] = listed_entries(faces, fits, at, topo)
    return lines


def laser_layout(
    cp: CreasePattern,
    sheet: tuple[float, float] | list[float],
    kerf: float,
    hinge: Literal["membrane", "scored", "flexure", "none"] = "membrane",
    labels: bool = True,
    panels: PanelSolids | None = None,
    cut_panels: bool | None = None,
) -> SheetLayout:
    """:func:`~fabgen.fabrication.layout.layout_sheets` with room for every parts list.

    Which panels are too small for their ids does not depend on where the layout puts
    them: the lists are made for the crease pattern as it is, with the longest coordinates
    a sheet can have. Where one does not fit beside the pieces of its sheet, the sheets are
    laid out again with a band along their top kept free for the longest list that did not,
    else for the whole design's.

    Args:
        cp: the crease pattern.
        sheet: ``(width, height)`` mm.
        kerf: mm.
        hinge, labels, panels, cut_panels: as for
            :func:`~fabgen.export.sheet_drawing.sheet_drawings` (the same values:
            they say which panels carry labels).

    Raises:
        LayoutError: as ``layout_sheets``, or no room for a list even so.
        ValueError: ``cut_panels`` without ``panels``.
    """
    with gc_paused():  # many small objects, no cycles: no scan of the whole heap
        return _laser_layout(cp, sheet, kerf, hinge, labels, panels, cut_panels)


def _laser_layout(
    cp: CreasePattern,
    sheet: tuple[float, float] | list[float],
    kerf: float,
    hinge: str,
    labels: bool,
    panels: PanelSolids | None,
    cut_panels: bool | None,
) -> SheetLayout:
    """:func:`laser_layout`, its arguments all given."""
    layout = layout_sheets(cp, sheet, kerf=kerf)
    if not labels:
        return layout
    cut_panels = cuts_panels(hinge, cut_panels)
    from_back = hinge == "membrane" and cut_panels
    big = float(10 ** len(str(int(max(sheet)))) - 1)  # the widest coordinate
    lines = _listed(cp, layout, hinge, panels, cut_panels, big)

    width = float(sheet[0]) - 2 * layout.margin

    def band(entries: list[PartsEntry]) -> float:
        """mm: the height of the list of ``entries`` in as many columns as the sheet takes."""
        text = parts_list_lines(entries)
        return float(parts_list_size(text, most_columns(text, width))[1]) if text else 0.0

    def misfits(lay: SheetLayout) -> list[float]:
        """The bands of the sheets whose lists find no room."""
        out = []
        for s in range(lay.n_sheets):
            mine = [e for k in lay.on_sheet(s) for e in lines[k]]
            if mine and list_spot(parts_list_lines(mine), lay, s, None, from_back)[0] is None:
                out.append(band(mine))
        return out

    missing = misfits(layout)
    if not missing:
        return layout
    # the band of the longest list that found no room, else that of the whole design's
    every = [e for k in sorted(lines) for e in lines[k]]
    for reserve in (max(missing), band(every)):
        try:
            layout = layout_sheets(cp, sheet, kerf=kerf, reserve=reserve)
        except LayoutError:
            continue
        if not misfits(layout):
            return layout
    raise LayoutError(
        "fabrication.sheet",
        f"the parts list of the {len(every)} panels too small for their ids does not fit "
        f"on a {sheet[0]:g} x {sheet[1]:g} mm sheet beside the pieces; use a larger sheet, "
        "wider panels, or fabrication.labels: false (no ids engraved)",
    )
