"""The one pipeline: config -> curve -> pattern mesh -> motion -> checks -> files.

The design in memory (:class:`Plan`, :func:`build`, :func:`preflight`) is built in
:mod:`fabgen.design`; this module writes its files (:func:`make`) and says which
(:func:`planned_files`).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from fabgen.atomic import write_file
from fabgen.config import LoadedConfig
from fabgen.design import (
    FABRICATION_FORMATS,
    MOTION_RANGE_DEG,
    Checks,
    Fabricated,
    Plan,
    SampledCurve,
    build,
    build_pattern,
    dense_curve,
    kinematics_refusal,
    later_stages,
    preflight,
    sampled_curve,
)
from fabgen.export.fold import fold_file_text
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
from fabgen.kinematics.motion import FoldedStates
from fabgen.timing import Progress, timed
from fabgen.verify import fold_figures, read_fold_arrays, tolerance_warnings

__all__ = [
    "FABRICATION_FORMATS",
    "MOTION_RANGE_DEG",
    "Checks",
    "Fabricated",
    "Fabrication",
    "Plan",
    "Result",
    "SampledCurve",
    "build",
    "build_pattern",
    "dense_curve",
    "fabricated",
    "fabrication_plan",
    "fold_checks",
    "kinematics_refusal",
    "later_stages",
    "make",
    "max_fold_deg",
    "planned_files",
    "preflight",
    "report",
    "sampled_curve",
    "write",
]


@dataclass
class Result:
    """What ``make`` wrote and measured."""

    output_dir: Path
    files: list[Path]
    report: dict[str, Any]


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
    return write(build(loaded, progress, formats), output_dir, progress, formats)


def write(
    plan: Plan,
    output_dir: Path | None = None,
    progress: Progress | None = None,
    formats: list[str] | None = None,
) -> Result:
    """Write a built plan's files, all or nothing, as :func:`make` does (which calls it).

    What the plan already holds (its checks, thick panels, sweep) is used, not redone.
    """
    loaded = plan.loaded
    target = Path(output_dir) if output_dir is not None else loaded.output_dir
    name = loaded.name
    formats = set(formats or loaded.config.output.formats)
    if formats & FABRICATION_FORMATS and plan.fabrication is None:
        # its refusals before anything is swept or written
        plan.fabrication = fabrication_plan(plan, formats, progress)
    if "dxf" in formats:
        assert plan.fabrication is not None
        if plan.fabrication.layout is None:  # a plan checked without dxf
            lay_out_sheets(plan, plan.fabrication, progress)
    timings = plan.timings
    with staged_output(target) as stage:
        fold_file = stage / f"{name}.fold" if "fold" in formats else None
        checks = fold_checks(plan, progress, fold_file)
        figures = dict(checks.figures)
        if "svg" in formats:
            with timed(timings, "svg", progress):
                svg = crease_pattern_svg(plan.cp, name)
                write_file(stage / f"{name}_cp.svg", svg)
        _write_pictures(plan, stage, formats, progress)
        if formats & FABRICATION_FORMATS:
            figures.update(fabricated(plan, progress).figures)
            _write_fabrication(plan, stage, formats, progress)
        report_ = report(plan, figures)
        if "json" in formats:
            write_report_json(stage / "report.json", report_)
        if "html" in formats:
            with timed(timings, "html", progress):
                _write_html(plan, stage, checks.document, report_)
        written = sorted(p.name for p in stage.iterdir())
    return Result(target, [target / n for n in written], report_)


def fold_checks(
    plan: Plan, progress: Progress | None = None, fold_file: Path | None = None
) -> Checks:
    """The plan's FOLD text and the checks read back from those very bytes (kept in the
    plan: computed once); written to ``fold_file``, if given, before the checks run."""
    if plan.checks is not None:
        if fold_file is not None:
            write_file(fold_file, plan.checks.text)
        return plan.checks
    with timed(plan.timings, "fold", progress):
        text = fold_file_text(plan.cp, _with_magnitudes(plan.folded), plan.loaded.name)
        if fold_file is not None:
            write_file(fold_file, text)
    with timed(plan.timings, "checks", progress):
        read = read_fold_arrays(text)  # parsed once: the checks and the page read it
        figures = fold_figures(read, plan.loaded.config.pattern.fold_angle)
    plan.checks = Checks(text, read, figures)
    return plan.checks


def fabricated(plan: Plan, progress: Progress | None = None) -> Fabricated:
    """The thick panels (:attr:`Plan.fabrication`, made here for every fabrication format
    if the plan has none) swept over the motion, and the verdict (kept in the plan).

    Raises:
        GeometryError: as :func:`fabrication_plan`, where the plan had no fabrication yet.
    """
    if plan.fabricated is not None:
        return plan.fabricated
    from fabgen.fabrication.interference import CONTACT_RULE, sweep_motion, to_report
    from fabgen.fabrication.made import build_panels
    from fabgen.fabrication.panels import place_panels
    from fabgen.fabrication.verdict import verdict

    if plan.fabrication is None:
        plan.fabrication = fabrication_plan(plan, set(FABRICATION_FORMATS), progress)
    made = plan.fabrication
    fab = plan.loaded.config.fabrication
    cp = plan.cp

    def make_panels(thickness: float):
        return build_panels(
            cp, made.coefficients, thickness, made.gap, made.wanted, fab.hinge, made.glue
        )

    figures: dict[str, Any] = {"fold_cap_deg": float(np.degrees(made.cap))}
    with timed(plan.timings, "interference", progress):
        motion = plan.folded.motion
        result = sweep_motion(
            cp,
            made.panels,
            np.abs(motion.driver_angle),
            motion,
            plan.motion_transforms,
            made.coefficients,  # worked out for the panels: not again for the bisection
        )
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
    # the tolerance the pairs were judged with, beside the figures it decides
    figures["interference"]["contact_tolerance_mm3"] = result.tol_volume_mm3
    figures["interference"]["contact_tolerance_rule"] = CONTACT_RULE
    rot, tr = plan.designed_transforms
    deployed = np.ptp(place_panels(made.panels, rot, tr)[0].reshape(-1, 3), axis=0)
    plan.fabricated = Fabricated(figures, result, deployed)
    return plan.fabricated


def _write_fabrication(
    plan: Plan, stage: Path, formats: set[str], progress: Progress | None
) -> None:
    """The solids (STEP, STL) and laser sheets (DXF, SVG) of a fabricated plan."""
    made = plan.fabrication
    assert made is not None
    fab = plan.loaded.config.fabrication
    if formats & {"step", "stl", "3mf"} and fab.hinge != "scored":  # a scored sheet: not printed
        _write_solids(plan, stage, formats, made.panels, progress)
    if "glb" in formats:
        with timed(plan.timings, "glb", progress):
            _write_motion_glb(plan, stage, made.panels)
    if "dxf" in formats:
        from fabgen.export.dxf import write_laser_files
        from fabgen.export.laser_style import style_of

        style, notes = style_of(fab.laser, fab.hinge)
        plan.warnings += [w for w in notes if w not in plan.warnings]  # R12's nearest colours
        with timed(plan.timings, "dxf", progress):
            write_laser_files(
                stage,
                plan.cp,
                made.layout,
                plan.loaded.name,
                hinge=fab.hinge,
                labels=fab.labels,
                panels=made.panels,
                contours=made.contours,
                style=style,
            )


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
        singles["3mf"] = [f"{name}.3mf", f"{name}_folded.3mf"]
    singles["glb"] = [f"{name}_motion.glb"]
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


def _write_solids(plan: Plan, stage: Path, formats: set[str], panels, progress) -> None:
    """``<name>.step``/``_flat.step`` and ``<name>_flat.stl``/``_folded.stl``."""
    from fabgen.fabrication.panels import place_panels
    from fabgen.fabrication.solids import panel_names
    from fabgen.palette import sheet_colors

    cp, name, fab = plan.cp, plan.loaded.name, plan.loaded.config.fabrication
    rot, tr = plan.designed_transforms
    designed = place_panels(panels, rot, tr)[0]
    strips = None
    if fab.hinge == "flexure":  # checked with the panels (fabrication_plan)
        made = plan.fabrication
        strips = made.strips if made is not None and made.strips is not None else None
        if strips is None:
            strips = flexure_strips_of(plan, panels)
    if "step" in formats:
        from fabgen.export.step import step_assembly_files

        with timed(plan.timings, "step", progress):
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

        with timed(plan.timings, "stl", progress):
            stl_files(
                stage,
                name,
                panels.vertices,
                designed,
                None if strips is None else strips.vertices,
            )
    if "3mf" in formats:
        from fabgen.export.threemf import threemf_files
        from fabgen.geometry.mesh import topology
        from fabgen.palette import PALETTE

        strip_faces = None
        if strips is not None:  # the two panels each strip joins
            topo = topology(cp.faces, cp.n_vertices)
            strip_faces = np.stack([topo.left_face, topo.right_face], axis=1)[strips.edge]
        with timed(plan.timings, "3mf", progress):
            threemf_files(
                stage,
                name,
                panels.vertices,
                designed,
                panel_names(range(cp.n_faces)),
                cp.face_sheet % len(PALETTE),
                PALETTE,
                None if strips is None else strips.vertices,
                strip_faces,
            )


def _write_motion_glb(plan: Plan, stage: Path, panels) -> None:
    """``<name>_motion.glb``: the panels as made, moved rigidly through the motion's states."""
    from fabgen.export.gltf import write_motion_glb
    from fabgen.fabrication.solids import panel_names
    from fabgen.geometry.mesh import topology
    from fabgen.palette import PALETTE

    cp = plan.cp
    rot, tr = plan.motion_transforms
    rest = plan.designed_transforms
    topo = topology(cp.faces, cp.n_vertices)
    # topology's edges are the pattern's edges in the same order (edges_of_faces)
    kind = np.asarray(cp.assignment).astype(str)
    marked = np.flatnonzero(topo.interior_edge & np.isin(kind, ("M", "V")))
    creases = (topo.left_face[marked], cp.vertices_2d[topo.edges[marked]], kind[marked])
    write_motion_glb(
        stage / f"{plan.loaded.name}_motion.glb",
        panels.vertices,
        rot,
        tr,
        (rest[0][0], rest[1][0]),
        panel_names(range(cp.n_faces)),
        cp.face_sheet % len(PALETTE),
        PALETTE,
        creases,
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
    from fabgen.export.html import write_report_html

    files = sorted({p.name for p in stage.iterdir()} | {"report.html"})
    svg_path = stage / f"{plan.loaded.name}_cp.svg"
    svg = (
        svg_path.read_text(encoding="utf-8")
        if svg_path.exists()
        else crease_pattern_svg(plan.cp, plan.loaded.name)
    )
    write_report_html(
        stage / "report.html",
        fold_doc,
        report,
        svg,
        plan.loaded.as_text(),
        files,
        curve=plan.dense,
        panels=None if plan.fabrication is None else plan.fabrication.panels.vertices,
    )


def _write_pictures(plan: Plan, stage: Path, formats: set[str], progress: Progress | None):
    """``<name>_motion.png`` (a strip of states) and ``<name>_motion.gif`` (the fold), from
    one carried curve and camera, side by side in threads (the same bytes as in one)."""
    keys = [k for k in ("png", "gif") if k in formats]
    if not keys:
        return
    from fabgen.export.pictures import motion_pictures

    times: dict[str, dict[str, float]] = {k: {} for k in keys}  # each written by its thread
    motion_pictures(
        plan.cp,
        _with_magnitudes(plan.folded),
        {k: stage / f"{plan.loaded.name}_motion.{k}" for k in keys},
        curve=lambda: plan.dense,
        timer=lambda key: timed(times[key], key, progress),
    )
    for key in keys:  # in the order they were made in one after the other
        plan.timings.update(times[key])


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


def report(plan: Plan, figures: dict[str, Any]) -> dict[str, Any]:
    """``report.json`` of a plan and its figures (checks, and fabrication where swept)."""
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
