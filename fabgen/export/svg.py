"""SVG drawing of a crease pattern at 1:1 scale in millimetres, for printing or laser scoring."""

from __future__ import annotations

import math
import re
from collections.abc import Iterable
from xml.sax.saxutils import escape, quoteattr

import numpy as np

from fabgen.export.float_text import fixed_texts
from fabgen.geometry.mesh import CreasePattern

__all__ = ["SCALE_BAR_LENGTHS", "STYLES", "crease_pattern_svg"]

#: Stroke style of each FOLD assignment, in drawing order (later groups are drawn on top).
#: Lengths are mm (1 SVG user unit = 1 mm). ``None`` means a solid line.
STYLES: dict[str, dict[str, str | float | None]] = {
    "F": {"id": "flat", "label": "flat", "stroke": "#c7c7c7", "width": 0.2, "dash": None},
    "V": {"id": "valley", "label": "valley", "stroke": "#1f77b4", "width": 0.3, "dash": "4 2"},
    "M": {
        "id": "mountain",
        "label": "mountain",
        "stroke": "#d62728",
        "width": 0.3,
        "dash": "6 2 1 2",
    },
    "B": {"id": "border", "label": "border", "stroke": "#000000", "width": 0.4, "dash": None},
}

#: Candidate scale-bar lengths, mm.
SCALE_BAR_LENGTHS: tuple[float, ...] = (10.0, 20.0, 50.0, 100.0)

_MARGIN = 10.0  # mm around everything
_GAP = 8.0  # mm between the pattern and the footer
_FONT = 3.5  # mm, legend and scale-bar labels
_TITLE_FONT = 4.5  # mm
_ROW = 5.0  # mm between legend rows
_SAMPLE = 14.0  # mm, length of a legend sample line: over one mountain dash-dot period
_EM_WIDTH = 0.6  # generous average glyph width of sans-serif, in em, for layout estimates
_DECIMALS = 4

# Characters XML 1.0 forbids even when escaped; a title containing them would break the file.
_XML_INVALID = re.compile("[^\t\n\r\u0020-\ud7ff\ue000-\ufffd\U00010000-\U0010ffff]")


def crease_pattern_svg(cp: CreasePattern, title: str) -> str:
    """Draw a crease pattern as a standalone SVG document, 1 user unit = 1 mm.

    The crease-pattern y axis (up) is flipped to SVG's (down), so the drawing is not mirrored.
    Edges are grouped by assignment in ``<g id="mountain|valley|border|flat">`` with the stroke
    style on the group, one ``<line>`` per edge in input order. Below the pattern are the title,
    a legend and a scale bar. Output depends only on the inputs (fixed decimals, no timestamps).

    Args:
        cp: crease pattern; uses ``vertices_2d`` ``(n, 2) float, mm``, ``edges`` ``(e, 2) int``
            and ``assignment`` ``(e,) str`` of ``B``, ``M``, ``V``, ``F``.
        title: text shown under the pattern and as the document ``<title>``; escaped for XML.

    Returns:
        The SVG document (UTF-8 XML declaration included), ending in a newline.

    Raises:
        ValueError: on empty or non-finite vertices, bad edge ids or an unknown assignment.
    """
    xy, edges, assignment = _checked(cp)
    title = _XML_INVALID.sub("", title)

    x_min, y_min = xy.min(axis=0)
    x_max, y_max = xy.max(axis=0)
    pattern_w = float(x_max - x_min)
    pattern_h = float(y_max - y_min)
    # Flip y about the pattern's top so that its bounding box starts at the margin.
    page = np.column_stack([xy[:, 0] - x_min + _MARGIN, y_max - xy[:, 1] + _MARGIN])

    legend_keys = ["M", "V", "B"] + (["F"] if np.any(assignment == "F") else [])
    scale = _scale_bar_length(pattern_w)
    scale_label = f"{_fmt(scale)} mm"

    footer_top = _MARGIN + pattern_h + _GAP
    title_y = footer_top + _TITLE_FONT
    legend_y0 = title_y + 3.0 + _ROW  # baseline of the first legend row
    bar_y = legend_y0 + _ROW * len(legend_keys)
    content_w = max(
        pattern_w,
        _text_width(title, _TITLE_FONT),
        _SAMPLE + 3.0 + max(_text_width(str(STYLES[k]["label"]), _FONT) for k in legend_keys),
        scale + 2.0 + _text_width(scale_label, _FONT),
    )
    width = float(math.ceil(content_w + 2 * _MARGIN))
    height = float(math.ceil(bar_y + 2.0 + _MARGIN))

    out = [
        '<?xml version="1.0" encoding="UTF-8"?>',
        f'<svg xmlns="http://www.w3.org/2000/svg" width="{_fmt(width)}mm" '
        f'height="{_fmt(height)}mm" viewBox="0 0 {_fmt(width)} {_fmt(height)}">',
        f"<title>{escape(title)}</title>",
    ]
    # No background rectangle: laser-cutter software would treat it as one more path to cut.
    out.append('<g id="crease-pattern" fill="none" stroke-linecap="butt">')
    # every vertex's coordinates formatted once, then each group's lines by one format
    text = np.array(fixed_texts(page, _DECIMALS), dtype=object).reshape(-1, 2)
    for key, style in STYLES.items():
        ids = np.flatnonzero(assignment == key)
        out.append(f"<g {_style_attrs(style)}>")
        if len(ids):
            ends = text[edges[ids]].reshape(-1).tolist()  # x1 y1 x2 y2 of each line
            out.append("\n".join([_LINE] * len(ids)) % tuple(ends))
        out.append("</g>")
    out.append("</g>")

    text_attrs = 'font-family="sans-serif" fill="#000000" stroke="none"'
    out.append(
        f'<text id="title" x="{_fmt(_MARGIN)}" y="{_fmt(title_y)}" font-size="{_fmt(_TITLE_FONT)}" '
        f"{text_attrs}>{escape(title)}</text>"
    )

    out.append('<g id="legend" fill="none" stroke-linecap="butt">')
    for row, key in enumerate(legend_keys):
        style = STYLES[key]
        base = legend_y0 + row * _ROW
        mid = base - 0.35 * _FONT  # about the middle of lower-case letters
        out.append(f"<g {_style_attrs(style, with_id=False)}>")
        out.append(_line((_MARGIN, mid), (_MARGIN + _SAMPLE, mid)))
        out.append("</g>")
        out.append(
            f'<text x="{_fmt(_MARGIN + _SAMPLE + 3.0)}" y="{_fmt(base)}" font-size="{_fmt(_FONT)}" '
            f"{text_attrs}>{escape(str(style['label']))}</text>"
        )
    out.append("</g>")

    tick = 1.0  # mm, half-height of the end ticks
    x0, x1 = _MARGIN, _MARGIN + scale
    out.append(f'<g id="scale-bar" data-length-mm="{_fmt(scale)}">')
    out.append('<g fill="none" stroke="#000000" stroke-width="0.4" stroke-linecap="butt">')
    out.append(_line((x0, bar_y), (x1, bar_y)))
    out.append(_line((x0, bar_y - tick), (x0, bar_y + tick)))
    out.append(_line((x1, bar_y - tick), (x1, bar_y + tick)))
    out.append("</g>")
    out.append(
        f'<text x="{_fmt(x1 + 2.0)}" y="{_fmt(bar_y + 0.35 * _FONT)}" font-size="{_fmt(_FONT)}" '
        f"{text_attrs}>{escape(scale_label)}</text>"
    )
    out.append("</g>")
    out.append("</svg>")
    return "\n".join(out) + "\n"


def _checked(cp: CreasePattern) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    xy = np.asarray(cp.vertices_2d, dtype=float)
    edges = np.asarray(cp.edges)
    assignment = np.asarray(cp.assignment).astype(str)
    if xy.ndim != 2 or xy.shape[1] != 2 or len(xy) == 0:
        raise ValueError(f"vertices_2d must be a non-empty (n, 2) array, got shape {xy.shape}")
    if not np.all(np.isfinite(xy)):
        raise ValueError("vertices_2d contains non-finite coordinates")
    edges = edges.reshape(-1, 2) if edges.size == 0 else edges
    if edges.ndim != 2 or edges.shape[1] != 2:
        raise ValueError(f"edges must be an (e, 2) array, got shape {edges.shape}")
    edges = edges.astype(int)
    if edges.size and (edges.min() < 0 or edges.max() >= len(xy)):
        raise ValueError(f"edges refer to vertices outside 0..{len(xy) - 1}")
    if assignment.shape != (len(edges),):
        raise ValueError(
            f"assignment has shape {assignment.shape}, expected ({len(edges)},) to match edges"
        )
    unknown = sorted(set(assignment.tolist()) - set(STYLES))
    if unknown:
        raise ValueError(f"unknown edge assignment(s) {unknown}; expected B, M, V or F")
    return xy, edges, assignment


def _scale_bar_length(pattern_width: float) -> float:
    """Round length, mm, nearest to a quarter of the pattern width within 10-40% of it."""
    fitting = [s for s in SCALE_BAR_LENGTHS if 0.1 * pattern_width <= s <= 0.4 * pattern_width]
    if fitting:
        return min(fitting, key=lambda s: abs(s - 0.25 * pattern_width))
    # Too small a pattern for any candidate gets the shortest, too large a one the longest.
    if 0.4 * pattern_width < SCALE_BAR_LENGTHS[0]:
        return SCALE_BAR_LENGTHS[0]
    return SCALE_BAR_LENGTHS[-1]


def _style_attrs(style: dict[str, str | float | None], with_id: bool = True) -> str:
    attrs = [f'id="{style["id"]}"'] if with_id else []
    attrs += [f'stroke="{style["stroke"]}"', f'stroke-width="{_fmt(float(style["width"]))}"']
    if style["dash"] is not None:
        attrs.append(f"stroke-dasharray={quoteattr(str(style['dash']))}")
    else:
        attrs.append('stroke-linecap="round"')  # solid outlines: no notches where lines meet
    return " ".join(attrs)


_LINE = '<line x1="%s" y1="%s" x2="%s" y2="%s"/>'


def _line(a: Iterable[float], b: Iterable[float]) -> str:
    (x1, y1), (x2, y2) = a, b
    return f'<line x1="{_fmt(x1)}" y1="{_fmt(y1)}" x2="{_fmt(x2)}" y2="{_fmt(y2)}"/>'


def _text_width(text: str, font_size: float) -> float:
    return len(text) * font_size * _EM_WIDTH


def _fmt(value: float) -> str:
    """Fixed decimals with trailing zeros dropped; never ``-0``."""
    s = f"{float(value):.{_DECIMALS}f}".rstrip("0").rstrip(".")
    return "0" if s in ("-0", "") else s
