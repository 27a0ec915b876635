"""A software renderer of quad meshes: z-buffer, flat Lambert shading, outlines and a curve.

A small numpy z-buffer rasterizer draws the exact quads (two triangles each) in an
orthographic :class:`~fabgen.export.camera.View` with flat Lambert shading, a darker outline
on every panel and the input curve as a red polyline (solid in front of the surface, faint
behind it). Everything is vectorised over pixels and deterministic: the same input gives the
same pixels.
"""

from __future__ import annotations

import numpy as np

from fabgen.export.camera import View
from fabgen.geometry.mesh import face_normals
from fabgen.palette import BACKGROUND, CURVE_COLOR, back_tint

__all__ = ["AMBIENT", "LIGHT", "render_state"]

#: Unit direction towards the light in camera coordinates (x right, y up, z to the viewer).
LIGHT: np.ndarray = np.array([-0.35, 0.55, 0.76]) / np.linalg.norm([-0.35, 0.55, 0.76])
#: Share of a colour that is lit regardless of the light direction.
AMBIENT = 0.45

_EDGE_SHADE = 0.6  # outline pixels: the panel colour times this
_HIDDEN_CURVE = 0.6  # opacity of the parts of the curve behind the surface
_CHUNK = 1 << 18  # candidate pixel-triangle pairs handled at once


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
    px, py = np.ascontiguousarray(xy[:, :, 0].T), np.ascontiguousarray(xy[:, :, 1].T)  # (3, t)
    heights = np.empty((len(tri), 3))
    for i in range(3):
        j, k = (i + 1) % 3, (i + 2) % 3
        dx, dy = px[k] - px[j], py[k] - py[j]
        length = np.maximum(np.hypot(dx, dy), 1e-300)  # the side opposite corner i
        sign = np.sign(area2) / length
        coef[:, i, 0] = -dy * sign
        coef[:, i, 1] = dx * sign
        coef[:, i, 2] = (dy * px[j] - dx * py[j]) * sign
        heights[:, i] = np.abs(area2) / length  # corner i's height over that side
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
    # only offsets that some sample in its pixel reaches (the pixel centre is dx + 0.5 - fx
    # away, fx in [0, 1)): the far corners of the square never pass the test below
    gx, gy = np.maximum(np.abs(dx) - 0.5, 0.0), np.maximum(np.abs(dy) - 0.5, 0.0)
    reach = (gx**2 + gy**2 <= radius**2).ravel()
    offsets = np.column_stack([dx.ravel(), dy.ravel()])[reach] + 0.5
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
