"""The input curve carried along by the fold: each point moves rigidly with a face next to it.

A curve given in the designed state's frame is drawn in every state of the motion (the
pictures, the report's view): each of its points goes with its carrier face
(:func:`carrier_faces`), by that face's least-squares rigid motion (:func:`carry_curve`).
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from fabgen.fabrication.panels import face_transforms
from fabgen.geometry.mesh import CreasePattern, Motion

__all__ = ["carrier_faces", "carry_curve", "curve_in_states"]


def _vertex_faces(faces: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Faces around each vertex: ``(4f,)`` face ids grouped by vertex, ascending within a
    vertex, with each vertex's ``start`` and ``count`` ``(n,)`` in that array."""
    flat = faces.ravel()
    order = np.argsort(flat, kind="stable")  # by vertex, then by face id
    count = np.bincount(flat, minlength=n)
    start = np.concatenate([[0], np.cumsum(count)[:-1]])
    return order // faces.shape[1], start, count


def _nearest_vertex(design: np.ndarray, candidates: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Id ``(k,)`` of the nearest of the ``candidates`` vertices to each point; of
    coincident vertices (glued sheets), the lowest id."""
    pts = design[candidates]
    _, first, inverse = np.unique(pts, axis=0, return_index=True, return_inverse=True)
    _, hit = cKDTree(pts).query(points)
    return candidates[first[inverse.ravel()[hit]]]


def carrier_faces(design: np.ndarray, faces: np.ndarray, points: np.ndarray) -> np.ndarray:
    """The face each point moves with, ``(k,) int``.

    Of the faces around the point's nearest vertex, the one whose centroid is nearest (the
    lowest id on a tie), so a point on a crease goes with a face of that crease.

    Args:
        design: ``(n, 3) float, mm``: vertex positions the points are given with.
        faces: ``(f, 4) int``, at least one.
        points: ``(k, 3) float, mm``.
    """
    faces = np.asarray(faces, dtype=int)
    around, start, count = _vertex_faces(faces, len(design))
    nearest = _nearest_vertex(design, np.flatnonzero(count), points)
    slot = np.arange(count.max())
    valid = slot < count[nearest][:, None]  # (k, most faces at a vertex)
    cand = around[np.where(valid, start[nearest][:, None] + slot, 0)]
    centroid = design[faces].mean(axis=1)
    d = np.linalg.norm(points[:, None] - centroid[cand], axis=-1)
    pick = np.argmin(np.where(valid, d, np.inf), axis=1)  # the first: the lowest face id
    return cand[np.arange(len(points)), pick]


def carry_curve(
    design: np.ndarray,
    faces: np.ndarray,
    states: np.ndarray,
    curve: np.ndarray,
    flat: np.ndarray | None = None,
) -> np.ndarray:
    """A curve carried along by the fold: ``(s, k, 3) float, mm``.

    Each point moves rigidly with its carrier face (``carrier_faces``), by that face's
    least-squares rigid motion (Kabsch) from ``design`` to each state; so a curve that runs
    along a crease stays on that crease in every state and coincides with the input in the
    designed state (exactly, in a state equal to ``design``). Time and memory grow as
    ``k log n + s (k + faces used)``.

    Args:
        design: ``(n, 3) float, mm``: vertex positions the curve is given with.
        faces: ``(f, 4) int``.
        states: ``(s, n, 3) float, mm``: vertex positions of each state.
        curve: ``(k, 3) float, mm``.
        flat: ``(n, 2) float, mm``: the crease pattern, if known: the motions are then
            :func:`~fabgen.fabrication.panels.face_transforms`' closed form through it
            (design to pattern to state; the same rigid motions up to round-off, ten times
            faster than an SVD per face and state).
    """
    curve = np.asarray(curve, dtype=float).reshape(-1, 3)
    design = np.asarray(design, dtype=float)
    faces = np.asarray(faces, dtype=int).reshape(-1, 4)
    states = np.asarray(states, dtype=float)
    if len(faces) == 0 or len(curve) == 0:
        return np.broadcast_to(curve, (len(states), *curve.shape)).copy()
    carrier = carrier_faces(design, faces, curve)
    used, which = np.unique(carrier, return_inverse=True)
    if flat is None:
        rot, cs, shift = _kabsch(design[faces[used]], states[:, faces[used]])
        rel = curve - cs[which]  # about each face's centroid, to its centroid in each state
    else:
        flat = np.asarray(flat, dtype=float)[:, :2]
        r0, t0 = face_transforms(flat, faces[used], design[None])
        rot, shift = face_transforms(flat, faces[used], states)
        rel = np.einsum("kji,kj->ki", r0[0][which], curve - t0[0][which])  # in the pattern
    out = np.empty((len(states), len(curve), 3))
    step = max(1, (1 << 16) // len(curve))  # states at a time: no (s, k, 3, 3) gather
    for a in range(0, len(states), step):
        r = rot[a : a + step][:, which]
        out[a : a + step] = np.einsum("skij,kj->ski", r, rel) + shift[a : a + step][:, which]
    # a state that is the design itself gives the curve as given, not a round-off copy
    out[(states == design).all(axis=(1, 2))] = curve
    return out


def _kabsch(src: np.ndarray, dst: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Rotations ``(s, u, 3, 3)`` and centroids ``(u, 3)``, ``(s, u, 3)`` with ``dst - cd ~
    R @ (src - cs)``: the least-squares rigid motion of each face's corners ``src (u, 4,
    3)`` to ``dst (s, u, 4, 3)``."""
    cs = src.mean(axis=1)
    cd = dst.mean(axis=2)
    cov = np.einsum("uki,sukj->suij", src - cs[:, None], dst - cd[:, :, None])
    u_, _, vt = np.linalg.svd(cov)
    det = np.linalg.det(np.swapaxes(vt, -1, -2) @ np.swapaxes(u_, -1, -2))
    fix = np.ones(u_.shape[:-1])
    fix[..., -1] = np.sign(det)
    rot = np.swapaxes(vt, -1, -2) @ (fix[..., :, None] * np.swapaxes(u_, -1, -2))
    return rot, cs, cd


def curve_in_states(cp: CreasePattern, motion: Motion, curve: np.ndarray) -> np.ndarray:
    """The curve carried along by the fold: ``(s, k, 3) float, mm``.

    ``curve`` is given in the frame of the designed state (``cp.vertices_3d``); each point
    moves rigidly with a face next to it (``carry_curve``).
    """
    return carry_curve(cp.vertices_3d, cp.faces, motion.vertices, curve, cp.vertices_2d)
