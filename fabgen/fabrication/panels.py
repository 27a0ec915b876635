"""Thick panels as exact polyhedra, and the rigid motion of every panel in every state.

Hinges stay on the zero-thickness surface, so thick panels move exactly like the ideal model
(GEOMETRY.md section 6). Each panel is the prism between its face (on the hinge surface) and
a copy at depth ``thickness`` behind it, on the back of the sheet; every side is trimmed by
the plane that bisects the dihedral its crease reaches at ``max_fold_angle`` (Tachi 2011): on
the side that closes, the back sets back by ``depth * tan(rho_max / 2)``; nothing is trimmed
on the side that opens. Where sheets are glued (cylinders, cellular blocks), several panels of
two sheets meet around one line: every side whose back looks into a wedge up to another
sheet's panel is set back for the smallest wedge between the designed state and that fold
(:func:`side_wedges`, :func:`glue_sides`; docs/thick_glued_panels.md). Numpy only: the CAD
kernel and mesh libraries take these polyhedra as they are.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field, replace

import numpy as np

from fabgen.geometry.errors import GeometryError
from fabgen.geometry.mesh import CreasePattern, Motion, Topology, topology
from fabgen.kinematics.assembly import fold_angles, motion_solver, structure_coefficients

__all__ = [
    "GLUE_SAMPLES",
    "HEX_TRIANGLES",
    "LASER_CUT_HINGES",
    "UNFOLD_FLOOR_DEG",
    "GlueSides",
    "PanelSolids",
    "as_made",
    "degenerate_panels",
    "face_transforms",
    "glue_sides",
    "glued_vertices",
    "inset_polygons",
    "made_panels",
    "panel_solids",
    "place_panels",
    "refuse_vanishing_backs",
    "straight_panels",
    "side_wedges",
    "trim_cap",
]

#: Triangles of a panel's 8 vertices (front quad 0-3 on the hinge surface, back quad 4-7),
#: outward-facing for a front quad that is counter-clockwise seen from the front.
HEX_TRIANGLES = np.array(
    [
        [0, 1, 2], [0, 2, 3],  # front, on the hinge surface
        [4, 6, 5], [4, 7, 6],  # back
        [0, 4, 5], [0, 5, 1],
        [1, 5, 6], [1, 6, 2],
        [2, 6, 7], [2, 7, 3],
        [3, 7, 4], [3, 4, 0],
    ]
)  # fmt: skip


@dataclass(frozen=True)
class PanelSolids:
    """One convex hexahedron per face, in crease-pattern coordinates.

    Attributes:
        vertices: ``(f, 8, 3) float, mm``: front quad at ``z = 0`` (the hinge surface; for
            ``hinge: none`` inset by half the gap), back quad at ``z = -thickness``.
        setback: ``(f, 4) float, mm``: how far each side's back edge is set back, side ``k``
            running from corner ``k`` to ``k + 1``.
        trim_angle: ``(e,) float, rad``: the fold each edge is trimmed for (0 where the back
            opens, and on borders).
        thickness: mm.
        glue_wedge: ``(f, 4) float, rad``: for a side whose back faces a panel of another
            sheet across a glue line, the wedge it is trimmed for (the smallest wedge less
            tilt, :meth:`GlueSides.room`); NaN elsewhere.
        glue_low: rad: the flattest driver fold the glue sides are cut for (they are cut for
            every fold from there to the trim fold); NaN without glue.
    """

    vertices: np.ndarray
    setback: np.ndarray
    trim_angle: np.ndarray
    thickness: float
    glue_wedge: np.ndarray = field(default=None)  # type: ignore[assignment]
    glue_low: float = float("nan")

    def __post_init__(self) -> None:
        if self.glue_wedge is None:
            object.__setattr__(self, "glue_wedge", np.full(self.setback.shape, np.nan))


def inset_polygons(poly: np.ndarray, offset: np.ndarray) -> np.ndarray:
    """Move every side of convex counter-clockwise polygons inwards by its own offset.

    Args:
        poly: ``(f, k, 2) float``.
        offset: ``(f, k) float``: offset of side ``j`` (corner ``j`` to ``j + 1``).

    Returns:
        ``(f, k, 2)``: corner ``j`` is where the moved sides ``j - 1`` and ``j`` meet.
    """
    d = np.roll(poly, -1, axis=1) - poly
    d /= np.linalg.norm(d, axis=-1, keepdims=True)
    inward = np.stack([-d[..., 1], d[..., 0]], axis=-1)
    base = poly + offset[..., None] * inward  # a point on each moved side
    d_prev, base_prev = np.roll(d, 1, axis=1), np.roll(base, 1, axis=1)
    # base_prev + s d_prev = base + u d  ->  solve for u
    cross = d_prev[..., 0] * d[..., 1] - d_prev[..., 1] * d[..., 0]
    diff = base - base_prev
    u = (diff[..., 0] * d_prev[..., 1] - diff[..., 1] * d_prev[..., 0]) / cross
    return base + u[..., None] * d


def panel_solids(
    cp: CreasePattern,
    fold_at_max: np.ndarray,
    thickness: float,
    gap: float = 0.0,
    topo: Topology | None = None,
    glue: GlueSides | None = None,
    reach: float | None = None,
    low: float | None = None,
) -> PanelSolids:
    """Tapered thick panels for a crease pattern.

    Args:
        cp: the crease pattern; faces counter-clockwise, fronts towards ``+z``.
        fold_at_max: ``(e,) float, rad``: signed fold angle of every edge when the structure
            is folded as far as the panels must allow (valley positive).
        thickness: panel thickness, mm.
        gap: hinge gap at every interior edge, mm (loose panels); 0 for a continuous hinge.
        topo: the pattern's topology, when the caller has it already.
        glue: the sides that face another sheet's panel across a glue line
            (:func:`glue_sides`), each set back for the smallest wedge (less tilt) that
            panel leaves it between the designed state and ``reach``: by the bisector where
            both panels' thickness is in the wedge, up to the neighbour's front where only
            its own is (docs/thick_glued_panels.md).
        reach: rad: the driver fold the panels are trimmed for (``glue``'s last state if None).
        low: rad: the flattest driver fold the glue sides are cut for (the designed state if
            None).

    Returns:
        The panels; a panel whose back would vanish is left for :func:`check_panels`-style
        callers to refuse (its back quad turns inside out).
    """
    if topo is None:
        topo = topology(cp.faces, cp.n_vertices)
    # the back closes at mountain folds (fronts turn away from each other)
    trim = np.where(topo.interior_edge & (fold_at_max < 0), np.abs(fold_at_max), 0.0)
    side_edges = topo.face_edges  # side j of face f is edge face_edges[f, j]
    front_off = np.where(topo.interior_edge[side_edges], gap / 2, 0.0)
    back_off = front_off + thickness * np.tan(trim[side_edges] / 2)
    wedge = np.full(side_edges.shape, np.nan)
    if glue is not None and len(glue.face):
        alpha = glue.room(reach, low)
        wedge[glue.face, glue.side] = alpha
        # a shared wedge is split by its bisector, which leaves depth d at d cot(alpha / 2)
        # from the line; a side alone in its wedge may reach the neighbour's front, d
        # cot(alpha) from the line: the bisector of twice the wedge. Beyond pi, no room.
        # (a wedge closed by the tilt has no room: the panel vanishes, the cap comes down)
        span = np.clip(np.where(glue.shared, alpha, 2 * alpha), 1e-12, np.pi)
        room = thickness / np.tan(span / 2)
        back_off[glue.face, glue.side] = np.maximum(
            back_off[glue.face, glue.side], front_off[glue.face, glue.side] + room
        )
    quad = cp.vertices_2d[cp.faces]
    front = inset_polygons(quad, front_off) if gap > 0 else quad
    back = inset_polygons(quad, back_off)
    z_front = np.zeros(front.shape[:-1] + (1,))
    verts = np.concatenate(
        [
            np.concatenate([front, z_front], axis=-1),
            np.concatenate([back, z_front - thickness], axis=-1),
        ],
        axis=1,
    )
    flattest = (
        np.nan
        if glue is None or not len(glue.face)
        else float(min(glue.angles[0], low if low is not None else glue.angles[0]))
    )
    return PanelSolids(verts, back_off, trim, float(thickness), wedge, flattest)


def glued_vertices(n: int, glue: np.ndarray) -> np.ndarray:
    """``(n,) int``: for every vertex the smallest id of the vertices it is glued to (itself
    included): one id per point of the folded structure."""
    canon = np.arange(n)
    pairs = np.asarray(glue, dtype=int).reshape(-1, 2)
    while len(pairs):  # each pass carries the smaller label across every pair
        new = canon.copy()
        low = np.minimum(canon[pairs[:, 0]], canon[pairs[:, 1]])
        np.minimum.at(new, pairs[:, 0], low)
        np.minimum.at(new, pairs[:, 1], low)
        if np.array_equal(new, canon):
            break
        canon = new
    return canon


def side_wedges(
    cp: CreasePattern, rot: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The wedge on the back of every panel side, up to the next panel around its line.

    Sides lie on lines of the folded structure: a crease, a border, or a glue line, where
    the sides of several sheets meet (glue pairs merged). Around that line every panel
    leaves it in one direction; the back of a side (``-z`` of its panel) looks into the
    wedge up to the next panel turning that way.

    Args:
        rot: ``(s, f, 3, 3)`` rotations of :func:`face_transforms`.

    Returns:
        ``wedge`` ``(s, f, 4) float, rad`` in ``[0, 2 pi)``, ``2 pi`` on a line no other
        panel meets; ``neighbour`` ``(s, f, 4) int``: the face across the wedge (-1 there),
        and ``neighbour_side`` ``(s, f, 4) int``: its side on the line;
        ``shared`` ``(s, f, 4) bool``: the neighbour's back looks into the same wedge (both
        panels' thickness is in it). For a crease alone the wedge is ``pi - |rho|`` where it
        is a mountain, ``pi + |rho|`` where a valley, and shared (one sheet, one back).
    """
    faces = cp.faces
    n_f, k = faces.shape
    a, b = faces.ravel(), np.roll(faces, -1, axis=1).ravel()  # side j: corner j -> j + 1
    canon = glued_vertices(cp.n_vertices, cp.glue)
    ca, cb = canon[a], canon[b]
    _, line = np.unique(
        np.minimum(ca, cb) * cp.n_vertices + np.maximum(ca, cb), return_inverse=True
    )
    line = line.ravel()
    along = np.where(ca < cb, 1.0, -1.0)  # the side runs along its line's axis, or against
    d = cp.vertices_2d[b] - cp.vertices_2d[a]
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    zero = np.zeros((len(d), 1))
    u2 = np.concatenate([d, zero], axis=1) * along[:, None]
    w2 = np.concatenate([-d[:, 1:], d[:, :1], zero], axis=1)  # into the face (counter-clockwise)
    r = rot[:, np.repeat(np.arange(n_f), k)]  # (s, 4f, 3, 3)
    axis = np.einsum("skij,kj->ski", r, u2)
    w = np.einsum("skij,kj->ski", r, w2)
    # each line's frame: the axis and the first of its sides, turning about the axis
    first = np.full(line.max() + 1, len(line))
    np.minimum.at(first, line, np.arange(len(line)))
    e1, ax = w[:, first[line]], axis[:, first[line]]
    e2 = np.cross(ax, e1)
    phi = np.arctan2(np.einsum("ski,ski->sk", w, e2), np.einsum("ski,ski->sk", w, e1))
    # turning w about the axis by +90 deg gives along * n: the back (-n) lies at -along
    turn = -along
    order = np.argsort(line, kind="stable")
    counts = np.bincount(line)
    start = np.cumsum(counts) - counts
    members = np.full((len(counts), counts.max()), -1)
    members[line[order], np.arange(len(line)) - start[line[order]]] = order
    others = members[line]  # (4f, m): the sides on each side's line (itself included)
    valid = (others >= 0) & (others != np.arange(len(line))[:, None])
    phi_o = phi[:, np.maximum(others, 0)]  # (s, 4f, m)
    delta = np.mod(turn[None, :, None] * (phi_o - phi[..., None]), 2 * np.pi)
    delta = np.where(valid[None], delta, np.inf)
    best = np.argmin(delta, axis=-1)
    wedge = np.take_along_axis(delta, best[..., None], axis=-1)[..., 0]
    alone = ~np.isfinite(wedge)
    nb = np.take_along_axis(np.broadcast_to(others, delta.shape), best[..., None], axis=-1)[..., 0]
    nb = np.where(alone, -1, nb)
    # the wedge is shared when the neighbour's back looks into it too: its neighbour is us,
    # turning the other way (else it looks into the rest of the turn, 2 pi - wedge)
    back_of_nb = np.take_along_axis(nb, np.maximum(nb, 0), axis=-1)
    facing = turn[np.maximum(nb, 0)] == -turn
    shared = ~alone & (back_of_nb == np.arange(len(line))) & facing
    wedge = np.where(alone, 2 * np.pi, wedge)
    shape = (rot.shape[0], n_f, k)
    nb_face = np.where(alone, -1, nb // k).reshape(shape)
    nb_side = np.where(alone, -1, nb % k).reshape(shape)
    return wedge.reshape(shape), nb_face, nb_side, shared.reshape(shape)


@dataclass(frozen=True)
class GlueSides:
    """Panel sides whose back faces a panel of another sheet across a glue line.

    Attributes:
        face, side: ``(g,) int``: the sides (side ``j`` from corner ``j`` to ``j + 1``).
        neighbour: ``(g,) int``: the other sheet's face across the wedge (designed state).
        shared: ``(g,) bool``: the neighbour's thickness is in the wedge too (designed state).
        angles: ``(m,) float, rad``: driver folds (magnitudes) of the states sampled: the
            designed state first, then towards the trim fold, then towards flat.
        wedge: ``(m, g) float, rad``: the wedge of each side in each state.
        tilt: ``(m, g) float, rad``: in each state the larger fold of the neighbour's two
            creases at the ends of the line: the panels beyond them lean into the wedge by
            up to that much near the ends, so the side is trimmed for ``wedge - tilt``.
    """

    face: np.ndarray
    side: np.ndarray
    neighbour: np.ndarray
    shared: np.ndarray
    angles: np.ndarray
    wedge: np.ndarray
    tilt: np.ndarray

    def room(self, reach: float | None = None, low: float | None = None) -> np.ndarray:
        """``(g,)``: the smallest wedge less tilt of each side over the driver folds from
        ``low`` (the designed state if None) up to ``reach`` (the designed state if None or
        below it); every state sampled if both are None.

        Between samples the states next beyond each end count too: the wedges change
        monotonically between samples, so this holds the smallest at the ends themselves.
        """
        room = self.wedge - self.tilt
        if reach is None and low is None:
            return room.min(axis=0)
        a, designed = self.angles, float(self.angles[0])
        # up from the design to reach (nothing above it if reach is below), down to low
        lo = designed if low is None else min(designed, float(low))
        hi = designed if reach is None else max(designed, float(reach))
        keep = (a >= lo - 1e-12) & (a <= hi + 1e-12)
        keep[0] = True
        for end, beyond in ((lo, a < lo - 1e-12), (hi, a > hi + 1e-12)):
            sampled = np.any(np.abs(a - end) <= 1e-12)
            if beyond.any() and not sampled:  # the nearest state beyond an end between two
                keep[np.flatnonzero(beyond)[np.argmin(np.abs(a[beyond] - end))]] = True
        return room[keep].min(axis=0)


#: Motion states sampled between the designed state and the trim fold for the glue wedges
#: (and as many towards flat).
GLUE_SAMPLES = 48

#: Degrees of driver fold: the flattest state the glue sides are cut for, where the panels
#: allow it (the flattest state the pipeline sweeps, ``pipeline.MOTION_RANGE_DEG[0]``).
UNFOLD_FLOOR_DEG = 2.0


def glue_sides(
    cp: CreasePattern,
    solve: Callable[[np.ndarray], Motion],
    reach: float,
    samples: int = GLUE_SAMPLES,
    low: float | None = None,
) -> GlueSides:
    """The sides that face another sheet's panel across a glue line, and their wedges from
    the designed state to the driver fold ``reach`` (and down to ``low``, if given).

    Args:
        solve: ``driver folds (s,) rad -> Motion`` (``kinematics.assembly.motion_solver``).
        reach: rad, the fold the panels are trimmed for (``fabrication.max_fold_angle``).
        samples: states between the designed state and each end (the wedges are smooth in
            the driver fold, and monotone in the patterns fabgen builds).
        low: rad, the flattest fold to sample, below the designed state.

    Returns:
        :class:`GlueSides`; empty for a pattern without glue.
    """
    empty = np.zeros(0, dtype=int)
    designed = abs(float(cp.fold_angle[cp.driver_edge]))
    down = [] if low is None or low >= designed else np.linspace(designed, low, samples + 1)[1:]
    up = np.linspace(designed, reach, samples + 1)[1:]
    angles = np.concatenate([[designed], up, down])
    if len(cp.glue) == 0:
        none, zero = np.zeros(0, dtype=bool), np.zeros((len(angles), 0))
        return GlueSides(empty, empty, empty, none, angles, zero, zero)
    motion = solve(angles[1:])
    states = np.concatenate([cp.vertices_3d[None], motion.vertices])
    folds = np.abs(np.concatenate([cp.fold_angle[None], motion.fold_angle]))  # (m, e)
    rot, _ = face_transforms(cp.vertices_2d, cp.faces, states)
    wedge, nb, nb_side, shared = side_wedges(cp, rot)
    sheet = cp.face_sheet
    own = np.broadcast_to(sheet[:, None], nb.shape[1:])
    glued = (nb[0] >= 0) & (sheet[np.maximum(nb[0], 0)] != own)
    face, side = np.nonzero(glued)
    g, gj = nb[0][face, side], nb_side[0][face, side]
    # the neighbour's sides before and after its side on the line: the creases at its ends
    face_edges = topology(cp.faces, cp.n_vertices).face_edges
    ends = face_edges[g[:, None], (gj[:, None] + np.array([-1, 1])) % cp.faces.shape[1]]
    tilt = folds[:, ends].max(axis=-1)  # (m, g); 0 on borders (no fold)
    return GlueSides(face, side, g, shared[0][face, side], angles, wedge[:, face, side], tilt)


#: Hinge methods whose panels are cut from board by a laser (a vertical beam: straight sides).
LASER_CUT_HINGES = ("membrane", "none")


def straight_panels(panels: PanelSolids) -> PanelSolids:
    """The straight-cut prism inside each tapered panel, as a laser cuts it from board.

    A vertical beam cuts straight sides, so the largest such prism inside a tapered panel
    is the one on its back quad (the taper's smallest section): the front quad moves onto
    the back quad, at the front's depth. Every side is then set back by what its taper
    needs on the closing side (and half the hinge gap), front and back alike. Still 8
    corners in the layout of :data:`HEX_TRIANGLES`, so the sweep and the exporters take it
    as they take tapered panels; it lies inside the tapered panel, so it collides no more.

    Args:
        panels: from :func:`panel_solids`.

    Returns:
        The prisms: ``vertices`` ``(f, 8, 3) mm`` with ``vertices[:, :4, :2] ==
        vertices[:, 4:, :2]``; ``setback``, ``trim_angle`` and ``thickness`` unchanged.
    """
    verts = panels.vertices.copy()
    verts[:, :4, :2] = panels.vertices[:, 4:, :2]
    return replace(panels, vertices=verts)


def as_made(panels: PanelSolids, hinge: str) -> PanelSolids:
    """The panels as they will be made: straight prisms for laser-cut boards
    (:data:`LASER_CUT_HINGES`), the tapered panels themselves for prints and scored sheets."""
    return straight_panels(panels) if hinge in LASER_CUT_HINGES else panels


def refuse_vanishing_backs(
    cp: CreasePattern, fold_at_max: np.ndarray, thickness: float, gap: float, kerf: float
) -> None:
    """Refuse panels whose back face vanishes, naming what to change.

    With a hinge gap every crease sets each back back by half the gap, trimmed or not: a
    panel with a side shorter than that loses its back at any fold (no thickness mends it),
    and the largest gap that keeps every back is found by bisection.

    Args:
        fold_at_max: ``(e,) rad``, as for :func:`panel_solids`.
        thickness, gap, kerf: mm (the kerf: laser-cut panels need a gap wider than it).

    Raises:
        GeometryError: on ``fabrication.hinge_gap`` where the gap alone is too wide, else on
            ``fabrication.thickness``.
    """
    topo = topology(cp.faces, cp.n_vertices)
    bad = np.flatnonzero(degenerate_panels(panel_solids(cp, fold_at_max, thickness, gap, topo)))
    if not len(bad):
        return
    untrimmed = np.zeros_like(fold_at_max)

    def vanish(g: float) -> np.ndarray:
        return degenerate_panels(panel_solids(cp, untrimmed, thickness, g, topo))

    if gap > 0 and vanish(gap).any():
        lo, hi = 0.0, gap
        for _ in range(40):
            mid = 0.5 * (lo + hi)
            lo, hi = (lo, mid) if vanish(mid).any() else (mid, hi)
        first = int(np.flatnonzero(vanish(gap))[0])
        fix = (
            f"the largest gap that keeps every panel is {lo:.3g} mm"
            + (f", no wider than the {kerf:g} mm kerf" if lo <= kerf else "")
            + "; or longer panel sides (pattern widths, curve.samples), or hinge: scored "
            "(one sheet, no gap)"
        )
        raise GeometryError(
            "fabrication.hinge_gap",
            f"a {gap:g} mm hinge gap leaves no back face on {int(vanish(gap).sum())} panels "
            f"(first: {first}), whose sides are too short for it: {fix}",
        )
    raise GeometryError(
        "fabrication.thickness",
        f"{len(bad)} panels (first: {int(bad[0])}) are too thick for their taper: the back "
        "face vanishes; use thinner panels or a smaller max_fold_angle",
    )


def degenerate_panels(panels: PanelSolids) -> np.ndarray:
    """``(f,) bool``: panels whose back quad turned over or lost a corner (too thick)."""
    back = panels.vertices[:, 4:, :2]
    d = np.roll(back, -1, axis=1) - back
    turn = d[..., 0] * np.roll(d, -1, axis=1)[..., 1] - d[..., 1] * np.roll(d, -1, axis=1)[..., 0]
    return np.any(turn <= 0, axis=1)


def trim_cap(
    cp: CreasePattern,
    coefficients: np.ndarray,
    thickness: float,
    gap: float,
    max_fold: float,
    glue: GlueSides | None = None,
) -> float:
    """The largest crease fold, up to ``max_fold``, that every panel can be trimmed for.

    A thick panel cannot reach 180 degrees: on the closing side its back sets back by
    ``thickness * tan(rho / 2)``, which outgrows the panel.

    Args:
        coefficients: ``(e,) float``: ``c_e`` with ``tan(rho_e / 2) = c_e tan(rho / 2)`` at a
            main-crease fold ``rho`` (as :func:`fabgen.kinematics.assembly.structure_coefficients`,
            signed so that positive ``rho`` is the way the structure folds).
        max_fold: the requested fold, rad.
        glue: the glue sides (:func:`glue_sides`), trimmed for the wedges up to each fold.

    Returns:
        The fold in rad (``max_fold`` itself when every panel allows it; 0 if none).
    """
    # only the fold angles change from one try to the next: 2 atan(c tan(rho / 2))
    topo = topology(cp.faces, cp.n_vertices)

    def fits(angle: float) -> bool:
        fold = 2 * np.arctan(coefficients * np.tan(angle / 2))
        panels = panel_solids(cp, fold, thickness, gap, topo, glue, angle)
        return not degenerate_panels(panels).any()

    if fits(max_fold):
        return max_fold
    lo, hi = 0.0, max_fold
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if fits(mid) else (lo, mid)
    return lo


def face_transforms(
    vertices_2d: np.ndarray, faces: np.ndarray, states: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Rigid motion of every face from the crease pattern to every folded state (Kabsch).

    Args:
        vertices_2d: ``(n, 2)`` crease pattern.
        faces: ``(f, 4)``.
        states: ``(s, n, 3)`` folded vertex positions.

    Returns:
        ``R`` ``(s, f, 3, 3)`` and ``t`` ``(s, f, 3)`` with ``x_3d = R @ x_cp + t``.
    """
    src = np.concatenate([vertices_2d, np.zeros((len(vertices_2d), 1))], axis=1)[faces]
    dst = states[:, faces]
    cs, cd = src.mean(axis=1), dst.mean(axis=2)
    h = np.einsum("fki,sfkj->sfij", src - cs[:, None], dst - cd[..., None, :])
    u, _, vt = np.linalg.svd(h)
    det = np.linalg.det(np.swapaxes(vt, -1, -2) @ np.swapaxes(u, -1, -2))
    fix = np.ones(det.shape + (3,))
    fix[..., 2] = np.sign(det)
    rot = np.swapaxes(vt, -1, -2) @ (fix[..., None] * np.swapaxes(u, -1, -2))
    t = cd - np.einsum("sfij,fj->sfi", rot, cs)
    return rot, t


def place_panels(panels: PanelSolids, rot: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Panel vertices ``(s, f, 8, 3)`` in every state."""
    return np.einsum("sfij,fkj->sfki", rot, panels.vertices) + t[:, :, None, :]


def made_panels(
    cp: CreasePattern,
    thickness: float,
    gap: float,
    max_fold: float,
    margin: float,
    coefficients: np.ndarray | None = None,
    glue: GlueSides | None = None,
) -> tuple[PanelSolids, float]:
    """The panels as fabgen makes them, and the driver fold they are trimmed for.

    Creases are trimmed for ``max_fold``, or where the thickness does not allow it, for
    ``margin`` less than the largest fold it allows (so no back is a knife edge); sides on
    glue lines for their wedges from the designed state to that fold, and then down towards
    flat as far as the room the creases leave allows (:attr:`PanelSolids.glue_low`). Where
    the design's own glue wedges want more room than a panel has, no panel of this
    thickness fits: they are made without the glue room, and the sweep finds the overlap.

    Args:
        thickness, gap: mm (:func:`panel_solids`).
        max_fold, margin: rad.
        coefficients: :func:`fabgen.kinematics.assembly.structure_coefficients`, signed so
            that positive folds are the structure's, if the caller has them.
        glue: :func:`glue_sides` up to ``max_fold``, if the caller has them (they do not
            depend on the thickness: a search over thicknesses computes them once).
    """
    if coefficients is None:
        sign = float(np.sign(cp.fold_angle[cp.driver_edge]))
        coefficients = sign * structure_coefficients(cp)  # the folds without placing faces
    if glue is None:
        glue = glue_sides(cp, motion_solver(cp), max_fold, low=math.radians(UNFOLD_FLOOR_DEG))
    cap = trim_cap(cp, coefficients, thickness, gap, max_fold, glue)
    if cap < max_fold:
        cap = max(cap - margin, 0.5 * cap)
    fold = fold_angles(coefficients, [cap])[0]
    topo = topology(cp.faces, cp.n_vertices)

    def made(low: float | None) -> PanelSolids:
        return panel_solids(cp, fold, thickness, gap, topo, glue, cap, low)

    if degenerate_panels(made(None)).any():
        # even the design's glue wedges want more room than the panels have: no thick
        # panels fit, so make them without it (the sweep finds where they overlap)
        cap = trim_cap(cp, coefficients, thickness, gap, max_fold)
        if cap < max_fold:
            cap = max(cap - margin, 0.5 * cap)
        fold = fold_angles(coefficients, [cap])[0]
        return panel_solids(cp, fold, thickness, gap, topo), float(cap)
    # then down towards flat, as far as the room the creases leave allows: the sampled
    # folds below the design, nearest first; the glue setbacks only grow as they go down
    below = np.sort(glue.angles[glue.angles < glue.angles[0] - 1e-12])[::-1]
    good, lo, hi = None, 0, len(below)  # below[:lo] fit, below[hi:] do not
    while lo < hi:
        mid = (lo + hi) // 2
        if degenerate_panels(made(float(below[mid]))).any():
            hi = mid
        else:
            lo = mid + 1
    if lo > 0:
        good = float(below[lo - 1])
    return made(good), float(cap)
