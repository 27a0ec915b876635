"""A z-buffer of triangles for several frames at once, vectorised over pixels and triangles.

The pictures draw the same triangles in every state of a motion: the frames are rasterised
together (one pass of numpy operations for a group of frames, not one per frame), each
frame an image of its own. A pixel belongs to a triangle when its centre is inside or on its
boundary; of several, the nearest wins, and of equal depths the lowest triangle id.
"""

from __future__ import annotations

import numpy as np

__all__ = ["clear", "edge_functions", "rasterize"]

_CHUNK = 1 << 18  # candidate pixel-triangle pairs handled at once
_BLOCK = 1 << 14  # triangles handled at once: their temporaries stay in the cache
_TOL = -1e-9  # a pixel centre this near outside a side still counts as on it


def edge_functions(x: np.ndarray, y: np.ndarray, z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Each triangle's sides and depth as affine functions of the pixel centre.

    Args:
        x, y, z: ``(3, t)``: pixel x, pixel y and depth (mm) of each triangle's corners.

    Returns:
        ``coef`` ``(4, 3, t)``: ``coef[i]`` the ``(a, b, c)`` with ``a x + b y + c`` the
        signed distance (px, positive inside) to the side opposite corner ``i`` (0, 1, 2),
        and ``coef[3]`` the depth, mm; ``ok`` ``(t,) bool``: finite and not degenerate.
    """
    ok = np.isfinite(x).all(axis=0) & np.isfinite(y).all(axis=0) & np.isfinite(z).all(axis=0)
    if not ok.all():
        x, y, z = (np.where(ok, v, 0.0) for v in (x, y, z))
    area2 = (x[1] - x[0]) * (y[2] - y[0]) - (y[1] - y[0]) * (x[2] - x[0])  # twice the area
    ok &= np.abs(area2) > 1e-9
    area2 = np.where(ok, area2, 1.0)
    coef = np.empty((4, 3, x.shape[1]))
    heights = np.empty((3, x.shape[1]))
    sign, size = np.sign(area2), np.abs(area2)
    for i in range(3):
        j, k = (i + 1) % 3, (i + 2) % 3
        dx, dy = x[k] - x[j], y[k] - y[j]
        # the side opposite corner i; sqrt, not hypot (ten times slower per element)
        length = np.maximum(np.sqrt(dx * dx + dy * dy), 1e-300)
        s = sign / length
        coef[i, 0] = -dy * s
        coef[i, 1] = dx * s
        coef[i, 2] = (dy * x[j] - dx * y[j]) * s
        heights[i] = size / length  # corner i's height over that side
    # depth from the barycentric weights (distance to each side over the corner's height)
    w = z / heights
    coef[3] = w[0] * coef[0] + w[1] * coef[1] + w[2] * coef[2]
    return coef, ok


def _boxed(x: np.ndarray, y: np.ndarray, width: int, height: int) -> np.ndarray:
    """``(t,) bool``: the triangles (corners ``x, y`` ``(3, t)``, px) whose box holds the
    centre of a pixel of the image, those :func:`_runs` gives runs to (a triangle with a
    NaN corner holds none)."""
    x0 = np.maximum(np.ceil(x.min(axis=0) - 0.5), 0)
    x1 = np.minimum(np.floor(x.max(axis=0) - 0.5), width - 1)
    y0 = np.maximum(np.ceil(y.min(axis=0) - 0.5), 0)
    y1 = np.minimum(np.floor(y.max(axis=0) - 0.5), height - 1)
    return (x0 <= x1) & (y0 <= y1)


def _runs(
    coef: np.ndarray, x: np.ndarray, y: np.ndarray, ok: np.ndarray, width: int, height: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Pixel runs to test: one per triangle and image row its box covers.

    A triangle whose box of pixel centres has at most 4 pixels (most of them, where panels
    are a pixel or two) is tested on its whole box; a larger one on each row's stretch where
    the three side functions are (about) non-negative, widened against round-off and kept
    in its box (:func:`_narrowed`), whose pixels are all inside unless an end pixel is
    within round-off of a side. The exact test is made on the pixels of the other runs.

    Args:
        coef, ok: of :func:`edge_functions`.
        x, y: ``(3, t)`` corners, px.
        width, height: image size, px.

    Returns:
        ``tri`` ``(r,)`` triangle id (ascending), ``row`` ``(r,)``, ``col0`` ``(r,)`` first
        column and ``count`` ``(r,)`` pixels of each run (runs of 0 pixels dropped), and
        ``sure`` ``(r,) bool``: every pixel of the run passes the exact test.
    """
    if not ok.all():  # no box of a skipped triangle (nor a cast of its NaN)
        x, y = np.where(ok, x, 0.0), np.where(ok, y, 0.0)
    x0 = np.clip(np.ceil(x.min(axis=0) - 0.5), 0, width).astype(np.int64)
    x1 = np.clip(np.floor(x.max(axis=0) - 0.5), -1, width - 1).astype(np.int64)
    y0 = np.clip(np.ceil(y.min(axis=0) - 0.5), 0, height).astype(np.int64)
    y1 = np.clip(np.floor(y.max(axis=0) - 0.5), -1, height - 1).astype(np.int64)
    nx = np.maximum(x1 - x0 + 1, 0)
    ny = np.where(ok & (nx > 0), np.maximum(y1 - y0 + 1, 0), 0)
    t = np.repeat(np.arange(len(ok)), ny)
    row = np.arange(len(t)) - np.repeat(np.cumsum(ny) - ny, ny) + y0[t]
    col0 = x0[t]
    count = nx[t]
    sure = np.zeros(len(t), dtype=bool)
    wide = np.flatnonzero((nx * ny > 4)[t])
    if len(wide):
        col0[wide], count[wide], sure[wide] = _narrowed(coef, t[wide], row[wide], x0, x1, width)
    keep = count > 0
    return t[keep], row[keep], col0[keep], count[keep], sure[keep]


def _narrowed(
    coef: np.ndarray, t: np.ndarray, row: np.ndarray, x0: np.ndarray, x1: np.ndarray, width: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """First column, pixel count and sureness of the runs ``(t, row)`` narrowed to where
    the three side functions are about non-negative (within the box).

    Each side with ``a > 0`` (``< 0``) bounds the row from the left (right) at
    ``x = p y + q``: ``p`` and ``q`` are made once per triangle, so a run costs two products
    and sums a side. Their round-off, and the exact test's, are below a ten-millionth of
    ``slack`` (``1e-9`` of the terms' size, and ``1e-6`` px): pixel centres within
    ``slack`` outside the bounds are kept for the exact test, and a run whose end pixels
    are ``slack`` inside them is ``sure``: all its pixels pass it. A side with
    ``|a| <= 1e-9`` (near horizontal: the box's rows end at it) bounds nothing, and its
    triangle's runs are never sure.
    """
    a, b, c = coef[:3, 0], coef[:3, 1], coef[:3, 2]  # (3, t) each
    steep = np.abs(a) > 1e-9
    with np.errstate(divide="ignore", invalid="ignore"):
        p = np.where(steep, -b / a, 0.0)
        q = np.where(steep, (_TOL - c) / a, 0.0)
    # round-off allowance per triangle, for any row of the image (|y| <= its height + 1)
    ymax = float(np.abs(row).max()) + 1.0 if len(row) else 1.0
    slack = (1e-9 * (np.abs(q).max(axis=0) + np.abs(p).max(axis=0) * ymax) + 1e-6)[t]
    left, right = steep & (a > 0), steep & (a < 0)
    q_lo, q_hi = np.where(left, q, -np.inf), np.where(right, q, np.inf)
    # np.take along axis 1: several times faster than indexing [:, t]
    line = np.take(p, t, axis=1) * (row + 0.5)
    lo = (line + np.take(q_lo, t, axis=1)).max(axis=0)
    hi = (line + np.take(q_hi, t, axis=1)).min(axis=0)
    # pixel c's centre c + 0.5 in [lo - slack, hi + slack]; clips keep infinities castable
    col0 = np.maximum(np.ceil(np.maximum(lo - slack - 0.5, -1.0)), x0[t])
    col1 = np.minimum(np.floor(np.minimum(hi + slack - 0.5, width)), x1[t])
    count = np.maximum(col1 - col0 + 1, 0)
    sure = steep.all(axis=0)[t] & (col0 + 0.5 >= lo + slack) & (col1 + 0.5 <= hi - slack)
    return col0.astype(np.int64), count.astype(np.int64), sure


def rasterize(
    screen: np.ndarray,
    tri: np.ndarray,
    width: int,
    height: int,
    buffers: tuple[np.ndarray, np.ndarray] | None = None,
    clean: bool = False,
    scratch: np.ndarray | None = None,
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
        clean: the ``buffers`` hold ``inf`` and ``-1`` already (new, or :func:`clear`-ed
            after the last call): not filled again, a pass over every pixel saved.
        scratch: float array of at least ``6 s t`` for the outlined sides' coefficients
            (reused from call to call, as ``buffers``: at 100,000 panels they are 57 MB a
            group of the GIF's states, new pages each time); a new one if not given.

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
    if not clean:
        depth.fill(np.inf)
        winner.fill(-1)
    # per block of ids (frame-major: frame * t + triangle), its corners gathered from the
    # frames' coordinate planes; of the coefficients only the outlined sides' are kept
    planes = [np.ascontiguousarray(screen[..., k]).reshape(-1) for k in range(3)]
    per_frame, total = max(len(tri), 1), frames * len(tri)
    if scratch is None:
        scratch = np.empty(6 * total)
    outline = scratch[: 6 * total].reshape(2, 3, total)  # only the boxed ones' are read
    for b0 in range(0, total, _BLOCK):  # blocks in id order, each kept in the cache
        ids = np.arange(b0, min(b0 + _BLOCK, total))
        frame = ids // per_frame
        # (3, b) in C order: the corners' rows contiguous (a transposed gather made every
        # row operation strided, and reductions over its 3 rows a hundred times slower)
        at = (frame * screen.shape[1])[None] + np.ascontiguousarray(tri[ids - frame * per_frame].T)
        x, y, z = (plane[at] for plane in planes)
        # triangles between pixel centres draw nothing (a quarter of the GIF's at 10,000
        # panels): no coefficients for them, whose outline is never read
        boxed, at = _boxed(x, y, width, height), slice(b0, b0 + len(ids))
        if not boxed.all():
            ids = at = ids[boxed]
            # compress, not [:, boxed]: that gives the rows strided (Fortran order)
            x, y, z = (np.compress(boxed, v, axis=1) for v in (x, y, z))
        coef, ok = edge_functions(x, y, z)  # each triangle's own: the same in any subset
        outline[:, :, at] = coef[:2]
        runs = _runs(coef, x, y, ok, width, height)
        _zbuffer(coef, runs, ids, per_frame, width, height, depth, winner)
    hit = np.flatnonzero(winner >= 0)
    return depth, winner, hit, _edge_dist(outline, winner[hit], hit, width, height)


def clear(buffers: tuple[np.ndarray, np.ndarray], hit: np.ndarray) -> None:
    """Set the ``buffers`` of a :func:`rasterize` call back to empty (``inf``, ``-1``) at
    its ``hit`` pixels, the only ones it wrote: clean for the next call."""
    buffers[0][hit] = np.inf
    buffers[1][hit] = -1


def _zbuffer(
    coef: np.ndarray,
    runs: tuple[np.ndarray, ...],
    ids: np.ndarray,
    per_frame: int,
    width: int,
    height: int,
    depth: np.ndarray,
    winner: np.ndarray,
) -> None:
    """Test the pixels of ``runs`` (of :func:`_runs` on a block of triangles ``ids``
    ``(b,)``, ascending) and keep the nearest triangle of each pixel in ``depth`` and
    ``winner`` (of equal depths the lowest id, whatever the order of the calls and
    chunks)."""
    run_tri, run_row, run_col, run_len, sure = runs
    # the pixel index of a run's first pixel, in its own frame's image
    run_pix = (ids[run_tri] // per_frame) * (width * height) + run_row * width + run_col
    for test in (True, False):  # the runs to test, then the sure ones
        part = np.flatnonzero(sure != test)
        pieces = (run_tri[part], run_row[part] + 0.5, run_col[part] + 0.5, run_len[part])
        _zbuffer_runs(coef, pieces, run_pix[part], test, ids, depth, winner)


def _zbuffer_runs(
    coef: np.ndarray,
    runs: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray],
    run_pix: np.ndarray,
    test: bool,
    ids: np.ndarray,
    depth: np.ndarray,
    winner: np.ndarray,
) -> None:
    """:func:`_zbuffer` of runs ``(tri, row centre, first column centre, count)``, their
    first pixels ``run_pix``; their pixels tested if ``test`` (else all inside)."""
    run_tri, run_cy, run_cx, run_len = runs
    bounds = np.concatenate([[0], np.cumsum(run_len)])
    start = 0
    while start < len(run_len):
        stop = int(np.searchsorted(bounds, bounds[start] + _CHUNK, side="right")) - 1
        stop = max(stop, start + 1)
        n = run_len[start:stop]
        run = np.repeat(np.arange(start, stop), n)
        step = np.arange(int(n.sum())) - (bounds[run] - bounds[start])
        t = run_tri[run]
        cx = run_cx[run] + step  # the same sums as (column + step) + 0.5: small integers
        cy = run_cy[run]
        pix = run_pix[run] + step
        if test:
            val = [coef[i, 0][t] * cx + coef[i, 1][t] * cy + coef[i, 2][t] for i in range(3)]
            inside = np.flatnonzero((val[0] >= _TOL) & (val[1] >= _TOL) & (val[2] >= _TOL))
            t, cx, cy, pix = t[inside], cx[inside], cy[inside], pix[inside]
        zc = coef[3, 0][t] * cx + coef[3, 1][t] * cy + coef[3, 2][t]
        before = depth[pix]
        np.minimum.at(depth, pix, zc)
        best = zc == depth[pix]  # the nearest, or as near as an earlier winner
        winner[pix[zc < before]] = np.iinfo(np.int32).max  # a nearer one: the old one out
        np.minimum.at(winner, pix[best], ids[t[best]].astype(np.int32))  # equal: lowest id
        start = stop


def _edge_dist(
    outline: np.ndarray, t: np.ndarray, pix: np.ndarray, width: int, height: int
) -> np.ndarray:
    """Distance (px) from the centres of pixels ``pix`` to the outlined sides of their
    triangles ``t``: the same sums as the inside test, so the same values."""
    py, px = np.divmod(pix % (width * height), width)
    cx, cy = px + 0.5, py + 0.5
    val = [outline[i, 0][t] * cx + outline[i, 1][t] * cy + outline[i, 2][t] for i in range(2)]
    return np.minimum(val[0], val[1])
