"""Panels of a piece as placed on a laser sheet, and what each of their sides carries.

A piece is placed on its sheet by a :class:`~fabgen.fabrication.layout.Placement`; a
membrane build draws its sheets seen from the back (:class:`FromBack`), mirrored left to
right, which reverses the corner order of every panel and turns mountains into valleys.
Here are the panel corners and side letters in the order the labels are placed in
(:func:`placed_quads`, :func:`placed_letters`), the fold mark each side wants
(:func:`fold_letters`), the side across each crease (:func:`crease_twins`), and the
parts-list entries of the panels whose id found no room (:func:`parts_entries`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import shapely
from shapely.geometry import Polygon
from shapely.geometry.polygon import orient

from fabgen.export.labels import Labels
from fabgen.export.parts_list import PartsEntry
from fabgen.fabrication.layout import Placement
from fabgen.geometry.mesh import CreasePattern, Topology

__all__ = [
    "FromBack",
    "crease_twins",
    "cuts_panels",
    "edge_index",
    "fold_letters",
    "listed_entries",
    "parts_entries",
    "placed_letters",
    "placed_quads",
    "seen_from_back",
    "side_assignment",
]


@dataclass(frozen=True)
class FromBack:
    """A placement followed by the mirror ``x -> width - x`` of its sheet: the sheet seen
    from the back. Contours come out counter-clockwise again, as on any sheet."""

    place: Placement
    width: float

    @property
    def sheet(self) -> int:
        """The laser sheet, 0-based, as the placement's."""
        return self.place.sheet

    def apply(self, xy: np.ndarray) -> np.ndarray:
        """Crease-pattern points ``(..., 2) mm`` -> mirrored sheet points (clockwise now)."""
        out = self.place.apply(xy)
        out[..., 0] = self.width - out[..., 0]
        return out

    def apply_polygon(self, poly: Polygon) -> Polygon:
        """A shapely polygon (mm) moved onto the mirrored sheet, counter-clockwise."""
        return orient(shapely.transform(poly, self.apply), 1.0)

    def apply_polygons(self, polys: np.ndarray) -> np.ndarray:
        """:meth:`apply_polygon` of every polygon of ``polys`` ``(k,) object``, in one go."""
        return shapely.orient_polygons(shapely.transform(polys, self.apply))


def cuts_panels(hinge: str, cut_panels: bool | None) -> bool:
    """Whether every panel is cut on its own: ``cut_panels``, by default for laser-cut
    boards (``membrane`` and ``none``)."""
    return hinge in ("membrane", "none") if cut_panels is None else cut_panels


def seen_from_back(side_assign: np.ndarray) -> np.ndarray:
    """Crease letters as seen from the back: a mountain there is a valley."""
    return np.where(side_assign == "M", "V", np.where(side_assign == "V", "M", side_assign))


def placed_quads(place: Placement | FromBack, quads: np.ndarray) -> np.ndarray:
    """``(f, 4, 2)`` crease-pattern quads on the sheet, counter-clockwise (a mirrored
    placement reverses them: corner order ``3, 2, 1, 0``, so side ``j`` is old ``2 - j``)."""
    out = place.apply(quads)
    return out[:, ::-1] if isinstance(place, FromBack) else out


def placed_letters(place: Placement | FromBack, letters: np.ndarray) -> np.ndarray:
    """Side letters ``(f, 4)`` in the side order of :func:`placed_quads`."""
    return letters[:, [2, 1, 0, 3]] if isinstance(place, FromBack) else letters


def side_assignment(cp: CreasePattern, topo: Topology) -> np.ndarray:
    """``(f, 4) str``: the assignment (``M``, ``V``, ...) of the crease along each side of
    each face, side ``j`` from corner ``j`` to ``j + 1``."""
    return cp.assignment[edge_index(cp.edges, topo.edges)][topo.face_edges]


def edge_index(edges: np.ndarray, wanted: np.ndarray) -> np.ndarray:
    """``(k,) int``: the row of ``edges`` ``(e, 2)`` that is each row of ``wanted`` ``(k, 2)``.

    Raises:
        KeyError: a wanted edge is not among ``edges`` (in that direction).
    """
    scale = int(max(edges.max(initial=0), wanted.max(initial=0))) + 1
    key = edges[:, 0].astype(np.int64) * scale + edges[:, 1]
    want = wanted[:, 0].astype(np.int64) * scale + wanted[:, 1]
    order = np.argsort(key, kind="stable")
    at = np.minimum(np.searchsorted(key, want, sorter=order), len(key) - 1)
    found = order[at]
    if len(want) and not np.array_equal(key[found], want):
        raise KeyError("an edge of the topology is not an edge of the crease pattern")
    return found


def fold_letters(
    cp: CreasePattern, faces: np.ndarray, topo: Topology, side_assign: np.ndarray, scored: bool
) -> np.ndarray:
    """``(k, 4) str``: the fold mark of each side of each panel of a piece (``""``: none).

    On a scored sheet one per crease, on the face to its left; loose panels each carry the
    marks of all their creases.
    """
    marked = np.isin(side_assign[faces], ("M", "V"))
    if scored:
        marked &= topo.left_face[topo.face_edges[faces]] == faces[:, None]
    return np.where(marked, side_assign[faces], "").astype(str)


def crease_twins(topo: Topology, faces: np.ndarray) -> np.ndarray:
    """``(k, 4, 2) int``: for each side of each panel of a piece, the panel (index into
    ``faces``) and side across its crease; -1 where it has none in the piece."""
    local = np.full(len(topo.face_edges), -1)
    local[faces] = np.arange(len(faces))
    e = topo.face_edges[faces]
    mine = topo.left_face[e] == faces[:, None]
    across = np.where(mine, topo.right_face[e], topo.left_face[e])
    ok = (across >= 0) & topo.interior_edge[e]
    across = np.where(ok, across, 0)
    side = np.argmax(topo.face_edges[across] == e[..., None], axis=-1)
    out = np.stack([np.where(ok, local[across], -1), np.where(ok, side, -1)], axis=-1)
    out[out[..., 0] < 0] = -1
    return out


def parts_entries(faces: np.ndarray, found: Labels, topo: Topology) -> list[PartsEntry]:
    """The parts list's entries of one piece: its panels without their id."""
    return listed_entries(faces, found.on_panel, found.point, topo)


def listed_entries(
    faces: np.ndarray, on_panel: np.ndarray, point: np.ndarray, topo: Topology
) -> list[PartsEntry]:
    """:func:`parts_entries` from the panels' ``on_panel`` ``(k,) bool`` and their
    points ``(k, 2) mm`` (of :class:`~fabgen.export.labels.Labels`)."""
    n_faces = int(topo.face_edges.shape[0])
    engraved = np.zeros(n_faces, dtype=bool)
    engraved[faces[on_panel]] = True
    listed = np.flatnonzero(~on_panel)
    if not len(listed):
        return []
    # every listed panel's neighbours at once: across its interior creases, each once
    f = np.asarray(faces)[listed]
    e = topo.face_edges[f]  # (m, k)
    across = np.where(topo.left_face[e] == f[:, None], topo.right_face[e], topo.left_face[e])
    across = np.where(topo.interior_edge[e], across, n_faces)  # n_faces: no crease there
    across.sort(axis=1)  # ascending, as np.unique gives them; the gaps last
    valid = across < n_faces
    valid[:, 1:] &= across[:, 1:] != across[:, :-1]
    shown = valid & engraved[np.minimum(across, n_faces - 1)]
    near = np.where(shown.any(axis=1)[:, None], shown, valid)
    rows = np.where(near, across, -1).tolist()
    return [
        PartsEntry(face, point[i], tuple(g for g in row if g >= 0))
        for face, i, row in zip(f.tolist(), listed.tolist(), rows, strict=True)
    ]
