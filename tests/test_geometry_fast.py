"""The vectorised geometry is the plainly written one: the development of a sheet (its
least-squares fit, dense), bit for bit the mesh edges (integer keys) and the ribbon frames
(both ways at once)."""

from __future__ import annotations

import numpy as np
import pytest
from geometry_cases import random_spiral_bspline

from fabgen.geometry import ribbon
from fabgen.geometry.development import develop, face_local_coords
from fabgen.geometry.mesh import edges_of_faces, topology
from fabgen.geometry.patterns import build_cellular, build_tessellation


def _develop_dense(vertices, faces, root):
    """The development's fit written out: per interior edge one row for the angles and one
    for the shifts, solved by dense least squares; each vertex the mean of its faces."""
    local = face_local_coords(vertices, faces)
    topo = topology(faces, len(vertices))
    n = len(faces)
    rows, turns, corners = [], [], []
    for e in np.flatnonzero(topo.interior_edge):
        f, g = topo.left_face[e], topo.right_face[e]
        a, b = topo.edges[e]
        ia, ib = (int(np.nonzero(faces[f] == v)[0][0]) for v in (a, b))
        ja, jb = (int(np.nonzero(faces[g] == v)[0][0]) for v in (a, b))
        w, u = local[f, ib] - local[f, ia], local[g, jb] - local[g, ja]
        row = np.zeros(n)
        row[g], row[f] = 1.0, -1.0
        rows.append(row)
        turns.append(np.arctan2(w[1], w[0]) - np.arctan2(u[1], u[0]))
        corners.append((f, g, ia, ib, ja, jb))
    keep = np.arange(n) != root
    fit = np.array(rows)[:, keep]
    # the turns are known up to whole turns: unwrapped against a first, rough fit
    turns = np.array(turns)
    theta = np.zeros(n)
    for _ in range(2):
        off = np.remainder(turns - fit @ theta[keep] + np.pi, 2 * np.pi) - np.pi
        theta[keep] += np.linalg.lstsq(fit, off, rcond=None)[0]
    placed = np.empty_like(local)
    for f in range(n):
        c, s = np.cos(theta[f]), np.sin(theta[f])
        placed[f] = local[f] @ np.array([[c, s], [-s, c]])
    gaps = np.array(
        [
            (placed[f, ia] + placed[f, ib] - placed[g, ja] - placed[g, jb]) / 2
            for f, g, ia, ib, ja, jb in corners
        ]
    )
    shift = np.zeros((n, 2))
    shift[keep] = np.linalg.lstsq(fit, gaps, rcond=None)[0]
    out = np.zeros((len(vertices), 2))
    count = np.zeros(len(vertices))
    for f in range(n):
        out[faces[f]] += placed[f] + shift[f]
        count[faces[f]] += 1
    return out / count[:, None]


def _sheets():
    points = random_spiral_bspline(3, samples=30)
    yield build_tessellation(points, np.radians(90), 1, [3.0, 2.0], [2.5, 3.0]).cp
    points = random_spiral_bspline(5, samples=24)
    yield build_cellular(points, np.radians(80), -1, (2, 3), 3.0, 2.5).cp


def _sheet_meshes(cp):
    for sheet in range(cp.n_sheets):
        faces = cp.faces[cp.face_sheet == sheet]
        used = np.unique(faces)
        yield cp.vertices_3d[used], np.searchsorted(used, faces)


@pytest.mark.parametrize("which", [0, 1], ids=["tessellation", "cellular"])
def test_development_is_the_dense_least_squares_fit(which):
    """The banded solve with its refinement is the fit's plain least-squares solution."""
    for verts, local in _sheet_meshes(list(_sheets())[which]):
        for root in (0, len(local) // 2, len(local) - 1):
            want = _develop_dense(verts, local, root)
            got = develop(verts, local, root)
            assert np.abs(got - want).max() < 1e-9 * np.abs(want).max()


def test_development_does_not_depend_on_where_each_face_starts():
    """Faces listed from another corner turn their own axes by up to a half turn, so the
    turns between neighbours wrap (the tree's sums unwrap them): the same crease pattern."""
    verts, faces = next(_sheet_meshes(list(_sheets())[0]))

    def distances(flat):  # all vertex pairs: the root face's own axes turn with its start
        return np.linalg.norm(flat[:, None] - flat[None], axis=-1)

    want = distances(develop(verts, faces, 5))
    rng = np.random.default_rng(0)
    for _ in range(3):
        start = rng.integers(0, 4, len(faces))
        rolled = faces[np.arange(len(faces))[:, None], (np.arange(4) + start[:, None]) % 4]
        assert np.abs(distances(develop(verts, rolled, 5)) - want).max() < 1e-12 * want.max()


def test_development_refuses_a_mesh_in_two_pieces():
    square = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0.0]])
    verts = np.vstack([square, square + [5, 0, 0]])
    faces = np.array([[0, 1, 2, 3], [4, 5, 6, 7]])
    with pytest.raises(ValueError, match="not connected"):
        develop(verts, faces)


@pytest.mark.parametrize("seed", range(4))
def test_edges_are_those_of_unique_rows(seed):
    rng = np.random.default_rng(seed)
    faces = rng.integers(0, 30 + 40 * seed, (50 * (seed + 1), 3 + seed % 2)).astype(
        [np.int64, np.int32][seed % 2]
    )
    a, b = faces, np.roll(faces, -1, axis=1)
    pairs = np.stack([np.minimum(a, b), np.maximum(a, b)], axis=-1).reshape(-1, 2)
    want, inverse = np.unique(pairs, axis=0, return_inverse=True)
    edges, face_edges = edges_of_faces(faces)
    assert edges.dtype == want.dtype and np.array_equal(edges, want)
    assert np.array_equal(face_edges, inverse.reshape(faces.shape))


def test_frames_propagated_both_ways_at_once_are_one_way_at_a_time():
    points = random_spiral_bspline(7, samples=61)
    T = ribbon.edge_tangents(points)
    forward, backward = ribbon._vertex_maps(T)
    rng = np.random.default_rng(0)
    for seed in (1, 20, 30, 31, 59):
        n_seed = rng.normal(size=(5, 3))
        n_seed -= (n_seed @ T[seed])[:, None] * T[seed]
        n_seed /= np.linalg.norm(n_seed, axis=1)[:, None]
        want = np.empty((5, len(T), 3))
        want[:, seed] = n_seed
        for i in range(seed, len(T) - 1):
            step = want[:, i] @ forward[i]
            want[:, i + 1] = step / np.linalg.norm(step, axis=-1, keepdims=True)
        for i in range(seed, 0, -1):
            step = want[:, i] @ backward[i - 1]
            want[:, i - 1] = step / np.linalg.norm(step, axis=-1, keepdims=True)
        assert ribbon._propagate(T, seed, n_seed).tobytes() == want.tobytes()


@pytest.mark.parametrize("dtype", [np.int32, np.int64, np.intp])
def test_sorted_unique_is_numpy_unique(dtype):
    from fabgen.geometry.unique import sorted_unique

    rng = np.random.default_rng(3)
    for size in (0, 1, 2, 50, 1000, 40_000):
        for high in (3, 30, 2**30):
            x = rng.integers(-high, high, size).astype(dtype)
            shaped = x.reshape(-1, 2) if size % 2 == 0 else x
            got, want = sorted_unique(shaped), np.unique(shaped)
            assert got.dtype == want.dtype and np.array_equal(got, want)
