"""Loading a config file: read, parsed with line numbers, validated by the models in ``models``.

Every problem is reported as a ``ConfigIssue`` with the file, the line and the dotted key path,
worded for the designer who wrote the file. All problems of a file are collected and raised
together in one ``ConfigError``; ``load_config`` raises nothing else. The YAML is read by
``yaml_lines``, pydantic's errors are worded by ``messages``; this module puts them together
and adds the checks across keys: a CSV or CAD file's points, pattern sizes against the curve.
"""

from __future__ import annotations

import re
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TypeVar

import numpy as np
import yaml
from pydantic import ValidationError

from fabgen.config.bounded import Wording, read_bounded
from fabgen.config.csv_points import read_points_csv
from fabgen.config.curve_files import read_curve_file
from fabgen.config.errors import (
    MAX_ISSUES,
    ConfigError,
    ConfigIssue,
    KeyPath,
    _dotted,
    _fail,
    _line_for,
    short_repr,
)
from fabgen.config.messages import _describe, _model_issues
from fabgen.config.models import FILE_UNITS, MIN_RELATIVE_SIZE, Config
from fabgen.config.yaml_lines import YamlTree, compose, line_of

__all__ = [
    "MAX_CONFIG_BYTES",
    "LoadedConfig",
    "load_config",
    "only_config_errors",
    "read_mapping",
    "validated",
]

#: A config file is hand-written and small; long point lists belong in a CSV file
#: (``curve: {type: csv}``), which is read far faster than YAML. A file of this size (some
#: 10,000 points, or 27,000 keys) loads in about half a second with libyaml (the pure-Python
#: parser is several times slower).
MAX_CONFIG_BYTES = 256 * 1024
_TOO_LARGE = (
    f"a config file may be at most {MAX_CONFIG_BYTES // 1024} kB; "
    "put a long list of points in a CSV file (curve type csv)"
)

T = TypeVar("T")


@dataclass(frozen=True, eq=False)  # eq=False: field-wise == is ambiguous on numpy arrays
class LoadedConfig:
    """A validated config and what was derived from its location.

    Attributes:
        config: the validated model.
        path: the config file.
        name: ``config.name``, or the config file's stem made safe for file names.
        output_dir: absolute output folder: ``config.output.dir`` or ``output/<name>``,
            relative paths taken from the current working directory.
        points: ``(k, 3) float`` points read from the CSV file for ``curve.type: csv``, or
            the chosen curve of the CAD file (mm) for ``curve.type: file``; otherwise None.
        lines: line of every key path in the file, for messages about values that were
            valid alone but refused by a later stage.
        data: the config as plain data (mappings, lists, scalars), as written.
        text: the config file's text; "" for a config given as data (:meth:`as_text`).
    """

    config: Config
    path: Path
    name: str
    output_dir: Path
    points: np.ndarray | None
    lines: dict[KeyPath, int] = field(default_factory=dict)
    data: dict[str, Any] = field(default_factory=dict)
    text: str = ""

    def line_of(self, key: str) -> int | None:
        """Line of a dotted key (``pattern.width``), else of its deepest parent in the file;
        None when not even its section is in the file."""
        parts: KeyPath = tuple(key.split(".")) if key else ()
        for n in range(len(parts), 0, -1):
            if parts[:n] in self.lines:
                return self.lines[parts[:n]]
        return None

    def as_text(self) -> str:
        """The config as text: the file's, or YAML written from :attr:`data` (made on demand:
        a sweep makes thousands of configs and shows a few)."""
        return self.text or yaml.safe_dump(self.data, sort_keys=False, default_flow_style=None)

    def has_key(self, key: str) -> bool:
        """Whether a dotted key is written in the file (not left to its default)."""
        return tuple(key.split(".")) in self.lines


class _ConfigWording(Wording):
    """The refusals of a config file: the issue's location already names the file."""

    def size(self, n_bytes: int) -> str:
        return f"{n_bytes / 1024:.0f} kB"

    def folder(self) -> str:
        return "is a folder, not a config file"

    def not_regular(self) -> str:
        return "is not a regular file"

    def not_found(self, reason: str) -> str:
        return "file not found"

    def unreadable(self, reason: str) -> str:
        return f"cannot read the file: {reason}"

    def not_utf8(self, byte: int, line: int) -> tuple[int | None, str]:
        return None, (
            f"is not UTF-8 text (invalid byte 0x{byte:02x} on line {line}); save it as UTF-8"
        )


_CONFIG_WORDING = _ConfigWording("file", _TOO_LARGE)


def _safe_stem(stem: str) -> str:
    # The stem becomes part of output file names; keep it portable, as `name` must be.
    safe = re.sub(r"[^A-Za-z0-9_.-]", "_", stem)
    if safe.startswith("."):
        safe = "_" + safe[1:]
    return safe or "config"


def _csv_points(
    data: dict[str, Any], config_path: Path, file: str, lines: dict[KeyPath, int]
) -> tuple[np.ndarray | None, list[ConfigIssue]]:
    """Points of a csv or file curve, checked even when other parts of the config have
    errors."""
    curve = data.get("curve")
    if not isinstance(curve, dict) or curve.get("type") not in ("csv", "file"):
        return None, []
    raw = curve.get("path")
    if not isinstance(raw, str) or not raw:
        return None, []  # the model reports it
    what = "CSV file" if curve["type"] == "csv" else "curve file"
    key_path: KeyPath = ("curve", "path")
    line = _line_for(key_path, lines)

    def issue(message: str) -> tuple[None, list[ConfigIssue]]:
        return None, [ConfigIssue(file, line, "curve.path", message)]

    if "\0" in raw:
        # The OS cannot take it (pathlib raises "embedded null byte"); usually a stray "\0".
        return issue(f"{short_repr(raw)} contains a NUL character, which no file name can hold")
    folder = config_path.parent
    given = Path(raw)
    target = given if given.is_absolute() else folder / given
    try:
        base = folder.resolve()
        resolved = target.resolve()
    except (OSError, RuntimeError, ValueError) as exc:  # RuntimeError: a symlink loop (< 3.13)
        return issue(f"cannot resolve {short_repr(raw)}: {exc}")
    if not resolved.is_relative_to(base):
        return issue(
            f"{short_repr(raw)} is outside the config file's folder ({base}); the {what} "
            "must be in that folder or a subfolder"
        )
    if not resolved.exists():
        return issue(f"{what} {short_repr(raw)} not found (looked for {resolved})")
    if not resolved.is_file():
        return issue(f"{short_repr(raw)} is not a file")
    try:
        return _read_points(curve, target, file), []
    except ConfigError as exc:
        # Problems with the file as a whole point at the line of their key in the config.
        return None, [
            i._replace(line=_line_for(tuple(i.key.split(".")), lines) or line)
            if i.file == file and i.line is None
            else i
            for i in exc.issues
        ]


def _read_points(curve: dict[str, Any], target: Path, file: str) -> np.ndarray | None:
    """The points of a csv curve, or of a file curve whose select and units are valid (the
    model reports them otherwise)."""
    if curve["type"] == "csv":
        return read_points_csv(target, key="curve.path", config_file=file)
    select, units = curve.get("select"), curve.get("units")
    if not (select is None or isinstance(select, str) or type(select) is int):
        return None
    if units is not None and units not in FILE_UNITS:
        return None
    label = str(curve["path"])
    return read_curve_file(target, select=select, units=units, label=label, file=file)


#: Pattern keys that are sizes in mm, compared with the curve's extent.
_SIZE_KEYS = ("width", "amplitude", "width_a", "width_b", "strips_left", "strips_right")


def _curve_extent(config: Config, points: np.ndarray | None) -> float:
    """Largest side (mm) of the box around the curve (control points for a B-spline)."""
    curve = config.curve
    if curve.type == "helix":
        return max(2 * curve.radius, abs(curve.pitch) * curve.turns)
    given = points if curve.type in ("csv", "file") else getattr(curve, "points", None)
    if given is None:
        given = getattr(curve, "control_points", None)
    return float(np.ptp(np.asarray(given, dtype=float), axis=0).max()) if given is not None else 0.0


def _relative_size_issues(
    config: Config, points: np.ndarray | None, file: str, lines: dict[KeyPath, int]
) -> list[ConfigIssue]:
    """Pattern sizes below :data:`MIN_RELATIVE_SIZE` of the curve's extent."""
    extent = _curve_extent(config, points)
    least = MIN_RELATIVE_SIZE * extent
    issues = []
    for key in _SIZE_KEYS:
        value = getattr(config.pattern, key, None)
        if value is None:
            continue
        items = [(key, v) for v in value] if isinstance(value, list) else [(key, value)]
        for i, (_, v) in enumerate(items):
            if v == 0 or v >= least:  # 0: no zig-zag (tessellation amplitude)
                continue
            path: KeyPath = ("pattern", key, i) if isinstance(value, list) else ("pattern", key)
            default = "" if ("pattern", key) in lines else " (not in the file, so its default)"
            issues.append(
                ConfigIssue(
                    file,
                    _line_for(path, lines),
                    _dotted(path),
                    f"{v:g} mm{default} is too small for a curve {extent:.4g} mm across: "
                    f"at least {least:.3g} mm ({MIN_RELATIVE_SIZE:g} of it), or round-off "
                    "takes the panels' shape",
                )
            )
    return issues


def _sort(issues: list[ConfigIssue], file: str, total: int) -> list[ConfigIssue]:
    """Unique issues in reading order (file-level ones last), at most :data:`MAX_ISSUES`."""
    unique = list(dict.fromkeys(issues))
    ordered = sorted(unique, key=lambda i: (i.line is None, i.file, i.line or 0))
    if total <= MAX_ISSUES:
        return ordered
    more = f"... and {total - MAX_ISSUES} more problems (only the first {MAX_ISSUES} are listed)"
    return [*ordered[:MAX_ISSUES], ConfigIssue(file, None, "", more)]


def _load(path: Path, file: str) -> LoadedConfig:
    empty = "the file is empty; a config needs at least a 'curve' section"
    data, tree, text = read_mapping(path, file, empty, "'curve:' and 'pattern:'")
    return validated(data, path, file, tree.lines, text, list(tree.issues))


def read_mapping(
    path: Path, file: str, empty: str, keys: str
) -> tuple[dict[str, Any], YamlTree, str]:
    """A YAML file whose top level is a mapping: its data, its tree (lines and the issues
    found reading it) and its text.

    Args:
        empty: the message for an empty file.
        keys: the keys to name where the top level is not a mapping (``'curve:' and
            'pattern:'``).

    Raises:
        ConfigError: the file cannot be read as YAML, or its top level is not a mapping.
    """
    text = read_bounded(path, MAX_CONFIG_BYTES, _CONFIG_WORDING, file=file)
    try:
        root = compose(text, file)
        if root is None:
            raise _fail(file, empty)
        tree = YamlTree(file)
        tree.lines[()] = line_of(root)
        data = tree.build(root)
    except RecursionError as exc:
        raise _fail(file, "values are nested too deeply") from exc
    if not isinstance(data, dict):
        raise ConfigError(
            [
                *tree.issues[:MAX_ISSUES],
                ConfigIssue(
                    file,
                    line_of(root),
                    "",
                    f"the top level must be a mapping of keys such as {keys}, "
                    f"found {_describe(data)}",
                ),
            ]
        )
    return data, tree, text


def validated(
    data: dict[str, Any],
    path: Path,
    file: str,
    lines: dict[KeyPath, int],
    text: str,
    issues: list[ConfigIssue] | None = None,
) -> LoadedConfig:
    """A config's plain ``data`` validated by the models, with its CSV points.

    Args:
        path: the config file (its folder holds a CSV curve's file; its stem is the default
            name).
        file: the file as named in messages.
        lines: line of each key path, where the data was read from a file.
        issues: problems already found reading the data, reported with the model's.

    Raises:
        ConfigError: every problem found.
    """
    issues = list(issues or [])
    read_issues = len(set(issues))
    config: Config | None = None
    model_errors = 0
    try:
        config = Config.model_validate(data)
    except ValidationError as exc:
        model_errors = exc.error_count()
        issues.extend(_model_issues(exc, file, lines))
    points, later_issues = _csv_points(data, path, file, lines)
    if config is not None and not later_issues:
        # (Sizes against the curve only once both are valid: the CSV points are the curve.)
        later_issues = _relative_size_issues(config, points, file, lines)
    issues.extend(later_issues)
    if issues or config is None:
        total = read_issues + model_errors + len(later_issues)
        raise ConfigError(_sort(issues, file, total))

    name = config.name or _safe_stem(path.stem)
    output = config.output.dir if config.output.dir is not None else Path("output") / name
    return LoadedConfig(
        config=config,
        path=path,
        name=name,
        output_dir=Path.cwd() / output,
        points=points,
        lines=dict(lines),
        data=data,
        text=text,
    )


def load_config(path: str | Path) -> LoadedConfig:
    """Load and validate a config file.

    Args:
        path: the YAML config file.

    Returns:
        The validated config with its derived name, output folder and CSV points.

    Raises:
        ConfigError: listing every problem found; no other exception type escapes.
    """
    return only_config_errors(_load, path)


def only_config_errors(load: Callable[[Path, str], T], path: str | Path) -> T:
    """``load(path, file)``, where any error but a ``ConfigError`` (a bug, or a file
    system that misbehaves) becomes one naming the file."""
    file = str(path)
    try:
        return load(Path(path), file)
    except ConfigError:
        raise
    except Exception as exc:  # noqa: BLE001 - the contract is "ConfigError only"
        raise _fail(file, f"unexpected error while loading: {type(exc).__name__}: {exc}") from exc
