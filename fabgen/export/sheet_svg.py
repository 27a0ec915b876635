"""1:1 SVG preview of a laser sheet: the DXF's content, in its layer colours, to check by eye.

One user unit is one millimetre; the sheet's y axis (up, as in the DXF) is flipped to SVG's
(down), so nothing is mirrored. Each operation is a ``<g id="CUT">`` (etc.) in the colour
and stroke width ``fabrication.laser`` gives it (:mod:`fabgen.export.laser_style`), with a
``<title>`` naming its DXF layer where that is not the operation's own name;
contours are ``<polygon>``, scores and dashes ``<line>``, engraved strokes ``<polyline>``.
The sheet's edge is drawn as a thin grey frame in ``<g id="sheet-edge">``: it is not a laser
path, delete it before sending this file to a laser (the DXF is the file for the laser).
"""

from __future__ import annotations

from xml.sax.saxutils import escape

import numpy as np

from fabgen.export.float_text import fixed_texts
from fabgen.export.laser_style import LAYER_WIDTHS
from fabgen.export.sheet_drawing import SheetDrawing, Stroke

__all__ = ["LAYER_WIDTHS", "sheet_svg"]

_DECIMALS = 4


def _fmt(value: float) -> str:
    s = f"{float(value):.{_DECIMALS}f}".rstrip("0").rstrip(".")
    return "0" if s in ("-0", "") else s


def _element_template(k: int, closed: bool) -> str:
    """The element of a stroke of ``k`` points, ``%s`` for each coordinate (x, y, x, ...)."""
    if closed:
        return '<polygon points="' + " ".join(["%s,%s"] * k) + '"/>'
    if k == 2:
        return '<line x1="%s" y1="%s" x2="%s" y2="%s"/>'
    return '<polyline points="' + " ".join(["%s,%s"] * k) + '"/>'


def _layer_elements(strokes: list[Stroke], flip: np.ndarray, shift: np.ndarray) -> list[str]:
    """The ``<polygon>``, ``<line>`` and ``<polyline>`` elements of one layer's strokes.

    All points of the layer are flipped and formatted in one go (same numbers, same text as
    stroke by stroke) and put into the elements' templates by one ``%``.
    """
    if not strokes:
        return []
    keys = [(len(s.points), s.closed) for s in strokes]
    templates = {key: _element_template(*key) for key in set(keys)}
    p = np.concatenate([s.points for s in strokes]).reshape(-1, 2) * flip + shift
    text = "\n".join([templates[key] for key in keys]) % tuple(fixed_texts(p, _DECIMALS))
    return [text]


def sheet_svg(drawing: SheetDrawing) -> str:
    """The SVG document of one sheet.

    Args:
        drawing: a sheet from :func:`fabgen.export.sheet_drawing.sheet_drawings`; points
            ``(k, 2) mm`` with the origin at the sheet's lower-left corner.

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
    for layer in drawing.layers:
        style = drawing.style[layer]
        out.append(
            f'<g id="{layer}" fill="none" stroke="{style.rgb}" '
            f'stroke-width="{_fmt(style.width)}" stroke-linecap="round" '
            'stroke-linejoin="round">'
        )
        if style.name != layer:  # the DXF's layer name, for a reader that shows titles
            out.append(f"<title>{escape(style.name)}</title>")
        strokes = drawing.layer(layer)
        out += _layer_elements(strokes, flip, shift)
        out.append("</g>")
    out.append("</svg>")
    return "\n".join(out) + "\n"
