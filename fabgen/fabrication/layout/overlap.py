"""Self-overlap: faces of one piece that lie on top of each other in the plane.

A long or tightly wound curve develops into a spiral whose turns cover each other, and such
a piece cannot be cut from one sheet. :func:`self_overlap` finds the overlapping faces and
how many pieces a greedy split along the rulings (the piece's columns) would need.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import shapely

from fabgen.fabrication.layout.pieces import piece_columns
from fabgen.geometry.mesh import CreasePattern

__all__ = ["OVERLAP_AREA_TOL", "SelfOverlap", "self_overlap"]

#: mm^2: two faces overlap if their interiors share more than this area.
OVERLAP_AREA_TOL = 1e-6


@dataclass(frozen=True)
class SelfOverlap:
    """Faces of one piece whose interiors lie on top of each other in the crease pattern.

    Attributes:
        pairs: ``(k, 2) int``: face ids (of the crease pattern) that overlap, ``k = 0`` if none.
        area: ``(k,) float, mm^2``: the area each pair shares.
        pieces_needed: pieces a greedy split along rulings needs so that none overlaps
            itself (1 when nothing overlaps); 0 if a split along rulings cannot help (two
            faces of one column overlap).
        cuts: the column indices where the greedy split starts a new piece.
    """

    pairs: np.ndarray
    area: np.ndarray
    pieces_needed: int
    cuts: list[int] = field(default_factory=list)

    @property
    def overlaps(self) -> bool:
        return len(self.pairs) > 0


def _overlap_pairs(polys: np.ndarray, quads: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Pairs ``(k, 2)`` of polygons (local ids) whose interiors overlap, and their areas."""
    # boxes first: most pairs whose boxes meet are neighbours, which never count, so the
    # exact test runs on the few others only (the same pairs, in the same order)
    i, j = shapely.STRtree(polys).query(polys)
    keep = i < j
    i, j = i[keep], j[keep]
    shared = (quads[i][:, :, None] == quads[j][:, None, :]).any(axis=(1, 2))
    i, j = i[~shared], j[~shared]
    hit = shapely.intersects(polys[i], polys[j])
    i, j = i[hit], j[hit]
    area = shapely.area(shapely.intersection(polys[i], polys[j]))
    big = area > OVERLAP_AREA_TOL
    return np.column_stack([i[big], j[big]]).astype(int), area[big]


def _greedy_cuts(n_cols: int, conflicts: np.ndarray) -> tuple[int, list[int]]:
    """Fewest runs of consecutive columns so that no run holds both ends of a conflict.

    Args:
        conflicts: ``(k, 2) int`` column pairs ``a <= b``; ``a == b`` cannot be resolved.

    Returns:
        The number of runs (0 if some conflict lies in one column) and where runs start.
    """
    if len(conflicts) and np.any(conflicts[:, 0] == conflicts[:, 1]):
        return 0, []
    latest = np.full(n_cols, -1)
    if len(conflicts):
        np.maximum.at(latest, conflicts[:, 1], conflicts[:, 0])
    start, cuts = 0, []
    for c in range(n_cols):
        if latest[c] >= start:
            start = c
            cuts.append(c)
    return len(cuts) + 1, cuts


def self_overlap(cp: CreasePattern, faces: np.ndarray | None = None) -> SelfOverlap:
    """Faces of one piece that lie on top of each other in the plane.

    Faces that share an edge or a vertex are neighbours and never count; any other two
    whose interiors share more than :data:`OVERLAP_AREA_TOL` do (shapely STRtree).

    Args:
        cp: the crease pattern.
        faces: ``(k,) int`` face ids of one piece; default all faces (one-piece patterns).

    Returns:
        The overlapping pairs and the pieces a greedy split along rulings needs.
    """
    faces = np.arange(cp.n_faces) if faces is None else np.asarray(faces, dtype=int)
    quads = cp.faces[faces]
    polys = shapely.polygons(cp.vertices_2d[quads])
    pairs, area = _overlap_pairs(polys, quads)
    if len(pairs) == 0:
        return SelfOverlap(np.zeros((0, 2), dtype=int), np.zeros(0), 1, [])
    cols = piece_columns(cp, faces)
    cc = np.sort(cols[pairs], axis=1)
    n, cuts = _greedy_cuts(int(cols.max()) + 1, cc)
    return SelfOverlap(faces[pairs], area, n, cuts)
