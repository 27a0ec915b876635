"""The laser sheets with their panels' kerf offsets in threads: the bytes of one thread."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import shapely

from fabgen.config import load_config
from fabgen.export import sheet_drawing
from fabgen.export.dxf import write_laser_files
from fabgen.export.sheet_layout import laser_layout
from fabgen.fabrication.made import as_made
from fabgen.fabrication.panels import panel_solids
from fabgen.fabrication.threads import using_threads
from fabgen.pipeline import build

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.parametrize("hinge", ["membrane", "none"])
def test_threads_write_the_bytes_of_one(tmp_path, monkeypatch, hinge):
    plan = build(load_config(ROOT / "configs" / "bspline_tessellation.yaml"))
    fab = plan.loaded.config.fabrication
    panels = as_made(panel_solids(plan.cp, plan.cp.fold_angle, 1.0, fab.hinge_gap), hinge)
    layout = laser_layout(plan.cp, fab.sheet, fab.kerf, hinge, fab.labels, panels)
    # blocks of a few panels, so that this small pattern is split between the threads
    monkeypatch.setattr(sheet_drawing, "_OFFSET_BLOCK", 3)
    splits = []
    run_parts = sheet_drawing.run_parts
    monkeypatch.setattr(
        sheet_drawing, "run_parts", lambda w, p: splits.append(len(p)) or run_parts(w, p)
    )
    seen = {}
    for n in (1, 2, 3):
        out = tmp_path / f"t{n}"
        out.mkdir()
        with using_threads(n):
            files = write_laser_files(
                out, plan.cp, layout, "t", hinge=hinge, labels=fab.labels, panels=panels
            )
        seen[n] = {p.name: p.read_bytes() for p in files}
    assert seen[1] and 2 in splits and 3 in splits  # the offsets were split
    assert seen[2] == seen[1] and seen[3] == seen[1]


def test_kerf_backs_split_gives_the_polygons_of_one(monkeypatch):
    rng = np.random.default_rng(5)
    rings = np.array([[0, 0], [10, 0], [10, 7], [0, 7]], float) + rng.uniform(0, 50, (40, 1, 2))
    whole = sheet_drawing._kerf_backs(rings, 0.2, True)
    monkeypatch.setattr(sheet_drawing, "_OFFSET_BLOCK", 4)
    for n in (2, 3, 4):
        with using_threads(n):
            split = sheet_drawing._kerf_backs(rings, 0.2, True)
        assert len(split) == len(whole)
        assert shapely.to_wkb(split).tolist() == shapely.to_wkb(whole).tolist(), n
