"""The pattern family of seed section 4: strip, zig-zag, tessellation, cylinder, cellular.

Each builder takes the sampled curve and plain numbers and returns the crease pattern with
the figures only that pattern has (strip widths, curve deviation).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from fabgen.geometry.errors import GeometryError
from fabgen.geometry.lattice import Lattice, cellular_sheets, lattice, tessellation_rows
from fabgen.geometry.mesh import CreasePattern
from fabgen.geometry.ribbon import RibbonFrames, ribbon_frames
from fabgen.geometry.sheets import assemble
from fabgen.geometry.strip import build_strip, refuse_slivers
from fabgen.geometry.vfold import v_rulings
from fabgen.geometry.zigzag import midline_deviation, zigzag_polyline

__all__ = [
    "Built",
    "build_cellular",
    "build_tessellation",
    "build_zigzag",
    "crease_polyline",
]


@dataclass(frozen=True)
class Built:
    """A crease pattern, the frames of its crease, and figures of its own for the report."""

    cp: CreasePattern
    frames: RibbonFrames
    figures: dict = field(default_factory=dict)


def crease_polyline(
    points: np.ndarray, amplitude: float, tangents: np.ndarray | None = None
) -> tuple[np.ndarray, RibbonFrames]:
    """The crease: the sampled curve itself, or its zig-zag for ``amplitude > 0``.

    ``tangents``: the curve's exact unit edge directions, if it gives them (``ribbon_frames``).
    """
    frames = ribbon_frames(points, tangents=tangents)
    if amplitude <= 0:
        return points, frames
    zig = zigzag_polyline(points, frames, amplitude)
    return zig, ribbon_frames(zig, zigzag=True)


def build_zigzag(
    points: np.ndarray,
    fold_angle: float,
    width: float,
    side: int,
    amplitude: float,
    curve: np.ndarray,
    tangents: np.ndarray | None = None,
) -> Built:
    """The strip on the zig-zag of the curve (seed 4.1), which packs flat instead of rolling up.

    Args:
        curve: ``(k, 3)`` the input curve, densely sampled, for the deviation figure.
        tangents: the curve's exact unit edge directions, if it gives them.
    """
    zig, _ = crease_polyline(points, amplitude, tangents)
    cp, frames = build_strip(zig, fold_angle, width, side, zigzag=True)
    deviation = midline_deviation(cp.vertices_3d[cp.curve_vertices[0]], curve)
    return Built(cp, frames, {"max_curve_deviation_mm": deviation})


def _grid(points: np.ndarray, fold_angle: float, side: int, amplitude: float, tangents=None):
    crease, frames = crease_polyline(points, amplitude, tangents)
    return lattice(crease, frames, v_rulings(frames, fold_angle, side), fold_angle), frames


def _strip_widths(grid: Lattice, widths: list[float], first: str) -> list[list[float]]:
    """``[min, max]`` panel width of each strip, alternating families from ``first``."""
    out = []
    for k, w in enumerate(widths):
        left_family = (first == "l") == (k % 2 == 0)
        profile = grid.width_l if left_family else grid.width_r
        out.append([float(w * profile.min()), float(w * profile.max())])
    return out


def build_tessellation(
    points: np.ndarray,
    fold_angle: float,
    side: int,
    strips_left: list[float],
    strips_right: list[float],
    amplitude: float = 0.0,
    tangents: np.ndarray | None = None,
) -> Built:
    """A Miura-like tessellation bent and twisted along the curve (seed 4.2).

    Each width is the balanced width of its strip (the geometric mean of its panel widths):
    trimmed strips drift along the curve, and ``figures["strip_widths_mm"]`` gives each
    strip's smallest and largest panel width, left strips first. ``tangents``: the curve's
    exact unit edge directions, if it gives them.
    """
    if not strips_left or not strips_right:
        raise GeometryError("pattern.strips_left", "a tessellation needs strips on both sides")
    grid, frames = _grid(points, fold_angle, side, amplitude, tangents)
    sheet, _ = tessellation_rows(grid, strips_left, strips_right)
    widths = _strip_widths(grid, strips_left, "l") + _strip_widths(grid, strips_right, "r")
    cp = assemble([sheet])
    left = min(w[0] for w in widths[: len(strips_left)])
    right = min(w[0] for w in widths[len(strips_left) :])
    refuse_slivers(cp, "pattern.strips_left" if left <= right else "pattern.strips_right")
    return Built(cp, frames, {"strip_widths_mm": widths})


def build_cellular(
    points: np.ndarray,
    fold_angle: float,
    side: int,
    cells: tuple[int, int],
    width_a: float,
    width_b: float,
    tangents: np.ndarray | None = None,
) -> Built:
    """A block of ``m x k`` parallelogram cells; ``(1, 1)`` is the cylinder (seed 4.3).

    ``width_a`` is the balanced width of the walls along the left rulings, ``width_b`` of
    those along the right rulings; ``figures["strip_widths_mm"]`` gives their ranges.
    ``tangents``: the curve's exact unit edge directions, if it gives them.
    """
    grid, frames = _grid(points, fold_angle, side, 0.0, tangents)
    sheets, glue = cellular_sheets(grid, cells, width_a, width_b)
    widths = _strip_widths(grid, [width_a], "l") + _strip_widths(grid, [width_b], "r")
    cp = assemble(sheets, glue)
    refuse_slivers(cp, "pattern.width_a" if min(widths[0]) <= min(widths[1]) else "pattern.width_b")
    return Built(cp, frames, {"strip_widths_mm": widths})
