"""Bad config files: every one gives exit status 2 and ``file:line: ...``, quickly, never a crash.

Each case runs ``fabgen.cli.main(["make", CONFIG, "-o", OUT, "--formats", "json", "-q"])``
in-process and must return 2 within :data:`TIME_LIMIT_S` seconds, with a first line of stderr
that starts with ``file:line:`` (the line given for the case) or ``file:`` (for problems with the
file as a whole), no traceback, and nothing written. ``--formats json`` keeps the few configs
that do build cheap; the formats themselves are not what is tested here.

Then Hypothesis mutates a valid config (deletes, duplicates, replaces characters and lines,
inserts lines of trouble) and writes made-up text, bytes and CSV files: ``main()`` must return
0 or 2 (1 only for a failing write, never here), print no traceback and raise nothing.
"""

from __future__ import annotations

import contextlib
import io
import os
import re
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
from hypothesis import event, given, note, settings
from hypothesis import strategies as st

from fabgen.cli import main
from fabgen.config import MAX_CONFIG_BYTES, MAX_ISSUES

#: Seconds each bad config may take, from reading the file to the exit status: a bound that
#: catches a hang or a parse that grows with the square of the input (a 4.9 MB file took 37 s),
#: with room for a busy machine (the slowest case, the alias bomb, takes 0.3 to 2 s; 8 s was
#: seen with twelve jobs on the two cores). The README's Limits table states it.
TIME_LIMIT_S = 15.0
SCALE = 100 if os.environ.get("HYPOTHESIS_PROFILE") == "long" else 1

VALID = """\
name: fuzz
curve:
  type: helix
  radius: 60
  pitch: 40
  turns: 0.5
  samples: 12
pattern:
  type: strip
  fold_angle: 90
  width: 10
motion:
  steps: 3
"""
LINE = {key: n for n, key in enumerate([ln.split(":")[0].strip() for ln in VALID.splitlines()], 1)}


def run_make(config: Path, out: Path) -> tuple[int, str, float]:
    """``main`` in-process: exit status, stderr, seconds. Exceptions propagate (a failure)."""
    err = io.StringIO()
    start = time.monotonic()
    with (
        contextlib.redirect_stderr(err),
        contextlib.redirect_stdout(io.StringIO()),
        np.errstate(all="ignore"),
    ):
        status = main(["make", str(config), "-o", str(out), "--formats", "json", "-q"])
    return status, err.getvalue(), time.monotonic() - start


def with_line(key: str, value: str) -> str:
    """VALID with the value of one key replaced (its line stays :data:`LINE` [key])."""
    return re.sub(rf"^(\s*{key}:).*$", rf"\g<1> {value}", VALID, count=1, flags=re.M)


@dataclass(frozen=True)
class Case:
    """A bad config: its files (``config.yaml`` and any others) and where the message points.

    ``where`` is ``(file, line)``: the file named first on stderr (relative to the case's
    folder) and its line, or None for a problem with the file as a whole.
    """

    files: dict
    where: tuple[str, int | None] = ("config.yaml", None)


def yaml_case(text: str | bytes, line: int | None) -> Case:
    return Case({"config.yaml": text}, ("config.yaml", line))


def csv_case(csv: str | bytes | None, where: tuple[str, int | None], path="points.csv") -> Case:
    config = f"curve:\n  type: csv\n  path: {path}\n"
    files = {"config.yaml": config}
    if csv is not None:
        files["points.csv"] = csv
    return Case(files, where)


NESTED = "curve: " + "[" * 20000 + "]" * 20000 + "\n"
NESTED_MAP = "curve: " + "{a: " * 5000 + "1" + "}" * 5000 + "\n"
LAUGHS = (
    "".join(
        f"{a}: &{a} [{', '.join(['*' + b] * 9 if b else ['x'] * 9)}]\n"
        for a, b in zip("abcdefgh", ["", *"abcdefg"], strict=True)
    )
    + "curve: {type: helix, radius: 1, pitch: 1}\n"
)

CASES = {
    # the file itself
    "empty": yaml_case("", None),
    "only a comment": yaml_case("# nothing here\n", None),
    "binary garbage": yaml_case(bytes(range(256)) * 40, None),
    "latin-1": yaml_case("name: caf\xe9\n".encode("latin-1") + VALID.encode(), None),
    "utf-16": yaml_case(VALID.encode("utf-16"), None),
    "gzip": yaml_case(b"\x1f\x8b\x08\x00" + bytes(range(200)), None),
    "NUL character": yaml_case(VALID.replace("name: fuzz", "name: fu\x00zz"), 1),
    "control character": yaml_case(VALID.replace("name: fuzz", "name: fu\x07zz"), 1),
    "too large (6 MB)": yaml_case(b"# " + b"x" * (6 * 2**20) + b"\n", None),
    # YAML syntax
    "unclosed list": yaml_case("curve: [1, 2\n", 2),
    "tab indent": yaml_case("curve:\n\ttype: helix\n", 2),
    "bad indent": yaml_case(VALID.replace("  pitch: 40", "   pitch: 40"), LINE["pitch"]),
    "two documents": yaml_case(VALID + "---\n" + VALID, LINE["steps"] + 1),
    "python tag": yaml_case("curve: !!python/object/apply:os.system ['true']\n", 1),
    "custom tag": yaml_case("curve: !thing {type: helix}\n", 1),
    "binary tag": yaml_case("curve: !!binary aGVsbG8=\n", 1),
    "merge of a number": yaml_case("curve:\n  <<: 5\n", 1),
    "list as key": yaml_case("? [a, b]\n: 1\ncurve: {type: helix, radius: 1, pitch: 1}\n", 1),
    "deeply nested lists": yaml_case(NESTED, None),
    "deeply nested maps": yaml_case(NESTED_MAP, None),
    "billion laughs": yaml_case(LAUGHS, None),
    # structure
    "a list": yaml_case("- 1\n- 2\n", 1),
    "a number": yaml_case("42\n", 1),
    "no curve": yaml_case("pattern: {type: strip}\n", 1),
    "empty curve": yaml_case("curve:\n", 1),
    "missing radius": yaml_case(VALID.replace("  radius: 60\n", ""), LINE["curve"]),
    "missing curve type": yaml_case(VALID.replace("  type: helix\n", ""), LINE["curve"]),
    "unknown pattern type": yaml_case(
        VALID.replace("  type: strip", "  type: origami"), LINE["pattern"] + 1
    ),
    "extra key": yaml_case(VALID + "colour: red\n", LINE["steps"] + 1),
    "misspelt key": yaml_case(VALID.replace("  width: 10", "  widht: 10"), LINE["width"]),
    "duplicate key": yaml_case(VALID + "name: again\n", LINE["steps"] + 1),
    "duplicate nested key": yaml_case(
        VALID.replace("  width: 10", "  width: 10\n  width: 11"), LINE["width"] + 1
    ),
    "units": yaml_case(VALID + "units: inch\n", LINE["steps"] + 1),
    # wrong types
    "text for a number": yaml_case(with_line("radius", "sixty"), LINE["radius"]),
    "quoted number": yaml_case(with_line("radius", "'60'"), LINE["radius"]),
    "boolean": yaml_case(with_line("radius", "true"), LINE["radius"]),
    "list for a number": yaml_case(with_line("radius", "[60]"), LINE["radius"]),
    "mapping for a number": yaml_case(with_line("radius", "{r: 60}"), LINE["radius"]),
    "float samples": yaml_case(with_line("samples", "12.5"), LINE["samples"]),
    "date name": yaml_case(with_line("name", "2024-01-01"), LINE["name"]),
    "side 0": yaml_case(VALID.replace("  width: 10", "  width: 10\n  side: 0"), LINE["width"] + 1),
    "side true": yaml_case(
        VALID.replace("  width: 10", "  width: 10\n  side: true"), LINE["width"] + 1
    ),
    "name with a path": yaml_case(with_line("name", "../../etc/evil"), LINE["name"]),
    "name too long": yaml_case(with_line("name", "a" * 300), LINE["name"]),
    "empty output dir": yaml_case(VALID + "output:\n  dir: ''\n", LINE["steps"] + 2),
    # non-finite, negative, zero, huge
    ".nan": yaml_case(with_line("radius", ".nan"), LINE["radius"]),
    ".NaN fold angle": yaml_case(with_line("fold_angle", ".NaN"), LINE["fold_angle"]),
    ".inf": yaml_case(with_line("radius", ".inf"), LINE["radius"]),
    "-.inf pitch": yaml_case(with_line("pitch", "-.inf"), LINE["pitch"]),
    "1e400 overflows": yaml_case(with_line("width", "1e400"), LINE["width"]),
    "negative radius": yaml_case(with_line("radius", "-5"), LINE["radius"]),
    "zero radius": yaml_case(with_line("radius", "0"), LINE["radius"]),
    "1e-400 underflows to zero": yaml_case(with_line("radius", "1e-400"), LINE["radius"]),
    "zero width": yaml_case(with_line("width", "0"), LINE["width"]),
    "negative width": yaml_case(with_line("width", "-1"), LINE["width"]),
    "zero turns": yaml_case(with_line("turns", "0"), LINE["turns"]),
    "fold angle 0": yaml_case(with_line("fold_angle", "0"), LINE["fold_angle"]),
    "fold angle 180": yaml_case(with_line("fold_angle", "180"), LINE["fold_angle"]),
    "samples 10**9": yaml_case(with_line("samples", "1000000000"), LINE["samples"]),
    "samples 1e9": yaml_case(with_line("samples", "1e9"), LINE["samples"]),
    "samples 1": yaml_case(with_line("samples", "1"), LINE["samples"]),
    "steps 10**9": yaml_case(with_line("steps", "1000000000"), LINE["steps"]),
    "steps 0": yaml_case(with_line("steps", "0"), LINE["steps"]),
    "a width no panel survives": yaml_case(with_line("width", "1e6"), LINE["width"]),
    "a fold angle no ruling survives": yaml_case(
        with_line("fold_angle", "0.01").replace("pitch: 40", "pitch: 4000"), LINE["fold_angle"]
    ),
    # points
    "point of 2 numbers": yaml_case(
        "curve:\n  type: polyline\n  points: [[0, 0, 0], [1, 2], [3, 4, 5]]\n", 3
    ),
    "point with .nan": yaml_case(
        "curve:\n  type: polyline\n  points: [[0, 0, 0], [1, .nan, 0], [2, 0, 1]]\n", 3
    ),
    "too few points": yaml_case("curve:\n  type: polyline\n  points: [[0, 0, 0], [1, 0, 0]]\n", 3),
    "repeated points only": yaml_case(
        "curve:\n  type: polyline\n  points: [[1, 1, 1], [1, 1, 1], [1, 1, 1]]\n", 3
    ),
    "a 180 degree turn": yaml_case(
        "curve:\n  type: polyline\n  points: [[0, 0, 0], [1, 0, 0], [0, 0, 0]]\n", 3
    ),
    "too few control points": yaml_case(
        "curve:\n  type: bspline\n  degree: 5\n  control_points: [[0, 0, 0], [1, 0, 0], [1, 1, 0]]"
        "\n",
        4,
    ),
    "zero-length B-spline": yaml_case(
        "curve:\n  type: bspline\n  control_points: [[2, 2, 2], [2, 2, 2], [2, 2, 2], [2, 2, 2]]\n",
        3,
    ),
    # CSV files
    "CSV bad rows": csv_case(
        'x,y,z\n0,0,0\n1,2\n1,a,3\n4,5,6,7\n,,\n1,nan,0\n1,inf,0\n"open,1,2\n', ("points.csv", 3)
    ),
    "CSV empty": csv_case("", ("config.yaml", 3)),
    "CSV header only": csv_case("x,y,z\n", ("config.yaml", 3)),
    "CSV two points": csv_case("0,0,0\n1,1,1\n", ("config.yaml", 3)),
    "CSV semicolons": csv_case("0;0;0\n1;1;1\n2;0;1\n", ("points.csv", 2)),
    "CSV binary": csv_case(bytes(range(128, 256)) * 8, ("points.csv", 1)),
    "CSV all repeated": csv_case("0,0,0\n0,0,0\n0,0,0\n", ("config.yaml", 3)),
    "CSV missing": csv_case(None, ("config.yaml", 3), path="nope.csv"),
    "CSV outside the folder": csv_case(None, ("config.yaml", 3), path="../outside.csv"),
    "CSV absolute path": csv_case(None, ("config.yaml", 3), path="/etc/hostname"),
    "CSV path is the folder": csv_case(None, ("config.yaml", 3), path="."),
    "CSV empty path": csv_case(None, ("config.yaml", 3), path="''"),
}


def _materialise(case: Case, folder: Path) -> Path:
    for name, content in case.files.items():
        path = folder / name
        if isinstance(content, bytes):
            path.write_bytes(content)
        else:
            path.write_text(content, encoding="utf-8")
    return folder / "config.yaml"


def assert_bad_input(config: Path, out: Path, where: tuple[Path, int | None]) -> None:
    status, stderr, seconds = run_make(config, out)
    assert "Traceback" not in stderr, stderr
    assert status == 2, f"exit {status}: {stderr}"
    assert seconds < TIME_LIMIT_S, f"{seconds:.1f} s"
    first = stderr.splitlines()[0] if stderr else ""
    file, line = where
    prefix = f"{file}:" if line is None else f"{file}:{line}:"
    assert first.startswith(prefix + " "), f"expected {prefix!r}, got {first!r}"
    assert len(first) > len(prefix) + 5, "no message"
    assert not out.exists(), "a refused config wrote its output folder"


@pytest.mark.parametrize("name", list(CASES))
def test_a_bad_config_is_refused_with_file_and_line(tmp_path, name):
    case = CASES[name]
    folder = tmp_path / "cfg"
    folder.mkdir()
    config = _materialise(case, folder)
    file = folder / case.where[0] if case.where[0] != "config.yaml" else config
    assert_bad_input(config, tmp_path / "out", (file, case.where[1]))


def test_a_missing_config_or_a_folder(tmp_path):
    assert_bad_input(tmp_path / "nope.yaml", tmp_path / "out", (tmp_path / "nope.yaml", None))
    assert_bad_input(tmp_path, tmp_path / "out", (tmp_path, None))


def test_csv_paths_that_leave_the_folder_by_a_link(tmp_path):
    folder = tmp_path / "cfg"
    folder.mkdir()
    (tmp_path / "outside.csv").write_text("0,0,0\n1,0,0\n1,1,1\n")
    (folder / "inside.csv").symlink_to(tmp_path / "outside.csv")
    (folder / "loop.csv").symlink_to(folder / "loop.csv")
    for link in ("inside.csv", "loop.csv"):
        config = folder / f"{link}.yaml"
        config.write_text(f"curve:\n  type: csv\n  path: {link}\n", encoding="utf-8")
        assert_bad_input(config, tmp_path / "out", (config, 3))


def test_many_bad_csv_rows_are_reported_in_bounded_time(tmp_path):
    (tmp_path / "points.csv").write_text("x,y,z\n" + "1,2\n" * 150_000)
    config = tmp_path / "config.yaml"
    config.write_text("curve:\n  type: csv\n  path: points.csv\n", encoding="utf-8")
    assert_bad_input(config, tmp_path / "out", (tmp_path / "points.csv", 2))


# --- found by these tests, fixed: absurd sizes, unreadable values, large files -------------


@pytest.mark.parametrize(
    "text, line, allowed",
    [
        (with_line("radius", "1e50"), LINE["radius"], "between 1e-09 and 1000000000"),
        (with_line("width", "1e-20"), LINE["width"], "between 1e-09 and 1000000000"),
        (with_line("width", "1e-5"), LINE["width"], "at least 0.00012 mm (1e-06 of it)"),
        (with_line("pitch", "-1e10"), LINE["pitch"], "between -1000000000 and 1000000000"),
        (with_line("turns", "1e6"), LINE["turns"], "at most 1000"),
        (
            "curve:\n  type: polyline\n"
            "  points: [[0, 0, 0], [1e300, 1e300, 0], [2e300, 0, 1e300]]\n",
            3,
            "between -1000000000 and 1000000000",
        ),
        (
            "curve:\n  type: polyline\n  points: [[0, 0, 0], [1e9, 1e9, 0], [1e9, 0, 1e9]]\n",
            1,
            "pattern.width: 20 mm (not in the file, so its default) is too small",
        ),
        (
            VALID + "fabrication:\n  sheet: [600, 1e-12]\n",
            LINE["steps"] + 2,
            "between 1e-09 and 1000000000",
        ),
    ],
    ids=[
        "radius 1e50",
        "width 1e-20",
        "width 1e-5 on a 120 mm helix",
        "pitch -1e10",
        "turns 1e6",
        "points near 1e300",
        "default width on a 1e9 mm curve",
        "sheet",
    ],
)
def test_absurd_sizes_are_refused_not_crashed(tmp_path, text, line, allowed):
    # (They used to crash: radius 1e50 in the ribbon, width 1e-20 and points near 1e300 in
    # an SVD of kinematics.motion.rigid_fit.)
    config = tmp_path / "config.yaml"
    config.write_text(text, encoding="utf-8")
    status, stderr, _ = run_make(config, tmp_path / "out")
    assert status == 2, f"exit {status}: {stderr}"
    assert stderr.startswith(f"{config}:{line}: "), stderr
    assert allowed in stderr.splitlines()[0], stderr


@pytest.mark.parametrize(
    "text",
    [
        with_line("radius", "1e9").replace("width: 10", "width: 2e3"),
        with_line("width", "1.2e-4"),
        with_line("radius", "1e-6")
        .replace("pitch: 40", "pitch: 1e-6")
        .replace("width: 10", "width: 1e-6"),
        "curve:\n  type: polyline\n  points: [[0, 0, 0], [1e9, 1e9, 0], [1e9, 0, 1e9]]\n"
        "pattern: {type: strip, width: 1e4}\n",
    ],
    ids=["radius 1e9", "width 1e-6 of the helix", "a helix of 1e-6 mm", "points near 1e9"],
)
def test_sizes_at_the_bounds_are_built_or_refused_by_the_geometry(tmp_path, text):
    config = tmp_path / "config.yaml"
    config.write_text(text, encoding="utf-8")
    status, stderr, seconds = run_make(config, tmp_path / "out")
    assert "Traceback" not in stderr, stderr
    assert status in (0, 2), f"exit {status}: {stderr}"
    assert seconds < TIME_LIMIT_S, f"{seconds:.1f} s"
    if status == 2:
        assert re.match(rf"{re.escape(str(config))}:\d+: \S", stderr), stderr
    else:
        assert (tmp_path / "out" / "report.json").is_file()


@pytest.mark.parametrize(
    "text, line, words",
    [
        (with_line("samples", "9" * 5000), LINE["samples"], "5000 characters"),
        ('curve:\n  type: csv\n  path: "a\\0b.csv"\n', 3, "NUL"),
    ],
    ids=["5000-digit integer", "NUL in a CSV path"],
)
def test_unexpected_values_are_reported_on_their_line(tmp_path, text, line, words):
    config = tmp_path / "config.yaml"
    config.write_text(text, encoding="utf-8")
    status, stderr, _ = run_make(config, tmp_path / "out")
    assert status == 2
    assert stderr.startswith(f"{config}:{line}: "), stderr
    assert words in stderr, stderr


#: Runs argv[1:] and prints its peak memory: the only child of a fresh interpreter.
_PEAK = (
    "import resource, subprocess, sys; subprocess.run(sys.argv[1:], capture_output=True); "
    "print(resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss)"
)


def _peak_memory_kb(config: Path, out: Path) -> int:
    """Peak memory of ``fabgen make`` in a fresh process, in kB."""
    cmd = [sys.executable, "-m", "fabgen.cli", "make", str(config), "-o", str(out)]
    wrapper = [sys.executable, "-c", _PEAK, *cmd, "--formats", "json", "-q"]
    done = subprocess.run(wrapper, capture_output=True, text=True, timeout=120, check=True)
    return int(done.stdout)


#: Peak memory (kB) of a run on a config near MAX_CONFIG_BYTES, refused or built: about
#: 100 MB are measured, 50 to 70 of them the interpreter and the imports.
MEMORY_LIMIT_KB = 300_000


def _fill(head: str, row, limit: int) -> str:
    """``head`` and then as many ``row(i)`` lines as fit in ``limit`` bytes."""
    parts, size, i = [head], len(head), 0
    while size + len(row(i)) <= limit:
        parts.append(row(i))
        size += len(row(i))
        i += 1
    return "".join(parts)


@pytest.mark.parametrize("kind", ["points", "unknown keys", "bad points"])
def test_a_config_near_the_size_limit_is_answered_in_bounded_time(tmp_path, kind):
    # (A 4.9 MB list of points took 37 s to load: the pure-Python YAML parser; 100,000 unknown
    # keys 17 s, most of it wording 100,000 messages. Now: libyaml, the first MAX_ISSUES
    # problems worded, and a smaller MAX_CONFIG_BYTES.)
    head = {
        "points": "curve:\n  type: polyline\n  samples: 10\n  points:\n",
        "unknown keys": "curve: {type: helix, radius: 1, pitch: 1}\n",
        "bad points": "curve:\n  type: polyline\n  points:\n",
    }[kind]
    row = {
        "points": lambda i: f"    - [{i}.5, {i % 7}.25, {i % 5}.5]\n",
        "unknown keys": lambda i: f"k{i}: 1\n",
        "bad points": lambda i: f"    - [{i}.5, x, .nan]\n",
    }[kind]
    config = tmp_path / "config.yaml"
    config.write_text(_fill(head, row, MAX_CONFIG_BYTES))
    assert MAX_CONFIG_BYTES - 100 < config.stat().st_size <= MAX_CONFIG_BYTES
    status, stderr, seconds = run_make(config, tmp_path / "o")
    assert "Traceback" not in stderr, stderr
    assert seconds < TIME_LIMIT_S, f"{seconds:.1f} s"
    peak_kb = _peak_memory_kb(config, tmp_path / "o")
    assert peak_kb < MEMORY_LIMIT_KB, f"{peak_kb} kB"
    if kind == "points":
        assert status in (0, 2), stderr
        return
    assert status == 2, stderr
    lines = stderr.splitlines()
    assert lines[0].startswith(f"{config}:"), lines[0]
    assert len(lines) == MAX_ISSUES + 1, len(lines)
    assert re.fullmatch(rf"{re.escape(str(config))}: \.\.\. and \d+ more problems .*", lines[-1])


def test_a_config_past_the_size_limit_is_refused_at_once(tmp_path):
    config = tmp_path / "config.yaml"
    config.write_text(VALID + "# " + "x" * MAX_CONFIG_BYTES + "\n")
    status, stderr, _ = run_make(config, tmp_path / "out")
    assert status == 2
    assert stderr.startswith(f"{config}: file is too large"), stderr
    assert f"{MAX_CONFIG_BYTES // 1024} kB" in stderr and "CSV" in stderr, stderr


# --- Hypothesis: mutated and made-up configs --------------------------------------------------

TROUBLE = [
    "  samples: 1e9",
    "  samples: 100000000000000000000",
    "  radius: .nan",
    "  width: -.inf",
    "  fold_angle: 180",
    "  side: 0",
    "curve: *nothing",
    "x: &a [*a]",
    "<<: {}",
    "pattern: {type: cellular, cells: [0, 2]}",
    "pattern: {type: tessellation, strips_left: []}",
    "output: {formats: [exe]}",
    "  - [1, 2, 3]",
    "\t",
    "'",
    '"',
    "? ",
    "- ",
    "{",
    "]",
    "%YAML 1.1",
    "--- !!str",
    "...",
]


OPS = ["number"] * 4 + ["char", "dup_char", "del_char", "del_line", "dup_line", "swap", "insert"]


@st.composite
def mutated(draw) -> str:
    lines = VALID.splitlines(keepends=True)
    for _ in range(draw(st.integers(1, 3))):
        op = draw(st.sampled_from(OPS))
        text = "".join(lines)
        digits = [i for i, c in enumerate(text) if c.isdigit()]
        if op == "number" and digits:  # a value changes, the file stays valid YAML
            i = draw(st.sampled_from(digits))
            c = draw(st.sampled_from(list("0123456789") + ["", "00", "-", ".", "e-3", "e3"]))
            lines = (text[:i] + c + text[i + 1 :]).splitlines(keepends=True) or [""]
            continue
        if op in ("char", "dup_char", "del_char") and text:
            i = draw(st.integers(0, len(text) - 1))
            c = draw(st.sampled_from(list(":-[]{},#&*!|>'\"%@` \t\n.0123456789eE+-_axyz")))
            text = {
                "char": text[:i] + c + text[i + 1 :],
                "dup_char": text[:i] + text[i] + text[i:],
                "del_char": text[:i] + text[i + 1 :],
            }[op]
            lines = text.splitlines(keepends=True) or [""]
        elif op == "del_line" and lines:
            lines.pop(draw(st.integers(0, len(lines) - 1)))
        elif op == "dup_line" and lines:
            i = draw(st.integers(0, len(lines) - 1))
            lines.insert(i, lines[i])
        elif op == "swap" and len(lines) > 1:
            i, j = draw(st.integers(0, len(lines) - 1)), draw(st.integers(0, len(lines) - 1))
            lines[i], lines[j] = lines[j], lines[i]
        elif op == "insert":
            i = draw(st.integers(0, len(lines)))
            lines.insert(i, draw(st.sampled_from(TROUBLE)) + "\n")
    return "".join(lines)


def _assert_answered(config: Path, out: Path) -> int:
    status, stderr, seconds = run_make(config, out)
    note(stderr)
    assert "Traceback" not in stderr, stderr
    assert status in (0, 2), f"exit {status}: {stderr}"
    assert seconds < TIME_LIMIT_S, f"{seconds:.1f} s"
    if status == 2:
        assert re.match(rf"{re.escape(str(config.parent))}/[^:\n]+(:\d+)?: \S", stderr), stderr
    event("built" if status == 0 else "refused")
    return status


@settings(max_examples=80 * SCALE)
@given(text=mutated())
def test_a_mutated_config_is_built_or_refused(tmp_path_factory, text):
    note(repr(text))
    folder = tmp_path_factory.mktemp("mut")
    config = folder / "config.yaml"
    config.write_text(text, encoding="utf-8")
    _assert_answered(config, folder / "out")


@settings(max_examples=25 * SCALE)
@given(data=st.one_of(st.binary(max_size=400), st.text(max_size=400).map(str.encode)))
def test_made_up_bytes_are_refused(tmp_path_factory, data):
    folder = tmp_path_factory.mktemp("bytes")
    config = folder / "config.yaml"
    config.write_bytes(data)
    _assert_answered(config, folder / "out")


cells = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
    st.integers(-(10**30), 10**30).map(str),
    st.sampled_from(["", " ", "x", "nan", "inf", "-inf", "1e999", '"', "1,2", "0x10", "١"]),
)
rows = st.lists(cells, min_size=0, max_size=5).map(",".join)


@settings(max_examples=25 * SCALE)
@given(lines=st.lists(rows, max_size=12))
def test_made_up_csv_files_are_built_or_refused(tmp_path_factory, lines):
    folder = tmp_path_factory.mktemp("csv")
    (folder / "points.csv").write_text("\n".join(lines), encoding="utf-8")
    config = folder / "config.yaml"
    config.write_text("curve:\n  type: csv\n  path: points.csv\nmotion: {steps: 2}\n")
    _assert_answered(config, folder / "out")
