"""The zig-zag polyline of Tachi 2011 §4.1 (docs/geometry.md §3.4), and how far a polyline
strays from a curve."""

from __future__ import annotations

import numpy as np

from fabgen.geometry.ribbon import RibbonFrames

__all__ = ["midline_deviation", "point_polyline_distance", "zigzag_polyline"]


def zigzag_polyline(points: np.ndarray, frames: RibbonFrames, amplitude: float) -> np.ndarray:
    """Move vertex ``j`` of the sampled curve by ``(-1)^j amplitude N_j``.

    ``N_j`` is the ribbon normal at the vertex (the mean of its edges' normals): the
    curvature direction of the curve's rectifying developable.

    Args:
        points: ``(n + 1, 3) float, mm``.
        frames: the ribbon frames of ``points``.
        amplitude: mm.

    Returns:
        ``(n + 1, 3) float, mm``.
    """
    n_vertex = np.vstack([frames.N[:1], frames.N[:-1] + frames.N[1:], frames.N[-1:]])
    n_vertex /= np.linalg.norm(n_vertex, axis=1)[:, None]
    sign = np.where(np.arange(len(points)) % 2 == 0, 1.0, -1.0)
    return points + amplitude * sign[:, None] * n_vertex


def point_polyline_distance(x: np.ndarray, polyline: np.ndarray) -> np.ndarray:
    """Distance ``(p,)`` from each point of ``x`` ``(p, 3)`` to a polyline ``(k, 3)``."""
    a, b = polyline[:-1], polyline[1:]
    ab = b - a
    out = np.empty(len(x))
    for start in range(0, len(x), 256):  # bounded memory on long curves
        xs = x[start : start + 256, None, :]
        t = np.clip(np.einsum("psj,sj->ps", xs - a, ab) / np.einsum("sj,sj->s", ab, ab), 0, 1)
        nearest = a + t[..., None] * ab
        out[start : start + 256] = np.linalg.norm(xs - nearest, axis=-1).min(axis=1)
    return out


def midline_deviation(zigzag: np.ndarray, curve: np.ndarray) -> float:
    """Largest distance from a zig-zag's mid-line to a curve.

    The mid-line joins the midpoints of the zig-zag's edges, so it stops half an edge short
    of the curve's ends; measuring from the mid-line says how far the fold strays.

    Args:
        zigzag: ``(n + 1, 3)`` the zig-zag crease as folded.
        curve: ``(k, 3)`` the input curve, densely enough sampled.
    """
    mid = 0.5 * (zigzag[:-1] + zigzag[1:])
    return float(point_polyline_distance(mid, curve).max())
