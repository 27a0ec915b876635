"""The panels as fabgen makes them for a hinge method: trimmed for their fold, given room at
glue lines, and cut as the method cuts them (straight prisms for laser-cut boards).

The trim rule and its cap are docs/geometry.md §8.1 and §8.2.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import replace

import numpy as np

from fabgen.fabrication.glue import UNFOLD_FLOOR_DEG, GlueSides, glue_sides
from fabgen.fabrication.panels import (
    PanelSolids,
    degenerate_panels,
    narrow_panels,
    panel_solids,
    trim_cap,
)
from fabgen.geometry.advice import round_down
from fabgen.geometry.errors import GeometryError
from fabgen.geometry.locate import face_span
from fabgen.geometry.mesh import CreasePattern, Topology, topology
from fabgen.kinematics.assembly import fold_angles, motion_solver, structure_coefficients

__all__ = [
    "CAP_MARGIN_DEG",
    "LASER_CUT_HINGES",
    "as_made",
    "build_panels",
    "made_panels",
    "refuse_vanishing_backs",
    "straight_panels",
]


#: Hinge methods whose panels are cut from board by a laser (a vertical beam: straight sides).
LASER_CUT_HINGES = ("membrane", "none")


def straight_panels(panels: PanelSolids) -> PanelSolids:
    """The straight-cut prism inside each tapered panel, as a laser cuts it from board.

    A vertical beam cuts straight sides, so the largest such prism inside a tapered panel
    is the one on its back quad (the taper's smallest section): the front quad moves onto
    the back quad, at the front's depth. Every side is then set back by what its taper
    needs on the closing side (and half the hinge gap), front and back alike. Still 8
    corners in the layout of :data:`HEX_TRIANGLES`, so the sweep and the exporters take it
    as they take tapered panels; it lies inside the tapered panel, so it collides no more.

    Args:
        panels: from :func:`panel_solids`.

    Returns:
        The prisms: ``vertices`` ``(f, 8, 3) mm`` with ``vertices[:, :4, :2] ==
        vertices[:, 4:, :2]``; ``setback``, ``trim_angle`` and ``thickness`` unchanged.
    """
    verts = panels.vertices.copy()
    verts[:, :4, :2] = panels.vertices[:, 4:, :2]
    return replace(panels, vertices=verts)


def as_made(panels: PanelSolids, hinge: str) -> PanelSolids:
    """The panels as they will be made: straight prisms for laser-cut boards
    (:data:`LASER_CUT_HINGES`), the tapered panels themselves for prints and scored sheets."""
    return straight_panels(panels) if hinge in LASER_CUT_HINGES else panels


def refuse_vanishing_backs(
    cp: CreasePattern,
    fold_at_max: np.ndarray,
    thickness: float,
    gap: float,
    kerf: float,
    fold_for: Callable[[float], np.ndarray] | None = None,
) -> None:
    """Refuse panels whose back face vanishes, naming what to change.

    With a hinge gap every crease sets each back back by half the gap, trimmed or not: a
    panel with a side shorter than that loses its back at any fold (no thickness mends it),
    and the largest gap that keeps every back is found by bisection.

    Args:
        fold_at_max: ``(e,) rad``, as for :func:`panel_solids`.
        thickness, gap, kerf: mm (the kerf: laser-cut panels need a gap wider than it).
        fold_for: the ``fold_at_max`` the pipeline trims panels of a given thickness (mm)
            for; with it, the refusal of a thickness names the largest that keeps every back.

    Raises:
        GeometryError: on ``fabrication.hinge_gap`` where the gap alone is too wide, else on
            ``fabrication.thickness``.
    """
    topo = topology(cp.faces, cp.n_vertices)
    bad = np.flatnonzero(degenerate_panels(panel_solids(cp, fold_at_max, thickness, gap, topo)))
    if not len(bad):
        return
    untrimmed = np.zeros_like(fold_at_max)

    def vanish(g: float) -> np.ndarray:
        return degenerate_panels(panel_solids(cp, untrimmed, thickness, g, topo))

    if gap > 0 and vanish(gap).any():
        lo, hi = 0.0, gap
        for _ in range(40):
            mid = 0.5 * (lo + hi)
            lo, hi = (lo, mid) if vanish(mid).any() else (mid, hi)
        first = int(np.flatnonzero(vanish(gap))[0])
        # (longer panel sides or a scored sheet are not advised: neither is checked here,
        # and a scored sheet is refused above SCORED_MAX_THICKNESS)
        fix = f"the largest gap that keeps every panel is {round_down(lo)} mm" + (
            f", no wider than the {kerf:g} mm kerf, which laser-cut panels need"
            if lo <= kerf
            else ""
        )
        raise GeometryError(
            "fabrication.hinge_gap",
            f"a {gap:g} mm hinge gap leaves no back face on {int(vanish(gap).sum())} panels "
            f"(first: {first}), whose sides are too short for it: {fix}",
            span=face_span(cp, np.flatnonzero(vanish(gap))),
        )
    fix = _thickness_advice(cp, thickness, gap, topo, fold_for) if fold_for else ""
    raise GeometryError(
        "fabrication.thickness",
        f"{len(bad)} panels (first: {int(bad[0])}) are too thick for their taper: the back "
        "face vanishes" + (f"; {fix}" if fix else ""),
        span=face_span(cp, bad),
    )


def _thickness_advice(
    cp: CreasePattern,
    thickness: float,
    gap: float,
    topo: Topology,
    fold_for: Callable[[float], np.ndarray],
) -> str:
    """The largest thickness (three figures, bisected) whose panels, trimmed as the pipeline
    trims them, all keep a back face; checked at the value given. Empty if none is found."""

    def keeps(t: float) -> bool:
        return not degenerate_panels(panel_solids(cp, fold_for(t), t, gap, topo)).any()

    lo, hi = 0.0, thickness
    for _ in range(THICKNESS_STEPS):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if keeps(mid) else (lo, mid)
    if lo <= 0:
        return ""
    value = float(round_down(lo))
    if value <= 0 or not keeps(value):
        return ""
    return f"panels {value:g} mm thick keep every back (checked)"


#: Bisection steps of the thickness advice (each trims the panels once): 2^-12 of the given.
THICKNESS_STEPS = 12


def made_panels(
    cp: CreasePattern,
    thickness: float,
    gap: float,
    max_fold: float,
    margin: float,
    coefficients: np.ndarray | None = None,
    glue: GlueSides | None = None,
) -> tuple[PanelSolids, float]:
    """The panels as fabgen makes them, and the driver fold they are trimmed for.

    Creases are trimmed for ``max_fold``, or where the thickness does not allow it, for
    ``margin`` less than the largest fold it allows (so no back is a knife edge); sides on
    glue lines for their wedges from the designed state to that fold, and then down towards
    flat as far as the room the creases leave allows (:attr:`PanelSolids.glue_low`). Where
    the design's own glue wedges want more room than a panel has, no panel of this
    thickness fits: they are made without the glue room, and the sweep finds the overlap.

    Args:
        thickness, gap: mm (:func:`panel_solids`).
        max_fold, margin: rad.
        coefficients: :func:`fabgen.kinematics.assembly.structure_coefficients`, signed so
            that positive folds are the structure's, if the caller has them.
        glue: :func:`glue_sides` up to ``max_fold``, if the caller has them (they do not
            depend on the thickness: a search over thicknesses computes them once).
    """
    if coefficients is None:
        sign = float(np.sign(cp.fold_angle[cp.driver_edge]))
        coefficients = sign * structure_coefficients(cp)  # the folds without placing faces
    if glue is None:
        glue = glue_sides(cp, _lazy_solver(cp), max_fold, low=math.radians(UNFOLD_FLOOR_DEG))
    topo = topology(cp.faces, cp.n_vertices)
    cap = trim_cap(cp, coefficients, thickness, gap, max_fold, glue, topo)
    if cap < max_fold:
        cap = max(cap - margin, 0.5 * cap)
    fold = fold_angles(coefficients, [cap])[0]

    def made(low: float | None) -> PanelSolids:
        return panel_solids(cp, fold, thickness, gap, topo, glue, cap, low)

    first = made(None)
    if narrow_panels(first).any():
        # even the design's glue wedges want more room than the panels have: no thick
        # panels fit, so make them without it (the sweep finds where they overlap)
        cap = trim_cap(cp, coefficients, thickness, gap, max_fold, topo=topo)
        if cap < max_fold:
            cap = max(cap - margin, 0.5 * cap)
        fold = fold_angles(coefficients, [cap])[0]
        return panel_solids(cp, fold, thickness, gap, topo), float(cap)
    if not len(glue.face):  # no glue sides: ``low`` changes nothing, the panels are these
        return first, float(cap)
    # then down towards flat, as far as the room the creases leave allows: the sampled
    # folds below the design, nearest first; the glue setbacks only grow as they go down
    below = np.sort(glue.angles[glue.angles < glue.angles[0] - 1e-12])[::-1]
    lo, hi = 0, len(below)  # below[:lo] fit, below[hi:] do not
    while lo < hi:
        mid = (lo + hi) // 2
        if narrow_panels(made(float(below[mid]))).any():
            hi = mid
        else:
            lo = mid + 1
    if lo == 0:
        return first, float(cap)
    return made(float(below[lo - 1])), float(cap)


def _lazy_solver(cp: CreasePattern):
    """:func:`motion_solver` of ``cp``, worked out at its first call only (a pattern
    without glue needs no motion for its glue sides)."""
    solver = None

    def solve(at: np.ndarray):
        nonlocal solver
        solver = motion_solver(cp) if solver is None else solver
        return solver(at)

    return solve


#: How far below the thickness limit the panels are trimmed (degrees of crease fold), so
#: that no panel's back is a knife edge.
CAP_MARGIN_DEG = 0.5


def build_panels(
    cp: CreasePattern,
    coefficients: np.ndarray,
    thickness: float,
    gap: float,
    max_fold: float,
    hinge: str,
    glue: GlueSides | None = None,
) -> tuple[PanelSolids, float]:
    """The thick panels as the pipeline makes them, and the fold they are trimmed for.

    Args:
        coefficients: ``(e,)``: :func:`fabgen.kinematics.assembly.structure_coefficients`,
            signed so that positive folds are the structure's.
        thickness: mm. gap: mm, the hinge gap (0 for a scored sheet).
        max_fold: rad, the fold the panels should allow.
        hinge: ``fabrication.hinge``: laser-cut boards are straight prisms (:func:`as_made`).
        glue: :func:`~fabgen.fabrication.glue.glue_sides` up to ``max_fold`` (computed
            here if not given; a search over thicknesses passes them once).

    Returns:
        The panels as made (:func:`made_panels`, then :func:`as_made`), and the trim fold in
        rad: ``max_fold``, or ``CAP_MARGIN_DEG`` under the largest fold every panel can be
        trimmed for.
    """
    margin = math.radians(CAP_MARGIN_DEG)
    tapered, cap = made_panels(cp, thickness, gap, max_fold, margin, coefficients, glue)
    return as_made(tapered, hinge), cap
