"""Writing files: whole through a rename, and in slices of at most 1 MiB.

A reader (or a sweep killed at any moment) sees the old file or the new one, never half of
one. Every output is handed to the system at most :data:`SLICE` bytes per ``write`` call:
on this project's Linux machines (ext4, kernel 6.18) one large ``write`` of a new file costs
40 times as many 1 MiB ones (50 MB: 0.6 s against 0.015 s, measured in
docs/benchmarks.md), and 1 MiB is also what ``shutil`` copies with. This module imports
nothing of fabgen, so every layer can use it.
"""

from __future__ import annotations

import io
import os
import tempfile
from pathlib import Path
from typing import IO, Literal, overload

__all__ = ["SLICE", "open_output", "write_atomic", "write_file"]

#: Most bytes handed to one ``write`` system call.
SLICE = 1 << 20


class _SlicedFile(io.FileIO):
    """A file whose ``write`` passes at most :data:`SLICE` bytes on; the buffered layer
    above loops over the rest, as it does over any short write."""

    def write(self, b) -> int:  # noqa: ANN001 (any buffer)
        view = memoryview(b).cast("B")
        return super().write(view[:SLICE]) if len(view) > SLICE else super().write(view)


@overload
def open_output(path: str | os.PathLike[str], mode: Literal["wb"] = "wb") -> io.BufferedWriter: ...
@overload
def open_output(path: str | os.PathLike[str], mode: Literal["w"]) -> io.TextIOWrapper: ...
def open_output(path: str | os.PathLike[str], mode: str = "wb") -> IO:
    """A new file (or one emptied) for writing, bytes (``"wb"``) or UTF-8 text (``"w"``,
    ``\\n`` kept as it is), whose writes reach the system in slices of at most
    :data:`SLICE` bytes."""
    if mode not in ("wb", "w"):
        raise ValueError(f"mode must be 'wb' or 'w', not {mode!r}")
    buffered = _sliced(os.fspath(path))
    if mode == "wb":
        return buffered
    return io.TextIOWrapper(buffered, encoding="utf-8", newline="\n")


def _sliced(file: str | int) -> io.BufferedWriter:
    """A buffered writer of ``file`` (a path, emptied or made; or an open descriptor, which
    it closes) over :class:`_SlicedFile`."""
    return io.BufferedWriter(_SlicedFile(file, "w"))


def write_file(path: str | os.PathLike[str], data: bytes | str) -> Path:
    """Write ``data`` (text as UTF-8) to ``path`` in slices (:func:`open_output`); returns
    the path."""
    raw = data.encode("utf-8") if isinstance(data, str) else data
    with open_output(path) as out:
        out.write(raw)
    return Path(path)


def write_atomic(target: Path, data: bytes | str) -> Path:
    """Write ``data`` (text as UTF-8) to ``target`` through a temporary file in its folder
    and ``os.replace``, with the permissions a new file gets (not the temporary file's
    owner-only ones). The folder must exist. Returns ``target``."""
    raw = data.encode("utf-8") if isinstance(data, str) else data
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent)
    try:
        with _sliced(fd) as out:  # the descriptor mkstemp opened, closed with it
            out.write(raw)
        os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, target)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return target


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask
