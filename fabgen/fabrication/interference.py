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
3. bounds (numpy, rigorous) from the corners of the intersection, on the same projections
   in the same pass: every edge of either panel clipped to the other (Cyrus-Beck) ends in
   corners; two tetrahedra on them lie inside it, their boxes (in four frames) hold it;
   where the tetrahedra exceed ``tol_volume`` the pair collides, where a box is below it
   the pair does not, without a boolean (arrays are laid out pair last, in chunks, so that
   numpy reduces the small axes fast and the chunk stays in cache);
4. exact phase: ``(a ^ b).volume()`` with manifold3d for the pairs left undecided, and for
   the colliding pairs of the states that ``first_collision`` reports that may be their
   largest overlap; a pair collides when that volume exceeds ``tol_volume``.

States are independent: :func:`sweep_state` sweeps one, :func:`combine` makes the result of
any list of them, so a caller refining the motion (``fabrication.sweep.sweep_motion``) sweeps each
state once, with the solids of :func:`prepare` built once.

Neighbours across a hinge (faces sharing an edge) are not tested by volume: their panels
meet along the hinge line by construction. They follow the hinge rule of tapered panels
(Tachi 2011; GEOMETRY.md section 6), which is exact for convex panels: in the plane across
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
of their distance (box and ball distance, face-normal separation) until no nearer pair can exist;
the broad phase for it reaches half a panel first, and further only when
no gap that short is found.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, replace
from typing import Any

import manifold3d as m3
import numpy as np
from scipy.spatial import cKDTree

from fabgen.fabrication.glue import glued_vertices
from fabgen.fabrication.panels import HEX_TRIANGLES, PanelSolids
from fabgen.geometry.mesh import CreasePattern, topology

__all__ = [
    "HINGE_TOL",
    "InterferenceResult",
    "HEX_EDGES",
    "PanelPairs",
    "Prepared",
    "StateResult",
    "box_pairs",
    "combine",
    "face_axis_overlap",
    "free_runs",
    "hinge_fold_angles",
    "intersection_volumes",
    "panel_manifolds",
    "overlap_bounds",
    "panel_pairs",
    "prepare",
    "separated",
    "sweep",
    "sweep_state",
    "to_report",
    "worst_pair",
]

#: rad: slack of the hinge rule (a crease may reach its trim angle up to this).
HINGE_TOL = 1e-9

#: :func:`box_pairs` uses a k-d tree while no box is more than this many times the median.
KD_SIZE_RATIO = 3.0


@dataclass(frozen=True)
class PanelPairs:
    """Which panels are neighbours.

    Attributes:
        hinge: ``(h, 2) int``: faces sharing an interior edge, ``a < b``.
        hinge_edge: ``(h,) int``: that edge (an id of ``topology(cp.faces, n).edges``).
        touching: ``(k, 2) int``, sorted: faces sharing a vertex (ids merged through
            ``cp.glue``) that are not hinge pairs.
    """

    hinge: np.ndarray
    hinge_edge: np.ndarray
    touching: np.ndarray


@dataclass(frozen=True)
class InterferenceResult:
    """Collisions of the panels over a sweep of states (plain data).

    Attributes:
        angles_deg: ``(s,) float``: crease fold angle of each state.
        designed_angle_deg: crease fold angle of the designed state.
        colliding_pairs: ``(k, 3) int``: ``[state, face_a, face_b]``, ``face_a < face_b``,
            sorted.
        overlap_mm3: ``(k,) float``: intersection volume of each colliding pair (NaN for
            hinge pairs, judged by the hinge rule): exact where ``overlap_exact``, else a
            lower bound above ``tol_volume`` (:func:`overlap_bounds`) that proved the
            collision; exact in the states of ``first_collision`` where they choose its pair.
        overlap_exact: ``(k,) bool``: the volume is manifold3d's exact one.
        hinge_collision: ``(k,) bool``: the pair was judged by the hinge rule.
        collides: ``(s,) bool``: some pair collides in the state.
        min_clearance_mm: ``(s,) float``: smallest distance between two panels that share no
            vertex (exact, capped at ``search_length_mm``; 0 where two of them touch or
            intersect).
        search_length_mm: the cap of the clearance search.
        collision_free_range_deg: ``(lo, hi)``: the longest run of consecutive stored states
            without a collision whose angles contain the designed angle; None if there is
            none. Conservative: it ends at stored states, never between a free state and a
            colliding one.
        first_collision: ``{"below": c, "above": c}``, ``c`` None or ``{"angle_deg",
            "faces": [a, b], "kind": "hinge" | "overlap"}``: the colliding state nearest the
            range on each side (its pair of largest overlap, hinge pairs first).
        folded_state: index of the most folded state of the range (None without a range).
        folded_extent_mm: ``(3,) float``: size of the panels' axis-aligned box in that state,
            in the coordinates of the states (None without a range).
        folded_volume_cm3: volume of that box (None without a range).
        n_box_pairs: ``(s,) int``: pairs left by the broad phase (hinge pairs excluded).
        n_booleans: ``(s,) int``: exact intersections computed (manifold3d).
        timings_s: wall-clock seconds per stage.
    """

    angles_deg: np.ndarray
    designed_angle_deg: float
    colliding_pairs: np.ndarray
    overlap_mm3: np.ndarray
    overlap_exact: np.ndarray
    hinge_collision: np.ndarray
    collides: np.ndarray
    min_clearance_mm: np.ndarray
    search_length_mm: float
    collision_free_range_deg: tuple[float, float] | None
    first_collision: dict[str, dict[str, Any] | None]
    folded_state: int | None
    folded_extent_mm: np.ndarray | None
    folded_volume_cm3: float | None
    n_box_pairs: np.ndarray
    n_booleans: np.ndarray
    timings_s: dict[str, float]


def panel_pairs(cp: CreasePattern) -> PanelPairs:
    """Hinge neighbours (shared interior edge) and touching pairs (shared vertex) of a pattern."""
    topo = topology(cp.faces, cp.n_vertices)
    inner = np.flatnonzero(topo.interior_edge)
    a, b = topo.left_face[inner], topo.right_face[inner]
    hinge = np.stack([np.minimum(a, b), np.maximum(a, b)], axis=1)
    canon = glued_vertices(cp.n_vertices, cp.glue)
    fv = canon[cp.faces]  # (f, 4)
    f_ids = np.repeat(np.arange(len(cp.faces)), fv.shape[1])
    v_ids = fv.ravel()
    order = np.lexsort((f_ids, v_ids))
    v_sorted, f_sorted = v_ids[order], f_ids[order]
    starts = np.flatnonzero(np.r_[True, v_sorted[1:] != v_sorted[:-1]])
    ends = np.r_[starts[1:], len(v_sorted)]
    # each entry meets the later entries of its vertex's group (faces ascending in it)
    end = np.repeat(ends, ends - starts)
    n = end - np.arange(len(v_sorted)) - 1
    i = np.repeat(np.arange(len(v_sorted)), n)
    j = i + 1 + (np.arange(n.sum()) - np.repeat(np.cumsum(n) - n, n))
    a, b = f_sorted[i], f_sorted[j]
    keys = np.unique(a[a < b].astype(np.int64) * len(cp.faces) + b[a < b])
    touching = np.stack(np.divmod(keys, len(cp.faces)), axis=1).astype(int)
    if len(touching) and len(hinge):
        key_t = touching[:, 0] * len(cp.faces) + touching[:, 1]
        key_h = hinge[:, 0] * len(cp.faces) + hinge[:, 1]
        touching = touching[~np.isin(key_t, key_h)]
    return PanelPairs(hinge, inner, touching)


def hinge_fold_angles(cp: CreasePattern, rot: np.ndarray) -> np.ndarray:
    """Signed fold angle of every interior edge from the panels' rotations (valley positive).

    Same convention as :func:`fabgen.geometry.folds.signed_fold_angles`.

    Args:
        rot: ``(s, f, 3, 3)`` rotations of :func:`face_transforms`.

    Returns:
        ``(s, e) float, rad`` in ``(-pi, pi]``; 0 on border edges.
    """
    topo = topology(cp.faces, cp.n_vertices)
    inner = topo.interior_edge
    n1 = rot[:, topo.left_face[inner]][..., 2]
    n2 = rot[:, topo.right_face[inner]][..., 2]
    a, b = topo.edges[inner, 0], topo.edges[inner, 1]
    d2 = np.concatenate([cp.vertices_2d[b] - cp.vertices_2d[a], np.zeros((inner.sum(), 1))], 1)
    e = np.einsum("sfij,fj->sfi", rot[:, topo.left_face[inner]], d2)
    e /= np.linalg.norm(e, axis=-1, keepdims=True)
    sin = -np.einsum("...i,...i->...", np.cross(n1, n2), e)
    cos = np.einsum("...i,...i->...", n1, n2)
    out = np.zeros((rot.shape[0], len(topo.edges)))
    out[:, inner] = np.arctan2(sin, cos)
    return out


def panel_manifolds(vertices: np.ndarray) -> list[m3.Manifold]:
    """One manifold3d solid per panel from its exact polyhedron.

    Args:
        vertices: ``(f, 8, 3) float, mm`` (float64 meshes, no rounding to float32).

    Raises:
        ValueError: a panel is not a valid solid (e.g. its back quad turned over).
    """
    tri = np.ascontiguousarray(HEX_TRIANGLES, dtype=np.uint64)
    out = []
    for i, v in enumerate(np.asarray(vertices, dtype=np.float64)):
        solid = m3.Manifold(m3.Mesh64(np.ascontiguousarray(v), tri))
        if solid.status() != m3.Error.NoError or solid.is_empty() or solid.volume() <= 0:
            raise ValueError(f"panel {i} is not a valid solid ({solid.status()})")
        out.append(solid)
    return out


def box_pairs(lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """All pairs of overlapping axis-aligned boxes (closed boxes).

    Boxes of similar size (the largest side at most ``KD_SIZE_RATIO`` times the median's)
    go through a k-d tree of their centres (Chebyshev distance up to twice the largest
    half side, then the exact test); otherwise :func:`_grid_box_pairs`.

    Args:
        lo, hi: ``(f, 3) float``: box corners.

    Returns:
        ``(k, 2) int``: every pair ``a < b`` whose boxes overlap on all three axes, and only
        those, sorted.
    """
    f = len(lo)
    if f < 2:
        return np.zeros((0, 2), dtype=int)
    side = (hi - lo).max(axis=1)
    if not side.max() <= KD_SIZE_RATIO * float(np.median(side)):
        return _grid_box_pairs(lo, hi)
    centre, half = 0.5 * (lo + hi), 0.5 * (hi - lo)
    size = float(np.abs(lo).max() + np.abs(hi).max())
    # the centres' and half sides' round-off is far below this margin; the test is exact
    reach = 2.0 * float(half.max()) * (1 + 1e-9) + 1e-12 * size
    near = cKDTree(centre).query_pairs(reach, p=np.inf, output_type="ndarray")
    a, b = near[:, 0], near[:, 1]  # a < b
    meet = _boxes_meet(lo, hi, a, b)
    a, b = a[meet], b[meet]
    order = np.argsort(a.astype(np.int64) * f + b)
    return np.stack([a[order], b[order]], axis=1).astype(int)


def _boxes_meet(lo: np.ndarray, hi: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``(k,) bool``: the closed boxes ``a`` and ``b`` overlap on all three axes."""
    m = (lo[a] <= hi[b]) & (lo[b] <= hi[a])  # (k, 3)
    return m[:, 0] & m[:, 1] & m[:, 2]  # numpy is slow reducing a trailing axis of 3


def _box_gaps(lo: np.ndarray, hi: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``(3, k)`` mm: how far apart the boxes ``a`` and ``b`` are on each axis (0 if they
    overlap on it)."""
    return np.maximum(np.maximum(lo[b] - hi[a], lo[a] - hi[b]), 0.0).T


def _grid_box_pairs(lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """:func:`box_pairs` on a uniform grid, for boxes of any sizes.

    Cells are about one box wide (the median largest side, at least 1/8 of the largest), so a
    box covers a few cells and a cell holds a few boxes: time and memory grow linearly with
    the number of boxes for boxes of similar size. A pair is emitted only in the cell of the
    low corner of the boxes' intersection, so once, without deduplication.
    """
    f = len(lo)
    if f < 2:
        return np.zeros((0, 2), dtype=int)
    side = (hi - lo).max(axis=1)
    cell = max(float(np.median(side)), float(side.max()) / 8.0)
    origin = lo.min(axis=0)
    if not cell > 0.0:  # boxes that are points: one cell per distinct corner
        cell = max(float(np.abs(hi - origin).max()), 1.0)
    c_lo = np.floor((lo - origin) / cell).astype(np.int64)
    c_hi = np.maximum(np.floor((hi - origin) / cell).astype(np.int64), c_lo)
    span = c_hi - c_lo + 1
    count = span.prod(axis=1)
    box = np.repeat(np.arange(f), count)
    local = np.arange(count.sum()) - np.repeat(np.cumsum(count) - count, count)
    sx, sy = span[box, 0], span[box, 1]
    cx = c_lo[box, 0] + local % sx
    cy = c_lo[box, 1] + (local // sx) % sy
    cz = c_lo[box, 2] + local // (sx * sy)
    dims = c_hi.max(axis=0) + 1
    key = (cx * dims[1] + cy) * dims[2] + cz
    order = np.argsort(key, kind="stable")  # entries come in box order: kept within a cell
    key, box, cells = key[order], box[order], np.stack([cx, cy, cz], axis=1)[order]
    starts = np.flatnonzero(np.r_[True, key[1:] != key[:-1]])
    ends = np.r_[starts[1:], len(key)]
    end = np.repeat(ends, ends - starts)  # each entry meets the later entries of its cell
    n = np.maximum(end - np.arange(len(key)) - 1, 0)
    i = np.repeat(np.arange(len(key)), n)
    j = i + 1 + (np.arange(n.sum()) - np.repeat(np.cumsum(n) - n, n))
    a, b = box[i], box[j]  # a < b: sorted by box within a cell
    meet = _boxes_meet(lo, hi, a, b)
    own = np.all(np.maximum(c_lo[a], c_lo[b]) == cells[i], axis=1)
    keep = meet & own
    a, b = a[keep], b[keep]
    order = np.argsort(a.astype(np.int64) * f + b)
    return np.stack([a[order], b[order]], axis=1)


def _face_normals(p: np.ndarray) -> np.ndarray:
    """Unit outward normals ``(k, 6, 3)`` of placed panels ``(k, 8, 3)`` (faces are planar)."""
    tri = p[:, HEX_TRIANGLES[::2]]  # one triangle per face
    n = np.cross(tri[:, :, 1] - tri[:, :, 0], tri[:, :, 2] - tri[:, :, 0])
    return n / np.linalg.norm(n, axis=-1, keepdims=True)


def _dot(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Dot products over the coordinate axis of pair-last arrays ``(..., 3, k)`` (broadcast)."""
    return x[..., 0, :] * y[..., 0, :] + x[..., 1, :] * y[..., 1, :] + x[..., 2, :] * y[..., 2, :]


def _heights(p: np.ndarray, n: np.ndarray) -> np.ndarray:
    """``(8, 6, k)``: vertices ``(8, 3, k)`` projected on normals ``(6, 3, k)`` (pair last)."""
    return (p[:, None, 0] * n[None, :, 0] + p[:, None, 1] * n[None, :, 1]
            + p[:, None, 2] * n[None, :, 2])  # fmt: skip


def _pair_last(x: np.ndarray) -> np.ndarray:
    """``(k, m, 3) -> (m, 3, k)``, contiguous: small axes first, so numpy reduces them fast."""
    return np.ascontiguousarray(np.moveaxis(x, 0, -1))


def _axis_overlap(
    h_ab: np.ndarray,
    h_ba: np.ndarray,
    own_a: tuple[np.ndarray, np.ndarray],
    own_b: tuple[np.ndarray, np.ndarray],
    scale: np.ndarray,
) -> np.ndarray:
    """``(k,)``: smallest overlap of a pair's projections on their 12 face normals, padded.

    Args:
        h_ab: ``(8, 6, k)``: ``a``'s vertices on ``b``'s normals; h_ba: the other way.
        own_a, own_b: ``(6, k)`` twice: either panel's smallest and largest projection on its
            own normals (the largest is its face offset).
        scale: ``(k,)`` mm: the largest coordinate of the pair (the projections' round-off).
    """
    on_b = np.minimum(own_b[1], h_ab.max(axis=0)) - np.maximum(own_b[0], h_ab.min(axis=0))
    on_a = np.minimum(own_a[1], h_ba.max(axis=0)) - np.maximum(own_a[0], h_ba.min(axis=0))
    # round-off of the projections themselves, so that a touching pair cannot look apart
    return np.minimum(on_a.min(axis=0), on_b.min(axis=0)) + 16 * np.finfo(float).eps * scale


def _own_extent(p: np.ndarray, n: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(6, k)`` twice: panels' ``(8, 3, k)`` smallest and largest projections on their own
    normals ``(6, 3, k)``."""
    h = _heights(p, n)
    return h.min(axis=0), h.max(axis=0)


def face_axis_overlap(
    pa: np.ndarray, pb: np.ndarray, na: np.ndarray | None = None, nb: np.ndarray | None = None
) -> np.ndarray:
    """Smallest overlap of two convex panels' projections on their 12 face normals.

    Args:
        pa, pb: ``(k, 8, 3) float, mm``: the two panels of each pair, placed.
        na, nb: ``(k, 6, 3)``: their unit outward face normals, if known.

    Returns:
        ``(k,) float, mm``: ``min_n (overlap of the projections on n)``, padded by the
        round-off of the projections. Negative: the panels are apart by at least its
        magnitude (a lower bound of their distance).
    """
    if len(pa) == 0:
        return np.zeros(0)
    na = _face_normals(pa) if na is None else na
    nb = _face_normals(pb) if nb is None else nb
    a, b, ma, mb = (_pair_last(x) for x in (pa, pb, na, nb))
    scale = np.maximum(np.abs(pa).max(axis=(1, 2)), np.abs(pb).max(axis=(1, 2)))
    return _axis_overlap(_heights(a, mb), _heights(b, ma), _own_extent(a, ma),
                         _own_extent(b, mb), scale)  # fmt: skip


def _slab_bound(overlap: np.ndarray, radius: np.ndarray) -> np.ndarray:
    """``(k,) mm^3``: volume bound of a pair from its SAT overlap and smaller ball radius."""
    return np.maximum(overlap, 0.0) * np.pi * radius**2


def separated(
    pa: np.ndarray, pb: np.ndarray, tol_volume: float, overlap: np.ndarray | None = None
) -> np.ndarray:
    """Pairs of convex panels proven to intersect by at most ``tol_volume`` (numpy SAT).

    The axes tried are the 12 face normals of the two panels (a subset of the separating
    axes of two convex polyhedra: edge-edge axes cost more than the booleans they save, and
    a pair that no axis here separates simply goes on to the boolean). On the best axis the
    projections overlap by ``delta``; the intersection lies in that slab and in the smaller
    panel's circumscribed ball (radius ``r``), so its volume is at most
    ``max(delta, 0) * pi * r^2``. Only pairs whose bound is ``<= tol_volume`` are dropped,
    so every pair that could collide is kept.

    Args:
        pa, pb: ``(k, 8, 3) float, mm``: the two panels of each pair, placed.
        overlap: ``(k,)``: :func:`face_axis_overlap` of the pairs, if already computed.

    Returns:
        ``(k,) bool``: True where the pair is proven not to collide.
    """
    if len(pa) == 0:
        return np.zeros(0, dtype=bool)
    delta = face_axis_overlap(pa, pb) if overlap is None else overlap
    ra = np.linalg.norm(pa - pa.mean(1, keepdims=True), axis=-1).max(-1)
    rb = np.linalg.norm(pb - pb.mean(1, keepdims=True), axis=-1).max(-1)
    return _slab_bound(delta, np.minimum(ra, rb)) <= tol_volume


def intersection_volumes(
    solids: list[m3.Manifold], mats: np.ndarray, pairs: np.ndarray
) -> np.ndarray:
    """Exact intersection volumes of placed panel pairs (manifold3d booleans).

    Args:
        solids: the panels' manifolds in crease-pattern coordinates.
        mats: ``(f, 3, 4) float``: ``[R | t]`` of every panel in one state.
        pairs: ``(k, 2) int``.

    Returns:
        ``(k,) float, mm^3``.
    """
    placed: dict[int, m3.Manifold] = {}

    def get(i: int) -> m3.Manifold:
        if i not in placed:
            placed[i] = solids[i].transform(mats[i])
        return placed[i]

    return np.array([(get(int(a)) ^ get(int(b))).volume() for a, b in pairs], dtype=float)


#: The 12 edges of a panel (front quad, back quad, sides), as vertex pairs.
HEX_EDGES = np.array(
    [[0, 1], [1, 2], [2, 3], [3, 0], [4, 5], [5, 6], [6, 7], [7, 4],
     [0, 4], [1, 5], [2, 6], [3, 7]]
)  # fmt: skip


def _clipped_edges(
    p: np.ndarray, height: np.ndarray, plane: np.ndarray, slack: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """The ends of ``p``'s edges clipped to ``q`` (Cyrus-Beck): corners of ``p ^ q``.

    Each edge of ``p`` meets the convex ``q`` in a segment (or not at all); its ends are
    vertices of ``p`` inside ``q`` or crossings of ``q``'s faces, so every corner of the
    intersection that lies on ``p``'s edges is one of them, and all of them lie in it.

    Args:
        p: ``(8, 3, k)`` panels (pair last); height: ``(8, 6, k)``: their vertices projected
            on ``q``'s unit outward face normals; plane: ``(6, k)``: ``q``'s face offsets.
        slack: ``(k,)`` mm: how far outside ``q`` still counts as in it (round-off).

    Returns:
        ``(24, 3, k)`` points and ``(24, k) bool`` which are valid.
    """
    e = height - plane  # signed distance to each face plane, outward
    eu, ev = e[HEX_EDGES[:, 0]], e[HEX_EDGES[:, 1]]  # (12, 6, k)
    out_u, out_v = eu > slack, ev > slack
    # the crossing of the plane itself where one end is outside (an end within the slack
    # outside is taken as it is)
    t = np.clip(eu / np.where(out_u != out_v, eu - ev, 1.0), 0.0, 1.0)
    t_lo = np.where(out_u & ~out_v, t, 0.0).max(axis=1)  # (12, k)
    t_hi = np.where(~out_u & out_v, t, 1.0).min(axis=1)
    ok = ~(out_u & out_v).any(axis=1) & (t_lo <= t_hi)
    u = p[HEX_EDGES[:, 0]]
    d = p[HEX_EDGES[:, 1]] - u  # (12, 3, k)
    pts = np.concatenate([u + t_lo[:, None] * d, u + t_hi[:, None] * d], axis=0)
    return pts, np.concatenate([ok, ok], axis=0)


def _frames(n: np.ndarray) -> np.ndarray:
    """``(3, 3, k)``: orthonormal rows from a panel's front normal and its first side's
    (normals ``(6, 3, k)``)."""
    e1 = n[0]
    e2 = n[2] - _dot(n[2], e1) * e1
    e2 = e2 / np.sqrt(_dot(e2, e2))
    return np.stack([e1, e2, np.cross(e1, e2, axis=0)], axis=0)


def _farthest(pts: np.ndarray, dist: np.ndarray) -> np.ndarray:
    """``(3, k)``: per pair, the point ``(m, 3, k)`` of largest ``dist`` ``(m, k)``."""
    k = np.argmax(dist, axis=0)
    return np.take_along_axis(pts, k[None, None, :], axis=0)[0]


def _tetra_lower(pts: np.ndarray) -> np.ndarray:
    """``(k,)``: volume of two disjoint tetrahedra on points ``(m, 3, k)``.

    Either side of a wide triangle (greedy farthest points); both lie in the points' hull.
    """
    centre = pts.mean(axis=0)
    p0 = _farthest(pts, _dot(pts - centre, pts - centre))
    r = pts - p0
    p1 = _farthest(pts, _dot(r, r))
    axis = p1 - p0
    axis = axis / np.maximum(np.sqrt(_dot(axis, axis)), 1e-300)
    along = _dot(r, axis)
    p2 = _farthest(pts, _dot(r, r) - along * along)
    normal = np.cross(p1 - p0, p2 - p0, axis=0)  # |normal| = twice the triangle's area
    h = _dot(r, normal)  # 6 x signed volume
    return (np.maximum(h.max(axis=0), 0.0) + np.maximum(-h.min(axis=0), 0.0)) / 6.0


def _box_upper(pts: np.ndarray, frames: list[np.ndarray], pad: np.ndarray) -> np.ndarray:
    """``(k,)``: the smallest box around points ``(m, 3, k)`` in each frame ``(3, 3, k)``,
    in the axes and in their principal axes (padded by ``pad``), which holds their hull."""
    r = pts - pts.mean(axis=0)
    cov = np.einsum("mik,mjk->kij", r, r)
    _, principal = np.linalg.eigh(cov)  # slivers' own box
    box = np.prod(pts.max(axis=0) - pts.min(axis=0) + 2 * pad, axis=0)
    for frame in [*frames, np.transpose(principal, (2, 1, 0))]:
        extent = [(x := _dot(pts, frame[c])).max(axis=0) - x.min(axis=0) for c in range(3)]
        box = np.minimum(box, np.prod(np.stack(extent) + 2 * pad, axis=0))
    return box


def _pair_size(pa: np.ndarray, pb: np.ndarray) -> np.ndarray:
    """``(k,)`` mm: the largest coordinate distance of a pair's vertices ``(8, 3, k)`` from
    ``a``'s first vertex."""
    o = pa[:1]
    return np.maximum(np.abs(pa - o).max(axis=(0, 1)), np.abs(pb - o).max(axis=(0, 1)))


def _bounds_from_heights(
    pa: np.ndarray,
    pb: np.ndarray,
    na: np.ndarray,
    nb: np.ndarray,
    h_ab: np.ndarray,
    h_ba: np.ndarray,
    plane_a: np.ndarray,
    plane_b: np.ndarray,
    need_upper: float | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Lower and upper volume bounds of pairs (pair last) whose cross projections are known.

    Args:
        pa, pb: ``(8, 3, k)``; na, nb: ``(6, 3, k)`` unit outward normals; h_ab, h_ba:
            ``(8, 6, k)`` (:func:`_heights`); plane_a, plane_b: ``(6, k)`` face offsets.
        need_upper: if given, the upper bound is computed only where the lower one is at
            most this (elsewhere it is ``inf``: the pair is decided by its lower bound).
    """
    k = pa.shape[-1]
    slack = 1e-9 * _pair_size(pa, pb)
    pts_a, in_a = _clipped_edges(pa, h_ab, plane_b, slack)
    pts_b, in_b = _clipped_edges(pb, h_ba, plane_a, slack)
    pts, ok = np.concatenate([pts_a, pts_b], axis=0), np.concatenate([in_a, in_b], axis=0)
    some = ok.any(axis=0)
    n = np.maximum(ok.sum(axis=0), 1)
    centre = np.where(ok[:, None], pts, 0.0).sum(axis=0) / n
    # the points that are no corner are moved to the corners' mean, inside their hull
    pts = np.where(ok[:, None], pts, centre)
    lower = np.where(some, _tetra_lower(pts), 0.0)
    todo = some if need_upper is None else some & (lower <= need_upper)
    upper = np.where(some, np.inf, 0.0) if need_upper is not None else np.zeros(k)
    if todo.any():
        frames = [_frames(na[..., todo]), _frames(nb[..., todo])]
        upper[todo] = _box_upper(pts[..., todo], frames, 4 * slack[todo])
    return lower, upper


def overlap_bounds(
    pa: np.ndarray,
    pb: np.ndarray,
    na: np.ndarray | None = None,
    nb: np.ndarray | None = None,
    chunk: int = 4096,
) -> tuple[np.ndarray, np.ndarray]:
    """Lower and upper bounds of the intersection volume of pairs of convex panels (numpy).

    The corners of the intersection of two convex polyhedra lie on the edges of either,
    clipped to the other (:func:`_clipped_edges`); their convex hull is the intersection.
    Its volume lies between that of two disjoint tetrahedra on the corners and that of the
    corners' smallest box in four frames (the axes, either panel's own, the corners'
    principal axes).

    Args:
        pa, pb: ``(k, 8, 3) float, mm``: the two panels of each pair, placed.
        na, nb: ``(k, 6, 3)``: their unit outward face normals, if known.

    Returns:
        ``(k,) float, mm^3`` twice: ``0 <= lower <= volume <= upper`` (to round-off of
        ``1e-9 L`` on the corners, ``L`` the pair's size; the boxes are padded by it).
    """
    lower, upper = np.zeros(len(pa)), np.zeros(len(pa))
    na = _face_normals(pa) if na is None else na
    nb = _face_normals(pb) if nb is None else nb
    for s in range(0, len(pa), chunk):
        c = slice(s, s + chunk)
        a, b, ma, mb = (_pair_last(x[c]) for x in (pa, pb, na, nb))
        lower[c], upper[c] = _bounds_from_heights(
            a, b, ma, mb, _heights(a, mb), _heights(b, ma),
            _own_extent(a, ma)[1], _own_extent(b, mb)[1],
        )  # fmt: skip
    return lower, upper


def _pair_keys(pairs: np.ndarray, f: int) -> np.ndarray:
    return pairs[:, 0].astype(np.int64) * f + pairs[:, 1]


def _clearance(
    solids: list[m3.Manifold],
    st: _Placed,
    pairs: np.ndarray,
    lower: np.ndarray,
    search_length: float,
    chunk: int = 256,
) -> float:
    """Exact smallest gap among ``pairs`` (capped at ``search_length``), branch and bound.

    Pairs are taken in order of a cheap lower bound of their distance, in chunks; within a
    chunk the bound is sharpened by the face-normal separation (:func:`_axis_overlap`), and
    ``min_gap`` is called in order of that bound until no pair can be nearer than the best
    gap found.

    Args:
        st: the state's panels; pairs: ``(k, 2) int``.
        lower: ``(k,)`` mm: lower bounds of their distances (boxes, balls).
    """
    best = search_length
    solid: dict[int, m3.Manifold] = {}
    order = np.argsort(lower, kind="stable")
    for c in range(0, len(order), chunk):
        idx = order[c : c + chunk]
        if lower[idx[0]] >= best:
            break
        i, j = pairs[idx, 0], pairs[idx, 1]
        sep = -st.axis_overlap(i, j)[0]
        sharp = np.maximum(lower[idx], sep)
        for k in np.argsort(sharp, kind="stable"):
            if sharp[k] >= best:
                break
            i, j = int(pairs[idx[k], 0]), int(pairs[idx[k], 1])
            for q in (i, j):
                if q not in solid:
                    solid[q] = solids[q].transform(st.mats[q])
            best = min(best, solid[i].min_gap(solid[j], best))
            if best <= 0.0:
                return 0.0
    return float(best)


def free_runs(free: np.ndarray) -> list[tuple[int, int]]:
    """Runs ``(i, j)`` (inclusive) of consecutive True in ``free``, in order."""
    k = len(free)
    runs, start = [], None
    for i in range(k + 1):
        if i < k and free[i]:
            start = i if start is None else start
        elif start is not None:
            runs.append((start, i - 1))
            start = None
    return runs


def _run_containing(free: np.ndarray, angles: np.ndarray, designed: float) -> tuple[int, int]:
    """Indices ``(i, j)`` (sorted order) of the free run around ``designed``; ``(-1, -1)``."""
    tol = 1e-12 * max(1.0, abs(designed))
    for i, j in free_runs(free):
        if angles[i] - tol <= designed <= angles[j] + tol:
            return i, j
    return -1, -1


def worst_pair(state: int, pairs: np.ndarray, overlap: np.ndarray, hinge: np.ndarray) -> int:
    """The row of ``pairs`` (``[state, a, b]``) of a state's worst collision: hinge pairs
    first (their overlap is NaN), then the largest overlap volume."""
    here = np.flatnonzero(pairs[:, 0] == state)
    key = np.where(hinge[here], np.inf, overlap[here])
    return int(here[int(np.argmax(key))])


def _collision_info(
    state: int, angles_deg: np.ndarray, pairs: np.ndarray, overlap: np.ndarray, hinge: np.ndarray
) -> dict[str, Any]:
    k = worst_pair(state, pairs, overlap, hinge)
    return {
        "angle_deg": float(angles_deg[state]),
        "faces": [int(pairs[k, 1]), int(pairs[k, 2])],
        "kind": "hinge" if hinge[k] else "overlap",
    }


@dataclass(frozen=True)
class Prepared:
    """What a sweep needs of the panels, built once for any number of states.

    Attributes:
        panels, cp: the panels and their crease pattern.
        solids: their manifold3d solids in crease-pattern coordinates.
        pairs: their neighbours (:func:`panel_pairs`).
        normals: ``(f, 6, 3)``: unit outward face normals in crease-pattern coordinates.
        centre: ``(f, 3)``: each panel's vertex mean, crease-pattern coordinates, mm.
        radius: ``(f,)`` mm: a ball about ``centre`` holding the panel (rigid motions keep
            it; padded for their round-off).
        hinge_keys, out_keys: sorted pair keys (``a f + b``) of the hinge pairs and of all
            pairs left out of the clearance (hinge and touching pairs).
    """

    panels: PanelSolids
    cp: CreasePattern
    solids: list[m3.Manifold]
    pairs: PanelPairs
    normals: np.ndarray
    centre: np.ndarray
    radius: np.ndarray
    hinge_keys: np.ndarray
    out_keys: np.ndarray


def prepare(panels: PanelSolids, cp: CreasePattern) -> Prepared:
    """The panels' manifolds and neighbour pairs (:class:`Prepared`)."""
    solids = panel_manifolds(panels.vertices)
    pairs = panel_pairs(cp)
    v = panels.vertices
    centre = v.mean(axis=1)
    size = float(np.abs(v).max()) + 1.0
    radius = np.linalg.norm(v - centre[:, None], axis=-1).max(axis=1) * (1 + 1e-12) + 1e-12 * size
    hinge = np.sort(_pair_keys(pairs.hinge, cp.n_faces))
    out = np.sort(np.concatenate([hinge, _pair_keys(pairs.touching, cp.n_faces)]))
    normals = _face_normals(v)
    return Prepared(panels, cp, solids, pairs, normals, centre, radius, hinge, out)


def _contains(sorted_keys: np.ndarray, keys: np.ndarray) -> np.ndarray:
    """``(k,) bool``: which ``keys`` are in ``sorted_keys`` (binary search)."""
    if len(sorted_keys) == 0:
        return np.zeros(len(keys), dtype=bool)
    at = np.minimum(np.searchsorted(sorted_keys, keys), len(sorted_keys) - 1)
    return sorted_keys[at] == keys


@dataclass(frozen=True)
class _Placed:
    """The panels of one state, with what the tests of their pairs share.

    Attributes:
        placed: ``(f, 8, 3)`` vertices; mats: ``(f, 3, 4)`` their ``[R | t]``.
        verts, normals: ``(8, 3, f)``, ``(6, 3, f)``: vertices and unit outward normals,
            panel last (pairs are gathered along it).
        own_lo, own_hi: ``(6, f)``: smallest and largest projection of each panel on its own
            normals (the largest is the face offset).
        lo, hi: ``(f, 3)`` their boxes; centre: ``(f, 3)`` their balls' centres; scale:
            ``(f,)`` largest coordinate.
    """

    placed: np.ndarray
    mats: np.ndarray
    verts: np.ndarray
    normals: np.ndarray
    own_lo: np.ndarray
    own_hi: np.ndarray
    lo: np.ndarray
    hi: np.ndarray
    centre: np.ndarray
    scale: np.ndarray

    def gather(self, i: np.ndarray, j: np.ndarray) -> dict[str, np.ndarray]:
        """The pairs' vertices, normals, cross heights (:func:`_heights`), own extents."""
        pa, pb = np.take(self.verts, i, axis=2), np.take(self.verts, j, axis=2)
        na, nb = np.take(self.normals, i, axis=2), np.take(self.normals, j, axis=2)
        return {
            "pa": pa, "pb": pb, "na": na, "nb": nb,
            "h_ab": _heights(pa, nb), "h_ba": _heights(pb, na),
            "own_a": (np.take(self.own_lo, i, axis=1), np.take(self.own_hi, i, axis=1)),
            "own_b": (np.take(self.own_lo, j, axis=1), np.take(self.own_hi, j, axis=1)),
            "scale": np.maximum(self.scale[i], self.scale[j]),
        }  # fmt: skip

    def axis_overlap(self, i: np.ndarray, j: np.ndarray) -> tuple[np.ndarray, dict]:
        """:func:`face_axis_overlap` of pairs ``(i, j)``, with what :meth:`gather` gives."""
        g = self.gather(i, j)
        return _axis_overlap(g["h_ab"], g["h_ba"], g["own_a"], g["own_b"], g["scale"]), g


def _place(prep: Prepared, rot: np.ndarray, t: np.ndarray) -> _Placed:
    """The panels moved by ``x = R x_cp + t`` (``(f, 3, 3)``, ``(f, 3)``)."""
    placed = np.einsum("fij,fkj->fki", rot, prep.panels.vertices) + t[:, None, :]
    verts = _pair_last(placed)
    normals = _pair_last(prep.normals @ np.swapaxes(rot, 1, 2))
    own_lo, own_hi = _own_extent(verts, normals)
    return _Placed(
        placed=placed,
        mats=np.concatenate([rot, t[..., None]], axis=-1),
        verts=verts,
        normals=normals,
        own_lo=own_lo,
        own_hi=own_hi,
        lo=placed.min(axis=1),
        hi=placed.max(axis=1),
        centre=(rot @ prep.centre[..., None])[..., 0] + t,
        scale=np.abs(placed).max(axis=(1, 2)),
    )


@dataclass(frozen=True)
class StateResult:
    """The collisions of one state (plain data; :func:`combine` makes the sweep of them).

    Attributes:
        angle: rad: crease fold angle of the state.
        pairs: ``(k, 2) int``: colliding pairs, volume pairs first then hinge pairs.
        overlap_mm3, overlap_exact, hinge: ``(k,)``: as in :class:`InterferenceResult`.
        overlap_upper_mm3: ``(k,)``: an upper bound of each volume (NaN for hinge pairs;
            ``inf`` where not computed, as the lower bound decided).
        clearance_mm: smallest distance of panels sharing no vertex (capped).
        extent_mm: ``(3,) float``: size of the panels' box.
        n_box_pairs, n_booleans: broad-phase pairs, exact intersections.
        mats: ``(f, 3, 4)``: the panels' ``[R | t]`` (for exact volumes later).
        placed: ``(f, 8, 3)``: the panels' vertices.
    """

    angle: float
    pairs: np.ndarray
    overlap_mm3: np.ndarray
    overlap_exact: np.ndarray
    overlap_upper_mm3: np.ndarray
    hinge: np.ndarray
    clearance_mm: float
    extent_mm: np.ndarray
    n_box_pairs: int
    n_booleans: int
    mats: np.ndarray
    placed: np.ndarray

    @property
    def collides(self) -> bool:
        return len(self.pairs) > 0


#: Pairs tested together: the arrays of a chunk (``(12, 6, k)`` floats) stay in cache.
PAIR_CHUNK = 2048


def _decide_overlaps(
    prep: Prepared,
    st: _Placed,
    near: np.ndarray,
    radius: np.ndarray,
    tol_volume: float,
    clock: dict[str, float],
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Which pairs collide, in one pass per chunk of pairs: SAT, then numpy volume bounds
    on the pairs it keeps (from the same projections), manifold3d where they decide nothing.

    Args:
        near: ``(k, 2)`` pairs; radius: ``(k,)`` mm: the smaller panel's ball radius.

    Returns:
        The candidates left by the SAT ``(c, 2)``; their volumes ``(c,) float, mm^3``
        (exact, or a lower bound above ``tol_volume``, or an upper bound below it); ``(c,)
        bool`` which are exact; ``(c,)`` upper bounds (mm^3; ``inf`` where the lower bound
        decided, see :func:`_exact_overlaps`).
    """
    # margins over the bounds' round-off, so that only clear cases skip manifold3d
    hit_above, free_below = tol_volume * (1 + 1e-6) + 1e-9, tol_volume * (1 - 1e-6)
    cand, lower, upper = [np.zeros((0, 2), dtype=int)], [np.zeros(0)], [np.zeros(0)]
    for c in range(0, len(near), PAIR_CHUNK):
        start = time.perf_counter()
        part = near[c : c + PAIR_CHUNK]
        delta, g = st.axis_overlap(part[:, 0], part[:, 1])
        keep = _slab_bound(delta, radius[c : c + PAIR_CHUNK]) > tol_volume
        clock["sat"] = clock.get("sat", 0.0) + time.perf_counter() - start
        start = time.perf_counter()
        if keep.any():
            k = {n: tuple(x[..., keep] for x in v) if isinstance(v, tuple) else v[..., keep]
                 for n, v in g.items()}  # fmt: skip
            lo, up = _bounds_from_heights(
                k["pa"], k["pb"], k["na"], k["nb"], k["h_ab"], k["h_ba"], k["own_a"][1],
                k["own_b"][1], hit_above,
            )  # fmt: skip
            cand.append(part[keep])
            lower.append(lo)
            upper.append(up)
        clock["boolean"] = clock.get("boolean", 0.0) + time.perf_counter() - start
    start = time.perf_counter()
    pairs, low, up = np.concatenate(cand), np.concatenate(lower), np.concatenate(upper)
    exact = (low <= hit_above) & (up >= free_below)
    vol = np.where(up < free_below, up, low)
    vol[exact] = intersection_volumes(prep.solids, st.mats, pairs[exact])
    clock["boolean"] = clock.get("boolean", 0.0) + time.perf_counter() - start
    return pairs, vol, exact, np.where(exact, vol, up)


def _state_clearance(prep: Prepared, st: _Placed, eps: float, search_length: float) -> float:
    """Exact clearance of one state (capped), broad phase grown only as far as needed.

    The boxes grow by ``r / 2`` first for a reach ``r`` of half a panel (at most
    ``search_length``); a gap found below ``r`` is the answer (a pair left out is more than
    ``r`` apart on some axis). Otherwise once more with the reach set to the best gap found
    (or ``search_length``), measuring only the pairs not yet measured.
    """
    lo, hi, f = st.lo, st.hi, len(st.lo)
    # panels that share no vertex are about a panel apart or nearer in a folding mesh: half
    # the median panel's box first (the pairs grow with the reach squared)
    first = 0.5 * float(np.median((hi - lo).max(axis=1)))
    reach, best = min(max(search_length, 0.0), first), search_length
    done = np.zeros(0, dtype=np.int64)
    while True:
        grow = reach / 2 + eps
        pairs = box_pairs(lo - grow, hi + grow)
        keys = _pair_keys(pairs, f)
        new = ~_contains(prep.out_keys, keys)
        if len(done):
            new &= ~np.isin(keys, done)
        a, b = pairs[new, 0], pairs[new, 1]
        gap = _box_gaps(lo, hi, a, b)
        d = (st.centre[a] - st.centre[b]).T
        balls = np.sqrt(_dot(d, d)) - prep.radius[a] - prep.radius[b]
        lower = np.maximum(np.sqrt(_dot(gap, gap)), balls - 4 * eps)
        best = _clearance(prep.solids, st, pairs[new], lower, best)
        if best <= reach or reach >= search_length:
            return best
        # the pairs seen are settled (the best is their smallest gap): only the new ones next
        reach, done = min(best, search_length), np.concatenate([done, keys[new]])


def sweep_state(
    prep: Prepared,
    rot: np.ndarray,
    t: np.ndarray,
    angle: float,
    rho: np.ndarray,
    *,
    tol_volume: float = 1e-3,
    search_length: float = 10.0,
    clock: dict[str, float] | None = None,
) -> StateResult:
    """The collisions and clearance of one state.

    Args:
        rot, t: ``(f, 3, 3)``, ``(f, 3)``: the panels' rigid motions, mm.
        angle: rad: its crease fold angle.
        rho: ``(e,) float, rad``: signed fold of every edge.
        clock: seconds per phase, added to.
    """
    clock = {} if clock is None else clock
    start = time.perf_counter()
    pp, n_faces = prep.pairs, len(rot)
    rho_h = np.asarray(rho)[pp.hinge_edge]
    trim_h = prep.panels.trim_angle[pp.hinge_edge]
    hinge_hit = (rho_h < -(trim_h + HINGE_TOL)) | (rho_h >= np.pi - HINGE_TOL)
    st = _place(prep, rot, t)
    lo, hi = st.lo, st.hi
    size = float(st.scale.max()) + 1.0
    eps = 1e-9 * size
    pairs = box_pairs(lo - 2 * eps, hi + 2 * eps)  # a little wider, then the exact test
    pairs = pairs[~_contains(prep.hinge_keys, _pair_keys(pairs, n_faces))]
    box_gap = _box_gaps(lo, hi, pairs[:, 0], pairs[:, 1])
    meet = pairs[(box_gap[0] <= 2 * eps) & (box_gap[1] <= 2 * eps) & (box_gap[2] <= 2 * eps)]
    clock["broad"] = clock.get("broad", 0.0) + time.perf_counter() - start

    start = time.perf_counter()
    i, j = meet[:, 0], meet[:, 1]
    # disjoint balls: nothing to test; the rest by the face normals
    reach = prep.radius[i] + prep.radius[j] + 4 * eps
    d = (st.centre[i] - st.centre[j]).T
    near = meet[_dot(d, d) <= reach**2]
    clock["broad"] = clock.get("broad", 0.0) + time.perf_counter() - start
    radius = np.minimum(prep.radius[near[:, 0]], prep.radius[near[:, 1]])
    cand, vol, exact, upper = _decide_overlaps(prep, st, near, radius, tol_volume, clock)
    hit = vol > tol_volume

    h_hit = np.flatnonzero(hinge_hit)
    start = time.perf_counter()
    if (hit & ~_contains(prep.out_keys, _pair_keys(cand, n_faces))).any():
        clearance = 0.0
    else:
        clearance = _state_clearance(prep, st, eps, search_length)
    clock["clearance"] = clock.get("clearance", 0.0) + time.perf_counter() - start
    return StateResult(
        angle=float(angle),
        pairs=np.concatenate([cand[hit], pp.hinge[h_hit]]).astype(int),
        overlap_mm3=np.concatenate([vol[hit], np.full(len(h_hit), np.nan)]),
        overlap_exact=np.concatenate([exact[hit], np.zeros(len(h_hit), bool)]),
        overlap_upper_mm3=np.concatenate([upper[hit], np.full(len(h_hit), np.nan)]),
        hinge=np.concatenate([np.zeros(hit.sum(), bool), np.ones(len(h_hit), bool)]),
        clearance_mm=float(clearance),
        extent_mm=hi.max(axis=0) - lo.min(axis=0),
        n_box_pairs=len(meet),
        n_booleans=int(exact.sum()),
        mats=st.mats,
        placed=st.placed,
    )


def _exact_overlaps(prep: Prepared, state: StateResult) -> StateResult:
    """The state with exact volumes (manifold3d) where they choose its largest overlap.

    Hinge pairs come first in ``first_collision``, so with one the volumes choose nothing;
    otherwise every pair whose upper bound reaches the largest lower bound is computed (the
    others are smaller than the largest, ties included).
    """
    if state.hinge.any():
        return state
    upper = state.overlap_upper_mm3.copy()
    unknown = np.flatnonzero(~np.isfinite(upper))  # decided by the lower bound alone
    if len(unknown):
        i, j = state.pairs[unknown, 0], state.pairs[unknown, 1]
        upper[unknown] = overlap_bounds(state.placed[i], state.placed[j])[1]
    # the margin covers the bounds' round-off
    todo = ~state.overlap_exact & (upper >= state.overlap_mm3.max() * (1 - 1e-6))
    if not todo.any():
        return state
    vol, exact = state.overlap_mm3.copy(), state.overlap_exact.copy()
    vol[todo] = intersection_volumes(prep.solids, state.mats, state.pairs[todo])
    exact[todo] = True
    return replace(
        state, overlap_mm3=vol, overlap_exact=exact, n_booleans=state.n_booleans + todo.sum()
    )


def combine(
    prep: Prepared,
    states: list[StateResult],
    designed_angle: float,
    search_length: float = 10.0,
    clock: dict[str, float] | None = None,
) -> InterferenceResult:
    """The sweep of the given states, in their order (:class:`InterferenceResult`).

    In the two states of ``first_collision`` the volumes that may be the largest are made
    exact (its pair of largest overlap is chosen by them; none with a hinge collision).
    """
    clock = dict(clock or {})
    angles = np.array([s.angle for s in states], dtype=float)
    collides = np.array([s.collides for s in states], dtype=bool)
    by_angle = np.argsort(angles, kind="stable")
    angles_deg = np.degrees(angles)
    i, j = _run_containing(~collides[by_angle], angles[by_angle], float(designed_angle))
    if i >= 0:
        rng: tuple[float, float] | None = (
            float(angles_deg[by_angle[i]]),
            float(angles_deg[by_angle[j]]),
        )
        below, above = by_angle[:i][collides[by_angle[:i]]], by_angle[j + 1 :]
        above = above[collides[above]]
        folded: int | None = int(by_angle[j])
    else:
        rng, folded = None, None
        side = angles[by_angle] < designed_angle
        below = by_angle[side][collides[by_angle[side]]]
        above = by_angle[~side][collides[by_angle[~side]]]
    nearest = {"below": int(below[-1]) if len(below) else None,
               "above": int(above[0]) if len(above) else None}  # fmt: skip
    start = time.perf_counter()
    states = list(states)
    for k in nearest.values():
        if k is not None:
            states[k] = _exact_overlaps(prep, states[k])
    clock["boolean"] = clock.get("boolean", 0.0) + time.perf_counter() - start

    rows = [np.column_stack([np.full(len(s.pairs), k), s.pairs]) for k, s in enumerate(states)]
    col = np.concatenate(rows).astype(int) if rows else np.zeros((0, 3), int)
    overlap = np.concatenate([s.overlap_mm3 for s in states]) if states else np.zeros(0)
    exact = np.concatenate([s.overlap_exact for s in states]) if states else np.zeros(0, bool)
    hinge = np.concatenate([s.hinge for s in states]) if states else np.zeros(0, bool)
    order = np.lexsort((col[:, 2], col[:, 1], col[:, 0]))
    col, overlap, exact, hinge = col[order], overlap[order], exact[order], hinge[order]
    first: dict[str, dict[str, Any] | None] = {
        side: None if k is None else _collision_info(k, angles_deg, col, overlap, hinge)
        for side, k in nearest.items()
    }
    extent = None if folded is None else states[folded].extent_mm
    return InterferenceResult(
        angles_deg=angles_deg,
        designed_angle_deg=float(np.degrees(designed_angle)),
        colliding_pairs=col,
        overlap_mm3=overlap,
        overlap_exact=exact,
        hinge_collision=hinge,
        collides=collides,
        min_clearance_mm=np.array([s.clearance_mm for s in states], dtype=float),
        search_length_mm=float(search_length),
        collision_free_range_deg=rng,
        first_collision=first,
        folded_state=folded,
        folded_extent_mm=extent,
        folded_volume_cm3=None if extent is None else float(np.prod(extent) / 1000.0),
        n_box_pairs=np.array([s.n_box_pairs for s in states], dtype=int),
        n_booleans=np.array([s.n_booleans for s in states], dtype=int),
        timings_s={k: round(v, 6) for k, v in clock.items()},
    )


def sweep(
    panels: PanelSolids,
    cp: CreasePattern,
    rot: np.ndarray,
    t: np.ndarray,
    angles: np.ndarray,
    *,
    tol_volume: float = 1e-3,
    designed_angle: float,
    search_length: float = 10.0,
    fold_angle: np.ndarray | None = None,
    prepared: Prepared | None = None,
) -> InterferenceResult:
    """Collisions of the thick panels in every state of a motion.

    Args:
        panels: the panels (:func:`panel_solids`), ``vertices (f, 8, 3)`` in crease-pattern
            coordinates.
        cp: their crease pattern.
        rot, t: ``(s, f, 3, 3)`` and ``(s, f, 3)``: rigid motion of every panel into every
            state (:func:`face_transforms`), ``x = R x_cp + t``, mm.
        angles: ``(s,) float, rad``: crease fold angle (magnitude) of each state.
        tol_volume: mm^3: a pair collides when its panels intersect by more than this.
        designed_angle: rad: crease fold angle (magnitude) of the designed state.
        search_length: mm: how far the clearance is searched (values are capped there).
        fold_angle: ``(s, e) float, rad``: signed fold of every edge in every state, if known
            (e.g. ``Motion.fold_angle``); measured from ``rot`` otherwise.
        prepared: :func:`prepare` of ``panels, cp``, if already built.

    Returns:
        The collisions, the clearance per state, the collision-free range around the design
        and the folded extent (see :class:`InterferenceResult`). The hinge rule for
        neighbours across a crease: they collide when ``rho_e < -(trim_angle[e] + 1e-9)``
        (mountain, the backs close past the trim) or ``rho_e >= pi - 1e-9`` (valley, the
        fronts meet); see the module docstring.
    """
    start_all = time.perf_counter()
    angles = np.asarray(angles, dtype=float)
    n_states = rot.shape[0]
    if len(angles) != n_states:
        raise ValueError(f"{len(angles)} angles for {n_states} states")
    start = time.perf_counter()
    prep = prepare(panels, cp) if prepared is None else prepared
    clock = {"build": time.perf_counter() - start}
    rho = hinge_fold_angles(cp, rot) if fold_angle is None else np.asarray(fold_angle)
    states = [
        sweep_state(prep, rot[s], t[s], angles[s], rho[s], tol_volume=tol_volume,
                    search_length=search_length, clock=clock)
        for s in range(n_states)
    ]  # fmt: skip
    result = combine(prep, states, designed_angle, search_length, clock)
    result.timings_s["total"] = round(time.perf_counter() - start_all, 6)
    return result


def to_report(result: InterferenceResult) -> dict[str, Any]:
    """The interference entries of ``report.json`` (JSON-ready: lists, floats, None)."""
    rng = result.collision_free_range_deg
    return {
        "collision_free_range_deg": None if rng is None else [rng[0], rng[1]],
        "first_collision": {
            k: (None if v is None else dict(v)) for k, v in result.first_collision.items()
        },  # fmt: skip
        "min_clearance_mm": [float(c) for c in result.min_clearance_mm],
        "interference_states_deg": [float(a) for a in result.angles_deg[result.collides]],
        "colliding_pairs": [[int(s), int(a), int(b)] for s, a, b in result.colliding_pairs],
        "folded_extent_mm": None
        if result.folded_extent_mm is None
        else [float(x) for x in result.folded_extent_mm],
        "folded_volume_cm3": result.folded_volume_cm3,
    }
