"""Printed parts on the print plate: the flat panels spread a print gap apart.

Separate printed parts (panels without a membrane or flexures to join them) must not touch
on the plate: :func:`spread_apart` moves them apart, away from their middle, until every two
are more than the print gap apart.
"""

from __future__ import annotations

import numpy as np
import shapely

__all__ = ["spread_apart"]

#: The last call's footprints (bytes, shape), gap, steps and shifts: the STL and the 3MF
#: plate spread the same panels, and each file is written on its own.
_LAST: list[tuple[bytes, tuple[int, ...], float, int, np.ndarray]] = []


def spread_apart(footprints: np.ndarray, gap: float, steps: int = 12) -> np.ndarray:
    """Shifts that move convex footprints apart until every two are more than ``gap`` apart.

    Each footprint moves away from the middle of all of them, along its own centre's offset
    times one common factor, the smallest that bisection finds to keep every pair apart (two
    disjoint convex parts only part further as the factor grows: the line that separates
    them has each centre on its own side). The layout stays recognisable: panels keep their
    places and turns, only the gaps grow.

    Since a pair's distance never shrinks as the factor grows (their Minkowski difference
    holds the difference of their centres, the direction they part along), the pairs too
    close at one factor are the only ones that can be too close at a larger one: the tree
    is built once, at factor 0, and each bisection step tests only the pairs still close at
    the largest factor found too close (a few per part, not a tree query of all of them).

    Args:
        footprints: ``(f, k, 2) mm``: convex polygons (e.g. the straight panels' quads).
        gap: mm, the least distance wanted between any two.
        steps: bisection steps on the factor (12 pin it to 1/4096 of its bracket: the
            parts end at most that share of their spread further apart than they need).

    Returns:
        ``(f, 2) mm``: the shift of each footprint (zeros where they are apart already; a
        layout that lies on itself, two centres on one point, is spread as far as it goes,
        the overlap being refused by :func:`self_overlap` where it matters, on the sheets).
    """
    footprints = np.asarray(footprints, dtype=float)
    key = (footprints.tobytes(), footprints.shape, float(gap), int(steps))
    if _LAST and _LAST[0][:4] == key:
        return _LAST[0][4].copy()
    shift = _spread(footprints, gap, steps)
    _LAST[:] = [(*key, shift.copy())]
    return shift


def _spread(footprints: np.ndarray, gap: float, steps: int) -> np.ndarray:
    """:func:`spread_apart` computed (``footprints (f, k, 2)`` float)."""
    centre = footprints.mean(axis=1)
    away = centre - centre.mean(axis=0)
    if len(footprints) < 2:
        return np.zeros_like(away)
    polys = shapely.polygons(footprints)
    i, j = shapely.STRtree(polys).query(polys, predicate="dwithin", distance=gap)
    close = np.stack([i, j], axis=1)[i < j]  # each pair once
    if len(close) == 0:
        return np.zeros_like(away)

    def still_close(pairs: np.ndarray, factor: float) -> np.ndarray:
        """The pairs of ``pairs`` (``(p, 2) int``) within ``gap`` at ``factor``."""
        used, local = np.unique(pairs, return_inverse=True)
        moved = shapely.polygons(footprints[used] + factor * away[used, None])
        local = local.reshape(pairs.shape)
        return pairs[shapely.dwithin(moved[local[:, 0]], moved[local[:, 1]], gap)]

    lo, hi = 0.0, 1.0 / 16
    while len(nearer := still_close(close, hi)):
        if hi > 2.0**20:  # coincident centres (a layout on top of itself): none parts them
            return hi * away
        lo, hi, close = hi, 2 * hi, nearer
    for _ in range(steps):
        mid = 0.5 * (lo + hi)
        nearer = still_close(close, mid)
        if len(nearer):
            lo, close = mid, nearer
        else:
            hi = mid
    return hi * away
