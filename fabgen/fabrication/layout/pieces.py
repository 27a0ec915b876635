"""The pieces of a crease pattern: its connected parts, their outlines and their columns.

A *piece* is one connected sheet of the crease pattern (``cp.face_sheet``): it is cut out
as one part (:func:`find_pieces`), along its outline (:func:`piece_outline`). Its faces are
numbered in columns between two rulings along the curve (:func:`piece_columns`), where a
piece would be split.
"""

from __future__ import annotations

import numpy as np
import shapely
from shapely.geometry import Polygon
from shapely.geometry.polygon import orient

from fabgen.fabrication.layout.placement import LayoutError
from fabgen.geometry.locate import face_span
from fabgen.geometry.mesh import CreasePattern, topology

__all__ = ["find_pieces", "piece_columns", "piece_outline"]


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
    # one integer per (sheet, component), in the same order as the pairs (a 1-D unique)
    sheet = np.asarray(cp.face_sheet, dtype=np.int64)
    key = sheet * (int(comp.max()) + 1) + comp[faces[:, 0]]
    _, group = np.unique(key, return_inverse=True)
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
    border = _border_sides(sub, cp.n_vertices)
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


def _border_sides(sub: np.ndarray, n_vertices: int) -> np.ndarray:
    """``(k, m) bool``: the sides of the faces ``sub`` ``(k, m)`` with no face across them.

    As ``~topology(sub).interior_edge[face_edges]``: on a consistently oriented mesh a side
    ``a -> b`` has a face across it where some face runs ``b -> a``; an inconsistent mesh
    (a side run twice the same way) is left to ``topology``, which refuses it.
    """
    a = sub.astype(np.int64)
    b = np.roll(a, -1, axis=1)
    side = a * n_vertices + b
    keys = np.sort(side.ravel())
    if len(keys) > 1 and np.any(keys[1:] == keys[:-1]):
        topo = topology(sub, n_vertices)  # raises
        return ~topo.interior_edge[topo.face_edges]  # pragma: no cover
    back = b * n_vertices + a
    at = np.minimum(np.searchsorted(keys, back), len(keys) - 1)
    return keys[at] != back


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
