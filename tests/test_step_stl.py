"""Panels as B-rep solids, STEP and STL files: exact volumes, names, watertight meshes,
reproducible bytes, flexure strips, and slicing in PrusaSlicer.

The PrusaSlicer check is skipped when ``prusa-slicer`` is not installed, and fails instead
when the ``CI`` environment variable is set (CI must never skip).
"""

from __future__ import annotations

import re
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import manifold3d
import numpy as np
import pytest
import trimesh
from build123d import import_step
from slicer import prusa_slice
from step_reader import read_step

from fabgen.config import load_config
from fabgen.export import step_text
from fabgen.export.step import STEP_TIMESTAMP, step_assembly_files
from fabgen.export.step_text import write_hexahedra_step
from fabgen.export.stl import (
    _STL_DTYPE,
    PRINT_GAP,
    STL_HEADER,
    flat_manifold,
    hex_manifold,
    hex_triangles,
    print_pose,
    stl_files,
    write_stl,
)
from fabgen.fabrication.layout import spread_apart
from fabgen.fabrication.made import as_made
from fabgen.fabrication.panels import (
    HEX_TRIANGLES,
    PanelSolids,
    face_transforms,
    panel_solids,
    place_panels,
    trim_cap,
)
from fabgen.fabrication.solids import (
    FlexureStrips,
    flexure_strips,
    panel_compound,
    panel_names,
    panel_solid,
)
from fabgen.geometry.mesh import CreasePattern, topology
from fabgen.kinematics.assembly import fold_angles, structure_coefficients
from fabgen.palette import FLEXURE_COLOR, PALETTE, sheet_colors
from fabgen.pipeline import build

ROOT = Path(__file__).resolve().parents[1]
THICKNESS = 3.0
GAP = {"membrane": 0.4, "flexure": 1.0, "none": 0.4}  # hinge gap of each hinge style, mm


def volumes(vertices: np.ndarray) -> np.ndarray:
    """Hexahedron volumes by the divergence theorem over ``HEX_TRIANGLES`` (independent)."""
    p = vertices[:, HEX_TRIANGLES]  # (n, 12, 3, 3)
    return np.einsum("nti,nti->n", p[:, :, 0], np.cross(p[:, :, 1], p[:, :, 2])) / 6.0


@dataclass(frozen=True)
class Case:
    name: str
    hinge: str
    cp: CreasePattern
    panels: PanelSolids
    designed: np.ndarray  # (f, 8, 3)
    strips: FlexureStrips | None


def _case(config: str, hinge: str) -> Case:
    cp = build(load_config(ROOT / "configs" / f"{config}.yaml")).cp
    coeff = np.sign(cp.fold_angle[cp.driver_edge]) * structure_coefficients(cp)
    gap = GAP[hinge]
    cap = trim_cap(cp, coeff, THICKNESS, gap, np.radians(170))
    panels = as_made(panel_solids(cp, fold_angles(coeff, [cap])[0], THICKNESS, gap), hinge)
    rot, t = face_transforms(cp.vertices_2d, cp.faces, cp.vertices_3d[None])
    designed = place_panels(panels, rot, t)[0]
    strips = flexure_strips(cp, panels) if hinge == "flexure" else None
    return Case(f"{config}-{hinge}", hinge, cp, panels, designed, strips)


CASES = [(c, h) for c in ("helix_strip", "helix_cylinder") for h in ("membrane", "flexure", "none")]
_cache: dict[tuple[str, str], Case] = {}


@pytest.fixture(scope="module", params=CASES, ids=[f"{c}-{h}" for c, h in CASES])
def case(request) -> Case:
    if request.param not in _cache:
        _cache[request.param] = _case(*request.param)
    return _cache[request.param]


@pytest.fixture(scope="module")
def strip_flexure() -> Case:
    if ("helix_strip", "flexure") not in _cache:
        _cache[("helix_strip", "flexure")] = _case("helix_strip", "flexure")
    return _cache[("helix_strip", "flexure")]


# --- solids ---------------------------------------------------------------------------------


def test_panel_solids_are_exact(case: Case) -> None:
    for vertices in (case.panels.vertices, case.designed):
        compound = panel_compound(
            vertices, panel_names(range(case.cp.n_faces)), sheet_colors(case.cp.face_sheet)
        )
        solids = compound.children
        assert len(solids) == case.cp.n_faces
        assert [s.label for s in solids] == [f"panel_{i}" for i in range(case.cp.n_faces)]
        assert all(s.is_valid for s in solids)
        assert all(len(s.faces()) == 6 and len(s.edges()) == 12 for s in solids)
        vol = np.array([s.volume for s in solids])
        np.testing.assert_allclose(vol, volumes(vertices), rtol=1e-9)
        for s, sheet in zip(solids, case.cp.face_sheet, strict=True):
            want = PALETTE[sheet % len(PALETTE)]  # the kernel keeps a colour in float32
            np.testing.assert_allclose(tuple(s.color)[:3], want, atol=1e-6)


def test_knife_edge_panel_is_a_valid_wedge() -> None:
    # a back that tapers to a line (what the trim cap's bisection converges to)
    box = np.array(
        [[0, 0, 0], [10, 0, 0], [10, 6, 0], [0, 6, 0], [0, 3, -3], [10, 3, -3], [10, 3, -3],
         [0, 3, -3]],
        dtype=float,
    )  # fmt: skip
    box[6, 1] += 1e-11  # corners 5 and 6 (and 4 and 7) a rounding error apart
    q, _ = np.linalg.qr(np.random.default_rng(0).normal(size=(3, 3)))
    rotated = box @ (q * np.sign(np.linalg.det(q))).T + [80.0, -20.0, 15.0]  # a folded state
    for corners in (box, rotated):
        solid = panel_solid(corners)
        assert solid.is_valid
        assert len(solid.faces()) == 5
        assert solid.volume == pytest.approx(0.5 * 6 * 3 * 10, rel=1e-9)
        assert solid.volume == pytest.approx(volumes(corners[None])[0], rel=1e-9)


def test_panel_compound_checks_its_input() -> None:
    cube = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], dtype=float)
    hexa = np.concatenate([cube, cube - [0, 0, 1]])[None]
    with pytest.raises(ValueError, match="names"):
        panel_compound(hexa, ["a", "b"])
    with pytest.raises(ValueError, match="colors"):
        panel_compound(hexa, ["a"], np.zeros((1, 2)))
    with pytest.raises(ValueError, match=r"\(n, 8, 3\)"):
        panel_compound(hexa[:, :6], ["a"])
    twisted = hexa.copy()
    twisted[0, 2, 2] = 0.01
    with pytest.raises(ValueError, match="not planar"):
        panel_compound(twisted, ["a"])


def test_modules_import_without_the_cad_kernel() -> None:
    code = (
        "import sys, fabgen.fabrication.solids, fabgen.export.step, fabgen.export.stl; "
        "print(sorted(m for m in ('build123d', 'OCP', 'manifold3d') if m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


# --- flexure strips -------------------------------------------------------------------------


def test_flexure_strips_join_only_their_own_neighbours(strip_flexure: Case) -> None:
    cp, panels, strips = strip_flexure.cp, strip_flexure.panels, strip_flexure.strips
    topo = topology(cp.faces, cp.n_vertices)
    assert strips is not None
    np.testing.assert_array_equal(strips.edge, np.flatnonzero(topo.interior_edge))
    assert strips.vertices.shape == (len(strips.edge), 8, 3)
    np.testing.assert_allclose(strips.vertices[:, :4, 2], 0.0)
    np.testing.assert_allclose(strips.vertices[:, 4:, 2], -0.4)
    assert np.all(strips.width <= 4.0 + 1e-12) and np.all(strips.width > 2 * GAP["flexure"] / 2)
    assert np.all(volumes(strips.vertices) > 0)
    panel_body = hex_manifold(panels.vertices)
    gaps = []
    for k, e in enumerate(strips.edge):
        strip = hex_manifold(strips.vertices[k][None])
        left, right = topo.left_face[e], topo.right_face[e]
        for f in (left, right):  # bonds into both of its panels
            assert (strip ^ hex_manifold(panels.vertices[f][None])).volume() > 0.1
        others = np.setdiff1d(np.arange(cp.n_faces), [left, right])
        assert (strip ^ hex_manifold(panels.vertices[others])).volume() < 1e-9
        gaps.append(strip - panel_body)  # what spans the hinge gap
    # the parts of different strips outside the panels never touch one another
    total = sum(g.volume() for g in gaps)
    assert manifold3d.Manifold.batch_boolean(gaps, manifold3d.OpType.Add).volume() == (
        pytest.approx(total, rel=1e-9)
    )
    assert len(manifold3d.Manifold.batch_boolean(gaps, manifold3d.OpType.Add).decompose()) == len(
        gaps
    )


def test_flexure_strips_need_a_gap(strip_flexure: Case) -> None:
    cp = strip_flexure.cp
    # the same trims (trim_angle is the |fold| of closing creases), without a gap
    touching = panel_solids(cp, -strip_flexure.panels.trim_angle, THICKNESS, 0.0)
    with pytest.raises(ValueError, match="hinge gap"):
        flexure_strips(cp, touching)
    with pytest.raises(ValueError, match="hinge_layer"):
        flexure_strips(cp, strip_flexure.panels, hinge_layer=THICKNESS)


# --- STEP -----------------------------------------------------------------------------------


def _write_steps(case: Case, directory: Path) -> list[Path]:
    names = panel_names(range(case.cp.n_faces))
    return step_assembly_files(
        directory,
        case.name,
        case.designed,
        case.panels.vertices,
        names,
        sheet_colors(case.cp.face_sheet),
        strips=case.strips,
    )


STEP_CASES = [("helix_strip", "membrane"), ("helix_strip", "flexure"), ("helix_cylinder", "none")]


@pytest.mark.parametrize("case", STEP_CASES, ids=[f"{c}-{h}" for c, h in STEP_CASES], indirect=True)
def test_step_files_read_back(case: Case, tmp_path: Path) -> None:
    designed_path, flat_path = _write_steps(case, tmp_path)
    assert designed_path.name == f"{case.name}.step"
    assert flat_path.name == f"{case.name}_flat.step"
    strips = case.strips
    n_strips = 0 if strips is None else len(strips.vertices)
    names = panel_names(range(case.cp.n_faces))
    expected = {
        designed_path: dict(zip(names, volumes(case.designed), strict=True)),
        flat_path: dict(zip(names, volumes(case.panels.vertices), strict=True)),
    }
    if strips is not None:
        expected[flat_path].update(zip(strips.names, volumes(strips.vertices), strict=True))
    for path, want in expected.items():
        data = path.read_bytes()
        for name in want:
            assert f"PRODUCT('{name}'".encode() in data
        assert data.count(b"COLOUR_RGB(") >= min(case.cp.n_sheets, len(PALETTE))
        root = import_step(path)
        assert len(root.solids()) == case.cp.n_faces + (n_strips if path == flat_path else 0)
        got = {child.label: child for child in root.children}
        assert set(got) == set(want)
        for name, volume in want.items():
            (solid,) = got[name].solids()
            assert solid.is_valid
            assert solid.volume == pytest.approx(volume, rel=1e-9)
        face = int(re.search(r"\d+", next(iter(want))).group())
        sheet = case.cp.face_sheet[face]
        colour = got[f"panel_{face}"].color
        np.testing.assert_allclose(tuple(colour)[:3], PALETTE[sheet % len(PALETTE)], atol=1e-6)


def test_step_files_read_back_through_xde(tmp_path: Path, strip_flexure: Case) -> None:
    """Both files through OCCT's XDE reader: one assembly named after the file, one part per
    hexahedron in order, each a valid closed solid with the hexahedron's volume and bounds
    (in mm), placed as is, coloured by its sheet (flexure strips grey)."""
    case = strip_flexure
    designed_path, flat_path = _write_steps(case, tmp_path)
    names = panel_names(range(case.cp.n_faces))
    sheet = PALETTE[case.cp.face_sheet % len(PALETTE)]
    strips = case.strips.vertices
    expected = {
        designed_path: (case.name, case.designed, names, sheet),
        flat_path: (
            f"{case.name}_flat",
            np.concatenate([case.panels.vertices, strips]),
            names + case.strips.names,
            np.concatenate([sheet, np.broadcast_to(FLEXURE_COLOR, (len(strips), 3))]),
        ),
    }
    for path, (name, hexahedra, part_names, colours) in expected.items():
        root, parts = read_step(path)
        assert root == name
        assert [p.name for p in parts] == part_names
        assert all(p.valid and p.shells_closed == [True] and p.faces == 6 for p in parts)
        assert all(p.identity for p in parts)
        np.testing.assert_allclose([p.volume for p in parts], volumes(hexahedra), rtol=1e-11)
        boxes = np.stack([hexahedra.min(axis=1), hexahedra.max(axis=1)], axis=1)
        np.testing.assert_allclose([p.box for p in parts], boxes, rtol=0, atol=1e-9)
        np.testing.assert_allclose([p.colour for p in parts], colours, atol=1e-6)
        assert b"SI_UNIT(.MILLI.,.METRE.)" in path.read_bytes()


def test_step_knife_edge_wedges_and_names(tmp_path: Path, monkeypatch) -> None:
    """Corners a rounding error apart are one vertex: a valid 5-face wedge; names are
    escaped as STEP strings; every corner is written exactly (shortest round trip); the
    text does not depend on how the solids are chunked."""
    box = np.array(
        [[0, 0, 0], [10, 0, 0], [10, 6, 0], [0, 6, 0], [0, 3, -3], [10, 3, -3], [10, 3, -3],
         [0, 3, -3]],
        dtype=float,
    )  # fmt: skip
    box[6, 1] += 1e-11
    q, _ = np.linalg.qr(np.random.default_rng(0).normal(size=(3, 3)))
    rotated = box @ (q * np.sign(np.linalg.det(q))).T + [80.0, -20.0, 1e-7]
    cube = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], dtype=float) * 1e-3
    tiny = np.concatenate([cube, cube - [0, 0, 1e-3]]) + [-5e4, 1e-6, 3.0]
    hexahedra = np.stack([box, rotated, tiny])
    names = ["it's", "back\\slash", "plain"]
    path = write_hexahedra_step(tmp_path / "w.step", "w", hexahedra, names)
    root, parts = read_step(path)
    assert [p.name for p in parts] == names
    assert [p.faces for p in parts] == [5, 5, 6]
    assert all(p.valid and p.shells_closed == [True] for p in parts)
    np.testing.assert_allclose([p.volume for p in parts[:2]], [90.0, 90.0], rtol=1e-9)
    assert parts[2].volume == pytest.approx(1e-9, rel=1e-6)  # a mm cube 50 m out: round-off
    assert all(p.colour is None for p in parts)
    text = path.read_text()
    mixed = np.concatenate([hexahedra, hexahedra[::-1]])  # topologies alternate
    colours = np.linspace(0.0, 1.0, 18).reshape(6, 3)
    whole = write_hexahedra_step(tmp_path / "a.step", "m", mixed, list("abcdef"), colours)
    monkeypatch.setattr(step_text, "_CHUNK", 2)
    chunked = write_hexahedra_step(tmp_path / "b.step", "m", mixed, list("abcdef"), colours)
    assert whole.read_bytes() == chunked.read_bytes()
    _, parts = read_step(chunked)
    assert [p.faces for p in parts] == [5, 5, 6, 6, 5, 5]
    np.testing.assert_allclose([p.colour for p in parts], colours, atol=1e-6)
    points = re.findall(r"CARTESIAN_POINT\('',\(([^)]*)\)\)", text)
    written = {tuple(float(v) for v in p.split(",")) for p in points}
    merged = {tuple(c) for c in hexahedra.reshape(-1, 3).tolist()} - {tuple(box[6])}
    merged -= {tuple(rotated[6])}
    assert merged <= written  # exactly, not to a tolerance
    reals = [v for p in points for v in p.split(",")]
    assert all(re.fullmatch(r"-?\d+\.\d*(E[-+]?\d+)?", r) for r in reals)
    assert "PRODUCT('it''s'" in text and "'back\\\\slash'" in text
    unicode = write_hexahedra_step(tmp_path / "u.step", "u", box[None], ["pan\u00e9l"])
    assert "PRODUCT('pan\\X2\\00E9\\X0\\l'" in unicode.read_text(encoding="ascii")


def test_step_text_is_the_same_however_the_solids_are_cut(tmp_path: Path, monkeypatch) -> None:
    """Entity numbers gain digits (from #28 to five digits) and topologies change along the
    file: the bytes are the same in chunks cut where they do (fields as wide as their text)
    and in small chunks of mixed widths; entities are numbered in order and every reference
    is to one of them; every corner is written exactly."""
    rng = np.random.default_rng(5)
    cube = np.array([[0, 0, 0], [4, 0, 0], [4, 3, 0], [0, 3, 0]], dtype=float)
    box = np.concatenate([cube, cube - [0, 0, 2]])
    hexahedra = box + rng.uniform(-300, 300, (150, 1, 3))
    wedge = [*range(40, 50), 149]  # knife edges: corners 6 and 7 onto 5 and 4
    hexahedra[wedge, 6] = hexahedra[wedge, 5]
    hexahedra[wedge, 7] = hexahedra[wedge, 4]
    names = panel_names(range(150))
    colours = PALETTE[rng.integers(0, 3, 150)]
    whole = write_hexahedra_step(tmp_path / "a.step", "cut", hexahedra, names, colours)
    monkeypatch.setattr(step_text, "_RUN", 10**9)  # one template per chunk never asked for
    monkeypatch.setattr(step_text, "_CHUNK", 7)
    mixed = write_hexahedra_step(tmp_path / "b.step", "cut", hexahedra, names, colours)
    text = whole.read_text(encoding="ascii")
    assert text == mixed.read_text(encoding="ascii")
    defined = [int(i) for i in re.findall(r"(?m)^#(\d+)=", text)]
    assert defined == list(range(1, len(defined) + 1)) and defined[-1] > 10_000
    used = {int(i) for i in re.findall(r"#(\d+)\b(?!=)", text)}
    assert used <= set(defined)
    points = re.findall(r"CARTESIAN_POINT\('',\(([^)]*)\)\)", text)
    written = {tuple(float(v) for v in p.split(",")) for p in points}
    assert {tuple(c) for c in hexahedra.reshape(-1, 3).tolist()} <= written


def test_write_hexahedra_step_checks_its_input(tmp_path: Path) -> None:
    cube = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], dtype=float)
    hexa = np.concatenate([cube, cube - [0, 0, 1]])[None]
    path = tmp_path / "x.step"
    with pytest.raises(ValueError, match="names"):
        write_hexahedra_step(path, "x", hexa, ["a", "b"])
    with pytest.raises(ValueError, match="colors"):
        write_hexahedra_step(path, "x", hexa, ["a"], np.zeros((1, 2)))
    with pytest.raises(ValueError, match=r"\(n, 8, 3\)"):
        write_hexahedra_step(path, "x", hexa[:, :6], ["a"])
    with pytest.raises(ValueError, match="finite"):
        write_hexahedra_step(path, "x", np.full_like(hexa, np.nan), ["a"])
    twisted = hexa.copy()
    twisted[0, 2, 2] = 0.01
    with pytest.raises(ValueError, match="not planar"):
        write_hexahedra_step(path, "x", twisted, ["a"])
    empty = write_hexahedra_step(path, "x", np.zeros((0, 8, 3)), [], np.zeros((0, 3)))
    assert "PRODUCT('x','x'" in empty.read_text()  # an assembly without components


def test_step_bytes_are_reproducible(tmp_path: Path, strip_flexure: Case) -> None:
    case = strip_flexure
    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    first = _write_steps(case, tmp_path / "a")
    second = _write_steps(case, tmp_path / "b")
    for p, q in zip(first, second, strict=True):  # fresh solids each time
        assert p.read_bytes() == q.read_bytes()
        assert f"'{STEP_TIMESTAMP}'".encode() in p.read_bytes()[:1000]


# --- STL ------------------------------------------------------------------------------------


def _load(path: Path) -> trimesh.Trimesh:
    mesh = trimesh.load(path, file_type="stl", force="mesh")
    assert isinstance(mesh, trimesh.Trimesh)
    return mesh


def _bodies(mesh: trimesh.Trimesh) -> int:
    solid = manifold3d.Manifold(
        manifold3d.Mesh64(
            vert_properties=np.ascontiguousarray(mesh.vertices, dtype=float),
            tri_verts=np.ascontiguousarray(mesh.faces, dtype=np.uint64),
        )
    )
    assert solid.status() == manifold3d.Error.NoError
    return len(solid.decompose())


def test_stl_files(case: Case, tmp_path: Path) -> None:
    flat_path, folded_path = stl_files(
        tmp_path,
        case.name,
        case.panels.vertices,
        case.designed,
        None if case.strips is None else case.strips.vertices,
    )
    assert flat_path.name == f"{case.name}_flat.stl"
    assert folded_path.name == f"{case.name}_folded.stl"
    panel_volume = volumes(case.panels.vertices).sum()
    flat, folded = _load(flat_path), _load(folded_path)
    for mesh, path in ((flat, flat_path), (folded, folded_path)):
        data = path.read_bytes()
        assert data[:80] == STL_HEADER
        assert len(data) == 84 + 50 * len(mesh.faces)
        assert mesh.is_winding_consistent
        assert mesh.volume > 0
    # laid front-down on the bed
    assert flat.bounds[0] == pytest.approx([0.0, 0.0, 0.0], abs=1e-4)
    assert flat.bounds[1][2] == pytest.approx(THICKNESS, abs=1e-4)
    assert folded.volume == pytest.approx(panel_volume, rel=1e-5)
    assert flat.is_watertight and folded.is_watertight
    assert _bodies(folded) == case.cp.n_faces
    if case.hinge in ("membrane", "none"):  # separate straight-cut panels, spread apart
        assert flat.volume == pytest.approx(panel_volume, rel=1e-5)
        assert _bodies(flat) == case.cp.n_faces
    else:  # flexure: the union, one body per sheet
        strips = case.strips.vertices
        union = flat_manifold(case.panels.vertices, strips)  # in crease-pattern coordinates
        assert flat.volume == pytest.approx(union.volume(), rel=1e-5)
        assert panel_volume < flat.volume < panel_volume + volumes(strips).sum()
        assert _bodies(flat) == case.cp.n_sheets
        # the flexure layer is on the bed: the strips' undersides at z = 0, their tops at
        # hinge_layer, and nothing else between the bed and the panels' backs
        placed = print_pose(np.concatenate([case.panels.vertices, strips]))
        np.testing.assert_allclose(placed[case.cp.n_faces :, :4, 2], 0.0, atol=1e-9)
        np.testing.assert_allclose(placed[case.cp.n_faces :, 4:, 2], 0.4, atol=1e-9)
        heights = np.unique(np.round(flat.vertices[:, 2], 4))
        assert set(heights) <= {0.0, 0.4, THICKNESS}


def test_stl_bytes_are_reproducible(tmp_path: Path, strip_flexure: Case) -> None:
    case = strip_flexure
    strips = case.strips.vertices
    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    a = stl_files(tmp_path / "a", "x", case.panels.vertices, case.designed, strips)
    b = stl_files(tmp_path / "b", "x", case.panels.vertices, case.designed, strips)
    for p, q in zip(a, b, strict=True):
        assert p.read_bytes() == q.read_bytes()
    # independent of the order the mesh comes in
    body = hex_manifold(case.designed)
    mesh = body.to_mesh64()
    v = np.asarray(mesh.vert_properties)[:, :3]
    t = np.asarray(mesh.tri_verts)
    perm = np.random.default_rng(1).permutation(len(t))
    write_stl(tmp_path / "p.stl", v, t)
    write_stl(tmp_path / "q.stl", v, np.roll(t[perm], 1, axis=1))
    assert (tmp_path / "p.stl").read_bytes() == (tmp_path / "q.stl").read_bytes()


@pytest.mark.parametrize("threads", [2, 3])
@pytest.mark.parametrize("flexure", [False, True])
def test_stl_files_in_threads_are_the_bytes_of_one(
    tmp_path: Path, strip_flexure: Case, threads: int, flexure: bool
) -> None:
    """The flat and folded files written side by side are those one thread writes."""
    from fabgen.fabrication.threads import using_threads

    case = strip_flexure
    strips = case.strips.vertices if flexure else None
    got = {}
    for n in (1, threads):
        (tmp_path / str(n)).mkdir()
        with using_threads(n):
            paths = stl_files(tmp_path / str(n), "x", case.panels.vertices, case.designed, strips)
        got[n] = [p.read_bytes() for p in paths]
    assert [p.name for p in paths] == ["x_flat.stl", "x_folded.stl"]
    assert got[threads] == got[1]


# --- slicing --------------------------------------------------------------------------------


def test_flat_stl_slices_in_prusaslicer(tmp_path: Path, strip_flexure: Case) -> None:
    case = strip_flexure
    flat_path, _ = stl_files(
        tmp_path, case.name, case.panels.vertices, case.designed, case.strips.vertices
    )
    prusa_slice(flat_path, _load(flat_path).extents, 1, tmp_path)


def test_loose_panels_are_written_in_panel_order(tmp_path: Path) -> None:
    """Without strips there is no union: each file holds every hexahedron's 12 triangles,
    panel by panel in ``HEX_TRIANGLES`` order, as given (the order is fixed by the input)."""
    case = _case("helix_strip", "none")
    flat_path, folded_path = stl_files(tmp_path, "x", case.panels.vertices, case.designed)
    shift = spread_apart(case.panels.vertices[:, :4, :2], PRINT_GAP * (1 + 1e-3))
    spread = case.panels.vertices + np.concatenate([shift, 0 * shift[:, :1]], axis=1)[:, None]
    for path, hexa in (
        (flat_path, print_pose(spread)),
        (folded_path, case.designed),
    ):
        data = np.frombuffer(path.read_bytes()[84:], dtype=_STL_DTYPE)
        want = hexa[:, HEX_TRIANGLES].reshape(-1, 3, 3).astype("<f4") + np.float32(0.0)
        np.testing.assert_array_equal(data["vertices"], want)
        e1, e2 = want[:, 1] - want[:, 0], want[:, 2] - want[:, 0]
        n = np.cross(e1, e2)
        n /= np.linalg.norm(n, axis=1, keepdims=True)
        np.testing.assert_allclose(data["normal"], n, atol=1e-4)  # unit, outward
        assert not np.signbit(data["vertices"][data["vertices"] == 0]).any()


def test_knife_edge_triangles_are_left_out(tmp_path: Path) -> None:
    """Triangles that collapse in single precision are not written; the rest stays closed."""
    box = np.array(
        [[0, 0, 0], [10, 0, 0], [10, 6, 0], [0, 6, 0], [0, 3, -3], [10, 3, -3], [10, 3, -3],
         [0, 3, -3]],
        dtype=float,
    )  # fmt: skip
    box[6, 1] += 1e-11  # a rounding error apart: one corner in float32
    v, t = hex_triangles(np.stack([box, box + [20.0, 0.0, 0.0]]))
    assert len(t) == 2 * 8  # the back face and two side triangles collapse in each
    write_stl(tmp_path / "k.stl", v, t, canonical=False)
    mesh = _load(tmp_path / "k.stl")
    assert mesh.is_watertight and mesh.is_winding_consistent
    assert mesh.volume == pytest.approx(2 * 0.5 * 6 * 3 * 10, rel=1e-6)
    prism = np.concatenate([box[:4], box[:4] - [0.0, 0.0, 3.0]])
    whole = hex_triangles(prism[None])[1]  # nothing collapses
    np.testing.assert_array_equal(whole, HEX_TRIANGLES)
    with pytest.raises(ValueError, match="finite"):
        hex_triangles(np.full((1, 8, 3), np.nan))


def test_shares_corners_is_a_corner_of_two_panels_in_single_precision() -> None:
    from fabgen.export.stl import shares_corners

    def brute(v: np.ndarray) -> bool:
        owners: dict[bytes, set[int]] = {}
        for i, panel in enumerate(np.asarray(v, "<f4") + np.float32(0.0)):
            for corner in panel:
                owners.setdefault(corner.tobytes(), set()).add(i)
        return any(len(o) > 1 for o in owners.values())

    rng = np.random.default_rng(5)
    for trial in range(200):
        v = rng.normal(size=(int(rng.integers(1, 12)), 8, 3))
        v[:, 4:, :2] = v[:, :4, :2]  # straight prisms: corners alike in x, y in one panel
        if trial % 4 == 0:
            v[:, 5] = v[:, 4]  # a knife edge: one panel's own corners coincide
        if trial % 3 == 0 and len(v) > 1:
            v[-1, 2] = v[0, 6] * (1 + 1e-12)  # equal in single precision only
        if trial % 5 == 0:
            v[0, 0] = [0.0, 0.0, 0.0]
            v[-1, 7] = [-0.0, 0.0, -0.0]  # a negative zero is the same corner
        assert shares_corners(v) == brute(v), trial
