"""Flat-foldable degree-4 vertices: their stars, sectors, and the closed-form fold relation.

At a flat-foldable degree-4 vertex one opposite pair of creases folds alike (equal signed fold
angles), the other pair by equal magnitudes and opposite signs, and (Huffman; Tachi 2009;
Evans et al. 2015) with ``c1, c3`` the alike pair, ``s1`` the sector ``c1..c2`` and ``s2`` the
sector ``c2..c3``:

    tan(rho_2 / 2) = sigma * k * tan(rho_1 / 2),   k = |cos((s1 + s2)/2) / cos((s1 - s2)/2)|

with ``sigma = +-1`` fixed by the branch. Since every relation is linear in ``tan(rho/2)``, a
connected mesh of such vertices folds with ``tan(rho_e / 2) = c_e * tan(rho_driver / 2)``.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np

from fabgen.geometry.mesh import Topology

__all__ = ["Degree4Stars", "KinematicsError", "fold_coefficients", "vertex_stars"]

_BRANCH_TOL = 1e-6  # rad: how far the designed state may be from an exact branch


class KinematicsError(ValueError):
    """A mesh that is not a one-DOF mechanism of flat-foldable degree-4 vertices."""

    def __init__(self, message: str, vertex: int | None = None) -> None:
        super().__init__(message)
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
    return np.abs(np.cos((s1 + s2) / 2) / np.cos((s1 - s2) / 2))


def fold_coefficients(
    stars: Degree4Stars, designed: np.ndarray, driver: int, n_edges: int
) -> np.ndarray:
    """Coefficients ``c`` with ``tan(rho_e / 2) = c_e tan(rho_driver / 2)`` for every edge.

    Args:
        stars: the mesh's interior vertices.
        designed: ``(e,) float, rad``: signed fold angles of the designed state; they choose
            the branch at every vertex (which pair folds alike, and the sign of the other).
        driver: the edge whose fold angle drives the motion.
        n_edges: number of edges; border edges get 0.

    Raises:
        KinematicsError: two vertices that ask different folds of one edge (no single DOF),
            or interior edges no vertex reaches.
    """
    order, sigma = _branch(stars, designed)
    k = _ratios(stars, order)
    edges = np.take_along_axis(stars.edges, order, axis=1)
    # tan(rho/2) of the four creases per unit of the first alike crease
    unit = np.column_stack([np.ones_like(k), sigma * k, np.ones_like(k), -sigma * k])
    at_edge: dict[int, list[int]] = {}
    for v, row in enumerate(edges):
        for e in row:
            at_edge.setdefault(int(e), []).append(v)
    c = np.full(n_edges, np.nan)
    c[driver] = 1.0
    queue = deque([driver])
    done = np.zeros(len(edges), dtype=bool)
    while queue:
        e = queue.popleft()
        for v in at_edge.get(e, []):
            if done[v]:
                continue
            j = int(np.nonzero(edges[v] == e)[0][0])
            if abs(unit[v, j]) < 1e-300:
                continue
            scale = c[e] / unit[v, j]
            for ee, val in zip(edges[v], unit[v] * scale, strict=True):
                if np.isnan(c[ee]):
                    c[ee] = val
                    queue.append(int(ee))
                elif abs(c[ee] - val) > 1e-9 * max(1.0, abs(val)):
                    raise KinematicsError(
                        f"vertex {stars.vertex[v]} asks a fold of edge {ee} that its "
                        "neighbours contradict: the mesh is not a one-DOF mechanism",
                        vertex=int(stars.vertex[v]),
                    )
            done[v] = True
    reached = np.unique(edges[done])
    missing = np.setdiff1d(np.unique(edges), reached)
    if len(missing):
        raise KinematicsError(f"edge {missing[0]} is not driven by the motion of edge {driver}")
    return np.nan_to_num(c, nan=0.0)
