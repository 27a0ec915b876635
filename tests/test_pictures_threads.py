"""The pictures drawn in one thread or several: the same pixels, the same bytes."""

from __future__ import annotations

import threading
from contextlib import contextmanager
from pathlib import Path

import numpy as np
import pytest

from fabgen.config import load_config
from fabgen.export import pictures, render
from fabgen.export.camera import fit_framing, fit_view
from fabgen.export.carried_curve import curve_in_states
from fabgen.export.pictures import motion_gif, motion_pictures, motion_strip_png
from fabgen.fabrication.threads import using_threads
from fabgen.geometry.mesh import Motion
from fabgen.palette import sheet_colors_rgb8
from fabgen.pipeline import build

CONFIGS = Path(__file__).resolve().parents[1] / "configs"


@pytest.fixture(scope="module")
def plan():
    return build(load_config(CONFIGS / "helix_strip.yaml"))


@pytest.fixture(scope="module")
def motion(plan) -> Motion:
    """Every third state of the helix motion (8 states), to keep the tests fast."""
    m = plan.folded.motion
    return Motion(m.driver_angle[::3], m.vertices[::3], m.fold_angle[::3])


@pytest.mark.parametrize("ss", [1, 2])
def test_drawn_pixels_are_the_same_in_any_number_of_threads(plan, motion, ss, monkeypatch):
    # groups of 3, 3 and 2 states: shared out unevenly among 2 threads, one each among 3
    monkeypatch.setattr(render, "_GROUP_PIXELS", 3 * 90 * 70 * ss * ss)
    monkeypatch.setattr(render, "_THREADED_TRIANGLES", 0)  # threads on a small mesh too
    size = (90, 70)
    carried = curve_in_states(plan.cp, motion, plan.points)
    view = fit_view(motion.vertices, plan.cp.faces, size, reference=plan.cp.vertices_3d)
    kw = dict(size=size, view=view, face_colors=sheet_colors_rgb8(plan.cp.face_sheet))
    got = []
    for n in (1, 2, 3, 4):
        with using_threads(n):
            got.append(render.drawn_pixels(motion.vertices, plan.cp.faces, curves=carried, **kw))
    for pix, rgb in got[1:]:
        np.testing.assert_array_equal(pix, got[0][0])  # in the same order, too
        np.testing.assert_array_equal(rgb, got[0][1])
    assert len(np.unique(got[0][0] // (size[0] * size[1]))) == len(motion.vertices)


def test_pictures_are_the_same_bytes_in_any_number_of_threads(plan, motion, tmp_path, monkeypatch):
    monkeypatch.setattr(render, "_GROUP_PIXELS", 1 << 16)  # several groups for each picture
    monkeypatch.setattr(render, "_THREADED_TRIANGLES", 0)
    carried = curve_in_states(plan.cp, motion, plan.points)
    files = {}
    for n in (1, 2, 3):
        with using_threads(n):
            motion_strip_png(plan.cp, motion, tmp_path / f"{n}.png", carried=carried)
            motion_gif(plan.cp, motion, tmp_path / f"{n}.gif", carried=carried, size=(200, 200))
        files[n] = [(tmp_path / f"{n}.{e}").read_bytes() for e in ("png", "gif")]
    assert files[2] == files[1] and files[3] == files[1]


def test_motion_pictures_are_the_pictures_one_after_the_other(plan, motion, tmp_path, monkeypatch):
    monkeypatch.setattr(pictures, "_THREADED_WORK", 0)  # threads on a small motion too
    carried = curve_in_states(plan.cp, motion, plan.points)
    with using_threads(1):
        motion_strip_png(plan.cp, motion, tmp_path / "alone.png", carried=carried)
        motion_gif(plan.cp, motion, tmp_path / "alone.gif", carried=carried)
    expected = [(tmp_path / f"alone.{e}").read_bytes() for e in ("png", "gif")]
    for n in (1, 2, 3):
        timed = []

        @contextmanager
        def timer(key: str, timed: list = timed):
            timed.append((key, threading.current_thread() is threading.main_thread()))
            yield

        paths = {e: tmp_path / f"{n}.{e}" for e in ("png", "gif")}
        with using_threads(n):
            motion_pictures(plan.cp, motion, paths, curve=lambda: plan.points, timer=timer)
        assert [paths[e].read_bytes() for e in ("png", "gif")] == expected
        assert sorted(timed) == [("gif", True), ("png", n == 1)]  # the PNG beside the GIF
    for e in ("png", "gif"):  # either alone
        with using_threads(2):
            motion_pictures(plan.cp, motion, {e: tmp_path / f"one.{e}"}, curve=lambda: plan.points)
        assert (tmp_path / f"one.{e}").read_bytes() == expected[e == "gif"]


def test_a_framing_including_a_curve_is_the_framing_fitted_with_it(plan, motion):
    carried = curve_in_states(plan.cp, motion, plan.points)
    carried[1, 3] = np.nan  # a point off the picture: left out of the box
    kw = dict(reference=plan.cp.vertices_3d)
    whole = fit_framing(motion.vertices, plan.cp.faces, extra=carried, **kw)
    part = fit_framing(motion.vertices, plan.cp.faces, **kw).including(carried)
    for a, b in ((whole.rotation, part.rotation), (whole.lo, part.lo), (whole.hi, part.hi)):
        np.testing.assert_array_equal(a, b)
    far = fit_framing(motion.vertices, plan.cp.faces, **kw).including(carried + 1e3)
    assert (far.lo <= whole.lo).all() and (far.hi >= whole.hi).all()
    assert (far.hi - far.lo).max() > (whole.hi - whole.lo).max() + 100


def test_a_failing_picture_stops_the_others(plan, motion, tmp_path, monkeypatch):
    def broken(*args, **kwargs):
        raise RuntimeError("no strip")

    monkeypatch.setattr(pictures, "motion_strip_png", broken)
    monkeypatch.setattr(pictures, "_THREADED_WORK", 0)
    paths = {e: tmp_path / f"x.{e}" for e in ("png", "gif")}
    with using_threads(2), pytest.raises(RuntimeError, match="no strip"):
        motion_pictures(plan.cp, motion, paths, curve=lambda: plan.points)


def test_a_small_motion_is_drawn_in_one_thread(plan, motion, tmp_path):
    where = []

    @contextmanager
    def timer(key: str):
        where.append(threading.current_thread() is threading.main_thread())
        yield

    paths = {e: tmp_path / f"x.{e}" for e in ("png", "gif")}
    with using_threads(2):
        motion_pictures(plan.cp, motion, paths, curve=lambda: plan.points, timer=timer)
    assert where == [True, True]


def test_a_colour_table_made_once_draws_the_same_pixels(plan, motion, monkeypatch):
    monkeypatch.setattr(render, "_GROUP_PIXELS", 3 * 90 * 70)  # groups of 3 states
    size = (90, 70)
    view = fit_view(motion.vertices, plan.cp.faces, size, reference=plan.cp.vertices_3d)
    colors = sheet_colors_rgb8(plan.cp.face_sheet)
    kw = dict(size=size, view=view, face_colors=colors, supersample=1)
    lut = render.face_lut(motion.vertices, plan.cp.faces, view.rotation, colors)
    assert lut.shape == (len(motion.vertices), 1 + 2 * len(plan.cp.faces), 3)
    one = render.face_lut(motion.vertices[2:3], plan.cp.faces, view.rotation, colors)
    np.testing.assert_array_equal(one, lut[2:3])  # each state's rows its own
    made = render.render_states(motion.vertices, plan.cp.faces, **kw)
    given = render.render_states(motion.vertices, plan.cp.faces, lut=lut, **kw)
    np.testing.assert_array_equal(made, given)
    dark = render.render_states(motion.vertices, plan.cp.faces, lut=lut // 2, **kw)
    assert not np.array_equal(dark, made)  # the table given is the one used
