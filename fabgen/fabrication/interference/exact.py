"""Exact phase with manifold3d: panel solids, intersection volumes, and the clearance.

The volumes are ``(a ^ b).volume()`` of the panels moved rigidly into a state; the clearance
is ``Manifold.min_gap`` between panels that share no vertex, visited in order of a lower
bound of their distance, the broad phase grown only as far as a gap may lie.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import manifold3d as m3
import numpy as np

from fabgen.fabrication.interference.bounds import _dot
from fabgen.fabrication.interference.broad import _box_gaps, box_pairs
from fabgen.fabrication.interference.pairs import _contains, _pair_keys
from fabgen.fabrication.panels import HEX_TRIANGLES

if TYPE_CHECKING:
    from fabgen.fabrication.interference.placed import Prepared, _Placed

__all__ = ["LazySolids", "intersection_volumes", "panel_manifolds"]


def panel_manifolds(vertices: np.ndarray) -> list[m3.Manifold]:
    """One manifold3d solid per panel from its exact polyhedron.

    Args:
        vertices: ``(f, 8, 3) float, mm`` (float64 meshes, no rounding to float32).

    Raises:
        ValueError: a panel is not a valid solid (e.g. its back quad turned over).
    """
    solids = LazySolids(vertices)
    return [solids[i] for i in range(len(solids))]


class LazySolids(Sequence):
    """The panels' manifold3d solids (as :func:`panel_manifolds`), each built and checked
    the first time it is asked for: a sweep measures few pairs exactly, so it needs few.

    Args:
        vertices: ``(f, 8, 3) float, mm``.

    Raises:
        ValueError: on access, the panel is not a valid solid.
    """

    def __init__(self, vertices: np.ndarray) -> None:
        self._vertices = np.asarray(vertices, dtype=np.float64)
        self._built: dict[int, m3.Manifold] = {}

    def __len__(self) -> int:
        return len(self._vertices)

    def __getitem__(self, i):  # an int (a slice: a list)
        if isinstance(i, slice):
            return [self[k] for k in range(*i.indices(len(self)))]
        i = int(i)
        if i not in self._built:
            tri = np.ascontiguousarray(HEX_TRIANGLES, dtype=np.uint64)
            solid = m3.Manifold(m3.Mesh64(np.ascontiguousarray(self._vertices[i]), tri))
            if solid.status() != m3.Error.NoError or solid.is_empty() or solid.volume() <= 0:
                raise ValueError(f"panel {i} is not a valid solid ({solid.status()})")
            self._built[i] = solid
        return self._built[i]


def intersection_volumes(
    solids: Sequence[m3.Manifold], mats: np.ndarray, pairs: np.ndarray
) -> np.ndarray:
    """Exact intersection volumes of placed panel pairs (manifold3d booleans).

    Args:
        solids: the panels' manifolds in crease-pattern coordinates.
        mats: ``(f, 3, 4) float``: ``[R | t]`` of every panel in one state.
        pairs: ``(k, 2) int``.

    Returns:
        ``(k,) float, mm^3``.
    """
    placed: dict[int, m3.Manifold] = {}

    def get(i: int) -> m3.Manifold:
        if i not in placed:
            placed[i] = solids[i].transform(mats[i])
        return placed[i]

    return np.array([(get(int(a)) ^ get(int(b))).volume() for a, b in pairs], dtype=float)


def _clearance(
    solids: Sequence[m3.Manifold],
    st: _Placed,
    pairs: np.ndarray,
    lower: np.ndarray,
    best: float,
    near: tuple[int, int] | None = None,
    solid: dict[int, m3.Manifold] | None = None,
    chunk: int = 2048,
) -> tuple[float, tuple[int, int] | None]:
    """Exact smallest gap among ``pairs`` below ``best``, branch and bound.

    Pairs are taken in order of a cheap lower bound of their distance, in chunks; within a
    chunk the bound is sharpened by the face-normal separation (:func:`_axis_overlap`) and,
    for the pairs it leaves below the best gap, by the separation along the line of their
    nearest vertices (:func:`_vertex_axis_gap`, whose distance also bounds the smallest gap
    from above); ``min_gap`` is called in order of that bound until no pair can be nearer
    than the best gap found. The result is the smallest ``min_gap``, whatever the order.

    Args:
        st: the state's panels; pairs: ``(k, 2) int``.
        lower: ``(k,)`` mm: lower bounds of their distances (boxes, balls).
        best: mm: the gap to beat (the cap, or a pair's ``min_gap`` already measured).
        near: the pair of ``best``, if it is one; solid: placed manifolds, reused.

    Returns:
        The smallest gap (``best`` if no pair is nearer) and its pair.
    """
    bound = np.inf  # an upper bound of the smallest gap
    solid = {} if solid is None else solid
    # a face of either panel facing the other proves most pairs apart at once: taken for
    # every pair that may beat the best in one call (against a smaller gap to beat, it
    # drops exactly the pairs it would drop taken then: its other face is tried below it)
    idx = np.flatnonzero(lower < best)
    facing = np.full(len(lower), np.inf)
    facing[idx] = st.facing_gap(pairs[idx, 0], pairs[idx, 1], best)
    idx = idx[facing[idx] < best]
    # the facing face's bound, known now, orders the pairs: the nearest come first, and the
    # search ends at the first chunk that none of its pairs can beat
    lower = np.maximum(lower, facing)
    order = idx[np.argsort(lower[idx], kind="stable")]
    for c in range(0, len(order), chunk):
        idx = order[c : c + chunk]
        if lower[idx[0]] >= best or lower[idx[0]] > bound:
            break
        beat = min(best, bound)
        idx = idx[lower[idx] < beat]  # the rest cannot beat it
        if not len(idx):
            continue
        i, j = pairs[idx, 0], pairs[idx, 1]
        overlap, g = st.axis_overlap(i, j)
        sharp = np.maximum(lower[idx], -overlap)
        live = np.flatnonzero(sharp < min(best, bound))  # the nearest vertices only for these
        if len(live):
            pa, pb = g["pa"][..., live], g["pb"][..., live]
            low_v, up_v = _vertex_axis_gap(pa, pb, g["scale"][live], SUPPORT_STEPS, beat)
            sharp[live] = np.maximum(sharp[live], low_v)
            bound = min(bound, float(up_v.min()))
        for k in np.argsort(sharp, kind="stable"):
            # no pair nearer than its bound can beat a gap found, or the vertices' distance
            if sharp[k] >= best or sharp[k] > bound:
                break
            i, j = int(pairs[idx[k], 0]), int(pairs[idx[k], 1])
            gap = _min_gap(solids, st, solid, i, j, best)
            if gap < best:
                best, near = gap, (i, j)
            if best <= 0.0:
                return 0.0, near
    return float(best), near


def _min_gap(
    solids: Sequence[m3.Manifold],
    st: _Placed,
    solid: dict[int, m3.Manifold],
    i: int,
    j: int,
    cap: float,
) -> float:
    """mm: manifold3d's ``min_gap`` of panels ``i`` and ``j`` placed (capped at ``cap``)."""
    for q in (i, j):
        if q not in solid:
            solid[q] = solids[q].transform(st.mats[q])
    return min(cap, solid[i].min_gap(solid[j], cap))


#: Frank-Wolfe steps after the nearest vertices in :func:`_vertex_axis_gap` (the clearance):
#: a few settle the direction of the nearest points of most pairs to round-off.
SUPPORT_STEPS = 4


def _vertex_axis_gap(
    pa: np.ndarray, pb: np.ndarray, scale: np.ndarray, steps: int = 0, below: float = np.inf
):
    """Bounds of the gaps of convex pairs from their nearest vertices, then nearer points.

    The distance of the nearest two vertices bounds the gap from above; the separation of
    the panels along the line through them (any direction separates convex panels by at
    most their gap) bounds it from below. Then, for the pairs whose lower bound is still
    below ``below`` mm, ``steps`` Frank-Wolfe steps towards the point of the vertex
    differences' hull nearest the origin (its norm is the gap): every point of that hull
    bounds the gap from above, the separation along it from below, so the bounds only
    tighten. Both are padded for round-off.

    Args:
        pa, pb: ``(8, 3, k)``: the pairs' vertices (pair last); scale: ``(k,)`` mm: their
            largest coordinate.

    Returns:
        ``(k,)`` twice, mm: lower and upper bounds of each pair's gap.
    """
    d = (pb[None, :, :, :] - pa[:, None, :, :]).reshape(64, 3, -1)  # (64, 3, k)
    d2 = _dot(d, d)  # (64, k)
    k = np.arange(d.shape[-1])
    x = d[d2.argmin(axis=0), :, k].T  # (3, k): the nearest vertices' difference
    pad = 1e-9 * (scale + 1.0)
    lower, upper, low = _support_step(d, x, np.full(len(k), -np.inf), np.full(len(k), np.inf))
    todo = np.flatnonzero(lower - pad < below) if steps else k[:0]
    if len(todo):
        d, x, low, kk = d[..., todo], x[:, todo], low[todo], np.arange(len(todo))
        lo_t, up_t = lower[todo], upper[todo]
        for _ in range(steps):  # towards the support point, the best step on the segment
            dx = x - d[low, :, kk].T
            x = x - np.clip(_dot(x, dx) / np.maximum(_dot(dx, dx), 1e-300), 0.0, 1.0) * dx
            lo_t, up_t, low = _support_step(d, x, lo_t, up_t)
        lower[todo], upper[todo] = lo_t, up_t
    return np.where(upper > 0, lower - pad, 0.0), upper * (1 + 1e-9) + pad


def _support_step(d: np.ndarray, x: np.ndarray, lower: np.ndarray, upper: np.ndarray):
    """One point ``x`` ``(3, k)`` of the hull of ``d`` ``(64, 3, k)``: the bounds it gives
    (its norm above, the separation along it below, kept if better) and the support
    point's index ``(k,)``."""
    length = np.sqrt(_dot(x, x))
    h = _dot(d, (x / np.where(length > 0, length, 1.0))[None])  # (64, k)
    low = h.argmin(axis=0)
    sep = np.where(length > 0, h[low, np.arange(len(low))], 0.0)
    return np.maximum(lower, sep), np.minimum(upper, length), low


#: The clearance's first reach from a hint (a neighbouring state's clearance): this much
#: beyond it, and within these shares of the default reach (see :func:`_first_reach`).
REACH_MARGIN, REACH_SHARES = 1.1, (0.25, 2.0)


def _first_reach(
    st: _Placed, search_length: float, hint: float | None = None, bound: float | None = None
) -> float:
    """mm: the clearance's first reach: half the median panel's box (at most
    ``search_length``). Panels that share no vertex are about a panel apart or nearer in a
    folding mesh, and the pairs grow with the reach squared.

    With a ``hint`` (mm: the clearance of a neighbouring state, which changes little from
    state to state) the reach is a little beyond it, within ``REACH_SHARES`` of that
    default: a gap found within the reach ends the search in one broad phase. With a
    ``bound`` (mm: a gap measured in this state, so at least its clearance) the reach is
    that bound, at most the largest share: it ends the search in one broad phase. A hint of
    0 (a neighbouring state whose panels collide, as this one likely does: it needs no
    clearance) gives 0. Any reach gives the same clearance (see :func:`_state_clearance`);
    it only sets the work.
    """
    if hint == 0.0:
        return 0.0
    first = 0.5 * float(np.median((st.hi - st.lo).max(axis=1)))
    low, high = REACH_SHARES
    if bound is not None and np.isfinite(bound):
        first = float(min(bound, high * first))
    elif hint is not None and np.isfinite(hint):
        first = float(np.clip(REACH_MARGIN * hint, low * first, high * first))
    return min(max(search_length, 0.0), first)


def _state_clearance(
    prep: Prepared,
    st: _Placed,
    eps: float,
    search_length: float,
    first: tuple[float, np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None = None,
    seed: tuple[float, tuple[int, int] | None, dict] | None = None,
) -> tuple[float, tuple[int, int] | None]:
    """Exact clearance of one state (capped), broad phase grown only as far as needed.

    The boxes grow by ``r / 2`` first for a reach ``r`` of :func:`_first_reach`; a gap
    found below ``r`` is the answer (a pair left out is more than ``r`` apart on some axis).
    Otherwise once more with the reach set to the best gap found (or ``search_length``),
    measuring only the pairs not yet measured.

    Args:
        first: the first reach's broad phase, if the caller has it: ``r``, its pairs
            ``(k, 2)`` (:func:`box_pairs` of the boxes grown by ``r / 2 + eps``, or any of
            them that holds every pair not in ``prep.out_keys``), their keys ``(k,)``, box
            gaps ``(3, k)`` and ``(k,) bool`` which are in ``prep.out_keys``.
        seed: a gap already measured in this state (mm, at most ``search_length``), its pair
            (a pair sharing no vertex) and the placed manifolds.

    Returns:
        The clearance (mm) and a pair at that gap (None if none is below the cap).
    """
    lo, hi, f = st.lo, st.hi, len(st.lo)
    best, near, solid = (search_length, None, {}) if seed is None else seed
    if first is None:
        reach = _first_reach(st, search_length, bound=None if near is None else best)
        grow = reach / 2 + eps
        pairs = box_pairs(lo - grow, hi + grow)
        keys = _pair_keys(pairs, f)
        gap = _box_gaps(lo, hi, pairs[:, 0], pairs[:, 1])
        first = (reach, pairs, keys, gap, _contains(prep.out_keys, keys))
    reach, pairs, keys, gap, out = first
    done = np.zeros(0, dtype=np.int64)
    while True:
        new = ~out
        if len(done):
            new &= ~np.isin(keys, done)
        live = pairs[new]
        lower = st.lower_gaps(live, gap[:, new], prep.radius, 4 * eps)
        if near is None and len(lower):  # no gap known: the pair of the least bound first,
            k = int(np.argmin(lower))  # so that the facing faces are tried against its gap
            i, j = int(live[k, 0]), int(live[k, 1])
            if (g := _min_gap(prep.solids, st, solid, i, j, best)) < best:
                best, near = g, (i, j)
        best, near = _clearance(prep.solids, st, live, lower, best, near, solid)
        if best <= reach or reach >= search_length:
            return best, near
        # the pairs seen are settled (the best is their smallest gap): only the new ones next
        reach, done = min(best, search_length), np.concatenate([done, keys[new]])
        grow = reach / 2 + eps
        pairs = box_pairs(lo - grow, hi + grow)
        keys = _pair_keys(pairs, f)
        gap = _box_gaps(lo, hi, pairs[:, 0], pairs[:, 1])
        out = _contains(prep.out_keys, keys)
