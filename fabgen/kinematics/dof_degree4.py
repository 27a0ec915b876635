"""The DOF of a disc of degree-4 vertices, from one fold-rate unknown per vertex.

Where every interior vertex of a disc-shaped quad mesh has four creases whose directions
span space, the first-order motions are fold rates ``w_e`` with ``sum_e w_e u_e = 0`` at
every interior vertex (``u_e`` the unit direction from the vertex along crease ``e``; a
disc's loops are the vertices' loops). Each vertex's four rates are then ``lambda_v`` times
the null vector of its ``3 x 4`` matrix of directions, and every crease between two interior
vertices asks ``lambda_a w_a = lambda_b w_b``: a sparse system with one unknown per vertex
and two entries per row, whose nullity (plus the creases between two border vertices, each
free) is the DOF of the rigid-panel Jacobian, at a cost linear in the panels. The count
and its gap: docs/geometry.md §10.3.
"""

from __future__ import annotations

from functools import cache

import numpy as np

from fabgen.geometry.mesh import Topology, topology
from fabgen.kinematics.dof import MIN_GAP, NONZERO_SV, DofResult, _zero_count

__all__ = ["STAR_FLOOR", "degree4_dof"]

#: A star's null vector is taken as its one first-order motion only where the smallest
#: singular value of its unit directions is at least this (a nearly flat star has two).
STAR_FLOOR = MIN_GAP * NONZERO_SV
_K = 8  # smallest singular values computed: room for several mechanisms and the first kept


def degree4_dof(
    vertices: np.ndarray, faces: np.ndarray, floor: float, topo: Topology | None = None
) -> DofResult | None:
    """The DOF by the fold rates of the vertices, or None where that count does not apply.

    Args:
        vertices: ``(n, 3) float, mm``: a state.
        faces: ``(f, 4) int``.
        floor: relative singular values below this are round-off
            (``dof.ZERO_SV`` times the Jacobian's round-off factor).
        topo: the mesh's topology, if already known.

    Returns:
        The count, with the smallest kept and largest dropped singular values of the
        fold-rate system (rows of unit length); None for a mesh that is not an oriented disc,
        has an interior vertex of degree other than 4 or a star that is nearly flat, a crease
        that transmits a rate too weakly to tell, or more mechanisms than are computed.
    """
    n = len(vertices)
    if topo is None:
        try:
            topo = topology(faces, n)
        except ValueError:  # glued sheets: not one oriented surface
            return None
    if faces.shape[1] != 4 or n - len(topo.edges) + len(faces) != 1 or not _connected(topo, n):
        return None  # not a disc (or not quads): loops other than the vertices' exist
    star = _stars(vertices, faces, topo)
    if star is None:
        return None
    ids, rates = star
    links = _links(ids, rates, topo, floor)
    if links is None:
        return None
    rows, free = links
    with _controller().limit(limits=1, user_api="blas"):  # as dof._sparse_dof, for the
        sv = _smallest_singular_values(rows, len(ids))  # same reasons: speed, reproducibility
    if sv is None:
        return None
    zeros = _zero_count(sv, floor)
    if zeros >= len(sv) - 1:
        return None
    kept, dropped = float(sv[zeros]), float(sv[zeros - 1]) if zeros else 0.0
    # the rates' mismatch is the state's own (the crease pattern's round-off carried along
    # the motion), above the coordinates' round-off on long patterns: a gap decides
    determined = dropped < NONZERO_SV <= kept and kept >= MIN_GAP * dropped
    return DofResult(zeros + free, kept, dropped, determined=determined)


def _connected(topo: Topology, n: int) -> bool:
    """Whether the edges join all ``n`` vertices (a disc and an annulus also have Euler
    characteristic 1)."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    a, b = topo.edges[:, 0], topo.edges[:, 1]
    graph = coo_matrix((np.ones(len(a)), (a, b)), shape=(n, n))
    return connected_components(graph, directed=False, return_labels=False) == 1


@cache
def _controller():
    """One threadpoolctl controller: making one looks up every loaded library (milliseconds
    per count); ARPACK's BLAS (scipy's) is loaded first, so that it is among them."""
    import scipy.sparse.linalg  # noqa: F401
    from threadpoolctl import ThreadpoolController

    return ThreadpoolController()


def _stars(
    vertices: np.ndarray, faces: np.ndarray, topo: Topology
) -> tuple[np.ndarray, ...] | None:
    """Every interior vertex's four crease ids and its unit null vector of rates.

    A crease leaves a vertex in exactly one of its faces (the one that runs it away from the
    vertex), so the face sides give every (vertex, crease) pair once.

    Returns:
        ``(m, 4)`` crease ids and ``(m, 4)`` rates (unit rows); None where a vertex has
        another degree or a nearly flat star.
    """
    start = faces.ravel()
    keep = topo.interior_vertex[start]
    start, edge = start[keep], topo.face_edges.ravel()[keep]
    end = np.roll(faces, -1, axis=1).ravel()[keep]
    order = np.argsort(start, kind="stable")
    start, edge, end = start[order], edge[order], end[order]
    if np.any(np.bincount(start, minlength=len(vertices))[topo.interior_vertex] != 4):
        return None
    u = vertices[end] - vertices[start]
    u = (u / np.linalg.norm(u, axis=1)[:, None]).reshape(-1, 4, 3)
    a, b, c, d = u[:, 0], u[:, 1], u[:, 2], u[:, 3]
    # cofactors: the null vector of [a b c d]; its length is the product of the singular
    # values, which squared sum to 4, so half of it bounds the smallest from below
    w = np.stack([_det(b, c, d), -_det(a, c, d), _det(a, b, d), -_det(a, b, c)], axis=1)
    size = np.linalg.norm(w, axis=1)
    if not len(size) or size.min() / 2 < STAR_FLOOR:
        return None
    return edge.reshape(-1, 4), w / size[:, None]


def _det(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> np.ndarray:
    return np.einsum("ij,ij->i", a, np.cross(b, c))


def _links(ids: np.ndarray, rates: np.ndarray, topo: Topology, floor: float):
    """The rows ``(w_a, -w_b)`` (unit length) of creases between two interior vertices.

    Returns:
        ``(vertex_a, vertex_b, w_a, w_b)`` per row and the number of free creases (interior,
        with no interior end); None where a crease's rates lie between round-off and
        :data:`NONZERO_SV` (neither flat nor surely folding).
    """
    slot_edge = ids.ravel()
    order = np.argsort(slot_edge, kind="stable")
    sorted_edge = slot_edge[order]
    pair = np.flatnonzero(sorted_edge[1:] == sorted_edge[:-1])
    a, b = order[pair], order[pair + 1]
    wa, wb = rates.ravel()[a], rates.ravel()[b]
    strength = np.hypot(wa, wb)
    if np.any((strength >= floor) & (strength < NONZERO_SV)):
        return None
    folds = strength >= NONZERO_SV  # the others fold by round-off only: no relation
    wa, wb, strength = wa[folds], wb[folds], strength[folds]
    rows = (a[folds] // 4, b[folds] // 4, wa / strength, wb / strength)
    touched = np.zeros(len(topo.edges), dtype=bool)
    touched[slot_edge] = True
    return rows, int(np.sum(topo.interior_edge & ~touched))


def _smallest_singular_values(rows, m: int) -> np.ndarray | None:
    """The :data:`_K` smallest singular values of the link system, ascending, relative to
    a bound of the largest.

    Shift-invert Lanczos on its normal matrix finds the span; the values are then taken
    on the span from the rows themselves (accurate far below the normal matrix's eps).
    """
    from scipy import sparse
    from scipy.sparse.linalg import ArpackNoConvergence, LinearOperator, eigsh, splu

    va, vb, wa, wb = rows
    k = min(_K, m - 1)
    if k < 2 or not len(va):
        return None
    r = np.arange(len(va))
    system = sparse.csr_matrix(
        (np.concatenate([wa, -wb]), (np.concatenate([r, r]), np.concatenate([va, vb]))),
        shape=(len(va), m),
    )
    normal = (system.T @ system).tocsc()
    # rows of unit length and two entries: the largest eigenvalue is at most twice the most
    # rows at one vertex (4), so a shift of 1e-12 of 8 keeps it positive definite
    lu = splu((normal + 8e-12 * sparse.identity(m)).tocsc(), permc_spec="MMD_AT_PLUS_A")
    inverse = LinearOperator(normal.shape, matvec=lu.solve, dtype=float)
    try:
        _, vec = eigsh(
            normal, k=k, sigma=0.0, which="LM", OPinv=inverse, v0=np.linspace(1.0, 2.0, m)
        )
    except ArpackNoConvergence:
        return None
    # the scale: Gershgorin's bound of the largest eigenvalue (within a factor 2 of it)
    top = float(np.sqrt(abs(normal).sum(axis=1).max()))
    u, s, _ = np.linalg.svd(vec, full_matrices=False)
    basis = u[:, s > 1e-6 * s.max()]
    return np.linalg.svd(system @ basis, compute_uv=False)[::-1] / top
