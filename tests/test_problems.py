"""Refusals located in space, through the CLI: the xyz, curve parameter and governing inputs
printed under a refusal, and the ``<name>_problem.svg`` picture written beside the results.

Every curve is generated here (seeded random B-splines and polylines, wavy enough to be
refused); every figure the CLI prints is recomputed independently (scipy's B-splines, arc
lengths of the given points), and the picture is read back by rsvg-convert and as XML.
"""

from __future__ import annotations

import re
import shutil
import subprocess
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest
from scipy.interpolate import BSpline

from fabgen.cli import main
from fabgen.config import load_config
from fabgen.geometry.errors import GeometryError
from fabgen.geometry.locate import face_span
from fabgen.pipeline import build_pattern, sampled_curve

NS = {"svg": "http://www.w3.org/2000/svg"}
FIRST = re.compile(r"first bad sample (\d+): xyz \(([^)]*)\) mm, (.*)")
LAST = re.compile(r"last bad sample (\d+): xyz \(([^)]*)\) mm, (.*)")
WHERE = re.compile(r"where: crease vertices (\d+) to (\d+) \(samples \d+ to \d+ of (\d+)\)")
AT_VERTEX = re.compile(r"at crease vertex (\d+) ")

GOOD = """\
name: {name}
curve:
  type: helix
  radius: 60
  pitch: 40
  samples: 12
pattern:
  type: strip
  fold_angle: 90
  width: 10
motion:
  steps: 4
output:
  formats: [fold, svg, json]
"""


@pytest.fixture(autouse=True)
def _in_tmp(tmp_path: Path, monkeypatch) -> None:
    """Default output folders (``output/<name>``) land in the test's own folder."""
    monkeypatch.chdir(tmp_path)


def _config(kind: str, pts: np.ndarray, extra: str = "", name: str = "wavy") -> str:
    """A tessellation config on a curve through (or controlled by) ``pts``."""
    key = {"bspline": "control_points", "polyline": "points"}[kind]
    rows = "\n".join(f"    - [{x:.3f}, {y:.3f}, {z:.3f}]" for x, y, z in pts)
    return (
        f"name: {name}\n# a generated wavy curve\ncurve:\n  type: {kind}\n{extra}"
        f"  {key}:\n{rows}\npattern:\n  type: tessellation\n  fold_angle: 90\n"
        "motion:\n  steps: 4\noutput:\n  formats: [fold, svg, json]\n"
    )


def _ruling_span(path: Path) -> tuple[int, int] | None:
    """The span of the config's refusal for its rulings (the refusal these tests locate)."""
    loaded = load_config(path)
    try:
        sampled = sampled_curve(loaded)
        build_pattern(loaded, sampled.points, sampled.tangents)
    except GeometryError as err:
        return err.span if err.key == "pattern.fold_angle" else None
    return None


def _wavy(tmp_path: Path, seed: int, kind: str, n: int, extra: str = "") -> tuple[Path, np.ndarray]:
    """The first seeded random curve (from ``seed`` on) refused for its rulings over less
    than half its length: points on a helix, one of them pushed off it at random."""
    rng = np.random.default_rng(seed)
    path = tmp_path / "wavy.yaml"
    for _ in range(50):
        t = np.linspace(0.0, 2.4 * np.pi, n)
        pts = np.column_stack([60 * np.cos(t), 60 * np.sin(t), 80 * t / (2 * np.pi)])
        k = rng.integers(n // 3, n - n // 3)
        pts[k] += rng.normal(0.0, 25.0, 3)
        pts = np.round(pts, 3)
        path.write_text(_config(kind, pts, extra), encoding="utf-8")
        span = _ruling_span(path)
        if span is not None and span[1] - span[0] < 0.5 * len(
            sampled_curve(load_config(path)).points
        ):
            return path, pts
    raise AssertionError("no generated curve was refused")  # pragma: no cover


def _run(capsys, *args: str) -> tuple[int, str]:
    code = main([str(a) for a in args])
    return code, capsys.readouterr().err


def _parsed(err: str) -> dict:
    """The located refusal as the CLI printed it."""
    where = WHERE.search(err)
    first, last = FIRST.search(err), LAST.search(err)
    assert where and first and last, err

    def xyz(m):
        return np.array([float(v) for v in m.group(2).split(",")])

    return {
        "span": (int(where.group(1)), int(where.group(2))),
        "segments": int(where.group(3)),
        "samples": (int(first.group(1)), int(last.group(1))),
        "xyz": (xyz(first), xyz(last)),
        "param": (first.group(3), last.group(3)),
    }


def _clamped_knots(n: int, degree: int) -> np.ndarray:
    inner = np.linspace(0.0, 1.0, n - degree + 1)
    return np.concatenate([np.zeros(degree), inner, np.ones(degree)])


def _arc_length(curve: BSpline, u: float, n: int = 200_001) -> tuple[float, float]:
    """Arc length of a scipy spline from 0 to ``u``, and in all (dense chords)."""
    t = np.linspace(0.0, 1.0, n)
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(curve(t), axis=0), axis=1))])
    return float(np.interp(u, t, s)), float(s[-1])


@pytest.mark.parametrize("seed,degree", [(3, 3), (11, 5), (27, 3)])
def test_bspline_refusal_gives_points_parameters_and_control_points(
    tmp_path: Path, capsys, seed: int, degree: int
) -> None:
    n = 12
    path, ctrl = _wavy(tmp_path, seed, "bspline", n, f"  degree: {degree}\n  samples: 60\n")
    code, err = _run(capsys, "check", path)
    assert code == 2
    got = _parsed(err)
    # the span starts at the ruling the message names
    assert int(AT_VERTEX.search(err).group(1)) == got["span"][0] == got["samples"][0]
    assert got["span"][0] <= got["span"][1] <= got["segments"] == 60
    knots = _clamped_knots(n, degree)
    curve = BSpline(knots, ctrl, degree)
    us = []
    for i in range(2):
        u = float(re.fullmatch(r"u ([0-9.]+)", got["param"][i]).group(1))
        us.append(u)
        # the printed point is the spline at the printed u ...
        np.testing.assert_allclose(got["xyz"][i], curve(u), atol=2e-3 + 1e-4 * np.ptp(ctrl))
        # ... and that u is the sample's: its arc length is (sample / samples) of the whole
        s, total = _arc_length(curve, u)
        assert s == pytest.approx(got["samples"][i] / 60 * total, abs=1e-3 * total)
    # the control points listed are exactly those whose basis is nonzero over [u0, u1]
    u_dense = np.union1d(np.linspace(us[0], us[1], 4001), us)
    basis = BSpline.design_matrix(np.clip(u_dense, 0, 1), knots, degree).toarray()
    expected = sorted(np.flatnonzero((basis > 0).any(axis=0)).tolist())
    assert 0 < len(expected) < n  # the bad stretch is local: so is what governs it
    listed = re.search(
        r"governed by control points ([\d, ]+)(?: and \d+ more)? of curve.control_points", err
    )
    assert [int(v) for v in listed.group(1).split(",")] == expected
    # each listed with its coordinates and its line in the file
    lines = path.read_text().splitlines()
    for j in expected:
        m = re.search(rf"curve.control_points\[{j}\] = \[([^\]]*)\] \((.*):(\d+)\)", err)
        assert m, err
        np.testing.assert_allclose([float(v) for v in m.group(1).split(",")], ctrl[j])
        assert [f"{v:.3f}" for v in ctrl[j]] == re.findall(r"-?\d+\.\d+", lines[int(m[3]) - 1])


@pytest.mark.parametrize("seed", [5, 8])
def test_polyline_refusal_gives_given_points_and_arc_length(
    tmp_path: Path, capsys, seed: int
) -> None:
    path, pts = _wavy(tmp_path, seed, "polyline", 14)
    code, err = _run(capsys, "check", path)
    assert code == 2
    got = _parsed(err)
    s_given = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))])
    for i in range(2):
        k = got["samples"][i]
        np.testing.assert_allclose(got["xyz"][i], pts[k], atol=1e-3)  # the given point itself
        s = float(re.fullmatch(r"arc length ([0-9.]+) mm", got["param"][i]).group(1))
        assert s == pytest.approx(s_given[k], abs=2e-3)
    listed = re.search(r"governed by points ([\d, ]+)(?: and \d+ more)? of curve.points", err)
    lo, hi = max(got["samples"][0] - 1, 0), min(got["samples"][1] + 1, len(pts) - 1)
    assert [int(v) for v in listed.group(1).split(",")][:8] == list(range(lo, hi + 1))[:8]


def test_resampled_polyline_refusal_lies_on_the_polyline(tmp_path: Path, capsys) -> None:
    path, pts = _wavy(tmp_path, 2, "polyline", 10, "  samples: 70\n")
    code, err = _run(capsys, "check", path)
    assert code == 2
    got = _parsed(err)
    s_given = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))])
    for i in range(2):
        s = float(re.fullmatch(r"arc length ([0-9.]+) mm", got["param"][i]).group(1))
        assert s == pytest.approx(got["samples"][i] / 70 * s_given[-1], abs=2e-3)
        on = [np.interp(s, s_given, pts[:, k]) for k in range(3)]
        np.testing.assert_allclose(got["xyz"][i], on, atol=2e-3)
    listed = re.search(r"governed by points ([\d, ]+)(?: and \d+ more)? of curve.points", err)
    given = [int(v) for v in listed.group(1).split(",")]
    s0, s1 = (float(p.split()[2]) for p in got["param"])
    # the given points listed are those of the segments the bad stretch lies on
    seg = np.flatnonzero((s_given[1:] >= s0) & (s_given[:-1] <= s1))
    assert given[:8] == list(range(seg[0], seg[-1] + 2))[:8]


def test_csv_refusal_names_the_rows(tmp_path: Path, capsys) -> None:
    path, pts = _wavy(tmp_path, 5, "polyline", 14)
    rows = ["x,y,z", "# generated"] + [f"{x:.3f},{y:.3f},{z:.3f}" for x, y, z in pts]
    (tmp_path / "pts.csv").write_text("\n".join(rows) + "\n", encoding="utf-8")
    path.write_text(
        "name: wavy\ncurve:\n  type: csv\n  path: pts.csv\n"
        "pattern:\n  type: tessellation\n  fold_angle: 90\n",
        encoding="utf-8",
    )
    code, err = _run(capsys, "check", path)
    assert code == 2
    got = _parsed(err)
    m = re.search(r"governed by the CSV rows (.*) \(move these points\)", err)
    cited = m.group(1).split(", ")
    lines = (tmp_path / "pts.csv").read_text().splitlines()
    first_cited = cited[0]
    name, line = first_cited.rsplit(":", 1)
    assert name == "pts.csv"
    # the first row cited is the given point before the first bad sample
    k = max(got["samples"][0] - 1, 0)
    assert lines[int(line) - 1] == f"{pts[k][0]:.3f},{pts[k][1]:.3f},{pts[k][2]:.3f}"


def _svg(path: Path) -> ET.Element:
    """The picture, rendered by rsvg-convert (if installed) and parsed as XML."""
    if shutil.which("rsvg-convert"):
        png = path.with_suffix(".png")
        subprocess.run(["rsvg-convert", "-o", str(png), str(path)], check=True, timeout=60)
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        png.unlink()
    return ET.parse(path).getroot()


def test_problem_svg_marks_the_region_and_governing_points(tmp_path: Path, capsys) -> None:
    path, ctrl = _wavy(tmp_path, 3, "bspline", 12, "  samples: 60\n")
    out = tmp_path / "out"
    code, err = _run(capsys, "check", path)
    assert code == 2
    got = _parsed(err)
    picture = load_config(path).output_dir / "wavy_problem.svg"
    assert f"picture of the problem: {picture}" in err
    root = _svg(picture)
    assert root.get("data-key") == "pattern.fold_angle"
    assert (int(root.get("data-first")), int(root.get("data-last"))) == got["samples"]
    listed = re.search(r"governed by control points ([\d, ]+) of", err).group(1)
    assert root.get("data-governing").split() == listed.replace(",", "").split()
    bad = root.findall(".//svg:g[@class='bad']", NS)
    assert sorted(g.get("id") for g in bad) == ["bad-xy", "bad-xz", "bad-yz"]
    span = got["samples"][1] - got["samples"][0] + 1
    for g in bad:
        assert len(g.find("svg:polyline", NS).get("points").split()) == span
        marks = [int(c.get("data-sample")) for c in g.findall("svg:circle", NS)]
        assert marks == list(got["samples"])
    assert "pattern.fold_angle" in root.find("svg:title", NS).text
    # the same refusal through make, into another folder: the same bytes
    assert _run(capsys, "make", path, "-o", out)[0] == 2
    assert (out / "wavy_problem.svg").read_bytes() == picture.read_bytes()


def test_refused_build_keeps_earlier_results_and_quiet_writes_nothing(
    tmp_path: Path, capsys
) -> None:
    out = tmp_path / "out"
    good = tmp_path / "good.yaml"
    good.write_text(GOOD.format(name="wavy"), encoding="utf-8")
    assert _run(capsys, "make", good, "-o", out)[0] == 0
    (out / "notes.txt").write_text("mine", encoding="utf-8")
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    path, _ = _wavy(tmp_path, 11, "bspline", 12, "  samples: 60\n")
    for command in ("make", "check"):
        args = [command, path, "-q"] + (["-o", out] if command == "make" else [])
        assert _run(capsys, *args)[0] == 2
        assert {p.name: p.read_bytes() for p in out.iterdir()} == before
    assert not load_config(path).output_dir.exists()  # check -q wrote nothing either
    assert _run(capsys, "make", path, "-o", out)[0] == 2
    after = {p.name: p.read_bytes() for p in out.iterdir()}
    assert set(after) == set(before) | {"wavy_problem.svg"}
    assert all(after[n] == before[n] for n in before)
    # a later successful build leaves no stale picture
    assert _run(capsys, "make", good, "-o", out)[0] == 0
    assert not (out / "wavy_problem.svg").exists()


def test_refusal_without_a_place_still_gets_the_curve(tmp_path: Path, capsys) -> None:
    path = tmp_path / "small.yaml"
    path.write_text(
        "name: small\ncurve:\n  type: helix\n  radius: 40\n  pitch: 30\n  samples: 12\n"
        "pattern:\n  type: strip\n  fold_angle: 90\n  width: 10\nmotion:\n  steps: 4\n"
        "fabrication:\n  sheet: [8, 8]\noutput:\n  formats: [dxf]\n",
        encoding="utf-8",
    )
    code, err = _run(capsys, "make", path, "-o", tmp_path / "out")
    assert code == 2
    assert "fabrication.sheet" in err and "no one place on the curve" in err
    root = _svg(tmp_path / "out" / "small_problem.svg")
    assert root.get("data-key") == "fabrication.sheet"
    assert root.findall(".//svg:g[@class='bad']", NS) == []
    assert len(root.findall(".//svg:polyline[@class='curve']", NS)) == 3
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == ["small_problem.svg"]


@pytest.mark.parametrize("seed", range(4))
def test_face_span_is_the_column_along_the_curve(seed: int, tmp_path: Path) -> None:
    """Every panel beside a crease polyline along the curve (in every sheet of a cellular
    block too) spans the two crease vertices it holds, in curve order."""
    rng = np.random.default_rng(seed)
    t = np.linspace(0, 1.5 * np.pi, 30)
    r = 50 + rng.uniform(0, 10)
    pitch = rng.uniform(20, 60)
    path = tmp_path / "c.yaml"
    pattern = ["  type: cellular\n  cells: [2, 1]", "  type: tessellation"][seed % 2]
    path.write_text(
        f"name: c\ncurve:\n  type: helix\n  radius: {r:.3f}\n  pitch: {pitch:.3f}\n"
        f"  turns: {t[-1] / (2 * np.pi):.3f}\n  samples: 24\npattern:\n{pattern}\n",
        encoding="utf-8",
    )
    loaded = load_config(path)
    sampled = sampled_curve(loaded)
    cp = build_pattern(loaded, sampled.points, sampled.tangents).cp
    checked = 0
    for row in cp.curve_vertices:
        pos = {int(v): j for j, v in enumerate(row)}
        for f, quad in enumerate(cp.faces):
            on = sorted(pos[int(v)] for v in quad if int(v) in pos)
            if len(on) == 2:
                assert face_span(cp, [f]) == (on[0], on[1])
                checked += 1
    assert checked >= 2 * 24


WIDE = {
    "strip": "  type: strip\n  width: 300",
    "cellular": "  type: cellular\n  width_a: 200\n  width_b: 10",
    "tessellation": "  type: tessellation\n  strips_left: [150, 150]\n  strips_right: [10, 10]",
    "zigzag": "  type: zigzag\n  width: 300\n  amplitude: 1",
    "tessellation-zigzag": "  type: tessellation\n  amplitude: 2\n  strips_left: [150, 150]",
}


@pytest.mark.parametrize("kind", sorted(WIDE))
def test_helix_refusal_of_every_pattern_lies_on_the_helix(
    kind: str, tmp_path: Path, capsys
) -> None:
    """Widths too large for every pattern type (trimmed rows, zig-zag creases too): the
    panel refused lies between the crease vertices the message names, and the samples
    printed are the helix's at the printed parameter, which is theirs."""
    rng = np.random.default_rng(len(kind))
    radius, pitch, turns = rng.uniform(25, 40), rng.uniform(15, 40), rng.uniform(1.1, 1.6)
    path = tmp_path / "h.yaml"
    path.write_text(
        f"name: h\ncurve:\n  type: helix\n  radius: {radius:.4f}\n  pitch: {pitch:.4f}\n"
        f"  turns: {turns:.4f}\n  samples: 40\npattern:\n  fold_angle: 90\n{WIDE[kind]}\n",
        encoding="utf-8",
    )
    r, p, n = float(f"{radius:.4f}"), float(f"{pitch:.4f}"), float(f"{turns:.4f}")
    code, err = _run(capsys, "check", path)
    assert code == 2
    got = _parsed(err)
    j = int(re.search(r"between crease vertices (\d+) and", err).group(1))
    assert got["span"] == got["samples"] == (j, j + 1)
    for i in range(2):
        m = re.fullmatch(r"t ([0-9.]+) turns \(([0-9.]+) deg\)", got["param"][i])
        t = float(m.group(1))
        assert t == pytest.approx(got["samples"][i] / 40 * n, abs=2e-6)
        assert float(m.group(2)) == pytest.approx(360 * t, abs=0.01)
        a = 2 * np.pi * t
        helix = [r * np.cos(a), r * np.sin(a), p * t]
        np.testing.assert_allclose(got["xyz"][i], helix, atol=2e-3)
    assert (tmp_path / "output" / "h" / "h_problem.svg").exists()


def test_a_kinematic_refusal_is_located_at_its_vertex_column(
    tmp_path: Path, capsys, monkeypatch
) -> None:
    """The kinematics names a mesh vertex; the refusal lies at that vertex's crease vertex
    along the curve, whichever row of the strip it is in."""
    from fabgen import design
    from fabgen.kinematics.degree4 import KinematicsError

    rng = np.random.default_rng(7)
    row, column = int(rng.integers(0, 3)), int(rng.integers(1, 12))

    def refuse(cp, angles):
        raise KinematicsError("vertex asks a fold its neighbours contradict", row * 13 + column)

    monkeypatch.setattr(design, "fold_structure", refuse)
    path = tmp_path / "kin.yaml"
    path.write_text(GOOD.format(name="kin"), encoding="utf-8")
    code, err = _run(capsys, "make", path, "-o", tmp_path / "out")
    assert code == 2
    got = _parsed(err)
    assert got["samples"] == (column, column)
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == ["kin_problem.svg"]
