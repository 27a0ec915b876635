"""Separating axes and volume bounds of pairs of convex panels (numpy, rigorous).

The 12 face normals of a pair give its smallest projection overlap (:func:`face_axis_overlap`),
a bound on its intersection volume through the slab and the smaller panel's ball
(:func:`separated`), and, from the same projections, the corners of the intersection: every
edge of either panel clipped to the other (Cyrus-Beck). Two tetrahedra on those corners lie
inside the intersection and their boxes in four frames hold it (:func:`overlap_bounds`).
Arrays are laid out pair last (``(..., k)``) so that numpy reduces the small axes fast.
"""

from __future__ import annotations

import numpy as np

from fabgen.fabrication.panels import HEX_TRIANGLES

__all__ = ["HEX_EDGES", "face_axis_overlap", "overlap_bounds", "separated"]

#: The three vertices adjacent to each vertex of a panel (along its edges).
_ADJACENT = np.array([[1, 3, 4], [2, 0, 5], [3, 1, 6], [0, 2, 7],
                      [7, 5, 0], [4, 6, 1], [5, 7, 2], [6, 4, 3]])  # fmt: skip
#: The three faces not incident to each vertex (faces: front, back, four sides).
_OPPOSITE = np.array([[1, 3, 4], [1, 4, 5], [1, 2, 5], [1, 2, 3],
                      [0, 3, 4], [0, 4, 5], [0, 2, 5], [0, 2, 3]])  # fmt: skip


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


def _corners(p: np.ndarray, n: np.ndarray, plane: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Each vertex's corner: its solid angle and how far a ball about it stays in the panel.

    A convex panel near a (trihedral) vertex is the cone of its three edges; a ball about
    the vertex of radius at most the distance to the three other face planes meets the panel
    in that cone alone, of volume ``omega r^3 / 3``. Both are rigid invariants.

    Args:
        p: ``(8, 3, f)`` vertices; n: ``(6, 3, f)`` unit outward normals; plane: ``(6, f)``
            face offsets (all panel last).

    Returns:
        ``(8, f)`` twice: solid angles (sr) and radii (mm), both rounded down a little.
    """
    e = p[_ADJACENT] - p[:, None]  # (8, 3 edges, 3, f)
    e = e / np.sqrt(np.sum(e * e, axis=2, keepdims=True))
    e1, e2, e3 = e[:, 0], e[:, 1], e[:, 2]  # (8, 3, f)
    triple = np.abs(_dot(e1, np.cross(e2, e3, axis=1)))
    omega = 2.0 * np.arctan2(triple, 1.0 + _dot(e1, e2) + _dot(e2, e3) + _dot(e3, e1))
    omega = np.where(np.isfinite(omega), omega, 0.0)  # a degenerate corner proves nothing
    inner = plane[_OPPOSITE] - _dot(n[_OPPOSITE], p[:, None])  # (8, 3, f): into the panel
    return omega * (1 - 1e-9), np.maximum(inner.min(axis=1) * (1 - 1e-9), 0.0)


def _corner_lower(
    h_ab: np.ndarray,
    h_ba: np.ndarray,
    plane_a: np.ndarray,
    plane_b: np.ndarray,
    corner_a: tuple[np.ndarray, np.ndarray],
    corner_b: tuple[np.ndarray, np.ndarray],
    pad: np.ndarray,
) -> np.ndarray:
    """``(k,) mm^3``: a lower bound of the intersection volume from the deepest corners.

    A vertex of one panel at depth ``d`` inside the other (from every face plane) has the
    ball of radius ``d`` about it inside that other panel, so the intersection holds that
    ball's part of the vertex's corner (:func:`_corners`, radius at most the corner's).

    Args:
        h_ab, h_ba: ``(8, 6, k)`` (:func:`_heights`); plane_a, plane_b: ``(6, k)`` face
            offsets; corner_a, corner_b: ``(8, k)`` twice, :func:`_corners` of each pair's
            panels; pad: ``(k,)`` mm: the projections' round-off.
    """
    out = np.zeros(h_ab.shape[-1])
    for h, plane, (omega, reach) in ((h_ab, plane_b, corner_a), (h_ba, plane_a, corner_b)):
        depth = -(h - plane[None]).max(axis=1) - pad  # (8, k)
        r = np.minimum(np.maximum(depth, 0.0), reach)
        out = np.maximum(out, (omega * r**3).max(axis=0) / 3.0)
    return out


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
