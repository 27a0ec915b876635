"""The single-crease strip and its motion: invariants at round-off on made-up curves."""

from __future__ import annotations

import numpy as np
import pytest
from geometry_cases import CASES, random_helix

from fabgen.geometry.checks import (
    angle_defects,
    degree4_residuals,
    isometry_errors,
    kawasaki_errors,
    planarity_errors,
)
from fabgen.geometry.folds import signed_fold_angles
from fabgen.geometry.mesh import topology
from fabgen.geometry.ribbon import ribbon_frames
from fabgen.geometry.strip import StripLayout, build_strip, width_limit
from fabgen.geometry.vfold import v_rulings
from fabgen.kinematics.degree4 import vertex_stars
from fabgen.kinematics.dof import numerical_dof
from fabgen.kinematics.motion import fold_motion

TOL = 1e-9
MOTION = np.radians(np.linspace(2, 178, 13))


def _strip(points: np.ndarray, fold_deg: float, side: int):
    frames = ribbon_frames(points)
    limit = width_limit(points, frames, v_rulings(frames, np.radians(fold_deg), side))[0]
    width = min(0.8 * limit, 30.0)
    cp, _ = build_strip(points, np.radians(fold_deg), width, side)
    folded = fold_motion(cp, np.sign(cp.fold_angle[cp.driver_edge]) * MOTION)
    return cp, folded, topology(cp.faces, cp.n_vertices)


PARAMS = [
    (name, fold, side) for name in CASES for fold, side in ((90.0, 1), (55.0, -1), (140.0, 1))
]


@pytest.fixture(scope="module", params=PARAMS, ids=[f"{n}-{f:g}-{s:+d}" for n, f, s in PARAMS])
def built(request):
    name, fold, side = request.param
    points = CASES[name]()
    cp, folded, topo = _strip(points, fold, side)
    return points, fold, cp, folded, topo


def test_developable_and_flat_foldable(built):
    _, _, cp, _, topo = built
    assert topo.interior_vertex.sum() == len(cp.curve_vertices[0]) - 2
    assert np.abs(angle_defects(cp.vertices_3d, cp.faces, topo)).max() < TOL
    stars = vertex_stars(cp.vertices_2d, topo)
    assert np.abs(kawasaki_errors(stars.sectors)).max() < TOL
    assert np.allclose(stars.sectors.sum(axis=1), 2 * np.pi, atol=TOL)


def test_every_motion_frame_isometric_and_planar(built):
    _, _, cp, folded, _ = built
    states = np.concatenate([cp.vertices_3d[None], folded.motion.vertices])
    assert isometry_errors(states, cp.vertices_2d, cp.faces).max() < TOL
    size = np.ptp(cp.vertices_3d, axis=0).max()
    assert planarity_errors(states, cp.faces).max() < TOL * size
    assert folded.closure_error.max() < TOL * size


def test_crease_of_designed_state_is_the_input_polyline(built):
    points, _, cp, _, _ = built
    assert np.array_equal(cp.vertices_3d[cp.curve_vertices[0]], points)


def test_crease_keeps_one_fold_angle(built):
    _, fold, cp, folded, topo = built
    layout = StripLayout(len(cp.curve_vertices[0]) - 1)
    crease = np.isin(topo.edges, layout.crease).all(axis=1)
    designed = signed_fold_angles(cp.vertices_3d, cp.faces, topo)[crease]
    assert np.abs(np.abs(designed) - np.radians(fold)).max() < TOL
    measured = signed_fold_angles(folded.motion.vertices, cp.faces, topo)[:, crease]
    assert np.abs(measured - folded.motion.driver_angle[:, None]).max() < TOL
    # and the rulings really fold: the structure moves, it is not a rigid body
    rulings = topo.interior_edge & ~crease
    assert np.abs(np.diff(measured[:, 0])).min() > 0.1
    assert np.ptp(signed_fold_angles(folded.motion.vertices, cp.faces, topo)[:, rulings]) > 0.01


def test_degree4_relation_in_every_frame(built):
    _, _, cp, folded, topo = built
    stars = vertex_stars(cp.vertices_2d, topo)
    measured = signed_fold_angles(folded.motion.vertices, cp.faces, topo)
    assert degree4_residuals(measured, stars.edges, stars.sectors).max() < TOL


def test_kinematics_reproduces_the_designed_state(built):
    _, _, cp, _, _ = built
    again = fold_motion(cp, cp.fold_angle[[cp.driver_edge]]).motion.vertices[0]
    assert np.abs(again - cp.vertices_3d).max() < TOL * np.ptp(cp.vertices_3d, axis=0).max()


def test_numerical_dof_is_one_when_folded_and_more_when_flat(built):
    _, _, cp, folded, _ = built
    assert numerical_dof(cp.vertices_3d, cp.faces, cp.edges).dof == 1
    assert numerical_dof(folded.motion.vertices[6], cp.faces, cp.edges).dof == 1
    # the flat sheet is a bifurcation point: the same measure must see the extra flexes
    flat = np.column_stack([cp.vertices_2d, np.zeros(cp.n_vertices)])
    assert numerical_dof(flat, cp.faces, cp.edges).dof > 1


def test_mountain_valley_assignment_follows_the_signs(built):
    _, _, cp, _, topo = built
    inner = topo.interior_edge
    assert set(cp.assignment[~inner]) == {"B"}
    assert np.all((cp.assignment[inner] == "V") == (cp.fold_angle[inner] > 0))
    # Maekawa at every interior vertex: |M - V| = 2
    stars = vertex_stars(cp.vertices_2d, topo)
    a = cp.assignment[stars.edges]
    assert np.all(np.abs((a == "M").sum(axis=1) - (a == "V").sum(axis=1)) == 2)


def test_crease_pattern_faces_counter_clockwise(built):
    _, _, cp, _, _ = built
    v = cp.vertices_2d[cp.faces]
    x, y = v[..., 0], v[..., 1]
    area = 0.5 * np.sum(x * np.roll(y, -1, axis=1) - np.roll(x, -1, axis=1) * y, axis=1)
    assert np.all(area > 0)


def test_side_flips_the_v_to_the_other_half_of_the_ribbon():
    points, _ = random_helix(21)
    frames = ribbon_frames(points)
    a, _ = build_strip(points, np.radians(80), 8.0, 1)
    b, _ = build_strip(points, np.radians(80), 8.0, -1)
    layout = StripLayout(len(points) - 1)
    bn = np.vstack([frames.B, frames.B[-1:]])
    for cp, sign in ((a, 1), (b, -1)):
        for row in (layout.left, layout.right):
            wing = cp.vertices_3d[row] - points
            assert np.all(sign * np.einsum("ij,ij->i", wing, bn) > 0)


def test_cross3_is_np_cross_bit_for_bit():
    from fabgen.geometry.mesh import cross3

    rng = np.random.default_rng(5)
    a = rng.normal(size=(3, 7, 4, 3)) * 10.0 ** rng.integers(-8, 9, size=(3, 7, 4, 1))
    b = rng.normal(size=(7, 4, 3))
    assert np.array_equal(cross3(a, b), np.cross(a, b))
    assert np.array_equal(cross3(b, a), np.cross(b, a))
    e = np.eye(3)
    assert np.array_equal(cross3(e[0], e[1]), e[2])


def test_angle_defects_sum_each_vertex_in_loop_order():
    """The one bincount over states equals a loop of np.add.at over corners, bit for bit."""
    rng = np.random.default_rng(2)
    idx = np.arange(6 * 5).reshape(5, 6)
    faces = np.stack([idx[:-1, :-1], idx[:-1, 1:], idx[1:, 1:], idx[1:, :-1]], -1).reshape(-1, 4)
    states = rng.normal(size=(9, idx.size, 3))  # more states than one block of them
    topo = topology(faces, idx.size)
    v = states[:, faces]
    prev, nxt = np.roll(v, 1, axis=-2) - v, np.roll(v, -1, axis=-2) - v
    corner = np.arctan2(
        np.linalg.norm(np.cross(prev, nxt), axis=-1), np.einsum("...i,...i->...", prev, nxt)
    )
    total = np.zeros((9, idx.size))
    for k in range(4):
        np.add.at(total, (slice(None), faces[:, k]), corner[:, :, k])
    expected = 2 * np.pi - total[:, topo.interior_vertex]
    assert np.array_equal(angle_defects(states, faces, topo), expected)
    assert np.array_equal(angle_defects(states[1], faces, topo), expected[1])
    nested = angle_defects(states.reshape(3, 3, idx.size, 3), faces, topo)
    assert np.array_equal(nested, expected.reshape(3, 3, -1))
    assert topo.interior_vertex.sum() == 4 * 3  # the inner grid points of a 6 x 5 grid


def test_bspline_points_do_not_depend_on_the_evaluation_block(monkeypatch):
    """The arc-length table evaluated in blocks gives the points of one evaluation, exactly."""
    from fabgen.geometry import curves

    rng = np.random.default_rng(4)
    ctrl = np.cumsum(rng.normal(size=(9, 3)) * 20.0, axis=0)
    whole = curves.bspline_points(ctrl, 3, 150)  # 9,601 table rows: three blocks of 4,096
    monkeypatch.setattr(curves, "_BLOCK", 10**9)
    assert np.array_equal(whole, curves.bspline_points(ctrl, 3, 150))
    monkeypatch.setattr(curves, "_BLOCK", 97)  # blocks that end anywhere, the last one short
    assert np.array_equal(whole, curves.bspline_points(ctrl, 3, 150))
    steps = np.linalg.norm(np.diff(whole, axis=0), axis=1)
    # equal arc lengths: chords are as long, up to the curvature's shortening at kinks
    assert steps.min() > 0.9 * steps.max()
