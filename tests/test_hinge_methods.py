"""Every hinge method's files, on every pattern type: what the maker cuts, prints and glues.

Each case is a small design on a helix the test makes up, built by ``fabgen make`` and read
back by the programs that will read it: ezdxf (audit), LibreCAD, trimesh, PrusaSlicer. The
readers are skipped when not installed, and fail instead when ``CI`` is set.

- ``membrane``: one closed CUT contour per panel, kerf/2 outside a straight prism that is
  the tapered panel's back quad (inset on every crease by half the hinge gap, and on the
  closing side of a mountain by ``thickness * tan(trim / 2)``); the membrane sheet marks each
  panel's place inside the membrane outline, exactly where the panel's cut lands;
- ``scored``: one outline per piece, every crease scored or perforated, nothing printed;
- ``flexure``: one printed body per sheet; ``none``: loose straight-cut panels;
- every STL is a set of closed shells, no edge shared by more than two triangles, winding
  consistent; separate parts of a flat print lie more than ``PRINT_GAP`` apart.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
from dataclasses import dataclass
from pathlib import Path

import ezdxf
import manifold3d
import numpy as np
import pytest
import shapely
import trimesh
import yaml
from shapely.geometry import Polygon
from slicer import prusa_slice

from fabgen.cli import main
from fabgen.config import load_config
from fabgen.export.stl import PRINT_GAP, shares_corners, stl_files
from fabgen.fabrication.layout import layout_sheets, spread_apart
from fabgen.fabrication.made import made_panels, refuse_vanishing_backs, straight_panels
from fabgen.fabrication.panels import HEX_TRIANGLES, degenerate_panels, panel_solids
from fabgen.geometry.errors import GeometryError
from fabgen.geometry.mesh import CreasePattern, topology
from fabgen.kinematics.assembly import fold_angles, structure_coefficients
from fabgen.pipeline import build

HINGES = ("membrane", "scored", "flexure", "none")
#: one small design per pattern type (helix curves vary per case)
PATTERNS = {
    "strip": {"type": "strip", "fold_angle": 90, "width": 20},
    "zigzag": {"type": "zigzag", "fold_angle": 60, "width": 12, "amplitude": 3},
    "tessellation": {
        "type": "tessellation",
        "fold_angle": 90,
        "strips_left": [8, 8],
        "strips_right": [8, 8],
    },
    "cylinder": {"type": "cylinder", "fold_angle": 100, "width_a": 12, "width_b": 9},
    "cellular": {
        "type": "cellular",
        "fold_angle": 100,
        "cells": [2, 2],
        "width_a": 8,
        "width_b": 8,
    },
}
KERF = 0.15
GAP = 0.4
TOL = 1e-6


@dataclass
class Case:
    hinge: str
    pattern: str
    out: Path
    cp: CreasePattern
    report: dict
    config: dict


def _make(tmp: Path, pattern: str, hinge: str, *, seed: int) -> Case:
    """A small design on a random helix, built by ``fabgen make`` (another helix if one is
    refused: the refusals are tested elsewhere)."""
    rng = np.random.default_rng(seed)
    refused = []
    for attempt in range(6):
        config = {
            "name": f"{pattern}-{hinge}",
            "curve": {
                "type": "helix",
                "radius": float(rng.uniform(50, 75)),
                "pitch": float(rng.uniform(60, 130)),
                "turns": float(rng.uniform(0.5, 0.9)),
                "samples": int(rng.integers(14, 22)),
            },
            "pattern": PATTERNS[pattern],
            "motion": {"steps": 8},
            "fabrication": {
                "hinge": hinge,
                "thickness": 0.5 if hinge == "scored" else float(rng.uniform(1.5, 3.0)),
                "hinge_gap": GAP,
                "kerf": KERF,
                "sheet": [800, 600],
            },
            "output": {"formats": ["json", "dxf", "stl"]},
        }
        path = tmp / f"{pattern}-{hinge}-{attempt}.yaml"
        path.write_text(yaml.safe_dump(config), encoding="utf-8")
        out = tmp / f"out-{attempt}"
        if main(["make", str(path), "-o", str(out), "-q"]) == 0:
            report = json.loads((out / "report.json").read_text(encoding="utf-8"))
            return Case(hinge, pattern, out, build(load_config(path)).cp, report, config)
        refused.append(config["curve"])
    raise AssertionError(f"every helix was refused: {refused}")


CASES = [(p, h) for p in PATTERNS for h in HINGES]
_built: dict[tuple[str, str], Case] = {}


def cases(*hinges: str):
    """Parametrize ``case`` over every pattern type with these hinge methods."""
    chosen = [c for c in CASES if c[1] in hinges]
    return pytest.mark.parametrize(
        "case", chosen, ids=[f"{p}-{h}" for p, h in chosen], indirect=True
    )


@pytest.fixture
def case(request, tmp_path_factory) -> Case:
    """Each design is built once per module run, whichever test asks first."""
    key = request.param
    if key not in _built:
        tmp = tmp_path_factory.mktemp("-".join(key))
        _built[key] = _make(tmp, *key, seed=CASES.index(key))
    return _built[key]


PRINTED = ("membrane", "flexure", "none")


def _files(case: Case, kind: str, ext: str = "dxf") -> list[Path]:
    return sorted(case.out.glob(f"*_{kind}_[0-9][0-9].{ext}"))


def _entities(path: Path, layer: str) -> list:
    return [e for e in ezdxf.readfile(path).modelspace() if e.dxf.layer == layer]


def _polygons(path: Path, layer: str) -> list[Polygon]:
    """The closed contours of a layer (every entity on it must be one)."""
    out = []
    for e in _entities(path, layer):
        assert e.dxftype() == "LWPOLYLINE" and e.closed, (path.name, layer, e.dxftype())
        out.append(Polygon([(x, y) for x, y in e.get_points("xy")]))
    return out


def _closed_engravings(path: Path) -> list[Polygon]:
    return [
        Polygon([(x, y) for x, y in e.get_points("xy")])
        for e in _entities(path, "ENGRAVE")
        if e.dxftype() == "LWPOLYLINE" and e.closed
    ]


def _placed_faces(case: Case) -> tuple[list[np.ndarray], np.ndarray, list[int]]:
    """Every face's crease-pattern quad on its sheet as the writer draws it (a membrane
    build's sheets seen from the back: mirrored left to right), its face id and sheet."""
    fab = case.config["fabrication"]
    layout = layout_sheets(case.cp, fab["sheet"], kerf=fab["kerf"])
    quads, ids, sheets = [], [], []
    for faces, place in zip(layout.pieces, layout.placements, strict=True):
        q = place.apply(case.cp.vertices_2d[case.cp.faces[faces]])
        if case.hinge == "membrane":
            q[..., 0] = layout.sheet_size[0] - q[..., 0]
        quads += list(q)
        ids += list(faces)
        sheets += [place.sheet] * len(faces)
    return quads, np.array(ids), sheets


def _side_setbacks(quad: np.ndarray, part: Polygon) -> np.ndarray:
    """``(4,) mm``: how far the part keeps from each side line of its (convex) quad."""
    pts = np.asarray(part.exterior.coords)[:-1]
    out = []
    for j in range(4):
        a, b = quad[j], quad[(j + 1) % 4]
        d = (b - a) / np.linalg.norm(b - a)
        out.append(np.abs((pts - a) @ np.array([-d[1], d[0]])).min())
    return np.array(out)


def _expected_setbacks(case: Case) -> np.ndarray:
    """``(f, 4) mm`` from the theory: 0 on borders, half the gap on every crease, and on a
    crease that closes the backs (a mountain) also ``thickness * tan(trim / 2)``, the crease
    trimmed for its fold when the structure folds to the reported cap. Borders on a glue
    line (cylinders, cellular blocks; in a block, creases too) are set back for the room the
    glue needs, which ``tests/test_glued_panels.py`` checks: here they take the
    construction's own setback."""
    cp = case.cp
    topo = topology(cp.faces, cp.n_vertices)
    sign = np.sign(cp.fold_angle[cp.driver_edge])
    coeff = sign * structure_coefficients(cp)
    cap = np.radians(case.report["fold_cap_deg"])
    fold = fold_angles(coeff, [cap])[0]
    thickness = case.config["fabrication"]["thickness"]
    per_edge = np.where(topo.interior_edge, GAP / 2, 0.0)
    per_edge += np.where(topo.interior_edge & (fold < 0), thickness * np.tan(-fold / 2), 0.0)
    want = per_edge[topo.face_edges]
    if len(cp.glue):
        made, _ = made_panels(cp, thickness, GAP, np.radians(170.0), np.radians(0.5), coeff)
        on_glue = np.isfinite(made.glue_wedge)
        assert on_glue.any()
        want[on_glue] = made.setback[on_glue]
    return want


@cases(*HINGES)
def test_every_method_writes_its_files_and_no_others(case: Case):
    names = {p.name for p in case.out.iterdir()}
    stem = case.config["name"]
    sheets = _files(case, "sheet")
    assert sheets and all(p.with_suffix(".svg").name in names for p in sheets)
    membranes = _files(case, "membrane")
    assert (len(membranes) == len(sheets)) if case.hinge == "membrane" else not membranes
    assert all(p.with_suffix(".svg").name in names for p in membranes)
    printed = {f"{stem}_flat.stl", f"{stem}_folded.stl"}
    # a scored sheet is cut and folded, not printed
    assert (printed <= names) if case.hinge != "scored" else not printed & names
    for path in [*sheets, *membranes]:
        doc = ezdxf.readfile(path)
        auditor = doc.audit()
        assert not auditor.has_errors, (path.name, [str(e) for e in auditor.errors])


@cases("membrane", "none")
def test_board_panels_are_cut_one_by_one_kerf_compensated(case: Case):
    """membrane and none: one closed CUT contour per panel, each kerf/2 outside a straight
    prism inside its face, set back on every side by what its crease needs."""
    quads, ids, sheet_of = _placed_faces(case)
    want = _expected_setbacks(case)
    found = np.zeros(case.cp.n_faces, dtype=int)
    for s, path in enumerate(_files(case, "sheet")):
        assert not _entities(path, "SCORE_VALLEY") + _entities(path, "PERFORATE")
        cuts = _polygons(path, "CUT")
        mine = [k for k in range(len(ids)) if sheet_of[k] == s]
        assert len(cuts) == len(mine)
        tree = shapely.STRtree([Polygon(quads[k]) for k in mine])
        for cut in cuts:
            # the part the beam leaves: its setbacks below are the theory's only if the
            # contour is the part grown by exactly kerf/2
            panel = cut.buffer(-KERF / 2, join_style="mitre")
            assert panel.is_valid and not panel.is_empty
            near = [mine[int(i)] for i in tree.query(panel, predicate="intersects")]
            hits = [k for k in near if Polygon(quads[k]).buffer(TOL).contains(panel)]
            assert len(hits) == 1, "each cut panel lies in exactly one face"
            k = hits[0]
            found[ids[k]] += 1
            np.testing.assert_allclose(_side_setbacks(quads[k], panel), want[ids[k]], atol=1e-6)
    assert np.all(found == 1), "every panel is cut exactly once"


@cases("membrane")
def test_membrane_marks_each_panel_where_its_cut_lands(case: Case):
    """The membrane sheet: its outline (MEMBRANE), and inside it one closed ENGRAVE mark per
    panel, the panel as cut (the CUT contour of the board sheet less the kerf), on the same
    place of the same-numbered sheet."""
    total = 0
    for board, membrane in zip(_files(case, "sheet"), _files(case, "membrane"), strict=True):
        outlines = _polygons(membrane, "MEMBRANE")
        marks = _closed_engravings(membrane)
        panels = [c.buffer(-KERF / 2, join_style="mitre") for c in _polygons(board, "CUT")]
        assert len(marks) == len(panels) and outlines
        total += len(marks)
        tree = shapely.STRtree(marks)
        used = set()
        for panel in panels:
            near = [int(i) for i in tree.query(panel.centroid)]
            match = [i for i in near if marks[i].hausdorff_distance(panel) < 1e-6]
            assert len(match) == 1
            used.add(match[0])
        assert len(used) == len(marks)
        for mark in marks:  # on the membrane, inside its outline
            assert sum(o.buffer(TOL).contains(mark) for o in outlines) == 1
    assert total == case.cp.n_faces


@cases("scored", "flexure")
def test_scored_sheet_is_one_outline_with_every_crease(case: Case):
    """A sheet that folds itself (and a flexure build's sheet): one outline per piece, every
    valley scored, every mountain perforated."""
    cp = case.cp
    n_cut = sum(len(_polygons(p, "CUT")) for p in _files(case, "sheet"))
    fab = case.config["fabrication"]
    layout = layout_sheets(cp, fab["sheet"], kerf=fab["kerf"])
    holes = sum(len(o.interiors) for o in layout.outlines)  # a piece's inner contours
    assert n_cut == len(layout.pieces) + holes
    valleys = sum(len(_entities(p, "SCORE_VALLEY")) for p in _files(case, "sheet"))
    assert valleys == int((cp.assignment == "V").sum())
    mountains = int((cp.assignment == "M").sum())
    assert sum(len(_entities(p, "PERFORATE")) for p in _files(case, "sheet")) >= mountains


def _mesh(path: Path) -> trimesh.Trimesh:
    return trimesh.load(path, force="mesh")


@cases(*PRINTED)
def test_every_stl_is_manifold(case: Case):
    """Closed shells, no edge of more than two triangles, winding consistent; the parts are
    the panels (separate), or one body per sheet for a flexure print."""
    stem = case.config["name"]
    for kind in ("flat", "folded"):
        mesh = _mesh(case.out / f"{stem}_{kind}.stl")
        edges = np.sort(mesh.edges, axis=1)
        _, count = np.unique(edges, axis=0, return_counts=True)
        assert np.all(count == 2), f"{kind}: {int((count != 2).sum())} edges not in two triangles"
        assert mesh.is_watertight and mesh.is_winding_consistent
        bodies = mesh.split(only_watertight=False)
        assert all(b.is_watertight and b.volume > 0 for b in bodies)
        if (kind, case.hinge) == ("flat", "flexure"):
            assert len(bodies) == case.cp.n_sheets, kind
        elif kind == "folded" and len(case.cp.glue):
            # glued sheets: panels that touch across a glue line are written as one body
            assert 1 <= len(bodies) <= case.cp.n_faces
        else:
            assert len(bodies) == case.cp.n_faces, kind


@cases(*PRINTED)
def test_flat_print_parts_lie_a_print_gap_apart_and_are_as_made(case: Case):
    mesh = _mesh(case.out / f"{case.config['name']}_flat.stl")
    bodies = mesh.split(only_watertight=False)
    thickness = case.config["fabrication"]["thickness"]
    feet = [shapely.convex_hull(shapely.multipoints(b.vertices[:, :2])) for b in bodies]
    if case.hinge != "flexure":  # separate panels (convex: the hull is the footprint)
        i, j = shapely.STRtree(feet).query(feet, predicate="dwithin", distance=PRINT_GAP)
        assert np.all(i == j), "two printed parts closer than the print gap"
    else:  # one body per sheet: the sheets apart too (exact distance of the meshes)
        solids = [
            manifold3d.Manifold(
                manifold3d.Mesh64(
                    vert_properties=np.ascontiguousarray(b.vertices, dtype=float),
                    tri_verts=np.ascontiguousarray(b.faces, dtype=np.uint64),
                )
            )
            for b in bodies
        ]
        for k, a in enumerate(solids):
            for b in solids[k + 1 :]:
                assert a.min_gap(b, 2 * PRINT_GAP) > PRINT_GAP
    assert mesh.bounds[0][2] == pytest.approx(0.0, abs=1e-4)
    assert mesh.bounds[1][2] == pytest.approx(thickness, abs=1e-4)
    prism = [b.volume / (f.area * thickness) for b, f in zip(bodies, feet, strict=True)]
    if case.hinge in ("membrane", "none"):  # laser-cut: straight sides, volume = area x depth
        np.testing.assert_allclose(prism, 1.0, rtol=1e-4)
    else:  # printed tapered panels joined by strips: less than their footprint's prism
        assert all(p < 1.0 for p in prism)


@pytest.mark.parametrize("seed", range(5))
def test_straight_prism_lies_inside_its_tapered_panel(seed: int, tmp_path: Path):
    """On random helices, every pattern type: the prism has straight sides (both quads the
    tapered panel's back quad), the tapered panel's depth, and every corner inside the
    tapered hexahedron."""
    rng = np.random.default_rng(100 + seed)
    path = tmp_path / "c.yaml"
    config = {
        "curve": {
            "type": "helix",
            "radius": float(rng.uniform(40, 80)),
            "pitch": float(rng.uniform(40, 140)),
            "turns": float(rng.uniform(0.4, 1.0)),
            "samples": 20,
        },
        "pattern": PATTERNS[list(PATTERNS)[seed % len(PATTERNS)]],
    }
    path.write_text(yaml.safe_dump(config), encoding="utf-8")
    cp = build(load_config(path)).cp
    thickness, gap = float(rng.uniform(0.5, 2.0)), float(rng.uniform(0.0, 1.0))
    tapered = panel_solids(cp, cp.fold_angle, thickness, gap)
    straight = straight_panels(tapered)
    keep = ~degenerate_panels(tapered)  # a panel too thin for its taper has no prism
    assert keep.mean() > 0.5
    v, s = tapered.vertices[keep], straight.vertices[keep]
    np.testing.assert_array_equal(s[:, :4, :2], s[:, 4:, :2])
    np.testing.assert_array_equal(s[:, 4:], v[:, 4:])
    np.testing.assert_array_equal(s[:, :4, 2], v[:, :4, 2])
    # every face plane of the tapered hexahedron, outward: corners on its inner side
    tri = v[:, HEX_TRIANGLES]  # (f, 12, 3, 3)
    normal = np.cross(tri[:, :, 1] - tri[:, :, 0], tri[:, :, 2] - tri[:, :, 0])
    normal /= np.linalg.norm(normal, axis=-1, keepdims=True)
    side = (
        np.einsum("fti,fki->ftk", normal, s)
        - np.einsum("fti,fti->ft", normal, tri[:, :, 0])[..., None]
    )
    assert side.max() <= 1e-9 * max(1.0, np.abs(v).max())
    assert (straight.trim_angle == tapered.trim_angle).all() and straight.thickness == thickness


def _reader(name: str) -> str:
    exe = shutil.which(name)
    if exe is None:
        if os.environ.get("CI"):
            pytest.fail(f"{name} is not installed in CI")
        pytest.skip(f"{name} not installed")
    return exe


@cases(*HINGES)
def test_librecad_reads_every_sheet(case: Case, tmp_path: Path):
    exe = _reader("librecad")
    paths = [*_files(case, "sheet"), *_files(case, "membrane")]
    env = dict(os.environ, QT_QPA_PLATFORM="offscreen")
    done = subprocess.run(
        [exe, "dxf2pdf", "-a", "-t", str(tmp_path), *map(str, paths)],
        env=env, capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    for path in paths:
        pdf = tmp_path / f"{path.stem}.pdf"
        assert pdf.exists() and pdf.read_bytes().startswith(b"%PDF"), done.stdout + done.stderr
        # a contour prints to about 1 kB: a drawing with one per panel is far above empty
        assert pdf.stat().st_size > 2000, path.name


@cases(*PRINTED)
def test_prusaslicer_slices_the_flat_print(case: Case, tmp_path: Path):
    """Every method that prints, every pattern type: PrusaSlicer reads the flat print as
    manifold, with one part per panel (or per flexure sheet), and slices it."""
    flat = case.out / f"{case.config['name']}_flat.stl"
    parts = case.cp.n_sheets if case.hinge == "flexure" else case.cp.n_faces
    prusa_slice(flat, _mesh(flat).extents, parts, tmp_path)


@pytest.mark.parametrize("seed", range(3))
def test_a_gap_too_wide_for_the_panels_is_refused_with_the_gap_that_works(
    seed: int, tmp_path: Path
):
    """Panels with sides shorter than the hinge gap (a tight helix, wide strip) lose their
    back at any fold: the refusal names fabrication.hinge_gap and the largest gap that works,
    and that gap is tight (every back kept just below it, some lost just above)."""
    rng = np.random.default_rng(200 + seed)
    path = tmp_path / "c.yaml"
    config = {
        "curve": {"type": "helix", "radius": 20, "pitch": 10, "samples": int(rng.integers(40, 60))},
        "pattern": {"type": "strip", "fold_angle": 90, "width": float(rng.uniform(46, 49))},
    }
    path.write_text(yaml.safe_dump(config), encoding="utf-8")
    cp = build(load_config(path)).cp
    thickness, kerf = float(rng.uniform(1.0, 3.0)), 0.15
    untrimmed = np.zeros(len(topology(cp.faces, cp.n_vertices).edges))
    with pytest.raises(GeometryError) as err:
        refuse_vanishing_backs(cp, untrimmed, thickness, 2.0, kerf)
    assert err.value.key == "fabrication.hinge_gap"
    gap = float(
        re.search(r"the largest gap that keeps every panel is ([0-9.e-]+) mm", str(err.value))[1]
    )
    assert 0 < gap < 2.0
    # 3 significant digits: just below keeps every back, just above loses one
    assert not degenerate_panels(panel_solids(cp, untrimmed, thickness, 0.99 * gap)).any()
    assert degenerate_panels(panel_solids(cp, untrimmed, thickness, 1.01 * gap)).any()
    refuse_vanishing_backs(cp, untrimmed, thickness, 0.99 * gap, kerf)  # no refusal


@pytest.mark.parametrize("hinge", ["membrane", "none"])
def test_cut_and_printed_files_are_the_same_bytes_every_time(hinge: str, tmp_path: Path):
    """The same design twice: the same sheets, membrane marks and (spread) prints."""
    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    a = _make(tmp_path / "a", "tessellation", hinge, seed=5)
    b = _make(tmp_path / "b", "tessellation", hinge, seed=5)
    files = sorted(p.name for p in a.out.iterdir() if p.suffix in (".dxf", ".svg", ".stl"))
    assert any(n.endswith("_flat.stl") for n in files) and any(n.endswith(".dxf") for n in files)
    assert files == sorted(p.name for p in b.out.iterdir() if p.suffix in (".dxf", ".svg", ".stl"))
    for name in files:
        assert (a.out / name).read_bytes() == (b.out / name).read_bytes(), name


def _box(lo, hi) -> np.ndarray:
    (x0, y0, z0), (x1, y1, z1) = lo, hi
    return np.array(
        [[x0, y0, z1], [x1, y0, z1], [x1, y1, z1], [x0, y1, z1],
         [x0, y0, z0], [x1, y0, z0], [x1, y1, z0], [x0, y1, z0]],
        dtype=float,
    )  # fmt: skip


@pytest.mark.parametrize("seed", range(3))
def test_panels_that_touch_in_the_folded_state_are_written_as_one_body(seed: int, tmp_path):
    """Glued panels (sharing a face, turned and moved anywhere) make one closed body in the
    folded STL; panels that do not touch stay separate shells, written as they are."""
    rng = np.random.default_rng(300 + seed)
    a, b, c = _box((0, 0, 0), (1, 1, 1)), _box((1, 0, 0), (2, 1, 1)), _box((5, 0, 0), (6, 1, 1))
    q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    q *= np.sign(np.linalg.det(q))  # a rotation
    shift = rng.uniform(-200, 200, 3)
    scale = rng.uniform(2, 20)
    designed = np.stack([a, b, c]) * scale @ q.T + shift
    assert shares_corners(designed) and not shares_corners(designed[[0, 2]])
    flat = np.stack([a, b + [0.5, 0, 0], c])  # a laid-out print
    _, folded = stl_files(tmp_path, "x", flat, designed)
    mesh = _mesh(folded)
    edges = np.sort(mesh.edges, axis=1)
    assert np.all(np.unique(edges, axis=0, return_counts=True)[1] == 2)
    assert mesh.is_watertight and mesh.is_winding_consistent
    bodies = mesh.split(only_watertight=False)
    # the glued pair fused into one body of twice the volume, the third box on its own
    volumes = sorted(b.volume / scale**3 for b in bodies)
    np.testing.assert_allclose(volumes, [1.0, 2.0], rtol=1e-5)
    assert mesh.volume == pytest.approx(3 * scale**3, rel=1e-5)


@pytest.mark.parametrize("hinge", HINGES)
def test_the_sweep_checks_the_panels_as_made(hinge: str, tmp_path: Path, monkeypatch):
    """Laser-cut boards are swept as straight prisms, prints and scored sheets tapered: the
    panels the pipeline hands the sweep, and the same ones it writes."""
    import fabgen.fabrication.interference as interference

    swept = []
    original = interference.sweep_motion

    def recording(cp, panels, *args, **kwargs):
        swept.append(panels)
        return original(cp, panels, *args, **kwargs)

    # the pipeline imports the sweep when it sweeps, so it calls this one
    monkeypatch.setattr(interference, "sweep_motion", recording)
    case = _make(tmp_path, "zigzag", hinge, seed=11)
    (panels,) = swept
    straight = np.abs(panels.vertices[:, :4, :2] - panels.vertices[:, 4:, :2]).max(axis=(1, 2))
    if hinge in ("membrane", "none"):
        np.testing.assert_array_equal(straight, 0.0)
    else:  # the taper shows on every panel with a closing crease
        faces_edges = topology(case.cp.faces, case.cp.n_vertices).face_edges
        closing = panels.trim_angle[faces_edges].max(axis=1) > 1e-6
        assert closing.any() and np.all(straight[closing] > 0)
    if hinge != "scored":  # the folded print holds exactly these panels
        mesh = _mesh(case.out / f"{case.config['name']}_folded.stl")
        volume = np.abs(
            np.einsum(
                "nti,nti->n",
                (p := panels.vertices[:, HEX_TRIANGLES])[:, :, 0],
                np.cross(p[:, :, 1], p[:, :, 2]),
            )
        ).sum()
        assert mesh.volume == pytest.approx(volume / 6, rel=1e-5)


def test_a_scored_sheet_of_board_is_refused(tmp_path: Path, capsys):
    """Board does not fold at a score: hinge: scored with the default 3 mm is refused on
    fabrication.thickness (exit 2, no traceback), naming the method that takes board."""
    path = tmp_path / "board.yaml"
    config = {
        "curve": {"type": "helix", "radius": 60, "pitch": 100, "samples": 16},
        "pattern": PATTERNS["strip"],
        "fabrication": {"hinge": "scored"},
    }
    path.write_text(yaml.safe_dump(config), encoding="utf-8")
    assert main(["make", str(path), "-o", str(tmp_path / "out"), "-q"]) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err
    assert re.search(r"fabrication\.thickness.*not 3(\.0)? mm board.*hinge: membrane", err), err
    assert not (tmp_path / "out").exists()
    config["fabrication"]["thickness"] = 1.0  # the thickest sheet it takes
    path.write_text(yaml.safe_dump(config), encoding="utf-8")
    assert main(["make", str(path), "-o", str(tmp_path / "out"), "-q", "--formats", "json"]) == 0


@pytest.mark.parametrize("seed", range(3))
def test_spread_apart_parts_every_two_by_the_gap_and_keeps_their_shapes(seed: int):
    """Random convex quads, some touching or overlapping: after the shifts every two are
    more than the gap apart, each moved without turning, and a layout already apart stays."""
    rng = np.random.default_rng(400 + seed)
    n = 60
    ang = np.sort(rng.uniform(0, 2 * np.pi, (n, 4)), axis=1)
    quads = np.stack([np.cos(ang), np.sin(ang)], axis=-1) * rng.uniform(2, 6, (n, 1, 1))
    quads += rng.uniform(0, 40, (n, 1, 2))  # crowded: many overlap
    gap = float(rng.uniform(0.5, 2.0))
    shift = spread_apart(quads, gap)
    moved = shapely.polygons(quads + shift[:, None])
    i, j = shapely.STRtree(moved).query(moved, predicate="dwithin", distance=gap)
    assert np.all(i == j)
    assert np.abs(shift).max() > 0
    apart = quads + shift[:, None] * 1.5  # further out: already apart
    np.testing.assert_array_equal(spread_apart(apart, gap), 0.0)
