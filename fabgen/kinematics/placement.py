"""Rigid placements of the faces of a folded mesh: a spanning tree of faces, each face its
parent's placement turned about their shared crease (docs/geometry.md §6.2).

The products of 3 x 3 matrices go through BLAS, whose kernels (chosen by the operands'
shapes and memory layout) fix the last bits of every coordinate; the FOLD file writes all
of them. So the operands keep the layout they always had, and where one operand is shared
by all states the product is one BLAS call for them all (the same sums, as tests check).
"""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np

from fabgen.geometry.mesh import CreasePattern, Topology, face_tree

__all__ = ["place_faces", "placements", "rigid_fit"]


def rigid_fit(src: np.ndarray, dst: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Rotation ``R`` and translation ``t`` with ``R @ src + t ~ dst`` (Kabsch), no reflection.

    Args:
        src, dst: ``(k, 3) float`` corresponding points.
    """
    cs, cd = src.mean(axis=0), dst.mean(axis=0)
    u, _, vt = np.linalg.svd((src - cs).T @ (dst - cd))
    fix = np.diag([1.0, 1.0, np.sign(np.linalg.det(vt.T @ u.T))])
    rot = vt.T @ fix @ u.T
    return rot, cd - rot @ cs


def _cross_matrices(axis: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``K`` (the cross product with each unit axis) and ``K @ K``, each ``(m, 1, 3, 3)``."""
    x, y, z = axis[:, 0], axis[:, 1], axis[:, 2]
    zero = np.zeros_like(x)
    k = np.stack([zero, -z, y, z, zero, -x, -y, x, zero], axis=-1).reshape(-1, 1, 3, 3)
    return k, k @ k


def _rodrigues(k: np.ndarray, kk: np.ndarray, sin: np.ndarray, versin: np.ndarray) -> np.ndarray:
    """``I + sin K + (1 - cos) K^2``: ``(m, s, 3, 3)`` from ``(m, 1, 3, 3)`` and ``(m, s)``."""
    return np.eye(3) + sin[..., None, None] * k + versin[..., None, None] * kk


def placements(
    cp: CreasePattern, topo: Topology, fold: np.ndarray, root: int, levels: list | None = None
) -> Iterator[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """Rigid placements of the faces one depth of the spanning tree at a time, root first.

    Each child face is its parent's placement composed with the rotation about their shared
    crease (in crease-pattern coordinates) by minus the signed fold angle, taken about the
    direction in which the parent runs along that edge: that is what makes valleys positive.
    Only one level is held at a time (a child's parent is always in the level before).

    Args:
        cp, topo: the crease pattern and its topology.
        fold: ``(s, e) float, rad``: signed fold angle of every edge in each state.
        root: face kept at its designed position.
        levels: :func:`face_tree` of ``root``, where the caller has it.

    Yields:
        Per level the faces ``(m,) int``, ``R`` ``(m, s, 3, 3)`` and ``t`` ``(m, s, 3)``:
        ``x = R @ x_cp + t`` for each face and state.
    """
    s = len(fold)
    flat = np.column_stack([cp.vertices_2d, np.zeros(cp.n_vertices)])
    r0, t0 = rigid_fit(flat[cp.faces[root]], cp.vertices_3d[cp.faces[root]])
    rot, tr = np.empty((1, s, 3, 3)), np.empty((1, s, 3))
    rot[0], tr[0] = r0, t0  # real copies: the layout of the operands picks the BLAS kernel
    yield np.array([root]), rot, tr
    levels = face_tree(topo, cp.n_faces, root) if levels is None else levels
    if not levels:
        return
    # what does not depend on the parent's placement, for every tree edge at once (the same
    # operations, element by element, as level by level)
    parent, child, e = (np.concatenate(x) for x in zip(*levels, strict=True))
    bounds = np.cumsum([0] + [len(c) for _, c, _ in levels])
    a, b = topo.edges[e, 0], topo.edges[e, 1]
    swap = topo.right_face[e] == parent
    a, b = np.where(swap, b, a), np.where(swap, a, b)
    axis = flat[b] - flat[a]
    axis /= np.linalg.norm(axis, axis=1)[:, None]
    k, kk = _cross_matrices(axis)
    pin = flat[a][:, :, None]  # (f - 1, 3, 1): a point of each crease
    at = np.zeros(cp.n_faces, dtype=int)  # each face's place in its level
    for lo, hi in zip(bounds[:-1], bounds[1:], strict=True):
        angle = -fold[:, e[lo:hi]].T  # (m, s): level by level, no (f, s) arrays
        r_e = _rodrigues(k[lo:hi], kk[lo:hi], np.sin(angle), 1 - np.cos(angle))
        up = at[parent[lo:hi]]
        up_rot, up_tr = rot[up], tr[up]
        rot = up_rot @ r_e
        # one matrix-vector product per crease for all states: the same sums as one per state
        turned = (r_e.reshape(hi - lo, 3 * s, 3) @ pin[lo:hi]).reshape(hi - lo, s, 3)
        pivot = pin[lo:hi, None, :, 0] - turned
        tr = (up_rot @ pivot[..., None])[..., 0] + up_tr
        at[child[lo:hi]] = np.arange(hi - lo)
        yield child[lo:hi], rot, tr


def place_faces(
    cp: CreasePattern, topo: Topology, fold: np.ndarray, root: int
) -> tuple[np.ndarray, np.ndarray]:
    """Rigid placement of every face for given fold angles, root face at its designed place
    (see :func:`placements`; all faces of one depth of the spanning tree placed at once).

    Args:
        cp: the crease pattern.
        topo: its topology.
        fold: ``(s, e) float, rad``: signed fold angle of every edge in each state.
        root: face kept at its designed position.

    Returns:
        ``R`` ``(f, s, 3, 3)`` and ``t`` ``(f, s, 3)``: ``x = R @ x_cp + t`` for each face.
    """
    rot = np.empty((cp.n_faces, len(fold), 3, 3))
    tr = np.empty((cp.n_faces, len(fold), 3))
    for faces, r, t in placements(cp, topo, fold, root):
        rot[faces], tr[faces] = r, t
    return rot, tr
