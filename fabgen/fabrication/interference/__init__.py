"""Panel interference over the motion: which thick panels collide, and from which fold on.

Every panel is the exact convex hexahedron of :func:`fabgen.fabrication.panels.panel_solids`.
Its manifold3d solid is built once, in crease-pattern coordinates, and moved rigidly into each
state (``Manifold.transform`` with ``[R | t]``). Per state:

1. broad phase: axis-aligned boxes of the placed vertices (a convex panel's box is exactly
   the box of its 8 vertices); every pair whose boxes overlap is kept, none other. Boxes of
   similar size go through a k-d tree of their centres (scipy), others through a uniform
   grid of about one box per cell (numpy); both linear in the panels;
2. separating-axis filter (numpy, rigorous): pairs whose balls (about each panel's vertex
   mean, radius fixed in its own frame) are disjoint are dropped; of the others, a pair is
   dropped only when some face normal of either panel proves the intersection volume at
   most ``tol_volume``: the intersection lies in the slab where the two projections
   overlap (width ``delta``) and in the smaller panel's ball (radius ``r``), so its volume
   is at most ``max(delta, 0) * pi r^2``. A panel's projections on its own normals are
   taken once per state; a pair needs only each one's vertices on the other's normals;
3. bounds (numpy, rigorous) on the same projections in the same pass: a vertex of one panel
   at depth ``d`` inside the other proves the volume of its own corner within ``d`` (solid
   angle times ``d^3 / 3``, the corners' angles and radii taken once); for the rest, from
   the corners of the intersection: every edge of either panel clipped to the other
   (Cyrus-Beck) ends in corners; two tetrahedra on them lie inside it, their boxes (in four
   frames) hold it; where the tetrahedra exceed ``tol_volume`` the pair collides, where a
   box is below it the pair does not, without a boolean (arrays are laid out pair last, in
   chunks, so that numpy reduces the small axes fast and the chunk stays in cache);
4. exact phase: ``(a ^ b).volume()`` with manifold3d for the pairs left undecided, and for
   the colliding pairs of the states that ``first_collision`` reports that may be their
   largest overlap; a pair collides when that volume exceeds ``tol_volume``.

The contact tolerance ``tol_volume`` scales with the panels: the volume of a cube of a
thirtieth of their thickness (:func:`contact_tolerance`, 1e-3 mm^3 for 3 mm boards), stated
in ``report.json`` beside the interference figures.

States are independent: :func:`sweep_state` sweeps one, :func:`combine` makes the result of
any list of them, so a caller refining the motion (:func:`sweep_motion`) sweeps each
state once, with the solids of :func:`prepare` built once.

Neighbours across a hinge (faces sharing an edge) are not tested by volume: their panels
meet along the hinge line by construction. They follow the hinge rule of tapered panels
(docs/geometry.md §9.1), which is exact for convex panels: in the plane across
the hinge each panel lies in a wedge, and the two wedges are disjoint exactly while

* the crease is a mountain (the backs close) and ``|rho_e| <= trim_angle[e] + 1e-9``, or
* the crease is a valley (the fronts close) and ``rho_e < pi`` (fronts meet at 180 degrees).

So a hinge pair collides when ``rho_e < -(trim_angle[e] + 1e-9)`` or ``rho_e >= pi - 1e-9``.
Faces sharing only a vertex (also through a glue pair), and faces of two sheets meeting along
a glue line, touch at a point, along a line, or (a side cut back to the panel across a narrow
glue wedge, docs/thick_glued_panels.md) nearly along a face by construction; they are tested
by volume like any other pair, with the tolerance, so a contact is free and an overlap is not.

Clearance is measured between panels that share no vertex (and are not hinge pairs): the
exact distance of their boundaries by manifold3d's ``Manifold.min_gap`` (triangle-to-triangle
distances; the installed version has it), searched up to ``search_length`` mm (the reported
value is capped there, so it is exact below the cap), pairs visited in order of a lower bound
of their distance (box and ball distance, the face of either panel facing the other, then
all face normals, separation along the line of the nearest vertices) until no nearer pair
can exist; the gap of the previous state's nearest pair (for a bisection end measured
later, of the nearest state's; with none, of the pair of the least bound), measured first,
bounds the search and its broad phase (else that reaches half a panel first, and further
only when no gap that short is found). None of these changes the value.

Modules, one per step: :mod:`.pairs` (neighbours, hinge rule), :mod:`.broad` (boxes),
:mod:`.bounds` (separating axes, volume bounds), :mod:`.exact` (manifold3d volumes and
clearance), :mod:`.placed` (the panels prepared and placed), :mod:`.state` (one state),
:mod:`.result` (states combined, report), :mod:`.motion` (the sweep over a motion).
"""

from __future__ import annotations

from fabgen.fabrication.interference.bounds import (
    HEX_EDGES,
    face_axis_overlap,
    overlap_bounds,
    separated,
)
from fabgen.fabrication.interference.broad import KD_SIZE_RATIO, box_pairs
from fabgen.fabrication.interference.exact import intersection_volumes, panel_manifolds
from fabgen.fabrication.interference.motion import (
    REFINE_BATCH,
    REFINE_TOL_DEG,
    sweep,
    sweep_motion,
)
from fabgen.fabrication.interference.pairs import (
    HINGE_TOL,
    PanelPairs,
    hinge_fold_angles,
    panel_pairs,
)
from fabgen.fabrication.interference.placed import (
    CONTACT_RULE,
    CONTACT_SIDE,
    Prepared,
    contact_tolerance,
    prepare,
)
from fabgen.fabrication.interference.result import (
    InterferenceResult,
    combine,
    free_runs,
    to_report,
    worst_pair,
)
from fabgen.fabrication.interference.state import (
    PAIR_CHUNK,
    StateResult,
    sweep_state,
    with_clearance,
)

__all__ = [
    "CONTACT_RULE",
    "CONTACT_SIDE",
    "HEX_EDGES",
    "HINGE_TOL",
    "KD_SIZE_RATIO",
    "PAIR_CHUNK",
    "REFINE_BATCH",
    "REFINE_TOL_DEG",
    "InterferenceResult",
    "PanelPairs",
    "Prepared",
    "StateResult",
    "box_pairs",
    "combine",
    "contact_tolerance",
    "face_axis_overlap",
    "free_runs",
    "hinge_fold_angles",
    "intersection_volumes",
    "overlap_bounds",
    "panel_manifolds",
    "panel_pairs",
    "prepare",
    "separated",
    "sweep",
    "sweep_motion",
    "sweep_state",
    "to_report",
    "with_clearance",
    "worst_pair",
]
