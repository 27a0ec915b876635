"""Tests of the fold pictures: the rasterizer, the strip PNG and the animated GIF."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from fabgen.config import load_config
from fabgen.export import pictures, raster, render, shading
from fabgen.export.camera import View, fit_view
from fabgen.export.carried_curve import carrier_faces, carry_curve, curve_in_states
from fabgen.export.pictures import motion_gif, motion_strip_png
from fabgen.export.render import AMBIENT, LIGHT, render_state
from fabgen.geometry.mesh import Motion, face_normals
from fabgen.palette import BACKGROUND, CURVE_COLOR, back_tint, sheet_colors_rgb8
from fabgen.pipeline import build

CONFIGS = Path(__file__).resolve().parents[1] / "configs"
FRONT = np.array([[72, 132, 196]], dtype=np.uint8)
FACING = View(rotation=np.eye(3), center=np.zeros(3), scale=5.0)


@pytest.fixture(scope="module")
def plan():
    return build(load_config(CONFIGS / "helix_strip.yaml"))


@pytest.fixture(scope="module")
def motion(plan) -> Motion:
    """Every third state of the helix motion (8 states), to keep the tests fast."""
    m = plan.folded.motion
    return Motion(m.driver_angle[::3], m.vertices[::3], m.fold_angle[::3])


def red_mask(image: np.ndarray) -> np.ndarray:
    r, g, b = (image[..., i].astype(int) for i in range(3))
    return (r > 180) & (g < 90) & (b < 90)


def covered(image: np.ndarray) -> np.ndarray:
    return (image != np.array(BACKGROUND, dtype=np.uint8)).any(axis=-1)


def quad(x0: float, x1: float, y0: float, y1: float, z: float = 0.0) -> np.ndarray:
    """A rectangle in the plane ``z``, counter-clockwise seen from ``+z``."""
    return np.array([[x0, y0, z], [x1, y0, z], [x1, y1, z], [x0, y1, z]], dtype=float)


def shaded(color: np.ndarray, normal: np.ndarray) -> np.ndarray:
    return np.round(color * (AMBIENT + (1 - AMBIENT) * abs(normal @ LIGHT))).astype(np.uint8)


# --- the rasterizer ----------------------------------------------------------------------


@pytest.mark.parametrize("supersample", [1, 2])
def test_quad_facing_the_camera_fills_exactly_its_pixels(supersample):
    # x in [-12, 6] mm -> columns 100 + 5 x = 40..129; y in [2, 8] mm -> rows 60 - 5 y = 20..49.
    verts = quad(-12, 6, 2, 8)
    img = render_state(
        verts,
        np.array([[0, 1, 2, 3]]),
        size=(200, 120),
        view=FACING,
        face_colors=FRONT,
        supersample=supersample,
    )
    assert img.shape == (120, 200, 3)
    assert img.dtype == np.uint8
    expected = np.zeros((120, 200), dtype=bool)
    expected[20:50, 40:130] = True
    np.testing.assert_array_equal(covered(img), expected)
    # The inside is one flat Lambert shade: no line along the diagonal of the two triangles.
    inner = img[22:48, 42:128].reshape(-1, 3)
    np.testing.assert_array_equal(
        inner, np.broadcast_to(shaded(FRONT[0], np.array([0, 0, 1])), inner.shape)
    )
    # The panel is outlined: its border pixels are darker than its inside.
    for border in (img[20, 45:125], img[49, 45:125], img[25:45, 40], img[25:45, 129]):
        assert (border.astype(int).sum(axis=-1) < inner[0].astype(int).sum() - 30).all()


def test_back_of_a_panel_is_lit_and_tinted():
    faces = np.array([[0, 1, 2, 3]])
    front = render_state(
        quad(-10, 10, -5, 5), faces, size=(200, 120), view=FACING, face_colors=FRONT
    )
    back = render_state(
        quad(-10, 10, -5, 5)[::-1], faces, size=(200, 120), view=FACING, face_colors=FRONT
    )
    np.testing.assert_array_equal(covered(front), covered(back))
    np.testing.assert_array_equal(back[60, 100], shaded(back_tint(FRONT[0]), np.array([0, 0, -1])))
    assert np.abs(front[60, 100].astype(int) - back[60, 100].astype(int)).max() > 30


def test_nearer_panel_hides_the_farther_in_any_order():
    small = quad(-5, 5, -5, 5, z=10.0)  # nearer the camera (which looks down -z)
    large = quad(-15, 15, -10, 10, z=0.0)
    colors = np.array([[200, 170, 60], [72, 132, 196]], dtype=np.uint8)
    pictures = []
    for order in ([0, 1], [1, 0]):
        verts = np.concatenate([small, large])
        faces = np.array([[0, 1, 2, 3], [4, 5, 6, 7]])[order]
        pictures.append(
            render_state(verts, faces, size=(200, 120), view=FACING, face_colors=colors[order])
        )
    np.testing.assert_array_equal(pictures[0], pictures[1])
    np.testing.assert_array_equal(pictures[0][60, 100], shaded(colors[0], np.array([0, 0, 1])))
    np.testing.assert_array_equal(pictures[0][60, 40], shaded(colors[1], np.array([0, 0, 1])))


def test_panels_off_the_image_or_edge_on_are_clipped():
    faces = np.array([[0, 1, 2, 3]])
    kw = dict(size=(64, 48), view=FACING, face_colors=FRONT)
    assert covered(render_state(quad(-100, 100, -100, 100), faces, **kw)).all()
    assert not covered(render_state(quad(50, 60, 50, 60), faces, **kw)).any()
    edge_on = np.array([[-5, 0, -5], [5, 0, -5], [5, 0, 5], [-5, 0, 5]], dtype=float)
    assert covered(render_state(edge_on, faces, **kw)).sum() < 64


def test_render_of_a_thousand_quads_covers_the_view():
    n = 33
    x, y = np.meshgrid(np.linspace(-50, 50, n), np.linspace(-50, 50, n))
    verts = np.column_stack([x.ravel(), y.ravel(), (10 * np.sin(x / 15) * np.cos(y / 20)).ravel()])
    idx = np.arange(n * n).reshape(n, n)
    faces = np.column_stack(
        [idx[:-1, :-1].ravel(), idx[:-1, 1:].ravel(), idx[1:, 1:].ravel(), idx[1:, :-1].ravel()]
    )
    view = fit_view(verts, faces, (200, 200))
    img = render_state(
        verts,
        faces,
        size=(200, 200),
        view=view,
        face_colors=sheet_colors_rgb8(np.arange(len(faces))),
    )
    assert 0.4 < covered(img).mean() < 0.95


def brute_zbuffer(screen: np.ndarray, tri: np.ndarray, width: int, height: int):
    """Every pixel against every triangle: depth, winner (nearest, then lowest id), edge."""
    corners = screen[tri]  # (t, 3, 3)
    coef, ok = raster.edge_functions(*(corners[:, :, k].T for k in range(3)))
    coef = coef.transpose(2, 0, 1)  # (t, 4, 3)
    py, px = np.divmod(np.arange(width * height), width)
    cx, cy = px + 0.5, py + 0.5
    val = [
        coef[:, i, 0][:, None] * cx + coef[:, i, 1][:, None] * cy + coef[:, i, 2][:, None]
        for i in range(4)
    ]  # (t, pixels) each
    inside = ok[:, None] & (val[0] >= -1e-9) & (val[1] >= -1e-9) & (val[2] >= -1e-9)
    z = np.where(inside, val[3], np.inf)
    depth = z.min(axis=0)
    hit = np.isfinite(depth)
    winner = np.where(hit, np.argmax(inside & (z == depth), axis=0), -1)
    cols = np.arange(width * height)
    edge = np.where(hit, np.minimum(val[0], val[1])[np.maximum(winner, 0), cols], np.inf)
    return depth, winner, edge


def random_triangles(rng: np.random.Generator, width: int, height: int):
    """90 vertices on and around a picture and 40 triangles on them, with ties, a repeat,
    a degenerate triangle and one on a vertex off the picture."""
    screen = np.column_stack(
        [rng.uniform(-8, width + 8, 90), rng.uniform(-8, height + 8, 90), rng.uniform(0, 5, 90)]
    )
    screen[[10, 11, 12], 2] = 1.0  # the triangles on these only: one plane, equal depths
    screen[20] = np.nan  # off the picture: triangles on it are skipped
    tri = rng.integers(0, 90, (40, 3))
    tri[5] = tri[6] = tri[7] = [10, 11, 12]  # the same triangle three times: lowest id wins
    tri[8] = [1, 1, 2]  # degenerate
    tri[9] = [20, 3, 4]
    return screen, tri


def full_edge(winner: np.ndarray, hit: np.ndarray, edge: np.ndarray) -> np.ndarray:
    out = np.full(len(winner), np.inf)
    out[hit] = edge
    return out


@pytest.mark.parametrize(("chunk", "block"), [(64, 7), (1 << 18, 1 << 14)])
def test_rasterizer_matches_every_pixel_against_every_triangle(chunk, block, monkeypatch):
    monkeypatch.setattr(raster, "_CHUNK", chunk)  # small: the z-buffer across chunks
    monkeypatch.setattr(raster, "_BLOCK", block)  # and across blocks of triangles
    width, height = 61, 47
    screen, tri = random_triangles(np.random.default_rng(7), width, height)
    depth, winner, hit, edge = raster.rasterize(screen, tri, width, height)
    ref = brute_zbuffer(screen, tri, width, height)
    np.testing.assert_array_equal(depth, ref[0])
    np.testing.assert_array_equal(winner, ref[1])
    np.testing.assert_array_equal(hit, np.flatnonzero(ref[1] >= 0))
    np.testing.assert_array_equal(full_edge(winner, hit, edge), ref[2])
    assert (winner >= 0).mean() > 0.5 and 5 in winner and not np.isin(winner, [6, 7, 8, 9]).any()


@pytest.mark.parametrize(("chunk", "block"), [(64, 7), (1 << 18, 1 << 14)])
def test_frames_rasterised_together_are_each_as_alone(chunk, block, monkeypatch):
    """Frames of the same triangles in one call: frame-major buffers, triangle ids offset by
    the frame, each frame's pixels as its own brute-force z-buffer; reused buffers too."""
    monkeypatch.setattr(raster, "_CHUNK", chunk)
    monkeypatch.setattr(raster, "_BLOCK", block)
    width, height = 37, 29
    rng = np.random.default_rng(5)
    screen, tri = random_triangles(rng, width, height)
    frames = np.stack([screen, screen[::-1], screen + [3.5, -2.25, 1.0]])
    npix = width * height
    buffers = np.zeros(5 * npix), np.zeros(5 * npix, dtype=np.int32)
    for given in (None, buffers, buffers):
        depth, winner, hit, edge = raster.rasterize(frames, tri, width, height, given)
        edge = full_edge(winner, hit, edge)
        for f, frame in enumerate(frames):
            ref = brute_zbuffer(frame, tri, width, height)
            part = slice(f * npix, (f + 1) * npix)
            np.testing.assert_array_equal(depth[part], ref[0])
            np.testing.assert_array_equal(winner[part], np.where(ref[1] >= 0, ref[1] + f * 40, -1))
            np.testing.assert_array_equal(edge[part], ref[2])


def test_clean_buffers_cleared_after_each_call_give_fresh_results():
    """Buffers filled once and cleared at each call's hits, reused for other frames (and
    fewer of them): every call as with new buffers."""
    width, height = 37, 29
    rng = np.random.default_rng(9)
    screen, tri = random_triangles(rng, width, height)
    npix = width * height
    buffers = np.full(3 * npix, np.inf), np.full(3 * npix, -1, dtype=np.int32)
    for frames in (np.stack([screen, screen[::-1]]), screen[None] + [2.5, 1.0, 0.0], screen):
        got = raster.rasterize(frames, tri, width, height, buffers, clean=True)
        want = raster.rasterize(frames, tri, width, height)
        for a, b in zip(got, want, strict=True):
            np.testing.assert_array_equal(a, b)
        raster.clear(buffers, got[2])
        assert np.isinf(buffers[0]).all() and (buffers[1] == -1).all()


@pytest.mark.parametrize("group", [1, 3 * 90 * 70 * 4, 1 << 21])
def test_states_rendered_together_are_each_as_alone(plan, motion, group, monkeypatch):
    monkeypatch.setattr(render, "_GROUP_PIXELS", group)  # states per group: 1, 3 or 0.75, all
    size = (90, 70)
    carried = curve_in_states(plan.cp, motion, plan.points)
    view = fit_view(motion.vertices, plan.cp.faces, size, reference=plan.cp.vertices_3d)
    kw = dict(size=size, view=view, face_colors=sheet_colors_rgb8(plan.cp.face_sheet))
    for ss in (1, 2):
        together = render.render_states(
            motion.vertices, plan.cp.faces, curves=carried, supersample=ss, **kw
        )
        assert together.shape == (len(motion.vertices), 70, 90, 3)
        for s in (0, 3, len(motion.vertices) - 1):
            alone = render_state(
                motion.vertices[s], plan.cp.faces, curve=carried[s], supersample=ss, **kw
            )
            np.testing.assert_array_equal(together[s], alone)


@pytest.mark.parametrize("ss", [2, 3])
def test_downsample_is_the_rounded_block_mean(ss):
    rng = np.random.default_rng(3)
    image = rng.integers(0, 256, (2, 4 * ss, 5 * ss, 3), dtype=np.uint8)
    blocks = image.reshape(2, 4, ss, 5, ss, 3).astype(int)
    mean = np.floor(blocks.mean(axis=(2, 4)) + 0.5).astype(np.uint8).reshape(-1, 3)
    # a pixel of some blocks, some of them more than once: each of those blocks once
    pix = rng.integers(0, image.size // 3, 25)
    stamp = np.empty(image.size // 3, dtype=np.int32)
    packed = render._pack(image.reshape(-1, 3))
    np.testing.assert_array_equal(render._unpack(packed), image.reshape(-1, 3))
    block, rgb = render._downsample_at(packed, pix, (5 * ss, 4 * ss), ss, stamp)
    frame, rest = np.divmod(pix, 20 * ss * ss)
    row, col = np.divmod(rest, 5 * ss)
    expected = np.unique((frame * 4 + row // ss) * 5 + col // ss)
    np.testing.assert_array_equal(np.sort(block), expected)
    np.testing.assert_array_equal(rgb, mean[block])


def test_drawn_pixels_are_the_picture_less_its_background(plan, motion):
    size = (90, 70)
    carried = curve_in_states(plan.cp, motion, plan.points)
    view = fit_view(motion.vertices, plan.cp.faces, size, reference=plan.cp.vertices_3d)
    kw = dict(size=size, view=view, face_colors=sheet_colors_rgb8(plan.cp.face_sheet))
    for ss in (1, 2):
        dense = render.render_states(
            motion.vertices, plan.cp.faces, curves=carried, supersample=ss, **kw
        )
        pix, rgb = render.drawn_pixels(
            motion.vertices, plan.cp.faces, curves=carried, supersample=ss, **kw
        )
        assert len(np.unique(pix)) == len(pix)
        flat = dense.reshape(-1, 3)
        np.testing.assert_array_equal(flat[pix], rgb)
        rest = np.ones(len(flat), dtype=bool)
        rest[pix] = False
        assert (flat[rest] == BACKGROUND).all() and rest.any() and len(pix)
        # drawn into a view (rows of a taller image): the same pictures, the rest untouched
        taller = np.zeros((len(motion.vertices), 75, 90, 3), dtype=np.uint8)
        kw_ss = dict(kw, curves=carried, supersample=ss)
        render.render_states(motion.vertices, plan.cp.faces, out=taller[:, :70], **kw_ss)
        np.testing.assert_array_equal(taller[:, :70], dense)
        assert not taller[:, 70:].any()


# --- the carried curve -------------------------------------------------------------------


def grid_mesh(n: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """An ``n x n`` grid of quads with a bumpy height, and a second copy of its vertices
    at the very same places (as glued sheets have) carrying a second copy of its faces."""
    x, y = np.meshgrid(np.arange(n + 1.0), np.arange(n + 1.0))
    one = np.column_stack([x.ravel(), y.ravel(), 0.3 * rng.normal(size=x.size)])
    idx = np.arange(x.size).reshape(n + 1, n + 1)
    quads = np.column_stack(
        [idx[:-1, :-1].ravel(), idx[:-1, 1:].ravel(), idx[1:, 1:].ravel(), idx[1:, :-1].ravel()]
    )
    return np.concatenate([one, one]), np.concatenate([quads + x.size, quads])


def test_carriers_are_the_nearest_faces_around_the_nearest_vertex():
    rng = np.random.default_rng(11)
    design, faces = grid_mesh(6, rng)
    points = np.concatenate([rng.uniform(-0.5, 6.5, (300, 3)), design[:49:5]])
    # the old all-pairs search: argmin (lowest id on ties) over all vertices, then over faces
    nearest = np.argmin(np.linalg.norm(points[:, None] - design[None], axis=-1), axis=1)
    around = (faces[None] == nearest[:, None, None]).any(axis=-1)
    centroid = design[faces].mean(axis=1)
    d = np.linalg.norm(points[:, None] - centroid[None], axis=-1)
    expected = np.argmin(np.where(around, d, np.inf), axis=1)
    np.testing.assert_array_equal(carrier_faces(design, faces, points), expected)
    assert (expected >= 36).all()  # of the coincident vertices, the lower ids (second copy)


def test_carried_curve_moves_with_its_panel():
    """Two panels hinged on x = 0; each state turns the right one about the hinge, and
    then the whole mesh by a rigid motion: every point goes with the panel it lies on."""
    design = np.array([[-2, 0, 0], [0, 0, 0], [0, 3, 0], [-2, 3, 0], [2, 0, 0], [2, 3, 0]], float)
    faces = np.array([[0, 1, 2, 3], [1, 4, 5, 2]])
    curve = np.array([[-1.5, 0.5, 0], [-0.7, 2.5, 0], [0, 1.2, 0], [1.4, 0.4, 0], [1.8, 2.9, 0]])
    states, expected = [], []
    for s, fold in enumerate(np.radians([0.0, 30.0, 95.0, 170.0])):
        c, si = np.cos(fold), np.sin(fold)
        hinge = np.array([[c, 0, -si], [0, 1, 0], [si, 0, c]])  # about the y axis (x = 0)
        q, _ = np.linalg.qr(np.random.default_rng(s).normal(size=(3, 3)))
        whole = q * np.sign(np.linalg.det(q))
        move = np.array([5.0, -2.0, 1.0]) * s
        right = design[:, 0] > 0
        folded = np.where(right[:, None], design @ hinge.T, design)
        states.append(folded @ whole.T + move)
        on_right = (curve[:, 0] > 0)[:, None]
        expected.append(np.where(on_right, curve @ hinge.T, curve) @ whole.T + move)
    carried = carry_curve(design, faces, np.array(states), curve)
    np.testing.assert_allclose(carried, np.array(expected), atol=1e-12)
    # through the crease pattern (here the design's plane): the same motions, closed form
    through = carry_curve(design, faces, np.array(states), curve, design[:, :2])
    np.testing.assert_allclose(through, np.array(expected), atol=1e-12)
    # a state that is the design gives the curve exactly
    np.testing.assert_array_equal(carry_curve(design, faces, design[None], curve)[0], curve)


# --- real folds --------------------------------------------------------------------------


def test_states_differ_and_are_not_blank(plan, motion):
    size = (160, 160)
    view = fit_view(motion.vertices, plan.cp.faces, size, reference=plan.cp.vertices_3d)
    colors = sheet_colors_rgb8(plan.cp.face_sheet)
    flat, folded = (
        render_state(motion.vertices[i], plan.cp.faces, size=size, view=view, face_colors=colors)
        for i in (0, -1)
    )
    assert covered(flat).mean() > 0.08
    assert covered(folded).mean() > 0.003
    assert np.abs(flat.astype(int) - folded.astype(int)).sum(axis=-1).astype(bool).mean() > 0.05


def test_red_curve_drawn_only_when_given(plan, motion):
    size = (160, 160)
    carried = curve_in_states(plan.cp, motion, plan.points)
    view = fit_view(motion.vertices, plan.cp.faces, size, reference=plan.cp.vertices_3d)
    colors = sheet_colors_rgb8(plan.cp.face_sheet)
    for s in (0, len(motion.vertices) // 2):
        kw = dict(size=size, view=view, face_colors=colors)
        with_curve = render_state(motion.vertices[s], plan.cp.faces, curve=carried[s], **kw)
        without = render_state(motion.vertices[s], plan.cp.faces, **kw)
        assert red_mask(with_curve).sum() > 50
        assert not red_mask(without).any()


def test_curve_is_carried_along_its_crease(plan, motion):
    cp = plan.cp
    carried = curve_in_states(cp, motion, plan.points)
    assert carried.shape == (len(motion.vertices), *plan.points.shape)
    on_crease = motion.vertices[:, cp.curve_vertices[0]]
    np.testing.assert_allclose(carried, on_crease, atol=1e-6 + plan.folded.closure_error.max())
    designed = Motion(np.zeros(1), cp.vertices_3d[None], np.zeros((1, len(cp.edges))))
    np.testing.assert_allclose(
        curve_in_states(cp, designed, plan.points)[0], plan.points, atol=1e-9
    )


# --- files -------------------------------------------------------------------------------


def test_strip_png(plan, motion, tmp_path):
    path = tmp_path / "strip.png"
    motion_strip_png(plan.cp, motion, path, curve=plan.points, frames=5, tile=(120, 100))
    with Image.open(path) as im:
        assert im.format == "PNG"
        assert im.mode == "RGB"
        assert im.size == (5 * 120, 100 + 20)
        img = np.asarray(im)
    assert red_mask(img).any()
    # Each tile shows a state, and the label band under it has text.
    for i in range(5):
        tile = img[:100, i * 120 + 2 : (i + 1) * 120 - 2]
        label = img[100:, i * 120 + 2 : (i + 1) * 120 - 2]
        assert covered(tile).mean() > 0.002
        assert (label.astype(int).sum(axis=-1) < 300).sum() > 20


def test_strip_frame_count_is_checked(plan, motion, tmp_path):
    for frames in (4, 9):
        with pytest.raises(ValueError, match="5 to 8"):
            motion_strip_png(plan.cp, motion, tmp_path / "x.png", frames=frames)


def test_gif(plan, motion, tmp_path):
    path = tmp_path / "fold.gif"
    motion_gif(plan.cp, motion, path, curve=plan.points, size=(96, 80))
    s = len(motion.vertices)
    with Image.open(path) as im:
        assert im.format == "GIF"
        assert im.size == (96, 80)
        assert im.n_frames == 2 * s - 2
        assert im.info.get("loop") == 0
        durations = []
        for k in range(im.n_frames):
            im.seek(k)
            durations.append(im.info["duration"])
        # flat to folded and back: the first and the most folded state held
        assert durations == [600] + [80] * (s - 2) + [600] + [80] * (s - 2)
        im.seek(0)
        first = np.asarray(im.convert("RGB"))
        im.seek(s - 1)
        last = np.asarray(im.convert("RGB"))
    assert red_mask(first).any()
    assert np.abs(first.astype(int) - last.astype(int)).sum(axis=-1).astype(bool).mean() > 0.03


def test_palette_index_is_quantize_pixel_by_pixel():
    rng = np.random.default_rng(5)
    image = rng.integers(0, 256, (70, 90, 3), dtype=np.uint8)
    image[::3] = BACKGROUND
    palette = pictures._shared_palette(image[::2, ::2].reshape(-1, 3))
    expected = np.asarray(Image.fromarray(image).quantize(palette=palette, dither=0))
    index = pictures._palette_index(image.reshape(-1, 3), palette)
    np.testing.assert_array_equal(index.reshape(70, 90), expected)


def test_gif_frames_are_the_rendered_frames_quantized(plan, motion, tmp_path):
    path = tmp_path / "fold.gif"
    carried = curve_in_states(plan.cp, motion, plan.points)
    framing = pictures.motion_framing(plan.cp, motion, carried)
    motion_gif(plan.cp, motion, path, carried=carried, framing=framing, size=(96, 80))
    view = framing.view((96, 62))
    colors = sheet_colors_rgb8(plan.cp.face_sheet)
    rgb = render.render_states(
        motion.vertices,
        plan.cp.faces,
        size=(96, 62),
        view=view,
        face_colors=colors,
        curves=carried,
        supersample=1,
    )
    with Image.open(path) as im:
        palette = Image.new("P", (1, 1))
        palette.putpalette(im.getpalette())
        for s in (0, 1):  # the first frame whole; the second's changed box
            im.seek(s)
            frame = np.asarray(im.convert("RGB"))[:62]
            want = Image.fromarray(rgb[s]).quantize(palette=palette, dither=0).convert("RGB")
            np.testing.assert_array_equal(frame, np.asarray(want))


def test_files_are_byte_identical(plan, motion, tmp_path):
    for name in ("a", "b"):
        motion_strip_png(
            plan.cp, motion, tmp_path / f"{name}.png", curve=plan.points, tile=(90, 80)
        )
        motion_gif(plan.cp, motion, tmp_path / f"{name}.gif", curve=plan.points, size=(80, 80))
    assert (tmp_path / "a.png").read_bytes() == (tmp_path / "b.png").read_bytes()
    assert (tmp_path / "a.gif").read_bytes() == (tmp_path / "b.gif").read_bytes()


def test_a_curve_carried_once_draws_the_same_pictures(plan, motion, tmp_path):
    carried = curve_in_states(plan.cp, motion, plan.points)
    for name, kw in (("given", dict(curve=plan.points)), ("carried", dict(carried=carried))):
        motion_strip_png(plan.cp, motion, tmp_path / f"{name}.png", tile=(90, 80), **kw)
        motion_gif(plan.cp, motion, tmp_path / f"{name}.gif", size=(80, 80), **kw)
    assert (tmp_path / "given.png").read_bytes() == (tmp_path / "carried.png").read_bytes()
    assert (tmp_path / "given.gif").read_bytes() == (tmp_path / "carried.gif").read_bytes()


# --- the curve's samples -----------------------------------------------------------------


def old_samples(screen: np.ndarray) -> np.ndarray:
    """Every segment's ``ceil(length / 0.5) + 1`` samples, and the last point."""
    a, b = screen[:-1], screen[1:]
    n = np.ceil(np.linalg.norm(b[:, :2] - a[:, :2], axis=1) / 0.5).astype(np.int64) + 1
    seg = np.repeat(np.arange(len(a)), n)
    u = (np.arange(int(n.sum())) - np.repeat(np.cumsum(n) - n, n)) / np.repeat(n, n)
    return np.concatenate([a[seg] + u[:, None] * (b[seg] - a[seg]), screen[-1:]])


def test_a_polyline_coarser_than_half_a_pixel_keeps_every_point():
    rng = np.random.default_rng(2)
    steps = rng.uniform(0.6, 4.0, (2, 30, 3)) * rng.choice([-1, 1], (2, 30, 3))
    screen = np.cumsum(steps, axis=1) + 100.0
    screen[1, 7] = np.nan  # left out, its neighbours joined
    samples, frame = render._curve_samples(screen)
    first = old_samples(screen[0])
    second = old_samples(np.delete(screen[1], 7, axis=0))
    for got, want in ((samples[frame == 0], first), (samples[frame == 1], second)):
        np.testing.assert_array_equal(np.unique(got, axis=0), np.unique(want, axis=0))


def test_a_fine_polyline_is_sampled_by_its_length():
    """5,000 points on a 60 px arc: a few samples per pixel of its length, none more than
    half a pixel from the next, and the stroke as the same arc given by 200 points."""
    u = np.linspace(0, 1, 5000)
    fine = np.column_stack([20 + 60 * np.cos(u), 20 + 60 * np.sin(u), np.zeros_like(u)])
    samples, frame = render._curve_samples(fine[None])
    assert (frame == 0).all() and len(samples) < 500
    order = np.argsort(np.arctan2(samples[:, 1] - 20, samples[:, 0] - 20))
    assert np.linalg.norm(np.diff(samples[order, :2], axis=0), axis=1).max() <= 0.5 + 1e-9
    strokes = []
    for points in (fine, fine[::25]):
        image = np.zeros(100 * 100, dtype=render._PIXEL)
        render._draw_curves(image, np.full(100 * 100, np.inf), points[None], (100, 100), 1.25, 0.0)
        strokes.append((render._unpack(image) == CURVE_COLOR).all(axis=1))
    assert strokes[0].sum() > 120
    assert (strokes[0] != strokes[1]).sum() <= 0.02 * strokes[0].sum()


def test_framing_skips_points_off_the_motion_and_boxes_the_curve():
    """A NaN vertex (a state the solver lost) leaves the box of the others; the curve's
    points widen the box, its NaNs do not; the axes are the points' principal axes."""
    from fabgen.export.camera import fit_framing

    rng = np.random.default_rng(4)
    design, faces = grid_mesh(5, rng)
    states = np.stack([design * [3.0, 1.0, 0.2], design * [3.0, 1.2, 0.1] + 1.0])
    curve = np.stack([design[:6] + 10.0, design[:6] - 10.0])
    clean = fit_framing(states, faces, extra=curve)
    states[1, 3] = np.nan
    curve[0, 2] = np.nan
    lost = fit_framing(states, faces, extra=curve)
    kept = np.delete(states.reshape(-1, 3), len(design) + 3, axis=0)
    cam = np.concatenate([kept, np.delete(curve.reshape(-1, 3), 2, axis=0)]) @ lost.rotation.T
    np.testing.assert_allclose(lost.lo, cam.min(axis=0), atol=1e-12)
    np.testing.assert_allclose(lost.hi, cam.max(axis=0), atol=1e-12)
    np.testing.assert_allclose(np.abs(lost.rotation[0]), [1, 0, 0], atol=0.05)  # widest: x
    assert (clean.lo < clean.hi).all() and np.isfinite(lost.rotation).all()


@pytest.mark.parametrize("radius", [0.875, 1.25, 2.5, 3.3])
def test_disk_pixels_are_the_pixel_centres_within_the_radius(radius):
    """Of samples inside and across the border of 3 frames, every pixel whose centre is
    within ``radius`` (brute force over the whole picture), and no other."""
    width, height = 23, 17
    rng = np.random.default_rng(11)
    samples = np.column_stack([rng.uniform(-4, width + 4, 300), rng.uniform(-4, height + 4, 300)])
    frame = rng.integers(0, 3, 300)
    got = render._disk_pixels(samples, frame, radius, width, height)
    cy, cx = np.mgrid[0:height, 0:width] + 0.5
    d2 = (cx.ravel() - samples[:, :1]) ** 2 + (cy.ravel() - samples[:, 1:]) ** 2
    near = d2 <= radius**2  # (samples, pixels)
    want = (frame[:, None] * (width * height) + np.arange(width * height))[near]
    np.testing.assert_array_equal(np.sort(got), np.sort(want))


def test_face_normals_are_the_mesh_normals_bit_for_bit(plan, motion):
    states = np.asarray(motion.vertices, dtype=float)
    states[1, 0] = np.nan  # a face of a vertex off the motion: NaN normals, as the mesh's
    np.testing.assert_array_equal(
        shading._face_normals(states, plan.cp.faces), face_normals(states, plan.cp.faces)
    )
