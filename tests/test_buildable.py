"""The fabrication verdict: every example and starter is buildable as shipped, the verdict
does not depend on how the motion is sampled, and a fix it offers has been checked."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from examples import EXAMPLE_CONFIGS

from fabgen.cli import PATTERN_TYPES, main
from fabgen.fabrication.interference import REFINE_TOL_DEG

ROOT = Path(__file__).parents[1]
EXAMPLES = EXAMPLE_CONFIGS


def _make(config: Path, out: Path, *extra: str, formats: str = "json,stl") -> dict:
    status = main(["make", str(config), "-o", str(out), "-q", "--formats", formats, *extra])
    assert status in (0, 1)
    return json.loads((out / "report.json").read_text(encoding="utf-8"))


def _starter(kind: str, folder: Path) -> Path:
    path = folder / f"{kind}.yaml"
    assert main(["new", kind, str(path)]) == 0
    return path


def _assert_buildable(report: dict) -> None:
    assert report["warnings"] == [], report["warnings"]
    assert report["checks_passed"] is True
    assert report["buildable"] is True, report["fabrication_problems"]
    assert report["fabrication_problems"] == []
    lo, hi = report["collision_free_range_deg"]
    assert lo <= report["fold_angle_deg"] <= hi
    assert report["designed_state_collides"] is False


@pytest.mark.parametrize("config", EXAMPLES, ids=lambda p: p.stem)
def test_every_example_is_buildable_as_shipped(config: Path, tmp_path: Path) -> None:
    _assert_buildable(_make(config, tmp_path, formats="json,dxf,stl"))


@pytest.mark.parametrize("kind", PATTERN_TYPES)
def test_every_starter_is_buildable_as_shipped(kind: str, tmp_path: Path) -> None:
    _assert_buildable(_make(_starter(kind, tmp_path), tmp_path / "out", formats="json,dxf,stl"))


def _helix_strip(folder: Path, rng: np.random.Generator, steps: int, thickness: float) -> Path:
    """A helix strip made up from ``rng`` (the same draws for every ``steps``)."""
    radius, pitch = rng.uniform(30, 80), rng.uniform(20, 120)
    width, fold = rng.uniform(8, 16), rng.uniform(60, 120)
    path = folder / f"strip_{steps}_{thickness:g}.yaml"
    path.write_text(
        f"curve: {{type: helix, radius: {radius:.3f}, pitch: {pitch:.3f}, turns: 0.8, "
        f"samples: 30}}\n"
        f"pattern: {{type: strip, width: {width:.3f}, fold_angle: {fold:.3f}}}\n"
        f"motion: {{steps: {steps}}}\n"
        f"fabrication: {{thickness: {thickness:g}}}\n",
        encoding="utf-8",
    )
    return path


@pytest.mark.parametrize("seed", range(3))
def test_the_verdict_does_not_depend_on_the_motion_steps(seed: int, tmp_path: Path) -> None:
    """The designed state is always swept and the range's ends are bisected to a fixed
    tolerance: 5, 24 and 37 motion states give the same verdict and the same ends."""
    reports = []
    for steps in (5, 24, 37):
        rng = np.random.default_rng(seed)
        thickness = rng.choice([2.0, 4.0])
        config = _helix_strip(tmp_path, rng, steps, thickness)
        reports.append(_make(config, tmp_path / f"out{steps}"))
    verdicts = {(r["buildable"], r["designed_state_collides"]) for r in reports}
    assert len(verdicts) == 1, verdicts
    ranges = [r["collision_free_range_deg"] for r in reports]
    if ranges[0] is None:
        assert all(r is None for r in ranges)
        return
    ends = np.array(ranges)
    # each end is a swept free state within the tolerance of the first colliding one
    assert np.ptp(ends, axis=0).max() <= REFINE_TOL_DEG + 1e-9, ends


def test_the_bspline_tessellation_verdict_holds_at_24_and_25_steps(tmp_path: Path) -> None:
    """The case that was colliding at 24 steps and free at 25 (its designed state lay
    between two swept states, one past the trim)."""
    text = (ROOT / "configs" / "bspline_tessellation.yaml").read_text(encoding="utf-8")
    reports = []
    for steps in (24, 25):
        path = tmp_path / f"t{steps}.yaml"
        path.write_text(text + f"motion:\n  steps: {steps}\n", encoding="utf-8")
        reports.append(_make(path, tmp_path / f"o{steps}"))
    assert [r["buildable"] for r in reports] == [True, True]
    a, b = (r["collision_free_range_deg"] for r in reports)
    assert abs(a[1] - b[1]) <= REFINE_TOL_DEG + 1e-9


def _thick_strip(folder: Path, thickness: float, name: str) -> Path:
    """A narrow tessellation: 6 mm panels cannot be trimmed for its fold, 3 mm ones can."""
    path = folder / f"{name}.yaml"
    path.write_text(
        f"name: {name}\n"
        "curve: {type: helix, radius: 50, pitch: 60, turns: 0.6, samples: 24}\n"
        "pattern: {type: tessellation, strips_left: [6, 6], strips_right: [6], fold_angle: 90}\n"
        f"fabrication: {{thickness: {thickness:g}}}\n",
        encoding="utf-8",
    )
    return path


def test_a_colliding_design_says_so_and_its_offered_thickness_builds(
    tmp_path: Path, capsys
) -> None:
    config = _thick_strip(tmp_path, 6.0, "thick")
    status = main(["make", str(config), "-o", str(tmp_path / "a"), "--formats", "json,stl"])
    out, err = capsys.readouterr()
    assert status == 0  # built and said so; --strict makes it an error
    report = json.loads((tmp_path / "a" / "report.json").read_text(encoding="utf-8"))
    assert report["buildable"] is False and report["designed_state_collides"] is True
    assert report["checks_passed"] is True  # the geometry is fine: only the panels fail
    problem = report["fabrication_problems"][0]
    assert problem.startswith("fabrication.thickness: the 6 mm panels collide")
    assert "NOT BUILDABLE" in out and problem in out
    fixed = report["largest_collision_free_thickness_mm"]
    assert 0 < fixed < 6 and f"{fixed:g} mm panels are collision-free" in problem
    a, b = report["designed_collision"]["faces"]
    assert f"panels {a} and {b}" in problem
    # the fix was swept, so it builds; the next step up collides
    good = _make(_thick_strip(tmp_path, fixed, "fixed"), tmp_path / "b")
    assert good["buildable"] is True and good["designed_state_collides"] is False
    worse = _make(_thick_strip(tmp_path, fixed * 1.2, "worse"), tmp_path / "c")
    assert worse["buildable"] is False


def test_strict_says_why_it_exits_1(tmp_path: Path, capsys) -> None:
    config = _thick_strip(tmp_path, 6.0, "thick")
    args = ["make", str(config), "-o", str(tmp_path / "a"), "-q", "--formats", "json,stl"]
    assert main([*args, "--strict"]) == 1
    err = capsys.readouterr().err
    assert "fabgen: --strict: fabrication.thickness: the 6 mm panels collide" in err


def test_without_panels_there_is_no_verdict(tmp_path: Path) -> None:
    report = _make(_thick_strip(tmp_path, 6.0, "thick"), tmp_path / "a", formats="json")
    assert report["buildable"] is None and report["fabrication_problems"] == []


def test_an_unreachable_max_fold_angle_warns_with_a_thickness_that_reaches_it(
    tmp_path: Path,
) -> None:
    config = _thick_strip(tmp_path, 3.0, "capped")
    text = config.read_text(encoding="utf-8").replace(
        "thickness: 3", "thickness: 3, max_fold_angle: 175"
    )
    config.write_text(text, encoding="utf-8")
    report = _make(config, tmp_path / "a")
    (warning,) = [w for w in report["warnings"] if w.startswith("fabrication.max_fold_angle")]
    thinner = float(warning.split("(")[1].split(" mm panels can be trimmed for 175")[0])
    assert 0 < thinner < 3
    again = config.read_text(encoding="utf-8").replace("thickness: 3,", f"thickness: {thinner:g},")
    config.write_text(again, encoding="utf-8")
    assert _make(config, tmp_path / "b")["fold_cap_deg"] == pytest.approx(175)


def test_a_colliding_verdict_does_not_depend_on_the_motion_steps(tmp_path: Path) -> None:
    text = _thick_strip(tmp_path, 6.0, "thick").read_text(encoding="utf-8")
    reports = []
    for steps in (5, 24, 37):
        path = tmp_path / f"s{steps}.yaml"
        path.write_text(text + f"motion: {{steps: {steps}}}\n", encoding="utf-8")
        reports.append(_make(path, tmp_path / f"o{steps}"))
    assert {r["buildable"] for r in reports} == {False}
    assert len({r["largest_collision_free_thickness_mm"] for r in reports}) == 1


def test_panel_widths_are_the_least_width_of_convex_polygons() -> None:
    """Against a brute-force search over 20,000 directions, on made-up convex quads."""
    from fabgen.fabrication.panels import panel_widths

    rng = np.random.default_rng(3)
    ang = np.sort(rng.uniform(0, 2 * np.pi, (200, 4)), axis=1)
    scale = np.exp(rng.uniform(-1, 3, (200, 1, 1))) * np.stack(
        [np.ones((200, 4)), np.exp(rng.uniform(-2, 0, (200, 1))) * np.ones((200, 4))], axis=-1
    )
    quads = np.stack([np.cos(ang), np.sin(ang)], axis=-1) * scale + rng.normal(size=(200, 1, 2))
    theta = np.linspace(0, np.pi, 20000, endpoint=False)
    u = np.stack([np.cos(theta), np.sin(theta)], axis=-1)
    proj = np.einsum("fki,ti->ftk", quads, u)
    brute = (proj.max(axis=-1) - proj.min(axis=-1)).min(axis=-1)
    diameter = np.linalg.norm(quads[:, :, None] - quads[:, None], axis=-1).max(axis=(1, 2))
    got = panel_widths(quads)
    assert np.all(got <= brute + 1e-12)
    assert np.all(brute - got <= diameter * np.pi / len(theta))


@pytest.mark.parametrize("config", EXAMPLES, ids=lambda p: p.stem)
def test_no_panel_as_made_is_a_sliver_of_its_face(config: Path) -> None:
    """The trim stops where a back would keep under MIN_BACK_SHARE of its panel's width:
    a laser-cut board (the back face) is never a sliver of the face it stands for."""
    import math

    from fabgen.config import load_config
    from fabgen.fabrication.made import build_panels
    from fabgen.fabrication.panels import MIN_BACK_SHARE, panel_widths
    from fabgen.kinematics.assembly import structure_coefficients
    from fabgen.pipeline import build, max_fold_deg

    plan = build(load_config(config))
    cp, fab = plan.cp, plan.loaded.config.fabrication
    coeff = np.sign(cp.fold_angle[cp.driver_edge]) * structure_coefficients(cp)
    panels, _ = build_panels(
        cp, coeff, fab.thickness, fab.hinge_gap, math.radians(max_fold_deg(fab)), "membrane"
    )
    board = panel_widths(panels.vertices[:, 4:, :2])
    face = panel_widths(cp.vertices_2d[cp.faces])
    # the gap's own inset comes on top of the trim's share
    assert np.all(board >= MIN_BACK_SHARE * face - fab.hinge_gap), (board / face).min()
