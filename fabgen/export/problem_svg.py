"""``<name>_problem.svg``: a refused design's curve in three views, the bad stretch marked.

Plain data in, SVG text out (deterministic bytes): the sampled curve seen from the top (XY),
the front (XZ) and the side (YZ) at one scale, the bad stretch thick red with its first and
last samples marked, the control points (or given points) that govern it drawn and numbered,
and the key to change with a one-line summary as the title. The marks carry ``data-``
attributes (``data-first``, ``data-last``, ``data-governing``) so that tests can read back
what the picture claims.
"""

from __future__ import annotations

import textwrap
from dataclasses import dataclass
from xml.sax.saxutils import escape, quoteattr

import numpy as np

__all__ = ["ProblemPicture", "problem_svg"]

#: Views: name, title, (horizontal axis, vertical axis) as coordinate indices.
VIEWS = (("xy", "top (XY)", (0, 1)), ("xz", "front (XZ)", (0, 2)), ("yz", "side (YZ)", (1, 2)))
AXIS_NAMES = "xyz"
#: Drawing room, in px: the three views share this width and height at most.
ROOM_W, ROOM_H = 1020.0, 340.0
MARGIN, GAP, FOOT = 60.0, 60.0, 62.0
#: Characters of the summary per line, and lines at most.
WRAP, WRAP_LINES = 150, 3
CURVE_COLOUR, BAD_COLOUR, INPUT_COLOUR = "#3465a4", "#cc0000", "#4e9a06"


@dataclass(frozen=True)
class ProblemPicture:
    """What the problem picture shows.

    Attributes:
        curve: ``(k, 3) float, mm``: the sampled curve.
        key: the config key to change.
        summary: one line saying what is wrong.
        samples: ``(first, last)`` bad sample indices into ``curve``, or None.
        inputs: ``(p, 3) float, mm``: all control points (B-spline) or given points, drawn
            faintly (a B-spline's as its control polygon); may be empty.
        governing: ``(g,) int``: indices into ``inputs`` of those that govern the bad stretch.
        input_name: what an input is called (``control point``, ``point``, ``CSV row``).
        polygon: draw the inputs joined (a B-spline's control polygon).
    """

    curve: np.ndarray
    key: str
    summary: str
    samples: tuple[int, int] | None = None
    inputs: np.ndarray | None = None
    governing: np.ndarray | None = None
    input_name: str = "point"
    polygon: bool = False


#: Points drawn of a polyline at most: a picture, not a file to build from, stays small.
MAX_DRAWN = 1500


def _thinned(points: np.ndarray) -> np.ndarray:
    """Every n-th point of a long polyline (both ends kept), at most :data:`MAX_DRAWN`."""
    if len(points) <= MAX_DRAWN:
        return points
    stride = int(np.ceil((len(points) - 1) / (MAX_DRAWN - 1)))
    return points[np.unique(np.append(np.arange(0, len(points), stride), len(points) - 1))]


def _nice_step(span: float) -> float:
    """A 1, 2 or 5 times a power of ten step giving 3 to 6 ticks over ``span`` mm."""
    raw = max(span, 1e-9) / 4.0
    power = 10.0 ** np.floor(np.log10(raw))
    for m in (1.0, 2.0, 5.0, 10.0):
        if m * power >= raw:
            return float(m * power)
    return float(10.0 * power)


def _num(x: float) -> str:
    """A coordinate in the SVG, two decimals, no negative zero."""
    text = f"{x:.2f}"
    return "0.00" if text == "-0.00" else text


def _label(x: float) -> str:
    text = f"{x:.6g}"
    return "0" if text == "-0" else text


class _View:
    """One orthographic view: mm -> px for two of the three axes."""

    def __init__(
        self,
        axes: tuple[int, int],
        lo: np.ndarray,
        hi: np.ndarray,
        scale: float,
        left: float,
        top: float,
    ) -> None:
        self.axes, self.lo, self.hi, self.scale = axes, lo, hi, scale
        self.left, self.top = left, top
        self.width = float((hi[axes[0]] - lo[axes[0]]) * scale)
        self.height = float((hi[axes[1]] - lo[axes[1]]) * scale)

    def xy(self, p: np.ndarray) -> np.ndarray:
        """``(k, 2)`` px of points ``(k, 3)`` mm (SVG's y runs down)."""
        h, v = self.axes
        x = self.left + (p[:, h] - self.lo[h]) * self.scale
        y = self.top + (self.hi[v] - p[:, v]) * self.scale
        return np.column_stack([x, y])

    def path(self, p: np.ndarray) -> str:
        return " ".join(f"{_num(a)},{_num(b)}" for a, b in self.xy(p))


def _bounds(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A box around the points, padded so that no view is a line."""
    lo, hi = points.min(axis=0), points.max(axis=0)
    pad = max(0.06 * float((hi - lo).max()), 1.0)
    return lo - pad, hi + pad


def _axes(view: _View, name: str, title: str) -> list[str]:
    """The view's frame, its title, its two axes with ticks labelled in mm."""
    h, v = view.axes
    x0, y0, w, ht = view.left, view.top, view.width, view.height
    out = [
        f'<g class="view" id="view-{name}">',
        f'<rect x="{_num(x0)}" y="{_num(y0)}" width="{_num(w)}" height="{_num(ht)}" '
        'fill="#fafafa" stroke="#888" stroke-width="0.8"/>',
        f'<text x="{_num(x0 + w / 2)}" y="{_num(y0 - 22)}" font-size="13" font-weight="bold" '
        f'text-anchor="middle">{escape(title)}</text>',
        f'<text x="{_num(x0 + w)}" y="{_num(y0 + ht + 30)}" font-size="12" '
        f'text-anchor="end">{AXIS_NAMES[h]} (mm)</text>',
        f'<text x="{_num(x0 - 6)}" y="{_num(y0 - 6)}" font-size="12" text-anchor="end">'
        f"{AXIS_NAMES[v]} (mm)</text>",
    ]
    for axis, horizontal in ((h, True), (v, False)):
        lo, hi = float(view.lo[axis]), float(view.hi[axis])
        step = _nice_step(hi - lo)
        for tick in np.arange(np.ceil(lo / step) * step, hi + 1e-9 * step, step):
            tick = float(np.round(tick / step) * step)
            if horizontal:
                x = x0 + (tick - lo) * view.scale
                out.append(
                    f'<line x1="{_num(x)}" y1="{_num(y0 + ht)}" x2="{_num(x)}" '
                    f'y2="{_num(y0 + ht + 4)}" stroke="#888"/>'
                    f'<text x="{_num(x)}" y="{_num(y0 + ht + 16)}" font-size="10" '
                    f'text-anchor="middle">{_label(tick)}</text>'
                )
            else:
                y = y0 + (hi - tick) * view.scale
                out.append(
                    f'<line x1="{_num(x0 - 4)}" y1="{_num(y)}" x2="{_num(x0)}" y2="{_num(y)}" '
                    f'stroke="#888"/><text x="{_num(x0 - 6)}" y="{_num(y + 3.5)}" '
                    f'font-size="10" text-anchor="end">{_label(tick)}</text>'
                )
    return out


def _marks(view: _View, name: str, pic: ProblemPicture) -> list[str]:
    """The curve, the inputs, the bad stretch and the governing inputs in one view."""
    out = [
        f'<polyline class="curve" points="{view.path(_thinned(pic.curve))}" fill="none" '
        f'stroke="{CURVE_COLOUR}" stroke-width="1.4"/>'
    ]
    inputs = pic.inputs if pic.inputs is not None else np.zeros((0, 3))
    if len(inputs) and pic.polygon:
        out.append(
            f'<polyline class="inputs" points="{view.path(inputs)}" fill="none" '
            f'stroke="{INPUT_COLOUR}" stroke-width="0.8" stroke-dasharray="4 3" opacity="0.6"/>'
        )
    if pic.samples is not None:
        first, last = pic.samples
        region = pic.curve[first : last + 1]
        out.append(
            f'<g class="bad" id="bad-{name}" data-first="{first}" data-last="{last}">'
            f'<polyline points="{view.path(_thinned(region))}" fill="none" stroke="{BAD_COLOUR}" '
            'stroke-width="5" stroke-linecap="round" stroke-linejoin="round" opacity="0.85"/>'
        )
        for tag, i, dy in (("first", first, -8.0), ("last", last, 16.0)):
            ((x, y),) = view.xy(pic.curve[i : i + 1])
            out.append(
                f'<circle class="{tag}" data-sample="{i}" cx="{_num(x)}" cy="{_num(y)}" '
                f'r="4.5" fill="white" stroke="{BAD_COLOUR}" stroke-width="2"/>'
                f'<text x="{_num(x + 6)}" y="{_num(y + dy)}" font-size="10" '
                f'fill="{BAD_COLOUR}">{tag} {i}</text>'
            )
        out.append("</g>")
    governing = pic.governing if pic.governing is not None else np.zeros(0, dtype=int)
    others = np.setdiff1d(np.arange(len(inputs)), governing)
    for i in others:  # faint, so that the governing ones stand out
        ((x, y),) = view.xy(inputs[i : i + 1])
        out.append(
            f'<circle class="input" data-index="{int(i)}" cx="{_num(x)}" cy="{_num(y)}" '
            f'r="2" fill="none" stroke="{INPUT_COLOUR}" opacity="0.6"/>'
        )
    for i in governing:
        ((x, y),) = view.xy(inputs[i : i + 1])
        out.append(
            f'<g class="governing" data-index="{int(i)}"><rect x="{_num(x - 3.5)}" '
            f'y="{_num(y - 3.5)}" width="7" height="7" fill="{INPUT_COLOUR}"/>'
            f'<text x="{_num(x + 6)}" y="{_num(y - 5)}" font-size="11" font-weight="bold" '
            f'fill="{INPUT_COLOUR}">{int(i)}</text></g>'
        )
    return out


def _legend(pic: ProblemPicture, y: float) -> str:
    parts = ["blue: the curve as sampled"]
    if pic.samples is not None:
        first, last = pic.samples
        parts.append(f"red: the refused stretch, samples {first} to {last} (circles: ends)")
    if pic.governing is not None and len(pic.governing):
        parts.append(f"green squares: the {pic.input_name}s that govern it (numbered)")
    elif pic.samples is None:
        parts.append("this refusal has no one place on the curve")
    return (
        f'<text x="{_num(MARGIN)}" y="{_num(y)}" font-size="12" fill="#333">'
        f"{escape('; '.join(parts))}</text>"
    )


def problem_svg(pic: ProblemPicture) -> str:
    """The problem picture as SVG text (self-contained, deterministic)."""
    drawn = [pic.curve] + ([pic.inputs] if pic.inputs is not None and len(pic.inputs) else [])
    summary = _wrapped(pic.summary)
    head = 66.0 + 16.0 * len(summary)
    lo, hi = _bounds(np.vstack(drawn))
    ext = hi - lo
    widths = [ext[a[0]] for _, _, a in VIEWS]
    heights = [ext[a[1]] for _, _, a in VIEWS]
    scale = float(min((ROOM_W - 2 * GAP) / sum(widths), ROOM_H / max(heights)))
    views, left = [], MARGIN
    for name, title, axes in VIEWS:
        view = _View(axes, lo, hi, scale, left, head)
        views.append((name, title, view))
        left += view.width + GAP
    width = left - GAP + MARGIN
    height = head + max(v.height for _, _, v in views) + FOOT
    governing = " ".join(str(int(i)) for i in (pic.governing if pic.governing is not None else []))
    first, last = pic.samples if pic.samples is not None else ("", "")
    title = f"{pic.key}: {pic.summary}" if pic.key else pic.summary
    out = [
        '<?xml version="1.0" encoding="UTF-8"?>',
        f'<svg xmlns="http://www.w3.org/2000/svg" width="{_num(width)}" '
        f'height="{_num(height)}" viewBox="0 0 {_num(width)} {_num(height)}" '
        f'font-family="sans-serif" data-key={quoteattr(pic.key)} data-first="{first}" '
        f'data-last="{last}" data-governing="{governing}">',
        f"<title>{escape(title)}</title>",
        f'<rect width="{_num(width)}" height="{_num(height)}" fill="white"/>',
        f'<text x="{_num(MARGIN)}" y="24" font-size="16" font-weight="bold" fill="{BAD_COLOUR}">'
        f"refused: change {escape(pic.key or 'the config')}</text>",
    ]
    out += [
        f'<text x="{_num(MARGIN)}" y="{_num(44 + 16 * n)}" font-size="12">{escape(line)}</text>'
        for n, line in enumerate(summary)
    ]
    for name, title_text, view in views:
        out += _axes(view, name, title_text)
        out += _marks(view, name, pic)
        out.append("</g>")
    out.append(_legend(pic, height - 12))
    out.append("</svg>")
    return "\n".join(out) + "\n"


def _wrapped(text: str) -> list[str]:
    """The summary in at most :data:`WRAP_LINES` lines of :data:`WRAP` characters, the last
    cut short with an ellipsis if need be (the full text is the SVG's title)."""
    lines = textwrap.wrap(text, WRAP) or [""]
    if len(lines) > WRAP_LINES:
        lines = lines[:WRAP_LINES]
        lines[-1] = lines[-1][: WRAP - 3].rstrip() + "..."
    return lines
