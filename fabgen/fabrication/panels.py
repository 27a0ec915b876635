"""Thick panels as exact polyhedra, and the rigid motion of every panel in every state.

Hinges stay on the zero-thickness surface, so thick panels move exactly like the ideal model
(docs/geometry.md §8). Each panel is the prism between its face (on the hinge surface) and
a copy at depth ``thickness`` behind it, on the back of the sheet; every side is trimmed by
the plane that bisects the dihedral its crease reaches at ``max_fold_angle`` (the tapered
panels of Tachi, "Rigid-Foldable Thick Origami", 2011; docs/geometry.md §8.1): on
the side that closes, the back sets back by ``depth * tan(rho_max / 2)``; nothing is trimmed
on the side that opens. Where sheets are glued (cylinders, cellular blocks), several panels of
two sheets meet around one line: every side whose back looks into a wedge up to another
sheet's panel is set back for the smallest wedge between the designed state and that fold
(:mod:`fabgen.fabrication.glue`; docs/thick_glued_panels.md). The panels as a hinge method
makes them are :mod:`fabgen.fabrication.made`. Numpy only: the CAD kernel and mesh libraries
take these polyhedra as they are.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from threading import Event
from typing import TYPE_CHECKING

import numpy as np

from fabgen.fabrication.threads import run_parts, sweep_threads
from fabgen.geometry.mesh import CreasePattern, Topology, topology

if TYPE_CHECKING:  # pragma: no cover
    from fabgen.fabrication.glue import GlueSides

__all__ = [
    "HEX_TRIANGLES",
    "PanelSolids",
    "degenerate_panels",
    "face_transforms",
    "MIN_BACK_SHARE",
    "inset_polygons",
    "narrow_panels",
    "panel_solids",
    "panel_widths",
    "place_panels",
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
    # coordinate by coordinate, corners first ((k, f) rows: no short axes to reduce over)
    x, y = np.asarray(poly[..., 0], dtype=float).T, np.asarray(poly[..., 1], dtype=float).T
    off = np.asarray(offset, dtype=float).T
    dx, dy = _next(x) - x, _next(y) - y
    length = np.sqrt(dx * dx + dy * dy)
    dx, dy = dx / length, dy / length
    bx, by = x - off * dy, y + off * dx  # a point on each moved side (inward: (-dy, dx))
    # base_prev + s d_prev = base + u d  ->  solve for u
    px, py, qx, qy = _prev(dx), _prev(dy), _prev(bx), _prev(by)
    cross = px * dy - py * dx
    u = ((bx - qx) * py - (by - qy) * px) / cross
    out = np.empty(np.shape(poly), dtype=float)
    out[..., 0], out[..., 1] = (bx + u * dx).T, (by + u * dy).T
    return out


def _next(a: np.ndarray) -> np.ndarray:
    """Rows ``(k, ...)`` rolled so that row ``j`` holds corner ``j + 1``."""
    return np.concatenate([a[1:], a[:1]])


def _prev(a: np.ndarray) -> np.ndarray:
    """Rows ``(k, ...)`` rolled so that row ``j`` holds corner ``j - 1``."""
    return np.concatenate([a[-1:], a[:-1]])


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
            (:func:`~fabgen.fabrication.glue.glue_sides`), each set back for the smallest
            wedge (less tilt) that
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
    trim, front_off, back_off, wedge = _offsets(fold_at_max, thickness, gap, topo, glue, reach, low)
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


def _offsets(
    fold_at_max: np.ndarray,
    thickness: float,
    gap: float,
    topo: Topology,
    glue: GlueSides | None = None,
    reach: float | None = None,
    low: float | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """:func:`panel_solids`' trim ``(e,)`` and its sides' front and back setbacks and glue
    wedges ``(f, k)`` (the same arguments)."""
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
    return trim, front_off, back_off, wedge


def degenerate_panels(panels: PanelSolids) -> np.ndarray:
    """``(f,) bool``: panels whose back quad turned over or lost a corner (too thick)."""
    return _turned(panels.vertices[:, 4:, :2])


def _turned(back: np.ndarray) -> np.ndarray:
    """``(f,) bool``: back quads ``(f, k, 2)`` turned over or with a lost corner."""
    d = np.roll(back, -1, axis=1) - back
    turn = d[..., 0] * np.roll(d, -1, axis=1)[..., 1] - d[..., 1] * np.roll(d, -1, axis=1)[..., 0]
    return np.any(turn <= 0, axis=1)


#: The least share of its width a panel's back keeps: the trim stops there. A laser-cut
#: board is the back face (``made.straight_panels``), and a sliver of it breaks or will not
#: glue; a printed panel's taper would end in a knife edge.
MIN_BACK_SHARE = 0.25


def panel_widths(quads: np.ndarray) -> np.ndarray:
    """``(f,) mm``: the width of convex polygons ``(f, k, 2)``, the least distance between
    two parallel lines that hold one (for a convex polygon it is across one of its sides)."""
    x, y = np.asarray(quads[..., 0], dtype=float).T, np.asarray(quads[..., 1], dtype=float).T
    nx, ny = y - _next(y), _next(x) - x  # each side's normal (-dy, dx), then unit
    length = np.sqrt(nx * nx + ny * ny)
    nx, ny = nx / length, ny / length
    width = np.full(x.shape[1:], np.inf)
    for j in range(len(x)):  # distance of every corner from the line of side j
        along = (nx[j] * x + ny[j] * y) - (nx[j] * x[j] + ny[j] * y[j])
        width = np.minimum(width, np.abs(along).max(axis=0))
    return width


def narrow_panels(panels: PanelSolids) -> np.ndarray:
    """``(f,) bool``: panels degenerate (:func:`degenerate_panels`) or whose back keeps less
    than ``MIN_BACK_SHARE`` of their width."""
    return _narrow(panels.vertices[:, :4, :2], panels.vertices[:, 4:, :2])


def _narrow(front: np.ndarray, back: np.ndarray) -> np.ndarray:
    """:func:`narrow_panels` of front and back quads ``(f, k, 2)``."""
    bad = _turned(back)
    bad[~bad] = panel_widths(back[~bad]) < MIN_BACK_SHARE * panel_widths(front[~bad])
    return bad


def trim_cap(
    cp: CreasePattern,
    coefficients: np.ndarray,
    thickness: float,
    gap: float,
    max_fold: float,
    glue: GlueSides | None = None,
    topo: Topology | None = None,
) -> float:
    """The largest crease fold, up to ``max_fold``, that every panel can be trimmed for.

    A thick panel cannot reach 180 degrees: on the closing side its back sets back by
    ``thickness * tan(rho / 2)``, which outgrows the panel. The trim stops where a back
    would keep less than ``MIN_BACK_SHARE`` of its panel's width (:func:`narrow_panels`).

    Args:
        coefficients: ``(e,) float``: ``c_e`` with ``tan(rho_e / 2) = c_e tan(rho / 2)`` at a
            main-crease fold ``rho`` (as :func:`fabgen.kinematics.assembly.structure_coefficients`,
            signed so that positive ``rho`` is the way the structure folds).
        max_fold: the requested fold, rad.
        glue: the glue sides (:func:`~fabgen.fabrication.glue.glue_sides`), trimmed for the
            wedges up to each fold.
        topo: the pattern's topology, when the caller has it already.

    Returns:
        The fold in rad (``max_fold`` itself when every panel allows it; 0 if none).
    """
    if topo is None:
        topo = topology(cp.faces, cp.n_vertices)
    narrow = _narrow_at(cp, coefficients, thickness, gap, topo, glue)
    bad = np.flatnonzero(narrow(max_fold, None))
    if not len(bad):
        return max_fold
    lo, hi = 0.0, max_fold
    if glue is None or not len(glue.face):
        # without glue a panel's setbacks only grow with the fold, so its back only shrinks:
        # one that fits at ``hi`` fits below it, and the bisection needs only those that do
        # not (its answer checked on every panel, else found again on every panel)
        for _ in range(40):
            mid = 0.5 * (lo + hi)
            hit = narrow(mid, bad)
            lo, hi, bad = (mid, hi, bad) if not hit.any() else (lo, mid, bad[hit])
        if lo == 0.0 or not narrow(lo, None).any():
            return lo
        lo, hi = 0.0, max_fold
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if not narrow(mid, None).any() else (lo, mid)
    return lo


def _narrow_at(
    cp: CreasePattern,
    coefficients: np.ndarray,
    thickness: float,
    gap: float,
    topo: Topology,
    glue: GlueSides | None,
) -> Callable[[float, np.ndarray | None], np.ndarray]:
    """``narrow(angle, only)``: :func:`narrow_panels` of the panels trimmed for the main
    fold ``angle`` (rad), ``(len(only),) bool`` for the faces ``only`` (all if None).

    Only the backs change with the fold: the fronts and their widths are worked out once,
    and without glue sides each call trims the sides of ``only`` alone (the same numbers
    as :func:`_offsets` on every edge, taken there).
    """
    quad = cp.vertices_2d[cp.faces]
    side_edges = topo.face_edges
    front_off = np.where(topo.interior_edge[side_edges], gap / 2, 0.0)
    front = inset_polygons(quad, front_off) if gap > 0 else quad
    front_width = panel_widths(front)
    glued = glue is not None and len(glue.face) > 0

    def narrow(angle: float, only: np.ndarray | None) -> np.ndarray:
        pick = slice(None) if only is None else only
        if glued:  # (the glue setbacks need every edge)
            fold = 2 * np.arctan(coefficients * np.tan(angle / 2))
            back_off = _offsets(fold, thickness, gap, topo, glue, angle)[2][pick]
        else:  # only the folds of these faces' sides, as _offsets trims them
            sides = side_edges[pick]
            fold = 2 * np.arctan(coefficients[sides] * np.tan(angle / 2))
            trim = np.where(topo.interior_edge[sides] & (fold < 0), np.abs(fold), 0.0)
            back_off = front_off[pick] + thickness * np.tan(trim / 2)
        back = inset_polygons(quad[pick], back_off)
        bad = _turned(back)
        bad[~bad] = panel_widths(back[~bad]) < MIN_BACK_SHARE * front_width[pick][~bad]
        return bad

    return narrow


def face_transforms(
    vertices_2d: np.ndarray, faces: np.ndarray, states: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Rigid motion of every face from the crease pattern to every folded state (Kabsch).

    The least-squares rotation in closed form, vectorised (no SVD per face): the crease
    pattern is planar, so the rotation's first two columns are the polar factor
    ``M (M^T M)^(-1/2)`` of the ``3 x 2`` correlation ``M = sum_k (y_k - y) (x_k - x)^T``,
    with the ``2 x 2`` square root ``(S + sqrt(det S) I) / sqrt(tr S + 2 sqrt(det S))``, and
    the third their cross product (a proper rotation, as Kabsch's with its reflection fix).

    Args:
        vertices_2d: ``(n, 2)`` crease pattern.
        faces: ``(f, k)``.
        states: ``(s, n, 3)`` folded vertex positions.

    Returns:
        ``R`` ``(s, f, 3, 3)`` and ``t`` ``(s, f, 3)`` with ``x_3d = R @ x_cp + t``.

    A few states at a time (each state on its own, so the same numbers): the fit's
    temporaries, five times the result for all states at once, stay in the caches. The
    blocks are split between the sweep's threads (:func:`sweep_threads`), as numpy's loops
    run without the interpreter lock.
    """
    states = np.asarray(states)
    rot = np.empty((len(states), len(faces), 3, 3))
    t = np.empty((len(states), len(faces), 3))
    step = max(1, _FIT_FACE_STATES // max(len(faces), 1))
    blocks = np.arange(0, len(states), step)

    def fit(part: np.ndarray, stop: Event) -> None:
        for lo in part:
            if stop.is_set():
                return
            block = slice(lo, lo + step)
            rot[block], t[block] = _fitted(vertices_2d, faces, states[block])

    threads = min(sweep_threads(), len(blocks))
    run_parts(fit, [p for p in np.array_split(blocks, max(threads, 1)) if len(p)])
    return rot, t


#: Faces times states whose rigid motions are fitted at once (about 4 MB of temporaries).
_FIT_FACE_STATES = 40_000


def _fitted(vertices_2d: np.ndarray, faces: np.ndarray, states: np.ndarray):
    """:func:`face_transforms` of a block of states at once."""
    xs = vertices_2d[faces]  # (f, k, 2)
    cs = xs.mean(axis=1)
    xs = xs - cs[:, None]
    dst = states[:, faces]  # (s, f, k, 3)
    cd = dst.mean(axis=2)
    dd = dst - cd[..., None, :]  # centred: no cancellation against the coordinates
    m1 = np.einsum("sfki,fk->sfi", dd, xs[..., 0])
    m2 = np.einsum("sfki,fk->sfi", dd, xs[..., 1])
    a, b, c = (m1 * m1).sum(-1), (m1 * m2).sum(-1), (m2 * m2).sum(-1)  # S = M^T M
    sd = np.sqrt(a * c - b * b)
    w = 1.0 / (sd * np.sqrt(a + c + 2 * sd))  # (S^(1/2))^-1 = adj(S + sd I) w
    r1 = m1 * ((c + sd) * w)[..., None] - m2 * (b * w)[..., None]
    r2 = m2 * ((a + sd) * w)[..., None] - m1 * (b * w)[..., None]
    rot = np.empty(r1.shape + (3,))
    rot[..., 0], rot[..., 1], rot[..., 2] = r1, r2, np.cross(r1, r2)
    t = cd - r1 * cs[:, 0, None] - r2 * cs[:, 1, None]
    return rot, t


def place_panels(panels: PanelSolids, rot: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Panel vertices ``(s, f, 8, 3)`` in every state."""
    return np.einsum("sfij,fkj->sfki", rot, panels.vertices) + t[:, :, None, :]
