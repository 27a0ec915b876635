"""Exact development of a planar-quad mesh into the plane (its crease pattern).

The construction is docs/geometry.md §5.1.
"""

from __future__ import annotations

import numpy as np

from fabgen.geometry.mesh import Topology, face_normals, face_tree, topology

__all__ = ["develop", "face_local_coords"]


def face_local_coords(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Each face in its own plane: ``(f, k, 2) float``, first vertex at the origin.

    The in-plane axes are right-handed about the face normal, so a face whose vertex order is
    counter-clockwise about its normal comes out counter-clockwise.
    """
    n = face_normals(vertices, faces)
    v = vertices[faces]
    x = v[:, 1] - v[:, 0]
    x /= np.linalg.norm(x, axis=1)[:, None]
    y = np.cross(n, x)
    rel = v - v[:, :1]
    return np.stack([np.einsum("fkj,fj->fk", rel, x), np.einsum("fkj,fj->fk", rel, y)], axis=-1)


def _edge_maps(src_a, src_b, dst_a, dst_b) -> tuple[np.ndarray, np.ndarray]:
    """2D rotations ``(m, 2, 2)`` and translations ``(m, 2)`` taking each segment ``src``
    ``(m, 2)`` onto the direction of ``dst``."""
    u, v = src_b - src_a, dst_b - dst_a
    ang = np.arctan2(v[:, 1], v[:, 0]) - np.arctan2(u[:, 1], u[:, 0])
    c, s = np.cos(ang), np.sin(ang)
    rot = np.stack([c, -s, s, c], axis=-1).reshape(-1, 2, 2)
    return rot, dst_a - (rot @ src_a[:, :, None])[..., 0]


def _corner(faces: np.ndarray, vertex: np.ndarray) -> np.ndarray:
    """Where each ``vertex`` ``(m,)`` first comes in its face ``faces`` ``(m, k)``."""
    return np.argmax(faces == vertex[:, None], axis=1)


def develop(
    vertices: np.ndarray, faces: np.ndarray, root: int = 0, topo: Topology | None = None
) -> np.ndarray:
    """Unfold a developable planar-quad mesh into the plane, face by face.

    Each face is laid down congruent to its 3D shape by composing its parent's placement with
    the map between the two faces' own plane coordinates across their shared edge. A face is
    never placed from vertices that other faces put down: on thin panels (short shared
    edges) that would amplify round-off at every step. Every vertex keeps the position from
    the first face that reaches it (breadth first), so the isometry check measures what
    remains. All faces of one depth of the tree are placed at once.

    Args:
        vertices: ``(n, 3) float, mm``: a folded state.
        faces: ``(f, 4) int``, consistently oriented.
        root: the face laid down first, in its own plane coordinates.
        topo: ``topology(faces, n)``, where the caller has it.

    Returns:
        ``(n, 2) float, mm``; faces keep their orientation (counter-clockwise about the
        normal in 3D means counter-clockwise in the plane).
    """
    local = face_local_coords(vertices, faces)
    topo = topology(faces, len(vertices)) if topo is None else topo
    rot = np.zeros((len(faces), 2, 2))
    shift = np.zeros((len(faces), 2))
    rot[root] = np.eye(2)
    try:
        levels = face_tree(topo, len(faces), root)
    except ValueError:
        raise ValueError("mesh is not connected; develop each sheet on its own") from None
    order = np.concatenate([[root]] + [c for _, c, _ in levels])
    if levels:
        # the maps across the shared edges need no placement: all at once, then level by
        # level only their composition (the same operations on each face)
        parent, child, e = (np.concatenate(x) for x in zip(*levels, strict=True))
        a, b = topo.edges[e, 0], topo.edges[e, 1]
        ia, ib = _corner(faces[parent], a), _corner(faces[parent], b)
        ja, jb = _corner(faces[child], a), _corner(faces[child], b)
        r, t = _edge_maps(local[child, ja], local[child, jb], local[parent, ia], local[parent, ib])
        t = t[:, :, None]
        bounds = np.cumsum([0] + [len(c) for _, c, _ in levels])
        for lo, hi in zip(bounds[:-1], bounds[1:], strict=True):
            up = rot[parent[lo:hi]]
            rot[child[lo:hi]] = up @ r[lo:hi]
            shift[child[lo:hi]] = (up @ t[lo:hi])[..., 0] + shift[parent[lo:hi]]
    # each vertex from the first face in tree order that has it
    rank = np.empty(len(faces), dtype=int)
    rank[order] = np.arange(len(faces))
    slot = np.lexsort((rank.repeat(faces.shape[1]), faces.ravel()))
    ids, first = np.unique(faces.ravel()[slot], return_index=True)
    face, corner = np.divmod(slot[first], faces.shape[1])
    placed = local @ rot.transpose(0, 2, 1) + shift[:, None]
    out = np.full((len(vertices), 2), np.nan)
    out[ids] = placed[face, corner]
    return out
