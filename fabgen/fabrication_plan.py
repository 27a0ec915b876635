"""The thick panels and the laser sheets of a plan, checked before anything is swept or
written: the fabrication refusals that ``make`` and ``check`` meet in the same order.

numpy, shapely and scipy only (no solid modeller): ``fabgen check`` runs all of it.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from fabgen.geometry.errors import GeometryError
from fabgen.kinematics.assembly import fold_angles, motion_solver, structure_coefficients
from fabgen.timing import Progress, timed

if TYPE_CHECKING:
    from fabgen.design import Plan
    from fabgen.fabrication.glue import GlueSides
    from fabgen.fabrication.layout import SheetLayout
    from fabgen.fabrication.panels import PanelSolids
    from fabgen.fabrication.solids import FlexureStrips

__all__ = [
    "Fabrication",
    "fabrication_plan",
    "flexure_strips_of",
    "lay_out_sheets",
    "max_fold_deg",
]


@dataclass
class Fabrication:
    """The thick panels as made and their laser sheets, checked; nothing swept or written.

    Attributes:
        coefficients: ``(e,) float``: :func:`structure_coefficients`, signed so that
            positive folds are the structure's.
        glue: the wedges at glue lines up to ``wanted`` (independent of the thickness).
        gap: mm, the hinge gap (0 for a scored sheet).
        wanted: rad, the driver fold the panels should be trimmed for (:func:`max_fold_deg`).
        panels: the panels as made (:func:`fabgen.fabrication.made.build_panels`).
        cap: rad, the driver fold they are trimmed for.
        layout: the laser sheets (:func:`fabgen.export.sheet_layout.laser_layout`); None
            without dxf.
        contours: :func:`fabgen.export.sheet_drawing.cut_contours` (None where pieces are
            cut whole).
        strips: the flexure strips (``hinge: flexure`` with STEP or STL), else None.
        problems: what makes the design unbuildable without a sweep (a trim short of the
            designed fold), as ``make``'s verdict will find it.
    """

    coefficients: np.ndarray
    glue: GlueSides
    gap: float
    wanted: float
    panels: PanelSolids
    cap: float
    layout: SheetLayout | None = None
    contours: list | None = None
    strips: FlexureStrips | None = None
    problems: list[str] = field(default_factory=list)


def fabrication_plan(
    plan: Plan, formats: set[str], progress: Progress | None = None, notes: bool = True
) -> Fabrication:
    """The refusals of the thick panels and (with ``dxf``) of the laser sheets, as ``make``
    and ``check`` both meet them: panels that keep no back, flexure strips the panels
    cannot carry (``flexure`` with STEP or STL), a piece that overlaps itself in the plane
    or does not fit the sheet, no room for a parts list, cut contours that run into each
    other. Warnings (a ``max_fold_angle`` the trim cannot reach) go to the plan's.

    Args:
        plan: from :func:`fabgen.design.build` or :func:`fabgen.design.preflight`.
        formats: the files to be written (the layout only for ``dxf``).
        notes: also the warnings and problems, with the thickness that would mend them
            (not for a check that only asks whether it is refused).

    Raises:
        GeometryError: the first of them.
    """
    from fabgen.fabrication.glue import UNFOLD_FLOOR_DEG, glue_sides
    from fabgen.fabrication.made import build_panels, refuse_vanishing_backs

    fab = plan.loaded.config.fabrication
    cp, timings = plan.cp, plan.timings
    sign = float(np.sign(cp.fold_angle[cp.driver_edge]))
    gap = 0.0 if fab.hinge == "scored" else fab.hinge_gap
    wanted = np.radians(max_fold_deg(fab))
    with timed(timings, "panels", progress):
        # the fold angles without placing faces (worked out by the build, where it did)
        unsigned = plan.coefficients
        coeff = sign * (structure_coefficients(cp) if unsigned is None else unsigned)
        # the wedges at glue lines do not depend on the thickness: sampled once; the
        # solver works out the fold coefficients again, so only where there is glue
        solve = motion_solver(cp) if len(cp.glue) else _no_glue_solver
        glue = glue_sides(cp, solve, wanted, low=np.radians(UNFOLD_FLOOR_DEG))
        panels, cap = build_panels(cp, coeff, fab.thickness, gap, wanted, fab.hinge, glue)

        def fold_for(thickness: float) -> np.ndarray:  # the trim of panels that thick
            trimmed = build_panels(cp, coeff, thickness, gap, wanted, fab.hinge, glue)
            return fold_angles(coeff, [trimmed[1]])[0]

        at_cap = fold_angles(coeff, [cap])[0]
        refuse_vanishing_backs(cp, at_cap, fab.thickness, gap, fab.kerf, fold_for)
    made = Fabrication(coeff, glue, gap, wanted, panels, cap)
    if notes and cap < wanted and fab.max_fold_angle is not None:
        plan.warnings.append(_cap_warning(plan, coeff, gap, cap, glue))
    if notes:
        made.problems += _short_trim(plan, made)
    if fab.hinge == "flexure" and formats & {"step", "stl", "3mf"}:
        made.strips = flexure_strips_of(plan, panels)
    if "dxf" in formats:
        lay_out_sheets(plan, made, progress)
    return made


def flexure_strips_of(plan: Plan, panels: PanelSolids) -> FlexureStrips:
    """The printed strips across the creases (``hinge: flexure``), or the refusal naming the
    key where the panels cannot carry them."""
    from fabgen.fabrication.solids import flexure_strips

    fab = plan.loaded.config.fabrication
    if not fab.hinge_layer < fab.thickness:
        raise GeometryError(
            "fabrication.hinge_layer",
            f"a {fab.hinge_layer:g} mm flexure layer does not fit in {fab.thickness:g} mm "
            "panels: use a thinner hinge_layer or thicker panels",
        )
    try:
        return flexure_strips(plan.cp, panels, fab.hinge_layer)
    except ValueError as err:  # a gap or panels the strips cannot bridge
        raise GeometryError("fabrication.hinge_gap", str(err)) from err


def _no_glue_solver(angles: np.ndarray):
    """:func:`glue_sides` asks a pattern without glue for no motion."""
    raise AssertionError("a pattern without glue line needs no motion for its glue sides")


def lay_out_sheets(plan: Plan, made: Fabrication, progress: Progress | None) -> None:
    """The laser layout and the cut contours of ``made``, checked (sets both)."""
    from fabgen.export.sheet_drawing import cut_contours
    from fabgen.export.sheet_layout import laser_layout

    fab = plan.loaded.config.fabrication
    with timed(plan.timings, "layout", progress):
        made.layout = laser_layout(
            plan.cp, list(fab.sheet), fab.kerf, fab.hinge, fab.labels, made.panels
        )
        made.contours = cut_contours(plan.cp, made.layout, fab.hinge, made.panels)


def _short_trim(plan: Plan, made: Fabrication) -> list[str]:
    """The trim short of the designed fold: every mountain crease then closes past its trim
    in the designed state, which ``make``'s sweep finds (the hinge rule) and calls
    unbuildable; said here without the sweep, with the thickness the trim can reach it at."""
    from fabgen.fabrication.verdict import cap_reaching_thickness

    cp, fab = plan.cp, plan.loaded.config.fabrication
    designed = abs(float(cp.fold_angle[cp.driver_edge]))
    if made.cap >= designed - 1e-9 or not np.any(cp.assignment == "M"):
        return []
    thinner = cap_reaching_thickness(
        cp, made.coefficients, made.gap, designed, fab.thickness, made.glue
    )
    fix = (
        f"{thinner:g} mm panels can be trimmed for it"
        if thinner is not None
        else "no thinner panels tried can be trimmed for it"
    )
    return [
        f"fabrication.thickness: {fab.thickness:g} mm panels can be trimmed for "
        f"{np.degrees(made.cap):.1f} degrees of fold at most, short of the designed "
        f"{np.degrees(designed):.4g}, so they collide in the designed state ({fix})"
    ]


def max_fold_deg(fab) -> float:
    """Degrees the panels are trimmed for: ``max_fold_angle``, or by default as far as the
    thickness allows up to ``DEFAULT_MAX_FOLD_DEG``."""
    from fabgen.config.models import DEFAULT_MAX_FOLD_DEG

    return DEFAULT_MAX_FOLD_DEG if fab.max_fold_angle is None else fab.max_fold_angle


def _cap_warning(plan: Plan, coeff: np.ndarray, gap: float, cap: float, glue) -> str:
    """The warning for a ``max_fold_angle`` the panels cannot be trimmed for, with the
    largest thickness that can (checked by the trim itself)."""
    from fabgen.fabrication.verdict import cap_reaching_thickness

    fab = plan.loaded.config.fabrication
    wanted = np.radians(fab.max_fold_angle)
    thinner = cap_reaching_thickness(plan.cp, coeff, gap, wanted, fab.thickness, glue)
    fix = f"{thinner:g} mm panels can be" if thinner is not None else "no thinner panels tried can"
    return (
        f"fabrication.max_fold_angle: {fab.thickness:g} mm panels can be trimmed for "
        f"{np.degrees(cap):.1f} degrees of fold at most, not {fab.max_fold_angle:g} "
        f"({fix} trimmed for {fab.max_fold_angle:g}; wider panels fold further too)"
    )
