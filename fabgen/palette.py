"""The colours of every output: one palette for the pictures, the report page and the CAD files.

Each sheet of the crease pattern has one front colour, cycled by sheet index: the PNG and GIF
pictures, the report's 3D view and legend (``report.html``), the STEP, 3MF and glTF files all
take it from here. The palette has no reds, so that the red input curve stands out. The back
of a sheet is its front colour mixed with warm paper (:func:`back_tint`). Flexure strips are
one dark grey; colliding panels are magenta in the report's view.

Colours are 8-bit sRGB (``0 .. 255``) unless a name says otherwise; :data:`PALETTE` and
:data:`FLEXURE_COLOR` are the same colours as unit floats (``[0, 1]``), as the CAD writers
take them. Numpy only: fabrication and export modules alike import this leaf.
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "BACKGROUND",
    "BACK_MIX",
    "BACK_SHARE",
    "COLLISION_COLOR",
    "CURVE_COLOR",
    "FLEXURE_COLOR",
    "PALETTE",
    "PALETTE_RGB8",
    "back_tint",
    "css_hex",
    "sheet_colors",
    "sheet_colors_rgb8",
]

#: Front colour of the faces of each sheet, 8-bit sRGB, cycled by sheet index (no reds, so
#: the curve stands out).
PALETTE_RGB8: tuple[tuple[int, int, int], ...] = (
    (72, 132, 196),
    (92, 168, 112),
    (226, 168, 60),
    (150, 112, 190),
    (60, 160, 170),
    (140, 140, 140),
)
#: ``(6, 3) float``: :data:`PALETTE_RGB8` as sRGB in ``[0, 1]`` (STEP, 3MF and glTF colours).
PALETTE: np.ndarray = np.array(PALETTE_RGB8, dtype=float) / 255
PALETTE.flags.writeable = False
#: Colour of the flexure strips, sRGB in ``[0, 1]``.
FLEXURE_COLOR: np.ndarray = np.array([0.25, 0.25, 0.25])
FLEXURE_COLOR.flags.writeable = False
#: The back of a sheet: its front colour mixed with this warm paper, by :data:`BACK_SHARE`.
BACK_MIX: tuple[int, int, int] = (255, 238, 205)
#: Share of :data:`BACK_MIX` in the back colour.
BACK_SHARE = 0.55
#: Colour of the input curve.
CURVE_COLOR: tuple[int, int, int] = (215, 25, 28)
#: Colour of the panels that collide (the report's view).
COLLISION_COLOR: tuple[int, int, int] = (224, 64, 200)
#: Background of the pictures and of the report's view.
BACKGROUND: tuple[int, int, int] = (247, 247, 244)


def sheet_colors(face_sheet: np.ndarray) -> np.ndarray:
    """``(f, 3) float`` sRGB in ``[0, 1]``: the :data:`PALETTE` colour of each face's sheet.

    Args:
        face_sheet: ``(f,) int``: the sheet index of each face.
    """
    return PALETTE[np.asarray(face_sheet, dtype=int) % len(PALETTE)]


def sheet_colors_rgb8(face_sheet: np.ndarray) -> np.ndarray:
    """``(f, 3) uint8``: the :data:`PALETTE_RGB8` colour of each face's sheet.

    Args:
        face_sheet: ``(f,) int``: the sheet index of each face.
    """
    palette = np.array(PALETTE_RGB8, dtype=np.uint8)
    return palette[np.asarray(face_sheet, dtype=int) % len(palette)]


def back_tint(colors: np.ndarray) -> np.ndarray:
    """The colour of the back of the sheet for front colours ``(..., 3)``, ``(..., 3) float``."""
    return (1 - BACK_SHARE) * np.asarray(colors, dtype=float) + BACK_SHARE * np.array(
        BACK_MIX, dtype=float
    )


def css_hex(color: tuple[int, ...] | np.ndarray) -> str:
    """``#rrggbb`` of an 8-bit colour (components rounded half to even)."""
    return "#" + "".join(f"{round(float(v)):02x}" for v in color)
