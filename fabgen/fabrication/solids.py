"""Panels and flexure hinges as exact B-rep solids, and the flexure strips as polyhedra.

Every panel (and every flexure strip) is a convex hexahedron given by its 8 corners in the
layout of :data:`fabgen.fabrication.panels.HEX_TRIANGLES`: front quad 0-3 counter-clockwise
seen from the front, back quad 4-7 behind it. :func:`panel_solid` builds the B-rep directly
from its planar faces (shared vertices and edges, one plane per face, a closed shell, a
solid): no booleans, no tessellation, so each solid is exact and costs well under a
millisecond. This is the only module that imports the CAD kernel (build123d / OCP), and only
inside the functions that need it, so importing fabgen stays light.

Hinge styles (``fabrication.hinge``):

* ``membrane``: panels only, the straight prisms cut from board
  (:func:`fabgen.fabrication.made.as_made`); the membrane is a separate material, cut
  from the DXF.
* ``flexure``: tapered panels and :func:`flexure_strips`, thin printed strips on the
  hinge-surface side across every interior crease, so that the flat layout prints as one
  body per sheet.
* ``none``: loose straight-cut panels; the hinge gap is already in the panels
  (``panel_solids(gap=...)``).
* ``scored``: no solids are written (a sheet that folds itself is not printed).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from fabgen.fabrication.panels import HEX_TRIANGLES, PanelSolids
from fabgen.geometry.mesh import CreasePattern, topology

if TYPE_CHECKING:  # pragma: no cover
    import build123d
    from OCP.TopoDS import TopoDS_Solid

__all__ = [
    "HEX_QUADS",
    "MERGE_TOLERANCE",
    "MIN_LENGTH",
    "MIN_OVERLAP",
    "PLANAR_TOLERANCE",
    "FlexureStrips",
    "flexure_strips",
    "hex_faces",
    "hex_volumes",
    "panel_compound",
    "panel_names",
    "panel_solid",
]

#: The 6 faces of a hexahedron as quads of its corner ids, counter-clockwise seen from
#: outside (the quads of ``HEX_TRIANGLES``): front, back, then side ``k`` from corner ``k``.
HEX_QUADS = np.array(
    [[0, 1, 2, 3], [4, 7, 6, 5], [0, 4, 5, 1], [1, 5, 6, 2], [2, 6, 7, 3], [3, 7, 4, 0]]
)

#: Corners closer than this are one vertex of the B-rep (mm). A panel whose back tapers to a
#: knife edge (the trim cap found by bisection) has corners ~1e-11 mm apart.
MERGE_TOLERANCE = 1e-6

#: Largest distance of a face's corner from the face's plane that is accepted (mm).
PLANAR_TOLERANCE = 1e-5

#: Shortest flexure strip along its crease, and the least it reaches into each panel (mm).
MIN_LENGTH = 1.0
MIN_OVERLAP = 0.25


def panel_names(face_ids: Sequence[int] | np.ndarray) -> list[str]:
    """Solid names ``panel_<id>`` for FOLD face ids."""
    return [f"panel_{int(i)}" for i in face_ids]


def hex_volumes(vertices: np.ndarray) -> np.ndarray:
    """Volumes of hexahedra by the divergence theorem over their outward triangles.

    Args:
        vertices: ``(..., 8, 3) float, mm``.

    Returns:
        ``(...,) float, mm^3``.
    """
    p = np.asarray(vertices, dtype=float)[..., HEX_TRIANGLES, :]  # (..., 12, 3, 3)
    det = np.einsum("...i,...i->...", p[..., 0, :], np.cross(p[..., 1, :], p[..., 2, :]))
    return det.sum(axis=-1) / 6.0


def hex_faces(
    vertices: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Planes and merged corners of hexahedra, vectorised: the faces both B-rep writers
    build (:func:`panel_solid` here, and the STEP text of :mod:`fabgen.export.step_text`).

    Args:
        vertices: ``(n, 8, 3) float, mm``, in the layout of ``HEX_TRIANGLES``.

    Returns:
        ``rep`` ``(n, 8) int``: each corner's representative (lowest id within
        :data:`MERGE_TOLERANCE`); ``normal`` ``(n, 6, 3)`` unit outward normals of the
        :data:`HEX_QUADS` (Newell), zero for a collapsed face; ``centre`` ``(n, 6, 3)``;
        ``tol`` ``(n,)``: the B-rep tolerance each solid needs, mm.

    Raises:
        ValueError: a face is not planar (corners further than :data:`PLANAR_TOLERANCE` from
            its plane).
    """
    d = np.linalg.norm(vertices[:, :, None, :] - vertices[:, None, :, :], axis=-1)
    rep = np.argmax(d < MERGE_TOLERANCE, axis=2)
    quad = vertices[:, HEX_QUADS]  # (n, 6, 4, 3)
    # a face survives the merge with 3 or more distinct corners (as _make_solid builds it)
    q_rep = rep[np.arange(len(rep))[:, None, None], HEX_QUADS]  # (n, 6, 4)
    kept = (q_rep != np.roll(q_rep, 1, axis=2)).sum(axis=2) >= 3
    newell = np.cross(quad, np.roll(quad, -1, axis=2)).sum(axis=2)
    norm = np.linalg.norm(newell, axis=-1, keepdims=True)
    ok = kept & (norm[..., 0] > 0)
    normal = np.where(ok[..., None], newell / np.where(norm > 0, norm, 1.0), 0.0)
    centre = quad.mean(axis=2)
    off = np.abs(np.einsum("nfki,nfi->nfk", quad - centre[:, :, None], normal)).max(axis=(1, 2))
    # (a collapsed face has no normal and is left out: it contributes no offset)
    if np.any(off > PLANAR_TOLERANCE):
        bad = np.flatnonzero(off > PLANAR_TOLERANCE)
        raise ValueError(
            f"hexahedra {bad[:5].tolist()} have faces that are not planar "
            f"(up to {off.max():.3g} mm off their plane)"
        )
    merged = np.any(rep != np.arange(8), axis=1)
    tol = np.maximum(np.where(merged, MERGE_TOLERANCE, 1e-7), 2 * off)
    return rep, normal, centre, tol


def _make_solid(pts: list, rep: list, normal: list, centre: list, tol: float) -> TopoDS_Solid:
    """One OCP solid from precomputed corner, plane and merge data (plain lists)."""
    from OCP.BRep import BRep_Builder
    from OCP.BRepBuilderAPI import BRepBuilderAPI_MakeEdge
    from OCP.Geom import Geom_Plane
    from OCP.gp import gp_Dir, gp_Pln, gp_Pnt
    from OCP.TopoDS import TopoDS_Face, TopoDS_Shell, TopoDS_Solid, TopoDS_Vertex, TopoDS_Wire

    builder = BRep_Builder()
    verts: dict[int, TopoDS_Vertex] = {}
    for i in sorted(set(rep)):
        v = TopoDS_Vertex()
        builder.MakeVertex(v, gp_Pnt(*pts[i]), tol)
        verts[i] = v
    edges: dict[tuple[int, int], object] = {}
    shell = TopoDS_Shell()
    builder.MakeShell(shell)
    for q, n, c in zip(HEX_QUADS.tolist(), normal, centre, strict=True):
        ids = [rep[k] for k in q]
        poly = [a for j, a in enumerate(ids) if a != ids[j - 1]]
        if len(poly) < 3 or n == [0.0, 0.0, 0.0]:
            continue  # the face collapsed to an edge or a point
        wire = TopoDS_Wire()
        builder.MakeWire(wire)
        for j, a in enumerate(poly):
            b = poly[(j + 1) % len(poly)]
            key = (a, b) if a < b else (b, a)
            edge = edges.get(key)
            if edge is None:
                edge = edges[key] = BRepBuilderAPI_MakeEdge(verts[key[0]], verts[key[1]]).Edge()
            builder.Add(wire, edge if a == key[0] else edge.Reversed())
        wire.Closed(True)
        face = TopoDS_Face()
        builder.MakeFace(face, Geom_Plane(gp_Pln(gp_Pnt(*c), gp_Dir(*n))), tol)
        builder.Add(face, wire)
        builder.Add(shell, face)
    shell.Closed(True)
    solid = TopoDS_Solid()
    builder.MakeSolid(solid)
    builder.Add(solid, shell)
    return solid


def _solids(vertices: np.ndarray) -> list[TopoDS_Solid]:
    """OCP solids of ``(n, 8, 3)`` hexahedra."""
    vertices = np.asarray(vertices, dtype=float)
    if vertices.ndim != 3 or vertices.shape[1:] != (8, 3):
        raise ValueError(f"expected (n, 8, 3) hexahedron corners, got {vertices.shape}")
    if not np.isfinite(vertices).all():
        raise ValueError("hexahedron corners must be finite")
    rep, normal, centre, tol = hex_faces(vertices)
    return [
        _make_solid(*args)
        for args in zip(
            vertices.tolist(),
            rep.tolist(),
            normal.tolist(),
            centre.tolist(),
            tol.tolist(),
            strict=True,
        )
    ]


def panel_solid(vertices8: np.ndarray) -> build123d.Solid:
    """The exact B-rep solid of one convex hexahedron, from its 6 planar faces.

    Corners closer than :data:`MERGE_TOLERANCE` become one vertex and faces that collapse
    are left out, so a panel that tapers to a knife edge is a valid wedge.

    Args:
        vertices8: ``(8, 3) float, mm``: front quad 0-3 counter-clockwise seen from the front,
            back quad 4-7 behind it (the layout of ``HEX_TRIANGLES``); every face planar.

    Returns:
        A closed, valid, outward-oriented solid.
    """
    from build123d import Solid

    return Solid(_solids(np.asarray(vertices8, dtype=float)[None])[0])


def panel_compound(
    panels_vertices: np.ndarray,
    names: Sequence[str],
    colors: np.ndarray | None = None,
    label: str = "",
) -> build123d.Compound:
    """An assembly of exact solids, one named and coloured child per hexahedron.

    Args:
        panels_vertices: ``(f, 8, 3) float, mm``: panels (or flexure strips) in any state.
        names: ``f`` child labels, e.g. :func:`panel_names` of the FOLD face ids.
        colors: ``(f, 3)`` or ``(f, 4) float`` RGB(A) in ``[0, 1]`` (e.g.
            :func:`fabgen.palette.sheet_colors`), or None for no colour.
        label: the compound's own label (the STEP file's product name).

    Returns:
        A ``Compound`` whose ``children`` are the solids, in order.
    """
    from build123d import Color, Compound, Solid

    vertices = np.asarray(panels_vertices, dtype=float)
    if len(names) != len(vertices):
        raise ValueError(f"{len(names)} names for {len(vertices)} solids")
    rgba = None
    if colors is not None:
        rgba = np.asarray(colors, dtype=float)
        if rgba.shape[0] != len(vertices) or rgba.shape[1:] not in ((3,), (4,)):
            raise ValueError(f"colors must be ({len(vertices)}, 3|4), got {rgba.shape}")
        rgba = rgba.tolist()
    children = []
    for i, shape in enumerate(_solids(vertices) if len(vertices) else []):
        solid = Solid(shape)
        solid.label = names[i]
        if rgba is not None:
            solid.color = Color(*rgba[i])
        children.append(solid)
    compound = Compound(children=children)
    compound.label = label
    return compound


@dataclass(frozen=True)
class FlexureStrips:
    """Flexure hinge strips as hexahedra, in crease-pattern coordinates.

    Attributes:
        vertices: ``(h, 8, 3) float, mm``: layout of ``HEX_TRIANGLES``; front quad on the
            hinge surface ``z = 0``, back quad at ``z = -hinge_layer`` (inside the panels'
            front layer, so the flat layout printed front-down has the flexure on the bed).
        edge: ``(h,) int``: the interior crease edge of each strip.
        width: ``(h,) float, mm``: the strip's width across its crease (``width`` unless the
            panels are too narrow for it).
    """

    vertices: np.ndarray
    edge: np.ndarray
    width: np.ndarray

    @property
    def names(self) -> list[str]:
        """Solid names ``flexure_<edge id>``."""
        return [f"flexure_{int(e)}" for e in self.edge]


def _check_strip_sizes(hinge_layer: float, width: float, margin: float, thickness: float) -> None:
    """Raise ValueError unless ``0 < hinge_layer < thickness``, ``width > 0``, ``margin >= 0``
    (mm)."""
    if not 0 < hinge_layer < thickness:
        raise ValueError(
            f"hinge_layer {hinge_layer:g} mm must be > 0 and below the panel thickness "
            f"{thickness:g} mm"
        )
    if width <= 0 or margin < 0:
        raise ValueError("flexure width must be > 0 and margin >= 0")


def flexure_strips(
    cp: CreasePattern,
    panels: PanelSolids,
    hinge_layer: float = 0.4,
    width: float = 4.0,
    margin: float = 0.3,
) -> FlexureStrips:
    """Thin rectangular strips across every interior crease that join the flat panels.

    Each strip is a rectangle centred on its crease, ``width`` across, ``hinge_layer`` thick
    from the hinge surface ``z = 0`` to ``z = -hinge_layer``, running along the crease
    between the two panels' corners: its ends are set ``margin`` inside the neighbouring
    sides of both panels, measured on the panels' section at depth ``hinge_layer`` (where
    trimmed sides have moved furthest in), so a strip bridges only its own crease and never
    shows beyond the panels' footprint. Across a crease it spans the hinge gap and overlaps
    each panel by ``width / 2 - gap / 2``. Where a panel is narrower than that, the strip
    narrows on that side (``margin`` from the far side); where a crease is too short for the
    full width (acute corners shorten the rectangle), the strip is made narrower, down to a
    quarter of ``width`` but always reaching :data:`MIN_OVERLAP` into both panels.

    Args:
        cp: the crease pattern the panels were made for.
        panels: :func:`~fabgen.fabrication.panels.panel_solids` made with a hinge gap > 0
            (without a gap, neighbours touch and fuse into one rigid plate).
        hinge_layer: strip thickness, mm.
        width: strip width across the crease, mm.
        margin: set-back of the strip ends from the neighbouring panel sides, mm.

    Returns:
        One strip per interior edge, in edge order.

    Raises:
        ValueError: no hinge gap, a gap as wide as the strip, a layer as thick as the
            panels, or a panel too small for a strip along one of its creases.
    """
    _check_strip_sizes(hinge_layer, width, margin, panels.thickness)
    topo = topology(cp.faces, cp.n_vertices)
    edge_ids = np.flatnonzero(topo.interior_edge)
    if len(edge_ids) == 0:
        z = np.zeros((0, 8, 3))
        return FlexureStrips(z, np.zeros(0, dtype=int), np.zeros(0))
    # each panel's section at depth hinge_layer (lateral edges are straight: interpolate)
    verts = panels.vertices
    front, back = verts[:, :4, :2], verts[:, 4:, :2]
    section = front + (hinge_layer / panels.thickness) * (back - front)  # (f, 4, 2)

    a = cp.vertices_2d[topo.edges[edge_ids, 0]]
    b = cp.vertices_2d[topo.edges[edge_ids, 1]]
    length = np.linalg.norm(b - a, axis=1)
    u = (b - a) / length[:, None]
    n = np.stack([-u[:, 1], u[:, 0]], axis=1)  # towards the left face (runs a -> b)

    def side_of(face: np.ndarray) -> np.ndarray:
        """Index ``j`` of the side of ``face`` that is the crease."""
        return np.argmax(topo.face_edges[face] == edge_ids[:, None], axis=1)

    def line(face: np.ndarray, k: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Inward unit normal and a point of side ``k`` of each face's section."""
        p = section[face, k % 4]
        q = section[face, (k + 1) % 4]
        d = q - p
        d /= np.linalg.norm(d, axis=1, keepdims=True)
        return np.stack([-d[:, 1], d[:, 0]], axis=1), p

    def dist(nu: np.ndarray, p: np.ndarray, pt: np.ndarray) -> np.ndarray:
        return np.einsum("hi,hi->h", nu, pt - p)

    sides = []  # per side of the crease (+1 left face, -1 right face): bounds
    for face, sgn in ((topo.left_face[edge_ids], 1.0), (topo.right_face[edge_ids], -1.0)):
        j = side_of(face)
        lat = sgn * n  # from the crease into this face
        # the gap: this face's front edge on the crease is this far from it
        gap_half = np.minimum(
            np.einsum("hi,hi->h", verts[face, j, :2] - a, lat),
            np.einsum("hi,hi->h", verts[face, (j + 1) % 4, :2] - a, lat),
        )
        # room across: distance from the crease to the far corners of the section
        far = np.minimum(
            np.einsum("hi,hi->h", section[face, (j + 2) % 4] - a, lat),
            np.einsum("hi,hi->h", section[face, (j + 3) % 4] - a, lat),
        )
        sides.append((face, j, lat, gap_half, far))

    gap_half = np.maximum(sides[0][3], sides[1][3])
    if np.any(np.minimum(sides[0][3], sides[1][3]) <= 1e-6):
        bad = edge_ids[np.minimum(sides[0][3], sides[1][3]) <= 1e-6]
        raise ValueError(
            f"flexure hinges need a hinge gap > 0 (panel_solids(gap=...)); edges "
            f"{bad[:5].tolist()} have none: the panels would touch and fuse into a rigid plate"
        )

    def bounds(w: np.ndarray) -> tuple[list[np.ndarray], np.ndarray, np.ndarray]:
        """Half widths (left, right) and the strip's ends ``s0 < s1`` along the crease."""
        half = [np.minimum(w / 2, far - margin) for _, _, _, _, far in sides]
        s0 = np.zeros(len(edge_ids))
        s1 = length.copy()
        for (face, j, lat, _, _), h in zip(sides, half, strict=True):
            for k in (j - 1, j + 1):  # the two sides next to the crease side
                nu, p = line(face, k)
                nu_u = np.einsum("hi,hi->h", nu, u)
                safe = np.where(np.abs(nu_u) > 1e-9, nu_u, 1.0)
                for off in (np.zeros_like(h), h):  # the rectangle's corners on this side
                    pt = a + off[:, None] * lat
                    # dist(pt + s u) = dist(pt) + s nu_u >= margin
                    bound = (margin - dist(nu, p, pt)) / safe
                    s0 = np.where(nu_u > 1e-9, np.maximum(s0, bound), s0)
                    s1 = np.where(nu_u < -1e-9, np.minimum(s1, bound), s1)
        return half, s0, s1

    # narrow the strip where the panels are too small for the full width
    w = np.full(len(edge_ids), float(width))
    w_min = 2 * (gap_half + MIN_OVERLAP)
    for factor in (0.8, 0.6, 0.45, 0.35, 0.25, 0.0):
        half, s0, s1 = bounds(w)
        fits = (s1 - s0 >= MIN_LENGTH) & (half[0] >= gap_half + MIN_OVERLAP)
        fits &= half[1] >= gap_half + MIN_OVERLAP
        if fits.all() or np.all(w[~fits] <= w_min[~fits]):
            break
        w = np.where(fits, w, np.maximum(factor * width, w_min))
    if not fits.all():
        bad = edge_ids[~fits][:5].tolist()
        raise ValueError(
            f"panels too small for a flexure strip across the hinge gap along edges {bad} "
            f"(width {width:g} mm, margin {margin:g} mm): narrow the gap or the margin"
        )

    # corners counter-clockwise seen from +z: right side at s0, s1; left side at s1, s0
    hl, hr = half[0], half[1]
    corners = np.stack(
        [
            a + s0[:, None] * u - hr[:, None] * n,
            a + s1[:, None] * u - hr[:, None] * n,
            a + s1[:, None] * u + hl[:, None] * n,
            a + s0[:, None] * u + hl[:, None] * n,
        ],
        axis=1,
    )  # (h, 4, 2)
    zf = np.zeros(corners.shape[:2] + (1,))
    strip = np.concatenate(
        [
            np.concatenate([corners, zf], axis=-1),
            np.concatenate([corners, zf - hinge_layer], axis=-1),
        ],
        axis=1,
    )
    return FlexureStrips(strip, edge_ids, hl + hr)
