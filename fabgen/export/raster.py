"""A z-buffer of triangles for several frames at once, vectorised over pixels and triangles.

The pictures draw the same triangles in every state of a motion: the frames are rasterised
together (one pass of numpy operations for a group of frames, not one per frame), each
frame an image of its own. A pixel belongs to a triangle when its centre is inside or on its
boundary; of several, the nearest wins, and of equal depths the lowest triangle id.
"""

from __future__ import annotations

import numpy as np

__all__ = ["edge_functions", "rasterize"]

_CHUNK = 1 << 18  # candidate pixel-triangle pairs handled at once
_TOL = -1e-9  # a pixel centre this near outside a side still counts as on it


def edge_functions(corners: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Each triangle's sides and depth as affine functions of the pixel centre.

    Args:
        corners: ``(t, 3, 3)``: pixel x, pixel y and depth (mm) of each triangle's corners.

    Returns:
        ``coef`` ``(t, 4, 3)``: rows ``(a, b, c)`` with ``a x + b y + c`` the signed distance
        (px, positive inside) to the side opposite corner 0, 1, 2, and (row 3) the depth, mm;
        ``ok`` ``(t,) bool``: finite and not degenerate.
    """
    ok = np.isfinite(corners).all(axis=(1, 2))
    p = np.where(ok[:, None, None], corners, 0.0)
    xy, z = p[:, :, :2], p[:, :, 2]
    e1 = xy[:, 1] - xy[:, 0]
    e2 = xy[:, 2] - xy[:, 0]
    area2 = e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0]  # twice the signed area
    ok &= np.abs(area2) > 1e-9
    area2 = np.where(ok, area2, 1.0)
    coef = np.empty((len(p), 4, 3))
    px, py = np.ascontiguousarray(xy[:, :, 0].T), np.ascontiguousarray(xy[:, :, 1].T)  # (3, t)
    heights = np.empty((len(p), 3))
    sign = np.sign(area2)
    for i in range(3):
        j, k = (i + 1) % 3, (i + 2) % 3
        dx, dy = px[k] - px[j], py[k] - py[j]
        length = np.maximum(np.hypot(dx, dy), 1e-300)  # the side opposite corner i
        s = sign / length
        coef[:, i, 0] = -dy * s
        coef[:, i, 1] = dx * s
        coef[:, i, 2] = (dy * px[j] - dx * py[j]) * s
        heights[:, i] = np.abs(area2) / length  # corner i's height over that side
    # depth from the barycentric weights (distance to each side over the corner's height)
    coef[:, 3] = np.einsum("ti,tik->tk", z / heights, coef[:, :3])
    return coef, ok


def _runs(
    coef: np.ndarray, xy: np.ndarray, ok: np.ndarray, width: int, height: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Pixel runs to test: one per triangle and image row its box covers.

    A triangle whose box of pixel centres has at most 4 pixels (most of them, where panels
    are a pixel or two) is tested on its whole box; a larger one on each row's stretch where
    the three side functions are (about) non-negative, widened by a pixel against round-off
    and kept in its box. The exact test is made on the pixels of the runs.

    Returns:
        ``tri`` ``(r,)`` triangle id (ascending), ``row`` ``(r,)``, ``col0`` ``(r,)`` first
        column and ``count`` ``(r,)`` pixels of each run (runs of 0 pixels dropped).
    """
    x, y = xy[:, :, 0], xy[:, :, 1]
    x0 = np.clip(np.ceil(x.min(axis=1) - 0.5), 0, width).astype(np.int64)
    x1 = np.clip(np.floor(x.max(axis=1) - 0.5), -1, width - 1).astype(np.int64)
    y0 = np.clip(np.ceil(y.min(axis=1) - 0.5), 0, height).astype(np.int64)
    y1 = np.clip(np.floor(y.max(axis=1) - 0.5), -1, height - 1).astype(np.int64)
    nx = np.maximum(x1 - x0 + 1, 0)
    ny = np.where(ok & (nx > 0), np.maximum(y1 - y0 + 1, 0), 0)
    t = np.repeat(np.arange(len(coef)), ny)
    row = np.arange(len(t)) - np.repeat(np.cumsum(ny) - ny, ny) + y0[t]
    col0 = x0[t]
    count = nx[t]
    wide = np.flatnonzero((nx * ny > 4)[t])
    if len(wide):
        col0[wide], count[wide] = _narrowed(coef, t[wide], row[wide], x0, x1, width)
    keep = count > 0
    return t[keep], row[keep], col0[keep], count[keep]


def _narrowed(
    coef: np.ndarray, t: np.ndarray, row: np.ndarray, x0: np.ndarray, x1: np.ndarray, width: int
) -> tuple[np.ndarray, np.ndarray]:
    """First column and pixel count of the runs ``(t, row)`` narrowed to where the three
    side functions are about non-negative (one pixel more each side, within the box)."""
    a, b, c = coef[t, :3, 0], coef[t, :3, 1], coef[t, :3, 2]  # (r, 3)
    rest = _TOL - b * (row + 0.5)[:, None] - c  # inside: a x >= rest
    with np.errstate(divide="ignore", invalid="ignore"):
        bound = rest / a
    lo = np.where(a > 0, bound, -np.inf).max(axis=1)
    hi = np.where(a < 0, bound, np.inf).min(axis=1)
    never = ((a == 0) & (rest > 0)).any(axis=1)
    col0 = np.maximum(np.ceil(np.maximum(lo - 0.5, -1.0)) - 1, x0[t])
    col1 = np.minimum(np.floor(np.minimum(hi - 0.5, width)) + 1, x1[t])
    count = np.where(never, 0, np.maximum(col1 - col0 + 1, 0))
    return col0.astype(np.int64), count.astype(np.int64)


def rasterize(
    screen: np.ndarray,
    tri: np.ndarray,
    width: int,
    height: int,
    buffers: tuple[np.ndarray, np.ndarray] | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Z-buffers of the same triangles in several frames.

    Args:
        screen: ``(s, n, 3)`` (or ``(n, 3)``, one frame): pixel x, pixel y, depth (mm) of
            every vertex in each frame.
        tri: ``(t, 3) int`` vertex ids, the sides opposite corners 0 and 1 outlined.
        width, height: image size, px.
        buffers: float and int32 arrays of at least ``s*h*w`` to hold ``depth`` and
            ``winner`` (reused from call to call: filling memory already mapped is several
            times faster than new memory); new ones if not given.

    Returns:
        Per pixel of the frames one after the other (``(s*h*w,)``, frame-major, row-major):
        ``depth`` float (``inf`` where empty) and ``winner`` int32: ``frame * t +`` triangle
        id (-1 where empty); and of the pixels ``hit`` ``(k,)`` where ``winner >= 0``, the
        ``edge_dist`` ``(k,)``: px from the pixel centre to the nearest outlined side of the
        visible triangle.
    """
    screen = np.asarray(screen, dtype=float)
    screen = screen.reshape(-1, *screen.shape[-2:])
    tri = np.asarray(tri, dtype=np.int64).reshape(-1, 3)
    frames, npix = len(screen), width * height
    if buffers is None:
        buffers = np.empty(frames * npix), np.empty(frames * npix, dtype=np.int32)
    depth, winner = buffers[0][: frames * npix], buffers[1][: frames * npix]
    depth.fill(np.inf)
    winner.fill(-1)
    corners = screen[:, tri].reshape(-1, 3, 3)  # (s t, 3, 3): frame-major triangle ids
    coef, ok = edge_functions(corners)
    xy = np.where(ok[:, None, None], corners[:, :, :2], 0.0)
    del corners
    run_tri, run_row, run_col, run_len = _runs(coef, xy, ok, width, height)
    # the pixel index of a run's first pixel, in its own frame's image
    run_pix = (run_tri // max(len(tri), 1)) * npix + run_row * width + run_col
    by_row = np.ascontiguousarray(coef.transpose(1, 2, 0))  # (4, 3, t): gathers stay compact
    bounds = np.concatenate([[0], np.cumsum(run_len)])
    start = 0
    while start < len(run_len):
        stop = int(np.searchsorted(bounds, bounds[start] + _CHUNK, side="right")) - 1
        stop = max(stop, start + 1)
        n = run_len[start:stop]
        run = np.repeat(np.arange(start, stop), n)
        step = np.arange(int(n.sum())) - (bounds[run] - bounds[start])
        t = run_tri[run]
        cx = (run_col[run] + step) + 0.5
        cy = run_row[run] + 0.5
        val = [by_row[i, 0][t] * cx + by_row[i, 1][t] * cy + by_row[i, 2][t] for i in range(3)]
        inside = np.flatnonzero((val[0] >= _TOL) & (val[1] >= _TOL) & (val[2] >= _TOL))
        t, cx, cy = t[inside], cx[inside], cy[inside]
        pix = run_pix[run[inside]] + step[inside]
        zc = by_row[3, 0][t] * cx + by_row[3, 1][t] * cy + by_row[3, 2][t]
        before = depth[pix]
        np.minimum.at(depth, pix, zc)
        best = (zc == depth[pix]) & (zc < before)  # nearest, and nearer than earlier chunks
        winner[pix[best]] = np.iinfo(np.int32).max
        np.minimum.at(winner, pix[best], t[best].astype(np.int32))  # equal depths: lowest id
        start = stop
    hit = np.flatnonzero(winner >= 0)
    return depth, winner, hit, _edge_dist(by_row, winner[hit], hit, width, height)


def _edge_dist(
    by_row: np.ndarray, t: np.ndarray, pix: np.ndarray, width: int, height: int
) -> np.ndarray:
    """Distance (px) from the centres of pixels ``pix`` to the outlined sides of their
    triangles ``t``: the same sums as the inside test, so the same values."""
    py, px = np.divmod(pix % (width * height), width)
    cx, cy = px + 0.5, py + 0.5
    val = [by_row[i, 0][t] * cx + by_row[i, 1][t] * cy + by_row[i, 2][t] for i in range(2)]
    return np.minimum(val[0], val[1])
