"""Reading curve points from a CSV file of ``x,y,z`` rows."""

from __future__ import annotations

import csv
import math
import stat
from pathlib import Path

import numpy as np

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

    def fail(message: str) -> ConfigError:
        return ConfigError([ConfigIssue(whole_file, None, key, message)])

    try:
        st = path.stat()
        if not stat.S_ISREG(st.st_mode):
            raise fail(f"CSV file '{csv_label}' is not a regular file")
        if st.st_size > MAX_CSV_BYTES:
            raise fail(
                f"CSV file '{csv_label}' is too large ({st.st_size / 2**20:.1f} MB); "
                f"at most {MAX_CSV_BYTES // 2**20} MB"
            )
        with open(path, "rb") as f:
            # Read one byte past the limit: the file may have grown since stat().
            data = f.read(MAX_CSV_BYTES + 1)
    except OSError as exc:
        raise fail(f"cannot read CSV file '{csv_label}': {exc.strerror or exc}") from exc
    if len(data) > MAX_CSV_BYTES:
        raise fail(f"CSV file '{csv_label}' is too large; at most {MAX_CSV_BYTES // 2**20} MB")
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        line = data.count(b"\n", 0, exc.start) + 1
        raise ConfigError(
            [
                ConfigIssue(
                    csv_label,
                    line,
                    key,
                    f"not UTF-8 text (invalid byte 0x{data[exc.start]:02x}); save it as UTF-8",
                )
            ]
        ) from exc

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
        problems = []
        for axis, cell, value in zip(_AXES, cells, values, strict=True):
            if value is None:
                what = "is empty" if cell == "" else f"{short_repr(cell)} is not a number"
                problems.append(f"{axis} {what}")
            elif not math.isfinite(value):
                problems.append(f"{axis} is {cell}; only finite numbers are allowed")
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
    if issues:
        raise ConfigError(issues)
    if len(rows) < MIN_CSV_POINTS:
        raise fail(
            f"CSV file '{csv_label}' has {len(rows)} point{'s' if len(rows) != 1 else ''}; "
            f"at least {MIN_CSV_POINTS} are needed"
        )
    return np.asarray(rows, dtype=np.float64).reshape(-1, 3)
