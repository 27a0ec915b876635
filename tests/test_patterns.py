"""The pattern family: zig-zag, tessellation, cylinder, cellular, on curves the tests make up."""

from __future__ import annotations

import re

import numpy as np
import pytest
from geometry_cases import explicit_polyline, random_helix, random_spiral_bspline

from fabgen.geometry.checks import (
    angle_defects,
    degree4_residuals,
    isometry_errors,
    kawasaki_errors,
    panel_height,
    planarity_errors,
)
from fabgen.geometry.errors import GeometryError
from fabgen.geometry.folds import signed_fold_angles
from fabgen.geometry.lattice import lattice
from fabgen.geometry.mesh import topology
from fabgen.geometry.patterns import (
    build_cellular,
    build_tessellation,
    build_zigzag,
    crease_polyline,
)
from fabgen.geometry.strip import build_strip
from fabgen.geometry.vfold import v_rulings
from fabgen.geometry.zigzag import point_polyline_distance
from fabgen.kinematics.assembly import fold_structure
from fabgen.kinematics.degree4 import vertex_stars
from fabgen.kinematics.dof import glued_mesh, numerical_dof
from fabgen.kinematics.motion import rigid_fit

TOL = 1e-9
MOTION = np.radians(np.linspace(2, 178, 11))

CURVES = {
    "bspline": lambda: random_spiral_bspline(4, samples=30),
    "helix": lambda: random_helix(5, samples=24)[0],
    "polyline": explicit_polyline,
}


def _make(kind: str, points: np.ndarray, fold: float):
    f = np.radians(fold)
    if kind == "zigzag":
        return build_zigzag(points, f, 4.0, 1, 1.5, points)
    if kind == "tessellation":
        return build_tessellation(points, f, 1, [3.0, 3.0, 2.0], [3.0, 2.0])
    if kind == "tessellation_zigzag":
        return build_tessellation(points, f, -1, [3.0, 3.0], [3.0, 3.0], amplitude=3.0)
    if kind == "cylinder":
        return build_cellular(points, f, 1, (1, 1), 4.0, 3.0)
    return build_cellular(points, f, -1, (2, 3), 3.0, 2.5)


KINDS = ["zigzag", "tessellation", "tessellation_zigzag", "cylinder", "cellular"]
CASES = [(k, c, f) for k in KINDS for c in CURVES for f in (80.0, 120.0)]


@pytest.fixture(scope="module", params=CASES, ids=[f"{k}-{c}-{f:g}" for k, c, f in CASES])
def built(request):
    kind, curve, fold = request.param
    built = _make(kind, CURVES[curve](), fold)
    cp = built.cp
    sign = np.sign(cp.fold_angle[cp.driver_edge])
    folded = fold_structure(cp, sign * MOTION)
    return kind, fold, built, folded, topology(cp.faces, cp.n_vertices)


def _size(cp) -> float:
    return float(np.ptp(cp.vertices_3d, axis=0).max())


def test_every_sheet_developable_and_flat_foldable(built):
    _, _, b, folded, topo = built
    cp = b.cp
    states = np.concatenate([cp.vertices_3d[None], folded.motion.vertices])
    assert topo.interior_vertex.sum() > 0
    assert np.abs(angle_defects(states, cp.faces, topo)).max() < TOL
    stars = vertex_stars(cp.vertices_2d, topo)
    assert np.abs(kawasaki_errors(stars.sectors)).max() < TOL


def test_every_frame_isometric_planar_closed_and_glued(built):
    _, _, b, folded, _ = built
    cp = b.cp
    states = folded.motion.vertices
    assert isometry_errors(states, cp.vertices_2d, cp.faces).max() < TOL
    assert planarity_errors(states, cp.faces).max() < TOL * _size(cp)
    assert folded.closure_error.max() < TOL * _size(cp)
    if len(cp.glue):
        gap = np.linalg.norm(states[:, cp.glue[:, 0]] - states[:, cp.glue[:, 1]], axis=-1)
        assert gap.max() < TOL * _size(cp)
        assert np.abs(cp.vertices_3d[cp.glue[:, 0]] - cp.vertices_3d[cp.glue[:, 1]]).max() == 0


def test_one_dof_for_the_whole_assembly(built):
    _, _, b, folded, _ = built
    cp = b.cp
    assert numerical_dof(*glued_mesh(cp.vertices_3d, cp.faces, cp.glue)).dof == 1
    mid = folded.motion.vertices[len(MOTION) // 2]
    assert numerical_dof(*glued_mesh(mid, cp.faces, cp.glue)).dof == 1
    if len(cp.glue):
        # without the glue every sheet moves on its own: the glue is what makes one DOF
        assert numerical_dof(cp.vertices_3d, cp.faces, cp.edges).dof > 1


def test_corner_polylines_fold_alike_and_degree4_holds(built):
    _, fold, b, folded, topo = built
    cp = b.cp
    crease = np.zeros(len(cp.edges), dtype=bool)
    key = {tuple(e): i for i, e in enumerate(cp.edges.tolist())}
    for poly in cp.curve_vertices:
        for a, c in zip(poly[:-1], poly[1:], strict=True):
            crease[key[tuple(sorted((int(a), int(c))))]] = True
    crease &= topo.interior_edge
    assert crease.any()
    designed = signed_fold_angles(cp.vertices_3d, cp.faces, topo)[crease]
    assert np.abs(np.abs(designed) - np.radians(fold)).max() < TOL
    measured = signed_fold_angles(folded.motion.vertices, cp.faces, topo)
    spread = np.ptp(np.abs(measured[:, crease]), axis=1)
    assert spread.max() < TOL
    stars = vertex_stars(cp.vertices_2d, topo)
    assert degree4_residuals(measured, stars.edges, stars.sectors).max() < TOL


def test_sheets_are_laid_out_apart_in_the_crease_pattern(built):
    _, _, b, _, _ = built
    cp = b.cp
    boxes = []
    for k in range(cp.n_sheets):
        v = cp.vertices_2d[np.unique(cp.faces[cp.face_sheet == k])]
        boxes.append((v.min(axis=0), v.max(axis=0)))
    for i in range(len(boxes)):
        for j in range(i + 1, len(boxes)):
            (lo1, hi1), (lo2, hi2) = boxes[i], boxes[j]
            assert np.any(hi1 < lo2) or np.any(hi2 < lo1)


# --- zig-zag ------------------------------------------------------------------------------------


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_zigzag_midline_follows_the_curve_within_the_reported_deviation(seed):
    points = random_spiral_bspline(seed, samples=30)
    dense = random_spiral_bspline(seed, samples=30 * 16)
    amplitude = 2.0
    b = build_zigzag(points, np.radians(70), 5.0, 1, amplitude, dense)
    crease = b.cp.vertices_3d[b.cp.curve_vertices[0]]
    mid = 0.5 * (crease[:-1] + crease[1:])
    reported = b.figures["max_curve_deviation_mm"]
    assert point_polyline_distance(mid, dense).max() <= reported + 1e-12
    assert reported < amplitude / 4  # it follows the curve, the crease itself does not
    assert point_polyline_distance(crease, dense).max() > 0.9 * amplitude


def test_zigzag_packs_tighter_than_the_strip():
    """Seed 4.1: folded far, the zig-zag stays compact where the strip rolls up."""
    from fabgen.geometry.curves import helix_points
    from fabgen.geometry.strip import build_strip

    points = helix_points(60, 100, 1.0, 40)
    plain, _ = build_strip(points, np.radians(60), 12.0, 1)
    zig = build_zigzag(points, np.radians(60), 12.0, 1, 3.0, points).cp

    def box(cp):
        v = fold_structure(cp, np.sign(cp.fold_angle[cp.driver_edge]) * np.radians([168.0]))
        return np.prod(np.ptp(v.motion.vertices[0], axis=0))

    assert box(zig) < 0.5 * box(plain)


# --- Miura-ori ----------------------------------------------------------------------------------


def _zigzag_line(n: int, run: float, rise: float) -> np.ndarray:
    j = np.arange(n + 1)
    return np.column_stack([j * run, np.where(j % 2 == 0, 0.0, rise), np.zeros(n + 1)])


def _schenk_guest(a: float, b: float, gamma: float, theta: float, cells: tuple[int, int]):
    """Schenk & Guest 2013: vertices of a Miura sheet at dihedral theta to the reference plane.

    ``b`` edges run along the zig-zag creases (index i), ``a`` edges across them (index j).
    """
    sin2 = np.sin(theta) ** 2 * np.sin(gamma) ** 2
    h = a * np.sin(theta) * np.sin(gamma)
    length = a * np.sqrt(1 - sin2)
    root = np.sqrt(1 + np.cos(theta) ** 2 * np.tan(gamma) ** 2)
    s = b * np.cos(theta) * np.tan(gamma) / root
    v = b / root
    i, j = np.meshgrid(np.arange(cells[0] + 1), np.arange(cells[1] + 1), indexing="ij")
    # zig-zag (b) edges (S, +-V, 0) stay level; the straight (a) edges (0, L, +-H) zig-zag
    # up and down; |a| = sqrt(L^2 + H^2), |b| = sqrt(S^2 + V^2) and |a.b| = L V = a b cos(gamma)
    # keep the parallelograms rigid
    return np.stack([i * s, (i % 2) * v + j * length, (j % 2) * h], axis=-1)


def test_planar_zigzag_gives_miura_ori_and_folds_as_schenk_guest():
    n, run, rise = 8, 10.0, 4.0
    b = build_tessellation(_zigzag_line(n, run, rise), np.radians(60), 1, [6.0, 6.0], [6.0, 6.0])
    cp = b.cp
    # every panel a congruent parallelogram
    v = cp.vertices_2d[cp.faces]
    sides = np.linalg.norm(np.roll(v, -1, axis=1) - v, axis=-1)
    assert np.allclose(sides[:, 0], sides[:, 2], atol=1e-9)
    assert np.allclose(sides[:, 1], sides[:, 3], atol=1e-9)
    e1 = v[:, 1] - v[:, 0]
    e3 = v[:, 3] - v[:, 0]
    cos = np.einsum("ij,ij->i", e1, e3) / np.linalg.norm(e1, axis=1) / np.linalg.norm(e3, axis=1)
    assert np.ptp(np.abs(cos)) < 1e-9 and np.ptp(sides[:, 0]) < 1e-9 and np.ptp(sides[:, 1]) < 1e-9
    b_len, a_len = sides[0, 0], sides[0, 1]  # along the zig-zag rows, across them
    gamma = np.arccos(abs(cos[0]))  # the parallelogram's acute angle
    assert b_len == pytest.approx(np.hypot(run, rise))
    # the closed form describes the same rigid parallelograms (a check of the parametrisation)
    for theta in (0.0, 0.3, 0.9, 1.4):
        sg = _schenk_guest(a_len, b_len, gamma, theta, (2, 2))
        face = sg[[0, 1, 1, 0], [0, 0, 1, 1]]
        side_b, side_a = face[1] - face[0], face[3] - face[0]
        assert np.linalg.norm(side_b) == pytest.approx(b_len, rel=1e-12)
        assert np.linalg.norm(side_a) == pytest.approx(a_len, rel=1e-12)
        assert abs(side_a @ side_b) / (a_len * b_len) == pytest.approx(abs(cos[0]), rel=1e-12)

    rows = len(cp.vertices_3d) // (n + 1)
    grid = np.arange(cp.n_vertices).reshape(rows, n + 1)
    # 3 x 3 vertices around an interior vertex, (i along, j across); the closed form's vertex
    # (0, 0) has the zig-zag phase of our even vertices (odd ones are its mirror image)
    patch_ids = grid[1:4, 2:5].T
    sign = np.sign(cp.fold_angle[cp.driver_edge])
    folded = fold_structure(cp, sign * MOTION)
    for state, rho in zip(folded.motion.vertices, MOTION, strict=True):
        theta = _theta_for_zigzag_fold(a_len, b_len, gamma, rho)
        sg = _schenk_guest(a_len, b_len, gamma, theta, (2, 2)).reshape(-1, 3)
        ours = state[patch_ids].reshape(-1, 3)
        best = min(np.abs(_aligned(ours * np.array([1, 1, m]), sg) - sg).max() for m in (1.0, -1.0))
        assert best < 1e-9 * 30, (np.degrees(rho), best)
    # the comparison can fail: the closed form a little off the matching theta does not fit
    off = _schenk_guest(a_len, b_len, gamma, theta + 0.02, (2, 2)).reshape(-1, 3)
    ours = folded.motion.vertices[-1][patch_ids].reshape(-1, 3)
    assert (
        min(np.abs(_aligned(ours * np.array([1, 1, m]), off) - off).max() for m in (1, -1)) > 1e-3
    )


def _aligned(x: np.ndarray, target: np.ndarray) -> np.ndarray:
    rot, tr = rigid_fit(x, target)
    return x @ rot.T + tr


def _zigzag_fold_angle(a: float, b: float, gamma: float, theta: float) -> float:
    """Fold angle along a zig-zag (b) crease of the closed form, measured on its vertices."""
    p = _schenk_guest(a, b, gamma, theta, (1, 2))  # faces (i, j) - (i+1, j+1), j = 0, 1
    n1 = np.cross(p[1, 0] - p[0, 0], p[0, 1] - p[0, 0])
    n2 = np.cross(p[1, 1] - p[0, 1], p[0, 2] - p[0, 1])
    return float(np.arccos(np.clip(n1 @ n2 / np.linalg.norm(n1) / np.linalg.norm(n2), -1, 1)))


def _theta_for_zigzag_fold(a: float, b: float, gamma: float, rho: float) -> float:
    lo, hi = 1e-9, np.pi / 2 - 1e-12
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if _zigzag_fold_angle(a, b, gamma, mid) < rho:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


# --- cylinder -----------------------------------------------------------------------------------


@pytest.mark.parametrize("curve", list(CURVES))
def test_cylinder_section_stays_a_parallelogram_and_collapses_flat(curve):
    points = CURVES[curve]()
    fold = np.radians(100)
    b = build_cellular(points, fold, 1, (1, 1), 4.0, 3.0)
    cp = b.cp
    crease, frames = crease_polyline(points, 0.0)
    grid = lattice(crease, frames, v_rulings(frames, fold, 1), fold)

    def ids_of(row: np.ndarray) -> np.ndarray:
        d = np.linalg.norm(cp.vertices_3d[None, :, :] - row[:, None, :], axis=-1)
        return d.argmin(axis=1)

    p, q1, q2, q3 = (ids_of(grid.row(a, c)) for a, c in ((0, 0), (4, 0), (4, 3), (0, 3)))
    angles = np.concatenate([np.radians(np.linspace(2, 178, 12)), [np.pi - 1e-7]])
    folded = fold_structure(cp, np.sign(cp.fold_angle[cp.driver_edge]) * angles)
    v = folded.motion.vertices
    size = _size(cp)
    assert np.abs(v[:, p] + v[:, q2] - v[:, q1] - v[:, q3]).max() < TOL * size  # parallelogram
    assert np.abs(folded.glue_gap).max() < TOL * size
    # at 180 degrees the whole tube lies flat: two layers in one plane
    centred = v - v.mean(axis=1, keepdims=True)
    thickness = np.array([np.linalg.svd(c, compute_uv=False)[-1] for c in centred])
    assert thickness[-1] < 1e-2 * thickness[0]
    assert thickness[-2] > 10 * thickness[-1]


# --- refusals -----------------------------------------------------------------------------------


def test_tessellation_too_wide_is_refused_with_the_scale_that_works():
    points = random_helix(5, samples=24)[0]
    with pytest.raises(GeometryError, match=r"turn back") as err:
        build_tessellation(points, np.radians(90), 1, [40.0] * 6, [40.0] * 6)
    found = re.search(
        r"strips_left: \[([0-9., ]+)\], strips_right: \[([0-9., ]+)\] work \(built",
        err.value.message,
    )
    assert found, err.value.message
    left, right = ([float(x) for x in g.split(", ")] for g in found.groups())
    assert all(0 < w < 40 for w in left + right)
    built = build_tessellation(points, np.radians(90), 1, left, right)
    assert built.cp.n_faces == 12 * 24


def test_cellular_block_too_wide_is_refused():
    points = random_helix(5, samples=24)[0]
    with pytest.raises(GeometryError, match="turn back"):
        build_cellular(points, np.radians(90), 1, (6, 6), 60.0, 60.0)


@pytest.mark.parametrize(
    "make, key",
    [
        (lambda p: build_tessellation(p, np.radians(90), 1, [3.0], [1e-5]), "pattern.strips_right"),
        (
            lambda p: build_tessellation(p, np.radians(90), 1, [1e-5, 3.0], [3.0]),
            "pattern.strips_left",
        ),
        (lambda p: build_cellular(p, np.radians(90), 1, (1, 1), 3.0, 1e-5), "pattern.width_b"),
        (lambda p: build_zigzag(p, np.radians(90), 1e-5, 1, 1.0, p), "pattern.width"),
    ],
    ids=["tessellation-right", "tessellation-left", "cylinder", "zigzag"],
)
def test_slivers_are_refused_naming_the_thin_width(make, key):
    """Panels over 1e5 times thinner than the pattern: round-off would swamp every check."""
    points = random_helix(5, samples=24)[0]
    with pytest.raises(GeometryError, match="times thinner") as err:
        make(points)
    assert err.value.key == key


def _helix_with_a_short_segment(seed: int, at: int, fraction: float) -> np.ndarray:
    """``(41, 3)``: a random helix sampled 40 times evenly, plus one point ``fraction`` of a
    step after sample ``at`` (a near-duplicate, as noisy exported points have)."""
    params = random_helix(seed)[1]
    s = np.linspace(0, 2 * np.pi * params["turns"], 40)
    s = np.sort(np.r_[s, s[at] + fraction * (s[1] - s[0])])
    radius, rise = params["radius"], params["pitch"] / (2 * np.pi)
    return np.column_stack([radius * np.cos(s), radius * np.sin(s), rise * s])


@pytest.mark.parametrize("seed", range(6))
def test_a_sliver_across_a_short_curve_segment_names_the_segment(seed):
    """Widening cannot help a panel that is thin because the curve segment under it is: the
    refusal names the curve and the two points (quoted in the width refusal where the strip
    is also too wide there), and without the extra point the strip builds."""
    at = 7 + 3 * seed
    points = _helix_with_a_short_segment(seed, at, 1e-4)
    short = float(np.linalg.norm(points[at + 1] - points[at]))
    width = 10 * short
    with pytest.raises(GeometryError, match="times thinner") as err:
        build_strip(points, np.radians(90), width)
    if err.value.key == "pattern.width":
        assert "no width works at this fold angle" in err.value.message
    else:
        assert err.value.key == "curve"
    assert err.value.vertex == at
    assert f"crease vertices {at} and {at + 1}, {short:.3g} mm apart" in err.value.message
    assert "sample the curve more evenly" in err.value.message
    cp, _ = build_strip(np.delete(points, at + 1, axis=0), np.radians(90), width)
    assert panel_height(cp.vertices_2d, cp.faces) > short


def test_a_uniformly_thin_strip_names_its_width_and_where():
    """A strip thin everywhere is refused for its width, at the thinnest panel."""
    points = random_helix(2)[0]
    with pytest.raises(GeometryError, match="times thinner") as err:
        build_strip(points, np.radians(90), 1e-4)
    assert err.value.key == "pattern.width"
    assert f"at crease vertices {err.value.vertex} and {err.value.vertex + 1}" in err.value.message
    assert re.search(r"a width of [0-9.]+ mm works \(built", err.value.message)
