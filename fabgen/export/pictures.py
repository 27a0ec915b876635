"""Pictures of the fold without a browser: a strip of states (PNG) and an animation (GIF).

A small numpy z-buffer rasterizer draws the exact quads (two triangles each) in an
orthographic view with flat Lambert shading, a darker outline on every panel and the input
curve as a red polyline. One camera is fitted to the whole motion, so every frame has the
same direction, centre and scale. The output files are deterministic: the same input gives
byte-identical PNG and GIF files (Pillow writes no timestamps; the GIF uses one palette).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw, ImageFont

from fabgen.geometry.mesh import CreasePattern, Motion, face_normals

__all__ = [
    "AMBIENT",
    "BACKGROUND",
    "CURVE_COLOR",
    "LIGHT",
    "SHEET_PALETTE",
    "View",
    "back_tint",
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


def _rasterize(
    screen: np.ndarray, tri: np.ndarray, width: int, height: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Z-buffer of triangles, vectorised over the bounding-box pixels of all triangles.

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
    p = screen[tri]  # (t, 3 corners, 3)
    ok = np.isfinite(p).all(axis=(1, 2))
    p = np.where(ok[:, None, None], p, 0.0)
    xy, z = p[:, :, :2], p[:, :, 2]
    e1 = xy[:, 1] - xy[:, 0]
    e2 = xy[:, 2] - xy[:, 0]
    area2 = e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0]  # twice the signed area
    ok &= np.abs(area2) > 1e-9
    area2 = np.where(ok, area2, 1.0)
    # Signed distance (px, positive inside) to the side opposite corner i, as an affine
    # function a x + b y + c of the pixel centre; then depth from the barycentric weights.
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
    coef[:, 3] = np.einsum("ti,tik->tk", z / heights, coef[:, :3])
    x0 = np.clip(np.ceil(xy[:, :, 0].min(axis=1) - 0.5), 0, width).astype(np.int64)
    x1 = np.clip(np.floor(xy[:, :, 0].max(axis=1) - 0.5), -1, width - 1).astype(np.int64)
    y0 = np.clip(np.ceil(xy[:, :, 1].min(axis=1) - 0.5), 0, height).astype(np.int64)
    y1 = np.clip(np.floor(xy[:, :, 1].max(axis=1) - 0.5), -1, height - 1).astype(np.int64)
    nx = x1 - x0 + 1
    ny = y1 - y0 + 1
    ok &= (nx > 0) & (ny > 0)
    ids = np.flatnonzero(ok)
    if len(ids) == 0:
        return depth, winner, edge_dist
    count = nx[ids] * ny[ids]
    bounds = np.concatenate([[0], np.cumsum(count)])
    start = 0
    while start < len(ids):
        stop = int(np.searchsorted(bounds, bounds[start] + _CHUNK, side="right")) - 1
        stop = max(stop, start + 1)
        n_cand = count[start:stop]
        t = np.repeat(ids[start:stop], n_cand)
        local = np.arange(int(n_cand.sum())) - np.repeat(bounds[start:stop] - bounds[start], n_cand)
        row, col = np.divmod(local, nx[t])
        px = x0[t] + col
        py = y0[t] + row
        k = coef[t]  # (m, 4, 3)
        val = k[:, :, 0] * (px + 0.5)[:, None] + k[:, :, 1] * (py + 0.5)[:, None] + k[:, :, 2]
        inside = (val[:, :3] >= -1e-9).all(axis=1)
        t, val = t[inside], val[inside]
        pix = (py * width + px)[inside]
        zc = val[:, 3]
        order = np.lexsort((zc, pix))  # stable: equal depths keep the lower triangle id
        pix_s = pix[order]
        first = np.ones(len(order), dtype=bool)
        first[1:] = pix_s[1:] != pix_s[:-1]
        best = order[first]
        best = best[zc[best] < depth[pix[best]]]
        depth[pix[best]] = zc[best]
        winner[pix[best]] = t[best]
        edge_dist[pix[best]] = np.minimum(val[best, 0], val[best, 1])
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
    hit = winner >= 0
    index = np.zeros(big[0] * big[1], dtype=np.int64)
    index[hit] = 1 + 2 * tri_face[winner[hit]] + (edge_dist[hit] <= line_px * ss)
    image = lut[index].reshape(big[1], big[0], 3)

    if curve is not None:
        curve_screen = view_ss.project(np.asarray(curve, dtype=float).reshape(-1, 3), big)
        bias = 3.0 / view.scale
        _draw_curve(image, depth, curve_screen, curve_px * ss / 2, bias)

    if ss > 1:
        acc = image.reshape(height, ss, width, ss, 3).sum(axis=(1, 3), dtype=np.uint32)
        image = ((acc + ss * ss // 2) // (ss * ss)).astype(np.uint8)
    return image


def curve_in_states(cp: CreasePattern, motion: Motion, curve: np.ndarray) -> np.ndarray:
    """The curve carried along by the fold: ``(s, k, 3) float, mm``.

    ``curve`` is given in the frame of the designed state (``cp.vertices_3d``). Each point
    moves rigidly with a face next to it (the nearest face among those around its nearest
    vertex), so a curve that runs along a crease stays on that crease in every state and
    coincides with the input in the designed state.
    """
    curve = np.asarray(curve, dtype=float).reshape(-1, 3)
    design = np.asarray(cp.vertices_3d, dtype=float)
    faces = np.asarray(cp.faces, dtype=int)
    nearest = np.argmin(np.linalg.norm(curve[:, None] - design[None], axis=-1), axis=1)
    centroid = design[faces].mean(axis=1)
    around = (faces[None, :, :] == nearest[:, None, None]).any(axis=-1)  # (k, f)
    d = np.linalg.norm(curve[:, None] - centroid[None], axis=-1)
    d = np.where(around, d, np.inf)
    carrier = np.argmin(d, axis=1)
    used, which = np.unique(carrier, return_inverse=True)
    src = design[faces[used]]  # (u, 4, 3)
    dst = motion.vertices[:, faces[used]]  # (s, u, 4, 3)
    cs = src.mean(axis=1)
    cd = dst.mean(axis=2)
    cov = np.einsum("uki,sukj->suij", src - cs[:, None], dst - cd[:, :, None])
    u_, _, vt = np.linalg.svd(cov)
    det = np.linalg.det(np.swapaxes(vt, -1, -2) @ np.swapaxes(u_, -1, -2))
    fix = np.ones(u_.shape[:-1])
    fix[..., -1] = np.sign(det)
    rot = np.swapaxes(vt, -1, -2) @ (fix[..., :, None] * np.swapaxes(u_, -1, -2))
    rel = curve - cs[which]  # (k, 3)
    return np.einsum("skij,kj->ski", rot[:, which], rel) + cd[:, which]


def _font() -> ImageFont.ImageFont:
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
    cp: CreasePattern, motion: Motion, curve: np.ndarray | None, size: tuple[int, int]
) -> tuple[View, np.ndarray, np.ndarray | None]:
    states = np.asarray(motion.vertices, dtype=float)
    carried = None if curve is None else curve_in_states(cp, motion, curve)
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
        frames: number of states shown, 5 to 8 (fewer if the motion has fewer states).
        tile: ``(width, height)`` of each state's picture, px, without its label.

    Raises:
        ValueError: ``frames`` outside 5..8.
    """
    if not 5 <= frames <= 8:
        raise ValueError(f"frames must be 5 to 8, not {frames}")
    view, colors, carried = _setup(cp, motion, curve, tile)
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
    size: tuple[int, int] = (400, 400),
    frame_ms: int = 80,
    hold_ms: int = 600,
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
        size: ``(width, height)`` of the animation, px.
        frame_ms: duration of each frame, ms.
        hold_ms: duration of the first and the last state, ms.
    """
    width, height = size
    label_h = 18
    pic = (width, height - label_h)
    view, colors, carried = _setup(cp, motion, curve, pic)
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
