"""Corner polylines edge-wise parallel to the crease: tessellations, cylinders, cellular blocks.

Every strip beyond the V is trimmed so that its far boundary is parallel, edge by edge, to the
crease (Tachi 2011 §4.2 and §4.3; docs/geometry.md §7). Its rulings are ``+-u_L`` or ``+-u_R``
of the V at the same vertex, so all corner polylines are points of one lattice per vertex,
``P_j + a lam_j u_L,j + b nu_j u_R,j``, with ``lam`` and ``nu`` the trimmed ruling lengths per
unit of strip width. A sheet is a path through that lattice whose steps alternate between
the two ruling families (the joint rule), and glued sheets share lattice polylines.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from fabgen.geometry.errors import GeometryError
from fabgen.geometry.ribbon import RibbonFrames
from fabgen.geometry.sheets import Glue, SheetRows
from fabgen.geometry.strip import ruling_refusal, width_limit
from fabgen.geometry.vfold import VRulings

__all__ = [
    "EXACT_TURN",
    "STRAIGHT_TURN",
    "Lattice",
    "cellular_sheets",
    "lattice",
    "tessellation_rows",
    "trimmed_lengths",
]


def trimmed_lengths(T: np.ndarray, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Ruling lengths that keep the far boundary parallel to every crease edge.

    In panel ``j`` both rulings keep one distance to the edge line, so
    ``lam_{j+1} sin(u_{j+1}, T_j) = lam_j sin(u_j, T_j)``. The scale is balanced: the
    geometric mean of the panel widths is 1.

    Args:
        T: ``(n, 3)`` unit crease-edge directions.
        u: ``(n + 1, 3)`` unit rulings.

    Returns:
        ``lam`` ``(n + 1,)`` per unit width and the panel widths ``(n,)`` per unit width.
    """
    sin_at_start = np.linalg.norm(np.cross(u[:-1], T), axis=1)
    sin_at_end = np.linalg.norm(np.cross(u[1:], T), axis=1)
    log_lam = np.concatenate([[0.0], np.cumsum(np.log(sin_at_start) - np.log(sin_at_end))])
    log_width = log_lam[:-1] + np.log(sin_at_start)
    shift = log_width.mean()
    return np.exp(log_lam - shift), np.exp(log_width - shift)


@dataclass(frozen=True)
class Lattice:
    """The lattice of corner polylines around a crease.

    Attributes:
        points: ``(n + 1, 3)`` the crease polyline.
        T: ``(n, 3)`` its unit edge directions.
        step_l: ``(n + 1, 3)``: ``lam_j u_L,j``, one unit of width along the left rulings.
        step_r: ``(n + 1, 3)``: ``nu_j u_R,j``, one unit along the right rulings.
        width_l: ``(n,)`` panel widths of a unit left strip (they drift along the curve).
        width_r: ``(n,)`` the same for the right.
    """

    points: np.ndarray
    T: np.ndarray
    step_l: np.ndarray
    step_r: np.ndarray
    width_l: np.ndarray
    width_r: np.ndarray

    def row(self, a: float, b: float) -> np.ndarray:
        """The corner polyline ``P + a step_l + b step_r`` (``a``, ``b`` in mm)."""
        return self.points + a * self.step_l + b * self.step_r

    def edge_lengths(self, a: float, b: float) -> np.ndarray:
        """Signed lengths ``(n,)`` of that polyline's edges along the crease edges."""
        return np.einsum("ij,ij->i", np.diff(self.row(a, b), axis=0), self.T)


#: A crease vertex turning by less than this (rad) counts as straight for trimmed strips.
STRAIGHT_TURN = 1e-6
#: ... and by less than this as exactly straight (collinear samples, to round-off), or by less
#: than the round-off of its tangents where that is larger (see :func:`_turn_roundoff`).
EXACT_TURN = 1e-13


def _turn_roundoff(points: np.ndarray) -> np.ndarray:
    """Round-off ``(n - 1,)`` rad of the turn at each interior vertex: the tangents are
    differences of coordinates that carry ``eps`` times their distance from the origin, over
    the shorter of the two segments (1e-15 is ``eps`` times 4.5)."""
    h = np.linalg.norm(np.diff(points, axis=0), axis=1)
    return 1e-15 * float(np.abs(points).max()) / np.minimum(h[:-1], h[1:])


def _refuse_straight_runs(points: np.ndarray, T: np.ndarray) -> None:
    """Trimmed strips need the crease to bend somewhere, and to bend clearly or not at all.

    Where the crease runs exactly straight its rulings are square to it and flat, every
    strip boundary is straight, and the degree-4 relations there say ``0 = k * 0`` (``k`` at
    round-off, taken as 0 by ``degree4.FLAT_RATIO``): the motion comes through the rows from
    the parts that bend, so such runs build. A vertex turning by ``EXACT_TURN`` (or the
    round-off of its tangents) to ``STRAIGHT_TURN`` is neither: its rulings and ratio are set
    by differences at round-off (``k`` near 1e-12 .. 1e-6, too small to carry the motion, too
    large to be dropped). A wholly straight crease is refused too: its parallel fold lines
    fold one by one (two or three DOF).
    """
    turn = np.linalg.norm(T[1:] - T[:-1], axis=1)
    if np.all(turn < STRAIGHT_TURN):
        raise GeometryError(
            "curve",
            f"the curve is straight (samples 0 to {len(T)}, turning by less than "
            f"{STRAIGHT_TURN:g} rad): its strips would fold one by one, not as one mechanism; "
            "a tessellation or cellular block needs a curve that bends (a straight strip "
            "builds as type: strip)",
            span=(0, len(T)),
        )
    exact = np.maximum(EXACT_TURN, _turn_roundoff(points))
    nearly = np.nonzero((turn >= exact) & (turn < STRAIGHT_TURN))[0] + 1  # crease vertices
    if not len(nearly):
        return
    breaks = np.nonzero(np.diff(nearly) > 1)[0]
    first, last = int(nearly[0]), int(nearly[breaks[0]] if len(breaks) else nearly[-1])
    more = f", and {len(breaks)} more run(s)" if len(breaks) else ""
    raise GeometryError(
        "curve",
        f"the curve runs nearly straight at samples {first} to {last} (turning by as little "
        f"as {turn[nearly - 1].min():.2g} rad, above round-off but below {STRAIGHT_TURN:g}{more}): "
        "trimmed strips there would fold by round-off; bend it more there, or make the run "
        "exactly straight (collinear samples)",
        vertex=first,
        span=(first, last),
    )


#: What would work, computed (by building it) only when a refusal needs it; None: no advice.
Advice = Callable[[], str] | None
#: The same for widths that make a row turn back: takes the largest factor of the widths that
#: keeps every row running forward, and says which widths build.
WidthAdvice = Callable[[float], str] | None


def lattice(
    points: np.ndarray,
    frames: RibbonFrames,
    rulings: VRulings,
    fold_angle: float,
    advice: Advice = None,
) -> Lattice:
    """The lattice of a V, after checking that its rulings can carry trimmed strips.

    Args:
        fold_angle: the crease fold angle of the V, radians (for messages).
        advice: the fold angles that work, for a ruling refusal.

    Raises:
        GeometryError: a straight crease, a nearly straight run, or a ruling within
            :data:`MIN_RULING_ANGLE_DEG` of a crease edge.
    """
    T = frames.T
    _refuse_straight_runs(points, T)
    # the same test as the strip's: signed, so a ruling that crosses the crease is caught
    _, _, _, bad = width_limit(points, frames, rulings)
    if bad:
        raise ruling_refusal(bad, fold_angle, advice() if advice else "")
    lam, wl = trimmed_lengths(T, rulings.left)
    nu, wr = trimmed_lengths(T, rulings.right)
    return Lattice(points, T, rulings.left * lam[:, None], rulings.right * nu[:, None], wl, wr)


def _check_rows(
    grid: Lattice, coords: list[tuple[float, float]], key: str, advice: WidthAdvice = None
) -> None:
    """Every corner polyline must run forward along the crease: else panels turn over."""
    worst, where = np.inf, (0, 0.0, 0.0)
    for a, b in coords:
        mu = grid.edge_lengths(a, b)
        h = np.linalg.norm(np.diff(grid.points, axis=0), axis=1)
        scale = h / np.maximum(h - mu, 1e-300)  # mu(t) = h - t (h - mu): zero at t = scale
        j = int(np.argmin(np.where(mu < h, scale, np.inf)))
        if mu[j] < h[j] and scale[j] < worst:
            worst, where = float(scale[j]), (j, a, b)
    if worst <= 1.0:
        j = where[0]
        raise GeometryError(
            key,
            f"the widths make the corner polyline at offset ({where[1]:g}, {where[2]:g}) mm "
            f"turn back between crease vertices {j} and {j + 1} (its panels would fold over)"
            + (f"; {advice(worst)}" if advice else ""),
            vertex=j,
            span=(j, j + 1),
        )


def tessellation_rows(
    grid: Lattice, strips_left: list[float], strips_right: list[float], advice: WidthAdvice = None
) -> tuple[SheetRows, list[tuple[float, float]]]:
    """One sheet of alternating strips on both sides of the crease.

    Beyond the V, strips alternate between ``-u_R`` and ``+u_L`` on the left and between
    ``-u_L`` and ``+u_R`` on the right, so that every corner polyline joins its two strips
    along ``{+u_L, +u_R}`` or ``{-u_L, -u_R}`` (the developable joints).

    Args:
        advice: the widths that work, for widths that make a row turn back.

    Returns:
        The sheet and the lattice coordinates ``(a, b)`` of its rows, right to left.
    """
    left, right = [(0.0, 0.0)], [(0.0, 0.0)]
    for k, w in enumerate(strips_left):
        a, b = left[-1]
        left.append((a + w, b) if k % 2 == 0 else (a, b - w))
    for k, w in enumerate(strips_right):
        a, b = right[-1]
        right.append((a, b + w) if k % 2 == 0 else (a - w, b))
    coords = right[:0:-1] + left
    _check_rows(grid, coords, "pattern.strips_left", advice)
    crease = len(strips_right)
    interior = [k for k in range(1, len(coords) - 1) if k != crease]
    sheet = SheetRows(
        rows=[grid.row(a, b) for a, b in coords],
        driver_row=crease,
        curve_rows=[crease, *interior],
    )
    return sheet, coords


def _sheet_paths(m: int, k: int) -> list[list[tuple[int, int]]]:
    """Lattice points of each staircase sheet of an ``m x k`` block, in path order.

    Sheet ``c`` holds the walls whose lattice index sums to ``c``: left walls
    ``(i, q)-(i+1, q)`` and right walls ``(i, q)-(i, q+1)`` with ``i + q = c``; in order of
    ``i - q`` they form one path whose steps alternate between the two families.

    The path's direction sets the sheet's back, where its thick panels go (panels lie on
    the back of every sheet): sheet 0 runs forwards, its back outside the block; every
    other sheet backwards, its back towards the cells of its own index. So no glued line
    has thickness of two sheets in one wedge (docs/thick_glued_panels.md).
    """
    paths = []
    for c in range(m + k):
        walls = [((i, c - i), (i + 1, c - i)) for i in range(m) if 0 <= c - i <= k]
        walls += [((i, c - i), (i, c - i + 1)) for i in range(m + 1) if 0 <= c - i <= k - 1]
        points = sorted({p for w in walls for p in w}, key=lambda p: p[0] - p[1])
        paths.append(points if c == 0 else points[::-1])
    return paths


def cellular_sheets(
    grid: Lattice,
    cells: tuple[int, int],
    width_a: float,
    width_b: float,
    fold_advice: Advice = None,
    width_advice: WidthAdvice = None,
) -> tuple[list[SheetRows], list[Glue]]:
    """An ``m x k`` block of parallelogram cells, as staircase sheets glued where they meet.

    Cells ``(1, 1)`` give the cylinder: the V around the crease and the V around the opposite
    corner, glued along the other two corners. The sheets' backs (the side their thick
    panels go to) are chosen as :func:`_sheet_paths` says.

    Args:
        fold_advice: the fold angles that work, for a cell section that flattens.
        width_advice: the widths that work, for widths that make a row turn back.

    Raises:
        GeometryError: cells that turn inside out along the curve, or widths that make a
            corner polyline turn back.
    """
    m, k = cells
    section = np.einsum("ij,ij->i", np.cross(grid.step_l, grid.step_r)[:-1], grid.T)
    if np.any(section <= 0) and np.any(section >= 0):
        j = int(np.argmin(np.abs(section)))
        raise GeometryError(
            "pattern.fold_angle",
            f"the cell section flattens at crease vertex {j}: its two ruling directions turn "
            "parallel, so cells would pass through each other"
            + (f"; {fold_advice()}" if fold_advice else ""),
            vertex=j,
            span=(j, j + 1),
        )
    paths = _sheet_paths(m, k)
    coords = {(i, q) for path in paths for (i, q) in path}
    rows = [(i * width_a, q * width_b) for i, q in sorted(coords)]
    _check_rows(grid, rows, "pattern.width_a", width_advice)
    sheets, where = [], {}
    for c, path in enumerate(paths):
        rows = [grid.row(i * width_a, q * width_b) for i, q in path]
        v_type = [r for r, (i, q) in enumerate(path) if i + q == c and 0 < r < len(path) - 1]
        interior = list(range(1, len(path) - 1))
        driver = v_type[0] if v_type else interior[0]
        for r, p in enumerate(path):
            where.setdefault(p, []).append((c, r))
        sheets.append(SheetRows(rows=rows, driver_row=driver, curve_rows=[]))
    glue = [
        Glue(a[0], a[1], b[0], b[1])
        for p, places in sorted(where.items())
        if len(places) == 2
        for a, b in [sorted(places)]
    ]
    glued = {(g.sheet_a, g.row_a) for g in glue} | {(g.sheet_b, g.row_b) for g in glue}
    out = []
    for c, s in enumerate(sheets):
        listed = [r for r in range(len(s.rows)) if 0 < r < len(s.rows) - 1 or (c, r) in glued]
        listed.sort(key=lambda r: r != s.driver_row)
        out.append(SheetRows(rows=s.rows, driver_row=s.driver_row, curve_rows=listed))
    return out, glue
