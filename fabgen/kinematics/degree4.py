"""Flat-foldable degree-4 vertices: their stars, sectors, and the closed-form fold relation.

At a flat-foldable degree-4 vertex one opposite pair of creases folds alike (equal signed fold
angles), the other pair by equal magnitudes and opposite signs, and (Huffman; Tachi 2009;
Evans et al. 2015) with ``c1, c3`` the alike pair, ``s1`` the sector ``c1..c2`` and ``s2`` the
sector ``c2..c3``:

    tan(rho_2 / 2) = sigma * k * tan(rho_1 / 2),   k = |cos((s1 + s2)/2) / cos((s1 - s2)/2)|

with ``sigma = +-1`` fixed by the branch. Since every relation is linear in ``tan(rho/2)``, a
connected mesh of such vertices folds with ``tan(rho_e / 2) = c_e * tan(rho_driver / 2)``.

Tachi 2011 §4 counts the DOF; the law, its branches and its refusals are
docs/geometry.md §6.1 to §6.3.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fabgen.errors import FabgenError
from fabgen.geometry.mesh import Topology
from fabgen.geometry.unique import sorted_unique

__all__ = [
    "CONSISTENCY_TOL",
    "FLAT_RATIO",
    "Degree4Stars",
    "KinematicsError",
    "fold_coefficients",
    "vertex_stars",
]

_BRANCH_TOL = 1e-6  # rad: how far the designed state may be from an exact branch

#: A ratio ``k`` at or below this is a crease flat by its sector angles (``s1 + s2 = pi``, as
#: where the curve runs straight): ``cos((s1 + s2) / 2)`` is then the sectors' round-off
#: (3e-16 on a plain mesh, times the crease pattern's size over its panels), not a fold. Taken
#: as exactly 0, the crease stays flat and sets no scale for its other vertex: ``c / k`` at
#: round-off over round-off would contradict the creases that do carry the motion. A genuine
#: ``k`` this small (``lattice.EXACT_TURN`` keeps it near 1e-12 in trimmed strips) moves
#: its crease by ``2 k tan(rho_driver / 2)`` if zeroed: 1e-9 rad at 178 degrees, at most.
FLAT_RATIO = 1e-11


class KinematicsError(FabgenError, ValueError):
    """A mesh that is not a one-DOF mechanism of flat-foldable degree-4 vertices.

    Its ``key`` is "pattern": the crease pattern as built is what the kinematics refuses.
    """

    def __init__(self, message: str, vertex: int | None = None) -> None:
        super().__init__(message)
        self.key = "pattern"
        self.message = message
        self.vertex = vertex


@dataclass(frozen=True)
class Degree4Stars:
    """The interior vertices of a mesh with their four creases in counter-clockwise order.

    Attributes:
        vertex: ``(v,) int``: vertex ids.
        edges: ``(v, 4) int``: incident edge ids, counter-clockwise in the crease pattern.
        sectors: ``(v, 4) float, rad``: sector from ``edges[:, i]`` to ``edges[:, i + 1]``.
    """

    vertex: np.ndarray
    edges: np.ndarray
    sectors: np.ndarray


def vertex_stars(vertices_2d: np.ndarray, topo: Topology) -> Degree4Stars:
    """The stars of all interior vertices, which must all have degree 4.

    Raises:
        KinematicsError: an interior vertex whose degree is not 4.
    """
    ends = np.concatenate([topo.edges, topo.edges[:, ::-1]])
    ids = np.concatenate([np.arange(len(topo.edges))] * 2)
    keep = topo.interior_vertex[ends[:, 0]]
    ends, ids = ends[keep], ids[keep]
    d = vertices_2d[ends[:, 1]] - vertices_2d[ends[:, 0]]
    ang = np.arctan2(d[:, 1], d[:, 0])
    order = np.lexsort((ang, ends[:, 0]))
    ends, ids, ang = ends[order], ids[order], ang[order]
    vert, counts = np.unique(ends[:, 0], return_counts=True)
    if np.any(counts != 4):
        bad = int(vert[np.nonzero(counts != 4)[0][0]])
        raise KinematicsError(
            f"interior vertex {bad} has {counts[vert == bad][0]} creases; "
            "this mechanism needs degree-4 vertices",
            vertex=bad,
        )
    ang = ang.reshape(-1, 4)
    sectors = np.mod(np.roll(ang, -1, axis=1) - ang, 2 * np.pi)
    return Degree4Stars(vertex=vert, edges=ids.reshape(-1, 4), sectors=sectors)


def _branch(stars: Degree4Stars, designed: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Rotate each star so that its alike pair is ``(0, 2)``; return order and sigma."""
    rho = designed[stars.edges]
    score_a = np.abs(rho[:, 0] - rho[:, 2]) + np.abs(rho[:, 1] + rho[:, 3])
    score_b = np.abs(rho[:, 1] - rho[:, 3]) + np.abs(rho[:, 0] + rho[:, 2])
    shift = (score_b < score_a).astype(int)
    off = np.minimum(score_a, score_b)
    if np.any(off > _BRANCH_TOL):
        i = int(np.argmax(off))
        raise KinematicsError(
            f"vertex {stars.vertex[i]} is not on a flat-foldable degree-4 branch in the "
            f"designed state (off by {np.degrees(off[i]):.3g} degrees)",
            vertex=int(stars.vertex[i]),
        )
    order = (np.arange(4)[None, :] + shift[:, None]) % 4
    r = np.take_along_axis(rho, order, axis=1)
    sigma = np.where(r[:, 0] * r[:, 1] < 0, -1.0, 1.0)
    return order, sigma


def _ratios(stars: Degree4Stars, order: np.ndarray) -> np.ndarray:
    """``k`` of every star from its sectors, after rotation to the alike pair."""
    s = np.take_along_axis(stars.sectors, order, axis=1)
    s1, s2 = s[:, 0], s[:, 1]
    k = np.abs(np.cos((s1 + s2) / 2) / np.cos((s1 - s2) / 2))
    return np.where(k <= FLAT_RATIO, 0.0, k)


#: Largest relative mismatch in ``tan(rho / 2)`` a vertex relation may keep once the
#: coefficients are fitted to all of them at once: the round-off of a designed crease pattern
#: leaves 1e-12 (100 panels) to 1e-9 (20,000 panels), a mesh that is not one mechanism
#: leaves percent. The same bound as the designed state's distance from a branch.
CONSISTENCY_TOL = 1e-6


def _ranges(lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """The concatenated integer ranges ``lo[i]:hi[i]``."""
    n = hi - lo
    base = np.repeat(lo - np.concatenate([[0], np.cumsum(n)[:-1]]), n)
    return base + np.arange(n.sum())


def _propagate(edges: np.ndarray, unit: np.ndarray, driver: int, n_edges: int):
    """Coefficients from the driver outwards, one ring of vertices at a time.

    Each vertex takes its scale from its first crease already known, and a crease the first
    vertex (in vertex order) of a ring that reaches it. Returns ``c`` ``(e,)`` (nan where
    unreached) and the vertices reached ``(v,) bool``.
    """
    c = np.full(n_edges, np.nan)
    c[driver] = 1.0
    done = np.zeros(len(edges), dtype=bool)
    usable = np.abs(unit) >= 1e-300  # a crease that does not fold sets no scale
    by_edge = np.argsort(edges.ravel(), kind="stable")
    start = np.searchsorted(edges.ravel()[by_edge], np.arange(n_edges + 1))
    fresh = np.array([driver])
    while len(fresh):
        ring = sorted_unique(by_edge[_ranges(start[fresh], start[fresh + 1])] // 4)
        ring = ring[~done[ring]]
        known = ~np.isnan(c[edges[ring]]) & usable[ring]
        ring, known = ring[known.any(axis=1)], known[known.any(axis=1)]
        slot = np.argmax(known, axis=1)
        scale = c[edges[ring, slot]] / unit[ring, slot]
        ids, vals = edges[ring].ravel(), (unit[ring] * scale[:, None]).ravel()
        new = np.isnan(c[ids])
        fresh, first = np.unique(ids[new], return_index=True)
        c[fresh] = vals[new][first]
        done[ring] = True
    return c, done


def _refine_magnitudes(
    c: np.ndarray, edges: np.ndarray, unit: np.ndarray, done: np.ndarray, driver: int
) -> tuple[np.ndarray, np.ndarray]:
    """Least-squares fit of ``log|c|`` to every vertex relation, the driver held at 1.

    The propagated ``c`` meets the relations on its spanning tree exactly and leaves the
    crease pattern's round-off, summed along the paths, on the others; the fit spreads it so
    that every relation keeps only a local share. Returns the refined ``c`` and the relative
    residual of every relation ``(v, 3)`` (creases 1 to 3 against crease 0; 0 where exempt).
    """
    from scipy.sparse import coo_matrix
    from scipy.sparse.linalg import spsolve

    ref = c[edges[:, :1]]
    other = c[edges[:, 1:]]
    rel = (ref != 0) & (other != 0) & (unit[:, 1:] != 0) & done[:, None]
    v, j = np.nonzero(rel)
    rows = np.arange(len(v))
    target = np.log(np.abs(unit[v, j + 1]))
    a_ids, b_ids = edges[v, 0], edges[v, j + 1]
    live = np.nonzero(c != 0)[0]
    col = np.full(len(c), -1)
    col[live[live != driver]] = np.arange(len(live) - 1)
    x = np.zeros(len(c))
    x[live] = np.log(np.abs(c[live]))

    def resid(xv: np.ndarray) -> np.ndarray:
        return xv[b_ids] - xv[a_ids] - target

    r0 = resid(x)
    keep_a, keep_b = col[a_ids] >= 0, col[b_ids] >= 0
    jac = coo_matrix(
        (
            np.concatenate([np.ones(keep_b.sum()), -np.ones(keep_a.sum())]),
            (
                np.concatenate([rows[keep_b], rows[keep_a]]),
                np.concatenate([col[b_ids[keep_b]], col[a_ids[keep_a]]]),
            ),
        ),
        shape=(len(v), len(live) - 1),
    ).tocsc()
    if jac.shape[1] and len(v):
        # solve for the correction only: it is tiny, so its own round-off does not matter
        normal = _normal_matrix(col[a_ids], col[b_ids], jac.shape[1])
        step = spsolve(normal, -(jac.T @ r0), permc_spec="COLAMD")
        x[live[live != driver]] += np.atleast_1d(step)
    out = np.where(c == 0, 0.0, np.sign(c) * np.exp(x))
    out[driver] = 1.0
    residual = np.zeros(unit[:, 1:].shape)
    residual[v, j] = np.expm1(np.abs(resid(x)))
    return out, residual


def _normal_matrix(ca: np.ndarray, cb: np.ndarray, n: int):
    """``J^T J`` (CSC, canonical) of relations ``x_b - x_a``, columns ``ca``, ``cb`` (``-1``:
    held fixed): from the pairs directly, the same matrix as the sparse product, a fifth of
    its time.
    """
    from scipy.sparse import coo_matrix

    both = (ca >= 0) & (cb >= 0)
    diag = np.concatenate([ca[ca >= 0], cb[cb >= 0]])
    a, b = ca[both], cb[both]
    data = np.concatenate([np.ones(len(diag)), -np.ones(2 * len(a))])
    row = np.concatenate([diag, a, b])
    col = np.concatenate([diag, b, a])
    return coo_matrix((data, (row, col)), shape=(n, n)).tocsc()


def fold_coefficients(
    stars: Degree4Stars, designed: np.ndarray, driver: int, n_edges: int
) -> np.ndarray:
    """Coefficients ``c`` with ``tan(rho_e / 2) = c_e tan(rho_driver / 2)`` for every edge.

    Signs (and which creases stay flat) come from propagating the vertex relations out from
    the driver; the magnitudes are then fitted to all relations at once (see
    :func:`_refine_magnitudes`), so round-off does not pile up with the distance.

    Args:
        stars: the mesh's interior vertices.
        designed: ``(e,) float, rad``: signed fold angles of the designed state; they choose
            the branch at every vertex (which pair folds alike, and the sign of the other).
        driver: the edge whose fold angle drives the motion.
        n_edges: number of edges; border edges get 0.

    Raises:
        KinematicsError: two vertices that ask different folds of one edge (a sign, or a
            magnitude off by more than :data:`CONSISTENCY_TOL`: no single DOF), or interior
            edges no vertex reaches.
    """
    order, sigma = _branch(stars, designed)
    k = _ratios(stars, order)
    edges = np.take_along_axis(stars.edges, order, axis=1)
    # tan(rho/2) of the four creases per unit of the first alike crease
    unit = np.column_stack([np.ones_like(k), sigma * k, np.ones_like(k), -sigma * k])
    c, done = _propagate(edges, unit, driver, n_edges)
    # creases of some star that no reached star has, ascending (np.setdiff1d's order) by a
    # mask: the hashing np.unique of every star's edges cost ten times more
    unreached = np.zeros(n_edges, dtype=bool)
    unreached[edges] = True
    unreached[edges[done]] = False
    missing = np.flatnonzero(unreached)
    if len(missing):
        raise KinematicsError(f"edge {missing[0]} is not driven by the motion of edge {driver}")
    c = np.nan_to_num(c, nan=0.0)
    ask = unit * c[edges[:, :1]]
    wrong_sign = done & np.any(np.sign(ask) != np.sign(c[edges]), axis=1)
    c, residual = _refine_magnitudes(c, edges, unit, done, driver)
    off = residual.max(axis=1) if residual.size else np.zeros(len(edges))
    bad = np.nonzero(wrong_sign | (off > CONSISTENCY_TOL))[0]
    if len(bad):
        v = bad[np.argmax(np.where(wrong_sign[bad], np.inf, off[bad]))]
        e = (
            edges[v, 1 + int(np.argmax(residual[v]))]
            if not wrong_sign[v]
            else edges[v][np.argmax(np.sign(ask[v]) != np.sign(c[edges[v]]))]
        )
        raise KinematicsError(
            f"vertex {stars.vertex[v]} asks a fold of edge {e} that its neighbours "
            "contradict: the mesh is not a one-DOF mechanism",
            vertex=int(stars.vertex[v]),
        )
    return c
