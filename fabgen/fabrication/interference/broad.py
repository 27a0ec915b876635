"""Broad phase: every pair of panels whose axis-aligned boxes overlap, and only those.

Boxes of similar size go through a k-d tree of their centres (scipy), others through a
uniform grid of about one box per cell (numpy); both linear in the panels.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

__all__ = ["KD_SIZE_RATIO", "box_pairs"]

#: :func:`box_pairs` uses a k-d tree while no box is more than this many times the median.
KD_SIZE_RATIO = 3.0


def box_pairs(lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """All pairs of overlapping axis-aligned boxes (closed boxes).

    Boxes of similar size (the largest side at most ``KD_SIZE_RATIO`` times the median's)
    go through a k-d tree of their centres (on each axis at most twice the largest half
    side on it apart, then the exact test axis by axis); otherwise :func:`_grid_box_pairs`.

    Args:
        lo, hi: ``(f, 3) float``: box corners.

    Returns:
        ``(k, 2) int``: every pair ``a < b`` whose boxes overlap on all three axes, and only
        those, sorted.
    """
    f = len(lo)
    if f < 2:
        return np.zeros((0, 2), dtype=int)
    side = (hi - lo).max(axis=1)
    if not side.max() <= KD_SIZE_RATIO * float(np.median(side)):
        return _grid_box_pairs(lo, hi)
    centre, half = 0.5 * (lo + hi), 0.5 * (hi - lo)
    size = float(np.abs(lo).max() + np.abs(hi).max())
    # per axis: boxes that overlap on axis k have centres at most twice the largest half side
    # on k apart; scaled by it, every axis reaches 1 (the centres' and half sides' round-off
    # is far below the margin; the test is exact)
    reach = 2.0 * half.max(axis=0) * (1 + 1e-9) + 1e-12 * size + 1e-300
    # the sliding-midpoint tree builds faster and answers as fast: the same pairs within
    # reach (the boxes then decide, exactly), in any order (sorted below)
    tree = cKDTree(centre / reach, balanced_tree=False)
    near = tree.query_pairs(1.0 + 1e-9, p=np.inf, output_type="ndarray")
    a, b = _meeting(lo, hi, near)  # a < b
    return _sorted_pairs(a, b, f)


#: Candidate pairs tested together by :func:`_meeting`: a chunk's gathers and masks stay in
#: cache and are buffers the allocator reuses (a k-d tree query gives ~2 M at 100,000
#: panels: whole-size temporaries would be fresh pages every state).
MEET_CHUNK = 16384


def _meeting(lo: np.ndarray, hi: np.ndarray, near: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The pairs of ``near`` ``(k, 2)`` whose closed boxes overlap on all three axes, axis by
    axis (each test on the pairs the previous ones kept), ``MEET_CHUNK`` pairs at a time."""
    lt, ht = np.ascontiguousarray(lo.T), np.ascontiguousarray(hi.T)  # 1-d per axis
    out_a, out_b = [near[:0, 0]], [near[:0, 1]]
    for c in range(0, len(near), MEET_CHUNK):
        part = near[c : c + MEET_CHUNK]
        a, b = part[:, 0], part[:, 1]
        for k in range(3):
            lk, hk = lt[k], ht[k]
            keep = (lk[a] <= hk[b]) & (lk[b] <= hk[a])
            a, b = a[keep], b[keep]
        out_a.append(a)
        out_b.append(b)
    return np.concatenate(out_a), np.concatenate(out_b)


def _sorted_pairs(a: np.ndarray, b: np.ndarray, f: int) -> np.ndarray:
    """``(k, 2) int``: pairs ``a < b`` sorted by ``(a, b)``."""
    keys = np.sort(a.astype(np.int64) * f + b)
    return np.stack(np.divmod(keys, f), axis=1).astype(int)


def _boxes_meet(lo: np.ndarray, hi: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``(k,) bool``: the closed boxes ``a`` and ``b`` overlap on all three axes."""
    m = (lo[a] <= hi[b]) & (lo[b] <= hi[a])  # (k, 3)
    return m[:, 0] & m[:, 1] & m[:, 2]  # numpy is slow reducing a trailing axis of 3


def _box_gaps(lo: np.ndarray, hi: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``(3, k)`` mm: how far apart the boxes ``a`` and ``b`` are on each axis (0 if they
    overlap on it)."""
    lt, ht = lo.T, hi.T  # a coordinate at a time: 1-d gathers, a contiguous (3, k)
    gap = np.empty((3, len(a)))
    for k in range(3):
        np.maximum(np.maximum(lt[k][b] - ht[k][a], lt[k][a] - ht[k][b]), 0.0, out=gap[k])
    return gap


def _grid_box_pairs(lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """:func:`box_pairs` on a uniform grid, for boxes of any sizes.

    Cells are about one box wide (the median largest side, at least 1/8 of the largest), so a
    box covers a few cells and a cell holds a few boxes: time and memory grow linearly with
    the number of boxes for boxes of similar size. A pair is emitted only in the cell of the
    low corner of the boxes' intersection, so once, without deduplication.
    """
    f = len(lo)
    if f < 2:
        return np.zeros((0, 2), dtype=int)
    side = (hi - lo).max(axis=1)
    cell = max(float(np.median(side)), float(side.max()) / 8.0)
    origin = lo.min(axis=0)
    if not cell > 0.0:  # boxes that are points: one cell per distinct corner
        cell = max(float(np.abs(hi - origin).max()), 1.0)
    c_lo = np.floor((lo - origin) / cell).astype(np.int64)
    c_hi = np.maximum(np.floor((hi - origin) / cell).astype(np.int64), c_lo)
    span = c_hi - c_lo + 1
    count = span.prod(axis=1)
    box = np.repeat(np.arange(f), count)
    local = np.arange(count.sum()) - np.repeat(np.cumsum(count) - count, count)
    sx, sy = span[box, 0], span[box, 1]
    cx = c_lo[box, 0] + local % sx
    cy = c_lo[box, 1] + (local // sx) % sy
    cz = c_lo[box, 2] + local // (sx * sy)
    dims = c_hi.max(axis=0) + 1
    key = (cx * dims[1] + cy) * dims[2] + cz
    order = np.argsort(key, kind="stable")  # entries come in box order: kept within a cell
    key, box, cells = key[order], box[order], np.stack([cx, cy, cz], axis=1)[order]
    starts = np.flatnonzero(np.r_[True, key[1:] != key[:-1]])
    ends = np.r_[starts[1:], len(key)]
    end = np.repeat(ends, ends - starts)  # each entry meets the later entries of its cell
    n = np.maximum(end - np.arange(len(key)) - 1, 0)
    i = np.repeat(np.arange(len(key)), n)
    j = i + 1 + (np.arange(n.sum()) - np.repeat(np.cumsum(n) - n, n))
    a, b = box[i], box[j]  # a < b: sorted by box within a cell
    meet = _boxes_meet(lo, hi, a, b)
    own = np.all(np.maximum(c_lo[a], c_lo[b]) == cells[i], axis=1)
    keep = meet & own
    a, b = a[keep], b[keep]
    order = np.argsort(a.astype(np.int64) * f + b)
    return np.stack([a[order], b[order]], axis=1)
