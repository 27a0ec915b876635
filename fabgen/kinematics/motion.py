"""The one-DOF motion of a flat-foldable quad mesh, from fold angles to vertex positions.

The fold law and the placement of faces: docs/geometry.md §6.1, §6.2 and §6.4.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fabgen.geometry.mesh import CreasePattern, Motion, Topology, topology
from fabgen.kinematics.degree4 import fold_coefficients, vertex_stars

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


def _axis_rotations(axis: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """Rotations ``(m, s, 3, 3)`` about ``m`` unit axes ``(m, 3)`` by angles ``(m, s)``
    (Rodrigues)."""
    x, y, z = axis[:, 0], axis[:, 1], axis[:, 2]
    zero = np.zeros_like(x)
    k = np.stack([zero, -z, y, z, zero, -x, -y, x, zero], axis=-1).reshape(-1, 1, 3, 3)
    s, c = np.sin(angle)[..., None, None], np.cos(angle)[..., None, None]
    return np.eye(3) + s * k + (1 - c) * (k @ k)


def _face_tree(topo: Topology, n_faces: int, root: int) -> list[tuple[np.ndarray, ...]]:
    """Breadth-first spanning tree of the faces, one level (tree depth) at a time.

    Returns:
        Per level ``(parent, child, shared edge)``, each ``(m,) int``; within a level the
        faces come in the order a first-in first-out search meets them.
    """
    side = topo.face_edges
    other = np.where(
        topo.right_face[side] == np.arange(n_faces)[:, None],
        topo.left_face[side],
        topo.right_face[side],
    )  # (f, k): the face across each side, or -1
    seen = np.zeros(n_faces, dtype=bool)
    seen[root] = True
    levels, front = [], np.array([root])
    while len(front):
        nbr, edge = other[front].ravel(), side[front].ravel()
        par = np.repeat(front, side.shape[1])
        ok = nbr >= 0
        ok[ok] = ~seen[nbr[ok]]
        nbr, edge, par = nbr[ok], edge[ok], par[ok]
        _, first = np.unique(nbr, return_index=True)
        first.sort()  # the order of discovery
        nbr, edge, par = nbr[first], edge[first], par[first]
        seen[nbr] = True
        if len(nbr):
            levels.append((par, nbr, edge))
        front = nbr
    if not seen.all():
        raise ValueError("the faces are not connected; one motion needs one connected sheet")
    return levels


def place_faces(
    cp: CreasePattern, topo: Topology, fold: np.ndarray, root: int
) -> tuple[np.ndarray, np.ndarray]:
    """Rigid placement of every face for given fold angles, root face at its designed place.

    Each child face is its parent's placement composed with the rotation about their shared
    crease (in crease-pattern coordinates) by minus the signed fold angle, taken about the
    direction in which the parent runs along that edge: that is what makes valleys positive.
    All faces of one depth of the spanning tree are placed at once.

    Args:
        cp: the crease pattern.
        topo: its topology.
        fold: ``(s, e) float, rad``: signed fold angle of every edge in each state.
        root: face kept at its designed position.

    Returns:
        ``R`` ``(f, s, 3, 3)`` and ``t`` ``(f, s, 3)``: ``x = R @ x_cp + t`` for each face.
    """
    s = len(fold)
    flat = np.column_stack([cp.vertices_2d, np.zeros(cp.n_vertices)])
    rot = np.empty((cp.n_faces, s, 3, 3))
    tr = np.empty((cp.n_faces, s, 3))
    r0, t0 = rigid_fit(flat[cp.faces[root]], cp.vertices_3d[cp.faces[root]])
    rot[root], tr[root] = r0, t0
    for parent, child, e in _face_tree(topo, cp.n_faces, root):
        a, b = topo.edges[e, 0], topo.edges[e, 1]
        swap = topo.right_face[e] == parent
        a, b = np.where(swap, b, a), np.where(swap, a, b)
        axis = flat[b] - flat[a]
        axis /= np.linalg.norm(axis, axis=1)[:, None]
        r_e = _axis_rotations(axis, -fold[:, e].T)  # (m, s, 3, 3)
        rot[child] = rot[parent] @ r_e
        pivot = flat[a][:, None] - (r_e @ flat[a][:, None, :, None])[..., 0]
        tr[child] = (rot[parent] @ pivot[..., None])[..., 0] + tr[parent]
    return rot, tr


def motion_coefficients(cp: CreasePattern, topo: Topology) -> np.ndarray:
    """``c_e`` with ``tan(rho_e / 2) = c_e tan(rho_driver / 2)``, from the crease pattern."""
    stars = vertex_stars(cp.vertices_2d, topo)
    return fold_coefficients(stars, cp.fold_angle, cp.driver_edge, len(topo.edges))


def _corner_mean(faces: np.ndarray, n_vertices: int, corners: np.ndarray) -> np.ndarray:
    """Each vertex at the mean of the positions its faces give it: ``(s, n, 3)`` from
    ``corners`` ``(s, f, k, 3)``."""
    from scipy.sparse import csr_matrix

    slots = faces.size
    count = np.bincount(faces.ravel(), minlength=n_vertices)
    share = csr_matrix(
        (1.0 / count[faces.ravel()], (faces.ravel(), np.arange(slots))),
        shape=(n_vertices, slots),
    )
    s = len(corners)
    stacked = corners.transpose(1, 2, 0, 3).reshape(slots, 3 * s)
    return np.ascontiguousarray((share @ stacked).reshape(n_vertices, s, 3).transpose(1, 0, 2))


def assemble(cp: CreasePattern, topo: Topology, fold: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Vertex positions for given fold angles, and how far the faces disagree on them.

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
    rot, tr = place_faces(cp, topo, fold, root)
    flat = np.column_stack([cp.vertices_2d, np.zeros(cp.n_vertices)])
    # (f, s, 3, 3) @ (f, 1, 3, k) -> (s, f, k, 3)
    corners = (rot @ flat[cp.faces].transpose(0, 2, 1)[:, None]).transpose(1, 0, 3, 2)
    corners = corners + tr.transpose(1, 0, 2)[:, :, None]
    ids, first = np.unique(cp.faces.ravel(), return_index=True)  # each vertex's first corner
    first_face = np.zeros(cp.n_vertices, dtype=int)
    first_slot = np.zeros(cp.n_vertices, dtype=int)
    first_face[ids], first_slot[ids] = np.divmod(first, cp.faces.shape[1])
    gap = np.linalg.norm(corners - corners[:, first_face, first_slot][:, cp.faces], axis=-1)
    return _corner_mean(cp.faces, cp.n_vertices, corners), gap.max(axis=(1, 2))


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
    fold = 2 * np.arctan(np.tan(driver_angles / 2)[:, None] * coeff[None, :])
    verts, closure = assemble(cp, topo, fold)
    motion = Motion(driver_angle=driver_angles, vertices=verts, fold_angle=fold)
    return FoldedStates(motion=motion, closure_error=closure)
