"""What a refusal says works does work, for every pattern type, on generated curves.

Each refused design's message is read for the values it gives (fold angles, widths, a
thickness); each is applied to the config and the design must then build (the pattern and
its motion, ``pipeline.build``). A refusal that says no fold angle works is checked by
building the pattern at every whole degree.
"""

from __future__ import annotations

import dataclasses
import re
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
import pytest

from fabgen.config import load_config
from fabgen.geometry.advice import DEGREES, fold_screen
from fabgen.geometry.curves import bspline_points
from fabgen.geometry.errors import GeometryError
from fabgen.geometry.ribbon import ribbon_frames
from fabgen.geometry.strip import MIN_RULING_ANGLE_DEG, width_limit
from fabgen.geometry.vfold import v_rulings
from fabgen.pipeline import build, build_pattern, sampled_curve

#: Refusals saying no fold angle works that are checked at every whole degree (they take
#: 179 builds each; the others are counted).
FULL_CHECKS = 4
PATTERNS = ("strip", "zigzag", "tessellation", "zigzag_tessellation", "cylinder", "cellular")
WAVY = [[0, 0, 0], [60, 40, 10], [120, -20, 30], [180, 30, 20], [240, 0, 50]]


@dataclass(frozen=True)
class Design:
    """A config to write: a curve (YAML flow text) and a pattern's values."""

    curve: str
    pattern: str
    fold: float
    widths: dict

    def text(self) -> str:
        kind = "tessellation" if self.pattern == "zigzag_tessellation" else self.pattern
        values = ", ".join(f"{k}: {v}" for k, v in self.widths.items())
        return (
            f"curve: {self.curve}\n"
            f"pattern: {{type: {kind}, fold_angle: {self.fold:g}, {values}}}\n"
            "motion: {steps: 3}\n"
        )


def random_curve(rng: np.random.Generator) -> str:
    """A seeded smooth B-spline, a polyline through one, or a helix (YAML flow text)."""
    kind = rng.choice(["bspline", "polyline", "helix"])
    if kind == "helix":
        r, pitch, turns = rng.uniform(20, 80), rng.uniform(-200, 200), rng.uniform(0.4, 1.2)
        return f"{{type: helix, radius: {r:.3f}, pitch: {pitch:.3f}, turns: {turns:.3f}}}"
    ctrl = np.cumsum(rng.normal(0, 40, (int(rng.integers(6, 9)), 3)), axis=0).round(2)
    if kind == "bspline":
        degree = int(rng.choice([3, 5]))
        return f"{{type: bspline, degree: {degree}, samples: 40, control_points: {ctrl.tolist()}}}"
    points = bspline_points(ctrl, 3, int(rng.integers(12, 30))).round(3)
    return f"{{type: polyline, points: {points.tolist()}}}"


def random_widths(rng: np.random.Generator, pattern: str) -> dict:
    w = lambda: float(rng.choice([2, 5, 10, 20, 40]))  # noqa: E731
    if pattern == "strip":
        return {"width": w()}
    if pattern == "zigzag":
        return {"width": w(), "amplitude": float(rng.choice([1, 3]))}
    if pattern in ("tessellation", "zigzag_tessellation"):
        amp = 0.0 if pattern == "tessellation" else float(rng.choice([1, 3]))
        return {"strips_left": [w(), w()], "strips_right": [w()], "amplitude": amp}
    if pattern == "cylinder":
        return {"width_a": w(), "width_b": w()}
    return {"width_a": w(), "width_b": w(), "cells": [2, int(rng.integers(1, 3))]}


def loaded(tmp_path: Path, design: Design, name: str = "d"):
    path = tmp_path / f"{name}.yaml"
    path.write_text(design.text(), encoding="utf-8")
    return load_config(path)


def refusal(tmp_path: Path, design: Design) -> GeometryError | None:
    """The refusal of ``build`` (pattern and motion), or None if the design builds."""
    try:
        build(loaded(tmp_path, design))
    except GeometryError as err:
        return err
    return None


def pattern_refused_at(tmp_path: Path, design: Design, degrees: np.ndarray) -> list[int]:
    """The whole degrees at which the pattern itself builds (should be none)."""
    config = loaded(tmp_path, design)
    sampled = sampled_curve(config)
    works = []
    for deg in degrees:
        pattern = config.config.pattern.model_copy(update={"fold_angle": float(deg)})
        at = dataclasses.replace(
            config, config=config.config.model_copy(update={"pattern": pattern})
        )
        try:
            build_pattern(at, sampled.points, sampled.tangents)
        except GeometryError:
            continue
        works.append(int(deg))
    return works


def spans_of(text: str) -> list[int]:
    """``"3 to 5 and 9"`` -> ``[3, 4, 5, 9]``."""
    out = []
    for part in re.split(r", | and ", text):
        lo, _, hi = part.partition(" to ")
        out += list(range(int(lo), int(hi or lo) + 1))
    return out


def claimed_angles(message: str, rng: np.random.Generator) -> list[int]:
    """The fold angles a message says were built and work (a few of every range)."""
    found = re.search(r"fold angles that work: ([0-9 ,toand]+) degrees \(each built\)", message)
    if found:
        every = spans_of(found[1].strip())
        ends = {every[0], every[-1], int(rng.choice(every))}
        return sorted(ends)
    out = []
    listed = re.search(r"built, ([0-9, and]+) work \(the nearest", message)
    if listed:
        out += [int(x) for x in re.findall(r"[0-9]+", listed[1])]
    ranged = re.search(r"built, [0-9]+ work, from ([0-9]+) to ([0-9]+)", message)
    if ranged:
        out += [int(ranged[1]), int(ranged[2])]
    nearest = re.search(r"the nearest: ([0-9]+) degrees", message)
    if nearest:
        out.append(int(nearest[1]))
    return sorted(set(out))


def claimed_widths(message: str, design: Design) -> list[dict]:
    """The widths a message says work, as the design's widths with them applied."""
    out = []
    for found in re.finditer(
        r"(?:the largest width that works is|a width of) ([0-9.]+) mm", message
    ):
        out.append({**design.widths, "width": float(found[1])})
    found = re.search(r"((?:\w+: (?:\[[0-9., ]+\]|[0-9.]+)(?:, )?)+) work \(built", message)
    if found:
        given = dict(re.findall(r"(\w+): (\[[0-9., ]+\]|[0-9.]+)", found[1]))
        out.append({**design.widths, **{k: eval(v) for k, v in given.items()}})  # noqa: S307
    return out


def follow(
    tmp_path: Path, design: Design, err: GeometryError, rng: np.random.Generator, every=True
) -> str:
    """Apply every value the refusal gives and check the design builds; what was followed.
    ``every``: check a claim that no fold angle works at every whole degree."""
    message = err.message
    angles = claimed_angles(message, rng)
    widths = claimed_widths(message, design)
    both = re.search(r"at ([0-9]+) degrees with (.+), it builds", message)
    if both:
        given = dict(re.findall(r"(\w+): (\[[0-9., ]+\]|[0-9.]+)", both[2]))
        at = {**design.widths, **{k: eval(v) for k, v in given.items()}}  # noqa: S307
        again = refusal(tmp_path, replace(design, fold=float(both[1]), widths=at))
        assert again is None, f"{design.text()}\n{message}\nat {both[1]} with {at}: {again}"
    for deg in angles:
        again = refusal(tmp_path, replace(design, fold=float(deg)))
        assert again is None, f"{design.text()}\n{message}\nat {deg}: {again}"
    for w in widths:
        again = refusal(tmp_path, replace(design, widths=w))
        assert again is None, f"{design.text()}\n{message}\nwith {w}: {again}"
    if angles or widths or both:
        return "followed"
    if "no fold angle works" in message and not every:
        return "none works"
    if "no fold angle works" in message:
        works = pattern_refused_at(tmp_path, design, DEGREES)
        assert works == [], f"{design.text()}\n{message}\nbuilds at {works}"
        return "none works, checked"
    return "no value given"


def test_what_refusals_say_works_does_work(tmp_path: Path) -> None:
    """Seeded random curves x every pattern type x random fold angles and widths."""
    rng = np.random.default_rng(15)
    outcomes: dict[str, int] = {}
    keys_without_value = []
    for k in range(36):
        pattern = PATTERNS[k % len(PATTERNS)]
        design = Design(random_curve(rng), pattern, float(rng.integers(10, 170)), {})
        design = replace(design, widths=random_widths(rng, pattern))
        err = refusal(tmp_path, design)
        if err is None:
            outcomes["builds"] = outcomes.get("builds", 0) + 1
            continue
        checked = outcomes.get("none works, checked", 0)
        what = follow(tmp_path, design, err, rng, every=checked < FULL_CHECKS)
        outcomes[what] = outcomes.get(what, 0) + 1
        if what == "no value given":
            keys_without_value.append((err.key, err.message))
    print(outcomes, keys_without_value)
    # the set must exercise both kinds of advice, or this test proves nothing
    assert outcomes.get("followed", 0) >= 3, outcomes
    assert outcomes.get("none works, checked", 0) >= 1, outcomes


@pytest.mark.parametrize("pattern", PATTERNS)
def test_wavy_bspline_advice_is_true_for_every_pattern(tmp_path: Path, pattern: str) -> None:
    """The issue's wavy five-point B-spline: no pattern type advises a larger fold angle; the
    refusal says none works, and indeed none does."""
    curve = f"{{type: bspline, degree: 3, samples: 40, control_points: {WAVY}}}"
    design = Design(curve, pattern, 90.0, random_widths(np.random.default_rng(1), pattern))
    err = refusal(tmp_path, design)
    assert err is not None, design.text()
    assert "larger fold angle" not in err.message
    if err.key == "pattern.fold_angle":  # the zig-zag bends everywhere: refused for its width
        assert "no fold angle works" in err.message and "crease vertices" in err.message
    follow(tmp_path, design, err, np.random.default_rng(2))


def test_wavy_tessellation_through_the_cli(tmp_path: Path, capsys) -> None:
    from fabgen.cli import main

    curve = f"{{type: bspline, degree: 3, samples: 40, control_points: {WAVY}}}"
    design = Design(curve, "tessellation", 120.0, {"strips_left": [8, 8], "strips_right": [8]})
    config = tmp_path / "wavy.yaml"
    config.write_text(design.text(), encoding="utf-8")
    assert main(["check", str(config)]) == 2
    stderr = capsys.readouterr().err
    assert "pattern.fold_angle" in stderr and "no fold angle works" in stderr, stderr
    assert "Traceback" not in stderr and "larger fold angle" not in stderr


@pytest.mark.parametrize("pattern", ["tessellation", "cylinder"])
def test_fold_angle_the_cli_names_passes_check(tmp_path: Path, capsys, pattern: str) -> None:
    """A steep helix at a shallow fold, through ``fabgen check``: the nearest fold angle the
    refusal names passes ``check``, and the configured one does not."""
    from fabgen.cli import main

    rng = np.random.default_rng(7)
    curve = f"{{type: helix, radius: 20, pitch: {rng.uniform(300, 500):.2f}, samples: 40}}"
    widths = (
        random_widths(rng, pattern)
        if pattern == "cylinder"
        else {"strips_left": [3, 3], "strips_right": [3, 3]}
    )
    design = Design(curve, pattern, 5.0, widths)
    config = tmp_path / "steep.yaml"
    config.write_text(design.text(), encoding="utf-8")
    assert main(["check", str(config)]) == 2
    stderr = capsys.readouterr().err
    found = re.search(r"fold angles that work: ([0-9]+)|the nearest: ([0-9]+) degrees", stderr)
    assert found, stderr
    angle = float(found[1] or found[2])
    config.write_text(replace(design, fold=angle).text(), encoding="utf-8")
    assert main(["check", str(config)]) == 0, capsys.readouterr().err


@pytest.mark.parametrize("seed", range(4))
def test_screen_is_the_ruling_test_at_every_degree(seed: int) -> None:
    """The vectorised screen equals width_limit, angle by angle (bad vertices and limits)."""
    rng = np.random.default_rng(seed)
    ctrl = np.cumsum(rng.normal(0, 40, (6, 3)), axis=0)
    points = bspline_points(ctrl, int(rng.choice([3, 5])), 30)
    frames = ribbon_frames(points)
    side = int(rng.choice([-1, 1]))
    screen = fold_screen(points, frames, side, MIN_RULING_ANGLE_DEG)
    for i, deg in enumerate(DEGREES):
        limit, _, _, bad = width_limit(points, frames, v_rulings(frames, np.radians(deg), side))
        assert sorted({v for v, _ in bad}) == list(np.flatnonzero(screen.bad[i]))
        assert np.isclose(limit, screen.width_limit[i], rtol=1e-9)


@pytest.mark.parametrize("seed", range(3))
def test_thickness_advice_keeps_every_back(tmp_path: Path, seed: int) -> None:
    """Panels too thick for their trim: the thickness the refusal gives keeps every back face
    under the same trim (here a fixed deep fold, so the thickness alone decides)."""
    from fabgen.fabrication.made import refuse_vanishing_backs
    from fabgen.fabrication.panels import degenerate_panels, panel_solids
    from fabgen.kinematics.assembly import fold_angles, structure_coefficients

    rng = np.random.default_rng(seed)
    r, pitch = rng.uniform(30, 60), rng.uniform(20, 80)
    curve = f"{{type: helix, radius: {r:.3f}, pitch: {pitch:.3f}, samples: 30}}"
    design = Design(curve, "strip", float(rng.integers(60, 120)), {"width": 10.0})
    cp = build(loaded(tmp_path, design)).cp
    sign = float(np.sign(cp.fold_angle[cp.driver_edge]))
    deep = fold_angles(sign * structure_coefficients(cp), [np.radians(175)])[0]
    thickness = 50.0
    assert degenerate_panels(panel_solids(cp, deep, thickness, 0.0)).any()
    with pytest.raises(GeometryError) as err:
        refuse_vanishing_backs(cp, deep, thickness, 0.0, 0.15, lambda t: deep)
    assert err.value.key == "fabrication.thickness"
    found = re.search(r"panels ([0-9.e-]+) mm thick keep every back", err.value.message)
    assert found, err.value.message
    value = float(found[1])
    assert 0 < value < thickness
    assert not degenerate_panels(panel_solids(cp, deep, value, 0.0)).any()
    refuse_vanishing_backs(cp, deep, value, 0.0, 0.15, lambda t: deep)  # no refusal
