"""The parts list's entries: every listed panel's neighbours, as one panel at a time."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from fabgen.config import load_config
from fabgen.export.sheet_panels import listed_entries
from fabgen.geometry.mesh import topology
from fabgen.pipeline import build

ROOT = Path(__file__).resolve().parents[1]


def _one_by_one(faces, on_panel, topo):
    """Per listed panel: its neighbours across interior creases, ascending, the engraved
    ones only where it has any."""
    engraved = set(faces[on_panel].tolist())
    out = []
    for f in faces[~on_panel].tolist():
        across = set()
        for e in topo.face_edges[f].tolist():
            if topo.interior_edge[e]:
                left, right = int(topo.left_face[e]), int(topo.right_face[e])
                across.add(right if left == f else left)
        shown = sorted(g for g in across if g in engraved)
        out.append((f, tuple(shown or sorted(across))))
    return out


@pytest.mark.parametrize("config", ["bspline_tessellation", "helix_cellular"])
def test_entries_name_the_panels_across(config):
    cp = build(load_config(ROOT / "configs" / f"{config}.yaml")).cp
    topo = topology(cp.faces, cp.n_vertices)
    rng = np.random.default_rng(7)
    for share in (0.0, 0.3, 0.9, 1.0):
        faces = np.sort(rng.choice(cp.n_faces, max(1, cp.n_faces * 2 // 3), replace=False))
        on_panel = rng.random(len(faces)) < share
        point = rng.uniform(0, 100, (len(faces), 2))
        got = listed_entries(faces, on_panel, point, topo)
        assert [(e.id, e.neighbours) for e in got] == _one_by_one(faces, on_panel, topo)
        assert np.array_equal(np.reshape([e.point for e in got], (-1, 2)), point[~on_panel])
        assert all(type(g) is int for e in got for g in (e.id, *e.neighbours))
