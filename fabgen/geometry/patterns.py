"""The pattern family of Tachi 2011 §4: strip, zig-zag, tessellation, cylinder, cellular.

Each builder takes the sampled curve and plain numbers and returns the crease pattern with
the figures only that pattern has (strip widths, curve deviation).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from fabgen.geometry.advice import DEGREES, Later, fold_angle_advice, fold_screen, round_down
from fabgen.geometry.errors import GeometryError
from fabgen.geometry.lattice import Lattice, cellular_sheets, lattice, tessellation_rows
from fabgen.geometry.mesh import CreasePattern
from fabgen.geometry.ribbon import RibbonFrames, ribbon_frames
from fabgen.geometry.sheets import assemble
from fabgen.geometry.strip import (
    MIN_RULING_ANGLE_DEG,
    build_strip,
    no_fold_angle,
    refuse_slivers,
)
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
    later: Later = None,
) -> Built:
    """The strip on the zig-zag of the curve (Tachi 2011 §4.1): it packs flat, not rolling up.

    Args:
        curve: ``(k, 3)`` the input curve, densely sampled, for the deviation figure.
        tangents: the curve's exact unit edge directions, if it gives them.
        later: the stages after the pattern, which what a refusal advises must pass too.
    """
    zig, _ = crease_polyline(points, amplitude, tangents)
    cp, frames = build_strip(zig, fold_angle, width, side, zigzag=True, later=later)
    deviation = midline_deviation(cp.vertices_3d[cp.curve_vertices[0]], curve)
    return Built(cp, frames, {"max_curve_deviation_mm": deviation})


@dataclass(frozen=True)
class _Retry:
    """A lattice pattern rebuilt with another fold angle or widths, to find what works.

    Attributes:
        crease: ``(n + 1, 3)`` the crease polyline; ``frames`` its frames (they do not
            depend on the fold angle or the widths, so they are computed once).
        build: builds the pattern at a fold angle (rad) and widths, without advice.
        fold_angle: the configured fold angle, rad.
        widths: the configured widths by key (a list per key, or one number).
        later: the stages after the pattern, which what is advised must pass too.
    """

    crease: np.ndarray
    frames: RibbonFrames
    side: int
    build: Callable[[float, dict], Built]
    fold_angle: float
    widths: dict
    later: Later = None

    def refusal(self, fold_angle: float, widths: dict) -> GeometryError | None:
        """The refusal of the pattern at that fold angle (rad) and widths, by its builder
        and then the ``later`` stages; None if it passes them all."""
        try:
            built = self.build(fold_angle, widths)
        except GeometryError as err:
            return err
        return self.later(built.cp) if self.later else None

    def fold_angles(self) -> str:
        """The fold angles at which the pattern builds with its widths (each one built)."""
        screen = fold_screen(self.crease, self.frames, self.side, MIN_RULING_ANGLE_DEG)
        if not screen.clear.any():
            return no_fold_angle(screen)
        rows = sum(len(w) if isinstance(w, list) else 2 for w in self.widths.values())
        clear = DEGREES[screen.clear]
        said, works = fold_angle_advice(
            clear,
            np.degrees(self.fold_angle),
            lambda deg: self.refusal(np.radians(deg), self.widths),
            rows * (len(self.crease) - 1),
            "the rulings clear the crease",
        )
        return said if works else said + self._narrower_at(clear)

    def _narrower_at(self, clear: np.ndarray) -> str:
        """Narrower widths at the clear fold angle nearest the configured one, else at the
        middle of the widest clear range, if any builds."""
        configured = np.degrees(self.fold_angle)
        nearest = int(min(clear, key=lambda d: (abs(d - configured), -d)))
        runs = np.split(clear, np.nonzero(np.diff(clear) > 1)[0] + 1)
        widest = max(runs, key=len)
        for deg in dict.fromkeys([nearest, int(widest[len(widest) // 2])]):
            for f in NARROWER:
                widths = {k: _scaled(w, f) for k, w in self.widths.items()}
                if self.refusal(np.radians(deg), widths) is None:
                    return f"; at {deg} degrees with {_said(widths)}, it builds"
        return ""

    def widths_up_to(self, factor: float) -> str:
        """Widths that build, each ``WIDTH_FACTORS`` times ``factor`` times the given ones
        tried in turn (below ``factor`` every row runs forward; nearer it panels degenerate)."""
        for f in WIDTH_FACTORS:
            widths = {k: _scaled(w, f * factor) for k, w in self.widths.items()}
            if self.refusal(self.fold_angle, widths) is None:
                said = _said(widths)
                turns = f"over {factor:.3g} times the given widths, a row turns back"
                return f"{said} work (built; {turns})"
        return f"widths under {factor:.3g} times the given ones keep every row forward, but " + (
            "none of those tried builds; " + self.fold_angles()
        )


#: Fractions of the given widths tried at another fold angle where none works with them.
NARROWER = (0.5, 0.25, 0.1)
#: Fractions of the largest width factor tried, in turn, when widths make a row turn back.
WIDTH_FACTORS = (0.9, 0.5, 0.25)


def _scaled(w: list[float] | float, f: float) -> list[float] | float:
    if isinstance(w, list):
        return [float(round_down(f * x)) for x in w]
    return float(round_down(f * w))


def _said(widths: dict) -> str:
    return ", ".join(f"{k}: {_listed(w)}" for k, w in widths.items())


def _listed(w: list[float] | float) -> str:
    return "[" + ", ".join(f"{x:g}" for x in w) + "]" if isinstance(w, list) else f"{w:g}"


def _grid(
    crease: np.ndarray, frames: RibbonFrames, fold_angle: float, side: int, retry: _Retry | None
) -> Lattice:
    rulings = v_rulings(frames, fold_angle, side)
    return lattice(crease, frames, rulings, fold_angle, retry.fold_angles if retry else None)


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
    later: Later = None,
) -> Built:
    """A Miura-like tessellation bent and twisted along the curve (Tachi 2011 §4.2).

    Each width is the balanced width of its strip (the geometric mean of its panel widths):
    trimmed strips drift along the curve, and ``figures["strip_widths_mm"]`` gives each
    strip's smallest and largest panel width, left strips first. ``tangents``: the curve's
    exact unit edge directions, if it gives them; ``later``: the stages after the pattern,
    which what a refusal advises must pass too.
    """
    if not strips_left or not strips_right:
        raise GeometryError("pattern.strips_left", "a tessellation needs strips on both sides")
    crease, frames = crease_polyline(points, amplitude, tangents)
    widths = {"strips_left": list(strips_left), "strips_right": list(strips_right)}
    return _tessellation(crease, frames, fold_angle, side, widths, advise=True, later=later)


def _tessellation(
    crease: np.ndarray,
    frames: RibbonFrames,
    fold_angle: float,
    side: int,
    given: dict,
    advise: bool,
    later: Later = None,
) -> Built:
    """:func:`build_tessellation` on its crease; ``advise``: refusals say what works."""

    def again(fold: float, widths: dict) -> Built:
        return _tessellation(crease, frames, fold, side, widths, advise=False)

    retry = _Retry(crease, frames, side, again, fold_angle, given, later) if advise else None
    strips_left, strips_right = given["strips_left"], given["strips_right"]
    grid = _grid(crease, frames, fold_angle, side, retry)
    sheet, _ = tessellation_rows(
        grid, strips_left, strips_right, retry.widths_up_to if retry else None
    )
    widths = _strip_widths(grid, strips_left, "l") + _strip_widths(grid, strips_right, "r")
    cp = assemble([sheet])
    left = min(w[0] for w in widths[: len(strips_left)])
    right = min(w[0] for w in widths[len(strips_left) :])
    key = "pattern.strips_left" if left <= right else "pattern.strips_right"
    refuse_slivers(cp, key, retry.fold_angles if retry else None)
    return Built(cp, frames, {"strip_widths_mm": widths})


def build_cellular(
    points: np.ndarray,
    fold_angle: float,
    side: int,
    cells: tuple[int, int],
    width_a: float,
    width_b: float,
    tangents: np.ndarray | None = None,
    later: Later = None,
) -> Built:
    """A block of ``m x k`` parallelogram cells; ``(1, 1)`` is the cylinder (Tachi 2011 §4.3).

    ``width_a`` is the balanced width of the walls along the left rulings, ``width_b`` of
    those along the right rulings; ``figures["strip_widths_mm"]`` gives their ranges.
    ``tangents``: the curve's exact unit edge directions, if it gives them; ``later``: the
    stages after the pattern, which what a refusal advises must pass too.
    """
    crease, frames = crease_polyline(points, 0.0, tangents)
    given = {"width_a": width_a, "width_b": width_b}
    return _cellular(crease, frames, fold_angle, side, cells, given, advise=True, later=later)


def _cellular(
    crease: np.ndarray,
    frames: RibbonFrames,
    fold_angle: float,
    side: int,
    cells: tuple[int, int],
    given: dict,
    advise: bool,
    later: Later = None,
) -> Built:
    """:func:`build_cellular` on its crease; ``advise``: refusals say what works."""

    def again(fold: float, widths: dict) -> Built:
        return _cellular(crease, frames, fold, side, cells, widths, advise=False)

    retry = _Retry(crease, frames, side, again, fold_angle, given, later) if advise else None
    width_a, width_b = given["width_a"], given["width_b"]
    grid = _grid(crease, frames, fold_angle, side, retry)
    sheets, glue = cellular_sheets(
        grid,
        cells,
        width_a,
        width_b,
        retry.fold_angles if retry else None,
        retry.widths_up_to if retry else None,
    )
    widths = _strip_widths(grid, [width_a], "l") + _strip_widths(grid, [width_b], "r")
    cp = assemble(sheets, glue)
    key = "pattern.width_a" if min(widths[0]) <= min(widths[1]) else "pattern.width_b"
    refuse_slivers(cp, key, retry.fold_angles if retry else None)
    return Built(cp, frames, {"strip_widths_mm": widths})
