"""The one-DOF motion of a flat-foldable quad mesh, from fold angles to vertex positions."""

from __future__ import annotations

from collections import deque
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
    """Rotations ``(s, 3, 3)`` about one unit axis by ``s`` angles (Rodrigues)."""
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    s, c = np.sin(angle)[:, None, None], np.cos(angle)[:, None, None]
    return np.eye(3) + s * k + (1 - c) * (k @ k)


def _face_tree(topo: Topology, n_faces: int, root: int) -> list[tuple[int, int, int]]:
    """Breadth-first spanning tree of the faces: ``(parent, child, shared edge)``."""
    seen = np.zeros(n_faces, dtype=bool)
    seen[root] = True
    tree, queue = [], deque([root])
    while queue:
        f = queue.popleft()
        for e in topo.face_edges[f]:
            g = topo.left_face[e] if topo.right_face[e] == f else topo.right_face[e]
            if g >= 0 and not seen[g]:
                seen[g] = True
                tree.append((f, int(g), int(e)))
                queue.append(g)
    if not seen.all():
        raise ValueError("the faces are not connected; one motion needs one connected sheet")
    return tree


def place_faces(
    cp: CreasePattern, topo: Topology, fold: np.ndarray, root: int
) -> tuple[np.ndarray, np.ndarray]:
    """Rigid placement of every face for given fold angles, root face at its designed place.

    Each child face is its parent's placement composed with the rotation about their shared
    crease (in crease-pattern coordinates) by minus the signed fold angle, taken about the
    direction in which the parent runs along that edge: that is what makes valleys positive.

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
        a, b = topo.edges[e]
        if topo.right_face[e] == parent:
            a, b = b, a
        axis = flat[b] - flat[a]
        axis /= np.linalg.norm(axis)
        r_e = _axis_rotations(axis, -fold[:, e])
        rot[child] = rot[parent] @ r_e
        pivot = flat[a] - r_e @ flat[a]
        tr[child] = np.einsum("sij,sj->si", rot[parent], pivot) + tr[parent]
    return rot, tr


def motion_coefficients(cp: CreasePattern, topo: Topology) -> np.ndarray:
    """``c_e`` with ``tan(rho_e / 2) = c_e tan(rho_driver / 2)``, from the crease pattern."""
    stars = vertex_stars(cp.vertices_2d, topo)
    return fold_coefficients(stars, cp.fold_angle, cp.driver_edge, len(topo.edges))


def assemble(cp: CreasePattern, topo: Topology, fold: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Vertex positions for given fold angles, and how far the faces disagree on them.

    Args:
        fold: ``(s, e) float, rad``: signed fold angle of every edge in each state.

    Returns:
        ``(s, n, 3)`` positions (each vertex from the first face that holds it) and the
        closure residual ``(s,) float, mm``: the largest distance between the positions that
        two faces sharing a vertex give it (0 exactly when the fold angles close every loop).
    """
    root = int(topo.left_face[cp.driver_edge])
    rot, tr = place_faces(cp, topo, fold, root)
    flat = np.column_stack([cp.vertices_2d, np.zeros(cp.n_vertices)])
    corners = np.einsum("fsij,fkj->sfki", rot, flat[cp.faces]) + tr.transpose(1, 0, 2)[:, :, None]
    first_face = np.full(cp.n_vertices, -1)
    first_slot = np.zeros(cp.n_vertices, dtype=int)
    for f in range(cp.n_faces - 1, -1, -1):
        first_face[cp.faces[f]] = f
        first_slot[cp.faces[f]] = np.arange(cp.faces.shape[1])
    verts = corners[:, first_face, first_slot]
    gap = np.linalg.norm(corners - verts[:, cp.faces], axis=-1)
    return verts, gap.max(axis=(1, 2))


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
