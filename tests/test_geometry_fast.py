"""The vectorised geometry is the face-by-face one, bit for bit: the development of a sheet
(one tree level at a time), the mesh edges (integer keys), the ribbon frames (both ways at
once)."""

from __future__ import annotations

from collections import deque

import numpy as np
import pytest
from geometry_cases import random_spiral_bspline

from fabgen.geometry import ribbon
from fabgen.geometry.development import develop, face_local_coords
from fabgen.geometry.mesh import edges_of_faces, topology
from fabgen.geometry.patterns import build_cellular, build_tessellation


def _develop_face_by_face(vertices, faces, root):
    """The development as a first-in first-out walk, one face at a time."""
    local = face_local_coords(vertices, faces)
    topo = topology(faces, len(vertices))
    rot, shift = np.zeros((len(faces), 2, 2)), np.zeros((len(faces), 2))
    placed = np.zeros(len(faces), dtype=bool)
    rot[root], placed[root] = np.eye(2), True
    order, queue = [root], deque([root])
    while queue:
        f = queue.popleft()
        for e in topo.face_edges[f]:
            g = topo.left_face[e] if topo.right_face[e] == f else topo.right_face[e]
            if g < 0 or placed[g]:
                continue
            a, b = topo.edges[e]
            ia, ib = (int(np.nonzero(faces[f] == v)[0][0]) for v in (a, b))
            ja, jb = (int(np.nonzero(faces[g] == v)[0][0]) for v in (a, b))
            u = local[g, jb] - local[g, ja]
            w = local[f, ib] - local[f, ia]
            ang = np.arctan2(w[1], w[0]) - np.arctan2(u[1], u[0])
            c, s = np.cos(ang), np.sin(ang)
            r = np.array([[c, -s], [s, c]])
            t = local[f, ia] - r @ local[g, ja]
            rot[g], shift[g] = rot[f] @ r, rot[f] @ t + shift[f]
            placed[g] = True
            order.append(g)
            queue.append(g)
    out = np.full((len(vertices), 2), np.nan)
    for f in reversed(order):
        out[faces[f]] = local[f] @ rot[f].T + shift[f]
    return out


def _sheets():
    points = random_spiral_bspline(3, samples=30)
    yield build_tessellation(points, np.radians(90), 1, [3.0, 2.0], [2.5, 3.0]).cp
    points = random_spiral_bspline(5, samples=24)
    yield build_cellular(points, np.radians(80), -1, (2, 3), 3.0, 2.5).cp


@pytest.mark.parametrize("which", [0, 1], ids=["tessellation", "cellular"])
def test_development_is_the_face_by_face_walk_bit_for_bit(which):
    cp = list(_sheets())[which]
    for sheet in range(cp.n_sheets):
        faces = cp.faces[cp.face_sheet == sheet]
        used = np.unique(faces)
        local = np.searchsorted(used, faces)
        verts = cp.vertices_3d[used]
        for root in (0, len(local) // 2, len(local) - 1):
            want = _develop_face_by_face(verts, local, root)
            assert develop(verts, local, root).tobytes() == want.tobytes()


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
