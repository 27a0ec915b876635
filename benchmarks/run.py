#!/usr/bin/env python3
"""Time and memory of every fabgen stage at about 100, 1,000 and 10,000 panels.

    python benchmarks/run.py [--sizes 100,1000,10000] [--runs 3] [--out docs/benchmarks.md]
    python benchmarks/run.py --quick        # ~100 panels, 1 run, ratios on 2 states (the test)

One twisted curve (a quintic B-spline spiral, one turn, radius 180 to 300 mm, rising 360 mm)
carries a Miura-like tessellation (``build_tessellation(points, 90 deg, 1, [w]*k, [w]*k)``)
of ``2 k * samples`` panels; every size has the same outline (24 mm of strips on each side
of the crease) and panels ``w / 3`` thick, only finer. Each size is written as a real YAML
config into a temporary folder and runs in a fresh child process (one after the other, never
two at once), so its max RSS is its own.

Per size and stage (:data:`STAGES`, called directly, as ``fabgen.pipeline.make`` calls and
groups them: the FOLD text parsed once for the checks and the page, PNG and GIF one
``pictures`` stage sharing the carried curve; each timed alone): the median wall time of
``--runs`` runs, and in one more run under ``tracemalloc`` the peak
of Python/numpy allocations above what was held when the stage began; the process max RSS
after each stage. STEP is skipped at 10,000 panels or more. Then the growth factor from each
size to the next, and side-by-side ratios (sizes up to ``--compare-max`` panels):
interference sweep against build123d booleans, STL writer (sorted only for ``flexure``, as
the pipeline) against a bare numpy write, STEP export against build123d's ``export_step``,
closed-form motion against a general Newton solve (``benchmarks/newton.py``).
"""

from __future__ import annotations

import argparse
import datetime
import json
import math
import os
import platform
import resource
import statistics
import subprocess
import sys
import tempfile
import time
import tracemalloc
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np
from baseline import BASELINE_PANELS, GROWTH_LIMIT, bare_build123d, target_lines
from fresh import check_lines, make_lines, time_check, time_make_process

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent

#: Stages in the order ``fabgen.pipeline.make`` runs them; ``before_step`` is all before STEP.
STAGES = [
    ("config", "load_config of the YAML file"),
    ("geometry", "sampled_curve, build_pattern (tessellation), ruling check"),
    ("kinematics", "fold_structure, whole motion (48 states)"),
    ("fold", "fold_file_text, written"),
    ("checks", "read_fold_arrays of the FOLD text + verify.fold_figures"),
    ("svg", "crease_pattern_svg, written"),
    ("pictures", "carried curve once, motion strip PNG + animation GIF (_write_pictures)"),
    ("solids", "trim_cap + panel_solids (thick hexahedra)"),
    ("interference", "interference.sweep_motion: sweep of 48 states, ends bisected, + to_report"),
    ("step", "STEP, designed + flat (step_assembly_files)"),
    ("stl", "STL, flat + folded (stl_files)"),
    ("3mf", "3MF, print plate + designed state (threemf_files)"),
    ("glb", "glTF motion, a node per panel, 48 states (write_motion_glb)"),
    ("dxf", "laser_layout + write_laser_files (labels off at 10,000 panels)"),
    ("report", "report dict + report.json + report.html"),
]
MOTION_STATES = 48
STEP_LIMIT = 10_000  # STEP is skipped from this many panels on (as the issue says)
TARGET_EXPONENT = GROWTH_LIMIT  # issue 19: no stage faster than n^1.05


# --------------------------------------------------------------------------- the design


def spiral_control_points() -> np.ndarray:
    """The one curve: 8 control points of a rising spiral, one turn, radius 180 to 300 mm."""
    t = np.linspace(0.0, 2.0 * np.pi, 8)
    r = np.linspace(180.0, 300.0, 8)
    return np.column_stack([r * np.cos(t), r * np.sin(t), np.linspace(0.0, 360.0, 8)])


def design(panels: int) -> dict[str, Any]:
    """Strips per side ``k``, samples and strip width for about ``panels`` panels."""
    k = max(1, round(2 * (panels / 100) ** 0.3))
    samples = max(2, round(panels / (2 * k)))
    width = 24.0 / k
    return {
        "k": k,
        "samples": samples,
        "width": width,
        # thin enough to be trimmed past the 90 degree design while every board keeps a
        # quarter of its width (panels.MIN_BACK_SHARE): buildable at every size
        "thickness": round(width / 5, 4),
        # the default 0.4 mm membrane gap until panels get too small to keep a back face
        # under it (100,000 panels: 0.6 mm wide, where fabgen check refuses 0.4 mm)
        "hinge_gap": min(0.4, round(2 * width / 15, 4)),
        "panels": 2 * k * samples,
    }


#: Panels up to which the benchmark engraves labels: at 10,000 every panel is too small for
#: its id and their parts list does not fit a sheet (``fabgen make`` refuses it, naming
#: ``fabrication.labels``), so the largest size is cut without them.
LABELS_UP_TO = 5000


def config_yaml(panels: int) -> str:
    d = design(panels)
    ctrl = ",\n".join(f"    [{x:.4f}, {y:.4f}, {z:.4f}]" for x, y, z in spiral_control_points())
    widths = ", ".join([f"{d['width']:g}"] * d["k"])
    return f"""# fabgen benchmark: {d["panels"]} panels on one quintic B-spline spiral
name: bench_{d["panels"]}
curve:
  type: bspline
  degree: 5
  control_points: [
{ctrl}
  ]
  samples: {d["samples"]}
pattern:
  type: tessellation
  fold_angle: 90
  side: 1
  strips_left: [{widths}]
  strips_right: [{widths}]
motion:
  steps: {MOTION_STATES}
fabrication:
  thickness: {d["thickness"]:g}
  hinge_gap: {d["hinge_gap"]:g}
  sheet: [1200, 900]
  labels: {"true" if d["panels"] <= LABELS_UP_TO else "false"}
output:
  dir: out
"""


# --------------------------------------------------------------------------- measuring


class Recorder:
    """Times each stage; with ``memory`` also its tracemalloc peak; always the max RSS."""

    def __init__(self, memory: bool, profile: set[str] | None = None) -> None:
        self.memory = memory
        self.profile = profile or set()
        self.profiles: dict[str, str] = {}
        self.seconds: dict[str, float] = {}
        self.peak: dict[str, int] = {}
        self.rss: dict[str, int] = {}

    @contextmanager
    def __call__(self, stage: str):
        if self.memory:
            base = tracemalloc.get_traced_memory()[0]
            tracemalloc.reset_peak()
        prof = None
        if stage in self.profile or "all" in self.profile:
            import cProfile

            prof = cProfile.Profile()
            prof.enable()
        start = time.perf_counter()
        yield
        self.seconds[stage] = time.perf_counter() - start
        if prof is not None:
            prof.disable()
            self.profiles[stage] = _profile_text(prof)
        if self.memory:
            self.peak[stage] = tracemalloc.get_traced_memory()[1] - base
        self.rss[stage] = max_rss()


def _profile_text(prof, top: int = 25) -> str:
    import io
    import pstats

    buf = io.StringIO()
    stats = pstats.Stats(prof, stream=buf)
    stats.sort_stats("tottime").print_stats(top)
    return buf.getvalue()


def max_rss() -> int:
    """Bytes: the process's max resident set size so far."""
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024


def warm_imports() -> float:
    """Import everything the stages use once, so no stage pays for an import; seconds.

    Not build123d or OCP: ``fabgen make`` never loads them (STEP is written as text), and
    their 270,000 objects would lie under every full collection of the stages' garbage
    collector (0.15 s each, landing in whichever stage starts one). The baseline and the
    comparisons, which need them, run after the stages.
    """
    start = time.perf_counter()
    import ezdxf  # noqa: F401
    import manifold3d  # noqa: F401
    import PIL.Image  # noqa: F401
    import scipy.linalg  # noqa: F401
    import scipy.sparse.csgraph  # noqa: F401
    import shapely  # noqa: F401

    import fabgen.export.dxf  # noqa: F401
    import fabgen.export.html  # noqa: F401
    import fabgen.export.pictures  # noqa: F401
    import fabgen.export.step  # noqa: F401
    import fabgen.export.stl  # noqa: F401
    import fabgen.fabrication.interference  # noqa: F401
    import fabgen.fabrication.layout  # noqa: F401
    import fabgen.fabrication.solids  # noqa: F401

    return time.perf_counter() - start


def run_stages(config: Path, out: Path, rec: Recorder, skip_step: bool) -> dict[str, Any]:
    """Every stage of ``fabgen make`` (all formats), each called and timed on its own."""
    from fabgen import design, pipeline
    from fabgen.atomic import write_file
    from fabgen.config import load_config
    from fabgen.export.dxf import write_laser_files
    from fabgen.export.fold import fold_file_text
    from fabgen.export.report import write_report_json
    from fabgen.export.sheet_layout import laser_layout
    from fabgen.export.svg import crease_pattern_svg
    from fabgen.fabrication.interference import sweep_motion, to_report
    from fabgen.fabrication.made import build_panels
    from fabgen.fabrication.panels import face_transforms
    from fabgen.kinematics.assembly import fold_structure, structure_coefficients
    from fabgen.verify import fold_figures, read_fold_arrays

    out.mkdir(parents=True, exist_ok=True)
    with rec("config"):
        loaded = load_config(config)
    name = loaded.name
    with rec("geometry"):
        sampled = pipeline.sampled_curve(loaded)
        points, warnings = sampled.points, list(sampled.warnings)
        built = pipeline.build_pattern(loaded, points, sampled.tangents)
        warnings += design._alternation_warnings(loaded, built.frames)
    cp = built.cp
    with rec("kinematics"):
        lo, hi = pipeline.MOTION_RANGE_DEG
        sign = float(np.sign(cp.fold_angle[cp.driver_edge]))
        angles = sign * np.radians(np.linspace(lo, hi, loaded.config.motion.steps))
        folded = fold_structure(cp, angles)
    plan = pipeline.Plan(loaded, points, cp, folded, warnings, {}, built.figures)
    with rec("fold"):
        text = fold_file_text(cp, pipeline._with_magnitudes(folded), name)
        write_file(out / f"{name}.fold", text)
    with rec("checks"):
        doc = read_fold_arrays(text)  # as make(): parsed once, for the checks and the page
        figures = fold_figures(doc, loaded.config.pattern.fold_angle)
    with rec("svg"):
        write_file(out / f"{name}_cp.svg", crease_pattern_svg(cp, name))
    with rec("pictures"):  # as make(): the carried curve once for both pictures
        pipeline._write_pictures(plan, out, {"png", "gif"}, None)

    fab = loaded.config.fabrication
    with rec("solids"):
        coeff = sign * structure_coefficients(cp)
        gap = 0.0 if fab.hinge == "scored" else fab.hinge_gap
        wanted = np.radians(pipeline.max_fold_deg(fab))
        panels, cap = build_panels(cp, coeff, fab.thickness, gap, wanted, fab.hinge)
    figures["fold_cap_deg"] = float(np.degrees(cap))
    motion = folded.motion
    rot, tr = face_transforms(cp.vertices_2d, cp.faces, motion.vertices)  # for the ratios
    with rec("interference"):  # the pipeline's sweep: 48 states, ends of the free range bisected
        angles = np.abs(motion.driver_angle)
        # as make(): the coefficients worked out for the panels serve the bisection too
        result = sweep_motion(plan.cp, panels, angles, motion, plan.motion_transforms, coeff)
        figures.update(pipeline._interference_figures(to_report(result), result))
    if not skip_step:
        with rec("step"):
            pipeline._write_solids(plan, out, {"step"}, panels, None)
    with rec("stl"):
        pipeline._write_solids(plan, out, {"stl"}, panels, None)
    with rec("3mf"):
        pipeline._write_solids(plan, out, {"3mf"}, panels, None)
    with rec("glb"):
        pipeline._write_motion_glb(plan, out, panels)
    with rec("dxf"):
        layout = laser_layout(cp, list(fab.sheet), fab.kerf, fab.hinge, fab.labels, panels)
        write_laser_files(out, cp, layout, name, hinge=fab.hinge, labels=fab.labels, panels=panels)
    with rec("report"):
        report = pipeline.report(plan, figures)
        write_report_json(out / "report.json", report)
        pipeline._write_html(plan, out, doc, report)
    return {
        "plan": plan,
        "panels": panels,
        "rot": rot,
        "tr": tr,
        "sweep": result,
        "report": report,
        "sheets": layout.n_sheets,
    }


# --------------------------------------------------------------------------- the ratios


def _timed(fn, *args, **kwargs) -> tuple[float, Any]:
    start = time.perf_counter()
    value = fn(*args, **kwargs)
    return time.perf_counter() - start, value


def compare_interference(ctx: dict[str, Any], states: list[int]) -> dict[str, Any]:
    """fabgen's sweep against build123d booleans on the same panels, states and pairs."""
    from build123d import Location, Plane

    from fabgen.fabrication.interference import box_pairs, panel_pairs, sweep
    from fabgen.fabrication.solids import panel_solid

    plan, panels, rot, tr = ctx["plan"], ctx["panels"], ctx["rot"], ctx["tr"]
    cp, motion = plan.cp, plan.folded.motion
    idx = np.asarray(states)
    t_fab, res = _timed(
        sweep,
        panels,
        cp,
        rot[idx],
        tr[idx],
        np.abs(motion.driver_angle[idx]),
        designed_angle=abs(float(cp.fold_angle[cp.driver_edge])),
        fold_angle=motion.fold_angle[idx],
    )
    tol = res.tol_volume_mm3  # mm^3, the contact tolerance the sweep judged with
    fab_hits = {
        (k, int(a), int(b))
        for (k, a, b), hinge in zip(res.colliding_pairs, res.hinge_collision, strict=True)
        if not hinge
    }

    # what a build123d user writes: exact solids, moved into each state, candidate pairs
    # (the same overlapping boxes, hinge neighbours left out) intersected with & and .volume
    pp = panel_pairs(cp)
    hinge_keys = set(map(tuple, pp.hinge.tolist()))
    start = time.perf_counter()
    solids = [panel_solid(v) for v in panels.vertices]
    n_pairs, b3d_hits = 0, set()
    for k, s in enumerate(idx):
        placed_v = np.einsum("fij,fkj->fki", rot[s], panels.vertices) + tr[s][:, None, :]
        pairs = [
            (a, b)
            for a, b in box_pairs(placed_v.min(axis=1), placed_v.max(axis=1)).tolist()
            if (a, b) not in hinge_keys
        ]
        moved = {}
        for a, b in pairs:
            for i in (a, b):
                if i not in moved:
                    r, t = rot[s, i], tr[s, i]
                    plane = Plane(origin=tuple(t), x_dir=tuple(r[:, 0]), z_dir=tuple(r[:, 2]))
                    moved[i] = solids[i].moved(Location(plane))
            common = moved[a] & moved[b]
            if common is not None and common.volume > tol:
                b3d_hits.add((k, a, b))
        n_pairs += len(pairs)
    t_b3d = time.perf_counter() - start
    return {
        "states": [int(s) for s in idx],
        "angles_deg": [round(float(a), 2) for a in np.degrees(np.abs(motion.driver_angle[idx]))],
        "fabgen_s": t_fab,
        "build123d_s": t_b3d,
        "ratio": t_b3d / t_fab,
        "pairs": n_pairs,
        "fabgen_booleans": int(res.n_booleans.sum()),
        "collisions_fabgen": len(fab_hits),
        "collisions_build123d": len(b3d_hits),
        "agree": fab_hits == b3d_hits,
        "tol_mm3": tol,
    }


def _bare_stl(path: Path, corners: np.ndarray) -> None:
    """The floor: a binary STL of ``(m, 3, 3)`` triangles with numpy and nothing else."""
    n = np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0])
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    rec = np.zeros(len(corners), dtype=[("n", "<f4", 3), ("v", "<f4", (3, 3)), ("a", "<u2")])
    rec["n"], rec["v"] = n, corners
    from fabgen.atomic import open_output

    with open_output(path) as f:  # the system writes make's files get
        f.write(b"\0" * 80)
        f.write(np.uint32(len(rec)).tobytes())
        f.write(rec.tobytes())


def compare_stl(ctx: dict[str, Any], out: Path, repeat: int) -> dict[str, Any]:
    """stl_files (and write_stl alone) against a bare numpy write of the same triangles.

    Both as the pipeline calls them for the config's hinge: ``flexure`` unions the strips
    and sorts the triangles (canonical), ``membrane`` and ``none`` write the panels' own
    triangles as given.
    """
    from fabgen.export.stl import hex_triangles, print_pose, stl_files, write_stl
    from fabgen.fabrication.panels import HEX_TRIANGLES, face_transforms, place_panels
    from fabgen.fabrication.solids import flexure_strips

    plan, panels = ctx["plan"], ctx["panels"]
    cp = plan.cp
    fab = plan.loaded.config.fabrication
    strips = flexure_strips(cp, panels, fab.hinge_layer) if fab.hinge == "flexure" else None
    canonical = strips is not None
    rot, tr = face_transforms(cp.vertices_2d, cp.faces, cp.vertices_3d[None])
    designed = place_panels(panels, rot, tr)[0]
    flat = print_pose(panels.vertices)
    out.mkdir(parents=True, exist_ok=True)

    def med(fn) -> float:
        """Median of at least ``repeat`` runs, more (up to 50) until 0.5 s are spent."""
        times: list[float] = []
        while len(times) < repeat or (sum(times) < 0.5 and len(times) < 50):
            times.append(_timed(fn)[0])
        return statistics.median(times)

    t_files = med(
        lambda: stl_files(
            out, "f", panels.vertices, designed, None if strips is None else strips.vertices
        )
    )
    t_floor_files = med(
        lambda: (
            _bare_stl(out / "b_flat.stl", flat[:, HEX_TRIANGLES].reshape(-1, 3, 3)),
            _bare_stl(out / "b_folded.stl", designed[:, HEX_TRIANGLES].reshape(-1, 3, 3)),
        )
    )
    v, tri = hex_triangles(designed)  # the folded file's triangles, as stl_files writes them
    t_writer = med(lambda: write_stl(out / "w.stl", v, tri, canonical=canonical))
    t_floor = med(lambda: _bare_stl(out / "b.stl", v[tri]))
    return {
        "triangles": int(len(tri)),
        "canonical": canonical,
        "stl_files_s": t_files,
        "floor_files_s": t_floor_files,
        "ratio_files": t_files / t_floor_files,
        "write_stl_s": t_writer,
        "floor_s": t_floor,
        "ratio_writer": t_writer / t_floor,
    }


def compare_step(ctx: dict[str, Any], out: Path) -> dict[str, Any]:
    """step_assembly_files against build123d's export_step of the same solids."""
    from build123d import export_step

    from fabgen.export.step import step_assembly_files
    from fabgen.fabrication.panels import face_transforms, place_panels
    from fabgen.fabrication.solids import panel_compound, panel_names
    from fabgen.palette import sheet_colors

    plan, panels = ctx["plan"], ctx["panels"]
    cp = plan.cp
    rot, tr = face_transforms(cp.vertices_2d, cp.faces, cp.vertices_3d[None])
    designed = place_panels(panels, rot, tr)[0]
    names = panel_names(range(cp.n_faces))
    colors = sheet_colors(cp.face_sheet)
    out.mkdir(parents=True, exist_ok=True)
    t_fab, _ = _timed(step_assembly_files, out, "f", designed, panels.vertices, names, colors, None)
    t_build, (c1, c2) = _timed(
        lambda: (
            panel_compound(designed, names, colors, label="b"),
            panel_compound(panels.vertices, names, colors, label="b_flat"),
        )
    )
    t_export, _ = _timed(
        lambda: (export_step(c1, out / "b.step"), export_step(c2, out / "b_flat.step"))
    )
    return {
        "fabgen_s": t_fab,
        "build123d_s": t_build + t_export,
        "ratio": (t_build + t_export) / t_fab,
        "export_step_s": t_export,
        "bytes_fabgen": (out / "f.step").stat().st_size + (out / "f_flat.step").stat().st_size,
        "bytes_build123d": (out / "b.step").stat().st_size + (out / "b_flat.step").stat().st_size,
    }


def compare_newton(ctx: dict[str, Any], states: list[int] | None) -> dict[str, Any]:
    """The closed-form motion against Newton-Raphson on the same states (newton.py)."""
    sys.path.insert(0, str(HERE))
    from newton import newton_fold

    from fabgen.kinematics.assembly import fold_structure

    plan = ctx["plan"]
    cp, angles = plan.cp, plan.folded.motion.driver_angle
    idx = np.arange(len(angles)) if states is None else np.asarray(states)
    want = angles[idx]
    t_closed, folded = _timed(fold_structure, cp, want)
    # march from the designed state outwards: down to the flattest, up to the most folded
    designed = abs(float(cp.fold_angle[cp.driver_edge]))
    order = np.argsort(np.abs(want))
    below = [int(i) for i in order if abs(want[i]) < designed][::-1]
    above = [int(i) for i in order if abs(want[i]) >= designed]
    verts = np.zeros_like(folded.motion.vertices)
    conv = np.zeros(len(want), dtype=bool)
    iters = np.zeros(len(want), dtype=int)
    t_newton = 0.0
    for part in (below, above):
        if part:
            r = newton_fold(cp, want[part])
            verts[part], conv[part], iters[part] = r.vertices, r.converged, r.iterations
            t_newton += r.seconds
    diff = np.abs(verts - folded.motion.vertices).max(axis=(1, 2))
    agree = conv & (diff <= 1e-8)
    return {
        "states": len(want),
        "closed_s": t_closed,
        "newton_s": t_newton,
        "ratio": t_newton / t_closed,
        "iterations": int(iters.sum()),
        "converged": int(conv.sum()),
        "agree_1e-8": int(agree.sum()),
        "max_diff_agreeing_mm": float(diff[agree].max()) if agree.any() else None,
        "max_diff_mm": float(diff[conv].max()) if conv.any() else None,
        "off_branch_deg": [round(float(a), 1) for a in np.degrees(np.abs(want[conv & ~agree]))],
        "unconverged_deg": [round(float(a), 1) for a in np.degrees(np.abs(want[~conv]))],
    }


# --------------------------------------------------------------------------- one size


def time_make(config: Path, out: Path, skip_step: bool) -> float:
    """Seconds of one ``fabgen.pipeline.make`` (load included), every format (STEP as asked)."""
    from fabgen import pipeline
    from fabgen.config import load_config
    from fabgen.config.models import FORMATS

    start = time.perf_counter()
    loaded = load_config(config)
    formats = [f for f in FORMATS if not (skip_step and f == "step")]
    pipeline.make(loaded, out, formats=formats)
    return time.perf_counter() - start


#: Panel counts at which ``fabgen check`` is timed (the issue: under 2 s at 1,000).
CHECK_SIZES = (1000, 10000)


def check_configs(sizes: tuple[int, ...] = CHECK_SIZES) -> dict[int, str]:
    """Panels -> the benchmark design's YAML, for the fresh-process commands."""
    return {design(n)["panels"]: config_yaml(n) for n in sizes}


def make_configs(sizes: list[int]) -> dict[int, tuple[str, list[str]]]:
    """Panels -> (YAML, formats) for one ``fabgen make`` each: every format, STEP only
    below :data:`STEP_LIMIT` (as the stage table)."""
    from fabgen.config.models import FORMATS

    out = {}
    for n in sizes:
        d = design(n)
        formats = [f for f in FORMATS if f != "step" or d["panels"] < STEP_LIMIT]
        out[d["panels"]] = (config_yaml(n), formats)
    return out


def child(
    panels: int,
    runs: int,
    compare: bool,
    quick: bool,
    memory: bool,
    profile: set[str],
    e2e: bool,
) -> dict[str, Any]:
    """Measure one size in this process; returns plain data."""
    from fabgen.huge_pages import prefer_small_pages

    prefer_small_pages()  # as the command line does
    d = design(panels)
    skip_step = d["panels"] >= STEP_LIMIT
    import_s = warm_imports()
    rss_start = max_rss()
    with tempfile.TemporaryDirectory(prefix="fabgen-bench-") as tmp:
        tmp = Path(tmp)
        config = tmp / f"bench_{d['panels']}.yaml"
        config.write_text(config_yaml(panels), encoding="utf-8")
        times: dict[str, list[float]] = {}
        rss: dict[str, int] = {}
        ctx: dict[str, Any] = {}
        for r in range(runs):
            rec = Recorder(memory=False)
            ctx = run_stages(config, tmp / f"run{r}", rec, skip_step)
            for k, v in rec.seconds.items():
                times.setdefault(k, []).append(v)
            if r == 0:
                rss = dict(rec.rss)
        peaks: dict[str, int] = {}
        if memory:
            tracemalloc.start()
            rec = Recorder(memory=True)
            run_stages(config, tmp / "mem", rec, skip_step)
            tracemalloc.stop()
            peaks = rec.peak
        rss_stages = max_rss()
        profiles: dict[str, str] = {}
        if profile:
            rec = Recorder(memory=False, profile=profile)
            run_stages(config, tmp / "prof", rec, skip_step)
            profiles = rec.profiles
        out: dict[str, Any] = {
            "design": d,
            "skip_step": skip_step,
            "import_s": import_s,
            "times": {k: statistics.median(v) for k, v in times.items()},
            "all_times": times,
            "peak": peaks,
            "rss": rss,
            "rss_start": rss_start,
            "rss_stages": rss_stages,
            "sheets": ctx["sheets"],
            "fold_cap_deg": ctx["report"].get("fold_cap_deg"),
            "collision_free_range_deg": ctx["report"].get("collision_free_range_deg"),
            "checks_passed": ctx["report"].get("checks_passed"),
            "warnings": ctx["report"].get("warnings", []),
            "n_box_pairs": int(ctx["sweep"].n_box_pairs.sum()),
            "n_booleans": int(ctx["sweep"].n_booleans.sum()),
            "sweep_parts_s": ctx["sweep"].timings_s,
            "profiles": profiles,
            # ru_maxrss after the first run's last stage: that run's peak, imports included
            "peak_rss": max(rss.values()) if rss else None,
        }
        if e2e:  # before the baseline loads build123d, which make never does
            out["make_s"] = time_make(config, tmp / "make", skip_step)
        if d["panels"] == BASELINE_PANELS and not quick:
            cp = ctx["plan"].cp
            quads = cp.vertices_2d[cp.faces]
            out["baseline"] = bare_build123d(quads, d["thickness"], tmp / "baseline")
        if compare:
            s = len(ctx["plan"].folded.motion.driver_angle)
            if quick:
                sweep_states, newton_states = [s // 2, s - 1], [s // 2 - 1, s // 2]
            elif d["panels"] <= 300:
                sweep_states, newton_states = [int(i) for i in np.linspace(0, s - 1, 6)], None
            else:
                sweep_states, newton_states = [s // 2, (3 * s) // 4], None
            out["compare"] = {
                "interference": compare_interference(ctx, sweep_states),
                "stl": compare_stl(ctx, tmp / "stl", 1 if quick else 3),
                "step": compare_step(ctx, tmp / "step"),
                "newton": compare_newton(ctx, newton_states),
            }
    out["rss_end"] = max_rss()
    return out


# --------------------------------------------------------------------------- the report


def _version(dist: str, module: Any) -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version(dist)
    except PackageNotFoundError:
        return str(getattr(module, "__version__", "?"))


def machine() -> dict[str, Any]:
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    blas = "unknown"
    try:
        from threadpoolctl import threadpool_info

        blas = (
            "; ".join(
                f"{i.get('internal_api')} {i.get('version')} ({i.get('threading_layer', '')}"
                f"{', ' if i.get('threading_layer') else ''}{i.get('num_threads')} threads)"
                for i in threadpool_info()
                if i.get("user_api") == "blas"
            )
            or "none loaded"
        )
    except ImportError:
        try:
            cfg = np.show_config(mode="dicts")
            b = cfg["Build Dependencies"]["blas"]
            blas = f"{b.get('name')} {b.get('version')}"
        except Exception:  # noqa: BLE001 - best effort description
            pass
    import manifold3d
    import OCP
    import scipy

    try:
        import build123d

        b3d = build123d.__version__
    except Exception:  # noqa: BLE001
        b3d = "?"
    return {
        "cpu": cpu,
        "cores": os.cpu_count(),
        "usable_cores": len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else None,
        "load": " ".join(f"{x:.2f}" for x in os.getloadavg()),
        "python": platform.python_version(),
        "numpy": np.__version__,
        "scipy": scipy.__version__,
        "blas": blas,
        "manifold3d": _version("manifold3d", manifold3d),
        "build123d": b3d,
        "ocp": getattr(OCP, "__version__", "?"),
        "os": platform.platform(),
        "date": datetime.datetime.now().astimezone().strftime("%Y-%m-%d %H:%M %Z"),
    }


def _t(x: float | None) -> str:
    if x is None:
        return "skipped"
    return f"{x:.3f}" if x < 10 else f"{x:.1f}"


def _mb(x: float | None) -> str:
    return "-" if x is None else f"{x / 2**20:.1f}"


def growth(a: float | None, b: float | None, na: int, nb: int) -> str:
    if a is None or b is None or a <= 0:
        return "-"
    f = b / a
    e = math.log(f) / math.log(nb / na)
    flag = " **!**" if e > TARGET_EXPONENT and b >= 0.05 else ""
    return f"{f:.1f}x (n^{e:.2f}){flag}"


def tables(results: list[dict[str, Any]]) -> list[str]:
    sizes = [r["design"]["panels"] for r in results]
    head = "| stage | " + " | ".join(f"{n} panels (s)" for n in sizes)
    grow = [f"{a}->{b}" for a, b in zip(sizes, sizes[1:], strict=False)]
    head += "".join(f" | growth {g}" for g in grow) + " |"
    lines = ["Wall time (median of runs, seconds):", "", head]
    lines.append("|" + "---|" * (1 + len(sizes) + len(grow)))
    keys = [k for k, _ in STAGES]
    for k in keys + ["before_step", "total"]:
        vals = []
        for r in results:
            t = r["times"]
            if k == "before_step":
                vals.append(sum(t[s] for s in keys[: keys.index("step")]))
            elif k == "total":
                vals.append(sum(t.values()))
            else:
                vals.append(t.get(k))
        cells = [_t(v) for v in vals]
        g = [growth(a, b, na, nb) for a, b, na, nb in
             zip(vals, vals[1:], sizes, sizes[1:], strict=False)]  # fmt: skip
        label = {"before_step": "**before STEP**", "total": "**total**"}.get(k, k)
        lines.append(f"| {label} | " + " | ".join(cells + g) + " |")
    if any("make_s" in r for r in results):
        cells = [_t(r.get("make_s")) for r in results] + ["-"] * len(grow)
        lines.append("| `pipeline.make`, one run | " + " | ".join(cells) + " |")
    lines += [
        "",
        "Peak memory (MB): tracemalloc peak of each stage above what was held when it began "
        "(Python and numpy allocations; OCCT and manifold3d allocate outside it), and the "
        "process max RSS after the stage:",
        "",
        "| stage | " + " | ".join(f"{n}: tracemalloc | {n}: max RSS" for n in sizes) + " |",
        "|" + "---|" * (1 + 2 * len(sizes)),
    ]
    for k in keys:
        cells = []
        for r in results:
            cells += [_mb(r["peak"].get(k)), _mb(r["rss"].get(k))]
        lines.append(f"| {k} | " + " | ".join(cells) + " |")
    cells = []
    for r in results:
        cells += ["", _mb(r["rss_stages"])]
    lines.append("| **process max RSS** | " + " | ".join(cells) + " |")
    return lines


def ratio_lines(results: list[dict[str, Any]]) -> list[str]:
    out = []
    for r in results:
        c = r.get("compare")
        if not c:
            continue
        n = r["design"]["panels"]
        i, s, st, nw = c["interference"], c["stl"], c["step"], c["newton"]
        out.append(
            f"- ratio interference ({n} panels, states {i['states']} = {i['angles_deg']} deg, "
            f"{i['pairs']} box pairs): build123d booleans {i['build123d_s']:.2f} s / fabgen "
            f"sweep {i['fabgen_s']:.3f} s = **{i['ratio']:.0f}x** (target >= 100x); colliding "
            f"pairs (over {i['tol_mm3']:.3g} mm^3) {i['collisions_fabgen']} vs "
            f"{i['collisions_build123d']}, "
            f"{'same' if i['agree'] else 'DIFFERENT'}"
        )
        out.append(
            f"- ratio STL ({n} panels, {s['triangles']} triangles per file): stl_files "
            f"{s['stl_files_s'] * 1e3:.1f} ms / bare numpy {s['floor_files_s'] * 1e3:.1f} ms = "
            f"**{s['ratio_files']:.1f}x**; write_stl alone "
            f"({'sorted' if s.get('canonical') else 'unsorted, as for this hinge'}) "
            f"{s['write_stl_s'] * 1e3:.1f} ms / "
            f"{s['floor_s'] * 1e3:.1f} ms = **{s['ratio_writer']:.1f}x** (target <= 3x)"
        )
        out.append(
            f"- ratio STEP ({n} panels, both files): build123d (panel_compound + export_step) "
            f"{st['build123d_s']:.2f} s / step_assembly_files {st['fabgen_s']:.2f} s = "
            f"**{st['ratio']:.2f}x** (export_step alone {st['export_step_s']:.2f} s); "
            f"{st['bytes_fabgen'] / 1e6:.1f} MB vs {st['bytes_build123d'] / 1e6:.1f} MB"
        )
        agree = nw["max_diff_agreeing_mm"]
        out.append(
            f"- ratio kinematics ({n} panels, {nw['states']} states): Newton "
            f"{nw['newton_s']:.2f} s ({nw['iterations']} iterations) / closed form "
            f"{nw['closed_s'] * 1e3:.1f} ms = **{nw['ratio']:.0f}x**; converged "
            f"{nw['converged']}/{nw['states']}, agree to 1e-8 mm {nw['agree_1e-8']}/"
            f"{nw['states']} (largest difference there "
            f"{'-' if agree is None else f'{agree:.1e}'} mm)"
            + (
                f"; on another branch at {nw['off_branch_deg']} deg (largest difference "
                f"{nw['max_diff_mm']:.1f} mm)"
                if nw["off_branch_deg"]
                else ""
            )
            + (f"; not converged at {nw['unconverged_deg']} deg" if nw["unconverged_deg"] else "")
        )
    return out


def notes(results: list[dict[str, Any]]) -> list[str]:
    lines = []
    for r in results:
        d = r["design"]
        lines.append(
            f"- {d['panels']} panels: {d['samples']} samples x {2 * d['k']} strips of "
            f"{d['width']:g} mm, {d['thickness']:g} mm thick; fold cap "
            f"{r['fold_cap_deg']:.1f} deg, collision-free "
            f"{[round(a, 1) for a in r['collision_free_range_deg'] or []]} deg, "
            f"{r['n_box_pairs']} box pairs and {r['n_booleans']} booleans over the sweep, "
            f"{r['sheets']} laser sheet(s); checks passed: {r['checks_passed']}"
            + (f" ({'; '.join(r['warnings'])})" if r["warnings"] else "")
            + f"; imports "
            f"{r['import_s']:.2f} s (paid once, before the stages); runs: "
            + ", ".join(
                f"{k} {min(v):.3f}-{max(v):.3f}"
                for k, v in r["all_times"].items()
                if len(v) > 1 and max(v) > 0.1
            )  # fmt: skip
        )
    return lines


#: Pattern sections of the ``fix`` benchmark's designs (fold angles fixed per design).
FIX_PATTERNS = (
    "  type: strip\n  fold_angle: {fold}\n  width: 10\n",
    "  type: tessellation\n  fold_angle: {fold}\n  strips_left: [6, 6]\n  strips_right: [6]\n",
)


def fix_design(seed: int) -> str:
    """A generated config for the ``fix`` benchmark: a wavy B-spline of 5-7 control points
    like issue 15's (x rising 240 mm, y and z random within 40 mm; degree 5 where it has
    enough points, else 3), or a 9-point polyline sampled from one, as a strip or a
    tessellation at 90 or 120 degrees."""
    rng = np.random.default_rng(seed)
    n = int(rng.integers(5, 8))
    ctrl = np.column_stack(
        [np.linspace(0, 240, n), rng.uniform(-40, 40, n), rng.uniform(-20, 50, n)]
    ).round(0)
    degree = 5 if n >= 6 else 3
    if rng.random() < 0.3:
        from fabgen.geometry.curves import bspline_points

        pts = bspline_points(ctrl, degree, 8).round(2)
        curve = "  type: polyline\n  points:\n" + "".join(
            f"    - [{p[0]:g}, {p[1]:g}, {p[2]:g}]\n" for p in pts
        )
    else:
        curve = f"  type: bspline\n  degree: {degree}\n  samples: 40\n  control_points:\n"
        curve += "".join(f"    - [{p[0]:g}, {p[1]:g}, {p[2]:g}]\n" for p in ctrl)
    pattern = FIX_PATTERNS[int(rng.integers(0, 2))].format(fold=int(rng.choice([90, 120])))
    return f"# fix benchmark design {seed}\nname: fix{seed}\ncurve:\n{curve}pattern:\n{pattern}"


def fix_benchmark(count: int) -> dict[str, Any]:
    """How many of ``count`` generated designs are refused, how many ``fabgen fix`` repairs
    (the fixed file is written, loaded back and builds) and how many of those keep the widths,
    the curve change and time per fix."""
    from fabgen.config import load_config
    from fabgen.repair import NoRepair, refusal_of_build, repair, write_fixed

    refused, repaired, kept, moves, times, kinds, scales = 0, 0, 0, [], [], {}, []
    with tempfile.TemporaryDirectory() as tmp:
        for seed in range(count):
            path = Path(tmp) / f"fix{seed}.yaml"
            path.write_text(fix_design(seed), encoding="utf-8")
            loaded = load_config(path)
            if refusal_of_build(loaded) is None:
                continue
            refused += 1
            start = time.perf_counter()
            try:
                found = repair(loaded)
                write_fixed(loaded, found, path.with_name(f"fix{seed}_fixed.yaml"))
            except NoRepair:
                kinds["none"] = kinds.get("none", 0) + 1
                continue
            finally:
                times.append(time.perf_counter() - start)
            ok = refusal_of_build(load_config(path.with_name(f"fix{seed}_fixed.yaml"))) is None
            repaired += ok
            kept += ok and not any(
                c.path[0] == "pattern" and c.path[1] != "fold_angle" for c in found.changes
            )
            kind = "+".join(sorted({c.path[1] for c in found.changes}))
            kinds[kind] = kinds.get(kind, 0) + 1
            if found.curve_change_mm is not None:
                moves.append(found.curve_change_mm)
            scales += [
                float(np.ravel(c.new)[0]) / float(np.ravel(c.old)[0])
                for c in found.changes[-1:]
                if c.path[0] == "pattern" and c.path[1] != "fold_angle"
            ]
    return {
        "designs": count,
        "refused": refused,
        "repaired": repaired,
        "repaired_widths_kept": kept,
        "changes": kinds,
        "curve_change_mm": {
            "moved": len(moves),
            "median": statistics.median(moves) if moves else None,
            "max": max(moves) if moves else None,
        },
        "width_scale": {
            "scaled": len(scales),
            "median": statistics.median(scales) if scales else None,
            "min": min(scales) if scales else None,
        },
        "seconds_per_fix": {
            "median": statistics.median(times) if times else None,
            "max": max(times) if times else None,
        },
    }


def fix_lines(res: dict[str, Any]) -> list[str]:
    """The ``fabgen fix`` figures as markdown lines."""
    moved, scaled, took = res["curve_change_mm"], res["width_scale"], res["seconds_per_fix"]

    def mm(x: float | None) -> str:
        return "-" if x is None else f"{x:.1f} mm"

    changes = ", ".join(f"{k}: {v}" for k, v in sorted(res["changes"].items()))
    lines = [
        f"- designs: {res['designs']} generated (`fix_design`), refused: {res['refused']}, "
        f"repaired (the fixed file written, loaded back and pre-flown): {res['repaired']}, "
        f"of which with the widths as given: {res.get('repaired_widths_kept', '-')}",
        f"- what fix changed: {changes or 'nothing'}",
        f"- curve change (largest distance between old and new curve) over the "
        f"{moved['moved']} moved: median {mm(moved['median'])}, max {mm(moved['max'])}",
    ]
    if scaled["scaled"]:
        lines.append(
            f"- widths scaled in {scaled['scaled']}: median factor {scaled['median']:.3g}, "
            f"smallest {scaled['min']:.3g}"
        )
    if took["median"] is not None:
        lines.append(f"- time per fix: median {took['median']:.1f} s, max {took['max']:.1f} s")
    return lines


FIX_START, FIX_END = "<!-- fix benchmark: start -->", "<!-- fix benchmark: end -->"


def write_fix_markdown(path: Path, lines: list[str]) -> None:
    """The ``fabgen fix`` section of ``path`` (:func:`write_section`)."""
    command = f"python benchmarks/run.py {' '.join(sys.argv[1:])}"
    write_section(path, FIX_START, FIX_END, "fabgen fix on generated designs", lines, command)


def write_section(
    path: Path, start: str, end: str, title: str, lines: list[str], command: str
) -> None:
    """Put a section into ``path`` between its ``start`` and ``end`` markers (after the
    measured block when it has none yet), leaving the rest of the file as it is."""
    info = machine()
    block = "\n".join(
        [
            start,
            f"## {title}",
            "",
            f"- machine: {info['cpu']}, load {info['load']}; date: {info['date']}; command: "
            f"`{command}`",
            *lines,
            end,
        ]
    )
    text = Path(path).read_text(encoding="utf-8") if Path(path).exists() else "# Benchmarks\n"
    if start in text and end in text:
        head, rest = text.split(start, 1)
        text = head + block + rest.split(end, 1)[1]
    else:
        marker = "<!-- end of measured -->"
        at = text.index(marker) + len(marker) if marker in text else len(text)
        text = text[:at] + "\n\n" + block + "\n" + text[at:]
    Path(path).write_text(text, encoding="utf-8")


def _child_command(args: argparse.Namespace, n: int, runs: int) -> list[str]:
    """The command line of the child process that measures size ``n``."""
    cmd = [sys.executable, str(Path(__file__).resolve()), "--child", str(n),
           "--child-runs", str(runs)]  # fmt: skip
    if n <= args.compare_max:
        cmd.append("--child-compare")
        if not args.quick and not args.no_make:
            cmd.append("--child-make")
    if args.quick:
        cmd.append("--quick")
    if args.no_memory:
        cmd.append("--no-memory")
    if args.profile:
        cmd += ["--profile", args.profile]
    return cmd


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--sizes", default="100,1000,10000", help="panel counts, comma separated")
    ap.add_argument("--runs", type=int, default=3, help="runs per size")
    ap.add_argument("--out", type=Path, default=None, help="write the tables (markdown) here")
    ap.add_argument("--quick", action="store_true", help="~100 panels, 1 run, 2-state ratios")
    ap.add_argument("--compare-max", type=int, default=1000, help="ratios up to this size")
    ap.add_argument("--no-memory", action="store_true", help="skip the tracemalloc run")
    ap.add_argument(
        "--profile",
        default="",
        help="cProfile these stages (comma separated, "
        "or all) in one more run and print the top functions",
    )
    ap.add_argument(
        "--no-make",
        action="store_true",
        help="do not also time fabgen.pipeline.make end to end (sizes with ratios)",
    )
    ap.add_argument(
        "--check", action="store_true", help="time only the fabgen check command (1,000, 10,000)"
    )
    ap.add_argument(
        "--fix", type=int, default=0, help="only the fabgen fix benchmark, on this many designs"
    )
    ap.add_argument(
        "--large",
        action="store_true",
        help="10,000 and 100,000 panels, one run each, no STEP ratios or tracemalloc; "
        "written to its own section of --out",
    )
    ap.add_argument("--child", type=int, help=argparse.SUPPRESS)
    ap.add_argument("--child-make", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--child-runs", type=int, default=1, help=argparse.SUPPRESS)
    ap.add_argument("--child-compare", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)

    if args.fix:
        res = fix_benchmark(args.fix)
        print(json.dumps(res, indent=2))
        if args.out:
            write_fix_markdown(args.out, fix_lines(res))
            print(f"wrote the fix section of {args.out}")
        return 0
    if args.child is not None:
        profile = {x for x in args.profile.split(",") if x}
        res = child(args.child, args.child_runs, args.child_compare, args.quick,
                    not args.no_memory and not args.quick, profile,
                    args.child_make)  # fmt: skip
        print("BENCH-JSON " + json.dumps(res))
        return 0

    if args.check:
        print("\n".join(check_lines(time_check(check_configs(), runs=args.runs))))
        return 0

    sizes = [100] if args.quick else [int(s) for s in args.sizes.split(",") if s.strip()]
    runs = 1 if args.quick else args.runs
    if args.large:
        sizes, runs = list(LARGE_SIZES), 1
        args.no_memory, args.no_make, args.compare_max = True, True, 0
    info = machine()
    print(f"fabgen benchmark on {info['cpu']}, {info['cores']} cores, load {info['load']}")
    results = []
    for n in sizes:
        r_runs = runs  # the median: a single run at 10,000 panels varies by a fifth here
        cmd = _child_command(args, n, r_runs)
        print(f"size {n}: {design(n)['panels']} panels, {r_runs} run(s) ...", flush=True)
        start = time.perf_counter()
        proc = subprocess.run(cmd, capture_output=True, text=True)
        if proc.returncode != 0:
            sys.stderr.write(proc.stdout + proc.stderr)
            return proc.returncode
        line = next(x for x in proc.stdout.splitlines() if x.startswith("BENCH-JSON "))
        results.append(json.loads(line[len("BENCH-JSON ") :]))
        print(f"  done in {time.perf_counter() - start:.0f} s", flush=True)
    info["load_after"] = " ".join(f"{x:.2f}" for x in os.getloadavg())

    if args.large:
        return _large_section(args, results)
    legend = ["Stages (in the order `fabgen make` runs them):", ""] + [
        f"- `{k}`: {what}" for k, what in STAGES
    ]
    body = legend + [""] + tables(results)
    made = []
    if not args.quick:  # whole commands, after the stages (one process at a time)
        made = time_make_process(make_configs([n for n in sizes if n in CHECK_SIZES]))
    ratios = ["Targets (issue 19; `benchmarks/baseline.py`):", "", *target_lines(results, made)]
    ratios += ["", *make_lines(made), "", *ratio_lines(results)]
    if not args.quick:
        ratios += check_lines(time_check(check_configs(), runs=args.runs))
    text = "\n".join(["", *body, "", "Ratios (same run, same panels and states):", "", *ratios,
                      "", "Designs and details:", "", *notes(results), ""])  # fmt: skip
    print(text)
    for r in results:
        for stage, prof in r.get("profiles", {}).items():
            print(f"--- cProfile of {stage} at {r['design']['panels']} panels (by own time)")
            print(prof)
    if args.out:
        write_markdown(args.out, info, results, text)
        print(f"wrote {args.out}")
    return 0


#: Sizes of ``--large``, and the markers of its section in the benchmark doc.
LARGE_SIZES = (10_000, 100_000)
LARGE_START, LARGE_END = "<!-- large benchmark: start -->", "<!-- large benchmark: end -->"


def _large_section(args: argparse.Namespace, results: list[dict[str, Any]]) -> int:
    """Print, and with ``--out`` write, the ``--large`` tables (times and max RSS by stage)."""
    lines = ["", *tables(results), "", "Designs and details:", "", *notes(results)]
    print("\n".join(lines))
    if args.out:
        command = f"python benchmarks/run.py {' '.join(sys.argv[1:])}"
        title = "10,000 and 100,000 panels, every format but STEP"
        write_section(args.out, LARGE_START, LARGE_END, title, lines, command)
        print(f"wrote the large section of {args.out}")
    return 0


def write_markdown(path: Path, info: dict[str, Any], results, text: str) -> None:
    m = "\n".join(
        [
            "<!-- generated by benchmarks/run.py; the analysis below the marker is kept -->",
            "## Measured",
            "",
            f"- machine: {info['cpu']}, {info['cores']} cores ({info['usable_cores']} usable), "
            f"shared (load {info['load']} before, {info['load_after']} after)",
            f"- {info['os']}; Python {info['python']}; numpy {info['numpy']}, scipy "
            f"{info['scipy']}, BLAS {info['blas']}; manifold3d {info['manifold3d']}, build123d "
            f"{info['build123d']}, OCP {info['ocp']}",
            f"- date: {info['date']}; command: `python benchmarks/run.py "
            f"{' '.join(sys.argv[1:])}`".rstrip(),
            text,
        ]
    )
    path = Path(path)
    marker = "<!-- end of measured -->"
    head, tail = "# Benchmarks\n\n", ""
    if path.exists():
        old = path.read_text(encoding="utf-8")
        if marker in old:
            tail = old[old.index(marker) :]
        if "## Measured" in old:
            head = old[: old.index("<!-- generated")] if "<!-- generated" in old else head
    path.write_text(head + m + "\n" + (tail or marker + "\n"), encoding="utf-8")


if __name__ == "__main__":
    sys.exit(main())
