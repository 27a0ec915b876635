"""Sheets of quad strips between corner polylines, and their assembly into one pattern.

A sheet is a sequence of corner polylines (rows) that all follow the curve, ``(n + 1, 3)``
each; the quads between consecutive rows are its panels. Several sheets, glued along rows
they share, make cylinders and cellular blocks. This module turns such rows into the one
:class:`CreasePattern` every later stage reads: one vertex numbering, each sheet developed
on its own and laid out beside the others, glue pairs, and a driver crease per sheet.

See docs/geometry.md §5.2 and §5.3.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from fabgen.geometry.development import develop
from fabgen.geometry.folds import assignment_from_angles, signed_fold_angles
from fabgen.geometry.mesh import CreasePattern, topology

__all__ = ["LAYOUT_GAP", "Glue", "SheetRows", "assemble", "row_faces"]

#: Gap between sheets laid out side by side in the crease pattern, as a fraction of the
#: largest sheet's size (and at least 5 mm).
LAYOUT_GAP = 0.1


@dataclass(frozen=True)
class SheetRows:
    """One sheet: its rows in order across the sheet.

    Attributes:
        rows: corner polylines, each ``(n + 1, 3) float, mm``, ordered so that the panels
            between rows ``k`` and ``k + 1`` are ``(r_k[j], r_k[j+1], r_{k+1}[j+1],
            r_{k+1}[j])``.
        driver_row: an interior row; its middle edge drives this sheet's motion.
        curve_rows: rows listed in ``fabgen:curve_vertices`` (creases along the curve).
    """

    rows: list[np.ndarray]
    driver_row: int
    curve_rows: list[int] = field(default_factory=list)


@dataclass(frozen=True)
class Glue:
    """Row ``row_a`` of sheet ``sheet_a`` is the same polyline as ``row_b`` of ``sheet_b``."""

    sheet_a: int
    row_a: int
    sheet_b: int
    row_b: int


def row_faces(n_rows: int, n_points: int, offset: int = 0) -> np.ndarray:
    """Quads ``((n_rows - 1) * (n_points - 1), 4) int`` between consecutive rows."""
    k, j = np.meshgrid(np.arange(n_rows - 1), np.arange(n_points - 1), indexing="ij")
    k, j = k.ravel(), j.ravel()
    base = offset + k * n_points + j
    return np.column_stack([base, base + 1, base + n_points + 1, base + n_points])


def _vertex_ids(sheets: list[SheetRows]) -> list[np.ndarray]:
    """``ids[s][k]``: vertex ids of row ``k`` of sheet ``s``."""
    ids, offset = [], 0
    for sheet in sheets:
        n = len(sheet.rows[0])
        ids.append(offset + np.arange(len(sheet.rows) * n).reshape(len(sheet.rows), n))
        offset += len(sheet.rows) * n
    return ids


def _middle_face(sheet: SheetRows) -> int:
    """A face beside the middle of the driver row (development starts there)."""
    n = len(sheet.rows[0]) - 1
    strip = min(sheet.driver_row, len(sheet.rows) - 2)
    return strip * n + n // 2


def _upright(p: np.ndarray) -> np.ndarray:
    """Rotate a developed sheet (no reflection) so that its long axis lies along x."""
    c = p - p.mean(axis=0)
    _, vec = np.linalg.eigh(c.T @ c)
    axis = vec[:, -1]
    rot = np.array([[axis[0], axis[1]], [-axis[1], axis[0]]])
    return c @ rot.T


def _layout(parts: list[np.ndarray]) -> list[np.ndarray]:
    """Lay developed sheets out in rows, without overlap, in a roughly 3:2 rectangle.

    A single sheet keeps the orientation of its development.
    """
    if len(parts) == 1:
        return [parts[0] - parts[0].min(axis=0)]
    parts = [_upright(p) for p in parts]
    sizes = [np.ptp(p, axis=0) for p in parts]
    gap = max(LAYOUT_GAP * max(float(s.max()) for s in sizes), 5.0)
    area = sum(float((s[0] + gap) * (s[1] + gap)) for s in sizes)
    row_width = max(max(float(s[0]) for s in sizes), np.sqrt(1.5 * area))
    out, x, y, row_height = [], 0.0, 0.0, 0.0
    for p, size in zip(parts, sizes, strict=True):
        if x > 0 and x + size[0] > row_width:
            x, y, row_height = 0.0, y + row_height + gap, 0.0
        out.append(p - p.min(axis=0) + np.array([x, y]))
        x += float(size[0]) + gap
        row_height = max(row_height, float(size[1]))
    return out


def assemble(sheets: list[SheetRows], glue: list[Glue] | None = None) -> CreasePattern:
    """The crease pattern of one or more sheets.

    The main crease, on the input curve, is the driver row of sheet 0; its middle edge is the
    pattern's driver. Fold angles and the mountain/valley assignment are measured from the
    designed state.

    Args:
        sheets: the sheets; sheet 0 carries the input curve.
        glue: rows that are one polyline in every folded state.
    """
    glue = glue or []
    ids = _vertex_ids(sheets)
    verts = np.vstack([np.vstack(s.rows) for s in sheets])
    faces, face_sheet = [], []
    for k, sheet in enumerate(sheets):
        f = row_faces(len(sheet.rows), len(sheet.rows[0]), int(ids[k][0, 0]))
        faces.append(f)
        face_sheet.append(np.full(len(f), k))
    faces_all = np.vstack(faces)
    topo = topology(faces_all, len(verts))
    angles = signed_fold_angles(verts, faces_all, topo)
    flat = np.zeros((len(verts), 2))
    parts = []
    for k, f in enumerate(faces):
        used = ids[k].ravel()
        local = np.searchsorted(used, f)
        whole = len(sheets) == 1 and len(used) == len(verts)  # one sheet: the mesh's topology
        parts.append(develop(verts[used], local, _middle_face(sheets[k]), topo if whole else None))
    for k, p in enumerate(_layout(parts)):
        flat[ids[k].ravel()] = p
    # topology's edges are sorted (a < b, lexicographic): an edge's id by binary search
    edge_key = topo.edges[:, 0].astype(np.int64) * len(verts) + topo.edges[:, 1]

    def middle_edge(row: np.ndarray) -> int:
        mid = (len(row) - 1) // 2
        a, b = sorted((int(row[mid]), int(row[mid + 1])))
        e = int(np.searchsorted(edge_key, a * len(verts) + b))
        if e == len(edge_key) or edge_key[e] != a * len(verts) + b:
            raise KeyError((a, b))
        return e

    drivers = np.array([middle_edge(ids[k][s.driver_row]) for k, s in enumerate(sheets)])
    pairs = [np.column_stack([ids[g.sheet_a][g.row_a], ids[g.sheet_b][g.row_b]]) for g in glue]
    glued_b = {(g.sheet_b, g.row_b) for g in glue}
    curves = [
        ids[k][r] for k, s in enumerate(sheets) for r in s.curve_rows if (k, r) not in glued_b
    ]
    return CreasePattern(
        vertices_2d=flat,
        vertices_3d=verts,
        faces=faces_all,
        edges=topo.edges,
        assignment=assignment_from_angles(angles, topo.interior_edge),
        fold_angle=angles,
        curve_vertices=curves,
        driver_edge=int(drivers[0]),
        face_sheet=np.concatenate(face_sheet),
        glue=np.vstack(pairs) if pairs else np.zeros((0, 2), dtype=int),
        sheet_drivers=drivers,
    )
