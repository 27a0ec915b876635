"""Printed parts on the print plate: the flat panels spread a print gap apart.

Separate printed parts (panels without a membrane or flexures to join them) must not touch
on the plate: :func:`spread_apart` moves them apart, away from their middle, until every two
are more than the print gap apart.
"""

from __future__ import annotations

import numpy as np
import shapely

__all__ = ["spread_apart"]


def spread_apart(footprints: np.ndarray, gap: float, steps: int = 12) -> np.ndarray:
    """Shifts that move convex footprints apart until every two are more than ``gap`` apart.

    Each footprint moves away from the middle of all of them, along its own centre's offset
    times one common factor, the smallest that bisection finds to keep every pair apart (two
    disjoint convex parts only part further as the factor grows: the line that separates
    them has each centre on its own side). The layout stays recognisable: panels keep their
    places and turns, only the gaps grow.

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
    centre = footprints.mean(axis=1)
    away = centre - centre.mean(axis=0)

    def too_close(factor: float) -> bool:
        polys = shapely.polygons(footprints + factor * away[:, None])
        i, j = shapely.STRtree(polys).query(polys, predicate="dwithin", distance=gap)
        return bool(np.any(i != j))

    if len(footprints) < 2 or not too_close(0.0):
        return np.zeros_like(away)
    lo, hi = 0.0, 1.0 / 16
    while too_close(hi):
        if hi > 2.0**20:  # coincident centres (a layout on top of itself): none parts them
            return hi * away
        lo, hi = hi, 2 * hi
    for _ in range(steps):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if too_close(mid) else (lo, mid)
    return hi * away
