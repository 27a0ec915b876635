"""The closed-form one-DOF motion of flat-foldable degree-4 vertices."""

from __future__ import annotations

import numpy as np
import pytest

from fabgen.geometry.checks import degree4_residuals
from fabgen.geometry.folds import signed_fold_angles
from fabgen.geometry.mesh import CreasePattern, topology
from fabgen.kinematics.degree4 import KinematicsError, _ratios, vertex_stars
from fabgen.kinematics.dof import numerical_dof
from fabgen.kinematics.motion import assemble, fold_motion


def _single_vertex(s1: float, s2: float, rng: np.random.Generator):
    """A flat-foldable degree-4 vertex (sectors s1, s2, pi - s1, pi - s2) as four quads."""
    theta = np.array([0.0, s1, s1 + s2, np.pi + s2]) + rng.uniform(0, 2 * np.pi)
    length = rng.uniform(1.0, 2.0, 4)
    rays = length[:, None] * np.column_stack([np.cos(theta), np.sin(theta)])
    corners = rays + np.roll(rays, -1, axis=0)
    v2 = np.vstack([[0.0, 0.0], rays, corners])
    faces = np.array([[0, 1 + i, 5 + i, 1 + (i + 1) % 4] for i in range(4)])
    topo = topology(faces, len(v2))
    ray_edges = np.array(
        [np.nonzero((topo.edges[:, 0] == 0) & (topo.edges[:, 1] == 1 + i))[0][0] for i in range(4)]
    )
    return v2, faces, topo, ray_edges


def _pattern(v2, faces, topo, ray_edges, tangents) -> CreasePattern:
    fold = np.zeros(len(topo.edges))
    fold[ray_edges] = 2 * np.arctan(tangents)
    return CreasePattern(
        vertices_2d=v2,
        vertices_3d=np.column_stack([v2, np.zeros(len(v2))]),
        faces=faces,
        edges=topo.edges,
        assignment=np.where(fold > 0, "V", np.where(fold < 0, "M", "B")),
        fold_angle=fold,
        curve_vertices=[np.array([1, 0, 3])],
        driver_edge=int(ray_edges[0]),
    )


SECTORS = [(1.2, 0.9), (1.79, 0.99), (0.6, 1.4), (2.2, 0.5)]


def _k(s1: float, s2: float, alike: int) -> float:
    """docs/geometry.md §6.1, written out independently of the code under test: rays 0, 2
    folding alike, or rays 1, 3 (sector s1 lies between rays 0 and 1, s2 between 1 and 2)."""
    if alike == 0:
        return abs(np.cos((s1 + s2) / 2) / np.cos((s1 - s2) / 2))
    return abs(np.sin((s1 - s2) / 2) / np.sin((s1 + s2) / 2))  # rho_odd = k * rho_even


@pytest.mark.parametrize("s1, s2", SECTORS)
@pytest.mark.parametrize("alike", [0, 1])
def test_exactly_one_sign_of_the_closed_form_closes(s1, s2, alike):
    rng = np.random.default_rng(int(100 * s1 + 10 * s2) + alike)
    v2, faces, topo, rays = _single_vertex(s1, s2, rng)
    order = np.roll(np.arange(4), -alike)  # the alike pair is rays order[0], order[2]
    stars = vertex_stars(v2, topo)
    k = _k(s1, s2, alike)
    t1 = np.tan(np.radians(35) / 2)
    closures = {}
    for sigma in (1.0, -1.0):
        tangents = np.empty(4)
        tangents[order] = [t1, sigma * k * t1, t1, -sigma * k * t1]
        cp = _pattern(v2, faces, topo, rays, tangents)
        cp = CreasePattern(**{**cp.__dict__, "driver_edge": int(rays[order[0]])})
        folded = fold_motion(cp, np.radians(np.linspace(1, 179, 25)))
        closures[sigma] = folded.closure_error.max()
        if closures[sigma] < 1e-9:
            measured = signed_fold_angles(folded.motion.vertices, faces, topo)
            assert degree4_residuals(measured, stars.edges, stars.sectors).max() < 1e-9
    good, bad = sorted(closures.values())
    assert good < 1e-12 * 4 and bad > 1e-3


def test_ratio_matches_the_measured_example_of_the_notes():
    # sectors 102.80 / 56.94 deg, crease 91.67 deg, rulings 22.25 deg (docs/geometry.md §6.1)
    s1, s2 = np.radians([102.80, 56.94])
    rng = np.random.default_rng(0)
    v2, faces, topo, rays = _single_vertex(s1, s2, rng)
    k = _k(s1, s2, 0)
    assert k == pytest.approx(
        np.tan(np.radians(22.25 / 2)) / np.tan(np.radians(91.67 / 2)), rel=2e-3
    )
    assert k == pytest.approx(0.19094, abs=1e-4)
    # the code's ratio, for either pair folding alike, is the same pair of numbers
    stars = vertex_stars(v2, topo)
    ours = sorted(_ratios(stars, ((np.arange(4) + sh) % 4)[None, :])[0] for sh in (0, 1))
    assert ours == pytest.approx(sorted([_k(s1, s2, 0), _k(s1, s2, 1)]), rel=1e-12)


def test_a_wrong_ratio_does_not_close():
    """The closure residual is a real measure: one percent off the closed form shows."""
    rng = np.random.default_rng(4)
    v2, faces, topo, rays = _single_vertex(1.2, 0.9, rng)
    k = _k(1.2, 0.9, 0)
    t1 = np.tan(np.radians([20, 90, 160]) / 2)[:, None]
    results = {}
    for factor in (1.0, 1.01):
        for sigma in (1.0, -1.0):
            fold = np.zeros((3, len(topo.edges)))
            tangents = np.array([1, sigma * factor * k, 1, -sigma * factor * k])
            fold[:, rays] = 2 * np.arctan(t1 * tangents)
            cp = _pattern(v2, faces, topo, rays, tangents * 0.1)
            results[factor, sigma] = assemble(cp, topo, fold)[1].max()
    assert min(results[1.0, 1.0], results[1.0, -1.0]) < 1e-12
    assert min(results[1.01, 1.0], results[1.01, -1.0]) > 1e-4


def test_designed_state_off_any_branch_is_refused():
    rng = np.random.default_rng(1)
    v2, faces, topo, rays = _single_vertex(1.2, 0.9, rng)
    cp = _pattern(v2, faces, topo, rays, [0.4, 0.1, 0.3, -0.1])
    with pytest.raises(KinematicsError, match="not on a flat-foldable degree-4 branch"):
        fold_motion(cp, np.radians([30.0]))


def test_single_vertex_has_one_dof_when_folded():
    rng = np.random.default_rng(2)
    v2, faces, topo, rays = _single_vertex(1.3, 0.8, rng)
    k = _k(1.3, 0.8, 0)
    for sigma in (1.0, -1.0):
        cp = _pattern(v2, faces, topo, rays, [0.5, sigma * k * 0.5, 0.5, -sigma * k * 0.5])
        folded = fold_motion(cp, np.radians([60.0]))
        if folded.closure_error.max() < 1e-9:
            assert numerical_dof(folded.motion.vertices[0], faces, topo.edges).dof == 1
            return
    pytest.fail("no sign closed")


def test_sparse_and_dense_dof_agree_folded_and_flat():
    """Large meshes take the sparse route; both must count the same nullity."""
    from geometry_cases import random_helix

    from fabgen.geometry.strip import build_strip
    from fabgen.kinematics import dof

    cp, _ = build_strip(random_helix(2, samples=30)[0], np.radians(90), 8.0, 1)
    flat = np.column_stack([cp.vertices_2d, np.zeros(cp.n_vertices)])
    for state, expected in ((cp.vertices_3d, 1), (flat, None)):
        jac = dof.constraint_jacobian(state, cp.faces, cp.edges)
        dense, sparse = dof._dense_dof(jac.toarray()), dof._sparse_dof(jac)
        if expected is not None:
            assert dense.dof == sparse.dof == expected and sparse.exact
            assert sparse.smallest_kept == pytest.approx(dense.smallest_kept, rel=1e-3)
        else:
            # the flat sheet's extra flexes: the sparse count says "at least", and is right
            assert dense.dof > 1 and not sparse.exact and 1 < sparse.dof <= dense.dof


@pytest.mark.parametrize("seed", range(6))
def test_a_nearly_second_mechanism_is_not_counted_as_one(seed):
    """A cellular block on a curve that turns by ~1e-5 rad is nearly a second mechanism: its
    eighth smallest singular value is the turn times the fold (~1e-8), far above round-off,
    but its square is below the eigenvalue round-off of J^T J. Dense and sparse counts must
    both resolve it, and agree on it."""
    from fabgen.geometry.patterns import build_cellular
    from fabgen.kinematics import dof
    from fabgen.kinematics.dof import glued_mesh

    rng = np.random.default_rng(seed)
    n = 30
    heading = np.cumsum(rng.uniform(0.5e-5, 2e-5, n) * rng.choice([-1, 1], n))
    steps = rng.uniform(0.5, 1.5, n)[:, None] * np.column_stack(
        [np.cos(heading), np.sin(heading), np.zeros(n)]
    )
    points = np.vstack([np.zeros(3), np.cumsum(steps, axis=0)])
    built = build_cellular(points, np.radians(rng.uniform(0.5, 5.0)), 1, (1, 2), 2.0, 2.0)
    cp = built.cp
    jac = dof.constraint_jacobian(*glued_mesh(cp.vertices_3d, cp.faces, cp.glue))
    dense, sparse = dof._dense_dof(jac.toarray()), dof._sparse_dof(jac)
    assert jac.shape[1] > dof.DENSE_LIMIT  # the count in use would be the sparse one
    assert dense.dof == sparse.dof == 1 and sparse.exact
    assert 1e-10 < dense.smallest_kept < 1e-6
    assert sparse.smallest_kept == pytest.approx(dense.smallest_kept, rel=1e-6)
    # round-off: without its inverse iteration the sparse count left 1e-12 here (DOF 0 or 2)
    assert max(dense.largest_dropped, sparse.largest_dropped) < 1e-13


@pytest.mark.parametrize("seed", [1, 2, 5, 7])  # of 0..7, the helices whose values reach 1e-8
def test_the_augmented_count_resolves_what_the_gram_matrix_cannot(seed):
    """A long, thin zig-zag strip nearly flat has genuine singular values from 1e-11 up:
    below the ~1e-8 that the eigenvalues of J^T J resolve. The augmented matrix's block
    inverse iteration finds the same smallest values as the dense SVD, and exact zeros for
    the rigid motions and the one DOF."""
    from geometry_cases import random_helix
    from scipy.sparse.linalg import eigsh

    from fabgen.geometry.patterns import build_zigzag
    from fabgen.kinematics import dof

    points, _ = random_helix(seed, samples=120)
    size = float(np.ptp(points, axis=0).max())
    fold = np.radians(1.0)
    cp = build_zigzag(points, fold, 0.001 * size, 1, 0.005 * size, points).cp
    jac = dof.constraint_jacobian(cp.vertices_3d, cp.faces, cp.edges)
    assert jac.shape[1] > dof.DENSE_LIMIT
    dense = np.linalg.svd(jac.toarray(), compute_uv=False)
    dense = np.sort(np.concatenate([dense / dense[0], np.zeros(jac.shape[1] - len(dense))]))
    gram = (jac.T @ jac).tocsc()
    top = float(
        eigsh(
            gram, k=1, which="LA", return_eigenvectors=False, tol=1e-6, v0=np.ones(gram.shape[0])
        )[0]
    )
    found, settled = dof._augmented_singular_values(jac, top)
    assert settled
    assert np.all(found[:7] < 1e-15) and np.all(dense[:7] < 1e-15)
    assert found[7:12] == pytest.approx(dense[7:12], rel=1e-3)
    assert dense[7] < 1e-8  # the regime the gram matrix cannot resolve
    assert dof._sparse_dof(jac).dof == 1


def test_sparse_dof_leaves_the_blas_threads_as_they_were():
    """The count runs BLAS on one thread (same figures on any machine), then restores it."""
    from geometry_cases import random_helix
    from threadpoolctl import threadpool_info

    from fabgen.geometry.strip import build_strip
    from fabgen.kinematics import dof

    cp, _ = build_strip(random_helix(3, samples=30)[0], np.radians(90), 8.0, 1)
    jac = dof.constraint_jacobian(cp.vertices_3d, cp.faces, cp.edges)
    before = [(p["filepath"], p["num_threads"]) for p in threadpool_info()]
    assert dof._sparse_dof(jac).dof == 1
    assert [(p["filepath"], p["num_threads"]) for p in threadpool_info()] == before
