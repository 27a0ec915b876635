"""Laser-sheet layout: the crease pattern's pieces placed on sheets of the laser bed.

A *piece* is one connected sheet of the crease pattern (``cp.face_sheet``): it is cut out
as one part. Pieces are turned (never mirrored: the front of the pattern stays up) to their
tightest bounding rectangle and packed in shelves onto as many laser sheets as they need,
inside a margin and apart by a spacing, both measured from the kerf-compensated contour.

Two designs are refused with a :class:`LayoutError` that says what would work: a piece
larger than the sheet, and a piece whose development overlaps itself in the plane (a long or
tightly wound curve develops into a spiral whose turns lie on top of each other, GEOMETRY.md
section 5). For the second, the number of pieces it needs is found by a greedy split along
the rulings (the quad columns across the curve); the split itself is not made.

Numpy and shapely only; the writers read :class:`SheetLayout`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import shapely
from shapely.geometry import Polygon
from shapely.geometry.polygon import orient

from fabgen.geometry.errors import GeometryError
from fabgen.geometry.locate import face_span
from fabgen.geometry.mesh import CreasePattern, topology

__all__ = [
    "DEFAULT_MARGIN",
    "DEFAULT_SPACING",
    "MITRE_LIMIT",
    "OVERLAP_AREA_TOL",
    "LayoutError",
    "Placement",
    "SheetLayout",
    "SelfOverlap",
    "find_pieces",
    "kerf_offset",
    "layout_sheets",
    "piece_columns",
    "piece_outline",
    "self_overlap",
    "spread_apart",
]

#: mm between the sheet edge and any kerf-compensated contour.
DEFAULT_MARGIN = 5.0
#: mm between the bounding rectangles of two pieces' kerf-compensated contours.
DEFAULT_SPACING = 5.0
#: Mitre limit of kerf offsets (ratio of the mitre length to the offset, GEOS convention):
#: sharper corners are bevelled there, so no contour moves further than this times kerf/2.
MITRE_LIMIT = 5.0
#: mm^2: two faces overlap if their interiors share more than this area.
OVERLAP_AREA_TOL = 1e-6


class LayoutError(GeometryError):
    """A crease pattern that cannot be laid out on the configured sheets.

    Attributes:
        pieces_needed: for a self-overlapping piece, how many pieces a split along rulings
            needs (None for other refusals).
    """

    def __init__(
        self,
        key: str,
        message: str,
        pieces_needed: int | None = None,
        span: tuple[int, int] | None = None,
    ) -> None:
        super().__init__(key, message, span=span)
        self.pieces_needed = pieces_needed


@dataclass(frozen=True)
class SelfOverlap:
    """Faces of one piece whose interiors lie on top of each other in the crease pattern.

    Attributes:
        pairs: ``(k, 2) int``: face ids (of the crease pattern) that overlap, ``k = 0`` if none.
        area: ``(k,) float, mm^2``: the area each pair shares.
        pieces_needed: pieces a greedy split along rulings needs so that none overlaps
            itself (1 when nothing overlaps); 0 if a split along rulings cannot help (two
            faces of one column overlap).
        cuts: the column indices where the greedy split starts a new piece.
    """

    pairs: np.ndarray
    area: np.ndarray
    pieces_needed: int
    cuts: list[int] = field(default_factory=list)

    @property
    def overlaps(self) -> bool:
        return len(self.pairs) > 0


@dataclass(frozen=True)
class Placement:
    """Where one piece goes: ``x_sheet = R(angle) @ x_cp + offset``, in mm.

    Attributes:
        piece: index into :attr:`SheetLayout.pieces`.
        sheet: laser sheet, 0-based (file ``_sheet_01`` is sheet 0).
        angle: rad, counter-clockwise rotation; never a reflection.
        offset: ``(2,) float, mm``.
    """

    piece: int
    sheet: int
    angle: float
    offset: np.ndarray

    @property
    def matrix(self) -> np.ndarray:
        """``(2, 2)`` rotation."""
        c, s = np.cos(self.angle), np.sin(self.angle)
        return np.array([[c, -s], [s, c]])

    def apply(self, xy: np.ndarray) -> np.ndarray:
        """Crease-pattern points ``(..., 2) mm`` -> sheet points ``(..., 2) mm``."""
        return np.asarray(xy, dtype=float) @ self.matrix.T + self.offset

    def apply_polygon(self, poly: Polygon) -> Polygon:
        """A shapely polygon moved onto the sheet."""
        return shapely.transform(poly, self.apply)


@dataclass(frozen=True)
class SheetLayout:
    """Pieces of a crease pattern placed on laser sheets.

    Attributes:
        pieces: face ids of each piece, ``(k_i,) int``.
        outlines: each piece's outline in crease-pattern coordinates (mm), exterior
            counter-clockwise, holes clockwise; not kerf-compensated.
        placements: one per piece, in piece order.
        sheet_size: ``(width, height)`` mm of one laser sheet.
        margin: mm kept free along the sheet edges.
        spacing: mm between pieces' bounding rectangles.
        kerf: mm, the kerf the layout left room for.
    """

    pieces: list[np.ndarray]
    outlines: list[Polygon]
    placements: list[Placement]
    sheet_size: tuple[float, float]
    margin: float
    spacing: float
    kerf: float

    @property
    def n_sheets(self) -> int:
        return 1 + max(p.sheet for p in self.placements) if self.placements else 0

    def on_sheet(self, sheet: int) -> list[int]:
        """Piece ids on laser sheet ``sheet`` (0-based)."""
        return [p.piece for p in self.placements if p.sheet == sheet]

    def vertex_positions(self, cp: CreasePattern) -> tuple[np.ndarray, np.ndarray]:
        """Every vertex on its laser sheet.

        Returns:
            ``xy`` ``(n, 2) float, mm`` (NaN for vertices of no face) and ``sheet``
            ``(n,) int`` (-1 for those).
        """
        xy = np.full((cp.n_vertices, 2), np.nan)
        sheet = np.full(cp.n_vertices, -1)
        for faces, place in zip(self.pieces, self.placements, strict=True):
            ids = np.unique(cp.faces[faces])
            xy[ids] = place.apply(cp.vertices_2d[ids])
            sheet[ids] = place.sheet
        return xy, sheet


def kerf_offset(poly: Polygon, kerf: float) -> Polygon:
    """The laser path around a part: its outline moved outwards by ``kerf / 2``.

    The exterior grows and holes shrink (the beam runs in the waste on both), with mitre
    joins so that corners stay sharp (bevelled beyond :data:`MITRE_LIMIT`).

    Args:
        poly: the part as designed, mm.
        kerf: mm, the width the beam burns away.

    Returns:
        The offset polygon, exterior counter-clockwise, holes clockwise.
    """
    if kerf <= 0:
        return orient(poly, 1.0)
    out = poly.buffer(kerf / 2, join_style="mitre", mitre_limit=MITRE_LIMIT)
    if not isinstance(out, Polygon):  # pragma: no cover - a valid polygon grows into one
        raise ValueError("the kerf offset of a contour split into several parts")
    return orient(out, 1.0)


def find_pieces(cp: CreasePattern) -> list[np.ndarray]:
    """The connected pieces of a crease pattern: faces of one sheet joined by vertices.

    Returns:
        One ``(k,) int`` array of face ids per piece, ordered by sheet and then by first face.
    """
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    faces = np.asarray(cp.faces)
    if len(faces) == 0:
        return []
    # vertices joined along every face's corners: a piece is a component of that graph
    a, b = faces.ravel(), np.roll(faces, -1, axis=1).ravel()
    graph = coo_matrix((np.ones(len(a), dtype=np.int8), (a, b)), (cp.n_vertices,) * 2)
    _, comp = connected_components(graph, directed=False)
    key = np.stack([np.asarray(cp.face_sheet, dtype=np.int64), comp[faces[:, 0]]], axis=1)
    _, group = np.unique(key, axis=0, return_inverse=True)
    group = group.ravel()
    order = np.argsort(group, kind="stable")  # faces of a group in increasing order
    starts = np.flatnonzero(np.r_[True, np.diff(group[order]) != 0])
    pieces = np.split(order, starts[1:])
    pieces.sort(key=lambda g: (int(cp.face_sheet[g[0]]), int(g[0])))
    return [np.asarray(g, dtype=int) for g in pieces]


def piece_outline(cp: CreasePattern, faces: np.ndarray) -> Polygon:
    """Outline of a piece in crease-pattern coordinates (mm), from its border edges.

    The border sides of the (counter-clockwise) faces are chained into loops: the one of
    positive area is the exterior, the others holes. Where that is not a simple polygon
    (a border that touches itself), the union of the faces is used.
    """
    sub = cp.faces[faces]
    topo = topology(sub, cp.n_vertices)
    border = ~topo.interior_edge[topo.face_edges]
    nxt: dict[int, int] = {}
    simple = True
    for a, b in zip(sub[border], np.roll(sub, -1, axis=1)[border], strict=True):
        if int(a) in nxt:
            simple = False
            break
        nxt[int(a)] = int(b)
    rings: list[np.ndarray] = []
    if simple:
        todo = set(nxt)
        while todo:
            start = min(todo)
            loop = [start]
            todo.discard(start)
            v = nxt[start]
            while v != start:
                if v not in todo:
                    simple = False
                    break
                loop.append(v)
                todo.discard(v)
                v = nxt[v]
            if not simple:
                break
            rings.append(cp.vertices_2d[loop])
    if simple:
        areas = [_signed_area(r) for r in rings]
        outer = [r for r, a in zip(rings, areas, strict=True) if a > 0]
        holes = [r for r, a in zip(rings, areas, strict=True) if a < 0]
        if len(outer) == 1:
            poly = Polygon(outer[0], holes)
            if poly.is_valid:
                return orient(poly, 1.0)
    union = shapely.union_all([Polygon(q) for q in cp.vertices_2d[sub]])
    if not isinstance(union, Polygon):
        raise LayoutError(
            "pattern",
            "a piece of the crease pattern is not one polygon",
            span=face_span(cp, faces),
        )
    return orient(union, 1.0)


def _signed_area(ring: np.ndarray) -> float:
    x, y = ring[:, 0], ring[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))


def piece_columns(cp: CreasePattern, faces: np.ndarray) -> np.ndarray:
    """Order of each face along the curve: its column between two rulings.

    In a grid of quads, the opposite sides of every quad chain into quad strips; the strips
    that cross the sheet between two rulings are the columns, the family with more strips
    (a piece is long along its curve). Columns are numbered from one end of the piece.
    Meshes that are not such a grid fall back to breadth-first layers from an extreme face.

    Returns:
        ``(k,) int``, one column per face of ``faces``, ``0 .. n_columns - 1``.
    """
    sub = cp.faces[faces]
    topo = topology(sub, cp.n_vertices)
    fe = topo.face_edges
    parent = np.arange(len(topo.edges))

    def find(i: int) -> int:
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    if sub.shape[1] == 4:
        for a, b in ((0, 2), (1, 3)):
            for e0, e1 in zip(fe[:, a], fe[:, b], strict=True):
                r0, r1 = find(int(e0)), find(int(e1))
                if r0 != r1:
                    parent[r1] = r0
        fam = [np.array([find(int(e)) for e in fe[:, k]]) for k in (0, 1)]
        if not np.any(fam[0] == fam[1]):
            # faces of one column share the class of sides 0/2 (family 0) or of 1/3
            across = 0 if len(np.unique(fam[0])) >= len(np.unique(fam[1])) else 1
            cols = _path_order(fam[across], fe[:, 1 - across], fe[:, 3 - across], topo)
            if cols is not None:
                return cols
    return _bfs_layers(topo, len(sub))


def _path_order(
    col_class: np.ndarray, side_a: np.ndarray, side_b: np.ndarray, topo
) -> np.ndarray | None:
    """Number column classes along the path their shared rulings form, or None."""
    classes, col = np.unique(col_class, return_inverse=True)
    n = len(classes)
    if n == 1:
        return np.zeros(len(col), dtype=int)
    edge_cols: dict[int, set[int]] = {}
    for f in range(len(col)):
        for e in (side_a[f], side_b[f]):
            if topo.interior_edge[e]:
                edge_cols.setdefault(int(e), set()).add(int(col[f]))
    adj: list[set[int]] = [set() for _ in range(n)]
    for cs in edge_cols.values():
        if len(cs) == 2:
            a, b = cs
            adj[a].add(b)
            adj[b].add(a)
        elif len(cs) > 2:
            return None
    degree = np.array([len(a) for a in adj])
    if np.any(degree > 2):
        return None
    ends = np.flatnonzero(degree <= 1)
    start = int(ends[0]) if len(ends) else 0  # a closed ring of columns: start anywhere
    order = [start]
    seen = {start}
    while len(order) < n:
        nxt = [c for c in adj[order[-1]] if c not in seen]
        if not nxt:
            return None
        order.append(min(nxt))
        seen.add(order[-1])
    rank = np.empty(n, dtype=int)
    rank[np.array(order)] = np.arange(n)
    return rank[col]


def _bfs_layers(topo, n_faces: int) -> np.ndarray:
    adj: list[list[int]] = [[] for _ in range(n_faces)]
    inner = np.flatnonzero(topo.interior_edge)
    for a, b in zip(topo.left_face[inner], topo.right_face[inner], strict=True):
        adj[a].append(int(b))
        adj[b].append(int(a))

    def layers(root: int) -> np.ndarray:
        dist = np.full(n_faces, -1)
        dist[root] = 0
        queue = [root]
        for f in queue:
            for g in adj[f]:
                if dist[g] < 0:
                    dist[g] = dist[f] + 1
                    queue.append(g)
        dist[dist < 0] = dist.max() + 1
        return dist

    return layers(int(np.argmax(layers(0))))


def _overlap_pairs(polys: np.ndarray, quads: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Pairs ``(k, 2)`` of polygons (local ids) whose interiors overlap, and their areas."""
    tree = shapely.STRtree(polys)
    i, j = tree.query(polys, predicate="intersects")
    keep = i < j
    i, j = i[keep], j[keep]
    shared = (quads[i][:, :, None] == quads[j][:, None, :]).any(axis=(1, 2))
    i, j = i[~shared], j[~shared]
    area = shapely.area(shapely.intersection(polys[i], polys[j]))
    big = area > OVERLAP_AREA_TOL
    return np.column_stack([i[big], j[big]]).astype(int), area[big]


def _greedy_cuts(n_cols: int, conflicts: np.ndarray) -> tuple[int, list[int]]:
    """Fewest runs of consecutive columns so that no run holds both ends of a conflict.

    Args:
        conflicts: ``(k, 2) int`` column pairs ``a <= b``; ``a == b`` cannot be resolved.

    Returns:
        The number of runs (0 if some conflict lies in one column) and where runs start.
    """
    if len(conflicts) and np.any(conflicts[:, 0] == conflicts[:, 1]):
        return 0, []
    latest = np.full(n_cols, -1)
    if len(conflicts):
        np.maximum.at(latest, conflicts[:, 1], conflicts[:, 0])
    start, cuts = 0, []
    for c in range(n_cols):
        if latest[c] >= start:
            start = c
            cuts.append(c)
    return len(cuts) + 1, cuts


def self_overlap(cp: CreasePattern, faces: np.ndarray | None = None) -> SelfOverlap:
    """Faces of one piece that lie on top of each other in the plane.

    Faces that share an edge or a vertex are neighbours and never count; any other two
    whose interiors share more than :data:`OVERLAP_AREA_TOL` do (shapely STRtree).

    Args:
        cp: the crease pattern.
        faces: ``(k,) int`` face ids of one piece; default all faces (one-piece patterns).

    Returns:
        The overlapping pairs and the pieces a greedy split along rulings needs.
    """
    faces = np.arange(cp.n_faces) if faces is None else np.asarray(faces, dtype=int)
    quads = cp.faces[faces]
    polys = shapely.polygons(cp.vertices_2d[quads])
    pairs, area = _overlap_pairs(polys, quads)
    if len(pairs) == 0:
        return SelfOverlap(np.zeros((0, 2), dtype=int), np.zeros(0), 1, [])
    cols = piece_columns(cp, faces)
    cc = np.sort(cols[pairs], axis=1)
    n, cuts = _greedy_cuts(int(cols.max()) + 1, cc)
    return SelfOverlap(faces[pairs], area, n, cuts)


@dataclass(frozen=True)
class _Orientation:
    angle: float
    lo: np.ndarray  # (2,) rotated bounding box corner, raw contour
    size: np.ndarray  # (2,) padded size: bounding box + 2 * clearance


def _orientations(hull: np.ndarray, clearance: float) -> list[_Orientation]:
    """Candidate turns of a piece: its tightest rectangle, principal axis, as is; +90 deg."""
    base = [0.0]
    rect = np.asarray(shapely.oriented_envelope(Polygon(hull)).exterior.coords)
    if len(rect) >= 3:
        d = rect[1] - rect[0]
        base.append(-float(np.arctan2(d[1], d[0])))
    c = hull - hull.mean(axis=0)
    _, vec = np.linalg.eigh(c.T @ c)
    base.append(-float(np.arctan2(vec[1, -1], vec[0, -1])))
    out = []
    for b in base:
        for quarter in range(2):
            # a half turn changes no bounding box: keep the angle within +-90 degrees
            ang = float(np.pi / 2 - np.remainder(np.pi / 2 - b - quarter * np.pi / 2, np.pi))
            rot = np.array([[np.cos(ang), -np.sin(ang)], [np.sin(ang), np.cos(ang)]])
            p = hull @ rot.T
            lo, hi = p.min(axis=0), p.max(axis=0)
            out.append(_Orientation(ang, lo, hi - lo + 2 * clearance))
    return out


def _split_for_size(
    cp: CreasePattern, faces: np.ndarray, usable: np.ndarray, clearance: float
) -> int:
    """Pieces a greedy split along rulings needs for every run to fit ``usable`` (0: never)."""
    cols = piece_columns(cp, faces)
    pts_by_col = [
        cp.vertices_2d[np.unique(cp.faces[faces[cols == c]])] for c in range(cols.max() + 1)
    ]

    def fits(pts: np.ndarray) -> bool:
        hull = np.asarray(shapely.convex_hull(shapely.multipoints(pts)).exterior.coords)
        return any(np.all(o.size <= usable) for o in _orientations(hull, clearance))

    count, run = 1, [pts_by_col[0]]
    if not fits(run[0]):
        return 0
    for pts in pts_by_col[1:]:
        if fits(np.vstack(run + [pts])):
            run.append(pts)
        elif fits(pts):
            count, run = count + 1, [pts]
        else:
            return 0
    return count


def layout_sheets(
    cp: CreasePattern,
    sheet: tuple[float, float] | list[float],
    kerf: float = 0.15,
    margin: float = DEFAULT_MARGIN,
    spacing: float = DEFAULT_SPACING,
    reserve: float = 0.0,
) -> SheetLayout:
    """Place every piece of a crease pattern on laser sheets.

    Each piece is turned to one of a few candidate angles (its tightest bounding rectangle,
    its principal axis, as it is, each also turned by 90 degrees) and packed in shelves:
    tallest pieces first, each into the first shelf of the first sheet it fits, else onto a
    new shelf, else onto a new sheet. Room is left for the kerf offset (up to
    ``MITRE_LIMIT * kerf / 2`` at sharp corners).

    Args:
        cp: the crease pattern; ``vertices_2d`` ``(n, 2) mm``, faces counter-clockwise.
        sheet: ``(width, height)`` mm of the laser bed.
        kerf: mm.
        margin: mm free along the sheet edges.
        spacing: mm between pieces.
        reserve: mm kept free along the top of every sheet (inside the margin, and
            ``spacing`` from the pieces), e.g. for an engraved parts list.

    Returns:
        The layout.

    Raises:
        LayoutError: a piece overlaps itself in the plane (``key == "curve"``; the message
            and ``pieces_needed`` say how many pieces a split along rulings needs), or a
            piece is larger than the sheet at every rotation (``key == "fabrication.sheet"``).
    """
    size = np.asarray(sheet, dtype=float)
    usable = size - 2 * margin
    if reserve > 0 and size.shape == (2,):
        usable = usable - [0.0, reserve + spacing]
    if size.shape != (2,) or np.any(usable <= 0):
        raise LayoutError(
            "fabrication.sheet",
            f"a {_dims(size)} mm sheet leaves no room inside {margin:g} mm margins"
            f"{_reserved(reserve)}",
        )
    pieces = find_pieces(cp)
    for faces in pieces:
        found = self_overlap(cp, faces)
        if found.overlaps:
            raise _overlap_error(cp, faces, found, len(pieces))
    clearance = MITRE_LIMIT * kerf / 2
    outlines = [piece_outline(cp, f) for f in pieces]
    options = []
    for k, poly in enumerate(outlines):
        hull = np.asarray(poly.convex_hull.exterior.coords)
        cands = [o for o in _orientations(hull, clearance) if np.all(o.size <= usable)]
        if not cands:
            raise _size_error(cp, k, pieces, hull, size, usable, margin, clearance, reserve)
        options.append(cands)
    placements = _pack(options, usable, margin, spacing, clearance)
    return SheetLayout(
        pieces, outlines, placements, (float(size[0]), float(size[1])), margin, spacing, kerf
    )


def _pack(
    options: list[list[_Orientation]],
    usable: np.ndarray,
    margin: float,
    spacing: float,
    clearance: float,
) -> list[Placement]:
    """Shelf packing of padded bounding rectangles; returns placements in piece order."""
    order = sorted(
        range(len(options)),
        key=lambda k: (-min(float(o.size[1]) for o in options[k]), k),
    )
    # per sheet: list of shelves [y, height, x_cursor]; and the y where the next shelf starts
    sheets: list[list[list[float]]] = []
    tops: list[float] = []
    placed: dict[int, Placement] = {}

    def put(k: int, o: _Orientation, s: int, x: float, y: float) -> None:
        corner = np.array([x, y]) + margin + clearance
        placed[k] = Placement(k, s, o.angle, corner - o.lo)

    for k in order:
        by_width = sorted(options[k], key=lambda o: (float(o.size[0]), float(o.size[1])))
        by_height = sorted(options[k], key=lambda o: (float(o.size[1]), float(o.size[0])))
        done = False
        for s, shelves in enumerate(sheets):
            for shelf in shelves:
                y, height, x = shelf
                gap = spacing if x > 0 else 0.0
                for o in by_width:
                    if o.size[1] <= height and x + gap + o.size[0] <= usable[0]:
                        put(k, o, s, x + gap, y)
                        shelf[2] = x + gap + float(o.size[0])
                        done = True
                        break
                if done:
                    break
            if done:
                break
            for o in by_height:
                y = tops[s] + (spacing if shelves else 0.0)
                if y + o.size[1] <= usable[1]:
                    put(k, o, s, 0.0, y)
                    shelves.append([y, float(o.size[1]), float(o.size[0])])
                    tops[s] = y + float(o.size[1])
                    done = True
                    break
            if done:
                break
        if not done:
            o = by_height[0]
            put(k, o, len(sheets), 0.0, 0.0)
            sheets.append([[0.0, float(o.size[1]), float(o.size[0])]])
            tops.append(float(o.size[1]))
    return [placed[k] for k in range(len(options))]


def _reserved(reserve: float) -> str:
    return f" and {reserve:.0f} mm for the parts list" if reserve > 0 else ""


def _dims(v: np.ndarray) -> str:
    return f"{v[0]:.1f} x {v[1]:.1f}"


def _overlap_error(
    cp: CreasePattern, faces: np.ndarray, found: SelfOverlap, n_pieces: int
) -> LayoutError:
    a, b = (int(x) for x in found.pairs[np.argmax(found.area)])
    where = "the crease pattern"
    if n_pieces > 1:
        where = f"sheet {int(cp.face_sheet[faces[0]])} of the crease pattern"
    text = (
        f"{where} overlaps itself in the plane: {len(found.pairs)} pairs of panels lie on "
        f"top of each other (panels {a} and {b} share {found.area.max():.1f} mm^2), so it "
        "cannot be cut from one sheet; the curve develops into a spiral whose turns cover "
        "each other. "
    )
    if found.pieces_needed > 1:
        text += (
            f"Split along rulings it needs {found.pieces_needed} pieces that do not overlap "
            f"(new pieces at panel columns {', '.join(str(c) for c in found.cuts)}): "
            f"make it from {found.pieces_needed} shorter curves split there"
        )
    else:  # fewer turns or a larger radius would be guesses: nothing here builds them
        text += "A split along rulings does not help: two panels of one column overlap"
    # the two panels that share the most: one place on the curve over another
    return LayoutError("curve", text, found.pieces_needed, span=face_span(cp, [a, b]))


def _size_error(
    cp: CreasePattern,
    k: int,
    pieces: list[np.ndarray],
    hull: np.ndarray,
    size: np.ndarray,
    usable: np.ndarray,
    margin: float,
    clearance: float,
    reserve: float = 0.0,
) -> LayoutError:
    best = min(_orientations(hull, clearance), key=lambda o: float(np.prod(o.size)))
    dims = np.sort(best.size)[::-1]
    need = dims + 2 * margin + [0.0, float(size[1] - 2 * margin - usable[1])]  # and the band
    name = f"piece {k + 1} of {len(pieces)}" if len(pieces) > 1 else "the crease pattern"
    text = (
        f"{name} measures {_dims(dims)} mm at its tightest rotation and does not fit the "
        f"{size[0]:g} x {size[1]:g} mm sheet ({_dims(usable)} mm inside {margin:g} mm "
        f"margins{_reserved(reserve)}) at any rotation; fabrication.sheet needs at least "
        f"[{np.ceil(need[0]):g}, {np.ceil(need[1]):g}]"
    )
    split = _split_for_size(cp, pieces[k], usable, clearance)
    if split > 1:
        text += f", or a shorter curve (split along rulings it would take {split} pieces)"
    return LayoutError("fabrication.sheet", text, span=face_span(cp, pieces[k]))


def spread_apart(footprints: np.ndarray, gap: float, steps: int = 12) -> np.ndarray:
    """Shifts that move convex footprints apart until every two are more than ``gap`` apart.

    Each footprint moves away from the middle of all of them, along its own centre's offset
    times one common factor, the smallest that bisection finds to keep every pair apart (two
    disjoint convex parts only part further as the factor grows: the line that separates
    them has each centre on its own side). The layout stays recognisable: panels keep their
    places and turns, only the gaps grow.

    Args:
        footprints: ``(f, k, 2) mm``: convex polygons (e.g. the straight panels' quads).
        gap: mm, the least distance wanted between any two.
        steps: bisection steps on the factor (12 pin it to 1/4096 of its bracket: the
            parts end at most that share of their spread further apart than they need).

    Returns:
        ``(f, 2) mm``: the shift of each footprint (zeros where they are apart already; a
        layout that lies on itself, two centres on one point, is spread as far as it goes,
        the overlap being refused by :func:`self_overlap` where it matters, on the sheets).
    """
    footprints = np.asarray(footprints, dtype=float)
    centre = footprints.mean(axis=1)
    away = centre - centre.mean(axis=0)

    def too_close(factor: float) -> bool:
        polys = shapely.polygons(footprints + factor * away[:, None])
        i, j = shapely.STRtree(polys).query(polys, predicate="dwithin", distance=gap)
        return bool(np.any(i != j))

    if len(footprints) < 2 or not too_close(0.0):
        return np.zeros_like(away)
    lo, hi = 0.0, 1.0 / 16
    while too_close(hi):
        if hi > 2.0**20:  # coincident centres (a layout on top of itself): none parts them
            return hi * away
        lo, hi = hi, 2 * hi
    for _ in range(steps):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if too_close(mid) else (lo, mid)
    return hi * away
