"""The one pipeline: config -> curve -> pattern mesh -> motion -> checks -> files."""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np

from fabgen.config import LoadedConfig
from fabgen.export.fold import fold_document, fold_text
from fabgen.export.report import write_report_json
from fabgen.export.staging import staged_output
from fabgen.export.svg import crease_pattern_svg
from fabgen.fabrication_plan import (
    Fabrication,
    fabrication_plan,
    flexure_strips_of,
    lay_out_sheets,
    max_fold_deg,
)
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
from fabgen.geometry.mesh import CreasePattern, topology
from fabgen.geometry.patterns import Built, build_cellular, build_tessellation, build_zigzag
from fabgen.geometry.ribbon import RibbonFrames, ruling_alternation
from fabgen.geometry.strip import build_strip
from fabgen.kinematics.assembly import (
    fold_angles,
    fold_structure,
    structure_coefficients,
)
from fabgen.kinematics.degree4 import KinematicsError
from fabgen.kinematics.motion import FoldedStates
from fabgen.verify import fold_figures, model_proportions, read_fold_text, tolerance_warnings

__all__ = [
    "FABRICATION_FORMATS",
    "MOTION_RANGE_DEG",
    "Fabrication",
    "Plan",
    "Result",
    "SampledCurve",
    "build",
    "build_pattern",
    "dense_curve",
    "fabrication_plan",
    "kinematics_refusal",
    "later_stages",
    "make",
    "max_fold_deg",
    "planned_files",
    "preflight",
    "sample_curve",
    "sampled_curve",
]

#: Crease fold angles of the motion states: from near flat to near fully folded.
MOTION_RANGE_DEG = (2.0, 178.0)

Progress = Callable[[str], None]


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

    @cached_property
    def dense(self) -> np.ndarray:
        """``dense_curve`` of the config, read-only, computed once for pictures and page."""
        curve = dense_curve(self.loaded)
        curve.flags.writeable = False
        return curve


@dataclass
class Result:
    """What ``make`` wrote and measured."""

    output_dir: Path
    files: list[Path]
    report: dict[str, Any]


@contextmanager
def _timed(timings: dict[str, float], stage: str, progress: Progress | None) -> Iterator[None]:
    if progress:
        progress(stage)
    start = time.perf_counter()
    yield
    timings[stage] = round(time.perf_counter() - start, 6)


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
        key = "curve.path" if curve.type == "csv" else "curve.points"
        given = loaded.points if curve.type == "csv" else np.asarray(curve.points, dtype=float)
        given, warnings = clean_polyline(given, key)
        if curve.samples is None:
            return SampledCurve(given, None, warnings)
        cleaned, more = clean_polyline(resample_polyline(given, curve.samples), key)
        return SampledCurve(cleaned, None, warnings + more)
    cleaned, warnings = clean_polyline(pts, "curve.samples")
    return SampledCurve(cleaned, chords if len(cleaned) == len(pts) else None, warnings)


def sample_curve(loaded: LoadedConfig) -> tuple[np.ndarray, list[str]]:
    """The curve of a config as a cleaned polyline ``(k, 3) float, mm`` and its warnings."""
    sampled = sampled_curve(loaded)
    return sampled.points, sampled.warnings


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
    with _timed(timings, "curve", progress):
        sampled = sampled_curve(loaded)
        points, warnings = sampled.points, list(sampled.warnings)
    with _timed(timings, "pattern", progress):
        later = later_stages(loaded, points, formats)
        built = build_pattern(loaded, points, sampled.tangents, later)
        warnings += _alternation_warnings(loaded, built.frames)
    with _timed(timings, "kinematics", progress):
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
    from fabgen.geometry.mesh import Motion
    from fabgen.kinematics.motion import assemble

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
    given = loaded.points if curve.type == "csv" else np.asarray(curve.points, dtype=float)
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


def make(
    loaded: LoadedConfig,
    output_dir: Path | None = None,
    progress: Progress | None = None,
    formats: list[str] | None = None,
) -> Result:
    """Build a design, check it from its own files, and write them all or nothing.

    Files go to a staging folder first and are moved into ``output_dir`` only when every one
    is complete, so a failure leaves earlier results as they were.

    Args:
        formats: the files to write; default ``output.formats`` of the config.
    """
    plan = build(loaded, progress, formats)
    target = Path(output_dir) if output_dir is not None else loaded.output_dir
    name = loaded.name
    formats = set(formats or loaded.config.output.formats)
    if formats & FABRICATION_FORMATS:  # its refusals before anything is swept or written
        plan.fabrication = fabrication_plan(plan, formats, progress)
    timings = plan.timings
    with staged_output(target) as stage:
        with _timed(timings, "fold", progress):
            text = fold_text(fold_document(plan.cp, _with_magnitudes(plan.folded), name))
            if "fold" in formats:
                (stage / f"{name}.fold").write_text(text, encoding="utf-8")
        with _timed(timings, "checks", progress):
            # the checks read the very bytes that are (or would be) written
            doc = read_fold_text(text)  # parsed once: the checks and the page read it
            figures = fold_figures(doc, loaded.config.pattern.fold_angle)
        if "svg" in formats:
            with _timed(timings, "svg", progress):
                svg = crease_pattern_svg(plan.cp, name)
                (stage / f"{name}_cp.svg").write_text(svg, encoding="utf-8")
        _write_pictures(plan, stage, formats, progress)
        if formats & FABRICATION_FORMATS:
            figures.update(fabricate(plan, stage, formats, progress))
        report = _report(plan, figures)
        if "json" in formats:
            write_report_json(stage / "report.json", report)
        if "html" in formats:
            with _timed(timings, "html", progress):
                _write_html(plan, stage, doc, report)
        written = sorted(p.name for p in stage.iterdir())
    return Result(target, [target / n for n in written], report)


#: Outputs that need the thick panels (and so the interference sweep).
FABRICATION_FORMATS = {"dxf", "step", "stl", "html"}


def fabricate(
    plan: Plan, stage: Path, formats: set[str], progress: Progress | None = None
) -> dict[str, Any]:
    """Interference of the thick panels (:attr:`Plan.fabrication`, computed here if the
    plan has none) over the motion, the verdict, and the files to make them.

    Returns:
        The report's fabrication figures.
    """
    from fabgen.fabrication.interference import to_report
    from fabgen.fabrication.made import build_panels
    from fabgen.fabrication.verdict import verdict

    if plan.fabrication is None:
        plan.fabrication = fabrication_plan(plan, formats, progress)
    made = plan.fabrication
    fab = plan.loaded.config.fabrication
    cp, name, timings = plan.cp, plan.loaded.name, plan.timings

    def make_panels(thickness: float):
        return build_panels(
            cp, made.coefficients, thickness, made.gap, made.wanted, fab.hinge, made.glue
        )

    figures: dict[str, Any] = {"fold_cap_deg": float(np.degrees(made.cap))}
    with _timed(timings, "interference", progress):
        result = _sweep_motion(plan, made.panels, np.abs(plan.folded.motion.driver_angle))
        sweep_report = to_report(result)
        judged = verdict(
            cp,
            result,
            fab.thickness,
            float(np.degrees(made.cap)),
            lambda t: make_panels(t)[0],
        )
    figures.update(judged.to_report())
    figures.update(_interference_figures(sweep_report, result))
    if formats & {"step", "stl"} and fab.hinge != "scored":  # a scored sheet is not printed
        _write_solids(plan, stage, formats, made.panels, progress)
    if "dxf" in formats:
        from fabgen.export.dxf import write_laser_files

        if made.layout is None:  # a plan checked without dxf
            lay_out_sheets(plan, made, progress)
        with _timed(timings, "dxf", progress):
            write_laser_files(
                stage,
                cp,
                made.layout,
                name,
                hinge=fab.hinge,
                labels=fab.labels,
                panels=made.panels,
                contours=made.contours,
            )
    return figures


def planned_files(
    loaded: LoadedConfig, formats: list[str] | None = None, plan: Plan | None = None
) -> list[str]:
    """The names of the files ``make`` writes for a config, sorted.

    Args:
        formats: as for :func:`make`; default ``output.formats`` of the config.
        plan: a :func:`preflight` (or :func:`make`) plan of the config, whose laser layout
            gives the number of sheets; without it (or its layout) one is made here.

    Raises:
        GeometryError: as :func:`preflight`, where the sheets must be laid out to count them.
    """
    wanted = set(formats or loaded.config.output.formats)
    name, hinge = loaded.name, loaded.config.fabrication.hinge
    singles = {
        "fold": [f"{name}.fold"],
        "svg": [f"{name}_cp.svg"],
        "png": [f"{name}_motion.png"],
        "gif": [f"{name}_motion.gif"],
        "json": ["report.json"],
        "html": ["report.html"],
    }
    if hinge != "scored":  # a scored sheet is not printed
        singles["step"] = [f"{name}.step", f"{name}_flat.step"]
        singles["stl"] = [f"{name}_flat.stl", f"{name}_folded.stl"]
    files = [f for kind in wanted for f in singles.get(kind, [])]
    if "dxf" in wanted:
        if plan is None or plan.fabrication is None or plan.fabrication.layout is None:
            plan = preflight(loaded, formats=sorted(wanted))
        assert plan.fabrication is not None and plan.fabrication.layout is not None
        kinds = ("sheet", "membrane") if hinge == "membrane" else ("sheet",)
        for kind in kinds:
            for i in range(plan.fabrication.layout.n_sheets):
                files += [f"{name}_{kind}_{i + 1:02d}.dxf", f"{name}_{kind}_{i + 1:02d}.svg"]
    return sorted(files)


def _sweep_motion(plan: Plan, panels, angles: np.ndarray):
    """:func:`fabgen.fabrication.sweep.sweep_motion` of the plan's pattern and motion."""
    from fabgen.fabrication.sweep import sweep_motion

    return sweep_motion(plan.cp, panels, angles, plan.folded.motion)


def _write_solids(plan: Plan, stage: Path, formats: set[str], panels, progress) -> None:
    """``<name>.step``/``_flat.step`` and ``<name>_flat.stl``/``_folded.stl``."""
    from fabgen.fabrication.panels import face_transforms, place_panels
    from fabgen.fabrication.solids import panel_names, sheet_colors

    cp, name, fab = plan.cp, plan.loaded.name, plan.loaded.config.fabrication
    rot, tr = face_transforms(cp.vertices_2d, cp.faces, cp.vertices_3d[None])
    designed = place_panels(panels, rot, tr)[0]
    strips = None
    if fab.hinge == "flexure":  # checked with the panels (fabrication_plan)
        made = plan.fabrication
        strips = made.strips if made is not None and made.strips is not None else None
        if strips is None:
            strips = flexure_strips_of(plan, panels)
    if "step" in formats:
        from fabgen.export.step import step_assembly_files

        with _timed(plan.timings, "step", progress):
            step_assembly_files(
                stage,
                name,
                designed,
                panels.vertices,
                panel_names(range(cp.n_faces)),
                sheet_colors(cp.face_sheet),
                strips,
            )
    if "stl" in formats:
        from fabgen.export.stl import stl_files

        with _timed(plan.timings, "stl", progress):
            stl_files(
                stage,
                name,
                panels.vertices,
                designed,
                None if strips is None else strips.vertices,
            )


def _interference_figures(flat: dict[str, Any], result) -> dict[str, Any]:
    """The sweep in report.json: headline figures on top, the per-state lists nested."""
    designed = result.designed_angle_deg
    free = flat["collision_free_range_deg"]
    return {
        "collision_free_range_deg": free,
        "designed_state_collides": free is None or not free[0] <= designed <= free[1],
        "first_collision": flat["first_collision"],
        "folded_extent_mm": flat["folded_extent_mm"],
        "folded_volume_cm3": flat["folded_volume_cm3"],
        "interference": {
            "collision_free_range_deg": free,
            "states_deg": [float(a) for a in result.angles_deg],
            "min_clearance_mm": flat["min_clearance_mm"],
            "colliding_states_deg": flat["interference_states_deg"],
            "colliding_pairs": flat["colliding_pairs"],
        },
    }


def _write_html(plan: Plan, stage: Path, fold_doc: dict[str, Any], report: dict[str, Any]) -> None:
    """``report.html``: the fold to look at, the checks, the files, the config.

    Args:
        fold_doc: the FOLD document as read back from its text (not modified).
    """
    from fabgen.export.html import report_html

    files = sorted({p.name for p in stage.iterdir()} | {"report.html"})
    svg_path = stage / f"{plan.loaded.name}_cp.svg"
    svg = (
        svg_path.read_text(encoding="utf-8")
        if svg_path.exists()
        else crease_pattern_svg(plan.cp, plan.loaded.name)
    )
    page = report_html(
        fold_doc,
        report,
        svg,
        plan.loaded.path.read_text(encoding="utf-8"),
        files,
        curve=plan.dense.tolist(),
    )
    (stage / "report.html").write_text(page, encoding="utf-8")


def _write_pictures(plan: Plan, stage: Path, formats: set[str], progress: Progress | None):
    """``<name>_motion.png`` (a strip of states) and ``<name>_motion.gif`` (the fold)."""
    if not formats & {"png", "gif"}:
        return
    from fabgen.export.pictures import curve_in_states, motion_gif, motion_strip_png

    name, motion = plan.loaded.name, _with_magnitudes(plan.folded)
    carried = curve_in_states(plan.cp, motion, plan.dense)  # once for both pictures
    if "png" in formats:
        with _timed(plan.timings, "png", progress):
            motion_strip_png(plan.cp, motion, stage / f"{name}_motion.png", carried=carried)
    if "gif" in formats:
        with _timed(plan.timings, "gif", progress):
            motion_gif(plan.cp, motion, stage / f"{name}_motion.gif", carried=carried)


def _with_magnitudes(folded: FoldedStates):
    """The motion with driver angles as unsigned crease fold angles, as the FOLD file states."""
    m = folded.motion
    return type(m)(np.abs(m.driver_angle), m.vertices, m.fold_angle)


#: Order of the figures in ``report.json`` after name and pattern.
REPORT_KEYS = (
    "panels",
    "vertices",
    "sheets",
    "dof",
    "fold_angle_deg",
    "motion_range_deg",
    "max_kawasaki_error_deg",
    "max_isometry_error",
    "max_planarity_error_mm",
    "max_closure_error_mm",
    "max_glue_gap_mm",
    "max_angle_defect_deg",
    "max_degree4_error",
    "max_crease_angle_error_deg",
    "max_fold_angle_mismatch_deg",
    "dof_smallest_singular_value",
    "dof_fold_angle_deg",
    "tolerances",
    "max_curve_deviation_mm",
    "strip_widths_mm",
    "fold_cap_deg",
    "collision_free_range_deg",
    "designed_state_collides",
    "designed_collision",
    "largest_collision_free_thickness_mm",
    "first_collision",
    "folded_extent_mm",
    "folded_volume_cm3",
    "interference",
)


def _report(plan: Plan, figures: dict[str, Any]) -> dict[str, Any]:
    size = float(np.ptp(plan.cp.vertices_3d, axis=0).max())
    figures = dict(figures, **plan.figures)
    figures["max_closure_error_mm"] = float(plan.folded.closure_error.max())
    failures = tolerance_warnings(figures, size)
    return {
        "name": plan.loaded.name,
        "pattern": plan.loaded.config.pattern.type,
        **{k: figures[k] for k in REPORT_KEYS if k in figures},
        "curve_samples": int(len(plan.points) - 1),
        "checks_passed": not failures,
        # None where no fabrication file was asked for (no panels were swept)
        "buildable": figures.get("buildable"),
        "fabrication_problems": figures.get("fabrication_problems", []),
        "warnings": plan.warnings + failures,
        "timings_s": plan.timings,
    }
