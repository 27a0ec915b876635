"""Constant-angle discrete curved folding (Tachi 2011 §3.2): the V of half-planes on a ribbon.

Both half-planes start from the same half of the ribbon (``+B``, or ``-B`` for the mirror
design) and are rotated about ``T`` by ``+theta`` and ``-theta``, ``theta = pi/2 - alpha``
(docs/geometry.md §4.1). The other plausible reading is not developable.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fabgen.geometry.ribbon import RibbonFrames, vertex_mirror

__all__ = ["VRulings", "v_rulings"]

_COPLANAR = 1e-12


@dataclass(frozen=True)
class VRulings:
    """Ruling directions of both sides of the V at every crease vertex.

    Attributes:
        left: ``(m + 1, 3) float``: unit rulings of the left half-planes, one per vertex.
        right: ``(m + 1, 3) float``: the same for the right half-planes.
        d_left: ``(m, 3) float``: unit in-plane normal of each edge's left half-plane.
        d_right: ``(m, 3) float``: the same for the right.
    """

    left: np.ndarray
    right: np.ndarray
    d_left: np.ndarray
    d_right: np.ndarray


def _half_plane_rulings(T: np.ndarray, d: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Intersection lines ``(m - 1, 3)`` of consecutive half-planes ``span(T_i, d_i)``.

    Returns:
        The unit rulings at the interior vertices, oriented towards ``d``, and where the two
        half-planes are coplanar (a straight vertex) ``(m - 1,) bool``.
    """
    n = np.cross(T, d)
    u = np.cross(n[:-1], n[1:])
    size = np.linalg.norm(u, axis=1)
    # Coplanar neighbours (a straight vertex): any in-plane line works; the one perpendicular
    # to the mean tangent keeps the vertex flat-foldable.
    mean_t = T[:-1] + T[1:]
    fallback = np.cross(n[1:], mean_t)
    coplanar = size < _COPLANAR
    u = np.where(coplanar[:, None], fallback, u)
    u /= np.linalg.norm(u, axis=1)[:, None]
    # The cross product of nearly parallel normals is accurate only to eps / size across the
    # planes; put it back into the first plane (then it is in the second to round-off too).
    u -= np.einsum("ij,ij->i", u, n[:-1])[:, None] * n[:-1]
    u /= np.linalg.norm(u, axis=1)[:, None]
    towards = d[:-1] + d[1:]
    u *= np.sign(np.einsum("ij,ij->i", u, towards))[:, None]
    return u, coplanar


def _with_ends(u: np.ndarray) -> np.ndarray:
    """The end vertices repeat their neighbour's ruling (it lies in the end half-plane too):
    parallel rulings never cross, so the end panels do not limit the width."""
    return np.vstack([u[:1], u, u[-1:]])


def v_rulings(frames: RibbonFrames, fold_angle: float, side: int = 1) -> VRulings:
    """Rulings of the constant-angle V along the ribbon.

    Args:
        frames: ribbon frames of the crease polyline.
        fold_angle: crease fold angle ``2 alpha`` in radians, in ``(0, pi)``.
        side: ``+1`` builds the V on the ``+B`` half of the ribbon, ``-1`` on the ``-B`` half.

    Returns:
        The rulings; the end vertices repeat the ruling of their neighbour.
    """
    theta = np.pi / 2 - fold_angle / 2
    B = side * frames.B
    N = side * frames.N
    d_left = np.cos(theta) * B + np.sin(theta) * N
    d_right = np.cos(theta) * B - np.sin(theta) * N
    left, coplanar = _half_plane_rulings(frames.T, d_left)
    right, _ = _half_plane_rulings(frames.T, d_right)
    # The mirror that carries the frame across a vertex takes the left half-planes onto the
    # right ones, so the right ruling is the left one mirrored: the vertex is then
    # developable and flat-foldable (Kawasaki) to round-off however nearly straight it is,
    # where the intersection of nearly coplanar planes is accurate only to eps / angle.
    turning = ~coplanar & ~frames.straight
    with np.errstate(invalid="ignore", divide="ignore"):  # straight vertices are not used
        mirrored = vertex_mirror(frames.T[:-1], frames.T[1:], left)
    right = np.where(turning[:, None], mirrored, right)
    return VRulings(
        left=_with_ends(left),
        right=_with_ends(right),
        d_left=d_left,
        d_right=d_right,
    )
