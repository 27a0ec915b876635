"""Exact development of a planar-quad mesh into the plane (its crease pattern).

The construction is docs/geometry.md §5.1.
"""

from __future__ import annotations

from collections import deque

import numpy as np

from fabgen.geometry.mesh import face_normals, topology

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


def _edge_map(src_a, src_b, dst_a, dst_b) -> tuple[np.ndarray, np.ndarray]:
    """2D rotation and translation taking segment ``src`` onto the direction of ``dst``."""
    u, v = src_b - src_a, dst_b - dst_a
    ang = np.arctan2(v[1], v[0]) - np.arctan2(u[1], u[0])
    c, s = np.cos(ang), np.sin(ang)
    rot = np.array([[c, -s], [s, c]])
    return rot, dst_a - rot @ src_a


def develop(vertices: np.ndarray, faces: np.ndarray, root: int = 0) -> np.ndarray:
    """Unfold a developable planar-quad mesh into the plane, face by face.

    Each face is laid down congruent to its 3D shape by composing its parent's placement with
    the map between the two faces' own plane coordinates across their shared edge. A face is
    never placed from vertices that other faces put down: on thin panels (short shared
    edges) that would amplify round-off at every step. Every vertex keeps the position from
    the first face that reaches it, so the isometry check measures what remains.

    Args:
        vertices: ``(n, 3) float, mm``: a folded state.
        faces: ``(f, 4) int``, consistently oriented.
        root: the face laid down first, in its own plane coordinates.

    Returns:
        ``(n, 2) float, mm``; faces keep their orientation (counter-clockwise about the
        normal in 3D means counter-clockwise in the plane).
    """
    local = face_local_coords(vertices, faces)
    topo = topology(faces, len(vertices))
    rot = np.zeros((len(faces), 2, 2))
    shift = np.zeros((len(faces), 2))
    placed = np.zeros(len(faces), dtype=bool)
    rot[root], placed[root] = np.eye(2), True
    order, queue = [root], deque([root])
    while queue:
        f = queue.popleft()
        for e in topo.face_edges[f]:
            g = topo.left_face[e] if topo.right_face[e] == f else topo.right_face[e]
            if g < 0 or placed[g]:
                continue
            a, b = topo.edges[e]
            ia, ib = (int(np.nonzero(faces[f] == v)[0][0]) for v in (a, b))
            ja, jb = (int(np.nonzero(faces[g] == v)[0][0]) for v in (a, b))
            r, t = _edge_map(local[g, ja], local[g, jb], local[f, ia], local[f, ib])
            rot[g], shift[g] = rot[f] @ r, rot[f] @ t + shift[f]
            placed[g] = True
            order.append(g)
            queue.append(g)
    if not placed.all():
        raise ValueError("mesh is not connected; develop each sheet on its own")
    out = np.full((len(vertices), 2), np.nan)
    for f in reversed(order):
        out[faces[f]] = local[f] @ rot[f].T + shift[f]
    return out
