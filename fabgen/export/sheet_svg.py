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

from fabgen.export.laser_style import LAYER_WIDTHS
from fabgen.export.sheet_drawing import SheetDrawing, Stroke

__all__ = ["LAYER_WIDTHS", "sheet_svg"]

_DECIMALS = 4


def _fmt(value: float) -> str:
    s = f"{float(value):.{_DECIMALS}f}".rstrip("0").rstrip(".")
    return "0" if s in ("-0", "") else s


def _formatted(values: np.ndarray) -> list[str]:
    """:func:`_fmt` of every value, each distinct value formatted once.

    Args:
        values: ``(k,) float``.
    """
    distinct, inverse = np.unique(values, return_inverse=True)
    text = [_fmt(x) for x in distinct.tolist()]
    return [text[i] for i in inverse.tolist()]


def _layer_elements(strokes: list[Stroke], flip: np.ndarray, shift: np.ndarray) -> list[str]:
    """The ``<polygon>``, ``<line>`` and ``<polyline>`` elements of one layer's strokes.

    All points of the layer are flipped and formatted in one go (same numbers, same text as
    stroke by stroke), then cut back into strokes.
    """
    counts = [len(s.points) for s in strokes]
    p = np.concatenate([s.points for s in strokes]).reshape(-1, 2) * flip + shift
    xs, ys = _formatted(p[:, 0]), _formatted(p[:, 1])
    pairs = [f"{x},{y}" for x, y in zip(xs, ys, strict=True)]
    out = []
    start = 0
    for s, n in zip(strokes, counts, strict=True):
        end = start + n
        if s.closed:
            out.append(f'<polygon points="{" ".join(pairs[start:end])}"/>')
        elif n == 2:
            x1, x2, y1, y2 = xs[start], xs[start + 1], ys[start], ys[start + 1]
            out.append(f'<line x1="{x1}" y1="{y1}" x2="{x2}" y2="{y2}"/>')
        else:
            out.append(f'<polyline points="{" ".join(pairs[start:end])}"/>')
        start = end
    return out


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
