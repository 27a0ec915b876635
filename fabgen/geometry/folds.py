"""Fold angles measured from vertex positions, and the mountain/valley assignment.

The conventions are docs/geometry.md §1.2.
"""

from __future__ import annotations

import numpy as np

from fabgen.geometry.mesh import Topology, cross3, face_normals

__all__ = ["FLAT_TOL", "assignment_from_angles", "signed_fold_angles"]

FLAT_TOL = 1e-10  # rad: an interior edge folded less than this is flat (`F`)
_STATE_BLOCK = 4  # states measured at once


def signed_fold_angles(vertices: np.ndarray, faces: np.ndarray, topo: Topology) -> np.ndarray:
    """Signed fold angle of every edge, valley positive, as FOLD defines it.

    An edge is a valley when the faces' fronts (the side their vertex order is
    counter-clockwise about) turn towards each other.

    Args:
        vertices: ``(..., n, 3) float``: one or several states.
        faces: ``(f, 4) int``.
        topo: the mesh's topology.

    Returns:
        ``(..., e) float, rad`` in ``(-pi, pi]``; 0 on border edges.
    """
    states = vertices.reshape(-1, *vertices.shape[-2:])
    if len(states) > _STATE_BLOCK:  # a few states at a time: temporaries stay in cache
        out = np.concatenate(
            [
                signed_fold_angles(states[k : k + _STATE_BLOCK], faces, topo)
                for k in range(0, len(states), _STATE_BLOCK)
            ]
        )
        return out.reshape(*vertices.shape[:-2], -1)
    n = face_normals(vertices, faces)
    inner = topo.interior_edge
    n1 = n[..., topo.left_face[inner], :]
    n2 = n[..., topo.right_face[inner], :]
    a, b = topo.edges[inner, 0], topo.edges[inner, 1]
    e = vertices[..., b, :] - vertices[..., a, :]
    e /= np.linalg.norm(e, axis=-1, keepdims=True)
    sin = -np.einsum("...i,...i->...", cross3(n1, n2), e)
    cos = np.einsum("...i,...i->...", n1, n2)
    out = np.zeros(vertices.shape[:-2] + (len(topo.edges),))
    out[..., inner] = np.arctan2(sin, cos)
    return out


def assignment_from_angles(angles: np.ndarray, interior: np.ndarray) -> np.ndarray:
    """FOLD ``edges_assignment`` (``B``, ``M``, ``V``, ``F``) from signed fold angles."""
    out = np.where(angles > FLAT_TOL, "V", np.where(angles < -FLAT_TOL, "M", "F"))
    return np.where(interior, out, "B")
