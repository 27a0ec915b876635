"""``fabgen fix``: the repaired config loads, builds, keeps the file and moves the curve little.

Designs are generated (seeded wavy B-splines and polylines like issue 15's) and the first
refused ones are fixed through the command line; every figure it prints is measured again
here, independently.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from fabgen.cli import main
from fabgen.config import load_config
from fabgen.geometry.curves import bspline_points
from fabgen.pipeline import preflight
from fabgen.repair import refusal_of_build

CONFIGS = Path(__file__).resolve().parent.parent / "configs"


def _wavy(rng: np.random.Generator, n: int) -> np.ndarray:
    """Control points ``(n, 3)``: x rising 240 mm, y and z random (issue 15's kind)."""
    return np.column_stack(
        [np.linspace(0, 240, n), rng.uniform(-40, 40, n), rng.uniform(-20, 50, n)]
    ).round(0)


def _points_yaml(key: str, pts: np.ndarray) -> str:
    return f"  {key}:\n" + "".join(f"    - [{p[0]:g}, {p[1]:g}, {p[2]:g}]\n" for p in pts)


def design_text(seed: int, kind: str) -> str:
    """A commented config of a generated curve: ``kind`` bspline or polyline."""
    rng = np.random.default_rng(seed)
    ctrl = _wavy(rng, 6)
    if kind == "bspline":
        curve = "  type: bspline   # generated\n  degree: 5\n  samples: 30\n"
        curve += _points_yaml("control_points", ctrl)
    else:
        curve = "  type: polyline\n" + _points_yaml("points", bspline_points(ctrl, 5, 8).round(2))
    return (
        f"# generated design {seed}: a wavy {kind}\n"
        f"name: wavy{seed}\ncurve:\n{curve}"
        "pattern:\n  type: strip\n  fold_angle: 90   # degrees\n  width: 8\n"
        "motion:\n  steps: 6  # few states: the test is about the curve\n"
    )


def refused_designs(kind: str, count: int, tmp: Path, first: int = 0) -> list[Path]:
    """The first ``count`` refused ruling designs of ``kind`` among the seeds from ``first``,
    written."""
    out = []
    for seed in range(first, first + 200):
        path = tmp / f"{kind}{seed}.yaml"
        path.write_text(design_text(seed, kind), encoding="utf-8")
        err = refusal_of_build(load_config(path))
        if err is not None and err.key == "pattern.fold_angle":
            out.append(path)
            if len(out) == count:
                return out
            continue
        path.unlink()
    raise AssertionError(f"no refused {kind} among the seeds")


def dense(loaded, n: int = 4000) -> np.ndarray:
    """The curve sampled independently of fabgen's own dense sampling."""
    c = loaded.config.curve
    if c.type == "bspline":
        return bspline_points(np.asarray(c.control_points), c.degree, n)
    pts = np.asarray(c.points, dtype=float)
    s = np.concatenate([[0], np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))])
    t = np.linspace(0, s[-1], n)
    return np.column_stack([np.interp(t, s, pts[:, k]) for k in range(3)])


def hausdorff(a: np.ndarray, b: np.ndarray) -> float:
    d = np.linalg.norm(a[:, None, :] - b[None, :, :], axis=2)
    return float(max(d.min(axis=0).max(), d.min(axis=1).max()))


def run(capsys, *args: str) -> tuple[int, str, str]:
    code = main(list(args))
    out = capsys.readouterr()
    return code, out.out, out.err


@pytest.mark.parametrize("kind", ["bspline", "polyline"])
def test_fix_repairs_a_refused_curve(tmp_path, capsys, kind):
    config = refused_designs(kind, 1, tmp_path)[0]
    before = config.read_bytes()
    fixed = tmp_path / "fixed.yaml"
    code, out, err = run(capsys, "fix", str(config), "-o", str(fixed))
    assert code == 0, err
    assert config.read_bytes() == before  # the original is untouched
    new = load_config(fixed)
    preflight(new)  # builds: raises if refused
    old = load_config(config)
    # the curve change printed is the one measured here, to its three figures
    said = float(re.search(r"moves by at most ([0-9.e+-]+) mm", out).group(1))
    spacing = max(np.linalg.norm(np.diff(dense(x), axis=0), axis=1).max() for x in (old, new))
    measured = hausdorff(dense(old), dense(new))
    assert abs(said - measured) <= 0.005 * measured + spacing
    # only the changed points differ; each says what it was
    key = "control_points" if kind == "bspline" else "points"
    was = np.asarray(getattr(old.config.curve, key), dtype=float)
    now = np.asarray(getattr(new.config.curve, key), dtype=float)
    lines_old = config.read_text().splitlines()
    lines_new = fixed.read_text().splitlines()
    assert len(lines_old) == len(lines_new)
    first = old.lines[("curve", key, 0)] - 1
    for i in range(len(was)):
        line = lines_new[first + i]
        if "# fabgen fix: was" in line:
            assert not np.array_equal(was[i], now[i])
            shown = re.search(r"was \[(.*)\]", line).group(1)
            assert np.array_equal([float(v) for v in shown.split(",")], was[i])
        else:
            assert np.array_equal(was[i], now[i])
            assert line == lines_old[first + i]
    # every other line (comments, key order, styles) as the designer wrote it
    for a, b in zip(lines_old, lines_new, strict=True):
        if "fabgen fix:" not in b:
            assert a == b
    # a file fix wrote may be replaced by fix, with the same bytes (deterministic)
    written = fixed.read_bytes()
    assert run(capsys, "fix", str(config), "-o", str(fixed))[0] == 0
    assert fixed.read_bytes() == written


#: The generated designs every outcome of fix is checked on: the first refused ones of each
#: kind from these seeds (the seeds of the other tests excluded), whatever fix makes of them.
SET_SEEDS = {"bspline": 2, "polyline": 2}
SET_COUNT = 2


def test_fix_on_a_set_of_refused_designs(tmp_path, capsys):
    """Each of a fixed set of refused designs is either repaired (the file written loads,
    passes ``fabgen check`` and its printed curve change is the one measured here) or
    refused with a reason and nothing written; most are repaired."""
    outcomes = []
    for kind, first in SET_SEEDS.items():
        for config in refused_designs(kind, SET_COUNT, tmp_path, first):
            fixed = tmp_path / f"{config.stem}_fixed.yaml"
            code, out, err = run(capsys, "fix", str(config))
            if code == 2:
                assert "nothing fix can find builds: " in err and "Traceback" not in err
                assert not fixed.exists()
                outcomes.append((config.stem, False))
                continue
            assert code == 0, err
            assert run(capsys, "check", str(fixed))[0] == 0
            old, new = load_config(config), load_config(fixed)
            measured = hausdorff(dense(old), dense(new))
            said = re.search(r"moves by at most ([0-9.e+-]+) mm", out)
            if said is None:
                assert measured == 0.0  # the curve was left as it was
            else:
                spacing = max(
                    np.linalg.norm(np.diff(dense(x), axis=0), axis=1).max() for x in (old, new)
                )
                assert abs(float(said.group(1)) - measured) <= 0.005 * measured + spacing
            outcomes.append((config.stem, True))
    repaired = sum(ok for _, ok in outcomes)
    print(f"fix repaired {repaired} of {len(outcomes)}: {outcomes}")
    assert repaired > len(outcomes) / 2, outcomes


def test_fix_leaves_a_design_that_builds(tmp_path, capsys):
    config = tmp_path / "ok.yaml"
    config.write_text((CONFIGS / "bspline_strip.yaml").read_text(), encoding="utf-8")
    code, out, _ = run(capsys, "fix", str(config))
    assert code == 0
    assert "already builds; nothing to fix" in out
    assert sorted(p.name for p in tmp_path.iterdir()) == ["ok.yaml"]


def test_fix_refuses_an_invalid_config(tmp_path, capsys):
    config = tmp_path / "bad.yaml"
    config.write_text(design_text(1, "bspline").replace("width: 8", "widht: 8"))
    code, out, err = run(capsys, "fix", str(config))
    assert code == 2
    assert "Traceback" not in err and f"{config}:" in err and "widht" in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.yaml"]


def test_fix_never_overwrites_the_config_or_a_foreign_file(tmp_path, capsys):
    config = refused_designs("polyline", 1, tmp_path)[0]
    before = config.read_bytes()
    code, _, err = run(capsys, "fix", str(config), "-o", str(config))
    assert code == 2 and "never overwrites" in err
    other = tmp_path / "notes.yaml"
    other.write_text("# mine\n")
    code, _, err = run(capsys, "fix", str(config), "-o", str(other))
    assert code == 2 and "not written by fabgen fix" in err
    assert other.read_text() == "# mine\n" and config.read_bytes() == before


def test_fix_shrinks_a_strip_too_wide_to_build(tmp_path, capsys):
    """A width refusal (helix, random pitch): the width fix writes a width that builds and
    that is the largest such to the scale's resolution."""
    rng = np.random.default_rng(7)
    radius, pitch = rng.uniform(30, 60), rng.uniform(20, 80)
    config = tmp_path / "wide.yaml"
    config.write_text(
        "name: wide\ncurve:\n  type: helix\n"
        f"  radius: {radius:.1f}\n  pitch: {pitch:.1f}\n  turns: 0.6\n  samples: 30\n"
        "pattern:\n  type: strip\n  fold_angle: 60\n  width: 400  # far too wide\n"
        "motion:\n  steps: 6\n"
    )
    err = refusal_of_build(load_config(config))
    assert err is not None and err.key == "pattern.width"
    code, out, err_text = run(capsys, "fix", str(config))
    assert code == 0, err_text
    fixed = load_config(tmp_path / "wide_fixed.yaml")
    preflight(fixed)
    width = fixed.config.pattern.width
    assert width < 400
    # a little wider (one more step of the bisection) is refused
    wider = config.read_text().replace("width: 400", f"width: {width * 1.01:.3f}")
    config.write_text(wider)
    assert refusal_of_build(load_config(config)) is not None


def test_a_ruling_refusal_points_to_fix_and_fix_clears_it(tmp_path, capsys):
    """``make``'s refusal names ``fabgen fix CONFIG``; the fixed file then passes ``check``."""
    config = refused_designs("bspline", 1, tmp_path)[0]
    code, _, err = run(capsys, "check", str(config))
    assert code == 2 and f"fabgen fix {config}" in err
    assert run(capsys, "fix", str(config))[0] == 0
    code, out, err = run(capsys, "check", str(tmp_path / f"{config.stem}_fixed.yaml"))
    assert code == 0, err


def test_an_inline_point_list_stays_one_line_with_what_it_was(tmp_path) -> None:
    """Changed points of a flow-style list: the list keeps its one line (a comment inside
    it would break it over lines), the comment after it says what each changed one was."""
    from fabgen.config.edit import edited_text

    rng = np.random.default_rng(3)
    ctrl = _wavy(rng, 5)
    listed = ", ".join(f"[{p[0]:g}, {p[1]:g}, {p[2]:g}]" for p in ctrl)
    text = (
        "# inline control points\ncurve:\n  type: bspline\n"
        f"  control_points: [{listed}]  # as drawn\n  samples: 30\n"
        "pattern:\n  type: strip\n  fold_angle: 90\n  width: 8\n"
    )
    moved = {1: [1.5, 2.0, 3.0], 3: [4.0, 5.0, 6.25]}
    changes = [(("curve", "control_points", i), p) for i, p in moved.items()]
    out = edited_text(text, changes, {("curve", "control_points"): "moved 1 and 3"})
    (line,) = [x for x in out.splitlines() if x.lstrip().startswith("control_points:")]
    assert line.split("#")[0].rstrip().endswith("]]")  # the whole list on its own line
    for i in moved:
        was = "[" + ", ".join(f"{x:g}" for x in ctrl[i]) + "]"
        assert f"[{i}] was {was}" in line
    assert "as drawn" in line and "moved 1 and 3" in line
    assert out.splitlines()[0] == "# inline control points"
    config = tmp_path / "inline.yaml"
    config.write_text(out, encoding="utf-8")
    got = np.asarray(load_config(config).config.curve.control_points)
    want = ctrl.astype(float)
    for i, p in moved.items():
        want[i] = p
    np.testing.assert_array_equal(got, want)
