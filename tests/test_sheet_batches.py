"""The laser sheets' batched paths give what the one-by-one ones give, bit for bit.

Each fast path (all panels in one shapely call, ids tested without placing marks, glyphs
cached, boxes and borders by sorted keys) is compared with the plain computation it
replaced, on the example designs and on mirrored and turned placements.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import shapely
from shapely.geometry import Polygon
from shapely.geometry.polygon import orient

from fabgen.config import load_config
from fabgen.export.labels import ids_fit, place_labels
from fabgen.export.sheet_drawing import _contour_strokes, _contours_strokes
from fabgen.export.sheet_panels import FromBack
from fabgen.export.stroke_font import GLYPHS, _rotation, text_box_corners, text_lines
from fabgen.fabrication.layout import Placement, find_pieces, kerf_offset, kerf_offsets
from fabgen.fabrication.layout.pieces import _border_sides
from fabgen.fabrication.panels import panel_solids
from fabgen.geometry.mesh import topology
from fabgen.pipeline import build

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module", params=["helix_strip", "bspline_tessellation", "helix_cellular"])
def plan(request):
    return build(load_config(ROOT / "configs" / f"{request.param}.yaml"))


def _same_polygons(a, b) -> bool:
    return len(a) == len(b) and all(
        np.array_equal(shapely.get_coordinates(p), shapely.get_coordinates(q))
        for p, q in zip(a, b, strict=True)
    )


@pytest.mark.parametrize("kerf", [0.0, 0.15, 0.4])
def test_kerf_offsets_are_kerf_offset_of_each(plan, kerf):
    quads = plan.cp.vertices_2d[plan.cp.faces]
    one_by_one = [kerf_offset(Polygon(q), kerf) for q in quads]
    assert _same_polygons(kerf_offsets(quads, kerf), one_by_one)
    place = Placement(0, 0, 0.7, np.array([30.0, -4.0]))
    for placed in (place, FromBack(place, 600.0)):
        want = [placed.apply_polygon(p) for p in one_by_one]
        assert _same_polygons(placed.apply_polygons(kerf_offsets(quads, kerf)), want)
        if isinstance(placed, FromBack):  # oriented once after the mirror: the same rings
            raw = kerf_offsets(quads, kerf, oriented=False)
            assert _same_polygons(placed.apply_polygons(raw), want)
    assert all(orient(p, 1.0).equals_exact(p, 0) for p in kerf_offsets(quads, kerf))


def test_border_sides_are_topology_borders(plan):
    for faces in find_pieces(plan.cp):
        sub = plan.cp.faces[faces]
        topo = topology(sub, plan.cp.n_vertices)
        want = ~topo.interior_edge[topo.face_edges]
        assert np.array_equal(_border_sides(sub, plan.cp.n_vertices), want)


def test_border_sides_refuse_an_inconsistent_mesh():
    faces = np.array([[0, 1, 2, 3], [0, 1, 4, 5]])  # side 0 -> 1 run twice the same way
    with pytest.raises(ValueError, match="consistently oriented"):
        _border_sides(faces, 6)


def test_ids_fit_is_place_labels_on_panel(plan):
    cp = plan.cp
    panels = panel_solids(cp, cp.fold_angle, plan.loaded.config.fabrication.thickness, 0.4)
    ids = np.arange(cp.n_faces)
    for quads in (cp.vertices_2d[cp.faces], panels.vertices[:, 4:, :2]):
        for scale in (1.0, 0.3):  # small panels: ids that do not fit
            q = quads * scale
            letters = np.full(q.shape[:2], "", dtype=str)
            letters[:, 0] = "M"
            want = place_labels(q, letters, ids).on_panel
            assert np.array_equal(ids_fit(q, ids), want)
    assert ids_fit(np.zeros((0, 4, 2)), np.zeros(0, dtype=int)).shape == (0,)


def test_contours_strokes_are_contour_strokes():
    square = Polygon([(0, 0), (4, 0), (4, 4), (0, 4)])
    holed = Polygon(square.exterior.coords, [[(1, 1), (1, 2), (2, 2), (2, 1)]])
    five = Polygon([(0, 0), (4, 0), (5, 2), (4, 4), (0, 4)])
    for polys in ([square, five, square], [square, holed], [five], []):
        got = _contours_strokes(polys, "CUT")
        want = [s for p in polys for s in _contour_strokes(p, "CUT")]
        assert len(got) == len(want)
        for g, w in zip(got, want, strict=True):
            assert g.layer == w.layer and g.closed == w.closed
            assert np.array_equal(g.points, w.points)


def _reference_lines(text: str, centre, angle: float, height: float) -> list[np.ndarray]:
    """The polylines of a text glyph by glyph, as the font drew them before its caches."""
    chars = [c for c in text if c in GLYPHS]
    width = sum(GLYPHS[c][0] for c in chars) + 0.25 * max(len(chars) - 1, 0)
    origin = np.array([width / 2, 0.5])
    out, x = [], 0.0
    for c in chars:
        advance, strokes = GLYPHS[c]
        for line in strokes:
            out.append((np.asarray(line, dtype=float) + [x, 0.0] - origin) * height)
        x += advance + 0.25
    if angle == 0.0:
        return [p + centre for p in out]
    return [p @ _rotation(angle).T + centre for p in out]


@pytest.mark.parametrize("text", ["M", "o", "7", "1048", "117 X52 Y131 NEXT TO 116 118", "?"])
def test_cached_glyphs_draw_the_same_lines_and_boxes(text):
    rng = np.random.default_rng(11)
    for height in (1.2, 1.5, 2.0, 3.0):
        for angle in (0.0, 0.4, -1.3):
            centre = rng.uniform(-500.0, 900.0, 2)
            got = text_lines(text, centre, angle, height)
            want = _reference_lines(text, centre, angle, height)
            assert len(got) == len(want)
            assert all(np.array_equal(g, w) for g, w in zip(got, want, strict=True))
            local = text_box_corners(text, np.zeros(2), 0.0, height)
            for a in (0.0, angle):  # upright skips the turn: the same numbers
                want = local @ _rotation(a).T + centre
                assert np.array_equal(text_box_corners(text, centre, a, height), want)


def test_drawing_of_runs_is_the_stable_layer_sort():
    """Runs put in drawing order are the strokes sorted by layer rank (stable), and the
    drawing's layers and a restyled copy hold the same strokes."""
    from fabgen.export.laser_style import DEFAULT_STYLE
    from fabgen.export.sheet_drawing import _ORDER, SheetDrawing, Stroke, _strokes

    rng = np.random.default_rng(3)
    layers = ["CUT", "ENGRAVE", "PERFORATE", "ENGRAVE", "SCORE_VALLEY", "CUT", "MEMBRANE"]
    runs, flat = [], []
    for k, layer in enumerate(layers):
        pts = list(rng.uniform(0, 100, (k % 3 + 1, 2 + k % 2, 2)))
        closed = layer == "CUT"
        run = _strokes(layer, pts, closed)
        assert run == [Stroke(layer, p, closed) for p in pts]
        assert all(type(s) is Stroke for s in run)
        runs.append(run)
        flat += run
    runs.insert(2, [])  # an empty run is nothing
    d = SheetDrawing.of_runs("t", (100.0, 50.0), runs)
    want = sorted(flat, key=lambda s: _ORDER.index(s.layer))
    assert [id(s) for s in d.strokes] == [id(s) for s in want]
    plain = SheetDrawing("t", (100.0, 50.0), want)
    restyled = d.with_style(DEFAULT_STYLE)
    for other in (plain, restyled):
        assert other.layers == d.layers
        for layer in d.layers:
            assert [id(s) for s in other.layer(layer)] == [id(s) for s in d.layer(layer)]
