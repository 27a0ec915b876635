"""The single-crease strip: a 2 x m quad mesh, the V around the sampled curve.

The strip of Tachi 2011 §4.1 on the V of Tachi 2011 §3.2; its widths are
docs/geometry.md §4.3.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from fabgen.geometry.advice import (
    DEGREES,
    FoldScreen,
    Later,
    fold_angle_advice,
    fold_screen,
    problem_of,
    round_down,
    spans,
)
from fabgen.geometry.checks import (
    ASPECT_FREE,
    model_proportions,
    panel_heights,
    proportions_scale,
)
from fabgen.geometry.errors import GeometryError
from fabgen.geometry.locate import face_span
from fabgen.geometry.mesh import CreasePattern
from fabgen.geometry.ribbon import RibbonFrames, ribbon_frames
from fabgen.geometry.sheets import SheetRows, assemble
from fabgen.geometry.vfold import VRulings, v_rulings

__all__ = [
    "MIN_RULING_ANGLE_DEG",
    "StripLayout",
    "build_strip",
    "no_fold_angle",
    "ruling_lengths",
    "ruling_refusal",
    "width_limit",
    "working_fold_angles",
]


#: Smallest angle between a ruling and a crease edge beside it: below it the panel is a sliver.
MIN_RULING_ANGLE_DEG = 2.0


@dataclass(frozen=True)
class StripLayout:
    """Where the rows of a 2 x m strip sit in its vertex array: right, crease, left."""

    m: int  # crease edges

    @property
    def right(self) -> np.ndarray:
        return np.arange(self.m + 1)

    @property
    def crease(self) -> np.ndarray:
        return np.arange(self.m + 1, 2 * self.m + 2)

    @property
    def left(self) -> np.ndarray:
        return np.arange(2 * self.m + 2, 3 * self.m + 3)


def ruling_lengths(T: np.ndarray, u: np.ndarray, half_width: float) -> np.ndarray:
    """Length of each ruling so that its end is ``half_width`` from the crease.

    The distance is measured perpendicular to the crease edges beside the vertex (their mean
    at interior vertices), in the plane of the panels.
    """
    sin_prev = np.linalg.norm(np.cross(u[1:], T), axis=1)  # to the edge before vertex j+1
    sin_next = np.linalg.norm(np.cross(u[:-1], T), axis=1)  # to the edge after vertex j
    s = np.empty(len(u))
    s[0], s[-1] = sin_next[0], sin_prev[-1]
    s[1:-1] = 0.5 * (sin_prev[:-1] + sin_next[1:])
    return half_width / s


def _panel_limits(
    a: np.ndarray, b: np.ndarray, c: np.ndarray, d: np.ndarray, side_dir: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Convexity of quads ``a, b, b + t c, a + t d`` as the width ``t`` grows.

    Returns:
        ``k_b``, ``k_a`` (``> 0`` where the ruling at ``b`` / ``a`` points into the panel) and
        the largest ``t`` for which the panel stays convex (``inf`` if unbounded).
    """
    n = np.cross(b - a, side_dir)
    n /= np.linalg.norm(n, axis=1)[:, None]

    def cross2(x: np.ndarray, y: np.ndarray) -> np.ndarray:
        return np.einsum("ij,ij->i", np.cross(x, y), n)

    k_b, k_a, x = cross2(b - a, c), cross2(b - a, d), cross2(c, d)
    with np.errstate(divide="ignore"):
        t_max = np.where(x < 0, np.minimum(k_b, k_a) / np.where(x < 0, -x, 1.0), np.inf)
    return k_b, k_a, t_max


def width_limit(
    points: np.ndarray, frames: RibbonFrames, rulings: VRulings
) -> tuple[float, int, str, list[tuple[int, str]]]:
    """Largest strip width for which every panel is convex.

    Returns:
        The width (mm, ``inf`` if unbounded), the panel's first crease vertex and side that
        limit it, and the rulings that point out of their panel, or run within
        :data:`MIN_RULING_ANGLE_DEG` of a crease edge, whatever the width (``(vertex, side)``).
    """
    T = frames.T
    best, where, side_of, bad = np.inf, -1, "", []
    for name, u, d in (
        ("left", rulings.left, rulings.d_left),
        ("right", rulings.right, rulings.d_right),
    ):
        lam = ruling_lengths(T, u, 0.5)  # per unit of full width
        ends = u * lam[:, None]
        a, b = points[:-1], points[1:]
        k_b, k_a, t_max = _panel_limits(a, b, ends[1:], ends[:-1], d)
        # k = |edge| |ruling| sin(angle): a sliver below MIN_RULING_ANGLE is refused like a
        # ruling that crosses the crease; neither can be cut, folded, or computed reliably.
        scale = np.linalg.norm(b - a, axis=1)
        min_sin = np.sin(np.radians(MIN_RULING_ANGLE_DEG))
        for k, ruling, offset in ((k_b, ends[1:], 1), (k_a, ends[:-1], 0)):
            sin = k / (scale * np.linalg.norm(ruling, axis=1))
            for j in np.nonzero(sin < min_sin)[0]:
                bad.append((int(j + offset), name))
        j = int(np.argmin(t_max))
        if t_max[j] < best:
            best, where, side_of = float(t_max[j]), j, name
    return best, where, side_of, sorted(set(bad))


def build_strip(
    points: np.ndarray,
    fold_angle: float,
    width: float,
    side: int = 1,
    zigzag: bool = False,
    tangents: np.ndarray | None = None,
    later: Later = None,
) -> tuple[CreasePattern, RibbonFrames]:
    """Crease pattern and designed state of the single-crease strip along a polyline.

    Args:
        points: ``(m + 1, 3) float, mm``: the sampled curve, at least 3 distinct points.
        fold_angle: crease fold angle of the designed state, radians in ``(0, pi)``.
        width: full strip width in mm, split evenly between the two sides.
        side: which half of the ribbon carries the V (``+1`` or ``-1``).
        zigzag: the polyline zig-zags by design (see :func:`ribbon_frames`).
        tangents: ``(m, 3)`` exact unit edge directions, if the curve gives them (see
            :func:`ribbon_frames`).
        later: the stages after the pattern, which the widths and fold angles a refusal
            advises must pass too (:data:`~fabgen.geometry.advice.Later`).

    Raises:
        GeometryError: rulings that leave their panel, or a width at which a panel is not
            convex; the message names the vertex and what would work.
    """
    frames = ribbon_frames(points, zigzag=zigzag, tangents=tangents)
    rulings = v_rulings(frames, fold_angle, side)
    limit, j, which, bad = width_limit(points, frames, rulings)
    hint_args = (points, frames, side, width, fold_angle, later)
    if bad:
        hint = _working_angles_hint(*hint_args)
        raise ruling_refusal(bad, fold_angle, hint)
    if width >= limit:
        where = f"{width:g} mm makes the {which} panel between crease vertices {j} and {j + 1}"
        advice = _width_advice(
            points, frames, rulings, limit, lambda: _working_angles_hint(*hint_args), later
        )
        raise GeometryError(
            "pattern.width",
            f"{where} non-convex (its rulings cross); {advice}",
            vertex=j,
            span=(j, j + 1),
        )

    def sliver_advice() -> str:
        return _wider_advice(points, frames, rulings, limit, width, hint_args)

    return _strip_pattern(points, frames, rulings, width, sliver_advice), frames


def _wider_advice(
    points: np.ndarray,
    frames: RibbonFrames,
    rulings: VRulings,
    limit: float,
    width: float,
    hint_args: tuple,
) -> str:
    """For a strip too thin: the widest regular width, if wider and it builds; else the fold
    angles at which this width builds."""
    if np.isfinite(limit) and float(round_down(WIDTH_MARGIN * limit)) > width:
        wider = round_down(WIDTH_MARGIN * limit)
        if _strip_refusal(points, frames, rulings, float(wider), hint_args[-1]) is None:
            return f"a width of {wider} mm works (built; the panels degenerate at {limit:.4g} mm)"
    return _working_angles_hint(*hint_args)


def _strip_refusal(
    points: np.ndarray, frames: RibbonFrames, rulings: VRulings, width: float, later: Later
) -> GeometryError | None:
    """The refusal of the strip at ``width`` (the pattern, then the ``later`` stages), or
    None if it passes them all."""
    try:
        cp = _strip_pattern(points, frames, rulings, width)
    except GeometryError as err:
        return err
    return later(cp) if later else None


def _strip_pattern(
    points: np.ndarray,
    frames: RibbonFrames,
    rulings: VRulings,
    width: float,
    advice: Callable[[], str] | None = None,
) -> CreasePattern:
    """The strip's crease pattern at ``width``, refused where it is a sliver (``advice``: what
    works instead, for that refusal)."""
    left = points + rulings.left * ruling_lengths(frames.T, rulings.left, width / 2)[:, None]
    right = points + rulings.right * ruling_lengths(frames.T, rulings.right, width / 2)[:, None]
    cp = assemble([SheetRows(rows=[right, points, left], driver_row=1, curve_rows=[1])])
    refuse_slivers(cp, "pattern.width", advice)
    return cp


#: The width advised is this much of the widest convex one: nearer it a panel degenerates
#: toward a triangle (a nearly free hinge, and round-off a thousand times a regular panel's).
WIDTH_MARGIN = 0.9


def _width_advice(
    points: np.ndarray,
    frames: RibbonFrames,
    rulings: VRulings,
    limit: float,
    otherwise: Callable[[], str],
    later: Later = None,
) -> str:
    """The largest width that works, tried: below the convexity limit it may be a sliver or
    keep too short a side for the hinges (``later``), so narrower ones are tried in turn;
    ``otherwise`` says what works where no width does (the fold angles that do)."""
    tried: list[tuple[str, GeometryError]] = []
    for share in NARROWER_WIDTHS:
        width = round_down(share * limit)
        err = _strip_refusal(points, frames, rulings, float(width), later)
        if err is None and not tried:
            return (
                f"the largest width that works is {width} mm (the panels degenerate at "
                f"{limit:.4g} mm)"
            )
        if err is None:
            wider, why = tried[-1]
            return f"a width of {width} mm works (built; at {wider} mm {problem_of(why)})"
        tried.append((width, err))
    widest, why = tried[0]
    return (
        f"no width works at this fold angle: at {widest} mm, the widest whose panels are "
        f"convex and regular, {problem_of(why)}, and so down to {tried[-1][0]} mm; "
        f"{otherwise()}"
    )


#: Shares of the widest convex width tried, in turn, for a strip too wide: nearer the
#: widest a panel degenerates toward a triangle (a nearly free hinge, and round-off a
#: thousand times a regular panel's), and narrower panels keep longer sides for the hinges.
NARROWER_WIDTHS = (WIDTH_MARGIN, 0.75, 0.5, 0.25)


#: Largest ratio of a pattern's size (or its crease pattern's) to its thinnest panel's height.
#: Round-off grows with the square of it (``tolerance_scale``): at 1e5 the checks can promise
#: no better than 1e-2 of the model's size, beyond it nothing they say is worth a file.
MAX_THINNESS = 1e5
#: Largest :func:`~fabgen.geometry.checks.tolerance_scale` of a pattern: that of the thinnest
#: one at the origin. Far from the origin a small pattern reaches it at a smaller thinness.
MAX_ROUNDOFF = (MAX_THINNESS / ASPECT_FREE) ** 2


#: A curve segment this much shorter than the median one is named as the cause of a sliver:
#: a panel across it is that much thinner, whatever the width.
SHORT_SEGMENT = 0.1


def refuse_slivers(cp: CreasePattern, key: str, advice: Callable[[], str] | None = None) -> None:
    """Refuse a pattern whose round-off would swamp its checks: its thinnest panel over
    :data:`MAX_THINNESS` times thinner than the pattern (trimmed strips drift: one end of a
    strip can be a sliver; a very short curve segment makes one), or so small and thin for
    its distance from the origin that its round-off exceeds :data:`MAX_ROUNDOFF` times a
    well-shaped pattern's. ``advice``: what works (built), for a pattern that is too thin;
    wider panels are not advised as such, since they may be refused as non-convex.

    Raises:
        GeometryError: naming ``key`` (``curve`` where the thinnest panel lies across a curve
            segment under :data:`SHORT_SEGMENT` times the median one while the median panel is
            no sliver, or for the distance from the origin), the thinnest panel's height, where
            it lies and the pattern's size.
    """
    heights = panel_heights(cp.vertices_2d, cp.faces)
    face = int(np.argmin(heights))
    height = float(heights[face])
    far, thin = model_proportions(cp.vertices_2d, cp.vertices_3d[None], cp.faces)
    extent = thin * height
    if not thin <= MAX_THINNESS:
        said = (
            f"the thinnest panel is {height:.3g} mm across in a pattern {extent:.4g} mm in size, "
            f"over {MAX_THINNESS:g} times thinner: round-off would swamp every check"
        )
        place = _segment_of(cp, face)
        j = None
        if place is not None:
            j, length, median = place
            said += f". It lies at crease vertices {j} and {j + 1}"
            if length < SHORT_SEGMENT * median and extent / np.median(heights) <= MAX_THINNESS:
                raise GeometryError(
                    "curve",
                    f"{said}, {length:.3g} mm apart against a median segment of {median:.3g} "
                    "mm: sample the curve more evenly there (or drop one of the two points)",
                    vertex=j,
                    span=face_span(cp, [face]),
                )
        raise GeometryError(
            key,
            said + (f"; {advice()}" if advice else ""),
            vertex=j,
            span=face_span(cp, [face]),
        )
    scale = proportions_scale(far, thin)  # measured once, above
    if not scale <= MAX_ROUNDOFF:
        raise GeometryError(
            "curve",
            f"the pattern is {extent:.3g} mm in size with panels down to {height:.3g} mm, and "
            f"lies {far:.3g} times its size from the origin, where coordinates keep too few "
            f"digits for panels that thin (round-off {scale:.2g} times a well-shaped "
            f"pattern's, over {MAX_ROUNDOFF:.2g}): move the curve nearer the origin, or make "
            "the pattern larger",
            span=face_span(cp, [face]),
        )


def _segment_of(cp: CreasePattern, face: int) -> tuple[int, float, float] | None:
    """Where a panel lies along the curve: the first crease polyline along the curve that
    holds one of its sides, as (index of the side's first vertex along it, the side's length
    and the polyline's median segment length, mm); None if no such polyline holds a side."""
    corners = cp.faces[face]
    for row in cp.curve_vertices:
        at = np.flatnonzero(np.isin(row, corners))
        consecutive = at[:-1][np.diff(at) == 1]
        if len(consecutive):
            segments = np.linalg.norm(np.diff(cp.vertices_2d[row], axis=0), axis=1)
            j = int(consecutive[0])
            return j, float(segments[j]), float(np.median(segments))
    return None


def ruling_refusal(bad: list[tuple[int, str]], fold_angle: float, advice: str) -> GeometryError:
    """The refusal of rulings that run within :data:`MIN_RULING_ANGLE_DEG` of the crease or
    cross it (``bad`` as :func:`width_limit` lists them), for every pattern built on a V.

    Args:
        fold_angle: the crease fold angle, radians.
        advice: what would work, found by building it (empty: no advice, as in the builds
            made to find some).
    """
    vertex, name = bad[0]
    return GeometryError(
        "pattern.fold_angle",
        f"at crease vertex {vertex} the {name} ruling runs within {MIN_RULING_ANGLE_DEG:g} "
        f"degrees of the crease or crosses it ({len(bad)} ruling(s) in all): at a "
        f"{np.degrees(fold_angle):g} degree fold the rulings run almost along the curve "
        "where its torsion is large against its curvature (near inflections and straight "
        "runs, and more so at shallow folds)" + (f"; {advice}" if advice else ""),
        vertex=int(vertex),
        span=(int(bad[0][0]), int(max(v for v, _ in bad))),
    )


def working_fold_angles(
    points: np.ndarray, frames: RibbonFrames, side: int, width: float
) -> np.ndarray:
    """Whole-degree fold angles (1..179) at which a strip of this width has rulings that
    clear the crease and convex panels (whether its panels are slivers takes a build)."""
    screen = fold_screen(points, frames, side, MIN_RULING_ANGLE_DEG)
    return DEGREES[screen.clear & (width < screen.width_limit)]


def no_fold_angle(screen: FoldScreen) -> str:
    """Why no fold angle gives rulings that clear the crease, and where to change the curve."""
    span = screen.always_bad()
    if span is not None:
        where = f"the rulings at crease vertices {span[0]} to {span[1]}"
        when = "at every fold angle from 1 to 179 degrees"
    else:
        at = np.flatnonzero(screen.bad.any(axis=0))
        where = f"some ruling between crease vertices {at[0]} and {at[-1]}"
        when = "at every fold angle from 1 to 179 degrees (different ones at different angles)"
    return (
        f"no fold angle works: {where} run within {MIN_RULING_ANGLE_DEG:g} degrees of the "
        f"crease or cross it {when}, as they do where the curve's torsion is large against "
        "its curvature; smooth the curve there"
    )


def _strip_at(
    points: np.ndarray, frames: RibbonFrames, side: int, width: float, deg: float, later: Later
) -> GeometryError | None:
    """The strip's refusal at a fold angle (degrees), None if it passes every stage."""
    rulings = v_rulings(frames, np.radians(deg), side)
    limit, j, which, bad = width_limit(points, frames, rulings)
    if bad:
        return ruling_refusal(bad, np.radians(deg), "")
    if width >= limit:
        return GeometryError("pattern.width", f"{width:g} mm makes a panel non-convex", vertex=j)
    return _strip_refusal(points, frames, rulings, width, later)


def _working_angles_hint(
    points: np.ndarray,
    frames: RibbonFrames,
    side: int,
    width: float,
    fold_angle: float,
    later: Later = None,
) -> str:
    """The fold angles at which this strip builds (each one claimed is built), or why none."""
    screen = fold_screen(points, frames, side, MIN_RULING_ANGLE_DEG)
    if not screen.clear.any():
        return no_fold_angle(screen)
    candidates = DEGREES[screen.clear & (width < screen.width_limit)]
    if not len(candidates):
        clear = DEGREES[screen.clear]
        widest = float(screen.width_limit[screen.clear].max())
        return (
            f"no fold angle works at {width:g} mm: the rulings clear the crease at "
            f"{spans(clear)} degrees, but the panels are convex there only below "
            f"{widest:.4g} mm (at the best of them); a narrower width would work at those angles"
        )
    said, _ = fold_angle_advice(
        candidates,
        np.degrees(fold_angle),
        lambda deg: _strip_at(points, frames, side, width, deg, later),
        2 * (len(points) - 1),
        f"the rulings clear the crease and the panels are convex at {width:g} mm",
    )
    return said
