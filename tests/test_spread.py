"""The print plate's spread (fabgen.fabrication.layout.spread): the parting factors worked
out in closed form against shapely distances, and the shifts against the shapely bisection."""

from __future__ import annotations

import numpy as np
import pytest
import shapely

from fabgen.fabrication.layout import spread


def _polygons(rng: np.random.Generator, n: int, k: int, spread_mm: float) -> np.ndarray:
    """``(n, k, 2)`` random convex polygons (corners on circles), counter-clockwise."""
    ang = np.sort(rng.uniform(0, 2 * np.pi, (n, k)), axis=1)
    poly = np.stack([np.cos(ang), np.sin(ang)], axis=-1) * rng.uniform(1, 6, (n, 1, 1))
    return poly + rng.uniform(0, spread_mm, (n, 1, 2))


@pytest.mark.parametrize("seed", range(4))
def test_parting_factor_is_where_shapely_sees_the_pair_part(seed: int):
    """Just before each pair's parting factor shapely finds it within the gap, just after
    more than the gap apart; the separating-axis bound is never below it."""
    rng = np.random.default_rng(900 + seed)
    k = 3 + seed
    p, q = _polygons(rng, 400, k, 8.0), _polygons(rng, 400, k, 8.0)
    w = rng.normal(size=(400, 2)) * rng.uniform(0.5, 5, (400, 1))
    gap = float(rng.uniform(0.2, 2.0))
    f = spread._parting(p, q, w, gap)
    xs = [np.ascontiguousarray(a[..., c].T) for a in (p, q) for c in (0, 1)]
    bound = spread._parting_bound(*xs, w, gap)
    assert np.all(bound >= f - 1e-9 * np.maximum(1, np.abs(f)))
    seen = np.isfinite(f)
    assert seen.sum() > 300
    p, q, w, f = p[seen], q[seen], w[seen], f[seen]
    for step, near in ((-1e-6, True), (1e-6, False)):
        at = f + step * np.maximum(1.0, np.abs(f))
        moved = shapely.polygons(q + at[:, None, None] * w[:, None])
        np.testing.assert_array_equal(shapely.dwithin(shapely.polygons(p), moved, gap), near)


@pytest.mark.parametrize("seed", range(40))
def test_spread_is_the_shapely_bisection(seed: int):
    """The closed-form parting decides every bisection step as shapely does: the same
    shifts, bit for bit (crowded, sparse and apart layouts, 3 to 6 corners)."""
    rng = np.random.default_rng(seed)
    n, k = int(rng.integers(2, 90)), int(rng.integers(3, 7))
    quads = _polygons(rng, n, k, float(rng.uniform(5, 150)))
    gap = float(rng.uniform(0.05, 3.0))
    centre = quads.mean(axis=1)
    away = centre - centre.mean(axis=0)
    want = spread._bisected(quads, away, gap, 12)
    np.testing.assert_array_equal(spread._spread(quads, gap, 12), want)


def test_a_layout_on_itself_spreads_as_far_as_the_bisection():
    """Two parts with one centre never part: spread to the doubling's end, as before."""
    square = np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 2.0], [0.0, 2.0]])
    quads = np.stack([square, square, square + [10.0, 0.0]])
    centre = quads.mean(axis=1)
    want = spread._bisected(quads, centre - centre.mean(axis=0), 0.5, 12)
    np.testing.assert_array_equal(spread._spread(quads, 0.5, 12), want)
    assert np.abs(want).max() > 1e5


@pytest.mark.parametrize("seed", range(30))
def test_last_parting_is_the_largest_of_every_pair(seed: int, monkeypatch):
    """Looking only at the pairs still close at the seed's factor finds the same largest
    parting factor, bit for bit, as working out every pair close at 0, and as every pair
    when some are close (random order: the seed's neighbours in order are no better)."""
    monkeypatch.setattr(spread, "_SEEDED_FROM", 0)  # the seeded search at every size
    rng = np.random.default_rng(500 + seed)
    n, k = int(rng.integers(2, 150)), int(rng.integers(3, 7))
    quads = _polygons(rng, n, k, float(rng.uniform(5, 120)))
    gap = float(rng.uniform(0.05, 3.0))
    centre = quads.mean(axis=1)
    away = centre - centre.mean(axis=0)
    i, j = np.triu_indices(n, 1)
    every = float(spread._parting(quads[i], quads[j], away[j] - away[i], gap).max())
    boxed = spread._largest(quads, away, gap, *spread._box_pairs(quads, gap))  # all close
    last = spread._last_parting(quads, away, gap)
    assert last == boxed
    if every > 0:  # (a pair apart at 0 can have any negative factor: it never matters)
        assert last == every
