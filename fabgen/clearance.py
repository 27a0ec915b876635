"""How far every ruling of a config's V keeps from the crease, and its panels from turning
over: the terms ``fabgen fix`` constrains while it moves a curve's points.

The same sines as ``strip.width_limit`` and the rows of ``lattice.tessellation_rows``,
computed for a whole config at once; a :class:`Trial` keeps what a small move of the
points leaves fixed, so that the optimiser's trials cost some 3 ms.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from fabgen.config import LoadedConfig
from fabgen.geometry.curves import bspline_chords, bspline_evaluate, bspline_parameters
from fabgen.geometry.lattice import trimmed_lengths
from fabgen.geometry.patterns import crease_polyline
from fabgen.geometry.ribbon import (  # the seed search, reused near a known seed
    RibbonFrames,
    _alternation,
    _perpendicular,
    _propagate,
    edge_tangents,
    ribbon_frames,
)
from fabgen.geometry.strip import WIDTH_MARGIN, ruling_lengths
from fabgen.geometry.vfold import v_rulings
from fabgen.pipeline import sampled_curve

__all__ = ["Trial", "frames_near", "hinge_need", "panel_terms", "ruling_sines", "trial_of"]

#: Extra side length (mm) asked of a strip panel beyond its hinge gap, and the share of the
#: gap added: the gap insets every creased side by half of it, and the kerf and the taper
#: of thick panels take a little more.
SIDE_MARGIN_MM = 0.1
SIDE_MARGIN_SHARE = 0.5


def hinge_need(loaded: LoadedConfig) -> float:
    """The width (mm) a strip panel needs across each of its ruling sides at its far end to
    keep a back face with the config's hinge gap (none for a scored sheet)."""
    fab = loaded.config.fabrication
    gap = 0.0 if fab.hinge == "scored" else float(fab.hinge_gap)
    return gap * (1.0 + SIDE_MARGIN_SHARE) + SIDE_MARGIN_MM if gap > 0 else 0.0


@dataclass(frozen=True)
class Trial:
    """What the optimiser keeps fixed while it moves the points: the B-spline's sample
    parameters (the arc-length table of every trial would cost a third of its time) and the
    ribbon's seed (edge and normal), near which each trial's frames are refined."""

    u: np.ndarray | None
    seed: int
    normal: np.ndarray


def trial_of(loaded: LoadedConfig) -> Trial:
    """The :class:`Trial` of a config's curve as it is now."""
    sampled = sampled_curve(loaded)
    frames = ribbon_frames(sampled.points, tangents=sampled.tangents)
    curve = loaded.config.curve
    u = None
    if curve.type == "bspline":
        u = bspline_parameters(np.asarray(curve.control_points), curve.degree, curve.samples)
    return Trial(u, frames.seed_edge, frames.N[frames.seed_edge])


#: Half-range (rad) of the seed rotations tried around the original ribbon's in a trial.
SEED_RANGE = 0.05
#: Rotations per scan, and scans (each around the last one's best): to ~1e-6 rad.
SEED_SCAN = 41
SEED_ROUNDS = 3


def frames_near(T: np.ndarray, fast: Trial) -> RibbonFrames:
    """The ribbon frames of a slightly moved curve: its seed rotation refined near the
    original's (``ribbon_frames`` scans all of them, which is most of a trial's cost)."""
    n0 = _perpendicular(T[fast.seed], fast.normal)
    b0 = np.cross(T[fast.seed], n0)

    def frames_for(phi: np.ndarray) -> np.ndarray:
        n_seed = np.cos(phi)[:, None] * n0 + np.sin(phi)[:, None] * b0
        return _propagate(T, fast.seed, n_seed)

    def cost(phi: np.ndarray) -> np.ndarray:
        return np.nan_to_num(_alternation(T, frames_for(phi)), nan=np.inf, posinf=np.inf)

    # a scan, then two finer ones around its best: half of _refine's cost, to ~1e-6 rad
    lo, hi = -SEED_RANGE, SEED_RANGE
    for _ in range(SEED_ROUNDS):
        grid = np.linspace(lo, hi, SEED_SCAN)
        j = int(np.argmin(cost(grid)))
        lo, hi = grid[max(j - 1, 0)], grid[min(j + 1, SEED_SCAN - 1)]
    phi = grid[j]
    N = frames_for(np.array([phi]))[0]
    straight = np.linalg.norm(T[1:] - T[:-1], axis=1) < 1e-12
    return RibbonFrames(T=T, N=N, B=np.cross(T, N), seed_edge=fast.seed, straight=straight)


def _v_of(loaded: LoadedConfig, fast: Trial | None = None) -> tuple[np.ndarray, Any, Any]:
    """The crease polyline ``(m + 1, 3) float, mm``, its frames and its V rulings (with
    ``fast``, as the optimiser's trials compute them)."""
    p = loaded.config.pattern
    curve = loaded.config.curve
    if fast is not None and getattr(p, "amplitude", 0) <= 0:
        if fast.u is not None:
            ctrl = np.asarray(curve.control_points, dtype=float)
            points = bspline_evaluate(ctrl, curve.degree, fast.u)
            T = bspline_chords(ctrl, curve.degree, fast.u)
        else:
            points = sampled_curve(loaded).points
            T = edge_tangents(points)
        frames = frames_near(T, fast)
        return points, frames, v_rulings(frames, np.radians(p.fold_angle), p.side)
    sampled = sampled_curve(loaded)
    points, frames = sampled.points, ribbon_frames(sampled.points, tangents=sampled.tangents)
    if p.type != "strip" and getattr(p, "amplitude", 0) > 0:
        points, frames = crease_polyline(sampled.points, p.amplitude, sampled.tangents)
    return points, frames, v_rulings(frames, np.radians(p.fold_angle), p.side)


def ruling_sines(loaded: LoadedConfig) -> tuple[np.ndarray, np.ndarray]:
    """Sine of the angle between every ruling and the crease edge beside it, signed
    (negative where the ruling crosses the crease), as the patterns test it.

    Returns:
        ``(2, 2, m) float``: [left, right] x [ruling at the edge's end, at its start] per
        crease edge, and ``(m + 1, 3) float, mm`` the crease's vertices.
    """
    sines, _, points = panel_terms(loaded)
    return sines, points


def panel_terms(
    loaded: LoadedConfig, fast: Trial | None = None
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Ruling sines (as :func:`ruling_sines`), the strip's convexity margins and the crease.

    The convexity margin of a panel is ``min(k_b, k_a) + min(x, 0) w`` over its scale
    (``k``, ``x`` as in ``strip._panel_limits``, per unit width): positive while a strip of
    full width ``w = width / WIDTH_MARGIN`` keeps the panel convex, ``(2, m) float``. A
    strip's margins also hold its side margins: the distance of each far corner from the line
    of the other ruling side, at the width as given, less :func:`hinge_need`, over the
    panel's scale (positive while the hinge gap leaves the panel a back face).
    """
    points, frames, rulings = _v_of(loaded, fast)
    p = loaded.config.pattern
    wide = getattr(p, "width", 0.0) / WIDTH_MARGIN if p.type == "strip" else 0.0
    a, b = points[:-1], points[1:]
    edge = b - a
    scale = np.linalg.norm(edge, axis=1)
    given = getattr(p, "width", 0.0) if p.type == "strip" else 0.0
    need = hinge_need(loaded) if given > 0 else 0.0
    sines, convex, sides = [], [], []
    for u, d in ((rulings.left, rulings.d_left), (rulings.right, rulings.d_right)):
        n = np.cross(edge, d)
        n /= np.linalg.norm(n, axis=1)[:, None]
        ends = u * ruling_lengths(frames.T, u, 0.5)[:, None]
        k_b, k_a, x = (
            np.einsum("ij,ij->i", np.cross(e, f), n)
            for e, f in ((edge, ends[1:]), (edge, ends[:-1]), (ends[1:], ends[:-1]))
        )
        sines.append(
            [
                k_b / (scale * np.linalg.norm(ends[1:], axis=1)),
                k_a / (scale * np.linalg.norm(ends[:-1], axis=1)),
            ]
        )
        convex.append((np.minimum(k_b, k_a) + np.minimum(x, 0.0) * wide) / scale)
        if need > 0:
            far = _far_sides(a, b, ends[:-1] * given, ends[1:] * given, need)
            sides.append(far / np.tile(scale, 2))
    margins = np.concatenate(convex + sides)
    if p.type == "tessellation":
        margins = np.concatenate([margins, _row_margins(points, frames.T, rulings, p)])
    return np.asarray(sines), margins, points


def _far_sides(
    a: np.ndarray, b: np.ndarray, end_a: np.ndarray, end_b: np.ndarray, need: float
) -> np.ndarray:
    """``(2 m,) float``: distance (mm) of each panel's far corner from the line of its other
    ruling (``a`` to ``a + end_a`` and ``b`` to ``b + end_b``), less ``need``."""
    out = []
    for base, ruling, corner in ((a, end_a, b + end_b), (b, end_b, a + end_a)):
        unit = ruling / np.linalg.norm(ruling, axis=1)[:, None]
        out.append(np.linalg.norm(np.cross(corner - base, unit), axis=1) - need)
    return np.concatenate(out)


def _row_margins(points: np.ndarray, T: np.ndarray, rulings: Any, p: Any) -> np.ndarray:
    """Length along the crease of every tessellation row's edges over the crease edge's,
    ``(rows * m,) float``: positive while no corner polyline turns back (``lattice.
    _check_rows``), here at the widths over ``WIDTH_MARGIN``."""
    lam, _ = trimmed_lengths(T, rulings.left)
    nu, _ = trimmed_lengths(T, rulings.right)
    step_l, step_r = rulings.left * lam[:, None], rulings.right * nu[:, None]
    h = np.linalg.norm(np.diff(points, axis=0), axis=1)
    out = []
    for a, b in _tessellation_offsets(list(p.strips_left), list(p.strips_right)):
        row = points + (a * step_l + b * step_r) / WIDTH_MARGIN
        out.append(np.einsum("ij,ij->i", np.diff(row, axis=0), T) / h)
    return np.concatenate(out)


def _tessellation_offsets(left: list[float], right: list[float]) -> list[tuple[float, float]]:
    """Lattice offsets ``(a, b)`` of a tessellation's rows (``lattice.tessellation_rows``)."""
    rows = []
    for widths, first_left in ((left, True), (right, False)):
        a = b = 0.0
        for k, w in enumerate(widths):
            if (k % 2 == 0) == first_left:
                a += w if first_left else -w
            else:
                b += -w if first_left else w
            rows.append((a, b))
    return rows
