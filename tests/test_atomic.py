"""Writing files: in slices of at most ``SLICE`` bytes, and whole through a rename."""

from __future__ import annotations

import io
import os
from pathlib import Path

import numpy as np
import pytest

from fabgen import atomic
from fabgen.atomic import SLICE, open_output, write_atomic, write_file


@pytest.fixture
def system_writes(monkeypatch: pytest.MonkeyPatch) -> list[int]:
    """The size of every ``write`` the sliced file hands to the system."""
    sizes: list[int] = []

    class System(io.FileIO):
        def write(self, b):  # noqa: ANN001
            sizes.append(len(memoryview(b).cast("B")))
            return super().write(b)

    class Recorded(atomic._SlicedFile, System):  # the slicing's super() is System
        pass

    monkeypatch.setattr(atomic, "_SlicedFile", Recorded)
    return sizes


def _bytes(n: int, seed: int) -> bytes:
    return np.random.default_rng(seed).integers(0, 256, n, dtype=np.uint8).tobytes()


@pytest.mark.parametrize("n", [0, 1, SLICE - 1, SLICE, SLICE + 1, 3 * SLICE + 12345])
def test_bytes_arrive_whole_in_slices(tmp_path: Path, system_writes: list[int], n: int) -> None:
    data = _bytes(n, n)
    with open_output(tmp_path / "f.bin") as out:
        out.write(b"head")
        out.write(data)
        out.write(memoryview(np.frombuffer(data, np.uint8).reshape(-1, 1)))  # any buffer
    assert (tmp_path / "f.bin").read_bytes() == b"head" + data + data
    assert system_writes and max(system_writes) <= SLICE
    assert sum(system_writes) == 4 + 2 * n


def test_text_is_utf8_with_newlines_as_written(tmp_path: Path, system_writes) -> None:
    text = "".join(f"{k}\tä\r\n{k * 0.1!r}\n" for k in range(200_000))  # > 2 slices
    with open_output(tmp_path / "f.txt", "w") as out:
        out.write(text)
    assert (tmp_path / "f.txt").read_bytes() == text.encode("utf-8")
    assert max(system_writes) <= SLICE
    write_file(tmp_path / "g.txt", text)
    assert (tmp_path / "g.txt").read_bytes() == text.encode("utf-8")


def test_seek_back_and_overwrite(tmp_path: Path) -> None:
    """The glTF writer fills its header in last: a sliced file seeks like any other."""
    data = _bytes(2 * SLICE + 7, 1)
    with open_output(tmp_path / "f.bin") as out:
        out.write(bytes(8))
        out.write(data)
        out.seek(0)
        out.write(b"12345678")
    assert (tmp_path / "f.bin").read_bytes() == b"12345678" + data


def test_an_existing_file_is_emptied_first(tmp_path: Path) -> None:
    (tmp_path / "f.bin").write_bytes(b"x" * 1000)
    write_file(tmp_path / "f.bin", b"short")
    assert (tmp_path / "f.bin").read_bytes() == b"short"


def test_only_write_modes(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="'wb' or 'w'"):
        open_output(tmp_path / "f", "a")
    assert not (tmp_path / "f").exists()


def test_atomic_write_replaces_and_keeps_new_file_permissions(tmp_path: Path) -> None:
    target = tmp_path / "report.json"
    target.write_text("old")
    data = "new ä\n" * (SLICE // 3)
    write_atomic(target, data)
    assert target.read_text(encoding="utf-8") == data
    umask = os.umask(0)
    os.umask(umask)
    assert target.stat().st_mode & 0o777 == 0o666 & ~umask
    assert sorted(p.name for p in tmp_path.iterdir()) == ["report.json"]


def test_a_failed_atomic_write_leaves_the_old_file(tmp_path: Path, monkeypatch) -> None:
    target = tmp_path / "report.json"
    target.write_text("old")

    class Full(io.FileIO):
        def write(self, b):  # noqa: ANN001
            raise OSError(28, "No space left on device")

    class Failing(atomic._SlicedFile, Full):
        pass

    monkeypatch.setattr(atomic, "_SlicedFile", Failing)
    with pytest.raises(OSError, match="No space"):
        write_atomic(target, "new" * SLICE)
    assert target.read_text() == "old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["report.json"]
