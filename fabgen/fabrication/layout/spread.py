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

#: The largest factor the doubling tries (a layout on top of itself never parts).
_FAR = 2.0**20

#: Relative width of the band around a pair's parting factor (worked out in closed form)
#: in which a shapely test could decide otherwise: a bisection step that lands in it is
#: left to the shapely bisection (round-off, or the square root of a grazing pass).
_BAND = 1e-6


def spread_apart(footprints: np.ndarray, gap: float, steps: int = 12) -> np.ndarray:
    """Shifts that move convex footprints apart until every two are more than ``gap`` apart.

    Each footprint moves away from the middle of all of them, along its own centre's offset
    times one common factor, the smallest that bisection finds to keep every pair apart (two
    disjoint convex parts only part further as the factor grows: the line that separates
    them has each centre on its own side). The layout stays recognisable: panels keep their
    places and turns, only the gaps grow.

    Since a pair's distance never shrinks as the factor grows (their Minkowski difference
    holds the difference of their centres, the direction they part along), every pair has
    one factor from which on it is apart: the largest at which a corner of one is still
    within ``gap`` of a side of the other, where the corner's straight path (relative to
    that side) leaves the side's capsule of radius ``gap``; worked out in closed form for
    every pair whose boxes come within ``gap`` (:func:`_parting`). The bisection (doubling
    from 1/16, then ``steps`` halvings) then decides each step by the largest of them; a
    step within round-off of it (:data:`_BAND`) is decided by shapely, as the bisection
    on shapely distances always was: the shifts are the same.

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
    if gap <= 0 or not np.isfinite(footprints).all():
        return _bisected(footprints, away, gap, steps)
    last = _last_parting(footprints, away, gap)
    factor = None if np.isnan(last) else _bisection(last, steps)
    if factor is None:  # a step too near the last pair's parting to tell: shapely decides
        return _bisected(footprints, away, gap, steps)
    return factor * away if factor > 0 else np.zeros_like(away)


def _box_pairs(footprints: np.ndarray, gap: float) -> tuple[np.ndarray, np.ndarray]:
    """Pairs ``i < j`` (``(p,) int`` each) whose bounding boxes, grown by ``gap``, meet:
    every pair within ``gap`` is one of them."""
    lo, hi = footprints.min(axis=1) - 0.5 * gap, footprints.max(axis=1) + 0.5 * gap
    boxes = shapely.box(lo[:, 0], lo[:, 1], hi[:, 0], hi[:, 1])
    i, j = shapely.STRtree(boxes).query(boxes)
    keep = i < j
    return i[keep], j[keep]


def _last_parting(footprints: np.ndarray, away: np.ndarray, gap: float) -> float:
    """The largest parting factor (:func:`_parting`) of all pairs, NaN if one is undefined.

    Only the largest is wanted, so only the pairs that can reach it are looked at: a few
    pairs give a factor the largest is no less than (:func:`_seed`), and a pair that parts
    at that factor or later is still within ``gap`` at it (a pair's distance never shrinks
    from factor -1 on, where their centres meet), so its boxes there, grown by ``gap``,
    meet: those pairs alone are worked out (:func:`_largest`). Each pair's factor is
    computed as for all of them, so the largest is the same.
    """
    ends = np.roll(footprints, -1, axis=1) - footprints
    few = len(footprints) < _SEEDED_FROM  # (the seed costs more than it saves)
    if few or not (np.hypot(ends[..., 0], ends[..., 1]) > 0).all():  # a side of length 0
        return _largest(footprints, away, gap, *_box_pairs(footprints, gap))
    low = _seed(footprints, away, gap)
    if np.isnan(low):
        return low
    at = max(low, 0.0) * (1.0 - _BAND) - _BAND  # beyond round-off, and never before 0
    if at <= 0:
        return _largest(footprints, away, gap, *_box_pairs(footprints, gap))
    i, j = _box_pairs(footprints + at * away[:, None], gap * (1.0 + _BAND))
    best = _largest(footprints, away, gap, i, j)
    return best if np.isnan(best) else max(best, low)


def _seed(footprints: np.ndarray, away: np.ndarray, gap: float) -> float:
    """A parting factor some pair has (so the largest is no less): the largest of the pairs
    of panels next in order (neighbours in a pattern's rows) whose discs part last."""
    i = np.arange(len(footprints) - 1)
    j = i + 1
    w = away[j] - away[i]
    radius = np.sqrt(((footprints - footprints.mean(axis=1)[:, None]) ** 2).sum(axis=2).max(1))
    length = np.hypot(w[:, 0], w[:, 1])
    with np.errstate(divide="ignore", invalid="ignore"):
        bound = np.where(length > 0, (radius[i] + radius[j] + gap) / length, np.inf)
    first = _highest(bound, _FIRST)
    i, j = i[first], j[first]
    return float(_parting(footprints[i], footprints[j], w[first], gap).max())


def _highest(values: np.ndarray, count: int) -> np.ndarray:
    """Indices of the ``count`` highest ``values`` (all if fewer)."""
    if len(values) <= count:
        return np.arange(len(values))
    return np.argpartition(-values, count)[:count]


def _largest(
    footprints: np.ndarray, away: np.ndarray, gap: float, i: np.ndarray, j: np.ndarray
) -> float:
    """The largest parting factor of the pairs ``(i, j)`` (NaN if one is undefined): those
    with the highest separating-axis bounds (:func:`_parting_bound`) first, then any
    others whose bound reaches their best."""
    if not len(i):
        return -np.inf
    w = away[j] - away[i]
    xs, ys = (np.ascontiguousarray(footprints[..., c].T) for c in (0, 1))  # (k, f)
    take = (np.take(c, k, axis=1) for k in (i, j) for c in (xs, ys))  # (k, m) each, in rows
    bound = _parting_bound(*take, w, gap)
    if np.isnan(bound).any():
        return np.nan
    first = _highest(bound, _FIRST)
    best = float(_parting(footprints[i[first]], footprints[j[first]], w[first], gap).max())
    if np.isnan(best):
        return best
    rest = np.flatnonzero(bound >= best - _BAND * abs(best))
    rest = rest[~np.isin(rest, first)]
    if len(rest):
        more = float(_parting(footprints[i[rest]], footprints[j[rest]], w[rest], gap).max())
        best = more if np.isnan(more) else max(best, more)
    return best


#: Footprints from which on :func:`_last_parting` looks only at the pairs close at a seed.
_SEEDED_FROM = 2000

#: Pairs with the highest bounds worked out first (:func:`_last_parting`).
_FIRST = 64


def _parting_bound(
    px: np.ndarray, py: np.ndarray, qx: np.ndarray, qy: np.ndarray, w: np.ndarray, gap: float
) -> np.ndarray:
    """``(m,)``: a factor from which on each pair (as :func:`_parting`) is surely apart.

    The polygons as their corners' coordinates ``(k, m) mm`` (``px, py`` for ``p``; corners
    first, pairs last: the reductions over corners run along whole rows); ``w`` ``(m, 2)``.

    Separating axes: along the normal ``n`` of a side of either polygon, ``q + f w`` clears
    ``p`` by ``min(q n) - max(p n) + f (w n)`` (or the other way round), and a pair cleared
    by more than ``gap`` along any line is more than ``gap`` apart; the earliest factor any
    side's normal clears them by that (inf if none does: ``w`` zero). For panels side by
    side (parallel sides) it is the parting itself.
    """
    wx, wy = w[:, 0], w[:, 1]
    earliest = np.full(len(w), np.inf)
    for ox, oy in ((px, py), (qx, qy)):  # the normals of p's sides, then of q's
        ex, ey = np.roll(ox, -1, axis=0) - ox, np.roll(oy, -1, axis=0) - oy
        length = np.hypot(ex, ey)
        nx, ny = -ey / length, ex / length  # (k, m)
        slope = nx * wx + ny * wy
        for side in range(len(nx)):  # (reductions over axis 0: along whole rows)
            on_p = nx[side] * px + ny[side] * py  # (k corners, m)
            on_q = nx[side] * qx + ny[side] * qy
            ahead = on_q.min(axis=0) - on_p.max(axis=0)  # q on the side n points to
            behind = on_p.min(axis=0) - on_q.max(axis=0)
            up = slope[side]
            with np.errstate(divide="ignore", invalid="ignore"):
                at = np.where(up > 0, (gap - ahead) / up, (gap - behind) / -up)
            earliest = np.minimum(earliest, np.where(up == 0, np.inf, at))
    return earliest


def _parting(p: np.ndarray, q: np.ndarray, w: np.ndarray, gap: float) -> np.ndarray:
    """The factor from which on each pair of convex polygons is more than ``gap`` apart.

    Polygon ``q + f w`` against ``p``: while they are within ``gap``, some corner of one is
    within ``gap`` of a side of the other (at the parting they are disjoint, and disjoint
    convex polygons are nearest at a corner and a side), so the parting factor is the
    largest at which a corner's path leaves the capsule of a side: the rectangle along
    the side or the disc at one of its ends.

    Args:
        p, q: ``(m, k, 2) mm``: convex polygons.
        w: ``(m, 2) mm``: how ``q`` moves against ``p`` per unit factor.
        gap: mm, > 0.

    Returns:
        ``(m,)``: the parting factor (-inf for a pair apart at every factor, inf for one
        that never parts: ``w`` zero; NaN for a polygon with a side of length 0).
    """
    wx, wy = w[:, 0, None, None], w[:, 1, None, None]
    px, py, qx, qy = p[..., 0], p[..., 1], q[..., 0], q[..., 1]
    # corners of q against the sides of p, and those of p (moving by -w) against q's
    ends = _leaving(qx[:, :, None], qy[:, :, None], wx, wy, px[:, None], py[:, None], gap)
    back = _leaving(px[:, :, None], py[:, :, None], -wx, -wy, qx[:, None], qy[:, None], gap)
    # the discs at the corners: |q_a - p_b + f w| <= gap (corner to corner, both ways)
    rx, ry = qx[:, :, None] - px[:, None], qy[:, :, None] - py[:, None]  # (m, k, k)
    a = wx * wx + wy * wy
    b = 2 * (rx * wx + ry * wy)
    c = rx * rx + ry * ry - gap * gap
    disc = b * b - 4 * a * c
    with np.errstate(divide="ignore", invalid="ignore"):
        root = (np.sqrt(np.maximum(disc, 0.0)) - b) / (2 * a)
    still = np.where(c <= 0, np.inf, -np.inf)  # not moving: inside the disc or not, always
    disc_out = np.where(a > 0, np.where(disc >= 0, root, -np.inf), still)
    per = np.maximum(np.maximum(ends, back.swapaxes(1, 2)), disc_out)
    return per.max(axis=(1, 2))


def _leaving(x, y, ux, uy, ax, ay, r: float) -> np.ndarray:
    """Largest ``f`` at which ``(x, y) + f (ux, uy)`` lies in the rectangle of half-width
    ``r`` along the side from corner ``(ax, ay)`` to the next one (the corners of one
    polygon on axis 2 of ``ax, ay``, rolled to find the next); -inf if none, inf if
    always; every argument broadcast to ``(m, k, k)``."""
    bx, by = np.roll(ax, -1, axis=2), np.roll(ay, -1, axis=2)
    dx, dy = bx - ax, by - ay
    length = np.hypot(dx, dy)
    tx, ty = dx / length, dy / length
    rx, ry = x - ax, y - ay
    s0, s1 = rx * tx + ry * ty, ux * tx + uy * ty
    h0, h1 = rx * ty - ry * tx, ux * ty - uy * tx
    lo_s, hi_s = _interval(s0, s1, 0.0, length)
    lo_h, hi_h = _interval(h0, h1, -r, r)
    lo, hi = np.maximum(lo_s, lo_h), np.minimum(hi_s, hi_h)
    return np.where(lo <= hi, hi, -np.inf)


def _interval(c0: np.ndarray, c1: np.ndarray, lo, hi) -> tuple[np.ndarray, np.ndarray]:
    """The ``f`` with ``lo <= c0 + f c1 <= hi``, as ``(low, high)`` ends (arrays alike;
    ``(-inf, inf)`` where ``c1 = 0`` and ``c0`` is inside, ``(inf, -inf)`` where outside)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        e0, e1 = (lo - c0) / c1, (hi - c0) / c1
    inside = (lo <= c0) & (c0 <= hi)
    flat = c1 == 0
    low = np.where(flat, np.where(inside, -np.inf, np.inf), np.minimum(e0, e1))
    high = np.where(flat, np.where(inside, np.inf, -np.inf), np.maximum(e0, e1))
    return low, high


def _bisection(last: float, steps: int) -> float | None:
    """The factor the shapely bisection ends at, with every step decided by ``last`` (the
    largest parting factor: a pair is still close at factor ``x`` while ``x <= last``);
    None if a step lies within :data:`_BAND` of it, too near to tell, and 0 if the parts
    are apart already."""

    def close(x: float) -> bool | None:
        if abs(x - last) <= _BAND * x + 1e-12:
            return None
        return x < last

    if (at := close(0.0)) is None:
        return None
    if not at:
        return 0.0
    lo, hi = 0.0, 1.0 / 16
    while at := close(hi):
        if hi > _FAR:
            return hi
        lo, hi = hi, 2 * hi
    if at is None:
        return None
    for _ in range(steps):
        mid = 0.5 * (lo + hi)
        if (at := close(mid)) is None:
            return None
        lo, hi = (mid, hi) if at else (lo, mid)
    return hi


def _bisected(footprints: np.ndarray, away: np.ndarray, gap: float, steps: int) -> np.ndarray:
    """:func:`_spread` by bisection on shapely distances, every step testing the pairs still
    close at the last factor found too close (the STRtree built once, at factor 0)."""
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
        if hi > _FAR:  # coincident centres (a layout on top of itself): none parts them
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
