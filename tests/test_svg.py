"""Tests of the crease-pattern SVG writer."""

from __future__ import annotations

import re
import shutil
import subprocess
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

from fabgen.export.svg import crease_pattern_svg
from fabgen.geometry.mesh import CreasePattern, edges_of_faces

NS = {"svg": "http://www.w3.org/2000/svg"}
GROUPS = {"M": "mountain", "V": "valley", "B": "border", "F": "flat"}
COLOURS = {"M": "#d62728", "V": "#1f77b4", "B": "#000000"}
DASHES = {"M": "6 2 1 2", "V": "4 2", "B": None, "F": None}


def grid_pattern(nx: int = 2, ny: int = 3, dx: float = 40.0, dy: float = 25.0) -> CreasePattern:
    """An ``nx`` by ``ny`` grid of quads, offset from the origin, with made-up assignments."""
    xs = np.arange(nx + 1) * dx + 5.25
    ys = np.arange(ny + 1) * dy - 12.5
    # Shear the rows so that a left-right or up-down mirror cannot match the input.
    xy = np.array([[x + 3.0 * j, y] for j, y in enumerate(ys) for x in xs])
    idx = np.arange(len(xy)).reshape(ny + 1, nx + 1)
    faces = np.array(
        [
            [idx[j, i], idx[j, i + 1], idx[j + 1, i + 1], idx[j + 1, i]]
            for j in range(ny)
            for i in range(nx)
        ]
    )
    edges, face_edges = edges_of_faces(faces)
    counts = np.bincount(face_edges.ravel(), minlength=len(edges))
    interior = ["M", "V", "F"]
    assignment = np.array(
        ["B" if counts[k] == 1 else interior[k % 3] for k in range(len(edges))], dtype="<U1"
    )
    return CreasePattern(
        vertices_2d=xy,
        vertices_3d=np.column_stack([xy, np.zeros(len(xy))]),
        faces=faces,
        edges=edges,
        assignment=assignment,
        fold_angle=np.zeros(len(edges)),
        curve_vertices=[idx[:, 0].copy()],
        driver_edge=0,
    )


def parse(svg: str) -> ET.Element:
    # ElementTree refuses str input that carries an encoding declaration; bytes are fine.
    return ET.fromstring(svg.encode("utf-8"))


def group(root: ET.Element, gid: str) -> ET.Element:
    found = root.findall(f".//svg:g[@id='{gid}']", NS)
    assert len(found) == 1, f"expected one <g id={gid!r}>, found {len(found)}"
    return found[0]


def lines_of(g: ET.Element) -> np.ndarray:
    """``(k, 4)`` coordinates of the direct ``<line>`` children of a group."""
    return np.array(
        [[float(el.get(a)) for a in ("x1", "y1", "x2", "y2")] for el in g.findall("svg:line", NS)]
    ).reshape(-1, 4)


def canonical(segments: np.ndarray) -> np.ndarray:
    """Segments with their end points in a fixed order, rows sorted, to compare as multisets."""
    a, b = segments[:, :2], segments[:, 2:]
    swap = (a[:, 0] > b[:, 0]) | ((a[:, 0] == b[:, 0]) & (a[:, 1] > b[:, 1]))
    seg = np.where(swap[:, None], np.hstack([b, a]), segments)
    return seg[np.lexsort(seg.T[::-1])]


def test_root_size_is_millimetres_matching_viewbox() -> None:
    root = parse(crease_pattern_svg(grid_pattern(), "grid"))
    assert root.tag == "{http://www.w3.org/2000/svg}svg"
    w, h = root.get("width"), root.get("height")
    assert w.endswith("mm") and h.endswith("mm")
    vb = [float(v) for v in root.get("viewBox").split()]
    assert vb[:2] == [0.0, 0.0]
    assert vb[2] == pytest.approx(float(w[:-2])) and vb[3] == pytest.approx(float(h[:-2]))


def test_every_edge_once_in_its_group_with_style_and_y_flip() -> None:
    cp = grid_pattern()
    root = parse(crease_pattern_svg(cp, "grid"))
    vb = [float(v) for v in root.get("viewBox").split()]

    # The drawing must be the input translated with y negated: 1:1, not mirrored.
    border = lines_of(group(root, "border"))
    xy = cp.vertices_2d
    tx = border[:, [0, 2]].min() - xy[:, 0].min()
    ty = border[:, [1, 3]].max() + xy[:, 1].min()
    page = np.column_stack([xy[:, 0] + tx, ty - xy[:, 1]])
    assert 5.0 <= page[:, 0].min() <= 20.0 and 5.0 <= page[:, 1].min() <= 20.0  # margin
    assert page[:, 0].max() < vb[2] and page[:, 1].max() < vb[3]

    total = 0
    for key, gid in GROUPS.items():
        g = group(root, gid)
        want = np.hstack(
            [page[cp.edges[cp.assignment == key, 0]], page[cp.edges[cp.assignment == key, 1]]]
        )
        got = lines_of(g)
        assert len(got) == len(want) > 0, gid
        np.testing.assert_allclose(canonical(got), canonical(want), atol=1e-3)
        total += len(got)
        if key in COLOURS:
            assert g.get("stroke").lower() == COLOURS[key]
        assert g.get("stroke-dasharray") == DASHES[key]
        assert 0.1 <= float(g.get("stroke-width")) <= 0.5
        for el in g.findall("svg:line", NS):  # the group's style must not be overridden
            assert el.get("stroke") is None and el.get("stroke-dasharray") is None
    assert total == len(cp.edges)
    # No other crease lines anywhere outside the legend and scale bar.
    legend_like = {id(el) for gid in ("legend", "scale-bar") for el in group(root, gid).iter()}
    all_lines = [el for el in root.iter("{http://www.w3.org/2000/svg}line")]
    assert len([el for el in all_lines if id(el) not in legend_like]) == len(cp.edges)


def test_legend_scale_bar_and_title_present() -> None:
    cp = grid_pattern()
    root = parse(crease_pattern_svg(cp, "My pattern"))
    legend = group(root, "legend")
    labels = {t.text for t in legend.iter("{http://www.w3.org/2000/svg}text")}
    assert {"mountain", "valley", "border"} <= labels
    samples = legend.findall(".//svg:line", NS)
    assert len(samples) >= 3
    dashes = {g.get("stroke-dasharray") for g in legend.iter("{http://www.w3.org/2000/svg}g")}
    assert {"6 2 1 2", "4 2"} <= dashes
    for t in root.iter("{http://www.w3.org/2000/svg}text"):
        assert 3.0 <= float(t.get("font-size")) <= 5.0
        assert t.get("font-family") == "sans-serif"

    texts = [t.text for t in root.iter("{http://www.w3.org/2000/svg}text")]
    assert "My pattern" in texts
    assert root.find("svg:title", NS).text == "My pattern"

    # Everything in the footer is below the pattern.
    lowest_crease = lines_of(group(root, "border"))[:, [1, 3]].max()
    for t in legend.iter("{http://www.w3.org/2000/svg}text"):
        assert float(t.get("y")) > lowest_crease


@pytest.mark.parametrize("size", [30.0, 100.0, 250.0, 990.0])
def test_scale_bar_is_round_and_10_to_40_percent_of_width(size: float) -> None:
    cp = grid_pattern(nx=2, ny=1, dx=size / 2, dy=10.0)
    width = np.ptp(cp.vertices_2d[:, 0])
    bar = group(parse(crease_pattern_svg(cp, "t")), "scale-bar")
    label = " ".join(t.text for t in bar.iter("{http://www.w3.org/2000/svg}text"))
    m = re.fullmatch(r"(\d+) mm", label)
    assert m, label
    length = float(m.group(1))
    assert length in (10, 20, 50, 100)
    assert 0.1 * width <= length <= 0.4 * width
    lines = lines_of(bar.find("svg:g", NS))
    longest = np.hypot(lines[:, 2] - lines[:, 0], lines[:, 3] - lines[:, 1]).max()
    assert longest == pytest.approx(length, abs=1e-3)


def test_output_is_deterministic() -> None:
    a = crease_pattern_svg(grid_pattern(), "same")
    b = crease_pattern_svg(grid_pattern(), "same")
    assert a.encode() == b.encode()
    # Plain fixed-point numbers: at most 4 decimals, no exponents, no "-0".
    numeric = ("x1", "y1", "x2", "y2", "x", "y", "font-size", "stroke-width")
    for el in parse(a).iter():
        for name in numeric:
            if el.get(name) is not None:
                assert re.fullmatch(r"-?\d+(\.\d{1,4})?", el.get(name)), el.get(name)
                assert el.get(name) != "-0"


def test_title_is_escaped() -> None:
    title = "a < b & c > \"d\" 'e'"
    svg = crease_pattern_svg(grid_pattern(), title)
    assert "a < b" not in svg and "&lt;" in svg and "&amp;" in svg
    root = parse(svg)
    assert root.find("svg:title", NS).text == title
    assert title in [t.text for t in root.iter("{http://www.w3.org/2000/svg}text")]


def test_control_characters_in_title_do_not_break_the_document() -> None:
    root = parse(crease_pattern_svg(grid_pattern(), "bad\x00\x07title"))
    assert root.find("svg:title", NS).text == "badtitle"


def test_unknown_assignment_is_refused() -> None:
    cp = grid_pattern()
    bad = cp.assignment.copy()
    bad[0] = "U"
    cp = CreasePattern(
        vertices_2d=cp.vertices_2d,
        vertices_3d=cp.vertices_3d,
        faces=cp.faces,
        edges=cp.edges,
        assignment=bad,
        fold_angle=cp.fold_angle,
        curve_vertices=cp.curve_vertices,
        driver_edge=0,
    )
    with pytest.raises(ValueError, match="U"):
        crease_pattern_svg(cp, "t")


def _renderer() -> list[str] | None:
    if shutil.which("rsvg-convert"):
        return ["rsvg-convert"]
    for chromium in ("/usr/bin/chromium", shutil.which("chromium")):
        if chromium and Path(chromium).exists():
            return [chromium]
    return None


def test_renders_to_png(tmp_path: Path) -> None:
    tool = _renderer()
    if tool is None:
        pytest.skip("neither rsvg-convert nor /usr/bin/chromium is installed")
    svg_path = tmp_path / "cp.svg"
    png_path = tmp_path / "cp.png"
    svg_path.write_text(crease_pattern_svg(grid_pattern(), "render <test>"), encoding="utf-8")
    if tool[0] == "rsvg-convert":
        cmd = [*tool, "-b", "white", "-o", str(png_path), str(svg_path)]
    else:
        cmd = [
            *tool,
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            f"--screenshot={png_path}",
            "--window-size=800,800",
            svg_path.as_uri(),
        ]
    subprocess.run(cmd, check=True, capture_output=True, timeout=120)
    data = png_path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 1000
    if tool[0] == "rsvg-convert":
        # rsvg renders at 96 px per inch: the mm size must come through.
        w_px, h_px = int.from_bytes(data[16:20], "big"), int.from_bytes(data[20:24], "big")
        root = parse(svg_path.read_text(encoding="utf-8"))
        assert w_px == pytest.approx(float(root.get("width")[:-2]) / 25.4 * 96, abs=2)
        assert h_px == pytest.approx(float(root.get("height")[:-2]) / 25.4 * 96, abs=2)
