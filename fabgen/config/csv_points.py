"""Reading curve points from a CSV file of ``x,y,z`` rows."""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np

from fabgen.config.bounded import Wording, read_bounded
from fabgen.config.errors import ConfigError, ConfigIssue, short_repr

__all__ = ["MAX_CSV_BYTES", "MAX_CSV_ROWS", "MIN_CSV_POINTS", "read_points_csv"]

MAX_CSV_BYTES = 50 * 1024 * 1024
MAX_CSV_ROWS = 200_000
MIN_CSV_POINTS = 3
# Past this many bad rows the rest is noise: the file is probably not a points file at all.
_MAX_ROW_ISSUES = 20
_AXES = ("x", "y", "z")


def _parse_float(cell: str) -> float | None:
    try:
        return float(cell)
    except ValueError:
        return None


def read_points_csv(
    path: Path, *, key: str = "curve.path", config_file: str | None = None
) -> np.ndarray:
    """Read a CSV file of points.

    The first non-empty row may be a header of non-numbers (e.g. ``x,y,z``); every other row
    must hold exactly three finite numbers. Blank lines and lines starting with ``#`` are skipped.

    Args:
        path: the CSV file.
        key: config key that named the file, used in error reports.
        config_file: config file that named the CSV file; problems with the CSV file as a
            whole (unreadable, too large, too few points) are reported against it, with line
            None. Defaults to the CSV file itself.

    Returns:
        ``(k, 3) float`` array of points, ``k >= 3``.

    Raises:
        ConfigError: with one issue per bad row (``<csv file>:<line>``), or one issue for a
            problem with the file as a whole.
    """
    csv_label = str(path)
    whole_file = config_file if config_file is not None else csv_label
    words = Wording(f"CSV file '{csv_label}'", f"at most {MAX_CSV_BYTES // 2**20} MB")
    text = read_bounded(path, MAX_CSV_BYTES, words, file=whole_file, key=key)
    rows, issues = _rows(text, csv_label, whole_file, key)
    if issues:
        raise ConfigError(issues)
    if len(rows) < MIN_CSV_POINTS:
        raise ConfigError(
            [
                ConfigIssue(
                    whole_file,
                    None,
                    key,
                    f"CSV file '{csv_label}' has {len(rows)} point{'s' if len(rows) != 1 else ''}; "
                    f"at least {MIN_CSV_POINTS} are needed",
                )
            ]
        )
    return np.asarray(rows, dtype=np.float64).reshape(-1, 3)


def _rows(
    text: str, csv_label: str, whole_file: str, key: str
) -> tuple[list[list[float]], list[ConfigIssue]]:
    """The points of a CSV file's text and the issues of its bad rows (at most
    :data:`_MAX_ROW_ISSUES`, then a count), or of too many points (on ``whole_file``)."""
    rows: list[list[float]] = []
    issues: list[ConfigIssue] = []
    bad_rows = 0
    first_row = True

    def bad(lineno: int, message: str) -> None:
        nonlocal bad_rows
        bad_rows += 1
        if bad_rows <= _MAX_ROW_ISSUES:
            issues.append(ConfigIssue(csv_label, lineno, key, message))

    for lineno, raw in enumerate(text.split("\n"), start=1):
        line = raw.rstrip("\r")
        stripped = line.strip()
        if not stripped or stripped.startswith("#"):
            continue
        try:
            # One line at a time, so a stray quote cannot swallow the following lines.
            cells = [c.strip() for c in next(csv.reader([line], skipinitialspace=True))]
        except csv.Error as exc:
            first_row = False
            bad(lineno, f"cannot read this row: {exc}")
            continue
        values = [_parse_float(c) for c in cells]
        if first_row:
            first_row = False
            if all(v is None for v in values):
                continue  # header row, e.g. "x,y,z"
        if len(cells) != 3:
            bad(lineno, f"expected 3 columns x, y, z, found {len(cells)}: {short_repr(stripped)}")
            continue
        problems = _cell_problems(cells, values)
        if problems:
            bad(lineno, "; ".join(problems))
            continue
        if len(rows) >= MAX_CSV_ROWS:
            issues.append(
                ConfigIssue(
                    whole_file,
                    None,
                    key,
                    f"CSV file '{csv_label}' has more than "
                    f"{MAX_CSV_ROWS} points; at most {MAX_CSV_ROWS} are allowed",
                )
            )
            break
        rows.append([v for v in values if v is not None])

    if bad_rows > _MAX_ROW_ISSUES:
        issues.append(
            ConfigIssue(csv_label, None, key, f"... and {bad_rows - _MAX_ROW_ISSUES} more bad rows")
        )
    return rows, issues


def _cell_problems(cells: list[str], values: list[float | None]) -> list[str]:
    """What is wrong with each of a row's three cells (empty, not a number, not finite)."""
    problems = []
    for axis, cell, value in zip(_AXES, cells, values, strict=True):
        if value is None:
            what = "is empty" if cell == "" else f"{short_repr(cell)} is not a number"
            problems.append(f"{axis} {what}")
        elif not math.isfinite(value):
            problems.append(f"{axis} is {cell}; only finite numbers are allowed")
    return problems
