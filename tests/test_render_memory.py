"""The pictures' large products and tables made in pieces (few fresh pages, no threaded
BLAS) give the same numbers, bit for bit, as made whole."""

from __future__ import annotations

import numpy as np
import pytest

from fabgen.export import camera, raster, render, shading


@pytest.mark.parametrize("rows", [16385, 40000, 3 * (1 << 14) + 1])
def test_row_product_is_the_product_bit_for_bit(rows):
    rng = np.random.default_rng(rows)
    points = rng.normal(size=(3, rows, 3)) * 300.0
    rotation = np.linalg.qr(rng.normal(size=(3, 3)))[0]
    for matrix in (rotation, rotation.T):
        got = camera.row_product(points, matrix)
        want = points @ matrix
        assert got.shape == want.shape
        assert np.array_equal(got.view(np.int64), want.view(np.int64))


def test_row_product_of_few_rows_is_one_product():
    points = np.arange(12.0).reshape(4, 3)
    assert np.array_equal(camera.row_product(points, np.eye(3)[::-1]), points[:, ::-1])
    assert np.array_equal(camera.row_product(np.ones(3), np.eye(3)), np.ones(3))


def _mesh(rng, states, faces):
    nv = faces + 50
    pts = rng.normal(size=(states, nv, 3)) * 40.0
    pts[1, 3] = np.nan  # a lost vertex: its faces get the nan_to_num'd normal
    i = np.arange(faces)
    return pts, np.stack([i, i + 1, i + 41, i + 40], axis=1) % nv


def test_face_lut_in_pieces_is_the_whole_table(monkeypatch):
    rng = np.random.default_rng(4)
    states, faces = _mesh(rng, 7, 300)
    rotation = np.linalg.qr(rng.normal(size=(3, 3)))[0]
    colors = rng.integers(0, 256, (300, 3))
    with np.errstate(invalid="ignore"):
        whole = render.face_lut(states, faces, rotation, colors)  # one piece of 7 states
        monkeypatch.setattr(shading, "_LUT_CHUNK", 2 * 300)  # pieces of 2 states, then 1
        pieces = render.face_lut(states, faces, rotation, colors)
        one = [render.face_lut(states[s], faces, rotation, colors)[0] for s in range(7)]
    assert np.array_equal(whole, pieces)
    assert np.array_equal(whole, np.stack(one))


def test_fit_framing_box_in_pieces_is_the_whole_box(monkeypatch):
    rng = np.random.default_rng(5)
    states, faces = _mesh(rng, 9, 200)
    states[1, 3] = 0.0
    whole = camera.fit_framing(states, faces)
    monkeypatch.setattr(camera, "_PRODUCT_ROWS", 20)  # box of 1 state at a time, in blocks
    pieces = camera.fit_framing(states, faces)
    assert np.array_equal(whole.rotation, pieces.rotation)
    assert np.array_equal(whole.lo, pieces.lo) and np.array_equal(whole.hi, pieces.hi)


def test_rasterize_with_reused_scratch_gives_the_same_pixels():
    rng = np.random.default_rng(6)
    screen = rng.uniform(-2, 32, (2, 400, 3))
    tri = rng.integers(0, 400, (600, 3))
    want = raster.rasterize(screen, tri, 30, 30)
    scratch = np.full(6 * 2 * 600 + 5, 1e300)  # stale values from an earlier group
    got = raster.rasterize(screen, tri, 30, 30, scratch=scratch)
    for a, b in zip(want, got, strict=True):
        assert np.array_equal(a, b)
