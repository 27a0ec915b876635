"""One state of the motion: which pairs collide, by how much, and the clearance.

Per state: one broad phase (:func:`box_pairs` of the boxes grown by half the clearance's
first reach, so that it serves the overlaps and the clearance), disjoint balls dropped,
the separating-axis filter and volume bounds in one pass per chunk of pairs, manifold3d
for the pairs they leave undecided, the hinge rule for neighbours across a crease, and the
exact clearance (:class:`StateResult`).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, replace

import numpy as np

from fabgen.fabrication.interference.bounds import (
    _bounds_from_heights,
    _corner_lower,
    _dot,
    _slab_bound,
)
from fabgen.fabrication.interference.broad import _box_gaps, box_pairs
from fabgen.fabrication.interference.exact import (
    _first_reach,
    _min_gap,
    _state_clearance,
    intersection_volumes,
)
from fabgen.fabrication.interference.pairs import HINGE_TOL, _contains, _find, _pair_keys
from fabgen.fabrication.interference.placed import Prepared, _place, _Placed

__all__ = ["PAIR_CHUNK", "StateResult", "sweep_state", "with_clearance"]


@dataclass(frozen=True)
class StateResult:
    """The collisions of one state (plain data; :func:`combine` makes the sweep of them).

    Attributes:
        angle: rad: crease fold angle of the state.
        pairs: ``(k, 2) int``: colliding pairs, volume pairs first then hinge pairs.
        overlap_mm3, overlap_exact, hinge: ``(k,)``: as in :class:`InterferenceResult`.
        overlap_upper_mm3: ``(k,)``: an upper bound of each volume (NaN for hinge pairs;
            ``inf`` where not computed, as the lower bound decided).
        clearance_mm: smallest distance of panels sharing no vertex (capped).
        extent_mm: ``(3,) float``: size of the panels' box.
        n_box_pairs, n_booleans: broad-phase pairs, exact intersections.
        clearance_pair: a pair at ``clearance_mm`` (None if not measured, or none is nearer
            than the cap).
        rot, t: ``(f, 3, 3)``, ``(f, 3)``: the panels' rigid motions (the caller's arrays,
            not copied: a sweep keeps many states).
    """

    angle: float
    pairs: np.ndarray
    overlap_mm3: np.ndarray
    overlap_exact: np.ndarray
    overlap_upper_mm3: np.ndarray
    hinge: np.ndarray
    clearance_mm: float
    extent_mm: np.ndarray
    n_box_pairs: int
    n_booleans: int
    rot: np.ndarray
    t: np.ndarray
    clearance_pair: tuple[int, int] | None = None

    @property
    def collides(self) -> bool:
        return len(self.pairs) > 0

    @property
    def mats(self) -> np.ndarray:
        """``(f, 3, 4)``: the panels' ``[R | t]`` (for exact volumes later)."""
        return np.concatenate([self.rot, self.t[..., None]], axis=-1)


#: Pairs tested together: the arrays of a chunk (``(12, 6, k)`` floats) stay in cache.
PAIR_CHUNK = 2048


def _decide_overlaps(
    prep: Prepared,
    st: _Placed,
    near: np.ndarray,
    radius: np.ndarray,
    tol_volume: float,
    clock: dict[str, float],
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Which pairs collide, in one pass per chunk of pairs: SAT, then numpy volume bounds
    on the pairs it keeps (from the same projections), manifold3d where they decide nothing.

    Args:
        near: ``(k, 2)`` pairs; radius: ``(k,)`` mm: the smaller panel's ball radius.

    Returns:
        The candidates left by the SAT ``(c, 2)``; their volumes ``(c,) float, mm^3``
        (exact, or a lower bound above ``tol_volume``, or an upper bound below it); ``(c,)
        bool`` which are exact; ``(c,)`` upper bounds (mm^3; ``inf`` where the lower bound
        decided, see :func:`_exact_overlaps`).
    """
    # margins over the bounds' round-off, so that only clear cases skip manifold3d
    hit_above, free_below = tol_volume * (1 + 1e-6) + 1e-9, tol_volume * (1 - 1e-6)
    # one face normal each way first (a fraction of the work): a pair it proves apart
    # (gap >= 0) has a non-positive SAT overlap, so the full test would drop it too
    start = time.perf_counter()
    ahead = st.facing_gap(near[:, 0], near[:, 1], 0.0) < 0.0
    near, radius = near[ahead], radius[ahead]
    clock["sat"] = clock.get("sat", 0.0) + time.perf_counter() - start
    cand, lower, upper = [np.zeros((0, 2), dtype=int)], [np.zeros(0)], [np.zeros(0)]
    for c in range(0, len(near), PAIR_CHUNK):
        start = time.perf_counter()
        part = near[c : c + PAIR_CHUNK]
        delta, g = st.axis_overlap(part[:, 0], part[:, 1])
        keep = _slab_bound(delta, radius[c : c + PAIR_CHUNK]) > tol_volume
        clock["sat"] = clock.get("sat", 0.0) + time.perf_counter() - start
        start = time.perf_counter()
        if keep.any():
            kept = part[keep]
            k = {n: tuple(x[..., keep] for x in v) if isinstance(v, tuple) else v[..., keep]
                 for n, v in g.items()}  # fmt: skip
            # a corner deep inside the other panel proves most collisions at once
            lo = _corner_lower(
                k["h_ab"], k["h_ba"], k["own_a"][1], k["own_b"][1],
                *[tuple(x[:, kept[:, c]] for x in prep.corners) for c in (0, 1)],
                16 * np.finfo(float).eps * k["scale"],
            )  # fmt: skip
            up = np.full(len(lo), np.inf)
            rest = lo <= hit_above
            if rest.any():
                k = {n: tuple(x[..., rest] for x in v) if isinstance(v, tuple) else v[..., rest]
                     for n, v in k.items()}  # fmt: skip
                lo[rest], up[rest] = _bounds_from_heights(
                    k["pa"], k["pb"], k["na"], k["nb"], k["h_ab"], k["h_ba"], k["own_a"][1],
                    k["own_b"][1], hit_above,
                )  # fmt: skip
            cand.append(kept)
            lower.append(lo)
            upper.append(up)
        clock["boolean"] = clock.get("boolean", 0.0) + time.perf_counter() - start
    start = time.perf_counter()
    pairs, low, up = np.concatenate(cand), np.concatenate(lower), np.concatenate(upper)
    exact = (low <= hit_above) & (up >= free_below)
    vol = np.where(up < free_below, up, low)
    vol[exact] = intersection_volumes(prep.solids, st.mats, pairs[exact])
    clock["boolean"] = clock.get("boolean", 0.0) + time.perf_counter() - start
    return pairs, vol, exact, np.where(exact, vol, up)


def sweep_state(
    prep: Prepared,
    rot: np.ndarray,
    t: np.ndarray,
    angle: float,
    rho: np.ndarray,
    *,
    tol_volume: float | None = None,
    search_length: float = 10.0,
    clock: dict[str, float] | None = None,
    clearance: bool = True,
    reach_hint: float | None = None,
    decide_only: bool = False,
    near_pair: tuple[int, int] | None = None,
) -> StateResult:
    """The collisions and clearance of one state.

    Args:
        rot, t: ``(f, 3, 3)``, ``(f, 3)``: the panels' rigid motions, mm.
        angle: rad: its crease fold angle.
        rho: ``(e,) float, rad``: signed fold of every edge.
        tol_volume: mm^3: a pair collides when its panels intersect by more than this
            (default: ``prep.tol_volume``, :func:`contact_tolerance`).
        clock: seconds per phase, added to.
        clearance: measure the clearance (else NaN, for :func:`with_clearance` later: a
            state that only decides a bisection step needs none).
        reach_hint: mm: the clearance of a neighbouring state, if known: the clearance's
            first broad phase reaches a little beyond it (:func:`_first_reach`). Without the
            clearance the broad phase reaches only as far as the boxes. The results do not
            depend on it.
        decide_only: only whether the state collides: with a hinge collision no pair is
            tested by volume (the result lists the hinge pairs alone; no clearance, no
            extent).
        near_pair: a pair sharing no vertex that is near in this state (e.g. a neighbouring
            state's ``clearance_pair``): its gap, measured first, bounds the clearance and
            its broad phase. The results do not depend on it.
    """
    clock = {} if clock is None else clock
    tol_volume = prep.tol_volume if tol_volume is None else float(tol_volume)
    start = time.perf_counter()
    pp, n_faces = prep.pairs, len(rot)
    rho_h = np.asarray(rho)[pp.hinge_edge]
    trim_h = prep.panels.trim_angle[pp.hinge_edge]
    hinge_hit = (rho_h < -(trim_h + HINGE_TOL)) | (rho_h >= np.pi - HINGE_TOL)
    if decide_only and hinge_hit.any():  # it collides: nothing else to decide
        return _hinge_only(rot, t, float(angle), pp.hinge[hinge_hit])
    st = _place(prep, rot, t)
    lo, hi = st.lo, st.hi
    size = float(st.scale.max()) + 1.0
    eps = 1e-9 * size
    seed = None
    if clearance and near_pair is not None:  # a gap measured first bounds the clearance
        solid: dict = {}
        gap = _min_gap(prep.solids, st, solid, *near_pair, max(search_length, 0.0))
        seed = (gap, near_pair, solid)
    # one broad phase for the overlaps and the clearance's first reach: the boxes grown by
    # it hold every pair whose boxes meet (a little wider, then the exact test)
    bound = None if seed is None else seed[0]
    first = _first_reach(st, search_length, reach_hint, bound) if clearance else 0.0
    grown = box_pairs(lo - (first / 2 + eps), hi + (first / 2 + eps))
    keys = _pair_keys(grown, n_faces)
    # hinge pairs are tested by neither the volumes nor the clearance: dropped first; the
    # touching pairs, left out of the clearance, are found by the same search
    out, at = _find(prep.out_keys, keys)
    free = ~(out & prep.out_hinge[at]) if len(prep.out_keys) else ~out
    grown, keys, touching = grown[free], keys[free], out[free]
    box_gap = _box_gaps(lo, hi, grown[:, 0], grown[:, 1])
    near_box = (box_gap[0] <= 2 * eps) & (box_gap[1] <= 2 * eps) & (box_gap[2] <= 2 * eps)
    meet = grown[near_box]
    clock["broad"] = clock.get("broad", 0.0) + time.perf_counter() - start

    start = time.perf_counter()
    i, j = meet[:, 0], meet[:, 1]
    # disjoint balls: nothing to test; the rest by the face normals
    reach = prep.radius[i] + prep.radius[j] + 4 * eps
    d = (st.centre[i] - st.centre[j]).T
    near = meet[_dot(d, d) <= reach**2]
    clock["broad"] = clock.get("broad", 0.0) + time.perf_counter() - start
    radius = np.minimum(prep.radius[near[:, 0]], prep.radius[near[:, 1]])
    cand, vol, exact, upper = _decide_overlaps(prep, st, near, radius, tol_volume, clock)
    hit = vol > tol_volume

    h_hit = np.flatnonzero(hinge_hit)
    start = time.perf_counter()
    pair = None
    if (hit & ~_contains(prep.out_keys, _pair_keys(cand, n_faces))).any():
        gap = 0.0
    elif clearance:
        gap, pair = _state_clearance(
            prep, st, eps, search_length, (first, grown, keys, box_gap, touching), seed
        )
    else:
        gap = float("nan")
    clock["clearance"] = clock.get("clearance", 0.0) + time.perf_counter() - start
    return StateResult(
        angle=float(angle),
        pairs=np.concatenate([cand[hit], pp.hinge[h_hit]]).astype(int),
        overlap_mm3=np.concatenate([vol[hit], np.full(len(h_hit), np.nan)]),
        overlap_exact=np.concatenate([exact[hit], np.zeros(len(h_hit), bool)]),
        overlap_upper_mm3=np.concatenate([upper[hit], np.full(len(h_hit), np.nan)]),
        hinge=np.concatenate([np.zeros(hit.sum(), bool), np.ones(len(h_hit), bool)]),
        clearance_mm=float(gap),
        extent_mm=hi.max(axis=0) - lo.min(axis=0),
        n_box_pairs=len(meet),
        n_booleans=int(exact.sum()),
        rot=st.rot,
        t=st.t,
        clearance_pair=pair,
    )


def _hinge_only(rot: np.ndarray, t: np.ndarray, angle: float, hinge: np.ndarray) -> StateResult:
    """A state decided by its hinge collisions ``(h, 2)`` alone: no pair tested by volume,
    the panels not even placed (its extent is NaN)."""
    h = len(hinge)
    return StateResult(
        angle=angle,
        pairs=hinge.astype(int),
        overlap_mm3=np.full(h, np.nan),
        overlap_exact=np.zeros(h, bool),
        overlap_upper_mm3=np.full(h, np.nan),
        hinge=np.ones(h, bool),
        clearance_mm=float("nan"),
        extent_mm=np.full(3, np.nan),
        n_box_pairs=0,
        n_booleans=0,
        rot=rot,
        t=t,
    )


def with_clearance(
    prep: Prepared,
    state: StateResult,
    search_length: float = 10.0,
    clock: dict[str, float] | None = None,
    near_pair: tuple[int, int] | None = None,
) -> StateResult:
    """The state with its clearance measured, if :func:`sweep_state` left it out (NaN).

    The panels are placed again from ``state.rot, state.t``, exactly as the sweep placed them, so
    the clearance is the one :func:`sweep_state` would have measured.

    Args:
        near_pair: as in :func:`sweep_state` (a pair sharing no vertex, near in this state):
            its gap, measured first, bounds the search. The clearance does not depend on it.
    """
    if not np.isnan(state.clearance_mm):
        return state
    start = time.perf_counter()
    st = _place(prep, state.rot, state.t)
    eps = 1e-9 * (float(st.scale.max()) + 1.0)
    seed = None
    if near_pair is not None:  # as sweep_state: a gap measured first bounds the clearance
        solid: dict = {}
        gap = _min_gap(prep.solids, st, solid, *near_pair, max(search_length, 0.0))
        seed = (gap, near_pair, solid)
    gap, pair = _state_clearance(prep, st, eps, search_length, seed=seed)
    if clock is not None:
        clock["clearance"] = clock.get("clearance", 0.0) + time.perf_counter() - start
    return replace(state, clearance_mm=float(gap), clearance_pair=pair)
