"""Reading a file of bounded size: the one reader of config, CSV and curve files.

A file is checked with ``stat`` before it is opened (opening a FIFO would block, a device
may never end) and read to one byte past its limit (it may have grown since). Every refusal
is a ``ConfigError`` of one issue, in the words of a :class:`Wording`.
"""

from __future__ import annotations

import stat
from dataclasses import dataclass
from pathlib import Path

from fabgen.config.errors import ConfigError, ConfigIssue

__all__ = ["Wording", "check_bounded", "read_bounded"]


@dataclass(frozen=True)
class Wording:
    """How the refusals of a reader name its file; subclass to word them otherwise.

    Attributes:
        subject: the file as messages name it (``CSV file 'points.csv'``).
        at_most: what a too large file is told (``at most 50 MB``).
    """

    subject: str
    at_most: str

    def size(self, n_bytes: int) -> str:
        """A file's size as the too-large message shows it."""
        return f"{n_bytes / 2**20:.1f} MB"

    def too_large(self, n_bytes: int | None) -> str:
        """A file over the limit: ``n_bytes`` long, or (None) grown past it since ``stat``."""
        size = "" if n_bytes is None else f" ({self.size(n_bytes)})"
        return f"{self.subject} is too large{size}; {self.at_most}"

    def folder(self) -> str:
        """A folder where a file was expected."""
        return self.not_regular()

    def not_regular(self) -> str:
        """A FIFO, device or socket where a file was expected."""
        return f"{self.subject} is not a regular file"

    def not_found(self, reason: str) -> str:
        """No file there; ``reason`` is the OS's."""
        return self.unreadable(reason)

    def unreadable(self, reason: str) -> str:
        """The OS refused to read the file, in its own ``reason``."""
        return f"cannot read {self.subject}: {reason}"

    def not_utf8(self, byte: int, line: int) -> tuple[int | None, str]:
        """Line to report (None: the file as a whole) and message for a byte not UTF-8."""
        return line, f"not UTF-8 text (invalid byte 0x{byte:02x}); save it as UTF-8"


def _refusal(file: str, key: str, message: str, line: int | None = None) -> ConfigError:
    return ConfigError([ConfigIssue(file, line, key, message)])


def _reason(exc: OSError) -> str:
    return str(exc.strerror or exc)


def check_bounded(path: Path, limit: int, words: Wording, *, file: str, key: str = "") -> int:
    """Size of ``path`` (bytes), checked to be a regular file of at most ``limit`` bytes.

    Args:
        words: the messages of the refusals.
        file: the file every refusal is reported against (line None).
        key: the dotted key that named the file ("" for the file itself).

    Raises:
        ConfigError: no such file, not a regular file, too large, or unreadable.
    """
    try:
        st = path.stat()
    except FileNotFoundError as exc:
        raise _refusal(file, key, words.not_found(_reason(exc))) from exc
    except OSError as exc:
        raise _refusal(file, key, words.unreadable(_reason(exc))) from exc
    if stat.S_ISDIR(st.st_mode):
        raise _refusal(file, key, words.folder())
    if not stat.S_ISREG(st.st_mode):
        raise _refusal(file, key, words.not_regular())
    if st.st_size > limit:
        raise _refusal(file, key, words.too_large(st.st_size))
    return st.st_size


def read_bounded(path: Path, limit: int, words: Wording, *, file: str, key: str = "") -> str:
    """The text of a UTF-8 file (a leading byte-order mark dropped) of at most ``limit`` bytes.

    Args:
        words: the messages of the refusals.
        file: the file refusals are reported against (line None); a byte that is not UTF-8
            is reported on its line of ``path`` where ``words`` gives one.
        key: the dotted key that named the file ("" for the file itself).

    Raises:
        ConfigError: the refusals of :func:`check_bounded`, or not UTF-8.
    """
    check_bounded(path, limit, words, file=file, key=key)
    try:
        with open(path, "rb") as f:
            # One byte past the limit: the file may have grown since stat().
            data = f.read(limit + 1)
    except FileNotFoundError as exc:
        raise _refusal(file, key, words.not_found(_reason(exc))) from exc
    except OSError as exc:
        raise _refusal(file, key, words.unreadable(_reason(exc))) from exc
    if len(data) > limit:
        raise _refusal(file, key, words.too_large(None))
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        line, message = words.not_utf8(data[exc.start], data.count(b"\n", 0, exc.start) + 1)
        where = file if line is None else str(path)
        raise _refusal(where, key, message, line) from exc
