"""The quad-mesh crease pattern and its folded states: the data passed between stages."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from fabgen.geometry.unique import sorted_unique

__all__ = [
    "CreasePattern",
    "Motion",
    "Topology",
    "cross3",
    "edges_of_faces",
    "face_normals",
    "face_tree",
    "topology",
]


@dataclass(frozen=True)
class CreasePattern:
    """A quad mesh given both as a crease pattern (flat) and in its designed folded state.

    Attributes:
        vertices_2d: ``(n, 2) float, mm``: the crease pattern (development into the plane).
        vertices_3d: ``(n, 3) float, mm``: the designed folded state, in the input curve's frame.
        faces: ``(f, 4) int``: vertex ids of each quad, counter-clockwise in the crease pattern.
        edges: ``(e, 2) int``: vertex ids of each edge, each undirected edge once.
        assignment: ``(e,) str``: FOLD assignment, ``B`` border, ``M``, ``V``, ``F`` flat.
        fold_angle: ``(e,) float, rad``: signed fold angle of the designed state, valley positive.
        curve_vertices: crease polylines that run along the curve, each ``(k,) int`` in curve
            order; the one on the input curve first.
        driver_edge: id of the crease edge whose fold angle parametrises the motion.
        face_sheet: ``(f,) int``: sheet index of each face (0 for single-sheet patterns).
        glue: ``(g, 2) int``: pairs of vertices of different sheets that are one point in
            every folded state.
        sheet_drivers: ``(k,) int``: for each sheet, the crease edge that drives it
            (``sheet_drivers[0] == driver_edge``).
    """

    vertices_2d: np.ndarray
    vertices_3d: np.ndarray
    faces: np.ndarray
    edges: np.ndarray
    assignment: np.ndarray
    fold_angle: np.ndarray
    curve_vertices: list[np.ndarray]
    driver_edge: int
    face_sheet: np.ndarray = field(default=None)  # type: ignore[assignment]
    glue: np.ndarray = field(default=None)  # type: ignore[assignment]
    sheet_drivers: np.ndarray = field(default=None)  # type: ignore[assignment]

    def __post_init__(self) -> None:
        if self.face_sheet is None:
            object.__setattr__(self, "face_sheet", np.zeros(len(self.faces), dtype=int))
        if self.glue is None:
            object.__setattr__(self, "glue", np.zeros((0, 2), dtype=int))
        if self.sheet_drivers is None:
            object.__setattr__(self, "sheet_drivers", np.array([self.driver_edge]))

    @property
    def n_sheets(self) -> int:
        return int(self.face_sheet.max()) + 1 if len(self.face_sheet) else 0

    @property
    def n_vertices(self) -> int:
        return len(self.vertices_2d)

    @property
    def n_faces(self) -> int:
        return len(self.faces)


@dataclass(frozen=True)
class Motion:
    """Folded states of a one-DOF mechanism.

    Attributes:
        driver_angle: ``(s,) float, rad``: fold angle of the driver crease in each state.
        vertices: ``(s, n, 3) float, mm``: vertex positions of each state.
        fold_angle: ``(s, e) float, rad``: signed fold angle of every edge (valley positive).
    """

    driver_angle: np.ndarray
    vertices: np.ndarray
    fold_angle: np.ndarray


def edges_of_faces(faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unique undirected edges of a polygon mesh and, for each face side, its edge id.

    Args:
        faces: ``(f, k) int`` vertex ids.

    Returns:
        ``edges`` ``(e, 2) int`` with ``edges[:, 0] < edges[:, 1]``, sorted; and
        ``face_edges`` ``(f, k) int``: the edge of side ``(faces[i, j], faces[i, j+1])``.
    """
    a = faces
    b = np.roll(faces, -1, axis=1)
    lo, hi = np.minimum(a, b).astype(np.int64), np.maximum(a, b).astype(np.int64)
    # one integer per pair, in the pairs' lexicographic order: sorted as unique(axis=0) would
    span = int(hi.max(initial=0)) + 1
    keys, inverse = np.unique((lo * span + hi).ravel(), return_inverse=True)
    edges = np.stack(np.divmod(keys, span), axis=-1).astype(faces.dtype, copy=False)
    return edges, inverse.reshape(faces.shape)


@dataclass(frozen=True)
class Topology:
    """Edge-face incidence of an oriented polygon mesh.

    Attributes:
        edges: ``(e, 2) int``, each undirected edge once, ``edges[:, 0] < edges[:, 1]``.
        face_edges: ``(f, k) int``: edge id of each face side.
        left_face: ``(e,) int``: the face that runs ``edges[i, 0] -> edges[i, 1]``, or -1.
        right_face: ``(e,) int``: the face that runs the other way, or -1.
        interior_edge: ``(e,) bool``: edges with a face on both sides.
        interior_vertex: ``(n,) bool``: vertices all of whose edges are interior.
    """

    edges: np.ndarray
    face_edges: np.ndarray
    left_face: np.ndarray
    right_face: np.ndarray
    interior_edge: np.ndarray
    interior_vertex: np.ndarray


def topology(faces: np.ndarray, n_vertices: int) -> Topology:
    """Edge-face incidence of a consistently oriented mesh.

    Raises:
        ValueError: an edge used twice in the same direction (inconsistent orientation) or by
            more than two faces.
    """
    edges, face_edges = edges_of_faces(faces)
    forward = faces == edges[face_edges, 0]
    f_idx = np.broadcast_to(np.arange(len(faces))[:, None], faces.shape)
    left = np.full(len(edges), -1)
    right = np.full(len(edges), -1)
    for side, mask in ((left, forward), (right, ~forward)):
        ids = face_edges[mask]
        if len(sorted_unique(ids)) != len(ids):
            raise ValueError("mesh faces are not consistently oriented")
        side[ids] = f_idx[mask]
    interior_edge = (left >= 0) & (right >= 0)
    on_boundary = np.zeros(n_vertices, dtype=bool)
    on_boundary[edges[~interior_edge].ravel()] = True
    used = np.zeros(n_vertices, dtype=bool)
    used[faces.ravel()] = True
    return Topology(edges, face_edges, left, right, interior_edge, used & ~on_boundary)


def face_tree(topo: Topology, n_faces: int, root: int) -> list[tuple[np.ndarray, ...]]:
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


def cross3(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Cross product of ``(..., 3)`` arrays, the same products and differences as ``np.cross``.

    Bit for bit ``np.cross(a, b)`` (same operations on the same operands), without its
    axis moves and temporaries: two to three times faster on millions of vectors.
    """
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], axis=-1)


def face_normals(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Unit normals of quads from the cross product of their diagonals.

    Args:
        vertices: ``(..., n, 3) float``: one or several states of the mesh.
        faces: ``(f, 4) int``.

    Returns:
        ``(..., f, 3) float``; right-handed about the vertex order.
    """
    v = vertices[..., faces, :]
    n = cross3(v[..., 2, :] - v[..., 0, :], v[..., 3, :] - v[..., 1, :])
    return n / np.linalg.norm(n, axis=-1, keepdims=True)
