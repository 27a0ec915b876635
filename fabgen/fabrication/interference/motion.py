"""The interference sweep over a folding motion: every state of it, or the states it needs.

:func:`sweep` sweeps the given states of a motion and combines them. :func:`sweep_motion`
sweeps the motion states and the designed state, with the ends of the collision-free range
refined by bisection, whatever the motion's spacing. The designed state is always swept
(placed from the designed coordinates themselves), so the verdict on it does not depend on
how the motion is sampled; each state is swept once (:func:`sweep_state`) and the states
combined.
"""

from __future__ import annotations

import time
from dataclasses import replace
from threading import Event
from typing import Any

import numpy as np

from fabgen.fabrication.interference.pairs import hinge_fold_angles
from fabgen.fabrication.interference.placed import Prepared, prepare
from fabgen.fabrication.interference.result import InterferenceResult, combine
from fabgen.fabrication.interference.state import sweep_state, with_clearance
from fabgen.fabrication.panels import PanelSolids, face_transforms
from fabgen.fabrication.threads import run_parts, sweep_threads
from fabgen.geometry.mesh import CreasePattern, Motion
from fabgen.kinematics.assembly import motion_solver

__all__ = ["REFINE_BATCH", "REFINE_TOL_DEG", "sweep", "sweep_motion"]


def sweep(
    panels: PanelSolids,
    cp: CreasePattern,
    rot: np.ndarray,
    t: np.ndarray,
    angles: np.ndarray,
    *,
    tol_volume: float | None = None,
    designed_angle: float,
    search_length: float = 10.0,
    fold_angle: np.ndarray | None = None,
    prepared: Prepared | None = None,
) -> InterferenceResult:
    """Collisions of the thick panels in every state of a motion.

    Args:
        panels: the panels (:func:`panel_solids`), ``vertices (f, 8, 3)`` in crease-pattern
            coordinates.
        cp: their crease pattern.
        rot, t: ``(s, f, 3, 3)`` and ``(s, f, 3)``: rigid motion of every panel into every
            state (:func:`face_transforms`), ``x = R x_cp + t``, mm.
        angles: ``(s,) float, rad``: crease fold angle (magnitude) of each state.
        tol_volume: mm^3: a pair collides when its panels intersect by more than this
            (default: :func:`contact_tolerance` of the panels).
        designed_angle: rad: crease fold angle (magnitude) of the designed state.
        search_length: mm: how far the clearance is searched (values are capped there).
        fold_angle: ``(s, e) float, rad``: signed fold of every edge in every state, if known
            (e.g. ``Motion.fold_angle``); measured from ``rot`` otherwise.
        prepared: :func:`prepare` of ``panels, cp``, if already built.

    Returns:
        The collisions, the clearance per state, the collision-free range around the design
        and the folded extent (see :class:`InterferenceResult`). The hinge rule for
        neighbours across a crease: they collide when ``rho_e < -(trim_angle[e] + 1e-9)``
        (mountain, the backs close past the trim) or ``rho_e >= pi - 1e-9`` (valley, the
        fronts meet); see the module docstring.
    """
    start_all = time.perf_counter()
    angles = np.asarray(angles, dtype=float)
    n_states = rot.shape[0]
    if len(angles) != n_states:
        raise ValueError(f"{len(angles)} angles for {n_states} states")
    start = time.perf_counter()
    prep = prepare(panels, cp) if prepared is None else prepared
    if tol_volume is not None:
        prep = replace(prep, tol_volume=float(tol_volume))
    clock = {"build": time.perf_counter() - start}
    rho = hinge_fold_angles(cp, rot) if fold_angle is None else np.asarray(fold_angle)
    states = [
        sweep_state(prep, rot[s], t[s], angles[s], rho[s], search_length=search_length,
                    clock=clock)
        for s in range(n_states)
    ]  # fmt: skip
    result = combine(prep, states, designed_angle, search_length, clock)
    result.timings_s["total"] = round(time.perf_counter() - start_all, 6)
    return result


#: Degrees of crease fold to which the ends of the collision-free range are pinned down by
#: bisection, whatever the spacing of the motion states.
REFINE_TOL_DEG = 0.01


#: Bisection steps whose candidate states are solved in one batch (``2^n - 1`` states; the
#: solver's cost is mostly per call, the panels' motions are fitted only for states visited).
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


class _States:
    """The states of one sweep: placed in batches (the motion solved once per batch), each
    swept once, kept by angle (rad). A state solved here holds its vertices until it is
    swept: its panels' motions are fitted then (:func:`face_transforms` fits each state on
    its own, so the same numbers), and not at all for the states the bisection skips."""

    def __init__(
        self,
        cp: CreasePattern,
        prep: Prepared,
        clock: dict[str, float],
        coefficients: np.ndarray | None = None,
    ) -> None:
        self.cp, self.prep, self.clock = cp, prep, clock
        self.solve = motion_solver(cp, coefficients)
        self.placed: dict[float, tuple] = {}
        self.swept: dict[float, Any] = {}
        self.decided: dict[float, tuple] = {}  # only decided (hinge hits): swept again if kept
        self.last: float | None = None  # the clearance last measured: the next one is near it
        self.last_pair: tuple[int, int] | None = None  # and its pair

    def place(self, at, motion=None, transforms=None) -> None:
        """Place the states at angles ``at`` not yet placed (solving their motion)."""
        new = [a for a in dict.fromkeys(float(a) for a in at)
               if a not in self.placed and a not in self.swept]  # fmt: skip
        if not new:
            return
        if motion is None:  # solved here: fitted when swept (rot None, tr the vertices)
            motion = self.solve(np.array(new))
            driver, rho = np.abs(motion.driver_angle), motion.fold_angle
            for k, a in enumerate(new):  # copies: the states skipped are freed with them
                self.placed[a] = (None, np.array(motion.vertices[k]), float(driver[k]),
                                  np.array(rho[k]))  # fmt: skip
            return
        rot, tr = transforms or face_transforms(self.cp.vertices_2d, self.cp.faces, motion.vertices)
        driver, rho = np.abs(motion.driver_angle), motion.fold_angle
        for k, a in enumerate(new):  # the caller's arrays, as they are
            self.placed[a] = (rot[k], tr[k], float(driver[k]), rho[k])

    def _fitted(self, entry: tuple) -> tuple:
        """A placed state with its panels' motions (fitted now if only solved)."""
        rot, tr, angle, rho = entry
        if rot is None:
            rot, tr = face_transforms(self.cp.vertices_2d, self.cp.faces, tr[None])
            rot, tr = rot[0], tr[0]
        return rot, tr, angle, rho

    def forget(self) -> None:
        """Drop the states placed but not swept (the bisection's others)."""
        self.placed.clear()

    def state(self, a: float, clearance: bool = True):
        """The state at ``a`` swept (with its clearance, or only decided)."""
        a = float(a)
        if a in self.decided:  # kept: swept in full
            self.placed[a] = self.decided.pop(a)
            del self.swept[a]
        if a not in self.swept:
            rot, tr, angle, rho = self._fitted(self.placed.pop(a))
            res = sweep_state(self.prep, rot, tr, angle, rho, clock=self.clock,
                              clearance=clearance, reach_hint=self.last,
                              decide_only=not clearance, near_pair=self.last_pair)  # fmt: skip
            if not clearance and res.hinge.any():
                self.decided[a] = (rot, tr, angle, rho)
            if clearance:
                self.last = res.clearance_mm
                self.last_pair = res.clearance_pair or self.last_pair
            self.swept[a] = res
        elif clearance:  # seeded by the nearest state's pair: a search of a few pairs
            self.swept[a] = with_clearance(self.prep, self.swept[a], clock=self.clock,
                                           near_pair=self._near_pair(a))  # fmt: skip
        return self.swept[a]

    def sweep_runs(self, at: np.ndarray, threads: int) -> list:
        """The states at ``at`` (rad, ascending) swept with their clearance, as :meth:`state`
        sweeps them, in up to ``threads`` contiguous runs side by side (:func:`run_parts`);
        each run seeds its clearance searches along itself, which sets only the work."""
        todo = [a for a in dict.fromkeys(float(a) for a in at) if a not in self.swept]
        runs = [todo[r[0] : r[-1] + 1] for r in np.array_split(np.arange(len(todo)), threads)
                if len(r)]  # fmt: skip
        entries = {a: self.placed.pop(a) for a in todo}
        seeds = [(self.last, self.last_pair)] + [(None, None)] * (len(runs) - 1)

        def run(part: tuple, stop: Event) -> tuple:
            angles, (last, pair) = part
            clock: dict[str, float] = {}
            done = {}
            for a in angles:
                if stop.is_set():
                    break
                rot, tr, angle, rho = self._fitted(entries[a])
                res = sweep_state(self.prep, rot, tr, angle, rho, clock=clock,
                                  reach_hint=last, near_pair=pair)  # fmt: skip
                last, pair = res.clearance_mm, res.clearance_pair or pair
                done[a] = res
            return done, clock, last, pair

        for done, clock, last, pair in run_parts(run, list(zip(runs, seeds, strict=True))):
            self.swept.update(done)
            for k, v in clock.items():
                self.clock[k] = self.clock.get(k, 0.0) + v
            self.last, self.last_pair = last, pair or self.last_pair
        return [self.swept[float(a)] for a in at]

    def _near_pair(self, a: float) -> tuple[int, int] | None:
        """The clearance pair of the swept state nearest ``a`` (rad) that has one."""
        near = [(abs(b - a), b) for b, r in self.swept.items() if r.clearance_pair is not None]
        return self.swept[min(near)[1]].clearance_pair if near else None


def sweep_motion(
    cp: CreasePattern,
    panels: PanelSolids,
    angles: np.ndarray,
    own: Motion | None = None,
    own_transforms: tuple[np.ndarray, np.ndarray] | None = None,
    coefficients: np.ndarray | None = None,
) -> InterferenceResult:
    """The interference sweep over the motion states and the designed state, with the
    collision-free range's ends refined by bisection between the last free and the first
    colliding state, to ``REFINE_TOL_DEG``.

    The designed state is always swept (placed from the designed coordinates themselves), so
    the verdict on it does not depend on how the motion is sampled. The panels' solids are
    built once, and every state is swept once: the bisection's states are kept and merged
    with the coarse ones, in angle order. The motion is solved in batches (all states one
    bisection might visit in ``REFINE_BATCH`` steps at once), the sweep only for the states
    it visits. The bisection's states decide only whether they collide: the clearance is
    measured only for the two that end it, which the result keeps (:func:`with_clearance`),
    their broad phase reaches only the boxes, and a hinge collision decides one before any
    pair is tested (the colliding end is then swept again in full); a measured state's
    clearance search reaches first a little beyond the last clearance found
    (``reach_hint``), which sets only the work, not the figures.

    Args:
        angles: ``(s,) rad``: crease fold angles (magnitudes) of the motion states.
        own: the motion at ``angles``, if the caller has it (else it is solved).
        own_transforms: :func:`face_transforms` of ``own``'s states, if the caller has them.
        coefficients: ``(e,)``: the fold coefficients signed as the panels' builder takes
            them (``sign(driver fold) * structure_coefficients(cp)``, e.g.
            ``Fabrication.coefficients``), if the caller has them: the bisection's motion
            is then solved without working them out again (the same numbers).
    """
    designed = abs(float(cp.fold_angle[cp.driver_edge]))
    prep = prepare(panels, cp)
    clock: dict[str, float] = {}
    sign = float(np.sign(cp.fold_angle[cp.driver_edge]))
    # sign * (sign * c) is c exactly: the solver's own coefficients, bit for bit
    unsigned = None if coefficients is None else sign * np.asarray(coefficients, dtype=float)
    sts = _States(cp, prep, clock, unsigned)
    same = own is not None and np.array_equal(
        np.asarray(angles, dtype=float), np.abs(own.driver_angle)
    )
    place, state = sts.place, sts.state

    distinct = len(set(np.asarray(angles, dtype=float).tolist())) == len(angles)
    reuse = same and distinct
    place(angles, own if reuse else None, own_transforms if reuse else None)
    if designed not in sts.placed:
        rot, tr = face_transforms(cp.vertices_2d, cp.faces, cp.vertices_3d[None])
        sts.placed[designed] = (rot[0], tr[0], designed, cp.fold_angle)
    coarse_at = np.unique(np.append(np.asarray(angles, dtype=float), designed))
    coarse = combine(prep, sts.sweep_runs(coarse_at, sweep_threads()), designed, clock=clock)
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
            if state(mid, clearance=False).collides:  # only the kept ends are measured
                bad = mid
            else:
                good = mid
        extra += [good, bad]
        sts.forget()
    if not extra:
        return coarse
    at = np.unique(np.concatenate([coarse_at, extra]))
    place(at)
    return combine(prep, [state(a) for a in at], designed, clock=clock)
