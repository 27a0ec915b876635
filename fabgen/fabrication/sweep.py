"""The interference sweep over a folding motion, with the ends of the collision-free range
refined by bisection, whatever the motion's spacing.

The designed state is always swept (placed from the designed coordinates themselves), so
the verdict on it does not depend on how the motion is sampled; each state is swept once
(:func:`fabgen.fabrication.interference.sweep_state`) and the states combined.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from fabgen.fabrication.interference import InterferenceResult, combine, prepare, sweep_state
from fabgen.fabrication.panels import PanelSolids, face_transforms
from fabgen.geometry.mesh import CreasePattern, Motion
from fabgen.kinematics.assembly import motion_solver

__all__ = ["REFINE_BATCH", "REFINE_TOL_DEG", "sweep_motion"]


#: Degrees of crease fold to which the ends of the collision-free range are pinned down by
#: bisection, whatever the spacing of the motion states.
REFINE_TOL_DEG = 0.01


#: Bisection steps whose candidate states are placed in one batch (``2^n - 1`` states).
REFINE_BATCH = 3


def _bisection_mids(good: float, bad: float, depth: int) -> list[float]:
    """Every midpoint the bisection of ``[good, bad]`` can visit in ``depth`` steps."""
    if depth == 0:
        return []
    mid = 0.5 * (good + bad)
    return [mid, *_bisection_mids(good, mid, depth - 1), *_bisection_mids(mid, bad, depth - 1)]


def _refine_steps(good: float, bad: float) -> int:
    """Bisection steps that bring ``[good, bad]`` (rad) under ``REFINE_TOL_DEG``."""
    width = abs(np.degrees(bad - good))
    return max(0, int(np.ceil(np.log2(width / REFINE_TOL_DEG)))) if width > 0 else 0


def sweep_motion(
    cp: CreasePattern, panels: PanelSolids, angles: np.ndarray, own: Motion | None = None
) -> InterferenceResult:
    """The interference sweep over the motion states and the designed state, with the
    collision-free range's ends refined by bisection between the last free and the first
    colliding state, to ``REFINE_TOL_DEG``.

    The designed state is always swept (placed from the designed coordinates themselves), so
    the verdict on it does not depend on how the motion is sampled. The panels' solids are
    built once, and every state is swept once: the bisection's states are kept and merged
    with the coarse ones, in angle order. The motion is solved in batches (all states one
    bisection might visit in ``REFINE_BATCH`` steps at once), the sweep only for the states
    it visits.

    Args:
        angles: ``(s,) rad``: crease fold angles (magnitudes) of the motion states.
        own: the motion at ``angles``, if the caller has it (else it is solved).
    """
    designed = abs(float(cp.fold_angle[cp.driver_edge]))
    prep = prepare(panels, cp)
    clock: dict[str, float] = {}
    placed: dict[float, tuple] = {}
    swept: dict[float, Any] = {}
    solve = motion_solver(cp)
    same = own is not None and np.array_equal(
        np.asarray(angles, dtype=float), np.abs(own.driver_angle)
    )

    def place(at, motion=None) -> None:
        new = [a for a in dict.fromkeys(float(a) for a in at) if a not in placed and a not in swept]
        if new:
            motion = solve(np.array(new)) if motion is None else motion
            rot, tr = face_transforms(cp.vertices_2d, cp.faces, motion.vertices)
            driver, rho = np.abs(motion.driver_angle), motion.fold_angle
            for k, a in enumerate(new):
                placed[a] = (rot[k], tr[k], float(driver[k]), rho[k])

    def state(a: float):
        a = float(a)
        if a not in swept:
            rot, tr, angle, rho = placed.pop(a)
            swept[a] = sweep_state(prep, rot, tr, angle, rho, clock=clock)
        return swept[a]

    distinct = len(set(np.asarray(angles, dtype=float).tolist())) == len(angles)
    place(angles, own if same and distinct else None)
    if designed not in placed:
        rot, tr = face_transforms(cp.vertices_2d, cp.faces, cp.vertices_3d[None])
        placed[designed] = (rot[0], tr[0], designed, cp.fold_angle)
    coarse_at = np.unique(np.append(np.asarray(angles, dtype=float), designed))
    coarse = combine(prep, [state(a) for a in coarse_at], designed, clock=clock)
    extra = []
    free = coarse.collision_free_range_deg
    for side, end in (("below", 0), ("above", 1)):
        hit = coarse.first_collision[side]
        if hit is None or free is None:
            continue
        good, bad = np.radians(free[end]), np.radians(hit["angle_deg"])
        steps = _refine_steps(good, bad)
        for step in range(steps):
            if step % REFINE_BATCH == 0:
                place(_bisection_mids(good, bad, min(REFINE_BATCH, steps - step)))
            mid = 0.5 * (good + bad)
            if state(mid).collides:
                bad = mid
            else:
                good = mid
        extra += [good, bad]
    if not extra:
        return coarse
    at = np.unique(np.concatenate([coarse_at, extra]))
    place(at)
    return combine(prep, [state(a) for a in at], designed, clock=clock)
