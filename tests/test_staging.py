"""Tests of staged (all-or-nothing) output writing."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from fabgen.export.staging import staged_output


def snapshot(folder: Path) -> dict[str, bytes | None]:
    """Every path below ``folder`` with its bytes (``None`` for folders)."""
    return {
        str(p.relative_to(folder)): (None if p.is_dir() else p.read_bytes())
        for p in sorted(folder.rglob("*"))
    }


def leftovers(parent: Path) -> list[str]:
    return [p.name for p in parent.rglob("*fabgen-tmp*")]


def test_stage_is_hidden_beside_target(tmp_path: Path) -> None:
    target = tmp_path / "out"
    with staged_output(target) as stage:
        assert stage.parent == target.resolve().parent
        assert stage.name.startswith(".out.fabgen-tmp-")
        assert stage.is_dir() and not any(stage.iterdir())
        assert not target.exists()


def test_new_target_gets_files_and_subfolders(tmp_path: Path) -> None:
    target = tmp_path / "deep" / "er" / "out"
    with staged_output(target) as stage:
        (stage / "a.svg").write_text("<svg/>")
        (stage / "parts").mkdir()
        (stage / "parts" / "p1.dxf").write_bytes(b"\x00dxf")
        (stage / "empty").mkdir()
    assert snapshot(target) == {
        "a.svg": b"<svg/>",
        "empty": None,
        "parts": None,
        "parts/p1.dxf": b"\x00dxf",
    }
    assert leftovers(tmp_path) == []


def test_new_target_has_ordinary_permissions(tmp_path: Path) -> None:
    old = os.umask(0o022)
    try:
        with staged_output(tmp_path / "out") as stage:
            (stage / "f").write_text("x")
    finally:
        os.umask(old)
    assert (tmp_path / "out").stat().st_mode & 0o777 == 0o755  # not mkdtemp's 0o700


def test_existing_target_is_merged_and_user_files_survive(tmp_path: Path) -> None:
    target = tmp_path / "out"
    (target / "parts").mkdir(parents=True)
    (target / "notes.txt").write_text("my notes")
    (target / "parts" / "mine.dxf").write_text("user part")
    (target / "a.svg").write_text("old")
    with staged_output(target) as stage:
        (stage / "a.svg").write_text("new")
        (stage / "parts").mkdir()
        (stage / "parts" / "p1.dxf").write_text("p1")
        (stage / "more" / "deeper").mkdir(parents=True)
        (stage / "more" / "deeper" / "x.stl").write_text("solid")
    assert snapshot(target) == {
        "a.svg": b"new",
        "more": None,
        "more/deeper": None,
        "more/deeper/x.stl": b"solid",
        "notes.txt": b"my notes",
        "parts": None,
        "parts/mine.dxf": b"user part",
        "parts/p1.dxf": b"p1",
    }
    assert leftovers(tmp_path) == []


@pytest.mark.parametrize("error", [RuntimeError, KeyboardInterrupt])
def test_exception_leaves_existing_target_untouched(
    tmp_path: Path, error: type[BaseException]
) -> None:
    target = tmp_path / "out"
    (target / "parts").mkdir(parents=True)
    (target / "a.svg").write_text("old")
    (target / "parts" / "p1.dxf").write_text("old part")
    before = snapshot(target)
    with pytest.raises(error), staged_output(target) as stage:
        (stage / "a.svg").write_text("half-written")
        (stage / "parts").mkdir()
        (stage / "parts" / "p1.dxf").write_text("new part")
        raise error("boom")
    assert snapshot(target) == before
    assert leftovers(tmp_path) == []


@pytest.mark.parametrize("error", [RuntimeError, KeyboardInterrupt])
def test_exception_creates_nothing_for_new_target(
    tmp_path: Path, error: type[BaseException]
) -> None:
    target = tmp_path / "new" / "out"
    with pytest.raises(error), staged_output(target) as stage:
        (stage / "a.svg").write_text("x")
        raise error("boom")
    assert not target.exists()
    assert not (tmp_path / "new").exists()  # parents made for the stage are removed again
    assert list(tmp_path.iterdir()) == []


def test_target_that_is_a_file_is_refused_before_any_work(tmp_path: Path) -> None:
    target = tmp_path / "out"
    target.write_text("a user's file")
    ran = False
    with pytest.raises(NotADirectoryError, match="out"):
        with staged_output(target):
            ran = True
    assert not ran
    assert target.read_text() == "a user's file"
    assert leftovers(tmp_path) == []


def test_clash_with_folder_of_other_kind_moves_nothing(tmp_path: Path) -> None:
    target = tmp_path / "out"
    (target / "a.svg").mkdir(parents=True)  # a folder where the run writes a file
    (target / "keep.txt").write_text("keep")
    before = snapshot(target)
    with pytest.raises(NotADirectoryError, match="a.svg"), staged_output(target) as stage:
        (stage / "b.svg").write_text("b")
        (stage / "a.svg").write_text("a")
    assert snapshot(target) == before
    assert leftovers(tmp_path) == []


def test_string_target_and_symlinked_target(tmp_path: Path) -> None:
    real = tmp_path / "real"
    real.mkdir()
    link = tmp_path / "link"
    link.symlink_to(real, target_is_directory=True)
    with staged_output(str(link)) as stage:
        (stage / "f.txt").write_text("via link")
    assert link.is_symlink()
    assert (real / "f.txt").read_text() == "via link"
    assert leftovers(tmp_path) == []
