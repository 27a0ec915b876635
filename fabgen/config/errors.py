"""A problem in a config file, and the error that carries every problem of a file.

A :class:`ConfigIssue` says where (file, line, dotted key path) and what; a
:class:`ConfigError` raises all issues of a file together. The helpers here word an issue's
location: key paths as dotted keys, the line of a key path, a value cut short.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import NamedTuple

from fabgen.errors import FabgenError

__all__ = ["MAX_ISSUES", "ConfigError", "ConfigIssue", "KeyPath", "short_repr"]

#: At most this many problems are reported; the rest are counted.
MAX_ISSUES = 50

#: Keys from the top of a config down: ``("curve", "points", 2)`` is ``curve.points[2]``.
KeyPath = tuple[str | int, ...]


class ConfigIssue(NamedTuple):
    """One problem in a config file.

    Attributes:
        file: the file as given (config file, or the CSV file for a bad CSV row).
        line: 1-based line, or None when the problem is with the file as a whole.
        key: dotted key path such as ``curve.radius`` or ``curve.points[2]``; "" for none.
        message: what was found and what is allowed.
    """

    file: str
    line: int | None
    key: str
    message: str

    def __str__(self) -> str:
        where = self.file if self.line is None else f"{self.file}:{self.line}"
        return f"{where}: {self.key}: {self.message}" if self.key else f"{where}: {self.message}"


class ConfigError(FabgenError):
    """A config could not be loaded; ``issues`` lists every problem found.

    ``key``, ``message`` and ``location`` are those of the first issue; ``str()`` lists them
    all, one per line.
    """

    def __init__(self, issues: Iterable[ConfigIssue]) -> None:
        self.issues: list[ConfigIssue] = list(issues)
        super().__init__(self.issues)
        first = self.issues[0] if self.issues else ConfigIssue("", None, "", "")
        self.key, self.message = first.key, first.message
        self.location = first.file if first.line is None else f"{first.file}:{first.line}"

    def __str__(self) -> str:
        return "\n".join(str(issue) for issue in self.issues)


def short_repr(value: object, limit: int = 40) -> str:
    """``repr(value)`` cut to about ``limit`` characters."""
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _dotted(path: KeyPath) -> str:
    """A key path as a dotted key: ``curve.points[2]``; "" for the top level."""
    out = ""
    for seg in path:
        out += f"[{seg}]" if isinstance(seg, int) else (f".{seg}" if out else str(seg))
    return out


def _line_for(path: KeyPath, lines: dict[KeyPath, int]) -> int | None:
    """Line of the deepest key on ``path`` that exists in the file."""
    for n in range(len(path), -1, -1):
        line = lines.get(path[:n])
        if line is not None:
            return line
    return None


def _fail(file: str, message: str, line: int | None = None) -> ConfigError:
    """An error of one issue with ``file`` as a whole (no key), at ``line`` if given."""
    return ConfigError([ConfigIssue(file, line, "", message)])
