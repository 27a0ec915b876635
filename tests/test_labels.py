"""Engraved labels: inside their panels, apart, legible, and every id on its panel or listed."""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

import ezdxf
import numpy as np
import pytest
import shapely
from examples import EXAMPLE_CONFIGS
from shapely.geometry import LineString, Polygon

from fabgen.config import load_config
from fabgen.export.dxf import write_laser_files
from fabgen.export.labels import (
    _ID_SHIFTS,
    _MARK_OFFSET,
    _MARK_PLACES,
    EDGE_MARGIN,
    ID_HEIGHTS,
    LABEL_GAP,
    MARK_HEIGHTS,
    MARKER_SIZES,
    MIN_TEXT_HEIGHT,
    Labels,
    place_labels,
)
from fabgen.export.parts_list import PartsEntry, free_spot, parts_list_lines
from fabgen.export.sheet_drawing import sheet_drawings
from fabgen.export.sheet_layout import laser_layout
from fabgen.export.sheet_panels import (
    FromBack,
    crease_twins,
    edge_index,
    fold_letters,
    placed_letters,
    placed_quads,
    seen_from_back,
)
from fabgen.export.stroke_font import GLYPHS, text_strokes, text_width
from fabgen.fabrication.layout import LayoutError, SheetLayout, layout_sheets
from fabgen.fabrication.panels import PanelSolids, panel_solids, trim_cap
from fabgen.geometry.curves import helix_points
from fabgen.geometry.mesh import CreasePattern, topology
from fabgen.geometry.strip import build_strip
from fabgen.kinematics.assembly import fold_angles, structure_coefficients
from fabgen.pipeline import build

ROOT = Path(__file__).resolve().parents[1]
CONFIGS = [p.stem for p in EXAMPLE_CONFIGS]
TOL = 1e-7
#: The sheets a maker gets: scored sheet, loose panels, board panels cut for a membrane.
MODES = {
    "scored": dict(hinge="scored", cut_panels=False),
    "loose": dict(hinge="none", cut_panels=True),
    "membrane_cut": dict(hinge="membrane", cut_panels=True),
}


def _trimmed_panels(cp: CreasePattern, thickness: float, gap: float) -> PanelSolids:
    """Panels trimmed for the largest fold they allow up to 170 degrees (as ``make`` does)."""
    sign = float(np.sign(cp.fold_angle[cp.driver_edge]))
    coeff = sign * structure_coefficients(cp)
    cap = trim_cap(cp, coeff, thickness, gap, np.radians(170.0))
    return panel_solids(cp, fold_angles(coeff, [0.97 * cap])[0], thickness, gap)


@dataclass
class Sheets:
    cp: CreasePattern
    layout: SheetLayout
    panels: PanelSolids | None
    mode: str
    files: list[Path]


def _sheets(tmp: Path, cp: CreasePattern, sheet, kerf, mode: str, thickness=3.0, gap=0.5):
    opts = MODES[mode]
    panels = _trimmed_panels(cp, thickness, gap) if opts["cut_panels"] else None
    layout = laser_layout(cp, sheet, kerf, panels=panels, **opts)
    files = write_laser_files(tmp, cp, layout, "t", panels=panels, **opts)
    return Sheets(cp, layout, panels, mode, files)


@pytest.fixture(scope="module", params=[(c, m) for c in CONFIGS for m in MODES])
def example(request, tmp_path_factory) -> Sheets:
    config, mode = request.param
    plan = build(load_config(ROOT / "configs" / f"{config}.yaml"))
    fab = plan.loaded.config.fabrication
    tmp = tmp_path_factory.mktemp(f"{config}-{mode}")
    return _sheets(tmp, plan.cp, fab.sheet, fab.kerf, mode, fab.thickness, fab.hinge_gap)


def _narrow_strip(seed: int) -> CreasePattern:
    """A helix strip whose panels are a few millimetres wide (a made-up curve per seed)."""
    rng = np.random.default_rng(seed)
    radius, pitch = rng.uniform(25, 60), rng.uniform(10, 60)
    samples = int(rng.integers(20, 45))
    cp, _ = build_strip(
        helix_points(radius, pitch, rng.uniform(0.5, 0.9), samples),
        np.radians(rng.uniform(60, 120)),
        rng.uniform(3.0, 8.0),
    )
    return cp


@pytest.fixture(scope="module", params=[(s, m) for s in (1, 2, 3) for m in ("scored", "loose")])
def narrow(request, tmp_path_factory) -> Sheets:
    seed, mode = request.param
    tmp = tmp_path_factory.mktemp(f"narrow-{seed}-{mode}")
    return _sheets(tmp, _narrow_strip(seed), (600.0, 400.0), 0.15, mode, 1.0, 0.3)


def _from_back(s: Sheets) -> bool:
    """Membrane boards are drawn seen from the back (mirrored on the sheet)."""
    return s.panels is not None and MODES[s.mode]["hinge"] == "membrane"


def _placement(s: Sheets, piece: int):
    place = s.layout.placements[piece]
    return FromBack(place, s.layout.sheet_size[0]) if _from_back(s) else place


def _panel_quads(s: Sheets, piece: int) -> np.ndarray:
    """``(k, 4, 2) mm`` the panels of a piece as cut (back faces of loose panels), on the
    sheet, counter-clockwise."""
    faces, place = s.layout.pieces[piece], _placement(s, piece)
    if s.panels is not None:
        return placed_quads(place, s.panels.vertices[faces, 4:, :2])
    return place.apply(s.cp.vertices_2d[s.cp.faces[faces]])


def _expected(s: Sheets):
    """Per sheet: the labels of its pieces ``(faces, quads, Labels)``."""
    topo = topology(s.cp.faces, s.cp.n_vertices)
    side = s.cp.assignment[edge_index(s.cp.edges, topo.edges)][topo.face_edges]
    out = [[] for _ in range(s.layout.n_sheets)]
    scored = s.panels is None
    for k, faces in enumerate(s.layout.pieces):
        quads = _panel_quads(s, k)
        sides = seen_from_back(side) if _from_back(s) else side
        letters = placed_letters(_placement(s, k), fold_letters(s.cp, faces, topo, sides, scored))
        twins = crease_twins(topo, faces) if scored else None
        out[s.layout.placements[k].sheet].append(
            (faces, quads, place_labels(quads, letters, faces, twins))
        )
    return out, topo


def _entities(path: Path) -> dict[str, list[np.ndarray]]:
    by_layer: dict[str, list[np.ndarray]] = {}
    for e in ezdxf.readfile(path).modelspace():
        if e.dxftype() == "LINE":
            pts = np.array([[e.dxf.start.x, e.dxf.start.y], [e.dxf.end.x, e.dxf.end.y]])
        else:
            pts = np.array([(x, y) for x, y in e.get_points("xy")])
            if e.closed:
                pts = np.vstack([pts, pts[:1]])
        by_layer.setdefault(e.dxf.layer, []).append(pts)
    return by_layer


def _check_label_height(t: str, box: Polygon, f: int, counts: dict[str, int]) -> None:
    """A mark at least the least mark height, an id its panel's, at least the least text
    height (the box's short side, or its long one for a text narrower than 1 em)."""
    side = sorted(np.linalg.norm(np.diff(box.exterior.coords, axis=0), axis=1))
    height = side[-1] if text_width(t) < 1 else side[0]  # width = em * height
    if t in ("M", "V"):
        assert height >= min(MARK_HEIGHTS) - TOL
        counts["marks"] += 1
    elif t != "o":
        assert t == str(f)
        assert height >= MIN_TEXT_HEIGHT - TOL


def _check_panel(
    f: int,
    quad: np.ndarray,
    found: Labels,
    i: int,
    sides: tuple[np.ndarray, np.ndarray],
    named: list[tuple[int, int]],
    counts: dict[str, int],
) -> list[np.ndarray]:
    """The labels of panel ``f`` (``i`` in its piece, corners ``quad``): inside it, marks
    beside the creases they name (``sides``: the assignment and the edge of each side, as
    placed; added to ``named``), legible, apart, its id there or listed. Returns its strokes.
    """
    side_assign, face_edges = sides
    inner = Polygon(quad).buffer(-EDGE_MARGIN + TOL, join_style="mitre")
    texts, boxes = found.texts[i], found.boxes[i]
    for t, box, j in zip(texts, boxes, found.sides[i], strict=True):
        assert inner.contains(box), (f, t)
        if t in ("M", "V"):  # beside the crease it names, of that kind
            assert side_assign[f, j] == t
            crease = LineString([quad[j], quad[(j + 1) % len(quad)]])
            assert box.distance(crease) <= _MARK_OFFSET + 1e-6
            named.append((int(face_edges[f, j]), f))
        else:
            assert j == -1
        _check_label_height(t, box, f, counts)
    for a in range(len(boxes)):
        for b in range(a + 1, len(boxes)):
            assert boxes[a].distance(boxes[b]) >= LABEL_GAP - TOL, (f, texts)
    ids = [t for t in texts if t not in ("M", "V", "o")]
    assert (ids == [str(f)]) == bool(found.on_panel[i])
    if not found.on_panel[i]:
        assert ids == [] and texts.count("o") <= 1
    strokes = found.strokes[i]
    for p in strokes:  # every stroke in its label's box, so in the panel
        assert any(box.buffer(TOL).contains(LineString(p)) for box in boxes)
    return strokes


def _rest_of_engraved(
    engraved: list[np.ndarray], on_panels: list[np.ndarray], cut_tree: shapely.STRtree
) -> list[np.ndarray]:
    """The engraved polylines of a sheet that are not its panels' labels (the parts list);
    the labels keep off every line the laser cuts or scores."""
    key = {np.round(p, 6).tobytes() for p in on_panels}
    rest = [p for p in engraved if np.round(p, 6).tobytes() not in key]
    assert len(engraved) == len(on_panels) + len(rest)
    for p in engraved:
        if np.round(p, 6).tobytes() in key:  # panel labels keep off every line
            near = cut_tree.query(LineString(p), predicate="dwithin", distance=EDGE_MARGIN - 1e-6)
            assert len(near) == 0, p
    return rest


def _check_parts_list(
    s: Sheets,
    rest: list[np.ndarray],
    cuts: list[Polygon],
    listed: list[PartsEntry],
    entries: list[tuple[int, np.ndarray, Polygon]],
    topo,
    labelled: set[int],
) -> None:
    """The parts list of a sheet (its ``rest`` of engraved strokes): a block inside the
    margins, spacing clear of every contour, naming exactly the sheet's panels without
    their id (``entries``), once each, as engraved."""
    w, h = s.layout.sheet_size
    block = shapely.box(*shapely.MultiLineString([LineString(p) for p in rest]).bounds)
    margin, spacing = s.layout.margin, s.layout.spacing
    assert shapely.box(margin, margin, w - margin, h - margin).buffer(TOL).contains(block)
    assert min(block.distance(c) for c in cuts) >= spacing - 1e-6
    assert sorted(e.id for e in listed) == sorted(f for f, _, _ in entries)
    text = parts_list_lines(listed)
    assert len(rest) == sum(len(text_strokes(t, np.zeros(2), 0.0, 1.0)[0]) for t in text)
    panels = {f: panel for f, _, panel in entries}
    for e in listed:
        _check_entry(e, panels[e.id], topo, labelled)


def _sheet_layers(path: Path) -> dict[str, list[np.ndarray]]:
    """The polylines of a DXF file by layer, the file audited first."""
    doc = ezdxf.readfile(path)
    auditor = doc.audit()
    assert not auditor.has_errors, [str(e) for e in auditor.errors]
    return _entities(path)


def _check(s: Sheets) -> dict[str, int]:
    """Every invariant of the labels of ``s``; returns counts (ids on panels, listed)."""
    per_sheet, topo = _expected(s)
    lists = _lists(s)
    labelled = {int(f) for sheet in per_sheet for faces, _, L in sheet for f in faces[L.on_panel]}
    side_assign = s.cp.assignment[edge_index(s.cp.edges, topo.edges)][topo.face_edges]
    face_edges = topo.face_edges
    if _from_back(s):  # side j of a mirrored panel is side 2 - j, and M and V swap
        order = [2, 1, 0, 3]
        side_assign, face_edges = seen_from_back(side_assign)[:, order], face_edges[:, order]
    named: list[tuple[int, int]] = []  # (crease, panel) of every mark
    paths = [p for p in s.files if re.fullmatch(r"t_sheet_\d\d\.dxf", p.name)]
    assert len(paths) == s.layout.n_sheets
    counts = {"on_panel": 0, "listed": 0, "marks": 0}
    seen: list[int] = []
    for sheet, path in enumerate(paths):
        layers = _sheet_layers(path)
        drawn = ("CUT", "SCORE_VALLEY", "SCORE_MOUNTAIN", "PERFORATE")
        lines = [LineString(p) for layer in drawn for p in layers.get(layer, [])]
        on_panels: list[np.ndarray] = []
        entries = []
        for faces, quads, found in per_sheet[sheet]:
            for i, f in enumerate(faces):
                sides = (side_assign, face_edges)
                on_panels += _check_panel(int(f), quads[i], found, i, sides, named, counts)
                seen.append(int(f))
            counts["on_panel"] += int(found.on_panel.sum())
            counts["listed"] += len(found.listed)
            for i in found.listed:
                entries.append((int(faces[i]), found.point[i], Polygon(quads[i])))
        # the file holds the panels' labels and the list, nothing else
        engraved = layers.get("ENGRAVE", [])
        rest = _rest_of_engraved(engraved, on_panels, shapely.STRtree(lines))
        if not entries:
            assert rest == [] and lists[sheet] == []
            continue
        cuts = [Polygon(p) for p in layers["CUT"]]
        _check_parts_list(s, rest, cuts, lists[sheet], entries, topo, labelled)
    assert sorted(seen) == list(range(s.cp.n_faces))  # every panel once, on its sheet
    # one mark per crease on a scored sheet, one per panel side on loose panels
    keys = [c for c, _ in named] if s.panels is None else named
    assert len(set(keys)) == len(keys)
    return counts


def _lists(s: Sheets) -> list[list[PartsEntry]]:
    """The entries of each sheet's parts list, as :func:`sheet_drawings` made them."""
    from fabgen.export import sheet_drawing

    got: list[list[PartsEntry]] = []
    real = sheet_drawing.parts_list_lines  # as imported there: called once per sheet, in order

    def spy(entries):
        got.append(list(entries))
        return real(entries)

    sheet_drawing.parts_list_lines = spy
    try:
        sheet_drawings(s.cp, s.layout, "t", panels=s.panels, **MODES[s.mode])
    finally:
        sheet_drawing.parts_list_lines = real
    assert len(got) == s.layout.n_sheets
    return got


def _check_entry(e: PartsEntry, panel: Polygon, topo, labelled: set[int]) -> None:
    """``117 X52 Y131 NEXT TO 116 118``: its point on the panel, rounded to the mm, and its
    true neighbours, those with engraved ids where it has any."""
    m = re.fullmatch(r"(\d+) X(\d+) Y(\d+)(?: NEXT TO ([\d ]+))?", e.text)
    assert m, e.text
    assert int(m.group(1)) == e.id
    assert panel.distance(shapely.Point(e.point)) <= TOL
    assert np.abs(np.array([int(m.group(2)), int(m.group(3))]) - e.point).max() <= 0.5
    f = e.id
    sides = topo.face_edges[f]
    sides = sides[topo.interior_edge[sides]]
    across = set(
        np.where(topo.left_face[sides] == f, topo.right_face[sides], topo.left_face[sides])
    )
    named = {int(x) for x in (m.group(4) or "").split()}
    assert named == ((across & labelled) or across)


def test_examples(example: Sheets):
    counts = _check(example)
    assert counts["on_panel"] + counts["listed"] == example.cp.n_faces


def test_narrow_strips(narrow: Sheets):
    counts = _check(narrow)
    assert counts["on_panel"] + counts["listed"] == narrow.cp.n_faces


def test_narrow_strips_list_some_ids():
    """The made-up narrow strips do need the parts list (else the test above tests little)."""
    cp = _narrow_strip(2)
    topo = topology(cp.faces, cp.n_vertices)
    side = cp.assignment[edge_index(cp.edges, topo.edges)][topo.face_edges]
    faces = np.arange(cp.n_faces)
    quads = _trimmed_panels(cp, 1.0, 0.3).vertices[:, 4:, :2]
    found = place_labels(quads, fold_letters(cp, faces, topo, side, False), faces)
    assert 0 < len(found.listed) < cp.n_faces


def _random_quads(rng, n: int) -> np.ndarray:
    size = np.exp(rng.uniform(np.log(0.5), np.log(40.0), (n, 1)))
    aspect = np.exp(rng.uniform(-1.5, 1.5, (n, 1)))
    ang = np.sort(rng.uniform(0, 2 * np.pi, (n, 4)), axis=1)
    q = np.stack([np.cos(ang) * size * aspect, np.sin(ang) * size / aspect], axis=-1)
    turn = rng.uniform(0, 2 * np.pi, n)
    c, s = np.cos(turn)[:, None], np.sin(turn)[:, None]
    q = np.stack([q[..., 0] * c - q[..., 1] * s, q[..., 0] * s + q[..., 1] * c], -1)
    return q + rng.uniform(0, 1000, (n, 1, 2))


@pytest.mark.parametrize("seed", [7, 8, 9])
def test_random_panels(seed: int):
    """Convex quads 0.5 to 40 mm, every way round: labels inside, apart, ids or listed."""
    rng = np.random.default_rng(seed)
    n = 300
    quads = _random_quads(rng, n)
    letters = rng.choice(np.array(["", "M", "V"]), (n, 4))
    ids = rng.integers(0, 20000, n)
    found = place_labels(quads, letters, ids)
    for i in range(n):
        inner = Polygon(quads[i]).buffer(-EDGE_MARGIN + TOL, join_style="mitre")
        boxes = found.boxes[i]
        assert all(inner.contains(b) for b in boxes)
        assert all(
            boxes[a].distance(boxes[b]) >= LABEL_GAP - TOL
            for a in range(len(boxes))
            for b in range(a + 1, len(boxes))
        )
        ids_here = [t for t in found.texts[i] if t not in ("M", "V", "o")]
        assert ids_here == ([str(int(ids[i]))] if found.on_panel[i] else [])
        # the marks each name a side that has one, at most once
        marks = [t for t in found.texts[i] if t in ("M", "V")]
        assert len(marks) <= int((letters[i] != "").sum())
        # an id left off fits nowhere at the least height, even alone
        if not found.on_panel[i]:
            alone = place_labels(quads[i : i + 1], np.full((1, 4), ""), ids[i : i + 1])
            assert not alone.on_panel[0]
    # the sample has panels of every kind
    assert found.on_panel.sum() > n / 4 and (~found.on_panel).sum() > 10


def test_free_spot_keeps_clear():
    rng = np.random.default_rng(4)
    for _ in range(20):
        boxes = [
            shapely.box(x, y, x + rng.uniform(5, 80), y + rng.uniform(5, 80))
            for x, y in rng.uniform(0, 300, (int(rng.integers(1, 8)), 2))
        ]
        size = rng.uniform(10, 120, 2)
        spot = free_spot(size, boxes, (400.0, 300.0), 5.0, 5.0)
        if spot is None:
            continue
        rect = shapely.box(spot[0], spot[1], spot[0] + size[0], spot[1] + size[1])
        assert shapely.box(5, 5, 395, 295).buffer(1e-9).contains(rect)
        assert all(rect.distance(b) >= 5.0 - 1e-9 for b in boxes)


def test_layout_keeps_the_band_free():
    """layout_sheets(reserve=...) keeps a band along the top of every sheet free."""
    plan = build(load_config(ROOT / "configs" / "helix_cellular.yaml"))
    for sheet, reserve in (((600.0, 400.0), 120.0), ((300.0, 250.0), 40.0)):
        layout = layout_sheets(plan.cp, sheet, kerf=0.15, reserve=reserve)
        top = sheet[1] - layout.margin - reserve - layout.spacing
        for place, outline in zip(layout.placements, layout.outlines, strict=True):
            assert place.apply_polygon(outline).bounds[3] <= top
    with pytest.raises(LayoutError, match="for the parts list"):
        layout_sheets(plan.cp, (600.0, 400.0), reserve=300.0)


def test_layout_makes_room_for_the_list(tmp_path: Path, monkeypatch):
    """Where the pieces fill the sheets, laser_layout keeps a band free for the list."""
    from fabgen.export import sheet_layout

    reserves: list[float] = []
    real = sheet_layout.layout_sheets

    def spy(*args, **kwargs):
        reserves.append(kwargs.get("reserve", 0.0))
        return real(*args, **kwargs)

    monkeypatch.setattr(sheet_layout, "layout_sheets", spy)
    cp = build(load_config(ROOT / "configs" / "helix_cellular.yaml")).cp
    s = _sheets(tmp_path, cp, (300.0, 200.0), 0.15, "loose")
    assert reserves[0] == 0.0 and reserves[-1] > 0.0  # the plain layout left no corner
    counts = _check(s)
    assert counts["listed"] > 0
    band = s.layout.sheet_size[1] - s.layout.margin - reserves[-1] - s.layout.spacing
    for place, outline in zip(s.layout.placements, s.layout.outlines, strict=True):
        assert place.apply_polygon(outline).bounds[3] <= band + 1e-9


def test_no_room_for_the_list_is_refused():
    """A layout made without room for a list is refused with what to do, never cut short."""
    cp = build(load_config(ROOT / "configs" / "helix_cellular.yaml")).cp
    panels = _trimmed_panels(cp, 3.0, 0.5)
    layout = layout_sheets(cp, (300.0, 200.0), kerf=0.15)
    with pytest.raises(LayoutError, match="no room for the parts list") as err:
        sheet_drawings(cp, layout, "t", hinge="none", panels=panels)
    assert err.value.key == "fabrication.sheet" and "larger sheet" in str(err.value)


def test_deterministic_with_a_list(tmp_path: Path):
    cp = _narrow_strip(1)
    outs = []
    for k in range(2):
        (tmp_path / str(k)).mkdir()
        s = _sheets(tmp_path / str(k), cp, (600.0, 400.0), 0.15, "loose", 1.0, 0.3)
        outs.append([p.read_bytes() for p in s.files])
    assert outs[0] == outs[1]


def _readable_angle(a: float) -> float:
    """rad: the line direction ``a`` turned into ``(-90, 90]`` degrees."""
    return float(np.pi / 2 - np.remainder(np.pi / 2 - a, np.pi))


@dataclass
class _OnePanel:
    """Labels put on one panel box by box, each inside its inset and apart from the others.

    Attributes:
        quad: ``(4, 2) mm`` the panel's corners, counter-clockwise.
        inner: the panel moved inwards by :data:`EDGE_MARGIN`.
        placed: ``(text, strokes, box)`` of every label put so far.
    """

    quad: np.ndarray
    inner: Polygon
    placed: list[tuple[str, list, Polygon]]

    def put(self, label: str, where: np.ndarray, ang: float, h: float) -> bool:
        """Put ``label`` there if it fits; whether it did."""
        lines, box = text_strokes(label, where, ang, h)
        if self.inner.contains(box) and all(
            box.distance(b) >= LABEL_GAP for _, _, b in self.placed
        ):
            self.placed.append((label, lines, box))
            return True
        return False

    def mark(self, j: int, letter: str) -> None:
        """The fold mark of side ``j``: the first height and place along it that fits."""
        a, b = self.quad[j], self.quad[(j + 1) % 4]
        d = (b - a) / np.linalg.norm(b - a)
        n = np.array([-d[1], d[0]])
        w = GLYPHS[letter][0]
        for h in MARK_HEIGHTS:
            reach = 0.5 * h * (abs(n[0]) * w + abs(n[1]))  # the box's half-extent along n
            for t in _MARK_PLACES:
                if self.put(letter, a + t * (b - a) + n * (_MARK_OFFSET + reach), 0.0, h):
                    return

    def marks(self, sides: list[tuple[int, str]]) -> None:
        for j, letter in sides:
            self.mark(j, letter)

    def id_at(self, text: str, centre: np.ndarray, angles, heights, shifts=((0.0, 0.0),)) -> bool:
        """The id at the first height, angle and shift about ``centre`` that fits."""
        for h in heights:
            for ang in angles:
                c, s = np.cos(ang), np.sin(ang)
                for du, dv in shifts:
                    mid = centre
                    if du or dv:
                        mid = centre + h * np.array([du * c - dv * s, du * s + dv * c])
                    if self.put(text, mid, ang, h):
                        return True
        return False


def _reference(quad: np.ndarray, sides: list[tuple[int, str]], text: str):
    """The labels of one panel as the docstring of place_labels says, shapely box by box.

    Returns:
        The texts placed, their strokes, and whether the id is on the panel.
    """
    inner = Polygon(quad).buffer(-EDGE_MARGIN, join_style="mitre")
    centre = np.asarray((Polygon(quad) if inner.is_empty else inner).centroid.coords[0])
    side = np.roll(quad, -1, axis=0) - quad
    longest = side[np.argmax(np.linalg.norm(side, axis=1))]
    base = _readable_angle(float(np.arctan2(longest[1], longest[0])))
    angles = (base, _readable_angle(base + np.pi / 2))
    panel = _OnePanel(quad, inner, [])
    fits = not inner.is_empty and any(
        inner.contains(text_strokes(text, centre, ang, MIN_TEXT_HEIGHT)[1]) for ang in angles
    )
    if fits:
        panel.marks(sides)
        if not panel.id_at(text, centre, angles, ID_HEIGHTS, _ID_SHIFTS):
            panel.placed.clear()
            panel.id_at(text, centre, angles, (MIN_TEXT_HEIGHT,))
            panel.marks(sides)
    else:
        if not inner.is_empty:
            any(panel.put("o", centre, 0.0, d) for d in MARKER_SIZES)
        panel.marks(sides)
    return panel.placed, fits


def test_labels_match_one_panel_at_a_time():
    """All panels at once place the same marks, ids and markers as each panel on its own."""
    rng = np.random.default_rng(7)
    n = 400
    quads = _random_quads(rng, n)
    letters = rng.choice(np.array(["", "M", "V"]), (n, 4))
    ids = rng.integers(0, 20000, n)
    got = place_labels(quads, letters, ids)
    kinds = set()
    for i in range(n):
        sides = [(j, str(a)) for j, a in enumerate(letters[i]) if a]
        want, fits = _reference(quads[i], sides, str(int(ids[i])))
        assert bool(got.on_panel[i]) == fits, i
        assert got.texts[i] == [t for t, _, _ in want], i
        strokes = [p for _, lines, _ in want for p in lines]
        assert len(got.strokes[i]) == len(strokes), i
        for p, q in zip(got.strokes[i], strokes, strict=True):
            np.testing.assert_array_equal(p, q)
        kinds |= {("id" if fits else "listed"), *(t for t, _, _ in want if t in ("M", "V", "o"))}
    assert kinds == {"id", "listed", "M", "V", "o"}
