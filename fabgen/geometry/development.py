"""Exact development of a planar-quad mesh into the plane (its crease pattern).

The construction is docs/geometry.md §5.1.
"""

from __future__ import annotations

import numpy as np

from fabgen.geometry.mesh import Topology, face_normals, face_tree, topology

__all__ = ["develop", "face_local_coords"]

#: Widest band of the face graph's Laplacian (reverse Cuthill-McKee order) factored as a band:
#: a sheet of rows has about its number of strips; anything wider goes to a sparse LU.
MAX_BAND = 512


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


def _edge_corners(faces: np.ndarray, topo: Topology) -> tuple[np.ndarray, np.ndarray]:
    """Per edge ``(e,) int``: the corner of its left face and of its right face at
    ``edges[:, 0]`` (-1 where there is no such face).

    The left face runs ``edges[:, 0] -> edges[:, 1]`` along its side ``k`` (corners ``k``,
    ``k + 1``), the right face the other way (corners ``k + 1``, ``k``).
    """
    k = faces.shape[1]
    side = topo.face_edges
    forward = faces == topo.edges[side, 0]
    corner = np.broadcast_to(np.arange(k), side.shape)
    left = np.full(len(topo.edges), -1)
    right = np.full(len(topo.edges), -1)
    left[side[forward]] = corner[forward]
    right[side[~forward]] = (corner[~forward] + 1) % k
    return left, right


def _angles(local: np.ndarray, face: np.ndarray, at_a: np.ndarray, at_b: np.ndarray) -> np.ndarray:
    """Direction ``(m,) rad`` of each edge ``a -> b`` in its face's own plane coordinates."""
    d = local[face, at_b] - local[face, at_a]
    return np.arctan2(d[:, 1], d[:, 0])


def _laplacian_solver(left: np.ndarray, right: np.ndarray, n: int, root: int):
    """Solver of the face graph's Laplacian, face ``root`` held at 0.

    Args:
        left, right: ``(m,) int``: the two faces of every interior edge (the graph's edges).
        n: the number of faces.

    Returns:
        A function taking right-hand sides ``(n,)`` or ``(n, c)`` to solutions, 0 at root.

    Raises:
        ValueError: the faces are not connected.
    """
    from scipy.linalg import cho_solve_banded, cholesky_banded
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components, reverse_cuthill_mckee

    ones = np.ones(2 * len(left))
    graph = coo_matrix((ones, (np.r_[left, right], np.r_[right, left])), shape=(n, n)).tocsr()
    if connected_components(graph, directed=False, return_labels=False) > 1:
        raise ValueError("mesh is not connected; develop each sheet on its own")
    perm = reverse_cuthill_mckee(graph, symmetric_mode=True)
    perm = perm[perm != root]
    pos = np.full(n, -1)
    pos[perm] = np.arange(n - 1)
    i, j = pos[left], pos[right]
    both = (i >= 0) & (j >= 0)
    low, high = np.maximum(i[both], j[both]), np.minimum(i[both], j[both])
    degree = np.bincount(np.concatenate([left, right]), minlength=n)[perm].astype(float)
    band = int((low - high).max()) if len(low) else 0
    if band <= MAX_BAND:
        ab = np.zeros((band + 1, n - 1))  # lower band storage: ab[i - j, j] = A[i, j]
        ab[0] = degree
        np.subtract.at(ab, (low - high, high), 1.0)
        factor = (cholesky_banded(ab, lower=True, check_finite=False), True)

        def inner(rhs: np.ndarray) -> np.ndarray:
            return cho_solve_banded(factor, rhs, check_finite=False)
    else:
        from scipy.sparse.linalg import splu

        k = np.arange(n - 1)
        rows, cols = np.concatenate([k, low, high]), np.concatenate([k, high, low])
        values = np.concatenate([degree, -np.ones(2 * len(low))])
        inner = splu(coo_matrix((values, (rows, cols)), shape=(n - 1, n - 1)).tocsc()).solve

    def solve(rhs: np.ndarray) -> np.ndarray:
        out = np.zeros_like(rhs)
        out[perm] = inner(rhs[perm])
        return out

    return solve


def _wrap(x: np.ndarray) -> np.ndarray:
    """Angles ``x`` brought into ``[-pi, pi)``."""
    return np.remainder(x + np.pi, 2 * np.pi) - np.pi


def _tree_angles(topo: Topology, left, right, turn, n: int, root: int) -> np.ndarray:
    """Face angles ``(n,) rad`` summed along a breadth-first tree from ``root``: each child
    its parent's plus the turn across their edge (``angle(right) = angle(left) + turn``)."""
    by_edge = np.zeros(len(topo.edges))
    inner = np.nonzero(topo.interior_edge)[0]
    by_edge[inner] = turn
    theta = np.zeros(n)
    for parent, child, e in face_tree(topo, n, root):
        step = np.where(parent == topo.left_face[e], by_edge[e], -by_edge[e])
        theta[child] = theta[parent] + step
    return theta


def _placements(local: np.ndarray, faces: np.ndarray, topo: Topology, root: int) -> np.ndarray:
    """Every face's corners ``(f, k, 2)`` placed in the plane, ``root`` where it is.

    Each face keeps its own plane coordinates, turned by an angle and shifted; these are fitted
    by least squares to all interior edges at once (one face-graph Laplacian, the root held),
    first the angles to the turns between the two faces' copies of each edge, then the shifts
    to the two copies of its ends. What a loop of faces fails to close (its vertices' angle
    defects, the coordinates' round-off) so stays with those vertices: composed along a tree
    instead, it piles up with the depth (docs/geometry.md §5.1). Each solve is followed by one
    for the correction of what it left (iterative refinement): the solver's own round-off then
    scales with the mismatch, not with the coordinates.
    """
    n, k = faces.shape
    at_left, at_right = _edge_corners(faces, topo)
    inner = np.nonzero(topo.interior_edge)[0]
    f, g = topo.left_face[inner], topo.right_face[inner]
    fa, ga = at_left[inner], at_right[inner]
    fb, gb = (fa + 1) % k, (ga - 1) % k
    solve = _laplacian_solver(f, g, n, root)

    def divergence(x: np.ndarray) -> np.ndarray:  # B^T x for B's rows x[g] - x[f]
        return np.bincount(g, x, n) - np.bincount(f, x, n)

    # the turn taking g's copy of each interior edge onto f's: angle(g) = angle(f) + turn
    turn = _wrap(_angles(local, f, fa, fb) - _angles(local, g, ga, gb))
    theta = solve(divergence(turn))
    off = _wrap(turn - (theta[g] - theta[f]))
    if np.any(np.abs(off) > np.pi / 4):
        # a loop of turns that closes on a whole turn (faces' own axes far apart): the
        # tree's sums take each turn's full angle, the fit then only corrects them
        theta = _tree_angles(topo, f, g, turn, n, root)
        off = _wrap(turn - (theta[g] - theta[f]))
    theta += solve(divergence(off))
    c, s = np.cos(theta)[:, None], np.sin(theta)[:, None]
    x, y = local[..., 0], local[..., 1]
    placed = np.stack([c * x - s * y, s * x + c * y], axis=-1)
    # per interior edge: f's copy of its midpoint minus g's
    gap = (placed[f, fa] + placed[f, fb] - placed[g, ga] - placed[g, gb]) / 2
    shift = solve(np.column_stack([divergence(gap[:, 0]), divergence(gap[:, 1])]))
    gap += shift[f] - shift[g]
    shift += solve(np.column_stack([divergence(gap[:, 0]), divergence(gap[:, 1])]))
    return placed + shift[:, None]


def develop(
    vertices: np.ndarray, faces: np.ndarray, root: int = 0, topo: Topology | None = None
) -> np.ndarray:
    """Unfold a developable planar-quad mesh into the plane, face by face.

    Each face is laid down congruent to its 3D shape (its own plane coordinates, turned and
    shifted), the turns and shifts fitted to all interior edges at once, so that neighbouring
    faces disagree by no more than their own vertices' round-off however large the mesh
    (docs/geometry.md §5.1). A face is never placed from vertices that other faces put down:
    on thin panels (short shared edges) that would amplify round-off at every step. Each
    vertex is the mean of its faces' copies; the isometry check measures what remains.

    Args:
        vertices: ``(n, 3) float, mm``: a folded state.
        faces: ``(f, 4) int``, consistently oriented.
        root: the face held in its own plane coordinates.
        topo: ``topology(faces, n)``, where the caller has it.

    Returns:
        ``(n, 2) float, mm`` (NaN for a vertex of no face); faces keep their orientation
        (counter-clockwise about the normal in 3D means counter-clockwise in the plane).

    Raises:
        ValueError: the faces are not connected.
    """
    local = face_local_coords(vertices, faces)
    topo = topology(faces, len(vertices)) if topo is None else topo
    placed = _placements(local, faces, topo, root) if len(faces) > 1 else local
    # each vertex at the mean of its faces' copies
    ids = faces.ravel()
    copies = np.bincount(ids, minlength=len(vertices))
    flat = placed.reshape(-1, 2)
    out = np.column_stack([np.bincount(ids, c, len(vertices)) for c in flat.T])
    with np.errstate(invalid="ignore", divide="ignore"):
        return out / copies[:, None]
