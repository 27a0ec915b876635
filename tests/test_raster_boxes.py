"""The rasterizer skips the triangles whose box holds no pixel centre: none it gives runs
to, and no pixel changes."""

from __future__ import annotations

import numpy as np

from fabgen.export import raster


def test_boxed_triangles_are_those_with_runs():
    rng = np.random.default_rng(7)
    width, height, t = 40, 30, 4000
    # small triangles, many between pixel centres, some off the image, one with a NaN
    centre = rng.uniform(-5, 45, (1, t))
    x = centre + rng.uniform(-1.5, 1.5, (3, t))
    y = rng.uniform(-5, 35, (1, t)) + rng.uniform(-1.5, 1.5, (3, t))
    x[1, 0] = np.nan
    z = rng.uniform(0, 1, (3, t))
    coef, ok = raster.edge_functions(x, y, z)
    with_runs = np.zeros(t, dtype=bool)
    with_runs[raster._runs(coef, x, y, ok, width, height)[0]] = True
    boxed = raster._boxed(x, y, width, height)
    assert not boxed[0] and (~boxed).sum() > t // 10
    assert not (with_runs & ~boxed).any()  # none skipped that has pixels to test
    assert with_runs[boxed & ok].mean() > 0.9  # and most kept have some


def test_skipped_triangles_change_no_pixel():
    rng = np.random.default_rng(3)
    screen = rng.uniform(-2, 22, (2, 300, 3))  # two frames of scattered vertices
    screen[..., 2] = rng.uniform(0, 5, (2, 300))
    tri = rng.integers(0, 300, (500, 3))
    got = raster.rasterize(screen, tri, 20, 20)
    boxes = [raster._boxed(screen[f, tri, 0].T, screen[f, tri, 1].T, 20, 20) for f in (0, 1)]
    assert not np.concatenate(boxes).all()  # some are skipped
    # each triangle's winning pixels as if every triangle were drawn alone and compared
    for f in (0, 1):
        x, y, z = (np.ascontiguousarray(screen[f, tri, k].T) for k in range(3))
        coef, ok = raster.edge_functions(x, y, z)
        cy, cx = np.divmod(np.arange(400), 20) + np.array([[0.5], [0.5]])
        inside = ok[:, None] & np.all(
            [
                coef[i, 0][:, None] * cx + coef[i, 1][:, None] * cy + coef[i, 2][:, None] >= -1e-9
                for i in range(3)
            ],
            axis=0,
        )
        zc = np.where(
            inside,
            coef[3, 0][:, None] * cx + coef[3, 1][:, None] * cy + coef[3, 2][:, None],
            np.inf,
        )
        best = np.where(np.isfinite(zc.min(axis=0)), np.argmin(zc, axis=0) + f * len(tri), -1)
        np.testing.assert_array_equal(got[1][f * 400 : (f + 1) * 400], best)
