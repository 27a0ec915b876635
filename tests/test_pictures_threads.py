"""The pictures drawn in one thread or several: the same pixels, the same bytes."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from fabgen.config import load_config
from fabgen.export import render
from fabgen.export.camera import fit_view
from fabgen.export.carried_curve import curve_in_states
from fabgen.export.pictures import motion_gif, motion_strip_png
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
    carried = curve_in_states(plan.cp, motion, plan.points)
    files = {}
    for n in (1, 2, 3):
        with using_threads(n):
            motion_strip_png(plan.cp, motion, tmp_path / f"{n}.png", carried=carried)
            motion_gif(plan.cp, motion, tmp_path / f"{n}.gif", carried=carried, size=(200, 200))
        files[n] = [(tmp_path / f"{n}.{e}").read_bytes() for e in ("png", "gif")]
    assert files[2] == files[1] and files[3] == files[1]
