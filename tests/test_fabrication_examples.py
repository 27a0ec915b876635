"""The fabrication claims of the examples, measured through the pipeline."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from fabgen.cli import main

ROOT = Path(__file__).parents[1]


def _report(config: Path, out: Path) -> dict:
    assert main(["make", str(config), "-o", str(out), "-q", "--formats", "json,stl"]) == 0
    return json.loads((out / "report.json").read_text(encoding="utf-8"))


@pytest.fixture(scope="module")
def zigzag_and_strip(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("fab")
    zig = ROOT / "configs" / "helix_zigzag.yaml"
    text = zig.read_text(encoding="utf-8")
    assert "thickness" not in text  # the example's 3 mm panels are the default
    plain = tmp / "plain.yaml"
    plain.write_text(
        text.replace("type: zigzag", "type: strip")
        .replace("name: helix_zigzag", "name: helix_plain")
        .replace("  amplitude: 3", "  # no amplitude: the plain strip on the same curve"),
        encoding="utf-8",
    )
    return _report(zig, tmp / "zig"), _report(plain, tmp / "plain")


def test_zigzag_example_folds_past_150_degrees_with_3mm_panels(zigzag_and_strip):
    zig, _ = zigzag_and_strip
    lo, hi = zig["collision_free_range_deg"]
    assert lo <= zig["fold_angle_deg"] <= hi and hi >= 150
    assert zig["designed_state_collides"] is False
    assert zig["first_collision"]["above"]["angle_deg"] > hi


def test_zigzag_packs_smaller_than_the_plain_strip_from_the_same_curve(zigzag_and_strip):
    zig, plain = zigzag_and_strip
    assert plain["pattern"] == "strip" and zig["pattern"] == "zigzag"
    assert zig["folded_volume_cm3"] < plain["folded_volume_cm3"]
    assert len(zig["folded_extent_mm"]) == 3
