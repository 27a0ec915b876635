"""The panels prepared once for a sweep (:class:`Prepared`) and placed in one state.

:func:`prepare` builds the manifold3d solids, neighbour pairs, face normals and balls in
crease-pattern coordinates; :func:`_place` moves them rigidly into a state and takes once
what the tests of their pairs share (projections on their own normals, boxes, balls).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from fabgen.fabrication.interference.bounds import (
    _axis_overlap,
    _corners,
    _dot,
    _face_normals,
    _heights,
    _own_extent,
    _pair_last,
)
from fabgen.fabrication.interference.exact import LazySolids
from fabgen.fabrication.interference.pairs import PanelPairs, _pair_keys, panel_pairs
from fabgen.fabrication.panels import PanelSolids
from fabgen.geometry.mesh import CreasePattern

__all__ = [
    "CONTACT_RULE", "CONTACT_SIDE", "GATHER_CHUNK", "Prepared", "contact_tolerance", "prepare",
]  # fmt: skip

#: Pairs gathered together where a state tests many (the clearance's facing faces): a
#: chunk's ``(8, 3, k)`` floats (1.5 MB) stay under the allocator's mmap threshold, so its
#: buffers are reused from chunk to chunk instead of faulted in afresh (1.5-8 us a page on
#: a VM whose host reclaims idle memory).
GATHER_CHUNK = 8192

#: The contact tolerance is the volume of a cube of this share of the panels' thickness.
CONTACT_SIDE = 1.0 / 30.0

#: :func:`contact_tolerance` in words (``report.json``, beside the interference figures).
CONTACT_RULE = (
    "a pair of panels collides when they intersect by more than (thickness / 30)^3 mm^3, "
    "a cube of a thirtieth of the board's thickness (1e-3 mm^3 for 3 mm boards)"
)


def contact_tolerance(thickness: float) -> float:
    """mm^3: the contact tolerance of panels ``thickness`` mm thick: ``(CONTACT_SIDE t)^3``.

    A pair collides when its panels intersect by more than this. Panels that touch by
    construction (along a line, or nearly along a face across a glue wedge) overlap by
    round-off, far below it. It scales with the panels (a contact grows on the scale of the
    board), so thin panels are judged as finely as thick ones and their contacts are not
    left to exact booleans; it is 1e-3 mm^3 for 3 mm boards.
    """
    return float(thickness**3 / (1.0 / CONTACT_SIDE) ** 3)  # 1e-3 exactly for 3 mm


@dataclass(frozen=True)
class Prepared:
    """What a sweep needs of the panels, built once for any number of states.

    Attributes:
        panels, cp: the panels and their crease pattern.
        solids: their manifold3d solids in crease-pattern coordinates (built on first use).
        pairs: their neighbours (:func:`panel_pairs`).
        normals: ``(f, 6, 3)``: unit outward face normals in crease-pattern coordinates.
        centre: ``(f, 3)``: each panel's vertex mean, crease-pattern coordinates, mm.
        radius: ``(f,)`` mm: a ball about ``centre`` holding the panel (rigid motions keep
            it; padded for their round-off).
        hinge_keys, out_keys: sorted pair keys (``a f + b``) of the hinge pairs and of all
            pairs left out of the clearance (hinge and touching pairs).
        out_hinge: ``(len(out_keys),) bool``: which of ``out_keys`` are hinge pairs (one
            binary search tells a pair's kind).
        tol_volume: mm^3: the contact tolerance (:func:`contact_tolerance`).
        own_lo, own_hi: ``(6, f)``: each panel's smallest and largest projection on its own
            normals, crease-pattern coordinates (a rigid motion adds ``n . t`` to both).
        verts: ``(8, 3, f)``: the vertices, panel last (placed in that layout).
        corners: ``(8, f)`` twice: each vertex's solid angle and ball radius (rigid
            invariants, :func:`fabgen.fabrication.interference.bounds._corners`).
    """

    panels: PanelSolids
    cp: CreasePattern
    solids: LazySolids
    pairs: PanelPairs
    normals: np.ndarray
    centre: np.ndarray
    radius: np.ndarray
    hinge_keys: np.ndarray
    out_keys: np.ndarray
    out_hinge: np.ndarray
    tol_volume: float
    own_lo: np.ndarray
    own_hi: np.ndarray
    verts: np.ndarray
    corners: tuple[np.ndarray, np.ndarray]


def prepare(panels: PanelSolids, cp: CreasePattern) -> Prepared:
    """The panels' manifolds and neighbour pairs (:class:`Prepared`)."""
    solids = LazySolids(panels.vertices)  # built as the pairs measured exactly need them
    pairs = panel_pairs(cp)
    v = panels.vertices
    centre = v.mean(axis=1)
    size = float(np.abs(v).max()) + 1.0
    radius = np.linalg.norm(v - centre[:, None], axis=-1).max(axis=1) * (1 + 1e-12) + 1e-12 * size
    hinge = np.sort(_pair_keys(pairs.hinge, cp.n_faces))
    out = np.concatenate([hinge, _pair_keys(pairs.touching, cp.n_faces)])
    order = np.argsort(out, kind="stable")  # hinge and touching pairs are disjoint
    out, out_hinge = out[order], order < len(hinge)
    normals = _face_normals(v)
    tol = contact_tolerance(panels.thickness)
    verts = _pair_last(v)
    own_lo, own_hi = _own_extent(verts, _pair_last(normals))
    corners = _corners(verts, _pair_last(normals), own_hi)
    return Prepared(
        panels, cp, solids, pairs, normals, centre, radius, hinge, out, out_hinge, tol, own_lo,
        own_hi, verts, corners,
    )  # fmt: skip


@dataclass(frozen=True)
class _Placed:
    """The panels of one state, with what the tests of their pairs share.

    Attributes:
        rot, t: ``(f, 3, 3)``, ``(f, 3)``: the panels' rigid motions (the caller's arrays).
        verts, normals: ``(8, 3, f)``, ``(6, 3, f)``: vertices and unit outward normals,
            panel last (pairs are gathered along it).
        own_lo, own_hi: ``(6, f)``: smallest and largest projection of each panel on its own
            normals (the largest is the face offset).
        lo, hi: ``(f, 3)`` their boxes; centre: ``(f, 3)`` their balls' centres; scale:
            ``(f,)`` largest coordinate.
    """

    rot: np.ndarray
    t: np.ndarray
    verts: np.ndarray
    normals: np.ndarray
    own_lo: np.ndarray
    own_hi: np.ndarray
    lo: np.ndarray
    hi: np.ndarray
    centre: np.ndarray
    scale: np.ndarray

    @cached_property
    def mats(self) -> np.ndarray:
        """``(f, 3, 4)``: the panels' ``[R | t]`` (built when a manifold3d call needs it)."""
        return np.concatenate([self.rot, self.t[..., None]], axis=-1)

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

    def lower_gaps(
        self, pairs: np.ndarray, box_gap: np.ndarray, radius: np.ndarray, pad: float
    ) -> np.ndarray:
        """``(k,)`` mm: lower bounds of the distances of ``pairs`` ``(k, 2)``: the larger of
        their boxes' gap (``box_gap`` ``(3, k)``, per axis) and their balls' (``radius``
        ``(f,)`` about ``centre``) less ``pad``; ``GATHER_CHUNK`` pairs at a time."""
        out = np.empty(len(pairs))
        centre = np.ascontiguousarray(self.centre.T)  # (3, f): 1-d gathers
        for c in range(0, len(pairs), GATHER_CHUNK):
            part = slice(c, c + GATHER_CHUNK)
            a, b = pairs[part, 0], pairs[part, 1]
            d = centre[:, a] - centre[:, b]
            balls = np.sqrt(_dot(d, d)) - radius[a] - radius[b]
            g = box_gap[:, part]
            np.maximum(np.sqrt(_dot(g, g)), balls - pad, out=out[part])
        return out

    def facing_gap(self, i: np.ndarray, j: np.ndarray, below: float = np.inf) -> np.ndarray:
        """``(k,)`` mm: a lower bound of the pairs' distances from one face normal each way.

        Of ``a``'s faces the one its partner's centre lies farthest beyond, and ``b``'s
        likewise: the partner's vertices' separation from that face plane, padded like
        :func:`_axis_overlap`. It is computed as the full test computes that axis, so it is
        at most the negated :meth:`axis_overlap` (a pair it proves apart, that proves apart
        too), at a fraction of the work. ``b``'s face is tried only where ``a``'s gives
        less than ``below`` mm. Taken ``GATHER_CHUNK`` pairs at a time (the same numbers:
        each pair's on its own), so that its gathers (``(8, 3, k)`` floats) are small
        buffers the allocator reuses, not fresh pages faulted in for every state.
        """
        if len(i) <= GATHER_CHUNK:
            return self._facing_gap(i, j, below)
        gap = np.empty(len(i))
        for c in range(0, len(i), GATHER_CHUNK):
            part = slice(c, c + GATHER_CHUNK)
            gap[part] = self._facing_gap(i[part], j[part], below)
        return gap

    def _facing_gap(self, i: np.ndarray, j: np.ndarray, below: float) -> np.ndarray:
        """:meth:`facing_gap` of a chunk of pairs."""
        pad = 16 * np.finfo(float).eps * np.maximum(self.scale[i], self.scale[j])
        gap = self._face_gap(i, j) - pad
        rest = np.flatnonzero(gap < below)
        if len(rest):
            gap[rest] = np.maximum(gap[rest], self._face_gap(j[rest], i[rest]) - pad[rest])
        return gap

    def _face_gap(self, i: np.ndarray, j: np.ndarray) -> np.ndarray:
        """``(k,)``: separation of ``j``'s vertices beyond the face of ``i`` that faces them."""
        n = np.take(self.normals, i, axis=2)  # (6, 3, k)
        plane = np.take(self.own_hi, i, axis=1)  # (6, k)
        k = np.argmax(_dot(n, self.centre[j].T[None]) - plane, axis=0)
        n = np.take_along_axis(n, k[None, None], axis=0)[0]  # (3, k)
        plane = np.take_along_axis(plane, k[None], axis=0)[0]
        return _dot(np.take(self.verts, j, axis=2), n[None]).min(axis=0) - plane

    def axis_overlap(self, i: np.ndarray, j: np.ndarray) -> tuple[np.ndarray, dict]:
        """:func:`face_axis_overlap` of pairs ``(i, j)``, with what :meth:`gather` gives."""
        g = self.gather(i, j)
        return _axis_overlap(g["h_ab"], g["h_ba"], g["own_a"], g["own_b"], g["scale"]), g


def _moved(x: np.ndarray, rot: np.ndarray, t: np.ndarray) -> np.ndarray:
    """``(m, 3, f)``: points ``x`` ``(m, 3, f)`` (panel last) rotated by ``rot`` ``(3, 3, f)``
    and moved by ``t`` ``(3, f)``.

    Summed in the order of ``np.einsum("fij,fkj->fki", rot, x)`` on this layout (terms 0 and
    2, then 1), then ``t``, so the placed panels are the same floats as the einsum's plus
    ``t``; summed into the result in place (no stacked copy, no copy for ``t``).
    """
    out = np.empty_like(x)
    term = np.empty_like(x[:, 0])
    for i in range(3):
        row = out[:, i]
        np.multiply(x[:, 0], rot[i, 0], out=row)
        row += np.multiply(x[:, 2], rot[i, 2], out=term)
        row += np.multiply(x[:, 1], rot[i, 1], out=term)
        row += t[i]
    return out


def _place(prep: Prepared, rot: np.ndarray, t: np.ndarray) -> _Placed:
    """The panels moved by ``x = R x_cp + t`` (``(f, 3, 3)``, ``(f, 3)``)."""
    rot_l = np.ascontiguousarray(np.moveaxis(rot, 0, -1))  # (3, 3, f): panel last
    verts = _moved(prep.verts, rot_l, t.T)  # (8, 3, f), no (f, 8, 3) copy
    normals = _pair_last(prep.normals @ np.swapaxes(rot, 1, 2))
    # n . (R x + t) = n_cp . x + n . t: the own extents move with the panel
    shift = _dot(normals, t.T[None])  # (6, f)
    lo = np.minimum(np.minimum(verts[0], verts[1]), np.minimum(verts[2], verts[3]))
    hi = np.maximum(np.maximum(verts[0], verts[1]), np.maximum(verts[2], verts[3]))
    for k in range(4, 8):  # numpy is slow reducing a small axis
        lo, hi = np.minimum(lo, verts[k]), np.maximum(hi, verts[k])
    return _Placed(
        rot=rot,
        t=t,
        verts=verts,
        normals=normals,
        own_lo=prep.own_lo + shift,
        own_hi=prep.own_hi + shift,
        lo=np.ascontiguousarray(lo.T),
        hi=np.ascontiguousarray(hi.T),
        centre=(rot @ prep.centre[..., None])[..., 0] + t,
        scale=np.maximum(np.abs(lo), np.abs(hi)).max(axis=0),
    )
