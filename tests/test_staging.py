"""Tests of staged (all-or-nothing) output writing."""

from __future__ import annotations

import errno
import os
import shutil
import signal
import sys
import traceback
from pathlib import Path

import pytest

from fabgen.export import staging
from fabgen.export.staging import recover, staged_output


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


# --- a killed run's leftovers are cleaned up by the next run ----------------------------------

#: The output folder before the killed run: its results and the user's files.
OLD_TREE = {
    "a.txt": b"old a",
    "notes.txt": b"my notes",
    "parts": None,
    "parts/mine.txt": b"mine",
    "parts/p1.txt": b"old p1",
}
#: The killed run writes these: two rewritten, two new (one in a new subfolder).
WRITTEN = {"a.txt": b"new a", "b.txt": b"new b", "parts/p1.txt": b"new p1"}
WRITTEN |= {"parts/new/p2.txt": b"new p2"}
NEW_TREE = {**OLD_TREE, **WRITTEN, "parts/new": None}
#: Files of the user's made in the output folder while the links were made (checkpoint "swap").
STRAYS = {"stray.txt": b"stray", "parts/stray2.txt": b"stray 2"}
#: What the next run writes.
NEXT = {"next.txt": b"next"}


def _make_tree(folder: Path, tree: dict[str, bytes | None]) -> None:
    folder.mkdir(parents=True, exist_ok=True)
    for name, data in tree.items():
        path = folder / name
        if data is None:
            path.mkdir(parents=True, exist_ok=True)
        else:
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_bytes(data)


def beside(target: Path) -> list[str]:
    """Everything beside ``target`` (staging folders, claims, backups) and fabgen's inside it."""
    inside = [p.name for p in target.rglob("*") if ".fabgen-" in p.name]
    return sorted(p.name for p in target.parent.iterdir() if p != target) + inside


def _write_staged(stage: Path, after_first=None) -> None:
    """Write :data:`WRITTEN` into ``stage``, calling ``after_first`` once the first is in."""
    for i, (name, data) in enumerate(WRITTEN.items()):
        (stage / name).parent.mkdir(parents=True, exist_ok=True)
        (stage / name).write_bytes(data)
        if i == 0 and after_first is not None:
            after_first()


def _fork(body) -> int:
    """Start ``body`` in a forked child (which may SIGKILL itself); returns its pid."""
    pid = os.fork()
    if pid == 0:  # pragma: no cover - the child
        code = 1
        try:
            body()
            code = 0
        except BaseException:
            traceback.print_exc()
        finally:
            os._exit(code)
    return pid


def _forked(body) -> int:
    """Run ``body`` in a forked child (which may SIGKILL itself); returns its wait status."""
    return os.waitpid(_fork(body), 0)[1]


def _killed_run(target: Path, kill_at: str, mode: str) -> None:
    """A run writing WRITTEN into ``target``, SIGKILLed at ``kill_at``: a checkpoint of the
    publish, or "claiming" (the claim file made, not yet recorded), "writing" (one file
    staged), "keeping" (the first stray moved out of the swapped-out folder), "deleting" (the
    swapped-out folder partly deleted). ``mode`` "journal" refuses the exchange."""
    swapped = False

    def kill() -> None:
        os.kill(os.getpid(), signal.SIGKILL)

    def checkpoint(step: str) -> None:
        nonlocal swapped
        if step == "swap":  # the links made, the exchange to come: the user saves files
            _make_tree(target, STRAYS)
        swapped = swapped or step == "swapped"
        if step == kill_at:
            kill()

    real_write, real_rename, real_rmtree = os.write, os.rename, shutil.rmtree

    def write(fd: int, data: bytes) -> int:
        if kill_at == "claiming":
            kill()
        return real_write(fd, data)

    def rename(src, dst) -> None:
        real_rename(src, dst)
        if swapped and kill_at == "keeping":
            kill()

    def rmtree(path, *args, **kwargs) -> None:
        if swapped and kill_at == "deleting":
            for folder, _, files in os.walk(path):
                if files:
                    os.unlink(os.path.join(folder, files[0]))
                    kill()
        real_rmtree(path, *args, **kwargs)

    def body() -> None:
        staging._checkpoint = checkpoint
        os.write, os.rename, shutil.rmtree = write, rename, rmtree
        if mode == "journal":
            staging._exchange = _refuse
        with staged_output(target) as stage:
            os.write = real_write
            _write_staged(stage, kill if kill_at == "writing" else None)

    status = _forked(body)
    assert os.WIFSIGNALED(status) and os.WTERMSIG(status) == signal.SIGKILL, (kill_at, status)


def _refuse(a: Path, b: Path) -> None:
    raise OSError(errno.EINVAL, "no exchange here")


def _steps(target: Path, mode: str) -> list[str]:
    """The checkpoints of a publish into ``target`` (a copy of the old tree, or none)."""
    steps: list[str] = []

    def body() -> None:
        staging._checkpoint = lambda step: steps.append(step)
        if mode == "journal":
            staging._exchange = _refuse
        with staged_output(target) as stage:
            (stage / "a.txt").write_bytes(b"x")
        (target.parent / "steps").write_text("\n".join(steps))

    assert _forked(body) == 0
    return (target.parent / "steps").read_text().splitlines()


def _next_run(target: Path) -> None:
    with staged_output(target) as stage:
        (stage / "next.txt").write_bytes(NEXT["next.txt"])


#: Kill points of each publish, besides its checkpoints; and the steps after which the new
#: result stands.
EXTRA = {
    "swap": ["claiming", "writing", "keeping", "deleting"],
    "journal": ["claiming", "writing"],
    "rename": ["claiming", "writing"],
}
COMMITS = {"swapped", "keeping", "deleting", "committed", "renamed"}


@pytest.mark.skipif(sys.platform == "win32", reason="no fork, no advisory locks")
@pytest.mark.parametrize("mode", ["swap", "journal", "rename"])
def test_the_next_run_cleans_up_after_a_kill_at_every_step(tmp_path: Path, mode: str) -> None:
    listing = tmp_path / "list" / "out"
    if mode != "rename":
        _make_tree(listing, OLD_TREE)
    steps = _steps(listing, mode)
    expected_steps = {
        "swap": ["swap", "swapped"],
        "rename": ["rename", "renamed"],
    }.get(mode, ["swap", "journal"])
    assert steps[: len(expected_steps)] == expected_steps, steps
    for kill_at in EXTRA[mode] + steps:
        target = tmp_path / kill_at.replace(" ", "_").replace("/", "_") / "out"
        old: dict[str, bytes | None] = {}
        new = {**WRITTEN, "parts": None, "parts/new": None}
        if mode != "rename":
            _make_tree(target, OLD_TREE)
            old, new = OLD_TREE, NEW_TREE
        _killed_run(target, kill_at, mode)
        if kill_at != "renamed":
            left = [p for p in target.parent.iterdir() if p.is_dir() and ".fabgen-tmp-" in p.name]
            assert left, f"{kill_at}: the kill left no staging folder to clean up"
        made_strays = mode != "rename" and kill_at not in EXTRA[mode][:2]
        strays = STRAYS if made_strays else {}
        _next_run(target)
        assert beside(target) == [], f"{kill_at}: left behind"
        now = snapshot(target)
        base = new if kill_at in COMMITS else old
        assert now == {**base, **strays, **NEXT}, kill_at


@pytest.mark.skipif(sys.platform == "win32", reason="no fork, no advisory locks")
def test_a_failed_move_of_a_stray_leaves_the_old_folder_for_a_later_run(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    target = tmp_path / "out"
    _make_tree(target, OLD_TREE)
    _killed_run(target, "swapped", "swap")
    (old,) = [p for p in tmp_path.iterdir() if p.is_dir() and ".fabgen-tmp-" in p.name]
    before = snapshot(old)

    def refuse(src, dst) -> None:
        raise OSError(errno.EACCES, "refused")

    monkeypatch.setattr(os, "rename", refuse)
    recover(target)
    monkeypatch.undo()
    assert snapshot(old) == before, "the old folder changed, though its strays could not move"
    assert "stray.txt" not in snapshot(target)
    assert recover(target)
    assert beside(target) == []
    assert snapshot(target) == {**NEW_TREE, **STRAYS}


def test_unclaimed_and_unrecorded_staging_folders_are_left_alone(tmp_path: Path) -> None:
    target = tmp_path / "out"
    _make_tree(target, OLD_TREE)
    legacy = tmp_path / ".out.fabgen-tmp-legacy"  # from a fabgen before claims: no claim
    _make_tree(legacy, {"a.txt": b"half"})
    unrecorded = tmp_path / ".out.fabgen-tmp-norec"  # a claim whose record a power cut lost
    _make_tree(unrecorded, {"b.txt": b"half"})
    (tmp_path / ".out.fabgen-tmp-norec.lock").write_bytes(b"")
    _next_run(target)
    assert snapshot(legacy) == {"a.txt": b"half"}
    assert snapshot(unrecorded) == {"b.txt": b"half"}
    assert (tmp_path / ".out.fabgen-tmp-norec.lock").exists()
    assert snapshot(target) == {**OLD_TREE, **NEXT}


def _paused_run(target: Path, pause_at: str) -> tuple[int, int, int]:
    """A live run writing WRITTEN into ``target`` that stops at ``pause_at`` ("writing", after
    its first file, or a checkpoint) until told to go on. Returns its pid and the pipes to hear
    that it stopped and to let it go on."""
    stopped_r, stopped_w = os.pipe()
    go_r, go_w = os.pipe()

    def pause() -> None:
        os.write(stopped_w, b"s")
        os.read(go_r, 1)

    def checkpoint(step: str) -> None:
        if step == "swap":
            _make_tree(target, STRAYS)
        if step == pause_at:
            pause()

    def body() -> None:
        staging._checkpoint = checkpoint
        with staged_output(target) as stage:
            _write_staged(stage, pause if pause_at == "writing" else None)

    pid = _fork(body)
    assert os.read(stopped_r, 1) == b"s", "the live run ended before its pause"
    return pid, go_w, stopped_r


@pytest.mark.skipif(sys.platform == "win32", reason="no fork, no advisory locks")
@pytest.mark.parametrize("pause_at", ["writing", "swap", "swapped"])
def test_a_live_runs_staging_folder_is_left_alone(tmp_path: Path, pause_at: str) -> None:
    target = tmp_path / "out"
    _make_tree(target, OLD_TREE)
    pid, go, _ = _paused_run(target, pause_at)
    try:
        live = {p.name: snapshot(p) for p in tmp_path.iterdir() if ".fabgen-tmp-" in p.name}
        assert any(live.values()), live  # its staging folder (or the old folder), and claim
        assert not recover(target)
        if pause_at != "swapped":  # (while swapped the target is the live run's new folder)
            _next_run(target)
        now = {p.name: snapshot(p) for p in tmp_path.iterdir() if ".fabgen-tmp-" in p.name}
        assert now == live, "a live run's staging folder was touched"
    finally:
        os.write(go, b"g")
        status = os.waitpid(pid, 0)[1]
    assert status == 0
    assert beside(target) == []
    nexts = {} if pause_at == "swapped" else NEXT
    assert snapshot(target) == {**NEW_TREE, **STRAYS, **nexts}
