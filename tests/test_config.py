"""Tests of fabgen.config: models, YAML loading with line numbers, CSV points."""

from __future__ import annotations

import os
import textwrap
from pathlib import Path

import numpy as np
import pytest

from fabgen.config import (
    BsplineCurve,
    ConfigError,
    ConfigIssue,
    CsvCurve,
    HelixCurve,
    PolylineCurve,
    StripPattern,
    load_config,
    read_points_csv,
    yaml_lines,
)
from fabgen.config import loader as loader_module


def write(folder: Path, name: str, text: str) -> Path:
    path = folder / name
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(textwrap.dedent(text).lstrip("\n"), encoding="utf-8")
    return path


def load_error(path: Path | str) -> ConfigError:
    with pytest.raises(ConfigError) as info:
        load_config(path)
    return info.value


def where(err: ConfigError) -> list[tuple[int | None, str]]:
    return [(i.line, i.key) for i in err.issues]


def only_issue(err: ConfigError) -> ConfigIssue:
    assert len(err.issues) == 1, str(err)
    return err.issues[0]


# --- valid configs ------------------------------------------------------------------------------


def test_helix_defaults(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)
    path = write(tmp_path, "my-helix.yaml", "curve: {type: helix, radius: 60, pitch: -40}\n")
    loaded = load_config(path)
    curve = loaded.config.curve
    assert isinstance(curve, HelixCurve)
    assert (curve.radius, curve.pitch, curve.turns, curve.samples) == (60.0, -40.0, 1.0, 48)
    assert isinstance(curve.radius, float)
    assert loaded.config.pattern == StripPattern(type="strip", fold_angle=90.0, width=20.0, side=1)
    assert loaded.config.motion.steps == 24
    assert loaded.config.units == "mm"
    assert loaded.config.name is None
    assert loaded.name == "my-helix"
    assert loaded.path == path
    assert loaded.output_dir == tmp_path / "output" / "my-helix"
    assert loaded.points is None


def test_full_helix_config(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)
    path = write(
        tmp_path,
        "cfg.yaml",
        """
        name: helix_strip
        units: mm
        curve:
          type: helix
          radius: 60
          pitch: 0
          turns: 2.5
          samples: 100
        pattern:
          type: strip
          fold_angle: 45.5
          width: 12
          side: -1
        motion:
          steps: 10
        output:
          dir: build/out
        """,
    )
    loaded = load_config(path)
    assert loaded.name == "helix_strip"
    assert loaded.config.curve == HelixCurve(radius=60, pitch=0, turns=2.5, samples=100)
    assert loaded.config.pattern == StripPattern(fold_angle=45.5, width=12, side=-1)
    assert loaded.config.motion.steps == 10
    assert loaded.output_dir == tmp_path / "build" / "out"


def test_polyline_keeps_points_by_default(tmp_path: Path) -> None:
    path = write(
        tmp_path,
        "poly.yaml",
        """
        curve:
          type: polyline
          points:
            - [0, 0, 0]
            - [10, 0, 0.5]
            - [10, 10, 1e1]
        output:
          dir: /abs/out
        """,
    )
    loaded = load_config(path)
    curve = loaded.config.curve
    assert isinstance(curve, PolylineCurve)
    assert curve.samples is None
    # `1e1` is a number here although YAML 1.1 would read it as text.
    assert curve.points == [[0.0, 0.0, 0.0], [10.0, 0.0, 0.5], [10.0, 10.0, 10.0]]
    assert loaded.output_dir == Path("/abs/out")


def test_bspline_defaults(tmp_path: Path) -> None:
    path = write(
        tmp_path,
        "bs.yaml",
        "curve: {type: bspline, control_points: [[0,0,0], [1,0,0], [1,1,0], [0,1,1]]}\n",
    )
    curve = load_config(path).config.curve
    assert isinstance(curve, BsplineCurve)
    assert (curve.degree, curve.samples, len(curve.control_points)) == (3, 48, 4)


def test_csv_curve_reads_points(tmp_path: Path) -> None:
    write(
        tmp_path,
        "data/pts.csv",
        """
        x, y, z
        # measured points

        0, 0, 0
         1.5 , 2 ,3
        4,5,-6e-1
        """,
    )
    path = write(tmp_path, "c.yaml", "curve:\n  type: csv\n  path: data/pts.csv\n")
    loaded = load_config(path)
    assert isinstance(loaded.config.curve, CsvCurve)
    assert loaded.config.curve.samples is None
    assert loaded.points is not None
    np.testing.assert_array_equal(loaded.points, [[0, 0, 0], [1.5, 2, 3], [4, 5, -0.6]])
    assert loaded.points.dtype == np.float64


def test_aliases_and_merge_keys(tmp_path: Path) -> None:
    path = write(
        tmp_path,
        "m.yaml",
        """
        curve: &c
          type: helix
          radius: 5
          pitch: 1
        pattern:
          <<: {type: strip, width: 7, side: -1}
          width: 9
        """,
    )
    config = load_config(path).config
    assert config.curve == HelixCurve(radius=5, pitch=1)
    assert config.pattern == StripPattern(width=9, side=-1)  # explicit key wins over merge


# --- pydantic errors with lines -----------------------------------------------------------------


def test_every_error_reported_with_its_line(tmp_path: Path) -> None:
    path = write(
        tmp_path,
        "a.yaml",
        """
        name: .hidden
        units: cm
        curve:
          type: helix
          radius: -3
          pitch: "40"
          turns: .inf
          samples: 1
        pattern:
          type: strip
          widht: 20
          side: true
          fold_angle: 180
        motion:
          steps: 2.5
        """,
    )
    err = load_error(path)
    assert where(err) == [
        (1, "name"),
        (2, "units"),
        (5, "curve.radius"),
        (6, "curve.pitch"),
        (7, "curve.turns"),
        (8, "curve.samples"),
        (11, "pattern.widht"),
        (12, "pattern.side"),
        (13, "pattern.fold_angle"),
        (15, "motion.steps"),
    ]
    lines = str(err).splitlines()
    assert len(lines) == 10
    radius = "curve.radius: must be between 1e-09 and 1000000000 (inclusive), found -3"
    assert f"{path}:5: {radius}" in lines
    assert f"{path}:2: units: must be 'mm', found 'cm'" in lines
    assert f"{path}:7: curve.turns: must be a finite number, found inf" in lines
    assert f"{path}:8: curve.samples: must be between 2 and 20000 (inclusive), found 1" in lines
    assert f"{path}:12: pattern.side: must be 1 or -1, found true" in lines
    assert (
        f"{path}:13: pattern.fold_angle: must be between 0 and 180 (exclusive), found 180" in lines
    )
    assert f"{path}:15: motion.steps: expected a whole number, found 2.5" in lines
    assert lines[3].startswith(f"{path}:6: curve.pitch: expected a number, found '40'")
    assert lines[6] == (
        f"{path}:11: pattern.widht: unknown key 'widht'; "
        "allowed here: fold_angle, side, type, width (did you mean 'width'?)"
    )
    assert "'.hidden'" in lines[0] and "file name" in lines[0]


def test_missing_key_points_at_parent(tmp_path: Path) -> None:
    path = write(tmp_path, "m.yaml", "# a helix\n\ncurve:\n  type: helix\n  pitch: 3\n")
    issue = only_issue(load_error(path))
    assert (issue.line, issue.key) == (3, "curve.radius")
    assert issue.message == "required key 'radius' is missing"


def test_missing_curve(tmp_path: Path) -> None:
    path = write(tmp_path, "m.yaml", "# nothing\nmotion: {steps: 3}\n")
    issue = only_issue(load_error(path))
    assert (issue.line, issue.key, issue.message) == (2, "curve", "required key 'curve' is missing")


def test_unknown_key_without_close_match_has_no_hint(tmp_path: Path) -> None:
    path = write(tmp_path, "u.yaml", "curve: {type: helix, radius: 1, pitch: 1}\ncolour: red\n")
    issue = only_issue(load_error(path))
    assert (issue.line, issue.key) == (2, "colour")
    assert issue.message == (
        "unknown key 'colour'; allowed here: "
        "curve, fabrication, motion, name, output, pattern, units"
    )


def test_bad_curve_type_with_hint(tmp_path: Path) -> None:
    path = write(tmp_path, "t.yaml", "name: x\ncurve:\n  type: helx\n  radius: 3\n")
    issue = only_issue(load_error(path))
    assert str(issue) == (
        f"{path}:3: curve.type: 'helx' is not a curve type; "
        "allowed: helix, polyline, bspline, csv, file (did you mean 'helix'?)"
    )


def test_curve_type_missing_or_not_text(tmp_path: Path) -> None:
    path = write(tmp_path, "t.yaml", "curve:\n  radius: 3\n")
    issue = only_issue(load_error(path))
    assert (issue.line, issue.key) == (1, "curve.type")
    assert issue.message == "curve.type is required; one of: helix, polyline, bspline, csv, file"
    path = write(tmp_path, "t2.yaml", "curve:\n  type: 5\n")
    issue = only_issue(load_error(path))
    assert (issue.line, issue.key) == (2, "curve.type")
    assert issue.message.startswith("5 is not a curve type; allowed: helix")


def test_pattern_without_type(tmp_path: Path) -> None:
    path = write(
        tmp_path, "p.yaml", "curve: {type: helix, radius: 1, pitch: 1}\npattern:\n  width: 5\n"
    )
    issue = only_issue(load_error(path))
    assert (issue.line, issue.key) == (2, "pattern.type")
    assert issue.message == (
        "pattern.type is required; one of: strip, zigzag, tessellation, cylinder, cellular"
    )


def test_wrong_types_show_found_value(tmp_path: Path) -> None:
    path = write(
        tmp_path,
        "w.yaml",
        """
        curve:
          type: helix
          radius: abc
          pitch: [1, 2]
          samples: "48"
        pattern:
          type: strip
          width: true
        motion: 7
        output:
          dir: 3
        """,
    )
    err = load_error(path)
    assert [(i.line, i.key, i.message) for i in err.issues] == [
        (3, "curve.radius", "expected a number, found 'abc'"),
        (4, "curve.pitch", "expected a number, found a list [1, 2]"),
        (
            5,
            "curve.samples",
            "expected a whole number, found '48' (a number in quotes is text: remove the quotes)",
        ),
        (8, "pattern.width", "expected a number, found true"),
        (9, "motion", "expected a mapping of keys, found 7"),
        (11, "output.dir", "expected a folder path, found 3"),
    ]


def test_long_found_value_is_shortened(tmp_path: Path) -> None:
    path = write(tmp_path, "l.yaml", f"curve: {{type: helix, radius: {'x' * 200}, pitch: 1}}\n")
    message = only_issue(load_error(path)).message
    assert message.startswith("expected a number, found 'xxxx")
    assert message.endswith("...")
    assert len(message) < 80


def test_nan_rejected(tmp_path: Path) -> None:
    path = write(
        tmp_path, "n.yaml", "curve:\n  type: polyline\n  points: [[0,0,0],[1,.nan,0],[2,0,0]]\n"
    )
    issue = only_issue(load_error(path))
    assert (issue.line, issue.key) == (3, "curve.points[1][1]")
    assert issue.message == "must be a finite number, found nan"


def test_polyline_point_errors_point_at_their_lines(tmp_path: Path) -> None:
    path = write(
        tmp_path,
        "p.yaml",
        """
        curve:
          type: polyline
          points:
            - [0, 0, 0]
            - [1, 0]
            - [1, 1, 1, 1]
            - 5
        """,
    )
    err = load_error(path)
    assert [(i.line, i.key, i.message) for i in err.issues] == [
        (5, "curve.points[1]", "a point needs exactly 3 numbers [x, y, z], found 2"),
        (6, "curve.points[2]", "a point needs exactly 3 numbers [x, y, z], found 4"),
        (7, "curve.points[3]", "expected a point [x, y, z], found 5"),
    ]


def test_polyline_needs_three_points(tmp_path: Path) -> None:
    path = write(
        tmp_path, "p.yaml", "curve:\n  type: polyline\n  points:\n  - [0,0,0]\n  - [1,0,0]\n"
    )
    issue = only_issue(load_error(path))
    assert (issue.line, issue.key) == (3, "curve.points")
    assert issue.message == "needs at least 3 points, found 2"


def test_bspline_control_point_count(tmp_path: Path) -> None:
    path = write(
        tmp_path,
        "b.yaml",
        """
        curve:
          type: bspline
          degree: 4
          control_points:
            - [0, 0, 0]
            - [1, 0, 0]
            - [1, 1, 0]
            - [0, 1, 1]
        """,
    )
    issue = only_issue(load_error(path))
    assert (issue.line, issue.key) == (4, "curve.control_points")
    assert issue.message == "a degree-4 B-spline needs at least 5 control points, found 4"
    path = write(tmp_path, "b2.yaml", "curve: {type: bspline, degree: 6, control_points: []}\n")
    issue = only_issue(load_error(path))
    assert (issue.key, issue.message) == (
        "curve.degree",
        "must be between 1 and 5 (inclusive), found 6",
    )


def test_samples_and_steps_bounds(tmp_path: Path) -> None:
    path = write(
        tmp_path,
        "s.yaml",
        "curve: {type: helix, radius: 1, pitch: 1, samples: 20001}\nmotion: {steps: 1}\n",
    )
    err = load_error(path)
    assert [(i.line, i.key, i.message) for i in err.issues] == [
        (1, "curve.samples", "must be between 2 and 20000 (inclusive), found 20001"),
        (2, "motion.steps", "must be between 2 and 2000 (inclusive), found 1"),
    ]


def test_empty_output_dir_and_null_section(tmp_path: Path) -> None:
    path = write(
        tmp_path,
        "o.yaml",
        "curve: {type: helix, radius: 1, pitch: 1}\npattern:\noutput: {dir: ''}\n",
    )
    err = load_error(path)
    assert where(err) == [(2, "pattern"), (3, "output.dir")]
    assert "found nothing" in err.issues[0].message
    assert "must name a folder" in err.issues[1].message


def test_side_must_be_plus_or_minus_one(tmp_path: Path) -> None:
    text = "curve: {type: helix, radius: 1, pitch: 1}\npattern: {type: strip, side: 2}\n"
    issue = only_issue(load_error(write(tmp_path, "s.yaml", text)))
    assert (issue.line, issue.key, issue.message) == (2, "pattern.side", "must be 1 or -1, found 2")


# --- YAML-level errors ---------------------------------------------------------------------------


def test_yaml_syntax_error_line(tmp_path: Path) -> None:
    path = write(tmp_path, "y.yaml", "curve:\n  type: helix\n  radius: [1, 2\npattern: {}\n")
    issue = only_issue(load_error(path))
    assert issue.file == str(path)
    assert issue.line == 4
    assert issue.key == ""
    assert issue.message.startswith("invalid YAML:")
    assert str(issue).startswith(f"{path}:4: invalid YAML:")


def test_tab_indentation_is_a_syntax_error(tmp_path: Path) -> None:
    path = tmp_path / "tab.yaml"
    path.write_text("curve:\n\ttype: helix\n", encoding="utf-8")
    issue = only_issue(load_error(path))
    assert issue.line == 2 and "invalid YAML" in issue.message


def test_empty_file(tmp_path: Path) -> None:
    path = write(tmp_path, "e.yaml", "# only a comment\n")
    issue = only_issue(load_error(path))
    assert issue.line is None
    assert str(issue) == f"{path}: the file is empty; a config needs at least a 'curve' section"


def test_top_level_not_a_mapping(tmp_path: Path) -> None:
    path = write(tmp_path, "l.yaml", "# a list\n- curve\n- pattern\n")
    issue = only_issue(load_error(path))
    assert issue.line == 2
    assert "top level must be a mapping" in issue.message
    assert "a list ['curve', 'pattern']" in issue.message


def test_duplicate_keys(tmp_path: Path) -> None:
    path = write(
        tmp_path,
        "d.yaml",
        """
        curve:
          type: helix
          radius: 3
          pitch: 1
          radius: 4
        """,
    )
    issue = only_issue(load_error(path))
    assert (issue.line, issue.key) == (5, "curve.radius")
    assert issue.message.startswith("duplicate key 'radius' (first on line 3)")


def test_alias_loop_and_alias_bomb(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    path = write(tmp_path, "loop.yaml", "curve: &a {type: polyline, points: *a}\n")
    err = load_error(path)
    assert any("alias refers to a value that contains it" in i.message for i in err.issues)
    monkeypatch.setattr(yaml_lines, "_MAX_NODES", 1000)
    lines = ["a0: &a0 [1, 1, 1, 1, 1, 1, 1, 1, 1, 1]"]
    lines += [f"a{i}: &a{i} [{', '.join([f'*a{i - 1}'] * 10)}]" for i in range(1, 8)]
    path = write(tmp_path, "bomb.yaml", "\n".join(lines) + "\n")
    issue = only_issue(load_error(path))
    assert issue.line is None and "aliases are expanded" in issue.message


def test_unknown_yaml_tag(tmp_path: Path) -> None:
    path = write(tmp_path, "t.yaml", "curve: {type: helix, radius: !!python/int 3, pitch: 1}\n")
    err = load_error(path)
    assert err.issues[0].line == 1
    assert err.issues[0].key == "curve.radius"
    assert "cannot read this value" in err.issues[0].message


# --- file-level errors ---------------------------------------------------------------------------


def test_missing_file_format(tmp_path: Path) -> None:
    path = tmp_path / "nope.yaml"
    issue = only_issue(load_error(path))
    assert issue == ConfigIssue(str(path), None, "", "file not found")
    assert str(load_error(path)) == f"{path}: file not found"


def test_folder_not_utf8_and_bad_argument(tmp_path: Path) -> None:
    assert only_issue(load_error(tmp_path)).message == "is a folder, not a config file"
    path = tmp_path / "latin1.yaml"
    path.write_bytes("name: caf\u00e9\ncurve: 1\n".encode("latin-1"))
    issue = only_issue(load_error(path))
    assert issue.line is None
    assert "not UTF-8" in issue.message and "line 1" in issue.message
    # Never anything but ConfigError, even for a nonsensical argument.
    issue = only_issue(load_error(12345))  # type: ignore[arg-type]
    assert issue.file == "12345"


def test_huge_file_refused(tmp_path: Path) -> None:
    path = tmp_path / "huge.yaml"
    path.write_bytes(b"# padding\n" * (loader_module.MAX_CONFIG_BYTES // 10 + 1))
    issue = only_issue(load_error(path))
    limit = f"{loader_module.MAX_CONFIG_BYTES // 1024} kB"
    assert issue.line is None and "too large" in issue.message and limit in issue.message


def test_unsafe_name_and_stem(tmp_path: Path) -> None:
    path = write(tmp_path, "n.yaml", "name: ../evil\ncurve: {type: helix, radius: 1, pitch: 1}\n")
    issue = only_issue(load_error(path))
    assert (issue.line, issue.key) == (1, "name")
    # A stem that is not a safe name is made safe rather than refused.
    path = write(tmp_path, "my helix (2).yaml", "curve: {type: helix, radius: 1, pitch: 1}\n")
    assert load_config(path).name == "my_helix__2_"


def test_issue_formatting() -> None:
    assert str(ConfigIssue("a.yaml", 3, "curve", "bad")) == "a.yaml:3: curve: bad"
    assert str(ConfigIssue("a.yaml", None, "curve", "bad")) == "a.yaml: curve: bad"
    assert str(ConfigIssue("a.yaml", None, "", "bad")) == "a.yaml: bad"
    err = ConfigError([ConfigIssue("a.yaml", 1, "x", "m"), ConfigIssue("b.csv", 2, "y", "n")])
    assert str(err) == "a.yaml:1: x: m\nb.csv:2: y: n"


# --- CSV -----------------------------------------------------------------------------------------


def test_csv_bad_rows_report_csv_lines(tmp_path: Path) -> None:
    csv_path = write(
        tmp_path,
        "pts.csv",
        """
        x,y,z
        0,0,0
        1,2
        # fine
        1,abc,3
        4,5,nan
        7,8,9,10
        """,
    )
    path = write(tmp_path, "c.yaml", "curve: {type: csv, path: pts.csv}\n")
    err = load_error(path)
    assert [(i.file, i.line) for i in err.issues] == [
        (str(csv_path), 3),
        (str(csv_path), 5),
        (str(csv_path), 6),
        (str(csv_path), 7),
    ]
    assert all(i.key == "curve.path" for i in err.issues)
    text = str(err)
    assert f"{csv_path}:3: curve.path: expected 3 columns x, y, z, found 2" in text
    assert f"{csv_path}:5: curve.path: y 'abc' is not a number" in text
    assert f"{csv_path}:6: curve.path: z is nan; only finite numbers are allowed" in text
    assert f"{csv_path}:7: curve.path: expected 3 columns x, y, z, found 4" in text


def test_csv_errors_reported_with_config_errors(tmp_path: Path) -> None:
    write(tmp_path, "pts.csv", "1,2,3\n4,5,x\n")
    path = write(tmp_path, "c.yaml", "curve:\n  type: csv\n  path: pts.csv\nmotion: {steps: 0}\n")
    err = load_error(path)
    assert where(err) == [(4, "motion.steps"), (2, "curve.path")]
    assert err.issues[1].file == str(tmp_path / "pts.csv")


def test_csv_too_few_points_points_at_config_line(tmp_path: Path) -> None:
    write(tmp_path, "pts.csv", "x,y,z\n1,2,3\n4,5,6\n")
    path = write(tmp_path, "c.yaml", "name: c\ncurve:\n  type: csv\n  path: pts.csv\n")
    issue = only_issue(load_error(path))
    assert (issue.file, issue.line, issue.key) == (str(path), 4, "curve.path")
    assert "has 2 points; at least 3 are needed" in issue.message


def test_csv_path_must_stay_in_config_folder(tmp_path: Path) -> None:
    write(tmp_path, "outside.csv", "0,0,0\n1,0,0\n2,0,0\n")
    cfg_dir = tmp_path / "cfg"
    path = write(cfg_dir, "c.yaml", "curve:\n  type: csv\n  path: ../outside.csv\n")
    issue = only_issue(load_error(path))
    assert (issue.line, issue.key) == (3, "curve.path")
    assert "outside the config file's folder" in issue.message
    path = write(cfg_dir, "abs.yaml", f"curve: {{type: csv, path: '{tmp_path / 'outside.csv'}'}}\n")
    assert "outside the config file's folder" in only_issue(load_error(path)).message
    # An absolute path that is inside the folder is fine.
    write(cfg_dir, "in.csv", "0,0,0\n1,0,0\n2,0,0\n")
    path = write(cfg_dir, "abs_in.yaml", f"curve: {{type: csv, path: '{cfg_dir / 'in.csv'}'}}\n")
    assert load_config(path).points is not None


@pytest.mark.skipif(not hasattr(os, "symlink"), reason="needs symlinks")
def test_csv_symlink_escape_refused(tmp_path: Path) -> None:
    write(tmp_path, "outside.csv", "0,0,0\n1,0,0\n2,0,0\n")
    cfg_dir = tmp_path / "cfg"
    cfg_dir.mkdir()
    (cfg_dir / "link.csv").symlink_to(tmp_path / "outside.csv")
    path = write(cfg_dir, "c.yaml", "curve: {type: csv, path: link.csv}\n")
    assert "outside the config file's folder" in only_issue(load_error(path)).message


def test_csv_missing_or_folder(tmp_path: Path) -> None:
    path = write(tmp_path, "c.yaml", "curve: {type: csv, path: none.csv}\n")
    issue = only_issue(load_error(path))
    assert (issue.line, issue.key) == (1, "curve.path")
    assert issue.message.startswith("CSV file 'none.csv' not found")
    (tmp_path / "sub").mkdir()
    path = write(tmp_path, "d.yaml", "curve: {type: csv, path: sub}\n")
    assert only_issue(load_error(path)).message == "'sub' is not a file"


def test_read_points_csv_direct(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    csv_path = tmp_path / "p.csv"
    csv_path.write_text("\ufeffX;Y;Z\n", encoding="utf-8")  # BOM, then a header of one column
    issue = only_issue(pytest.raises(ConfigError, read_points_csv, csv_path).value)
    assert (issue.file, issue.line, issue.key) == (str(csv_path), None, "curve.path")
    assert "has 0 points" in issue.message
    csv_path.write_text("1,2,3\n" * 5, encoding="utf-8")
    from fabgen.config import csv_points

    monkeypatch.setattr(csv_points, "MAX_CSV_ROWS", 4)
    err = pytest.raises(ConfigError, read_points_csv, csv_path, key="k", config_file="a.yaml")
    issue = only_issue(err.value)
    assert (issue.file, issue.key) == ("a.yaml", "k")
    assert "more than 4 points" in issue.message
    monkeypatch.setattr(csv_points, "MAX_CSV_ROWS", 200_000)
    csv_path.write_text("".join(f"{i},x,0\n" for i in range(30)), encoding="utf-8")
    issues = pytest.raises(ConfigError, read_points_csv, csv_path).value.issues
    # The first row is all numbers but one, so it is a bad row, not a header.
    assert [i.line for i in issues[:20]] == list(range(1, 21))
    assert issues[-1].message == "... and 10 more bad rows"
