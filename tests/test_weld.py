"""Vertices merged across glue pairs: one merge whatever the order of the pairs."""

from __future__ import annotations

import numpy as np
import pytest

from fabgen.geometry.curves import helix_points
from fabgen.geometry.patterns import build_cellular
from fabgen.geometry.weld import glued_vertices
from fabgen.kinematics.dof import glued_mesh, numerical_dof


def _components(n: int, pairs: np.ndarray) -> np.ndarray:
    """Reference: the smallest id reachable from every vertex (search on the glue graph)."""
    near: list[set[int]] = [set() for _ in range(n)]
    for a, b in pairs:
        near[a].add(b)
        near[b].add(a)
    out = np.arange(n)
    for v in range(n):
        seen, todo = {v}, [v]
        while todo:
            for w in near[todo.pop()] - seen:
                seen.add(w)
                todo.append(w)
        out[v] = min(seen)
    return out


@pytest.mark.parametrize(
    "glue",
    [[[0, 1], [1, 2]], [[1, 2], [0, 1]], [[2, 1], [1, 0]], [[2, 0], [1, 2]], [[1, 2], [2, 0]]],
)
def test_a_chain_of_glue_merges_all_its_vertices(glue):
    np.testing.assert_array_equal(glued_vertices(4, np.array(glue)), [0, 0, 0, 3])


def test_a_vertex_glued_to_two_others_merges_all_three():
    # pairs (0, 5), (3, 5): 5 is one point with 0 and with 3, so all three are one
    np.testing.assert_array_equal(glued_vertices(6, np.array([[0, 5], [3, 5]])), [0, 1, 2, 0, 4, 0])


def test_no_glue_leaves_every_vertex_its_own():
    np.testing.assert_array_equal(glued_vertices(3, np.zeros((0, 2), int)), [0, 1, 2])
    assert len(glued_vertices(0, np.zeros((0, 2), int))) == 0


@pytest.mark.parametrize("seed", range(5))
def test_the_merge_is_the_same_for_every_order_of_the_pairs(seed):
    rng = np.random.default_rng(seed)
    n = 60
    pairs = rng.integers(0, n, size=(45, 2))
    want = _components(n, pairs)
    for order in (pairs, pairs[::-1], pairs[:, ::-1], pairs[rng.permutation(len(pairs))]):
        np.testing.assert_array_equal(glued_vertices(n, order), want)


def test_glued_mesh_and_its_dof_do_not_depend_on_the_order_of_the_glue():
    points = helix_points(60.0, 100.0, 0.3, 8)
    cp = build_cellular(points, np.radians(60.0), 1, (1, 2), 20.0, 20.0).cp
    glue = np.asarray(cp.glue).reshape(-1, 2)
    assert len(glue)
    rng = np.random.default_rng(0)
    first = glued_mesh(cp.vertices_3d, cp.faces, glue)
    dof = numerical_dof(*first).dof
    assert dof == 1
    for order in (glue[::-1], glue[:, ::-1], glue[rng.permutation(len(glue))]):
        again = glued_mesh(cp.vertices_3d, cp.faces, order)
        for a, b in zip(first, again, strict=True):
            np.testing.assert_array_equal(a, b)
        assert numerical_dof(*again).dof == dof
    canon = glued_vertices(cp.n_vertices, glue)
    np.testing.assert_array_equal(first[0], cp.vertices_3d[np.unique(canon)])
