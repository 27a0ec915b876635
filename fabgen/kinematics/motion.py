"""The one-DOF motion of a flat-foldable quad mesh, from fold angles to vertex positions.

The fold law and the placement of faces: docs/geometry.md §6.1, §6.2 and §6.4.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fabgen.geometry.mesh import CreasePattern, Motion, Topology, face_tree, topology
from fabgen.kinematics.degree4 import fold_coefficients, vertex_stars
from fabgen.kinematics.placement import place_faces, placements, rigid_fit

__all__ = [
    "FoldedStates",
    "assemble",
    "fold_motion",
    "motion_coefficients",
    "place_faces",
    "rigid_fit",
]


@dataclass(frozen=True)
class FoldedStates:
    """A motion with the loop-closure residual of each state.

    Attributes:
        motion: the states.
        closure_error: ``(s,) float, mm``: the largest distance between the positions that
            two faces sharing a vertex give it (0 for an exact mechanism).
        glue_gap: ``(s,) float, mm``: the largest distance between glued vertices (0 for a
            single sheet).
    """

    motion: Motion
    closure_error: np.ndarray
    glue_gap: np.ndarray | None = None

    def __post_init__(self) -> None:
        if self.glue_gap is None:
            object.__setattr__(self, "glue_gap", np.zeros(len(self.closure_error)))


def motion_coefficients(cp: CreasePattern, topo: Topology) -> np.ndarray:
    """``c_e`` with ``tan(rho_e / 2) = c_e tan(rho_driver / 2)``, from the crease pattern."""
    stars = vertex_stars(cp.vertices_2d, topo)
    return fold_coefficients(stars, cp.fold_angle, cp.driver_edge, len(topo.edges))


def _vertex_slots(faces: np.ndarray, n_vertices: int) -> tuple[np.ndarray, np.ndarray]:
    """Each vertex's corner slots (``f * k + i`` for corner ``i`` of face ``f``) in
    increasing order, and their weights in its mean.

    Returns:
        ``slot`` ``(d, n) int`` (``d`` the largest number of faces at a vertex; a vertex
        with fewer repeats its first slot) and ``weight`` ``(d, n) float`` (``1 / count``,
        0 on the repeats).
    """
    order = np.argsort(faces.ravel(), kind="stable")  # by vertex, then slot
    count = np.bincount(faces.ravel(), minlength=n_vertices)
    start = np.minimum(np.concatenate([[0], np.cumsum(count)[:-1]]), max(faces.size - 1, 0))
    depth = np.arange(max(int(count.max(initial=0)), 1))[:, None]
    has = depth < count
    slot = order[np.where(has, start + depth, start)] if order.size else has.astype(int)
    return slot, np.where(has, 1.0 / np.maximum(count, 1), 0.0)


#: Faces whose placed corners are held at once (a ring, 4.6 kB per quad and 48 states):
#: the corners of a face are needed only until each of its vertices has all its faces.
RING_FACES = 1024


@dataclass(frozen=True)
class _Schedule:
    """When the vertices are averaged while the tree places the faces.

    Attributes:
        ring: faces in the ring; face ``p`` of the tree order sits at ``p % ring``.
        place: ``(f,) int``: each face's ring place.
        flush: ``(levels,) bool``: the levels after which vertices are averaged.
        batches: per flush, the vertices averaged, ``(m,) int``.
    """

    ring: int
    place: np.ndarray
    flush: np.ndarray
    batches: list[np.ndarray]


def _schedule(faces: np.ndarray, levels: list, root: int, slot: np.ndarray) -> _Schedule:
    """The ring and the flushes: a vertex is averaged at the first flush after the level
    that places its last face, and no face leaves the ring before its vertices are averaged.
    """
    n_faces, k = faces.shape
    order = np.concatenate([[root]] + [c for _, c, _ in levels])  # faces in tree order
    size = np.array([1] + [len(c) for _, c, _ in levels])
    first = np.concatenate([[0], np.cumsum(size)])  # (levels + 1,) first tree place of each
    tree_at = np.empty(n_faces, dtype=int)
    tree_at[order] = np.arange(n_faces)
    level = np.repeat(np.arange(len(size)), size)[tree_at]  # (f,)
    done = level[slot // k].max(axis=0)  # (n,) the level that places a vertex's last face
    need = done[faces].max(axis=1)  # (f,) the last level that needs a face's corners
    oldest = np.full(len(size), n_faces)  # per level, the oldest face it still needs
    np.minimum.at(oldest, need, tree_at)
    # a level's faces and all since the oldest it needs must fit, or the ring cannot work
    ring = min(n_faces, max(RING_FACES, int((first[1:] - oldest).max())))
    flush = np.zeros(len(size), dtype=bool)
    low = n_faces
    for lv in range(len(size)):  # one step per tree level: a few hundred at most
        low = min(low, oldest[lv])
        last = lv + 1 == len(size)
        if last or first[lv + 2] - min(low, oldest[lv + 1]) > ring:
            flush[lv], low = True, n_faces
    batch_of = np.cumsum(flush[::-1])[::-1][done]  # flushes left from a vertex's level
    by_batch = np.argsort(-batch_of, kind="stable")
    cut = np.searchsorted(-batch_of[by_batch], -np.arange(flush.sum(), 0, -1), side="right")
    return _Schedule(ring, tree_at % ring, flush, np.split(by_batch, cut[:-1]))


def _average(
    ring: np.ndarray, where: np.ndarray, weight: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """The mean of a batch of vertices and the largest disagreement of their faces.

    Args:
        ring: ``(r * k, s, 3)`` placed corners.
        where: ``(d, m) int``: ring slots of the vertices' corners, in the order of their
            slots in the mesh.
        weight: ``(d, m)`` their weights.

    Returns:
        ``(m, s, 3)`` positions and ``(s,)`` mm^2, the largest squared distance from a
        vertex's first corner to another (the sum ``np.linalg.norm`` takes the root of).
    """
    first = ring[where[0]]
    # a sparse product sums the mean as 0 + w c_1 + w c_2 ...: so here, bit for bit
    mean = np.zeros_like(first)
    gap = np.zeros(ring.shape[1])
    for j in range(len(where)):
        here = first if j == 0 else ring[where[j]]
        mean += weight[j, :, None, None] * here
        if j and len(here):
            off = here - first
            off *= off
            # (x^2 + y^2) + z^2, the order of np.linalg.norm's sum, a fifth of its time
            square = off[..., 0] + off[..., 1]
            square += off[..., 2]
            gap = np.maximum(gap, square.max(axis=0))
    return mean, gap


def assemble(cp: CreasePattern, topo: Topology, fold: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Vertex positions for given fold angles, and how far the faces disagree on them.

    The faces are placed one tree level at a time; their corners wait in a ring of
    :data:`RING_FACES` faces until their vertices are averaged, so no array of every face
    in every state is ever held.

    Args:
        fold: ``(s, e) float, rad``: signed fold angle of every edge in each state.

    Returns:
        ``(s, n, 3)`` positions (each vertex at the mean of what its faces give it, so the
        faces share what round-off leaves between them instead of the last faces of the
        tree taking all of it) and the closure residual ``(s,) float, mm``: the largest
        distance between the positions that a vertex's first face and any other face give it
        (0 exactly when the fold angles close every loop).
    """
    root = int(topo.left_face[cp.driver_edge])
    levels = face_tree(topo, cp.n_faces, root)
    slot, weight = _vertex_slots(cp.faces, cp.n_vertices)
    plan = _schedule(cp.faces, levels, root, slot)
    n_faces, k = cp.faces.shape
    s = len(fold)
    where = plan.place[slot // k] * k + slot % k  # (d, n): each corner's ring slot
    ring = np.empty((plan.ring, k, s, 3))
    flat = np.column_stack([cp.vertices_2d, np.zeros(cp.n_vertices)])
    verts = np.empty((s, cp.n_vertices, 3))
    gap = np.zeros(s)
    batches = iter(plan.batches)
    for lv, (faces, rot, tr) in enumerate(placements(cp, topo, fold, root, levels)):
        # one (3 s, 3) @ (3, k) product per face: the sums (BLAS) of one per face and state
        m = len(faces)
        placed = rot.reshape(m, 3 * s, 3) @ flat[cp.faces[faces]].transpose(0, 2, 1)
        placed = placed.reshape(m, s, 3, k).transpose(0, 3, 1, 2)
        at = plan.place[faces[0]]  # a level sits in consecutive places, unless it wraps
        if at + m <= plan.ring:
            np.add(placed, tr[:, None], out=ring[at : at + m])
        else:
            ring[plan.place[faces]] = placed + tr[:, None]
        if plan.flush[lv]:
            ids = next(batches)
            mean, off = _average(ring.reshape(-1, s, 3), where[:, ids], weight[:, ids])
            verts[:, ids] = mean.transpose(1, 0, 2)
            gap = np.maximum(gap, off)
    return verts, np.sqrt(gap)  # the root of the largest: the largest root, exactly


def fold_motion(cp: CreasePattern, driver_angles: np.ndarray) -> FoldedStates:
    """Folded states of the mesh for driver-crease fold angles, in closed form.

    Args:
        cp: a one-sheet crease pattern of flat-foldable degree-4 interior vertices (see
            :func:`fabgen.kinematics.assembly.fold_structure` for glued sheets).
        driver_angles: ``(s,) float, rad``: signed fold angles of ``cp.driver_edge``, in
            ``(-pi, pi)``.

    Returns:
        The states, with vertex positions from a spanning tree of faces, and the closure
        residual measured over every face corner.
    """
    topo = topology(cp.faces, cp.n_vertices)
    coeff = motion_coefficients(cp, topo)
    driver_angles = np.asarray(driver_angles, dtype=float)
    fold = np.tan(driver_angles / 2)[:, None] * coeff[None, :]
    np.arctan(fold, out=fold)  # in place: one (s, e) array, the same values
    fold *= 2
    verts, closure = assemble(cp, topo, fold)
    motion = Motion(driver_angle=driver_angles, vertices=verts, fold_angle=fold)
    return FoldedStates(motion=motion, closure_error=closure)
