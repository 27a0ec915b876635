"""1:1 SVG preview of a laser sheet: the DXF's content, in its layer colours, to check by eye.

One user unit is one millimetre; the sheet's y axis (up, as in the DXF) is flipped to SVG's
(down), so nothing is mirrored. Each layer is a ``<g id="LAYER">`` with its stroke style;
contours are ``<polygon>``, scores and dashes ``<line>``, engraved strokes ``<polyline>``.
The sheet's edge is drawn as a thin grey frame in ``<g id="sheet-edge">``: it is not a laser
path, delete it before sending this file to a laser (the DXF is the file for the laser).
"""

from __future__ import annotations

from xml.sax.saxutils import escape

import numpy as np

from fabgen.export.dxf import LAYER_RGB, LAYERS, SheetDrawing

__all__ = ["LAYER_WIDTHS", "sheet_svg"]

#: Stroke width of each layer in the preview, mm.
LAYER_WIDTHS: dict[str, float] = {
    "CUT": 0.25,
    "SCORE_VALLEY": 0.2,
    "SCORE_MOUNTAIN": 0.2,
    "PERFORATE": 0.3,
    "ENGRAVE": 0.12,
    "MEMBRANE": 0.25,
}
_DECIMALS = 4


def _fmt(value: float) -> str:
    s = f"{float(value):.{_DECIMALS}f}".rstrip("0").rstrip(".")
    return "0" if s in ("-0", "") else s


def _points(p: np.ndarray) -> str:
    return " ".join(f"{_fmt(x)},{_fmt(y)}" for x, y in p)


def sheet_svg(drawing: SheetDrawing) -> str:
    """The SVG document of one sheet.

    Args:
        drawing: a sheet from :func:`fabgen.export.dxf.sheet_drawings`; points ``(k, 2) mm``
            with the origin at the sheet's lower-left corner.

    Returns:
        The document (UTF-8 XML declaration included), ending in a newline.
    """
    w, h = drawing.size
    out = [
        '<?xml version="1.0" encoding="UTF-8"?>',
        f'<svg xmlns="http://www.w3.org/2000/svg" width="{_fmt(w)}mm" height="{_fmt(h)}mm" '
        f'viewBox="0 0 {_fmt(w)} {_fmt(h)}">',
        f"<title>{escape(drawing.stem)}</title>",
        '<g id="sheet-edge" fill="none" stroke="#b0b0b0" stroke-width="0.3" '
        'stroke-dasharray="5 3">',
        f'<rect x="0" y="0" width="{_fmt(w)}" height="{_fmt(h)}"/>',
        "</g>",
    ]
    flip = np.array([1.0, -1.0])
    shift = np.array([0.0, h])
    for layer in LAYERS:
        strokes = drawing.layer(layer)
        if not strokes:
            continue
        out.append(
            f'<g id="{layer}" fill="none" stroke="{LAYER_RGB[layer]}" '
            f'stroke-width="{_fmt(LAYER_WIDTHS[layer])}" stroke-linecap="round" '
            'stroke-linejoin="round">'
        )
        for s in strokes:
            p = s.points * flip + shift
            if s.closed:
                out.append(f'<polygon points="{_points(p)}"/>')
            elif len(p) == 2:
                (x1, y1), (x2, y2) = p
                out.append(
                    f'<line x1="{_fmt(x1)}" y1="{_fmt(y1)}" x2="{_fmt(x2)}" y2="{_fmt(y2)}"/>'
                )
            else:
                out.append(f'<polyline points="{_points(p)}"/>')
        out.append("</g>")
    out.append("</svg>")
    return "\n".join(out) + "\n"
