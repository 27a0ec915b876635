"""``report.html``'s 3D view tools in headless Chromium: mountain/valley, thick panels, STL.

``tests/js/viewer_tools.mjs`` moves the slider to a stored state, toggles the mountain/valley
colours and the thick panels (the drawing must change, and change back), and downloads "STL of
this state" with the thick panels off and on. The STL files are read with trimesh and
compared with the FOLD frame at that fold angle: the thin panels are its faces, the thick
ones the panels as made moved by each face's rigid motion (fabgen's own Kabsch,
:func:`fabgen.fabrication.panels.face_transforms`). Needs node, playwright-core in tests/js
and Chromium; skipped without them only when ``CI`` is not set (as test_report_html.py).
"""

from __future__ import annotations

import json
import re
import subprocess
from pathlib import Path

import numpy as np
import pytest
import trimesh
from test_report_html import SCRIPT, browser  # noqa: F401  (the fixture)

from fabgen.cli import main
from fabgen.export.html import report_html
from fabgen.export.viewer_data import read_page_data
from fabgen.fabrication.panels import HEX_TRIANGLES, face_transforms

ROOT = Path(__file__).resolve().parents[1]
TOOLS = SCRIPT.parent / "viewer_tools.mjs"
STL_TOL_MM = 5e-3  # float32 in the STL (~1e-5 mm at 100 mm), 1e-4 mm rounding in the page
MIN_DIFFER = 0.002  # share of the view's pixels a toggle must change


def _blob(page: str) -> dict:
    return read_page_data(page)


@pytest.fixture(scope="module")
def made(tmp_path_factory) -> tuple[Path, dict, dict]:
    """``fabgen make`` with the page (so with the thick panels), its FOLD and page data."""
    out = tmp_path_factory.mktemp("viewer")
    cfg = ROOT / "configs" / "helix_strip.yaml"
    assert main(["make", str(cfg), "-o", str(out), "-q", "--formats", "fold,svg,json,html"]) == 0
    doc = json.loads((out / "helix_strip.fold").read_text(encoding="utf-8"))
    return out, doc, _blob((out / "report.html").read_text(encoding="utf-8"))


def test_the_page_carries_creases_and_panels(made):
    _, doc, data = made
    kinds = doc["edges_assignment"]
    assert len(data["creases"]) == sum(k in "MV" for k in kinds)
    for a, b, s in data["creases"]:
        i = doc["edges_vertices"].index([a, b])
        assert s == {"V": 1, "M": -1}[kinds[i]]
    corners = np.array(data["panels"]["corners"]).reshape(-1, 8, 3)
    assert corners.shape[0] == len(doc["faces_vertices"])
    assert np.all(corners[:, :4, 2] == 0) and np.all(corners[:, 4:, 2] < 0)  # front z = 0


def test_without_panels_the_thick_toggle_is_disabled(made):
    out, doc, _ = made
    report = json.loads((out / "report.json").read_text(encoding="utf-8"))
    page = report_html(doc, report, "<svg/>", "", [])
    assert _blob(page)["panels"] is None
    assert re.search(r'<input type="checkbox"\s+id="fg-thick" disabled>', page)
    with pytest.raises(ValueError, match="faces, 8, 3"):
        report_html(doc, report, "<svg/>", "", [], panels=np.zeros((2, 8, 3)))


def _drive(browser, page: Path, angle: float, shots: Path) -> dict:  # noqa: F811
    node, chromium = browser
    proc = subprocess.run(
        [node, str(TOOLS), str(page), str(shots), f"{angle:.1f}", chromium],
        capture_output=True,
        text=True,
        timeout=180,
        check=False,
    )
    assert proc.returncode == 0, f"viewer_tools.mjs exit {proc.returncode}:\n{proc.stderr}"
    return json.loads(proc.stdout.strip().splitlines()[-1])


def test_toggles_and_stl_of_the_state_on_the_slider(made, browser, tmp_path):  # noqa: F811
    out, doc, data = made
    frames = doc["file_frames"]
    k = len(frames) // 3  # a motion state, far from the designed one
    stored = frames[k]["fabgen:fold_angle"]
    r = _drive(browser, out / "report.html", stored, tmp_path)
    assert r["pageErrors"] == [] and r["consoleErrors"] == [] and r["blocked"] == []
    assert r["toggles"] == {
        "mv": True,
        "thick": True,
        "thickEnabled": True,
        "stl": "STL of this state",
        "hasPanels": True,
    }
    # the slider (step 0.1) snaps to the stored state; the STL is the frame nearest it
    shown = [abs(f["fabgen:fold_angle"] - r["angle"]) for f in frames]
    nearest = int(np.argmin(shown))
    assert r["angle"] == pytest.approx(stored, abs=1e-6) and nearest == k  # page: 1e-6 deg
    frame = np.array(frames[nearest]["vertices_coords"])
    assert r["mvDiff"]["differFraction"] > MIN_DIFFER and r["mvDiff"]["redB"] > r["mvDiff"]["redA"]
    assert r["thickDiff"]["differFraction"] > MIN_DIFFER
    assert r["offAgainDiff"]["differFraction"] == 0  # off draws as before

    faces = doc["faces_vertices"]
    thin = trimesh.load(tmp_path / "thin.stl", file_type="stl", process=False)
    fans = [[f[0], f[m], f[m + 1]] for f in faces for m in range(1, len(f) - 1)]
    assert len(thin.faces) == len(fans)
    assert np.abs(thin.triangles - frame[np.array(fans)]).max() < STL_TOL_MM

    thick = trimesh.load(tmp_path / "thick.stl", file_type="stl", process=False)
    assert len(thick.faces) == 12 * len(faces)
    corners = np.array(data["panels"]["corners"]).reshape(-1, 8, 3)
    cp = np.array(data["panels"]["cp"]).reshape(-1, 2)
    rot, t = face_transforms(cp, np.array(faces), frame[None])
    placed = np.einsum("fij,fkj->fki", rot[0], corners) + t[0][:, None, :]
    got = thick.triangles.reshape(len(faces), 12, 3, 3)
    quads = np.array([[0, 1, 2, 3], [4, 7, 6, 5], [0, 4, 5, 1], [1, 5, 6, 2], [2, 6, 7, 3],
                      [3, 7, 4, 0]])  # fmt: skip
    fan = np.concatenate([quads[:, [0, 1, 2]], quads[:, [0, 2, 3]]], axis=1).reshape(12, 3)
    assert np.abs(got - placed[:, fan]).max() < STL_TOL_MM
    # outward triangles: the same volume as the panels as made (rigid motions keep it)
    tri = corners[:, HEX_TRIANGLES]
    made_volume = np.linalg.det(tri).sum() / 6
    assert made_volume > 0 and thick.volume == pytest.approx(made_volume, rel=1e-4)
    assert r["thinName"] == f"helix_strip_{r['angle']:.1f}deg.stl"
    assert r["thickName"] == f"helix_strip_{r['angle']:.1f}deg_thick.stl"
