"""The camera of the fold pictures and the report's view: an orthographic view fitted to a motion.

:func:`view_rotation` turns a cloud of points so that it is seen face on and from above;
:func:`fit_view` makes one :class:`View` for a whole motion (every state in frame at one
scale), so that every frame of a picture has the same direction, centre and scale. Its
direction and extent (:func:`fit_framing`, a pass over every state's vertices) do not depend
on the image size: two pictures of one motion share one :class:`Framing`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fabgen.geometry.mesh import face_normals

__all__ = ["Framing", "View", "fit_framing", "fit_view", "row_product", "view_rotation"]

#: Rows of a ``(m, 3) @ (3, 3)`` product handed to BLAS at once: OpenBLAS runs a product of
#: more than about 29,000 such rows in threads, which on this busy machine was 20 times
#: slower (48 states of 100,000 faces: 2.6 s CPU, 0.11 s in blocks)
_PRODUCT_ROWS = 1 << 14


def row_product(
    points: np.ndarray, matrix: np.ndarray, out: np.ndarray | None = None
) -> np.ndarray:
    """``points @ matrix`` (``(..., m, 3) @ (3, k)``, a product per stacked ``(m, 3)``),
    bit for bit, with every BLAS call on at most about :data:`_PRODUCT_ROWS` rows; into
    ``out`` (C-contiguous, of the product's shape) if given.

    Each row's numbers are the same kernel's in any block of rows; the blocks are near
    equal, none of one row (numpy makes a one-row product another way, with other
    round-off)."""
    points = np.asarray(points, dtype=float)
    m = points.shape[-2] if points.ndim >= 2 else 0
    if m <= _PRODUCT_ROWS:
        return np.matmul(points, matrix, out=out)
    if out is None:
        out = np.empty((*points.shape[:-1], matrix.shape[-1]))
    bounds = np.linspace(0, m, -(-m // _PRODUCT_ROWS) + 1).astype(int)
    for r0, r1 in zip(bounds[:-1], bounds[1:], strict=True):
        np.matmul(points[..., r0:r1, :], matrix, out=out[..., r0:r1, :])
    return out


@dataclass(frozen=True)
class View:
    """An orthographic camera.

    Attributes:
        rotation: ``(3, 3) float``: rows are the image right, image up and towards-the-viewer
            directions, in world coordinates (orthonormal, right-handed).
        center: ``(3,) float, mm``: the world point drawn at the centre of the image.
        scale: image pixels per mm.
    """

    rotation: np.ndarray
    center: np.ndarray
    scale: float

    def project(self, points: np.ndarray, size: tuple[int, int]) -> np.ndarray:
        """Image coordinates of world points.

        Args:
            points: ``(..., 3) float, mm``.
            size: ``(width, height)`` of the image, px.

        Returns:
            ``(..., 3) float``: pixel ``x`` (right), pixel ``y`` (down), both continuous with
            pixel ``(i, j)`` covering ``[j, j+1) x [i, i+1)``, and depth in mm (smaller is
            nearer the viewer).
        """
        cam = row_product(np.asarray(points, dtype=float) - self.center, self.rotation.T)
        w, h = size
        return np.stack(
            [w / 2 + self.scale * cam[..., 0], h / 2 - self.scale * cam[..., 1], -cam[..., 2]],
            axis=-1,
        )


def _principal_axes(points: np.ndarray) -> np.ndarray:
    """Rows: principal axes of ``(m, 3)`` points, largest spread first."""
    centred = points - points.mean(axis=0)
    _, _, vt = np.linalg.svd(centred, full_matrices=False)
    return vt


def view_rotation(points: np.ndarray, front: np.ndarray, tilt_deg: float) -> np.ndarray:
    """Camera axes (rows: right, up, towards the viewer) for a cloud of points.

    Looks along the smallest principal axis of ``points`` ``(m, 3)``, from the side that
    ``front`` (a normal) points to, with the largest axis across and its sign fixed by the
    world axis it is closest to, then tilted by ``tilt_deg`` for a view from above.
    """
    return _axes_rotation(_principal_axes(points), front, tilt_deg)


def _spread_axes(points: np.ndarray) -> np.ndarray:
    """Rows: principal axes of ``(m, 3)`` points, largest spread first, from the ``3 x 3``
    scatter matrix (as ``_principal_axes`` up to round-off and signs, which
    ``_axes_rotation`` fixes; without the ``(m, 3)`` factor an SVD of the points makes)."""
    centred = points - points.mean(axis=0)
    _, vectors = np.linalg.eigh(centred.T @ centred)
    return vectors[:, ::-1].T


def _axes_rotation(axes: np.ndarray, front: np.ndarray, tilt_deg: float) -> np.ndarray:
    """``view_rotation`` from the principal axes ``(3, 3)`` (rows, largest spread first)."""
    right, toward = axes[0], axes[2]
    if front @ toward < 0:
        toward = -toward
    k = int(np.argmax(np.abs(right)))
    if right[k] < 0:
        right = -right
    up = np.cross(toward, right)
    t = np.radians(tilt_deg)
    toward, up = np.cos(t) * toward + np.sin(t) * up, np.cos(t) * up - np.sin(t) * toward
    return np.stack([right, up, toward])


@dataclass(frozen=True)
class Framing:
    """A motion's camera direction and extent, for views of any image size.

    Attributes:
        rotation: ``(3, 3) float``: as :attr:`View.rotation`.
        lo, hi: ``(3,) float, mm``: the corners of the box (camera axes) around every point.
    """

    rotation: np.ndarray
    lo: np.ndarray
    hi: np.ndarray

    def including(self, extra: np.ndarray) -> Framing:
        """The same direction, its box grown around the finite ``extra`` points ``(..., 3)
        float, mm`` (``(s, k, 3)``: a curve in each state), boxed apart from the states:
        ``fit_framing(..., extra=extra)`` of the states, bit for bit, once the states'
        framing is known."""
        more = np.asarray(extra, dtype=float)
        more = more.reshape(-1, *more.shape[-2:]) if more.ndim > 1 else more.reshape(1, -1, 3)
        if not np.isfinite(more.sum()):
            more = more.reshape(-1, 3)[np.isfinite(more.reshape(-1, 3)).all(axis=1)][None]
        if not more.size:
            return self
        more = row_product(more, self.rotation.T)  # (s, k, 3) @ (3, 3): one per state
        lo = np.minimum(self.lo, [more[..., i].min() for i in range(3)])
        hi = np.maximum(self.hi, [more[..., i].max() for i in range(3)])
        return Framing(self.rotation, lo, hi)

    def view(self, size: tuple[int, int], margin: float = 0.06) -> View:
        """The view centred on the box, scaled to fit it in ``size`` ``(width, height)`` px
        with ``margin`` (a share of the width and of the height) free on each side."""
        mid = (self.lo + self.hi) / 2
        extent = np.maximum(self.hi - self.lo, 1e-9)
        w, h = size
        scale = min(w * (1 - 2 * margin) / extent[0], h * (1 - 2 * margin) / extent[1])
        return View(rotation=self.rotation, center=mid @ self.rotation, scale=float(scale))


def fit_framing(
    states: np.ndarray,
    faces: np.ndarray,
    *,
    reference: np.ndarray | None = None,
    extra: np.ndarray | None = None,
    tilt_deg: float = 25.0,
) -> Framing:
    """The direction and extent of :func:`fit_view` (arguments as there)."""
    states = np.asarray(states, dtype=float).reshape(-1, np.shape(states)[-2], 3)
    ref = states[0] if reference is None else np.asarray(reference, dtype=float)
    pts = states.reshape(-1, 3)
    whole = bool(np.isfinite(pts.sum()))  # one pass; a NaN or inf anywhere makes it NaN
    if not whole:
        pts = pts[np.isfinite(pts).all(axis=1)]
    normals = face_normals(ref, faces)
    v = ref[faces]
    area = 0.5 * np.linalg.norm(
        np.cross(v[:, 2] - v[:, 0], v[:, 3] - v[:, 1]), axis=-1, keepdims=True
    )
    rotation = _axes_rotation(_spread_axes(pts), np.nansum(normals * area, axis=0), tilt_deg)
    # (s, n, 3) @ (3, 3): a product per state; the same numbers as one (s n, 3) product,
    # which is many times slower (the threaded BLAS on a tall, 3-wide matrix)
    # the box a few states at a time: no (s, n, 3) array of fresh pages (at 100,000 panels
    # 120 MB, each page's first touch a fault, 1.5-8 us on this VM); min and max are exact
    cams = states if whole else pts[None]
    step = max(1, _PRODUCT_ROWS * 16 // max(cams.shape[1], 1))
    lo, hi = np.full(3, np.inf), np.full(3, -np.inf)
    for a in range(0, len(cams), step):
        cam = row_product(cams[a : a + step], rotation.T)
        lo = np.minimum(lo, [cam[..., i].min() for i in range(3)])
        hi = np.maximum(hi, [cam[..., i].max() for i in range(3)])
    framing = Framing(rotation, lo, hi)
    return framing if extra is None else framing.including(extra)


def fit_view(
    states: np.ndarray,
    faces: np.ndarray,
    size: tuple[int, int],
    *,
    reference: np.ndarray | None = None,
    extra: np.ndarray | None = None,
    tilt_deg: float = 25.0,
    margin: float = 0.06,
) -> View:
    """One camera for a whole motion: every state in view at the same scale.

    The camera looks along the smallest principal axis of all the states' vertices, turned so
    that the reference state shows its front (the side the faces' counter-clockwise normals
    point to), with the largest principal axis across the image, and then tilted by
    ``tilt_deg`` about the image horizontal for a three-quarter view from above. It is
    centred on, and scaled to fit, the union of all states (and ``extra`` points) with
    ``margin`` (a share of the image size) left on each side.

    Args:
        states: ``(s, n, 3) float, mm``: vertex positions of each state (or ``(n, 3)``).
        faces: ``(f, 4) int``: quads, counter-clockwise on their front side.
        size: ``(width, height)`` of the image the view is for, px.
        reference: ``(n, 3) float, mm``: the state the direction is chosen from (the
            designed state); the first state if not given.
        extra: ``(..., 3) float, mm``: more points to keep in the frame (the curve).
        tilt_deg: tilt of the view towards the image up direction, degrees.
        margin: free border on each side, as a share of the width and of the height.

    Returns:
        The view.
    """
    framing = fit_framing(states, faces, reference=reference, extra=extra, tilt_deg=tilt_deg)
    return framing.view(size, margin)
