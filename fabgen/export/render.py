"""A software renderer of quad meshes: z-buffer, flat Lambert shading, outlines and a curve.

The exact quads (two triangles each) are z-buffered (:mod:`fabgen.export.raster`) in an
orthographic :class:`~fabgen.export.camera.View` with flat Lambert shading, a darker outline
on every panel and the input curve as a red polyline (solid in front of the surface, faint
behind it). All states of a picture are drawn together, in groups of about a million
pixels: one pass of numpy operations per group, vectorised over pixels, triangles and
states, and each image as if drawn alone; the groups are shared out among
:func:`~fabgen.fabrication.threads.sweep_threads` threads (numpy releases the interpreter
lock). Deterministic: the same input gives the same pixels in any number of threads.
"""

from __future__ import annotations

from threading import Event

import numpy as np

from fabgen.export.camera import View
from fabgen.export.raster import clear, rasterize
from fabgen.export.shading import AMBIENT, LIGHT, face_lut
from fabgen.fabrication.threads import run_parts, sweep_threads
from fabgen.palette import BACKGROUND, CURVE_COLOR

__all__ = [
    "AMBIENT",
    "LIGHT",
    "drawn_pixels",
    "face_lut",
    "fill_rgb",
    "render_state",
    "render_states",
]

_HIDDEN_CURVE = 0.6  # opacity of the parts of the curve behind the surface
_GROUP_PIXELS = 1 << 20  # pixels (of all states) rasterised at once: the buffers' memory
_THREADED_TRIANGLES = 1 << 16  # triangles (of all states) in a group worth a thread of its own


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


def _rgb(colors: np.ndarray) -> np.ndarray:
    """``(..., 3) uint8`` (C-contiguous) seen as ``(...)`` 3-byte items: a pixel is copied
    as one item, two to three times faster than as a row of three bytes."""
    return colors.view(np.dtype((np.void, 3))).reshape(colors.shape[:-1])


_PIXEL = np.dtype("<u4")  # a pixel of the canvas: r, g, b, 0 in its four bytes


def _pack(colors: np.ndarray) -> np.ndarray:
    """``(..., 3) uint8`` colours as canvas pixels ``(...)`` (:data:`_PIXEL`): a gather or
    scatter of 4-byte items is several times faster than of 3-byte ones."""
    colors = np.asarray(colors, dtype=np.uint8)
    wide = np.zeros((*colors.shape[:-1], 4), dtype=np.uint8)
    wide[..., :3] = colors
    return wide.view(_PIXEL)[..., 0]


def _unpack(pixels: np.ndarray) -> np.ndarray:
    """Canvas pixels ``(k,)`` as ``(k, 3) uint8`` colours (a view of a copy's bytes)."""
    return np.ascontiguousarray(pixels, dtype=_PIXEL).view(np.uint8).reshape(-1, 4)[:, :3]


def fill_rgb(image: np.ndarray, color: np.ndarray | tuple[int, int, int]) -> None:
    """Set every pixel of ``image`` ``(..., 3) uint8`` (C-contiguous) to ``color``, channel
    by channel (several times faster than broadcasting a 3-byte row)."""
    flat = image.reshape(-1)
    for c in range(3):
        flat[c::3] = color[c]


def _disk_pixels(
    samples: np.ndarray, frame: np.ndarray, radius: float, width: int, height: int
) -> np.ndarray:
    """Indices (in the frame-major images ``(s*h*w,)``) of the pixels whose centres are
    within ``radius`` of the samples ``(m, 2+)`` of frames ``frame`` ``(m,)``."""
    r = int(np.ceil(radius))
    dy, dx = np.mgrid[-r : r + 1, -r : r + 1]
    # only offsets that some sample in its pixel reaches (the pixel centre is dx + 0.5 - fx
    # away, fx in [0, 1)): the far corners of the square never pass the test below
    gx, gy = np.maximum(np.abs(dx) - 0.5, 0.0), np.maximum(np.abs(dy) - 0.5, 0.0)
    reach = (gx**2 + gy**2 <= radius**2).ravel()
    dx, dy = dx.ravel()[reach], dy.ravel()[reach]
    # each sample's pixel and its place in it: the test and the indices per (sample,
    # offset) pair are then one subtraction, two squares and one sum each
    px, py = np.floor(samples[:, 0]), np.floor(samples[:, 1])
    fx, fy = samples[:, 0] - px, samples[:, 1] - py
    near = (dx + 0.5 - fx[:, None]) ** 2 + (dy + 0.5 - fy[:, None]) ** 2 <= radius**2
    px, py = px.astype(np.int64), py.astype(np.int64)
    base = (frame * height + py) * width + px
    # samples whose disk may leave the image: their pixels are kept within it
    edge = (px < r) | (px >= width - r) | (py < r) | (py >= height - r)
    if not edge.any():
        return (base[:, None] + (dy * width + dx))[near]
    inner = (base[~edge, None] + (dy * width + dx))[near[~edge]]
    qx, qy = px[edge, None] + dx, py[edge, None] + dy
    keep = near[edge] & (qx >= 0) & (qx < width) & (qy >= 0) & (qy < height)
    outer = (frame[edge, None] * height + qy) * width + qx
    return np.concatenate([inner, outer[keep]])


def _curve_samples(screen: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Points along each frame's polyline at most half a pixel apart, and their frames.

    Of the polyline's finite points ``screen`` ``(s, k, 3)`` (pixel x, y, depth), those
    less than half a pixel along the line from the one before are left out (the first point
    in each half pixel of its length is kept, and the last point): a curve given more
    finely than the pixels is drawn from as many samples as its length needs, not from
    every point. Each segment between kept points gets ``ceil(length / 0.5) + 1`` evenly
    spaced samples from its start, and the last point one more.

    Returns:
        ``samples`` ``(m, 3)`` and ``frame`` ``(m,) int``.
    """
    frames, k = screen.shape[:2]
    pts, fid = screen.reshape(-1, 3), np.repeat(np.arange(frames), k)
    if not np.isfinite(pts.sum()):  # one pass; a NaN or inf anywhere makes it NaN
        finite = np.isfinite(pts).all(axis=1)
        pts, fid = pts[finite], fid[finite]
    if len(pts) == 0:
        return pts, fid
    same = fid[1:] == fid[:-1]  # consecutive points of one frame: a segment
    dx, dy = pts[1:, 0] - pts[:-1, 0], pts[1:, 1] - pts[:-1, 1]
    step = np.where(same, np.sqrt(dx * dx + dy * dy), 0.0)
    along = np.concatenate([[0.0], np.cumsum(step)])
    start = np.concatenate([[True], ~same])
    last = np.concatenate([~same, [True]])
    along -= np.maximum.accumulate(np.where(start, along, 0.0))  # from each frame's start
    half = np.floor(along / 0.5)
    keep = start | last
    keep[1:] |= half[1:] != half[:-1]
    pts, fid, last = pts[keep], fid[keep], last[keep]
    a, b = pts[:-1][~last[:-1]], pts[1:][~last[:-1]]
    n = np.ceil(np.linalg.norm(b[:, :2] - a[:, :2], axis=1) / 0.5).astype(np.int64) + 1
    seg = np.repeat(np.arange(len(a)), n)
    u = (np.arange(int(n.sum())) - np.repeat(np.cumsum(n) - n, n)) / np.repeat(n, n)
    samples = a[seg] + u[:, None] * (b[seg] - a[seg])
    frame = fid[:-1][~last[:-1]][seg]
    return np.concatenate([samples, pts[last]]), np.concatenate([frame, fid[last]])


def _draw_curves(
    image: np.ndarray,
    depth: np.ndarray,
    screen: np.ndarray,
    size: tuple[int, int],
    radius: float,
    bias: float,
) -> tuple[np.ndarray, np.ndarray]:
    """Draw each frame's polyline onto its image: solid where it is in front of the
    surface, thinner and faint where the surface hides it; the indices of the pixels
    drawn faint and solid are returned.

    Args:
        image: ``(s*h*w,)`` pixels (:func:`_pack`): the frames' pictures, frame-major,
            changed in place.
        depth: ``(s*h*w,)``: their z-buffers.
        screen: ``(s, k, 3)``: pixel x, pixel y, depth of each frame's polyline points.
        size: ``(width, height)`` of a frame, px.
        radius: half the line width, px.
        bias: depth allowance, mm, so that a curve lying on the surface is not hidden by it.
    """
    width, height = size
    samples, frame = _curve_samples(screen)
    sx = np.floor(samples[:, 0]).astype(np.int64)
    sy = np.floor(samples[:, 1]).astype(np.int64)
    on = (sx >= 0) & (sx < width) & (sy >= 0) & (sy < height)
    visible = ~on
    at = (frame[on] * height + sy[on]) * width + sx[on]
    visible[on] = samples[on, 2] <= depth[at] + bias
    red = np.array(CURVE_COLOR, dtype=float)
    hidden = ~visible
    q = _disk_pixels(samples[hidden], frame[hidden], 0.7 * radius, width, height)
    under = _unpack(image[q])
    image[q] = _pack(np.round((1 - _HIDDEN_CURVE) * under + _HIDDEN_CURVE * red).astype(np.uint8))
    solid = _disk_pixels(samples[visible], frame[visible], radius, width, height)
    image[solid] = _pack(CURVE_COLOR)
    return q, solid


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
    """Draw one state of a quad mesh (:func:`render_states` of one state).

    Args:
        vertices: ``(n, 3) float, mm``: vertex positions.
        faces, size, view, face_colors, supersample, line_px, curve_px: as for
            :func:`render_states`.
        curve: ``(k, 3) float, mm``: a polyline to draw in red, or ``None``.

    Returns:
        ``(height, width, 3) uint8`` RGB image.
    """
    curves = None if curve is None else np.asarray(curve, dtype=float)[None]
    return render_states(
        np.asarray(vertices, dtype=float)[None],
        faces,
        size=size,
        view=view,
        face_colors=face_colors,
        curves=curves,
        supersample=supersample,
        line_px=line_px,
        curve_px=curve_px,
    )[0]


def render_states(
    states: np.ndarray,
    faces: np.ndarray,
    *,
    size: tuple[int, int],
    view: View,
    face_colors: np.ndarray,
    curves: np.ndarray | None = None,
    supersample: int = 2,
    line_px: float = 0.5,
    curve_px: float = 2.5,
    out: np.ndarray | None = None,
    lut: np.ndarray | None = None,
) -> np.ndarray:
    """Draw states of a quad mesh, one image each, all with one camera.

    Each quad is split into two triangles and z-buffered in the orthographic ``view``. A
    face is shaded flat with ``AMBIENT + (1 - AMBIENT) |n . LIGHT|``, so both sides are lit;
    its front (the side its counter-clockwise normal points to) has ``face_colors``, its back
    ``back_tint(face_colors)``. Pixels within ``line_px`` of a quad side (inside the quad)
    are drawn darker, so every panel is outlined. The curve, if given, is drawn on top in
    ``CURVE_COLOR`` (solid where it is in front of the surface, thin and faint behind it).
    The states are rasterised in groups of about ``_GROUP_PIXELS`` pixels (one pass of
    numpy operations per group, not per state); each image is as if drawn alone: the
    background with the pixels of :func:`drawn_pixels`.

    Args:
        states: ``(s, n, 3) float, mm``: vertex positions of each state.
        faces: ``(f, 4) int``: vertex ids of each quad.
        size: ``(width, height)`` of each image, px.
        view: the camera; its scale is in pixels of this image.
        face_colors: ``(f, 3)`` RGB 0..255: front colour of each face.
        curves: ``(s, k, 3) float, mm``: a polyline per state to draw in red, or ``None``.
        supersample: render at this many times the resolution and average down (1: none).
        line_px: outline width inside each panel, px of the output image.
        curve_px: width of the curve, px of the output image.
        out: ``(s, height, width, 3) uint8`` (a view will do) to draw into; new if None.
        lut: the states' :func:`face_lut` with ``view.rotation`` and ``face_colors``, if
            already made (for several pictures of one motion); made here if None.

    Returns:
        ``(s, height, width, 3) uint8`` RGB images (``out`` if given).
    """
    width, height = int(size[0]), int(size[1])
    pix, rgb = drawn_pixels(
        states,
        faces,
        size=size,
        view=view,
        face_colors=face_colors,
        curves=curves,
        supersample=supersample,
        line_px=line_px,
        curve_px=curve_px,
        lut=lut,
    )
    frames = len(np.reshape(states, (-1, *np.shape(states)[-2:])))
    if out is None:
        out = np.empty((frames, height, width, 3), dtype=np.uint8)
    if out.flags.c_contiguous:
        fill_rgb(out, BACKGROUND)
        _rgb(out).reshape(-1)[pix] = _rgb(rgb)
    else:
        out[...] = np.array(BACKGROUND, dtype=np.uint8)
        frame, rest = np.divmod(pix, width * height)
        out[frame, rest // width, rest % width] = rgb
    return out


def drawn_pixels(
    states: np.ndarray,
    faces: np.ndarray,
    *,
    size: tuple[int, int],
    view: View,
    face_colors: np.ndarray,
    curves: np.ndarray | None = None,
    supersample: int = 2,
    line_px: float = 0.5,
    curve_px: float = 2.5,
    lut: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """The pixels of :func:`render_states` that are not left as background, and their
    colours: most of a picture is background, and a writer that needs only the others
    (the GIF maps them to its palette) is spared a pass over every pixel.

    Args:
        states, faces, size, view, face_colors, curves, supersample, line_px, curve_px,
            lut: as for :func:`render_states`.

    Returns:
        ``pix`` ``(k,) int64``, each once: indices into the images ``(s*h*w,)`` one after
        the other (frame-major, row-major), in no set order; ``rgb`` ``(k, 3) uint8``:
        their colours. Every other pixel is ``BACKGROUND``.
    """
    width, height = int(size[0]), int(size[1])
    ss = max(int(supersample), 1)
    states = np.asarray(states, dtype=float).reshape(-1, *np.shape(states)[-2:])
    faces = np.asarray(faces, dtype=int).reshape(-1, 4)
    curves = None if curves is None else np.asarray(curves, dtype=float)
    # the groups are fixed by the image size alone (a frame's curve samples depend on the
    # frames drawn with it), then shared out among the threads: the same pixels in any
    # number of threads
    group = max(1, _GROUP_PIXELS // (width * height * ss * ss))
    starts = list(range(0, len(states), group))
    room = min(group, len(states)) * width * height * ss * ss

    def work(mine: list[int], stop: Event) -> list[tuple[np.ndarray, np.ndarray]]:
        # one z-buffer and canvas for all of this thread's groups, filled once: each group
        # clears only the pixels it drew
        buffers = np.full(room, np.inf), np.full(room, -1, dtype=np.int32)
        canvas = np.full(room, _pack(BACKGROUND), dtype=_PIXEL)
        stamp = np.empty(room, dtype=np.int32)  # for _once; never cleared
        outline = np.empty(6 * 2 * len(faces) * min(group, len(states)))  # rasterize's
        done = []
        for g in mine:
            if stop.is_set():
                break
            part = slice(g, g + group)
            p, c = _render_group(
                states[part],
                faces,
                (width, height),
                view,
                face_colors,
                None if curves is None else curves[part],
                ss,
                line_px,
                curve_px,
                (*buffers, canvas, stamp, outline),
                None if lut is None else lut[part],
            )
            done.append((p + g * width * height, c))
        return done

    # threads for groups of many triangles only: on small ones the interpreter's share of
    # the work, which one thread at a time does, outweighs the numpy operations
    many = len(faces) * 2 * min(group, len(states)) >= _THREADED_TRIANGLES
    threads = min(sweep_threads(), len(starts)) if many else 1
    # every threads-th group to each thread: near-even shares of groups of even size
    shares = run_parts(work, [starts[i::threads] for i in range(threads)])
    drawn = [shares[k % threads][k // threads] for k in range(len(starts))]
    pix = [np.empty(0, dtype=np.int64), *(p for p, _ in drawn)]
    rgb = [np.empty((0, 3), dtype=np.uint8), *(c for _, c in drawn)]
    return np.concatenate(pix), np.concatenate(rgb)


def _render_group(
    states: np.ndarray,
    faces: np.ndarray,
    size: tuple[int, int],
    view: View,
    face_colors: np.ndarray,
    curves: np.ndarray | None,
    ss: int,
    line_px: float,
    curve_px: float,
    buffers: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray],
    lut: np.ndarray | None,
) -> tuple[np.ndarray, np.ndarray]:
    """:func:`drawn_pixels` of a group of states (their :func:`face_lut`, or None to make
    it); ``buffers``: the depth and winner of
    :func:`~fabgen.export.raster.rasterize`, clean, a ``(>= s h w ss^2,)`` canvas of the
    background (pixels of :func:`_pack`), all left so, an int32 scratch array as large and
    the float scratch of :func:`~fabgen.export.raster.rasterize` (``>= 12 s f``)."""
    big = (size[0] * ss, size[1] * ss)
    view_ss = View(view.rotation, view.center, view.scale * ss)
    screen = view_ss.project(states, big)
    tri, tri_face = _triangles(faces)
    zbuf, stamp = buffers[:2], buffers[3]
    depth, winner, hit, edge_dist = rasterize(
        screen, tri, big[0], big[1], zbuf, clean=True, scratch=buffers[4]
    )
    if lut is None:
        lut = face_lut(states, faces, view.rotation, face_colors)
    image = buffers[2][: len(depth)]
    # only the hit pixels are looked up: most are empty
    frame, local = np.divmod(winner[hit], max(len(tri), 1))
    slot = 1 + 2 * tri_face[local] + (edge_dist <= line_px * ss)
    image[hit] = _pack(lut).reshape(-1)[frame * lut.shape[1] + slot]
    drawn = [hit]
    if curves is not None:
        curve_screen = view_ss.project(np.asarray(curves, dtype=float), big)
        radius, bias = curve_px * ss / 2, 3.0 / view.scale
        drawn += _draw_curves(image, depth, curve_screen, big, radius, bias)
    clear(zbuf, hit)
    drawn = _once(np.concatenate(drawn), stamp)  # the curve's disks overlap many times
    if ss == 1:
        pix, rgb = drawn, _unpack(image[drawn])
    else:
        pix, rgb = _downsample_at(image, drawn, big, ss, stamp)
    image[drawn] = _pack(BACKGROUND)  # the canvas back
    return pix, rgb


def _once(idx: np.ndarray, stamp: np.ndarray) -> np.ndarray:
    """The distinct values of ``idx`` ``(k,) int``, each once (the occurrence whose stamp
    stayed), without a sort; ``stamp``: int32 scratch longer than the largest value."""
    order = np.arange(len(idx), dtype=np.int32)
    stamp[idx] = order
    return idx[stamp[idx] == order]


def _downsample_at(
    image: np.ndarray, pix: np.ndarray, big: tuple[int, int], ss: int, stamp: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """The ``ss x ss`` blocks of the frame-major images ``image`` ``(s*H*W,)`` (pixels of
    :func:`_pack`; ``big`` = ``(W, H)``) holding pixels ``pix``, and their means rounded
    half up: the blocks' indices ``(k,)`` into the small images ``(s*(H/ss)*(W/ss),)`` and
    ``(k, 3) uint8``. Every other block is all background, and so is its mean."""
    width, height = big
    w, h = width // ss, height // ss
    frame, rest = np.divmod(pix, width * height)
    row, col = np.divmod(rest, width)
    block = _once((frame * h + row // ss) * w + col // ss, stamp)
    frame, rest = np.divmod(block, w * h)
    corner = frame * (width * height) + (rest // w) * (ss * width) + (rest % w) * ss
    acc = np.zeros((len(block), 4), dtype=np.uint16 if ss <= 16 else np.uint32)
    for i in range(ss):
        for j in range(ss):
            acc += image[corner + (i * width + j)].view(np.uint8).reshape(-1, 4)
    acc = acc[:, :3]
    acc += ss * ss // 2
    acc //= ss * ss
    return block, acc.astype(np.uint8)
