"""Neighbours among the panels and the hinge rule for those across a crease.

Hinge neighbours (faces sharing an interior edge) are judged by their fold angle alone
(:data:`HINGE_TOL`, :func:`hinge_fold_angles`); touching pairs (faces sharing a vertex,
glue pairs merged by :func:`fabgen.geometry.weld.glued_vertices`) by volume like any other
pair but left out of the clearance. Pairs are keyed ``a f + b`` for binary search.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fabgen.geometry.mesh import CreasePattern, topology
from fabgen.geometry.unique import sorted_unique
from fabgen.geometry.weld import glued_vertices

__all__ = ["HINGE_TOL", "PanelPairs", "hinge_fold_angles", "panel_pairs"]

#: rad: slack of the hinge rule (a crease may reach its trim angle up to this).
HINGE_TOL = 1e-9


@dataclass(frozen=True)
class PanelPairs:
    """Which panels are neighbours.

    Attributes:
        hinge: ``(h, 2) int``: faces sharing an interior edge, ``a < b``.
        hinge_edge: ``(h,) int``: that edge (an id of ``topology(cp.faces, n).edges``).
        touching: ``(k, 2) int``, sorted: faces sharing a vertex (ids merged through
            ``cp.glue``) that are not hinge pairs.
    """

    hinge: np.ndarray
    hinge_edge: np.ndarray
    touching: np.ndarray


def panel_pairs(cp: CreasePattern) -> PanelPairs:
    """Hinge neighbours (shared interior edge) and touching pairs (shared vertex) of a pattern."""
    topo = topology(cp.faces, cp.n_vertices)
    inner = np.flatnonzero(topo.interior_edge)
    a, b = topo.left_face[inner], topo.right_face[inner]
    hinge = np.stack([np.minimum(a, b), np.maximum(a, b)], axis=1)
    canon = glued_vertices(cp.n_vertices, cp.glue)
    fv = canon[cp.faces]  # (f, 4)
    f_ids = np.repeat(np.arange(len(cp.faces)), fv.shape[1])
    v_ids = fv.ravel()
    order = np.lexsort((f_ids, v_ids))
    v_sorted, f_sorted = v_ids[order], f_ids[order]
    starts = np.flatnonzero(np.r_[True, v_sorted[1:] != v_sorted[:-1]])
    ends = np.r_[starts[1:], len(v_sorted)]
    # each entry meets the later entries of its vertex's group (faces ascending in it)
    end = np.repeat(ends, ends - starts)
    n = end - np.arange(len(v_sorted)) - 1
    i = np.repeat(np.arange(len(v_sorted)), n)
    j = i + 1 + (np.arange(n.sum()) - np.repeat(np.cumsum(n) - n, n))
    a, b = f_sorted[i], f_sorted[j]
    keys = sorted_unique(a[a < b].astype(np.int64) * len(cp.faces) + b[a < b])
    touching = np.stack(np.divmod(keys, len(cp.faces)), axis=1).astype(int)
    if len(touching) and len(hinge):
        key_t = touching[:, 0] * len(cp.faces) + touching[:, 1]
        key_h = hinge[:, 0] * len(cp.faces) + hinge[:, 1]
        touching = touching[~np.isin(key_t, key_h)]
    return PanelPairs(hinge, inner, touching)


def hinge_fold_angles(cp: CreasePattern, rot: np.ndarray) -> np.ndarray:
    """Signed fold angle of every interior edge from the panels' rotations (valley positive).

    Same convention as :func:`fabgen.geometry.folds.signed_fold_angles`.

    Args:
        rot: ``(s, f, 3, 3)`` rotations of :func:`face_transforms`.

    Returns:
        ``(s, e) float, rad`` in ``(-pi, pi]``; 0 on border edges.
    """
    topo = topology(cp.faces, cp.n_vertices)
    inner = topo.interior_edge
    n1 = rot[:, topo.left_face[inner]][..., 2]
    n2 = rot[:, topo.right_face[inner]][..., 2]
    a, b = topo.edges[inner, 0], topo.edges[inner, 1]
    d2 = np.concatenate([cp.vertices_2d[b] - cp.vertices_2d[a], np.zeros((inner.sum(), 1))], 1)
    e = np.einsum("sfij,fj->sfi", rot[:, topo.left_face[inner]], d2)
    e /= np.linalg.norm(e, axis=-1, keepdims=True)
    sin = -np.einsum("...i,...i->...", np.cross(n1, n2), e)
    cos = np.einsum("...i,...i->...", n1, n2)
    out = np.zeros((rot.shape[0], len(topo.edges)))
    out[:, inner] = np.arctan2(sin, cos)
    return out


def _pair_keys(pairs: np.ndarray, f: int) -> np.ndarray:
    return pairs[:, 0].astype(np.int64) * f + pairs[:, 1]


def _contains(sorted_keys: np.ndarray, keys: np.ndarray) -> np.ndarray:
    """``(k,) bool``: which ``keys`` are in ``sorted_keys`` (binary search)."""
    if len(sorted_keys) == 0:
        return np.zeros(len(keys), dtype=bool)
    at = np.minimum(np.searchsorted(sorted_keys, keys), len(sorted_keys) - 1)
    return sorted_keys[at] == keys


def _find(sorted_keys: np.ndarray, keys: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(k,) bool`` which ``keys`` are in ``sorted_keys``, and ``(k,) int`` where (an index
    of ``sorted_keys``, valid where found; binary search)."""
    if len(sorted_keys) == 0:
        return np.zeros(len(keys), dtype=bool), np.zeros(len(keys), dtype=np.intp)
    at = np.minimum(np.searchsorted(sorted_keys, keys), len(sorted_keys) - 1)
    return sorted_keys[at] == keys, at
