"""Pictures of the fold without a browser: a strip of states (PNG) and an animation (GIF).

A small numpy z-buffer rasterizer draws the exact quads (two triangles each) in an
orthographic view with flat Lambert shading, a darker outline on every panel and the input
curve as a red polyline. One camera is fitted to the whole motion, so every frame has the
same direction, centre and scale. The output files are deterministic: the same input gives
byte-identical PNG and GIF files (Pillow writes no timestamps; the GIF uses one palette).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache
from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw, ImageFont
from scipy.spatial import cKDTree

from fabgen.geometry.mesh import CreasePattern, Motion, face_normals

__all__ = [
    "AMBIENT",
    "BACKGROUND",
    "CURVE_COLOR",
    "LIGHT",
    "SHEET_PALETTE",
    "View",
    "back_tint",
    "carrier_faces",
    "carry_curve",
    "curve_in_states",
    "fit_view",
    "view_rotation",
    "motion_gif",
    "motion_strip_png",
    "render_state",
    "sheet_colors",
]

#: Image background, RGB.
BACKGROUND: tuple[int, int, int] = (247, 247, 244)
#: Colour of the input curve, RGB.
CURVE_COLOR: tuple[int, int, int] = (215, 25, 28)
#: Front-side colour of the faces of each sheet, RGB, cycled by sheet index (no reds, so the
#: curve stands out).
SHEET_PALETTE: tuple[tuple[int, int, int], ...] = (
    (72, 132, 196),
    (92, 168, 112),
    (226, 168, 60),
    (150, 112, 190),
    (60, 160, 170),
    (140, 140, 140),
)
#: Unit direction towards the light in camera coordinates (x right, y up, z to the viewer).
LIGHT: np.ndarray = np.array([-0.35, 0.55, 0.76]) / np.linalg.norm([-0.35, 0.55, 0.76])
#: Share of a colour that is lit regardless of the light direction.
AMBIENT = 0.45

_BACK_MIX = (255, 238, 205)  # the back of the sheet: the front colour mixed with warm paper
_BACK_SHARE = 0.55
_EDGE_SHADE = 0.6  # outline pixels: the panel colour times this
_LABEL_INK = (40, 40, 40)
_HIDDEN_CURVE = 0.6  # opacity of the parts of the curve behind the surface
_CHUNK = 1 << 18  # candidate pixel-triangle pairs handled at once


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
        cam = (np.asarray(points, dtype=float) - self.center) @ self.rotation.T
        w, h = size
        return np.stack(
            [w / 2 + self.scale * cam[..., 0], h / 2 - self.scale * cam[..., 1], -cam[..., 2]],
            axis=-1,
        )


def sheet_colors(face_sheet: np.ndarray) -> np.ndarray:
    """Front colour of each face from its sheet index, ``(f, 3) uint8``."""
    palette = np.array(SHEET_PALETTE, dtype=np.uint8)
    return palette[np.asarray(face_sheet, dtype=int) % len(palette)]


def back_tint(colors: np.ndarray) -> np.ndarray:
    """The colour of the back of the sheet for front colours ``(..., 3)``, ``(..., 3) float``."""
    return (1 - _BACK_SHARE) * np.asarray(colors, dtype=float) + _BACK_SHARE * np.array(
        _BACK_MIX, dtype=float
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
    axes = _principal_axes(points)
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
    states = np.asarray(states, dtype=float).reshape(-1, np.shape(states)[-2], 3)
    ref = states[0] if reference is None else np.asarray(reference, dtype=float)
    pts = states.reshape(-1, 3)
    pts = pts[np.isfinite(pts).all(axis=1)]
    normals = face_normals(ref, faces)
    v = ref[faces]
    area = 0.5 * np.linalg.norm(
        np.cross(v[:, 2] - v[:, 0], v[:, 3] - v[:, 1]), axis=-1, keepdims=True
    )
    rotation = view_rotation(pts, np.nansum(normals * area, axis=0), tilt_deg)
    if extra is not None:
        more = np.asarray(extra, dtype=float).reshape(-1, 3)
        pts = np.concatenate([pts, more[np.isfinite(more).all(axis=1)]])
    cam = pts @ rotation.T
    lo, hi = cam.min(axis=0), cam.max(axis=0)
    mid = (lo + hi) / 2
    extent = np.maximum(hi - lo, 1e-9)
    w, h = size
    scale = min(w * (1 - 2 * margin) / extent[0], h * (1 - 2 * margin) / extent[1])
    return View(rotation=rotation, center=mid @ rotation, scale=float(scale))


def _triangles(faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Split quads into triangles ``(2f, 3)`` and give each triangle's face id ``(2f,)``.

    Quad ``(a, b, c, d)`` gives ``(c, a, b)`` and ``(a, c, d)``: the same orientation as the
    quad, and in both the side opposite corner 2 is the diagonal ``ac``, while the sides
    opposite corners 0 and 1 are sides of the quad (its outline).
    """
    faces = np.asarray(faces, dtype=int).reshape(-1, 4)
    tri = np.empty((2 * len(faces), 3), dtype=int)
    tri[0::2] = faces[:, [2, 0, 1]]
    tri[1::2] = faces[:, [0, 2, 3]]
    return tri, np.repeat(np.arange(len(faces)), 2)


def _edge_functions(screen: np.ndarray, tri: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Each triangle's sides and depth as affine functions of the pixel centre.

    Returns:
        ``coef`` ``(t, 4, 3)``: rows ``(a, b, c)`` with ``a x + b y + c`` the signed distance
        (px, positive inside) to the side opposite corner 0, 1, 2, and (row 3) the depth, mm;
        ``ok`` ``(t,) bool``: finite and not degenerate.
    """
    p = screen[tri]  # (t, 3 corners, 3)
    ok = np.isfinite(p).all(axis=(1, 2))
    p = np.where(ok[:, None, None], p, 0.0)
    xy, z = p[:, :, :2], p[:, :, 2]
    e1 = xy[:, 1] - xy[:, 0]
    e2 = xy[:, 2] - xy[:, 0]
    area2 = e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0]  # twice the signed area
    ok &= np.abs(area2) > 1e-9
    area2 = np.where(ok, area2, 1.0)
    coef = np.empty((len(tri), 4, 3))
    for i in range(3):
        q, r = xy[:, (i + 1) % 3], xy[:, (i + 2) % 3]
        d = r - q
        length = np.maximum(np.hypot(d[:, 0], d[:, 1]), 1e-300)
        sign = np.sign(area2) / length
        coef[:, i, 0] = -d[:, 1] * sign
        coef[:, i, 1] = d[:, 0] * sign
        coef[:, i, 2] = (d[:, 1] * q[:, 0] - d[:, 0] * q[:, 1]) * sign
    heights = np.abs(area2)[:, None] / np.maximum(
        np.hypot(*np.moveaxis(xy[:, [2, 0, 1]] - xy[:, [1, 2, 0]], -1, 0)), 1e-300
    )
    # depth from the barycentric weights (distance to each side over the corner's height)
    coef[:, 3] = np.einsum("ti,tik->tk", z / heights, coef[:, :3])
    return coef, ok


def _row_spans(
    coef: np.ndarray, xy: np.ndarray, ok: np.ndarray, width: int, height: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Pixel runs to test: one per triangle and image row its box covers.

    The run is the row's stretch where the three side functions are (about) non-negative,
    widened by a pixel against round-off and kept in the triangle's bounding box; the exact
    test is made on its pixels.

    Returns:
        ``tri`` ``(r,)`` triangle id, ``row`` ``(r,)``, ``col0`` ``(r,)`` first column and
        ``count`` ``(r,)`` pixels of each run (runs of 0 pixels dropped).
    """
    x0 = np.clip(np.ceil(xy[:, :, 0].min(axis=1) - 0.5), 0, width)
    x1 = np.clip(np.floor(xy[:, :, 0].max(axis=1) - 0.5), -1, width - 1)
    y0 = np.clip(np.ceil(xy[:, :, 1].min(axis=1) - 0.5), 0, height).astype(np.int64)
    y1 = np.clip(np.floor(xy[:, :, 1].max(axis=1) - 0.5), -1, height - 1).astype(np.int64)
    ny = np.where(ok & (x1 >= x0), np.maximum(y1 - y0 + 1, 0), 0)
    t = np.repeat(np.arange(len(coef)), ny)
    row = np.arange(int(ny.sum())) - np.repeat(np.cumsum(ny) - ny, ny) + y0[t]
    a, b, c = coef[t, :3, 0], coef[t, :3, 1], coef[t, :3, 2]  # (r, 3)
    rest = -1e-9 - b * (row + 0.5)[:, None] - c  # inside: a x >= rest
    with np.errstate(divide="ignore", invalid="ignore"):
        bound = rest / a
    lo = np.where(a > 0, bound, -np.inf).max(axis=1)
    hi = np.where(a < 0, bound, np.inf).min(axis=1)
    never = ((a == 0) & (rest > 0)).any(axis=1)
    col0 = np.maximum(np.ceil(np.maximum(lo - 0.5, -1.0)) - 1, x0[t])
    col1 = np.minimum(np.floor(np.minimum(hi - 0.5, width)) + 1, x1[t])
    count = np.where(never, 0, np.maximum(col1 - col0 + 1, 0)).astype(np.int64)
    keep = count > 0
    return t[keep], row[keep], col0[keep].astype(np.int64), count[keep]


def _rasterize(
    screen: np.ndarray, tri: np.ndarray, width: int, height: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Z-buffer of triangles, vectorised over the pixels of all triangles at once.

    A pixel belongs to a triangle when its centre is inside or on the boundary; of several,
    the nearest wins (the lowest triangle id on equal depth).

    Args:
        screen: ``(n, 3)``: pixel x, pixel y, depth (mm) of every vertex.
        tri: ``(t, 3) int`` vertex ids, the sides opposite corners 0 and 1 outlined
            (``_triangles``).
        width, height: image size, px.

    Returns:
        ``depth`` ``(h*w,) float`` (``inf`` where empty), ``winner`` ``(h*w,) int`` triangle
        id (-1 where empty) and ``edge_dist`` ``(h*w,) float``: px from the pixel centre to
        the nearest outlined side of the visible triangle.
    """
    depth = np.full(width * height, np.inf)
    winner = np.full(width * height, -1)
    edge_dist = np.full(width * height, np.inf)
    coef, ok = _edge_functions(screen, tri)
    xy = np.where(ok[:, None, None], screen[tri][:, :, :2], 0.0)
    run_tri, run_row, run_col, run_len = _row_spans(coef, xy, ok, width, height)
    by_row = np.ascontiguousarray(coef.transpose(1, 2, 0))  # (4, 3, t): gathers stay compact
    bounds = np.concatenate([[0], np.cumsum(run_len)])
    start = 0
    while start < len(run_len):
        stop = int(np.searchsorted(bounds, bounds[start] + _CHUNK, side="right")) - 1
        stop = max(stop, start + 1)
        n = run_len[start:stop]
        run = np.repeat(np.arange(start, stop), n)
        t = run_tri[run]
        px = run_col[run] + np.arange(int(n.sum())) - (bounds[run] - bounds[start])
        py = run_row[run]
        cx, cy = px + 0.5, py + 0.5
        val = [by_row[i, 0][t] * cx + by_row[i, 1][t] * cy + by_row[i, 2][t] for i in range(3)]
        inside = np.flatnonzero((val[0] >= -1e-9) & (val[1] >= -1e-9) & (val[2] >= -1e-9))
        t, cx, cy = t[inside], cx[inside], cy[inside]
        pix = py[inside] * width + px[inside]
        zc = by_row[3, 0][t] * cx + by_row[3, 1][t] * cy + by_row[3, 2][t]
        before = depth[pix]
        np.minimum.at(depth, pix, zc)
        best = (zc == depth[pix]) & (zc < before)  # nearest, and nearer than earlier chunks
        winner[pix[best]] = len(tri)
        np.minimum.at(winner, pix[best], t[best])  # of equal depths, the lowest id
        best &= t == winner[pix]
        edge_dist[pix[best]] = np.minimum(val[0][inside[best]], val[1][inside[best]])
        start = stop
    return depth, winner, edge_dist


def _disk_pixels(
    samples: np.ndarray, radius: float, width: int, height: int
) -> tuple[np.ndarray, np.ndarray]:
    """Rows and columns of the pixels whose centres are within ``radius`` of the samples."""
    r = int(np.ceil(radius))
    dy, dx = np.mgrid[-r : r + 1, -r : r + 1]
    offsets = np.column_stack([dx.ravel(), dy.ravel()]) + 0.5
    cx = np.floor(samples[:, 0])[:, None] + offsets[None, :, 0]
    cy = np.floor(samples[:, 1])[:, None] + offsets[None, :, 1]
    near = (cx - samples[:, :1]) ** 2 + (cy - samples[:, 1:2]) ** 2 <= radius**2
    qx = np.floor(cx[near]).astype(np.int64)
    qy = np.floor(cy[near]).astype(np.int64)
    keep = (qx >= 0) & (qx < width) & (qy >= 0) & (qy < height)
    return qy[keep], qx[keep]


def _draw_curve(
    image: np.ndarray,
    depth: np.ndarray,
    screen: np.ndarray,
    radius: float,
    bias: float,
) -> None:
    """Draw a polyline onto ``image`` ``(h, w, 3)``: solid where it is in front of the
    surface, thinner and faint where the surface hides it.

    Args:
        image: the picture, changed in place.
        depth: ``(h*w,)`` z-buffer of the surface.
        screen: ``(k, 3)``: pixel x, pixel y, depth of the polyline points.
        radius: half the line width, px.
        bias: depth allowance, mm, so that a curve lying on the surface is not hidden by it.
    """
    height, width = image.shape[:2]
    screen = screen[np.isfinite(screen).all(axis=1)]
    if len(screen) == 0:
        return
    if len(screen) == 1:
        samples = screen
    else:
        a, b = screen[:-1], screen[1:]
        n = np.ceil(np.linalg.norm(b[:, :2] - a[:, :2], axis=1) / 0.5).astype(np.int64) + 1
        seg = np.repeat(np.arange(len(a)), n)
        u = (np.arange(int(n.sum())) - np.repeat(np.cumsum(n) - n, n)) / np.repeat(n, n)
        samples = a[seg] + u[:, None] * (b[seg] - a[seg])
        samples = np.concatenate([samples, screen[-1:]])
    sx = np.floor(samples[:, 0]).astype(np.int64)
    sy = np.floor(samples[:, 1]).astype(np.int64)
    on = (sx >= 0) & (sx < width) & (sy >= 0) & (sy < height)
    visible = ~on
    visible[on] = samples[on, 2] <= depth[sy[on] * width + sx[on]] + bias
    red = np.array(CURVE_COLOR, dtype=float)
    qy, qx = _disk_pixels(samples[~visible], 0.7 * radius, width, height)
    faint = (1 - _HIDDEN_CURVE) * image[qy, qx] + _HIDDEN_CURVE * red
    image[qy, qx] = np.round(faint).astype(np.uint8)
    qy, qx = _disk_pixels(samples[visible], radius, width, height)
    image[qy, qx] = CURVE_COLOR


def render_state(
    vertices: np.ndarray,
    faces: np.ndarray,
    *,
    size: tuple[int, int],
    view: View,
    face_colors: np.ndarray,
    curve: np.ndarray | None = None,
    supersample: int = 2,
    line_px: float = 0.5,
    curve_px: float = 2.5,
) -> np.ndarray:
    """Draw one state of a quad mesh.

    Each quad is split into two triangles and z-buffered in the orthographic ``view``. A
    face is shaded flat with ``AMBIENT + (1 - AMBIENT) |n . LIGHT|``, so both sides are lit;
    its front (the side its counter-clockwise normal points to) has ``face_colors``, its back
    ``back_tint(face_colors)``. Pixels within ``line_px`` of a quad side (inside the quad)
    are drawn darker, so every panel is outlined. The curve, if given, is drawn on top in
    ``CURVE_COLOR`` (solid where it is in front of the surface, thin and faint behind it).

    Args:
        vertices: ``(n, 3) float, mm``: vertex positions.
        faces: ``(f, 4) int``: vertex ids of each quad.
        size: ``(width, height)`` of the image, px.
        view: the camera; its scale is in pixels of this image.
        face_colors: ``(f, 3)`` RGB 0..255: front colour of each face.
        curve: ``(k, 3) float, mm``: a polyline to draw in red, or ``None``.
        supersample: render at this many times the resolution and average down (1: none).
        line_px: outline width inside each panel, px of the output image.
        curve_px: width of the curve, px of the output image.

    Returns:
        ``(height, width, 3) uint8`` RGB image.
    """
    width, height = int(size[0]), int(size[1])
    ss = max(int(supersample), 1)
    big = (width * ss, height * ss)
    view_ss = View(view.rotation, view.center, view.scale * ss)
    vertices = np.asarray(vertices, dtype=float)
    faces = np.asarray(faces, dtype=int)
    screen = view_ss.project(vertices, big)
    tri, tri_face = _triangles(faces)
    depth, winner, edge_dist = _rasterize(screen, tri, big[0], big[1])

    normals = face_normals(vertices, faces) @ view.rotation.T if len(faces) else np.zeros((0, 3))
    normals = np.nan_to_num(normals)
    front = np.asarray(face_colors, dtype=float).reshape(-1, 3)
    facing = normals[:, 2] >= 0
    base = np.where(facing[:, None], front, back_tint(front))
    shade = AMBIENT + (1 - AMBIENT) * np.abs(normals @ LIGHT)
    face_rgb = base * shade[:, None]

    # Colour table: 0 background, then each face plain and outlined.
    lut = np.empty((1 + 2 * len(faces), 3))
    lut[0] = BACKGROUND
    lut[1::2] = face_rgb
    lut[2::2] = face_rgb * _EDGE_SHADE
    lut = np.clip(np.round(lut), 0, 255).astype(np.uint8)
    image = np.empty((big[0] * big[1], 3), dtype=np.uint8)
    image[:] = lut[0]
    hit = np.flatnonzero(winner >= 0)  # only these are looked up: most pixels are empty
    image[hit] = lut[1 + 2 * tri_face[winner[hit]] + (edge_dist[hit] <= line_px * ss)]
    image = image.reshape(big[1], big[0], 3)

    if curve is not None:
        curve_screen = view_ss.project(np.asarray(curve, dtype=float).reshape(-1, 3), big)
        bias = 3.0 / view.scale
        _draw_curve(image, depth, curve_screen, curve_px * ss / 2, bias)

    return _downsample(image, ss) if ss > 1 else image


def _downsample(image: np.ndarray, ss: int) -> np.ndarray:
    """Mean of each ``ss x ss`` block of ``(h ss, w ss, 3) uint8``, rounded half up.

    Sums the ``ss**2`` strided sub-images (a reduction over the two block axes at once is
    about ten times slower).
    """
    blocks = image.reshape(image.shape[0] // ss, ss, image.shape[1] // ss, ss, 3)
    acc = np.zeros(blocks[:, 0, :, 0].shape, dtype=np.uint16 if ss <= 16 else np.uint32)
    for i in range(ss):
        for j in range(ss):
            acc += blocks[:, i, :, j]
    acc += ss * ss // 2
    acc //= ss * ss
    return acc.astype(np.uint8)


def _vertex_faces(faces: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Faces around each vertex: ``(4f,)`` face ids grouped by vertex, ascending within a
    vertex, with each vertex's ``start`` and ``count`` ``(n,)`` in that array."""
    flat = faces.ravel()
    order = np.argsort(flat, kind="stable")  # by vertex, then by face id
    count = np.bincount(flat, minlength=n)
    start = np.concatenate([[0], np.cumsum(count)[:-1]])
    return order // faces.shape[1], start, count


def _nearest_vertex(design: np.ndarray, candidates: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Id ``(k,)`` of the nearest of the ``candidates`` vertices to each point; of
    coincident vertices (glued sheets), the lowest id."""
    pts = design[candidates]
    _, first, inverse = np.unique(pts, axis=0, return_index=True, return_inverse=True)
    _, hit = cKDTree(pts).query(points)
    return candidates[first[inverse.ravel()[hit]]]


def carrier_faces(design: np.ndarray, faces: np.ndarray, points: np.ndarray) -> np.ndarray:
    """The face each point moves with, ``(k,) int``.

    Of the faces around the point's nearest vertex, the one whose centroid is nearest (the
    lowest id on a tie), so a point on a crease goes with a face of that crease.

    Args:
        design: ``(n, 3) float, mm``: vertex positions the points are given with.
        faces: ``(f, 4) int``, at least one.
        points: ``(k, 3) float, mm``.
    """
    faces = np.asarray(faces, dtype=int)
    around, start, count = _vertex_faces(faces, len(design))
    nearest = _nearest_vertex(design, np.flatnonzero(count), points)
    slot = np.arange(count.max())
    valid = slot < count[nearest][:, None]  # (k, most faces at a vertex)
    cand = around[np.where(valid, start[nearest][:, None] + slot, 0)]
    centroid = design[faces].mean(axis=1)
    d = np.linalg.norm(points[:, None] - centroid[cand], axis=-1)
    pick = np.argmin(np.where(valid, d, np.inf), axis=1)  # the first: the lowest face id
    return cand[np.arange(len(points)), pick]


def carry_curve(
    design: np.ndarray, faces: np.ndarray, states: np.ndarray, curve: np.ndarray
) -> np.ndarray:
    """A curve carried along by the fold: ``(s, k, 3) float, mm``.

    Each point moves rigidly with its carrier face (``carrier_faces``), by that face's
    least-squares rigid motion (Kabsch) from ``design`` to each state; so a curve that runs
    along a crease stays on that crease in every state and coincides with the input in the
    designed state (exactly, in a state equal to ``design``). Time and memory grow as
    ``k log n + s (k + faces used)``.

    Args:
        design: ``(n, 3) float, mm``: vertex positions the curve is given with.
        faces: ``(f, 4) int``.
        states: ``(s, n, 3) float, mm``: vertex positions of each state.
        curve: ``(k, 3) float, mm``.
    """
    curve = np.asarray(curve, dtype=float).reshape(-1, 3)
    design = np.asarray(design, dtype=float)
    faces = np.asarray(faces, dtype=int).reshape(-1, 4)
    states = np.asarray(states, dtype=float)
    if len(faces) == 0 or len(curve) == 0:
        return np.broadcast_to(curve, (len(states), *curve.shape)).copy()
    carrier = carrier_faces(design, faces, curve)
    used, which = np.unique(carrier, return_inverse=True)
    src = design[faces[used]]  # (u, 4, 3)
    dst = states[:, faces[used]]  # (s, u, 4, 3)
    cs = src.mean(axis=1)
    cd = dst.mean(axis=2)
    cov = np.einsum("uki,sukj->suij", src - cs[:, None], dst - cd[:, :, None])
    u_, _, vt = np.linalg.svd(cov)
    det = np.linalg.det(np.swapaxes(vt, -1, -2) @ np.swapaxes(u_, -1, -2))
    fix = np.ones(u_.shape[:-1])
    fix[..., -1] = np.sign(det)
    rot = np.swapaxes(vt, -1, -2) @ (fix[..., :, None] * np.swapaxes(u_, -1, -2))
    rel = curve - cs[which]  # (k, 3)
    out = np.einsum("skij,kj->ski", rot[:, which], rel) + cd[:, which]
    # a state that is the design itself gives the curve as given, not a round-off copy
    out[(states == design).all(axis=(1, 2))] = curve
    return out


def curve_in_states(cp: CreasePattern, motion: Motion, curve: np.ndarray) -> np.ndarray:
    """The curve carried along by the fold: ``(s, k, 3) float, mm``.

    ``curve`` is given in the frame of the designed state (``cp.vertices_3d``); each point
    moves rigidly with a face next to it (``carry_curve``).
    """
    return carry_curve(cp.vertices_3d, cp.faces, motion.vertices, curve)


@cache
def _font() -> ImageFont.ImageFont:
    """Pillow's default bitmap font, loaded once (each load decodes its image)."""
    loader = getattr(ImageFont, "load_default_imagefont", None)
    return loader() if loader is not None else ImageFont.load_default()


def _label(draw: ImageDraw.ImageDraw, text: str, box: tuple[int, int, int, int]) -> None:
    """Centre ``text`` in ``box`` ``(x0, y0, x1, y1)`` with the default bitmap font."""
    font = _font()
    left, top, right, bottom = draw.textbbox((0, 0), text, font=font)
    x = box[0] + (box[2] - box[0] - (right - left)) // 2 - left
    y = box[1] + (box[3] - box[1] - (bottom - top)) // 2 - top
    draw.text((x, y), text, fill=_LABEL_INK, font=font)


def _fold_label(angle_rad: float) -> str:
    return f"fold {np.degrees(abs(angle_rad)):.1f}\N{DEGREE SIGN}"


def _setup(
    cp: CreasePattern,
    motion: Motion,
    curve: np.ndarray | None,
    carried: np.ndarray | None,
    size: tuple[int, int],
) -> tuple[View, np.ndarray, np.ndarray | None]:
    states = np.asarray(motion.vertices, dtype=float)
    if carried is None and curve is not None:
        carried = curve_in_states(cp, motion, curve)
    view = fit_view(states, cp.faces, size, reference=cp.vertices_3d, extra=carried)
    return view, sheet_colors(cp.face_sheet), carried


def _strip_states(angles: np.ndarray, frames: int, design: float | None) -> np.ndarray:
    """Indices of ``frames`` states spread evenly over the motion, one of them the state
    nearest the designed fold angle ``design`` (rad), sorted and without repeats."""
    n = len(angles)
    picks = np.round(np.linspace(0, n - 1, min(frames, n))).astype(int)
    if design is not None and n > 2:
        closest = int(np.argmin(np.abs(np.abs(angles) - abs(design))))
        if closest not in picks:
            inner = np.arange(1, len(picks) - 1)  # keep the first and last state
            if len(inner):
                swap = inner[np.argmin(np.abs(picks[inner] - closest))]
                picks[swap] = closest
    return np.unique(picks)


def motion_strip_png(
    cp: CreasePattern,
    motion: Motion,
    path: Path,
    *,
    curve: np.ndarray | None = None,
    carried: np.ndarray | None = None,
    frames: int = 6,
    tile: tuple[int, int] = (320, 300),
) -> None:
    """Write states of the motion side by side in one PNG, each labelled with its fold angle.

    The states are spread evenly over the motion from its first (flattest) to its last, with
    the one nearest the designed fold angle in place of the pick nearest to it; all are drawn
    with one camera (``fit_view``), so they are comparable. The label under each is the
    driver crease's fold angle, degrees.

    Args:
        cp: the crease pattern (faces and sheet colours).
        motion: its states.
        path: PNG file to write.
        curve: ``(k, 3) float, mm``: the input curve in the designed state's frame; drawn
            in red, carried along by the fold (``curve_in_states``).
        carried: ``(s, k, 3) float, mm``: the curve already carried into every state
            (``curve_in_states``), to compute it once for several pictures; used instead of
            ``curve``.
        frames: number of states shown, 5 to 8 (fewer if the motion has fewer states).
        tile: ``(width, height)`` of each state's picture, px, without its label.

    Raises:
        ValueError: ``frames`` outside 5..8.
    """
    if not 5 <= frames <= 8:
        raise ValueError(f"frames must be 5 to 8, not {frames}")
    view, colors, carried = _setup(cp, motion, curve, carried, tile)
    design = float(cp.fold_angle[cp.driver_edge]) if len(cp.fold_angle) else None
    picks = _strip_states(np.asarray(motion.driver_angle, dtype=float), frames, design)
    tw, th = tile
    label_h = 20
    sheet = Image.new("RGB", (tw * len(picks), th + label_h), BACKGROUND)
    draw = ImageDraw.Draw(sheet)
    for i, s in enumerate(picks):
        img = render_state(
            motion.vertices[s],
            cp.faces,
            size=tile,
            view=view,
            face_colors=colors,
            curve=None if carried is None else carried[s],
        )
        sheet.paste(Image.fromarray(img), (i * tw, 0))
        _label(draw, _fold_label(motion.driver_angle[s]), (i * tw, th, (i + 1) * tw, th + label_h))
        if i:
            draw.line([(i * tw, 8), (i * tw, th + label_h - 8)], fill=(215, 215, 210))
    sheet.save(Path(path), format="PNG", optimize=False, compress_level=9)


def _shared_palette(frames: list[np.ndarray]) -> Image.Image:
    """One 255-colour palette for all frames (median cut over a sample of their pixels)."""
    sample = np.concatenate(
        [f[::2, ::2].reshape(-1, 3) for f in frames[:: max(len(frames) // 12, 1)]]
    )
    side = int(np.ceil(np.sqrt(len(sample))))
    pad = np.empty((side * side, 3), dtype=np.uint8)
    pad[:] = BACKGROUND
    pad[: len(sample)] = sample
    mosaic = Image.fromarray(pad.reshape(side, side, 3))
    return mosaic.quantize(colors=255, method=Image.Quantize.MEDIANCUT, dither=Image.Dither.NONE)


def motion_gif(
    cp: CreasePattern,
    motion: Motion,
    path: Path,
    *,
    curve: np.ndarray | None = None,
    carried: np.ndarray | None = None,
    size: tuple[int, int] = (400, 400),
    frame_ms: int = 80,
    hold_ms: int = 600,
    supersample: int = 1,
) -> None:
    """Write the fold as a looping GIF: flat to folded and back.

    The frames are the motion's states ``0 .. s-1`` then ``s-2 .. 1`` (``2 s - 2`` frames
    for ``s >= 2``), all from one camera (``fit_view``), each labelled with the driver
    crease's fold angle; the first and last state are held for ``hold_ms``. All frames share
    one palette, so the file is deterministic and the colours do not flicker.

    Args:
        cp: the crease pattern.
        motion: its states, from flat to folded.
        path: GIF file to write.
        curve: ``(k, 3) float, mm``: the input curve in the designed state's frame, drawn
            in red and carried along by the fold.
        carried: ``(s, k, 3) float, mm``: the curve already carried into every state, used
            instead of ``curve`` (as for ``motion_strip_png``).
        size: ``(width, height)`` of the animation, px.
        frame_ms: duration of each frame, ms.
        hold_ms: duration of the first and the last state, ms.
        supersample: as for ``render_state``. 1 by default: the frames are reduced to one
            255-colour palette anyway, and the GIF draws ``2 s - 2`` states where the PNG
            draws 5 to 8, so it renders at its own resolution (a quarter of the pixels of
            the PNG's 2x).
    """
    width, height = size
    label_h = 18
    pic = (width, height - label_h)
    view, colors, carried = _setup(cp, motion, curve, carried, pic)
    n = len(motion.vertices)
    order = list(range(n)) + list(range(n - 2, 0, -1))
    rendered: dict[int, np.ndarray] = {}
    for s in range(n):
        img = Image.new("RGB", size, BACKGROUND)
        state = render_state(
            motion.vertices[s],
            cp.faces,
            size=pic,
            view=view,
            face_colors=colors,
            curve=None if carried is None else carried[s],
            supersample=supersample,
        )
        img.paste(Image.fromarray(state), (0, 0))
        _label(ImageDraw.Draw(img), _fold_label(motion.driver_angle[s]), (0, pic[1], width, height))
        rendered[s] = np.asarray(img)
    palette = _shared_palette([rendered[s] for s in range(n)])
    images = [
        Image.fromarray(rendered[s]).quantize(palette=palette, dither=Image.Dither.NONE)
        for s in order
    ]
    durations = [hold_ms if s in (0, n - 1) else frame_ms for s in order]
    images[0].save(
        Path(path),
        format="GIF",
        save_all=True,
        append_images=images[1:],
        duration=durations,
        loop=0,
        optimize=False,
        disposal=1,
    )
