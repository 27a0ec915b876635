"""Can the thick panels be built? The verdict on a design's fabrication, with checked fixes.

A design is *buildable* when its thick panels, as made, are collision-free in the designed
state (which the interference sweep always includes) and can be trimmed for the designed
fold. Where they are not, the fix offered is one the sweep has verified: the largest panel
thickness found (by bisection, each try swept in the designed state) at which the designed
state is collision-free. Nothing here is estimated: every thickness named was swept.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from fabgen.fabrication.glue import GlueSides
from fabgen.fabrication.panels import PanelSolids, face_transforms, trim_cap
from fabgen.geometry.mesh import CreasePattern

if TYPE_CHECKING:  # the sweep needs manifold3d; the trim (fabgen check) must not load it
    from fabgen.fabrication.interference import InterferenceResult, StateResult

__all__ = [
    "Verdict",
    "designed_collision",
    "cap_reaching_thickness",
    "designed_state",
    "free_runs_deg",
    "largest_free_thickness",
    "verdict",
]

#: Halvings of the thickness tried before no thickness is taken to work.
HALVINGS = 10

#: Bisection steps between the thickest free try and the thinnest colliding one.
BISECTIONS = 8


def designed_state(cp: CreasePattern, panels: PanelSolids) -> StateResult:
    """The collisions of ``panels`` in the designed state (no clearance search)."""
    from fabgen.fabrication.interference import prepare, sweep_state

    rot, tr = face_transforms(cp.vertices_2d, cp.faces, cp.vertices_3d[None])
    designed = abs(float(cp.fold_angle[cp.driver_edge]))
    return sweep_state(
        prepare(panels, cp), rot[0], tr[0], designed, cp.fold_angle, search_length=0.0
    )


def _round_down(x: float) -> float:
    """``x`` cut to two significant digits (a thickness a maker can buy or set)."""
    scale = 10.0 ** (math.floor(math.log10(x)) - 1)
    return math.floor(x / scale) * scale


def _largest_passing(passes: Callable[[float], bool], above: float, bisections: int):
    """The largest thickness found under ``above`` (mm, which fails) that ``passes``: halve
    until one does (``HALVINGS`` at most), bisect between it and the last failing one, then
    take it cut to two significant digits where that passes too. None where no halving
    passes; every value returned has passed."""
    hi, lo = above, None
    for _ in range(HALVINGS):
        t = hi / 2
        if passes(t):
            lo = t
            break
        hi = t
    if lo is None:
        return None
    for _ in range(bisections):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if passes(mid) else (lo, mid)
    nice = _round_down(lo)
    return nice if nice > 0 and passes(nice) else lo


def largest_free_thickness(
    cp: CreasePattern, make: Callable[[float], PanelSolids], thickness: float
) -> float | None:
    """The largest thickness found under ``thickness`` whose panels are collision-free in
    the designed state, every candidate swept there (:func:`_largest_passing`,
    ``BISECTIONS`` steps).

    Args:
        make: the panels at a thickness (mm), as the pipeline builds them.
        thickness: mm, a thickness whose panels collide.

    Returns:
        mm, a thickness verified free; None where none down to ``thickness / 2^HALVINGS``
        is (the panels' surface itself meets in the designed state).
    """
    return _largest_passing(
        lambda t: not designed_state(cp, make(t)).collides, thickness, BISECTIONS
    )


def cap_reaching_thickness(
    cp: CreasePattern,
    coefficients: np.ndarray,
    gap: float,
    fold: float,
    thickness: float,
    glue: GlueSides | None = None,
) -> float | None:
    """The largest thickness found under ``thickness`` whose panels can be trimmed for
    ``fold`` rad (their glue sides too, ``glue``); None where none down to
    ``thickness / 2^HALVINGS`` can. The trim is cheap: twice the bisection steps."""
    return _largest_passing(
        lambda t: trim_cap(cp, coefficients, t, gap, fold, glue) >= fold,
        thickness,
        2 * BISECTIONS,
    )


def free_runs_deg(result: InterferenceResult) -> list[tuple[float, float]]:
    """Runs of consecutive swept states without a collision, ``(lo, hi)`` in degrees."""
    from fabgen.fabrication.interference import free_runs

    order = np.argsort(result.angles_deg, kind="stable")
    angles = result.angles_deg[order]
    return [(float(angles[i]), float(angles[j])) for i, j in free_runs(~result.collides[order])]


@dataclass(frozen=True)
class Verdict:
    """The fabrication verdict (plain data).

    Attributes:
        buildable: the panels as made are collision-free in the designed state.
        problems: one sentence per problem, naming the key to change and a verified fix.
        designed_collision: ``{"faces": [a, b], "kind": "overlap" | "hinge", "overlap_mm3",
            "pairs"}`` of the designed state's largest collision; None where it is free.
        largest_free_thickness_mm: the verified thickness, where the design collides (None
            where it does not, or where no thickness tried is free).
    """

    buildable: bool
    problems: list[str] = field(default_factory=list)
    designed_collision: dict[str, Any] | None = None
    largest_free_thickness_mm: float | None = None

    def to_report(self) -> dict[str, Any]:
        """The entries of ``report.json``."""
        out: dict[str, Any] = {
            "buildable": self.buildable,
            "fabrication_problems": list(self.problems),
            "designed_collision": self.designed_collision,
        }
        if not self.buildable:
            out["largest_collision_free_thickness_mm"] = self.largest_free_thickness_mm
        return out


def designed_collision(result: InterferenceResult) -> dict[str, Any] | None:
    """The designed state's worst collision in the sweep (which holds that state):
    ``{"faces", "kind", "overlap_mm3", "pairs"}``; None where it is collision-free."""
    from fabgen.fabrication.interference import worst_pair

    (state,) = np.flatnonzero(result.angles_deg == result.designed_angle_deg)
    rows = result.colliding_pairs[:, 0] == state
    if not rows.any():
        return None
    k = worst_pair(state, result.colliding_pairs, result.overlap_mm3, result.hinge_collision)
    hinge = bool(result.hinge_collision[k])
    return {
        "faces": [int(x) for x in result.colliding_pairs[k, 1:]],
        "kind": "hinge" if hinge else "overlap",
        "overlap_mm3": None if hinge else float(result.overlap_mm3[k]),
        "pairs": int(rows.sum()),
    }


def _runs_text(runs: list[tuple[float, float]]) -> str:
    if not runs:
        return "no swept state of the motion is collision-free"
    spans = ", ".join(f"{lo:.4g} to {hi:.4g}" for lo, hi in runs)
    return f"the motion is collision-free only from {spans} degrees"


def verdict(
    cp: CreasePattern,
    result: InterferenceResult,
    thickness: float,
    cap_deg: float,
    make: Callable[[float], PanelSolids],
) -> Verdict:
    """The verdict on the swept design, with a verified fix where it is not buildable.

    Args:
        result: the sweep (it holds the designed state).
        thickness: mm, the configured thickness. cap_deg: the trim fold of the panels.
        make: the panels at a thickness, as the pipeline builds them.
    """
    hit = designed_collision(result)
    if hit is None:
        return Verdict(True)
    angle = result.designed_angle_deg
    a, b = hit["faces"]
    if hit["kind"] == "hinge":
        what = (
            f"panels {a} and {b} close past their hinge trim: {thickness:g} mm panels can be "
            f"trimmed for {cap_deg:.1f} degrees of fold at most, short of the designed "
            f"{angle:.4g}"
        )
    else:
        what = f"panels {a} and {b} overlap by {hit['overlap_mm3']:.3g} mm3"
    if hit["pairs"] > 1:
        what += f" ({hit['pairs'] - 1} more colliding pairs)"
    fix = largest_free_thickness(cp, make, thickness)
    if fix is None:
        advice = (
            f"no thickness down to {thickness / 2**HALVINGS:.2g} mm is collision-free there, "
            "so the panels' surface itself meets: change the pattern (widths, fold angle "
            "or curve)"
        )
    else:
        advice = f"{fix:g} mm panels are collision-free in the designed state (swept)"
    text = (
        f"fabrication.thickness: the {thickness:g} mm panels collide in the designed state "
        f"({angle:.4g} deg): {what}; {_runs_text(free_runs_deg(result))}; {advice}"
    )
    return Verdict(False, [text], hit, fix)
