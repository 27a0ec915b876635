"""The sweep of any list of states (:class:`InterferenceResult`) and its report entries.

:func:`combine` orders the states by angle, finds the collision-free run around the designed
angle and the first collision on either side (its volumes made exact where they choose the
worst pair), and gathers the colliding pairs; :func:`to_report` makes them JSON-ready.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from fabgen.fabrication.interference.bounds import overlap_bounds
from fabgen.fabrication.interference.exact import intersection_volumes
from fabgen.fabrication.interference.placed import Prepared, _place
from fabgen.fabrication.interference.state import StateResult
from fabgen.gc_pause import gc_paused

__all__ = ["InterferenceResult", "combine", "free_runs", "to_report", "worst_pair"]


@dataclass(frozen=True)
class InterferenceResult:
    """Collisions of the panels over a sweep of states (plain data).

    Attributes:
        angles_deg: ``(s,) float``: crease fold angle of each state.
        designed_angle_deg: crease fold angle of the designed state.
        colliding_pairs: ``(k, 3) int``: ``[state, face_a, face_b]``, ``face_a < face_b``,
            sorted.
        overlap_mm3: ``(k,) float``: intersection volume of each colliding pair (NaN for
            hinge pairs, judged by the hinge rule): exact where ``overlap_exact``, else a
            lower bound above ``tol_volume`` (a deep corner's, or :func:`overlap_bounds`)
            that proved the collision; exact in the states of ``first_collision`` where
            they choose its pair.
        overlap_exact: ``(k,) bool``: the volume is manifold3d's exact one.
        hinge_collision: ``(k,) bool``: the pair was judged by the hinge rule.
        collides: ``(s,) bool``: some pair collides in the state.
        min_clearance_mm: ``(s,) float``: smallest distance between two panels that share no
            vertex (exact, capped at ``search_length_mm``; 0 where two of them touch or
            intersect).
        search_length_mm: the cap of the clearance search.
        collision_free_range_deg: ``(lo, hi)``: the longest run of consecutive stored states
            without a collision whose angles contain the designed angle; None if there is
            none. Conservative: it ends at stored states, never between a free state and a
            colliding one.
        first_collision: ``{"below": c, "above": c}``, ``c`` None or ``{"angle_deg",
            "faces": [a, b], "kind": "hinge" | "overlap"}``: the colliding state nearest the
            range on each side (its pair of largest overlap, hinge pairs first).
        folded_state: index of the most folded state of the range (None without a range).
        folded_extent_mm: ``(3,) float``: size of the panels' axis-aligned box in that state,
            in the coordinates of the states (None without a range).
        folded_volume_cm3: volume of that box (None without a range).
        n_box_pairs: ``(s,) int``: pairs left by the broad phase (hinge pairs excluded).
        n_booleans: ``(s,) int``: exact intersections computed (manifold3d).
        timings_s: seconds per phase (summed over the threads that swept states side by side).
        tol_volume_mm3: the contact tolerance the pairs were judged with (mm^3).
    """

    angles_deg: np.ndarray
    designed_angle_deg: float
    colliding_pairs: np.ndarray
    overlap_mm3: np.ndarray
    overlap_exact: np.ndarray
    hinge_collision: np.ndarray
    collides: np.ndarray
    min_clearance_mm: np.ndarray
    search_length_mm: float
    collision_free_range_deg: tuple[float, float] | None
    first_collision: dict[str, dict[str, Any] | None]
    folded_state: int | None
    folded_extent_mm: np.ndarray | None
    folded_volume_cm3: float | None
    n_box_pairs: np.ndarray
    n_booleans: np.ndarray
    timings_s: dict[str, float]
    tol_volume_mm3: float = float("nan")


def free_runs(free: np.ndarray) -> list[tuple[int, int]]:
    """Runs ``(i, j)`` (inclusive) of consecutive True in ``free``, in order."""
    k = len(free)
    runs, start = [], None
    for i in range(k + 1):
        if i < k and free[i]:
            start = i if start is None else start
        elif start is not None:
            runs.append((start, i - 1))
            start = None
    return runs


def _run_containing(free: np.ndarray, angles: np.ndarray, designed: float) -> tuple[int, int]:
    """Indices ``(i, j)`` (sorted order) of the free run around ``designed``; ``(-1, -1)``."""
    tol = 1e-12 * max(1.0, abs(designed))
    for i, j in free_runs(free):
        if angles[i] - tol <= designed <= angles[j] + tol:
            return i, j
    return -1, -1


def worst_pair(state: int, pairs: np.ndarray, overlap: np.ndarray, hinge: np.ndarray) -> int:
    """The row of ``pairs`` (``[state, a, b]``) of a state's worst collision: hinge pairs
    first (their overlap is NaN), then the largest overlap volume."""
    here = np.flatnonzero(pairs[:, 0] == state)
    key = np.where(hinge[here], np.inf, overlap[here])
    return int(here[int(np.argmax(key))])


def _collision_info(
    state: int, angles_deg: np.ndarray, pairs: np.ndarray, overlap: np.ndarray, hinge: np.ndarray
) -> dict[str, Any]:
    k = worst_pair(state, pairs, overlap, hinge)
    return {
        "angle_deg": float(angles_deg[state]),
        "faces": [int(pairs[k, 1]), int(pairs[k, 2])],
        "kind": "hinge" if hinge[k] else "overlap",
    }


def _exact_overlaps(prep: Prepared, state: StateResult) -> StateResult:
    """The state with exact volumes (manifold3d) where they choose its largest overlap.

    Hinge pairs come first in ``first_collision``, so with one the volumes choose nothing;
    otherwise every pair whose upper bound reaches the largest lower bound is computed (the
    others are smaller than the largest, ties included).
    """
    if state.hinge.any():
        return state
    upper = state.overlap_upper_mm3.copy()
    unknown = np.flatnonzero(~np.isfinite(upper))  # decided by the lower bound alone
    if len(unknown):
        i, j = state.pairs[unknown, 0], state.pairs[unknown, 1]
        verts = _place(prep, state.rot, state.t).verts  # (8, 3, f): as the sweep placed them
        pa, pb = np.moveaxis(verts[..., i], -1, 0), np.moveaxis(verts[..., j], -1, 0)
        upper[unknown] = overlap_bounds(pa, pb)[1]
    # the margin covers the bounds' round-off
    todo = ~state.overlap_exact & (upper >= state.overlap_mm3.max() * (1 - 1e-6))
    if not todo.any():
        return state
    vol, exact = state.overlap_mm3.copy(), state.overlap_exact.copy()
    vol[todo] = intersection_volumes(prep.solids, state.mats, state.pairs[todo])
    exact[todo] = True
    return replace(
        state, overlap_mm3=vol, overlap_exact=exact, n_booleans=state.n_booleans + todo.sum()
    )


def combine(
    prep: Prepared,
    states: list[StateResult],
    designed_angle: float,
    search_length: float = 10.0,
    clock: dict[str, float] | None = None,
) -> InterferenceResult:
    """The sweep of the given states, in their order (:class:`InterferenceResult`).

    In the two states of ``first_collision`` the volumes that may be the largest are made
    exact (its pair of largest overlap is chosen by them; none with a hinge collision).
    """
    clock = dict(clock or {})
    angles = np.array([s.angle for s in states], dtype=float)
    collides = np.array([s.collides for s in states], dtype=bool)
    by_angle = np.argsort(angles, kind="stable")
    angles_deg = np.degrees(angles)
    i, j = _run_containing(~collides[by_angle], angles[by_angle], float(designed_angle))
    if i >= 0:
        rng: tuple[float, float] | None = (
            float(angles_deg[by_angle[i]]),
            float(angles_deg[by_angle[j]]),
        )
        below, above = by_angle[:i][collides[by_angle[:i]]], by_angle[j + 1 :]
        above = above[collides[above]]
        folded: int | None = int(by_angle[j])
    else:
        rng, folded = None, None
        side = angles[by_angle] < designed_angle
        below = by_angle[side][collides[by_angle[side]]]
        above = by_angle[~side][collides[by_angle[~side]]]
    nearest = {"below": int(below[-1]) if len(below) else None,
               "above": int(above[0]) if len(above) else None}  # fmt: skip
    start = time.perf_counter()
    states = list(states)
    for k in nearest.values():
        if k is not None:
            states[k] = _exact_overlaps(prep, states[k])
    clock["boolean"] = clock.get("boolean", 0.0) + time.perf_counter() - start

    rows = [np.column_stack([np.full(len(s.pairs), k), s.pairs]) for k, s in enumerate(states)]
    col = np.concatenate(rows).astype(int) if rows else np.zeros((0, 3), int)
    overlap = np.concatenate([s.overlap_mm3 for s in states]) if states else np.zeros(0)
    exact = np.concatenate([s.overlap_exact for s in states]) if states else np.zeros(0, bool)
    hinge = np.concatenate([s.hinge for s in states]) if states else np.zeros(0, bool)
    order = np.lexsort((col[:, 2], col[:, 1], col[:, 0]))
    col, overlap, exact, hinge = col[order], overlap[order], exact[order], hinge[order]
    first: dict[str, dict[str, Any] | None] = {
        side: None if k is None else _collision_info(k, angles_deg, col, overlap, hinge)
        for side, k in nearest.items()
    }
    extent = None if folded is None else states[folded].extent_mm
    return InterferenceResult(
        angles_deg=angles_deg,
        designed_angle_deg=float(np.degrees(designed_angle)),
        colliding_pairs=col,
        overlap_mm3=overlap,
        overlap_exact=exact,
        hinge_collision=hinge,
        collides=collides,
        min_clearance_mm=np.array([s.clearance_mm for s in states], dtype=float),
        search_length_mm=float(search_length),
        collision_free_range_deg=rng,
        first_collision=first,
        folded_state=folded,
        folded_extent_mm=extent,
        folded_volume_cm3=None if extent is None else float(np.prod(extent) / 1000.0),
        n_box_pairs=np.array([s.n_box_pairs for s in states], dtype=int),
        n_booleans=np.array([s.n_booleans for s in states], dtype=int),
        timings_s={k: round(v, 6) for k, v in clock.items()},
        tol_volume_mm3=float(prep.tol_volume),
    )


def to_report(result: InterferenceResult) -> dict[str, Any]:
    """The interference entries of ``report.json`` (JSON-ready: lists, floats, None)."""
    rng = result.collision_free_range_deg
    # one list per colliding pair (a quarter million at 10,000 panels), none in a cycle: made
    # by numpy, with no collection scanning the heap meanwhile (a Python loop: 10x slower)
    with gc_paused():
        pairs = np.asarray(result.colliding_pairs, dtype=np.int64).tolist()
    return {
        "collision_free_range_deg": None if rng is None else [rng[0], rng[1]],
        "first_collision": {
            k: (None if v is None else dict(v)) for k, v in result.first_collision.items()
        },  # fmt: skip
        "min_clearance_mm": [float(c) for c in result.min_clearance_mm],
        "interference_states_deg": [float(a) for a in result.angles_deg[result.collides]],
        "colliding_pairs": pairs,
        "folded_extent_mm": None
        if result.folded_extent_mm is None
        else [float(x) for x in result.folded_extent_mm],
        "folded_volume_cm3": result.folded_volume_cm3,
    }
