"""Laser layout and DXF sheets: units, contours, creases once, kerf, fit, self-overlap, LibreCAD."""

from __future__ import annotations

import functools
import os
import re
import subprocess
import sys
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import ezdxf
import numpy as np
import pytest
import shapely
from readers import assert_librecad_prints
from shapely.geometry import Polygon

from fabgen.config import load_config
from fabgen.export.dxf import write_laser_files
from fabgen.export.laser_style import LAYERS
from fabgen.export.sheet_drawing import PERF_BRIDGE, perforation, sheet_drawings
from fabgen.export.sheet_layout import laser_layout
from fabgen.fabrication.layout import (
    MITRE_LIMIT,
    LayoutError,
    SheetLayout,
    layout_sheets,
    self_overlap,
)
from fabgen.fabrication.made import as_made
from fabgen.fabrication.panels import PanelSolids, panel_solids
from fabgen.geometry.curves import helix_points
from fabgen.geometry.errors import GeometryError
from fabgen.geometry.mesh import CreasePattern, edges_of_faces
from fabgen.geometry.strip import build_strip
from fabgen.pipeline import build

ROOT = Path(__file__).resolve().parents[1]
NS = {"svg": "http://www.w3.org/2000/svg"}
TOL = 1e-6


@dataclass
class Case:
    name: str
    cp: CreasePattern
    layout: SheetLayout
    hinge: str
    panels: PanelSolids | None
    mountain: str
    files: list[Path]


def _case(
    tmp: Path, config: str, sheet=None, hinge=None, mountain="perforate", thickness=None
) -> Case:
    plan = build(load_config(ROOT / "configs" / f"{config}.yaml"))
    fab = plan.loaded.config.fabrication
    hinge = hinge or fab.hinge
    panels = None
    if hinge in CUT_PANELS:
        # designed fold angles as the largest the panels are trimmed for; straight prisms
        t = thickness or fab.thickness
        panels = as_made(panel_solids(plan.cp, plan.cp.fold_angle, t, fab.hinge_gap), hinge)
    # with room for the parts lists, as make() lays the sheets out
    layout = laser_layout(plan.cp, sheet or fab.sheet, fab.kerf, hinge, fab.labels, panels)
    name = f"{config}-{hinge}-{mountain}"
    files = write_laser_files(
        tmp, plan.cp, layout, name, hinge=hinge, labels=fab.labels, panels=panels,
        mountain=mountain,
    )  # fmt: skip
    return Case(name, plan.cp, layout, hinge, panels, mountain, files)


#: Hinge methods whose panels are cut one by one (the rest cut whole scored pieces).
CUT_PANELS = ("membrane", "none")

CASES = {
    "strip": dict(config="helix_strip"),
    "strip_scored": dict(config="helix_strip", hinge="scored"),
    "strip_scored_mountains": dict(config="helix_strip", hinge="scored", mountain="score"),
    "strip_flexure": dict(config="helix_strip", hinge="flexure"),
    "cellular": dict(config="helix_cellular"),
    "cellular_small_sheets": dict(config="helix_cellular", sheet=(300.0, 200.0)),
    "strip_loose_panels": dict(config="helix_strip", hinge="none"),
    "tessellation_loose_panels": dict(config="bspline_tessellation", hinge="none", thickness=1.0),
}


@pytest.fixture(scope="module", params=list(CASES))
def case(request, tmp_path_factory) -> Case:
    return _case(tmp_path_factory.mktemp(request.param), **CASES[request.param])


def sheet_quads(case: Case, place, quads: np.ndarray) -> np.ndarray:
    """Crease-pattern points on the sheet as the writer draws them: a membrane build's
    sheets are seen from the back (mirrored left to right), every other sheet as placed."""
    out = place.apply(quads)
    if case.hinge == "membrane":
        out[..., 0] = case.layout.sheet_size[0] - out[..., 0]
    return out


def sheet_polygon(case: Case, place, poly: Polygon) -> Polygon:
    return shapely.transform(poly, lambda xy: sheet_quads(case, place, xy))


def dxf_files(case: Case, kind: str = "sheet") -> list[Path]:
    return [p for p in case.files if re.fullmatch(rf".*_{kind}_\d\d\.dxf", p.name)]


@dataclass(frozen=True)
class Entity:
    """What the tests read of a DXF entity."""

    kind: str
    layer: str
    color: int
    closed: bool
    points: np.ndarray  # (k, 2)


@functools.cache
def _read(path: Path) -> tuple[Entity, ...]:
    out = []
    for e in ezdxf.readfile(path).modelspace():
        if e.dxftype() == "LINE":
            pts = np.array([[e.dxf.start.x, e.dxf.start.y], [e.dxf.end.x, e.dxf.end.y]])
            closed = False
        else:
            pts = np.array([(x, y) for x, y in e.get_points("xy")])
            closed = bool(e.closed)
        out.append(Entity(e.dxftype(), e.dxf.layer, e.dxf.get("color", 256), closed, pts))
    return tuple(out)


def entities(path: Path) -> tuple[Entity, ...]:
    return _read(Path(path))


def points_of(e: Entity) -> np.ndarray:
    return e.points


def segments_of(e: Entity) -> np.ndarray:
    p = e.points
    if e.closed:
        p = np.vstack([p, p[:1]])
    return np.hstack([p[:-1], p[1:]])


def canonical(seg: np.ndarray) -> np.ndarray:
    a, b = seg[:, :2], seg[:, 2:]
    swap = (a[:, 0] > b[:, 0]) | ((a[:, 0] == b[:, 0]) & (a[:, 1] > b[:, 1]))
    return np.where(swap[:, None], np.hstack([b, a]), seg)


def on_layer(path: Path, layer: str) -> list[Entity]:
    return [e for e in entities(path) if e.layer == layer]


def test_files_are_named_per_sheet(case: Case):
    n = case.layout.n_sheets
    stem = case.name
    expected = [f"{stem}_sheet_{i:02d}.dxf" for i in range(1, n + 1)]
    assert [p.name for p in dxf_files(case)] == expected
    svgs = [p.name for p in case.files if p.suffix == ".svg"]
    membranes = [p.name for p in dxf_files(case, "membrane")]
    sheet_svgs = [f"{stem}_sheet_{i:02d}.svg" for i in range(1, n + 1)]
    if case.hinge == "membrane":
        assert membranes == [f"{stem}_membrane_{i:02d}.dxf" for i in range(1, n + 1)]
        assert svgs == sheet_svgs + [m.replace(".dxf", ".svg") for m in membranes]
    else:
        assert membranes == []
        assert svgs == sheet_svgs
    assert all(p.stat().st_size > 0 for p in case.files)


def test_spills_onto_more_sheets():
    cp = build(load_config(ROOT / "configs" / "helix_cellular.yaml")).cp
    assert layout_sheets(cp, (600, 400)).n_sheets == 1
    small = layout_sheets(cp, (300, 200))
    assert small.n_sheets >= 2
    assert sorted(p.piece for p in small.placements) == list(range(cp.n_sheets))


def test_audit_units_and_entities(case: Case):
    for path in [*dxf_files(case), *dxf_files(case, "membrane")]:
        doc = ezdxf.readfile(path)
        auditor = doc.audit()
        assert not auditor.has_errors, (path.name, [str(e) for e in auditor.errors])
        assert doc.header["$INSUNITS"] == 4
        assert doc.header["$MEASUREMENT"] == 1
        assert doc.dxfversion == "AC1024"  # R2010
        msp = list(doc.modelspace())
        assert msp, path.name
        assert not doc.modelspace().query("SPLINE")
        for e in msp:
            assert e.dxftype() in ("LINE", "LWPOLYLINE"), e.dxftype()
            assert e.dxf.layer in LAYERS
            assert e.dxf.hasattr("color") and e.dxf.color == LAYERS[e.dxf.layer]
            assert doc.layers.get(e.dxf.layer).color == LAYERS[e.dxf.layer]
        cut_layer = "MEMBRANE" if "_membrane_" in path.name else "CUT"
        cuts = [e for e in msp if e.dxf.layer == cut_layer]
        assert cuts
        assert all(e.dxftype() == "LWPOLYLINE" and e.closed for e in cuts)
        assert {e.dxf.layer for e in msp} <= (
            {"MEMBRANE", "ENGRAVE"} if cut_layer == "MEMBRANE" else set(LAYERS) - {"MEMBRANE"}
        )


def test_no_segment_twice(case: Case):
    for path in [*dxf_files(case), *dxf_files(case, "membrane")]:
        seg = canonical(np.vstack([segments_of(e) for e in entities(path)]))
        assert np.all(np.linalg.norm(seg[:, 2:] - seg[:, :2], axis=1) > TOL)
        keys = np.round(seg / TOL).astype(np.int64)
        assert len(np.unique(keys, axis=0)) == len(keys), path.name


def test_every_crease_once_on_its_layer(case: Case):
    cp, layout = case.cp, case.layout
    xy, sheet_of = layout.vertex_positions(cp)
    paths = dxf_files(case)
    if case.hinge in CUT_PANELS:
        for path in paths:
            assert not on_layer(path, "SCORE_VALLEY") + on_layer(path, "SCORE_MOUNTAIN")
            assert not on_layer(path, "PERFORATE")
        return
    mountain_layer = "SCORE_MOUNTAIN" if case.mountain == "score" else "PERFORATE"
    for kind, layer in (("V", "SCORE_VALLEY"), ("M", mountain_layer)):
        ids = np.flatnonzero(cp.assignment == kind)
        assert len(ids)
        found = 0
        for s, path in enumerate(paths):
            lines = on_layer(path, layer)
            assert all(e.kind == "LINE" for e in lines)
            seg = np.array([points_of(e).ravel() for e in lines]).reshape(-1, 4)
            mine = ids[sheet_of[cp.edges[ids, 0]] == s]
            a, b = xy[cp.edges[mine, 0]], xy[cp.edges[mine, 1]]
            if layer != "PERFORATE":
                want = canonical(np.hstack([a, b]))
                got = canonical(seg)
                d = np.abs(got[:, None, :] - want[None, :, :]).max(axis=2)
                assert np.all((d < TOL).sum(axis=1) == 1)  # every line is one crease
                assert np.all((d < TOL).sum(axis=0) == 1)  # every crease is one line
            else:
                # dashes: each lies on exactly one mountain crease, inside its end bridges
                u = (b - a) / np.linalg.norm(b - a, axis=1)[:, None]
                length = np.linalg.norm(b - a, axis=1)
                owner = []
                for pq in seg.reshape(-1, 2, 2):
                    rel = pq[:, None, :] - a[None]  # (2, k, 2)
                    t = (rel * u[None]).sum(axis=-1)
                    off = rel - t[..., None] * u[None]
                    ok = (np.linalg.norm(off, axis=-1) < TOL).all(axis=0)
                    ok &= (t > -TOL).all(axis=0) & (t < length + TOL).all(axis=0)
                    assert ok.sum() == 1
                    k = int(np.flatnonzero(ok)[0])
                    assert (
                        min(t[:, k].min(), length[k] - t[:, k].max())
                        >= min(PERF_BRIDGE, length[k] / 3) - TOL
                    )
                    owner.append(k)
                assert sorted(set(owner)) == list(range(len(mine)))
            found += len(mine)
        assert found == len(ids)


def test_perforation_dashes():
    a, b = np.array([0.0, 0.0]), np.array([10.0, 0.0])
    d = perforation(a, b)
    assert len(d) == 3
    starts = [float(s[0, 0]) for s in d]
    assert starts[0] == pytest.approx(1.0)
    assert all(float(s[1, 0] - s[0, 0]) == pytest.approx(2.0) for s in d)
    assert float(d[-1][1, 0]) == pytest.approx(9.0)
    short = perforation(a, np.array([1.5, 0.0]))
    assert len(short) == 1 and float(short[0][0, 0]) == pytest.approx(0.5)


def _cut_polygons(path: Path, layer: str = "CUT") -> list[Polygon]:
    return [Polygon(points_of(e)) for e in on_layer(path, layer)]


def _raw_parts(case: Case, sheet: int) -> list[Polygon]:
    """Designed parts on one laser sheet: piece outlines, or panel backs for loose panels."""
    out = []
    for k in case.layout.on_sheet(sheet):
        place = case.layout.placements[k]
        if case.hinge in CUT_PANELS:
            for f in case.layout.pieces[k]:
                out.append(sheet_polygon(case, place, Polygon(case.panels.vertices[f, 4:, :2])))
        else:
            out.append(sheet_polygon(case, place, case.layout.outlines[k]))
    return out


def test_kerf_offset(case: Case):
    # the cut sheets of every build; the membrane sheets of membrane builds
    for layer in ("CUT", "MEMBRANE") if case.hinge == "membrane" else ("CUT",):
        _check_kerf(case, layer)


def _check_kerf(case: Case, layer: str):
    kind = "membrane" if layer == "MEMBRANE" else "sheet"
    half = case.layout.kerf / 2
    for s, path in enumerate(dxf_files(case, kind)):
        cuts = _cut_polygons(path, layer)
        raws = _raw_parts(case, s) if layer == "CUT" else [
            sheet_polygon(case, case.layout.placements[k], case.layout.outlines[k])
            for k in case.layout.on_sheet(s)
        ]  # fmt: skip
        assert len(cuts) == len(raws)
        tree = shapely.STRtree(cuts)
        for raw in raws:
            hits = [int(i) for i in tree.query(raw.representative_point())]
            hits = [i for i in hits if cuts[i].contains(raw)]
            assert len(hits) == 1
            cut = cuts[hits[0]]
            # every point of the cut path is kerf/2 out, up to mitred corners
            assert cut.exterior.distance(raw) >= half - TOL
            assert raw.buffer(MITRE_LIMIT * half).contains(cut)
            grown = cut.area - raw.area
            expected = raw.length * half
            corners = len(raw.exterior.coords) - 1
            assert abs(grown - expected) <= 0.01 * expected + corners * MITRE_LIMIT * half**2


def test_inside_sheet_and_apart(case: Case):
    w, h = case.layout.sheet_size
    margin = case.layout.margin
    for path in [*dxf_files(case), *dxf_files(case, "membrane")]:
        pts = np.vstack([points_of(e) for e in entities(path)])
        assert pts.min() >= 0 and np.all(pts.max(axis=0) <= [w, h])
        layer = "MEMBRANE" if "_membrane_" in path.name else "CUT"
        cuts = _cut_polygons(path, layer)
        box = np.array([c.bounds for c in cuts])
        assert box[:, :2].min() >= margin - TOL
        assert np.all(box[:, 2:].max(axis=0) <= np.array([w, h]) - margin + TOL)
        assert all(c.is_valid for c in cuts)
        tree = shapely.STRtree(cuts)
        i, j = tree.query(cuts, predicate="intersects")
        assert np.all(i == j), "contours on one sheet touch or overlap"


def test_never_mirrored(case: Case):
    xy, _ = case.layout.vertex_positions(case.cp)
    q = xy[case.cp.faces]
    x, y = q[..., 0], q[..., 1]
    area = 0.5 * (x * np.roll(y, -1, axis=1) - y * np.roll(x, -1, axis=1)).sum(axis=1)
    assert np.all(area > 0)


def test_svg_preview_matches(case: Case):
    for path in [*dxf_files(case), *dxf_files(case, "membrane")]:
        svg = path.with_suffix(".svg")
        root = ET.fromstring(svg.read_bytes())
        w, h = case.layout.sheet_size
        assert root.get("width") == f"{w:g}mm" and root.get("viewBox") == f"0 0 {w:g} {h:g}"
        for layer in LAYERS:
            want = len(on_layer(path, layer))
            groups = root.findall(f"svg:g[@id='{layer}']", NS)
            got = len(list(groups[0])) if groups else 0
            assert got == want, (svg.name, layer)


def test_deterministic(tmp_path: Path):
    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    a = _case(tmp_path / "a", "helix_strip")
    b = _case(tmp_path / "b", "helix_strip")
    for p, q in zip(a.files, b.files, strict=True):
        assert p.read_bytes() == q.read_bytes(), p.name


def test_hinge_gap_narrower_than_kerf_refused():
    plan = build(load_config(ROOT / "configs" / "helix_strip.yaml"))
    cp = plan.cp
    layout = layout_sheets(cp, (600, 400), kerf=0.5)
    panels = panel_solids(cp, cp.fold_angle, 3.0, gap=0.3)
    with pytest.raises(GeometryError, match="wider than the kerf"):
        sheet_drawings(cp, layout, "x", hinge="none", panels=panels)
    with pytest.raises(ValueError, match="needs panels"):
        sheet_drawings(cp, layout, "x", hinge="none")


def _helix_strip(turns: float) -> CreasePattern:
    cp, _ = build_strip(helix_points(40.0, 30.0, turns, 120), np.radians(90.0), 10.0)
    return cp


def test_spiral_overlap_is_flagged():
    cp = _helix_strip(2.5)
    found = self_overlap(cp)
    assert found.overlaps
    assert found.pieces_needed == 2
    # the faces it names really overlap, and no pair are neighbours
    quads = cp.faces[found.pairs]
    assert not (quads[:, 0, :, None] == quads[:, 1, None, :]).any()
    polys = shapely.polygons(cp.vertices_2d[quads])
    assert np.all(shapely.area(shapely.intersection(polys[:, 0], polys[:, 1])) > 1e-3)
    # the split it proposes leaves no overlap in any run of columns
    faces = np.arange(cp.n_faces)
    from fabgen.fabrication.layout import piece_columns

    cols = piece_columns(cp, faces)
    bounds = [0, *found.cuts, int(cols.max()) + 1]
    for lo, hi in zip(bounds[:-1], bounds[1:], strict=True):
        part = faces[(cols >= lo) & (cols < hi)]
        assert not self_overlap(cp, part).overlaps
    with pytest.raises(LayoutError, match="needs 2 pieces") as err:
        layout_sheets(cp, (2000.0, 2000.0))
    assert err.value.key == "curve" and err.value.pieces_needed == 2


def test_one_turn_is_not_flagged():
    cp = _helix_strip(1.0)
    assert not self_overlap(cp).overlaps
    assert layout_sheets(cp, (600.0, 400.0)).n_sheets == 1


def test_piece_larger_than_sheet_refused():
    cp = build(load_config(ROOT / "configs" / "helix_strip.yaml")).cp
    with pytest.raises(LayoutError, match=r"150 x 100 mm sheet") as err:
        layout_sheets(cp, (150.0, 100.0))
    assert err.value.key == "fabrication.sheet"
    assert "measures 192" in str(err.value)


def test_opens_in_librecad(case: Case, tmp_path: Path):
    assert_librecad_prints([*dxf_files(case), *dxf_files(case, "membrane")], tmp_path)


def _ring_pattern(size: float = 30.0) -> CreasePattern:
    """A 3 x 3 grid of square panels without the middle one: a piece with a hole."""
    n = 4
    xy = np.array([[i * size / 3, j * size / 3] for j in range(n) for i in range(n)])
    faces = np.array(
        [
            [j * n + i, j * n + i + 1, (j + 1) * n + i + 1, (j + 1) * n + i]
            for j in range(3)
            for i in range(3)
            if (i, j) != (1, 1)
        ]
    )
    edges, face_edges = edges_of_faces(faces)
    counts = np.bincount(face_edges.ravel(), minlength=len(edges))
    assignment = np.where(counts == 1, "B", np.where(np.arange(len(edges)) % 2, "M", "V"))
    return CreasePattern(
        vertices_2d=xy,
        vertices_3d=np.column_stack([xy, np.zeros(len(xy))]),
        faces=faces,
        edges=edges,
        assignment=assignment,
        fold_angle=np.zeros(len(edges)),
        curve_vertices=[np.arange(n)],
        driver_edge=0,
    )


def test_holes_are_offset_into_the_waste():
    cp = _ring_pattern()
    kerf = 0.4
    layout = layout_sheets(cp, (100.0, 100.0), kerf=kerf)
    outline = layout.outlines[0]
    assert len(outline.interiors) == 1
    assert outline.area == pytest.approx(8 * 100.0)
    (sheet,), _ = sheet_drawings(cp, layout, "ring", hinge="flexure", labels=False)
    cuts = sheet.layer("CUT")
    assert [c.closed for c in cuts] == [True, True]
    hole, outer = (Polygon(c.points) for c in cuts)  # holes come first
    assert outer.area == pytest.approx((30 + kerf) ** 2)  # square: exact with mitre joins
    assert hole.area == pytest.approx((10 - kerf) ** 2)
    assert not sheet.layer("ENGRAVE")
    assert len(sheet.layer("SCORE_VALLEY")) == int((cp.assignment == "V").sum())


def test_dxf_bytes_do_not_follow_the_string_hash(tmp_path: Path):
    """Two processes with different PYTHONHASHSEED write the same DXF (CLASSES in order)."""
    code = (
        "import sys; from pathlib import Path; import numpy as np\n"
        "from fabgen.export.dxf import write_dxf\n"
        "from fabgen.export.sheet_drawing import SheetDrawing, Stroke\n"
        "d = SheetDrawing('x', (100.0, 50.0), [Stroke('CUT', np.array([[1.0, 1], [9, 1], [9, 9]]),"
        " closed=True), Stroke('ENGRAVE', np.array([[2.0, 2], [3, 3]]))])\n"
        "write_dxf(Path(sys.argv[1]), d)\n"
    )
    data = set()
    for seed in ("1", "10"):  # before, 10 iterated ezdxf's set of types the other way
        path = tmp_path / f"{seed}.dxf"
        env = dict(os.environ, PYTHONHASHSEED=seed)
        subprocess.run([sys.executable, "-c", code, str(path)], env=env, check=True, timeout=120)
        data.add(path.read_bytes())
    assert len(data) == 1


def test_fast_writer_matches_ezdxf(case: Case, tmp_path: Path):
    """write_dxf formats the entities itself: byte for byte what ezdxf saves."""
    from fabgen.export.dxf import _fixed_metadata, dxf_document, write_dxf

    sheets, membranes = sheet_drawings(
        case.cp, case.layout, "x", hinge=case.hinge, panels=case.panels, mountain=case.mountain
    )
    for drawing in sheets + membranes:
        kinds = {(s.closed, len(s.points) == 2) for s in drawing.strokes}
        assert (True, False) in kinds  # contours, and lines or open polylines below
        doc = dxf_document(drawing)
        with _fixed_metadata():
            doc.saveas(tmp_path / "ezdxf.dxf")
        write_dxf(tmp_path / "fast.dxf", drawing)
        assert (tmp_path / "fast.dxf").read_bytes() == (tmp_path / "ezdxf.dxf").read_bytes()


def test_pieces_are_the_vertex_connected_parts():
    """find_pieces on a pattern with faces taken out: a partition into connected parts."""
    import dataclasses

    from fabgen.fabrication.layout import find_pieces

    cp = build(load_config(ROOT / "configs" / "helix_cellular.yaml")).cp
    keep = np.sort(np.random.default_rng(3).choice(cp.n_faces, cp.n_faces // 2, replace=False))
    sub = dataclasses.replace(cp, faces=cp.faces[keep], face_sheet=cp.face_sheet[keep])
    pieces = find_pieces(sub)
    assert len(pieces) > cp.n_sheets  # taking faces out split some sheets
    every = np.concatenate(pieces)
    np.testing.assert_array_equal(np.sort(every), np.arange(len(keep)))
    firsts = [(int(sub.face_sheet[g[0]]), int(g[0])) for g in pieces]
    assert firsts == sorted(firsts) and all(np.all(np.diff(g) > 0) for g in pieces)
    verts = [set(sub.faces[g].ravel().tolist()) for g in pieces]
    for i, g in enumerate(pieces):
        assert len(set(sub.face_sheet[g].tolist())) == 1
        # no vertex shared with another piece of the same sheet
        for j in range(i + 1, len(pieces)):
            if sub.face_sheet[pieces[j][0]] == sub.face_sheet[g[0]]:
                assert not verts[i] & verts[j]
        # connected: grow from the first face through shared vertices
        seen, todo = {int(g[0])}, [int(g[0])]
        while todo:
            f = todo.pop()
            for h in g:
                if int(h) not in seen and set(sub.faces[h]) & set(sub.faces[f]):
                    seen.add(int(h))
                    todo.append(int(h))
        assert seen == set(g.tolist())


def test_sheet_svg_formats_every_stroke_as_one_by_one():
    """The layer-at-once formatting gives the text a per-point loop gives (signs, -0, ties)."""
    from fabgen.export.sheet_drawing import SheetDrawing, Stroke
    from fabgen.export.sheet_svg import _fmt, sheet_svg

    rng = np.random.default_rng(3)
    pts = [
        np.array([[0.0, 50.0], [1e-5, 49.99996], [3.00005, 2.5], [1.25, 1.25]]),  # closed
        np.array([[0.12345, 7.0], [0.12345, 8.0]]),  # a line, a value shared with the others
        rng.uniform(-5, 105, size=(7, 2)),  # a polyline
        np.array([[1.0, 1.0], [2.0, 2.0], [3.0, 1.0]]),
    ]
    strokes = [
        Stroke("CUT", pts[0], True),
        Stroke("SCORE_VALLEY", pts[1]),
        Stroke("CUT", pts[2]),
        Stroke("SCORE_VALLEY", pts[3]),
    ]
    svg = sheet_svg(SheetDrawing("t", (100.0, 50.0), strokes))
    expected = []
    for s in strokes:
        p = s.points * np.array([1.0, -1.0]) + np.array([0.0, 50.0])
        text = " ".join(f"{_fmt(x)},{_fmt(y)}" for x, y in p)
        if s.closed:
            expected.append(f'<polygon points="{text}"/>')
        elif len(p) == 2:
            (x1, y1), (x2, y2) = p
            expected.append(
                f'<line x1="{_fmt(x1)}" y1="{_fmt(y1)}" x2="{_fmt(x2)}" y2="{_fmt(y2)}"/>'
            )
        else:
            expected.append(f'<polyline points="{text}"/>')
    lines = svg.splitlines()
    for element in expected:
        assert element in lines
    # 1e-5 and 50 - 49.99996 round to 0 (no "-0"); 3.00005 is just below in binary: 3
    assert '<polygon points="0,0 0,0 3,47.5 1.25,48.75"/>' in lines
    # layers in LAYERS order, strokes in drawing order within a layer
    assert lines.index(expected[0]) < lines.index(expected[2]) < lines.index(expected[1])
    assert lines.index(expected[1]) < lines.index(expected[3])


def test_fast_writer_keeps_percent_signs_in_layer_names(tmp_path: Path):
    """Layer names are literal text in the writer's two ``%`` passes: a name with ``%``
    (and ``%s``, ``%X``) is written as ezdxf writes it."""
    from fabgen.export.dxf import _fixed_metadata, dxf_document, write_dxf
    from fabgen.export.laser_style import laser_style
    from fabgen.export.sheet_drawing import SheetDrawing, Stroke

    style, _ = laser_style(
        "default", {"CUT": ("CUT 100%", None), "ENGRAVE": ("E %s %X %%", "#123456")}
    )
    strokes = [
        Stroke("ENGRAVE", np.array([[2.0, 2.0], [3.0, 3.5]])),
        Stroke("ENGRAVE", np.array([[2.0, 2.0], [3.0, 3.5], [4.25, 1.0]])),
        Stroke("CUT", np.array([[1.0, 1.0], [9.0, 1.0], [9.0, 9.0]]), closed=True),
    ]
    drawing = SheetDrawing("p", (100.0, 50.0), strokes, style)
    with _fixed_metadata():
        dxf_document(drawing).saveas(tmp_path / "ezdxf.dxf")
    write_dxf(tmp_path / "fast.dxf", drawing)
    fast = (tmp_path / "fast.dxf").read_bytes()
    assert b"CUT 100%" in fast and b"E %s %X %%" in fast
    assert fast == (tmp_path / "ezdxf.dxf").read_bytes()
