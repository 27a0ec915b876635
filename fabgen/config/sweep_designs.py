"""The designs of a sweep file: its parameters checked against the base config, sampled, and
every design's config validated, each problem at the sweep file's line (see ``sweep``)."""

from __future__ import annotations

import math
import re
import types
import typing
from collections.abc import Mapping
from typing import Any

from fabgen.config.errors import ConfigError, ConfigIssue, KeyPath, _dotted, _line_for
from fabgen.config.loader import LoadedConfig
from fabgen.config.messages import _describe, _hint
from fabgen.config.values import with_values

if typing.TYPE_CHECKING:
    from fabgen.sweep.samples import Axis

__all__ = ["MAX_DESIGNS", "Check", "design_configs", "parameter_axes", "sampled_designs"]

#: A sweep has at most this many designs (each a full build).
MAX_DESIGNS = 100_000
#: Config sections whose keys can be swept (not name, units or output).
_SECTIONS = ("curve", "pattern", "motion", "fabrication")
_KEY = re.compile(r"^([a-z_]+)\.([a-z_]+)(?:\[(\d+)\])?$")
_RANGE_KEYS = ("from", "to", "count")


class Check:
    """Issues of one sweep file, with the line of every key path in it."""

    def __init__(self, file: str, lines: dict[KeyPath, int]) -> None:
        self.file = file
        self.lines = lines
        self.issues: list[ConfigIssue] = []

    def add(self, path: KeyPath, message: str, key: str | None = None) -> None:
        """An issue at the line of ``path`` (else of its deepest parent in the file)."""
        shown = key if key is not None else _dotted(path)
        self.issues.append(ConfigIssue(self.file, _line_for(path, self.lines), shown, message))


def _whole(check: Check, key: str, base: LoadedConfig) -> bool | None:
    """Whether ``key`` is a whole number in the base's schema; None when it cannot be swept."""
    path: KeyPath = ("parameters", key)
    match = _KEY.match(key)
    if match is None or match.group(1) not in _SECTIONS:
        check.add(
            path,
            "not a config key that can be swept: write section.key (or "
            f"section.key[i] for one item of a list), section one of {', '.join(_SECTIONS)}",
            key=key,
        )
        return None
    section, name, index = match.group(1), match.group(2), match.group(3)
    part = getattr(base.config, section)
    fields = type(part).model_fields
    allowed = [f for f in fields if f != "type"]
    if name not in allowed:
        what = f"a {part.type} {section}" if hasattr(part, "type") else f"the {section} section"
        why = " (the type cannot be swept)" if name == "type" else _hint(name, allowed)
        check.add(path, f"not a key of {what}{why}; allowed: {', '.join(allowed)}", key=key)
        return None
    annotation = fields[name].annotation
    if index is not None:
        # An item is set in the config as written (LoadedConfig.data), not in its defaults.
        written = (base.data.get(section) or {}).get(name)
        if not isinstance(written, list):
            check.add(
                path,
                f"{section}.{name} is not a list written in the base config, so it has no item "
                f"[{index}]: write the list in the base, or sweep {section}.{name} whole",
                key=key,
            )
            return None
        if int(index) >= len(written):
            check.add(
                path,
                f"the base's {section}.{name} has {len(written)} items: no item [{index}]"
                f" (items count from 0)",
                key=key,
            )
            return None
        annotation = _item_type(annotation)
    return _is_int(annotation)


def _unwrap(annotation: Any) -> Any:
    while typing.get_origin(annotation) is typing.Annotated:
        annotation = typing.get_args(annotation)[0]
    return annotation


def _item_type(annotation: Any) -> Any:
    args = typing.get_args(_unwrap(annotation))
    return args[0] if args else None


def _is_int(annotation: Any) -> bool:
    """Whether the annotation is a whole number (or an optional one)."""
    annotation = _unwrap(annotation)
    if typing.get_origin(annotation) in (typing.Union, types.UnionType):
        return any(_is_int(a) for a in typing.get_args(annotation) if a is not type(None))
    return annotation is int


def _is_number(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value)


def _axis(check: Check, key: str, given: Any, whole: bool) -> Axis | None:
    """The values of one parameter: a list, a range with a count, or an interval."""
    from fabgen.sweep.samples import Choices, Interval, linspace

    path: KeyPath = ("parameters", key)
    if isinstance(given, list):
        if not given:
            check.add(path, "needs at least one value", key=key)
            return None
        return Choices(key, tuple(given))
    if not isinstance(given, dict):
        check.add(
            path,
            "expected a list of values, a range {from: A, to: B, count: N} or (for "
            f"random and latin_hypercube sampling) an interval {{from: A, to: B}}; found "
            f"{_describe(given)}",
            key=key,
        )
        return None
    problems = len(check.issues)
    for extra in (k for k in given if k not in _RANGE_KEYS):
        check.add(
            path + (extra,),
            f"unknown key '{extra}' in a range; allowed here: "
            f"{', '.join(_RANGE_KEYS)}{_hint(extra, _RANGE_KEYS)}",
            key=f"{key}.{extra}",
        )
    for end in ("from", "to"):
        if not _is_number(given.get(end)):
            found = "nothing" if end not in given else _describe(given[end])
            check.add(path + (end,), f"expected a number, found {found}", key=f"{key}.{end}")
    count = given.get("count")
    if count is not None and (isinstance(count, bool) or not isinstance(count, int) or count < 1):
        check.add(
            path + ("count",),
            f"must be a whole number, at least 1; found {_describe(count)}",
            key=f"{key}.count",
        )
    if len(check.issues) > problems:
        return None
    low, high = given["from"], given["to"]
    if low > high:
        check.add(path, f"from ({low}) must not be greater than to ({high})", key=key)
        return None
    integer = whole and isinstance(low, int) and isinstance(high, int)
    if count is None:
        return Interval(key, low, high, integer)
    values = linspace(low, high, count)
    if integer:
        if any(not v.is_integer() for v in values):
            check.add(
                path,
                f"a whole number, but {count} values from {low} to {high} "
                "are not; choose a count that steps by whole numbers, or list the values",
                key=key,
            )
            return None
        values = [int(v) for v in values]
    return Choices(key, tuple(values))


def parameter_axes(check: Check, given: Any, base: LoadedConfig | None) -> list[Axis] | None:
    """The ``parameters`` mapping as axes; None where any is wrong (or the base is)."""
    if given is None:
        check.add(
            (),
            "required key 'parameters' is missing: a mapping of dotted config keys "
            "to values, e.g. pattern.width: [10, 20]",
            key="parameters",
        )
        return None
    if not isinstance(given, dict) or not given:
        check.add(
            ("parameters",),
            "expected a mapping of dotted config keys to values, e.g. "
            f"pattern.width: [10, 20]; found {_describe(given)}",
        )
        return None
    if base is None:
        return None  # the keys depend on the base's curve and pattern types
    found = []
    for key, values in given.items():
        whole = _whole(check, key, base)
        found.append(_axis(check, key, values, whole) if whole is not None else None)
    return None if None in found else found  # type: ignore[return-value]


def sampled_designs(
    check: Check, axes: list[Axis], method: str, count: int | None, seed: int
) -> list[dict[str, Any]]:
    """The designs of ``axes``: a grid, or ``count`` random or Latin hypercube samples."""
    from fabgen.sweep.samples import Interval, design_count, grid, latin_hypercube, random_sample

    if method == "grid":
        intervals = [a for a in axes if isinstance(a, Interval)]
        for axis in intervals:
            check.add(
                ("parameters", axis.key),
                "an interval {from, to} has no count, so a grid "
                "cannot list its values: add count: N, or sample it with sampling: "
                "{method: random or latin_hypercube, count: N}",
                key=axis.key,
            )
        if count is not None:
            check.add(
                ("sampling", "count"),
                "a grid has one design per combination of values; "
                "count is for random and latin_hypercube sampling",
            )
        if intervals or count is not None:
            return []
        total = design_count(axes)  # type: ignore[arg-type]
        if total > MAX_DESIGNS:
            sizes = " x ".join(str(len(a.values)) for a in axes)  # type: ignore[union-attr]
            check.add(
                ("parameters",),
                f"the grid has {total:,} designs ({sizes}); a sweep has "
                f"at most {MAX_DESIGNS:,}: fewer values, or random or latin_hypercube "
                "sampling with a count",
            )
            return []
        return grid(axes)  # type: ignore[arg-type]
    if count is None:
        check.add(
            ("sampling",),
            f"{method} sampling needs count: the number of "
            "designs, e.g. {method: " + method + ", count: 60, seed: 1}",
            key="sampling.count",
        )
        return []
    pick = random_sample if method == "random" else latin_hypercube
    return pick(axes, count, seed)


def design_configs(
    check: Check, base: LoadedConfig, designs: list[dict[str, Any]]
) -> list[LoadedConfig]:
    """Every design's config; a refused value is reported at its parameter's line, once per
    (parameter, value, problem) with the first design that has it."""
    found: list[LoadedConfig] = []
    seen: dict[tuple[str, str, str], list[Any]] = {}  # -> [first design, issue, more designs]
    for n, design in enumerate(designs):
        try:
            found.append(with_values(base, design))
        except ConfigError as exc:
            for issue in exc.issues:
                key = _owner(issue.key, design)
                value = design[key] if key is not None else None
                mark = (key or "", repr(value) if key else repr(design), issue.message)
                if mark in seen:
                    seen[mark][2] += 1
                else:
                    seen[mark] = [n, issue, 0]
    for (key, _, message), (n, issue, more) in seen.items():
        design = designs[n]
        also = f", and {more} more design{'s' if more > 1 else ''} with it" if more else ""
        if key:
            check.add(
                ("parameters", key),
                f"design {n} (value {_describe(design[key])}{also}): {message}",
                key=key,
            )
        else:
            values = ", ".join(f"{k}={_describe(v)}" for k, v in design.items())
            check.add(("parameters",), f"design {n} ({values}{also}): {message}", key=issue.key)
    return found


def _owner(key: str, design: Mapping[str, Any]) -> str | None:
    """The swept key that an issue about config key ``key`` is about, if any."""
    for swept in design:
        if key == swept or key.startswith((swept + "[", swept + ".")):
            return swept
    return None
