"""STEP files of the panels: the designed folded state and the flat state, as assemblies.

Each file of :func:`step_assembly_files` is an AP214 assembly with one named
(``panel_<FOLD face id>``), coloured solid per panel, written as text directly by
:func:`fabgen.export.step_text.write_hexahedra_step` (every panel is a hexahedron with planar
faces: no CAD kernel needed, about ten times faster than going through an OCCT document).
The bytes are deterministic: the header's time stamp is fixed.
"""

from __future__ import annotations

from collections.abc import Sequence
from os import PathLike
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from fabgen.export.step_text import STEP_TIMESTAMP, write_hexahedra_step
from fabgen.palette import FLEXURE_COLOR

if TYPE_CHECKING:  # pragma: no cover
    from fabgen.fabrication.solids import FlexureStrips

__all__ = ["STEP_TIMESTAMP", "step_assembly_files"]


def step_assembly_files(
    directory: str | PathLike[str],
    name: str,
    designed: np.ndarray,
    flat: np.ndarray,
    names: Sequence[str],
    colors: np.ndarray | None = None,
    strips: FlexureStrips | None = None,
) -> list[Path]:
    """Write ``<name>.step`` (designed folded state) and ``<name>_flat.step`` (flat state).

    Args:
        directory: an existing folder.
        name: the file stem, also the assemblies' names.
        designed: ``(f, 8, 3) float, mm``: panels in the designed state
            (``place_panels(...)[0]``).
        flat: ``(f, 8, 3) float, mm``: panels in the crease pattern (``PanelSolids.vertices``).
        names: ``f`` part names, e.g. ``panel_names(range(f))``.
        colors: ``(f, 3)`` RGB in ``[0, 1]`` (e.g.
            ``fabgen.palette.sheet_colors(cp.face_sheet)``), or None.
        strips: for ``hinge: flexure``, the strips, added to the flat file as parts
            ``flexure_<edge id>`` coloured ``FLEXURE_COLOR`` (they overlap the panels' front
            layer: one printed body).

    Returns:
        The two paths, designed first.

    Raises:
        ValueError: the shapes do not fit, or a face is not planar.
    """
    directory = Path(directory)
    out = [directory / f"{name}.step", directory / f"{name}_flat.step"]
    write_hexahedra_step(out[0], name, designed, names, colors)
    flat_names = list(names)
    flat_colors = None if colors is None else np.asarray(colors, dtype=float)[:, :3]
    if strips is not None and len(strips.vertices):
        flat = np.concatenate([flat, strips.vertices])
        flat_names += strips.names
        if flat_colors is not None:
            strip_colors = np.broadcast_to(FLEXURE_COLOR, (len(strips.vertices), 3))
            flat_colors = np.concatenate([flat_colors, strip_colors])
    write_hexahedra_step(out[1], f"{name}_flat", flat, flat_names, flat_colors)
    return out
