"""A design built in memory: config -> curve -> pattern -> motion, and the pre-flight.

:func:`build` gives the :class:`Plan` that ``make`` writes files from; :func:`preflight`
meets every refusal ``make`` would, without a solid or a file (the thick panels and sheets
through :func:`~fabgen.fabrication_plan.fabrication_plan`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np

from fabgen.config import LoadedConfig
from fabgen.fabrication_plan import Fabrication, fabrication_plan
from fabgen.geometry.curves import (
    bspline_chords,
    bspline_evaluate,
    bspline_parameters,
    bspline_points,
    clean_polyline,
    helix_chords,
    helix_points,
    resample_polyline,
)
from fabgen.geometry.errors import GeometryError
from fabgen.geometry.locate import vertex_column
from fabgen.geometry.mesh import CreasePattern, Motion, topology
from fabgen.geometry.patterns import Built, build_cellular, build_tessellation, build_zigzag
from fabgen.geometry.ribbon import RibbonFrames, ruling_alternation
from fabgen.geometry.strip import build_strip
from fabgen.kinematics.assembly import fold_angles, fold_structure, structure_coefficients
from fabgen.kinematics.degree4 import KinematicsError
from fabgen.kinematics.motion import FoldedStates, assemble
from fabgen.timing import Progress, timed
from fabgen.verify import model_proportions

__all__ = [
    "FABRICATION_FORMATS",
    "MOTION_RANGE_DEG",
    "Checks",
    "Fabricated",
    "Plan",
    "SampledCurve",
    "build",
    "build_pattern",
    "dense_curve",
    "kinematics_refusal",
    "later_stages",
    "preflight",
    "sampled_curve",
]

#: Crease fold angles of the motion states: from near flat to near fully folded.
MOTION_RANGE_DEG = (2.0, 178.0)


@dataclass
class Plan:
    """A design built in memory, not yet written."""

    loaded: LoadedConfig
    points: np.ndarray
    cp: CreasePattern
    folded: FoldedStates
    warnings: list[str]
    timings: dict[str, float] = field(default_factory=dict)
    figures: dict[str, Any] = field(default_factory=dict)
    #: the thick panels and sheets, checked (:func:`fabrication_plan`); None until then
    fabrication: Fabrication | None = None
    #: ``(e,)`` :func:`structure_coefficients` (unsigned), where the build worked them out
    coefficients: np.ndarray | None = None
    #: the checks read back from the FOLD text (:func:`fabgen.pipeline.fold_checks`)
    checks: Checks | None = None
    #: the interference sweep and verdict (:func:`fabgen.pipeline.fabricated`)
    fabricated: Fabricated | None = None

    @cached_property
    def designed_transforms(self) -> tuple[np.ndarray, np.ndarray]:
        """``(1, f, 3, 3)`` rotations and ``(1, f, 3)`` translations (mm) of every face in
        the designed state, computed once for the solids, the glTF and the deployed box."""
        from fabgen.fabrication.panels import face_transforms

        return face_transforms(self.cp.vertices_2d, self.cp.faces, self.cp.vertices_3d[None])

    @cached_property
    def motion_transforms(self) -> tuple[np.ndarray, np.ndarray]:
        """``(s, f, 3, 3)`` rotations and ``(s, f, 3)`` translations (mm) of every face in
        each motion state (:func:`~fabgen.fabrication.panels.face_transforms`), computed
        once for the interference sweep and the glTF animation."""
        from fabgen.fabrication.panels import face_transforms

        return face_transforms(self.cp.vertices_2d, self.cp.faces, self.folded.motion.vertices)

    @cached_property
    def dense(self) -> np.ndarray:
        """``dense_curve`` of the config, read-only, computed once for pictures and page."""
        curve = dense_curve(self.loaded)
        curve.flags.writeable = False
        return curve


@dataclass(frozen=True)
class Checks:
    """A design's checks, read back from its FOLD file.

    Attributes:
        text: the FOLD file's bytes (ASCII JSON), as written.
        document: the FOLD document parsed back from ``text``.
        figures: the figures and checks of ``report.json`` measured on it.
    """

    text: bytes
    document: dict[str, Any]
    figures: dict[str, Any]


@dataclass(frozen=True)
class Fabricated:
    """The thick panels swept over the motion, and the verdict.

    Attributes:
        figures: the report's fabrication figures (verdict, free range, folded box...).
        interference: the sweep (:class:`fabgen.fabrication.interference.InterferenceResult`).
        deployed_extent_mm: ``(3,) float``: the panels' box in the designed state.
    """

    figures: dict[str, Any]
    interference: Any
    deployed_extent_mm: np.ndarray


@dataclass(frozen=True)
class SampledCurve:
    """The curve as the pattern is built on it.

    Attributes:
        points: ``(k, 3) float, mm``: the cleaned polyline.
        tangents: ``(k - 1, 3) float``: its unit edge directions to round-off, where the
            curve gives them more exactly than the differences of the rounded points do
            (``helix_chords``, ``bspline_chords``); None for polylines, or where cleaning
            dropped points.
        warnings: what cleaning did.
    """

    points: np.ndarray
    tangents: np.ndarray | None
    warnings: list[str]


def sampled_curve(loaded: LoadedConfig) -> SampledCurve:
    """The curve of a config, sampled and cleaned, with its exact chords where it has them."""
    curve = loaded.config.curve
    if curve.type == "helix":
        pts = helix_points(curve.radius, curve.pitch, curve.turns, curve.samples)
        chords = helix_chords(curve.radius, curve.pitch, curve.turns, curve.samples)
    elif curve.type == "bspline":
        ctrl = np.asarray(curve.control_points)
        u = bspline_parameters(ctrl, curve.degree, curve.samples)
        pts = bspline_evaluate(ctrl, curve.degree, u)
        chords = bspline_chords(ctrl, curve.degree, u)
    else:
        read = curve.type in ("csv", "file")  # points the loader read from a file
        key = "curve.path" if read else "curve.points"
        given = loaded.points if read else np.asarray(curve.points, dtype=float)
        given, warnings = clean_polyline(given, key)
        if curve.samples is None:
            return SampledCurve(given, None, warnings)
        cleaned, more = clean_polyline(resample_polyline(given, curve.samples), key)
        return SampledCurve(cleaned, None, warnings + more)
    cleaned, warnings = clean_polyline(pts, "curve.samples")
    return SampledCurve(cleaned, chords if len(cleaned) == len(pts) else None, warnings)


def build(
    loaded: LoadedConfig, progress: Progress | None = None, formats: list[str] | None = None
) -> Plan:
    """Build the pattern and its motion (``motion.steps`` states) in memory.

    Args:
        formats: the files to be written (what a refusal advises must pass the stages they
            need); default ``output.formats`` of the config.

    Raises:
        GeometryError: the design cannot be built as configured (also where the
            kinematics refuses the pattern: :func:`kinematics_refusal`).
    """
    return _build(loaded, progress, whole_motion=True, formats=formats)


def _build(
    loaded: LoadedConfig,
    progress: Progress | None,
    whole_motion: bool,
    formats: list[str] | None = None,
) -> Plan:
    """:func:`build`; without ``whole_motion`` only the designed state is folded (every
    kinematic refusal comes from the fold coefficients, the same for one state or many)."""
    timings: dict[str, float] = {}
    with timed(timings, "curve", progress):
        sampled = sampled_curve(loaded)
        points, warnings = sampled.points, list(sampled.warnings)
    with timed(timings, "pattern", progress):
        later = later_stages(loaded, points, formats)
        built = build_pattern(loaded, points, sampled.tangents, later)
        warnings += _alternation_warnings(loaded, built.frames)
    with timed(timings, "kinematics", progress):
        plan = _folded_plan(loaded, points, built.cp, whole_motion)
    plan.warnings, plan.timings, plan.figures = warnings, timings, built.figures
    return plan


def _folded_plan(loaded: LoadedConfig, points: np.ndarray, cp: CreasePattern, whole: bool) -> Plan:
    """The plan of a crease pattern, folded over the whole motion or (not ``whole``) only in
    its designed state."""
    coefficients = None
    driver = cp.fold_angle[cp.driver_edge]
    try:
        if whole:
            lo, hi = MOTION_RANGE_DEG
            steps = loaded.config.motion.steps
            angles = np.sign(driver) * np.radians(np.linspace(lo, hi, steps))
            folded = fold_structure(cp, angles)
        elif cp.n_sheets == 1:
            # one sheet folds by its coefficients (where every kinematic refusal comes
            # from): worked out once, for the designed state and the thick panels
            coefficients = structure_coefficients(cp)
            folded = _designed_state(cp, coefficients)
        else:  # glued sheets: their order and ratios are refused as make meets them
            folded = fold_structure(cp, np.array([driver]))
    except KinematicsError as err:
        raise kinematics_refusal(cp, err) from err
    plan = Plan(loaded, points, cp, folded, [])
    plan.coefficients = coefficients
    return plan


def later_stages(
    loaded: LoadedConfig, points: np.ndarray, formats: list[str] | None = None
) -> Callable[[CreasePattern], GeometryError | None]:
    """The stages after the pattern (kinematics, and for the fabrication formats the thick
    panels and sheets) as a check of a crease pattern: its first refusal, or None. The
    pattern builders run it on the widths and fold angles a refusal would advise, so that
    what is advised passes the whole pre-flight (:data:`fabgen.geometry.advice.Later`)."""
    wanted = set(formats or loaded.config.output.formats)

    def refusal(cp: CreasePattern) -> GeometryError | None:
        try:
            plan = _folded_plan(loaded, points, cp, whole=False)
            if wanted & FABRICATION_FORMATS:
                fabrication_plan(plan, wanted, notes=False)
        except GeometryError as err:
            return err
        return None

    return refusal


def _designed_state(cp: CreasePattern, coefficients: np.ndarray) -> FoldedStates:
    """The one-sheet pattern folded to its designed state by its fold ``coefficients``,
    with its closure residual (:func:`fabgen.kinematics.motion.assemble`)."""
    driver = np.array([cp.fold_angle[cp.driver_edge]])
    fold = fold_angles(coefficients, driver)
    verts, closure = assemble(cp, topology(cp.faces, cp.n_vertices), fold)
    return FoldedStates(Motion(driver, verts, fold), closure)


def preflight(
    loaded: LoadedConfig, progress: Progress | None = None, formats: list[str] | None = None
) -> Plan:
    """Every refusal ``make`` would raise, in the order it meets them, without writing a
    file or building a solid: curve, rulings, widths, slivers, kinematics; then for the
    fabrication formats the thick panels, and for ``dxf`` the laser layout and the cut
    contours (:func:`fabrication_plan`).

    Args:
        formats: the files ``make`` would write; default ``output.formats`` of the config.

    Returns:
        The plan, with only the designed state folded (``folded`` holds one state) and its
        :attr:`Plan.fabrication` where the formats need one.

    Raises:
        GeometryError: the first design refusal, as ``make`` would raise it.
    """
    plan = _build(loaded, progress, whole_motion=False, formats=formats)
    wanted = set(formats or loaded.config.output.formats)
    if wanted & FABRICATION_FORMATS:
        plan.fabrication = fabrication_plan(plan, wanted, progress)
    return plan


#: A model farther than this many times its size from the origin, or with panels this many
#: times thinner than it, has round-off enough to explain a kinematic refusal.
FAR_OUT = 100.0
THIN = 1000.0


def kinematics_refusal(cp: CreasePattern, err: KinematicsError) -> GeometryError:
    """A refusal by the kinematics of a pattern the geometry built, naming what to change.

    The geometry builds exact one-DOF patterns, so the kinematics refuses one only where the
    model's round-off outgrows its tolerances (or on a bug): say which of the model's
    proportions makes its round-off large, and so which key to change.
    """
    reach, thin = model_proportions(cp.vertices_2d, cp.vertices_3d[None], cp.faces)
    text = f"the folding motion cannot be followed: {err}"
    at = None if err.vertex is None else vertex_column(cp, err.vertex)
    span = None if at is None else (at, at)
    if reach > FAR_OUT:
        return GeometryError(
            "curve",
            f"{text}. The model lies {reach:.3g} times its own size from the origin, where "
            "its coordinates keep too few digits: move the curve nearer the origin",
            span=span,
        )
    if thin > THIN:
        return GeometryError(
            "pattern",
            f"{text}. Its thinnest panel is {thin:.3g} times thinner than the model, which "
            "multiplies its round-off",  # wider panels may be refused as non-convex: no advice
            span=span,
        )
    return GeometryError(
        "pattern",
        f"{text}. This pattern is neither far from the origin nor thin, so this is a fabgen "
        "bug: please report it with this config",
        span=span,
    )


def dense_curve(loaded: LoadedConfig) -> np.ndarray:
    """The input curve finely sampled (the given points for polylines), for distances to it."""
    curve = loaded.config.curve
    if curve.type == "helix":
        return helix_points(curve.radius, curve.pitch, curve.turns, 16 * curve.samples)
    if curve.type == "bspline":
        return bspline_points(np.asarray(curve.control_points), curve.degree, 16 * curve.samples)
    read = curve.type in ("csv", "file")  # a file curve's points are within TOLERANCE_MM
    given = loaded.points if read else np.asarray(curve.points, dtype=float)
    return clean_polyline(given, "curve")[0]


def build_pattern(
    loaded: LoadedConfig,
    points: np.ndarray,
    tangents: np.ndarray | None = None,
    later: Callable[[CreasePattern], GeometryError | None] | None = None,
) -> Built:
    """The crease pattern of the configured type along the sampled curve (and its exact
    tangents, if it has them: :class:`SampledCurve`); ``later``: the stages after it, which
    what a refusal advises must pass too (:func:`later_stages`)."""
    p = loaded.config.pattern
    fold = np.radians(p.fold_angle)
    if p.type == "strip":
        cp, frames = build_strip(points, fold, p.width, p.side, tangents=tangents, later=later)
        return Built(cp, frames)
    if p.type == "zigzag":
        curve = dense_curve(loaded)
        return build_zigzag(points, fold, p.width, p.side, p.amplitude, curve, tangents, later)
    if p.type == "tessellation":
        left, right = list(p.strips_left), list(p.strips_right)
        return build_tessellation(points, fold, p.side, left, right, p.amplitude, tangents, later)
    cells = (1, 1) if p.type == "cylinder" else (p.cells[0], p.cells[1])
    return build_cellular(points, fold, p.side, cells, p.width_a, p.width_b, tangents, later)


#: Period-2 swing of the ruling angles (degrees) above which the user is told why.
ALTERNATION_WARN_DEG = 5.0


def _alternation_warnings(loaded: LoadedConfig, frames: RibbonFrames) -> list[str]:
    p = loaded.config.pattern
    if p.type == "zigzag" or getattr(p, "amplitude", 0) > 0:
        return []  # a zig-zag's rulings alternate by design
    swing, vertex = ruling_alternation(frames)
    if swing <= ALTERNATION_WARN_DEG:
        return []
    text = (
        f"the rulings alternate by up to {swing:.1f} degrees from one vertex to the next "
        f"(largest at crease vertex {vertex}): the curve's torsion changes abruptly there, "
        "which narrows the widths that work"
    )
    curve = loaded.config.curve
    if curve.type == "bspline" and curve.degree <= 3:
        text += (
            f"; a degree-{curve.degree} B-spline's torsion jumps at every knot, "
            "curve.degree: 5 gives smooth rulings"
        )
    return [text]


#: Outputs that need the thick panels (and so the interference sweep).
FABRICATION_FORMATS = {"dxf", "step", "stl", "html", "3mf", "glb"}
