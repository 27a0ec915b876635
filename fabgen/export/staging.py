"""Write a run's output files into a folder without ever losing or half-overwriting earlier ones."""

from __future__ import annotations

import os
import shutil
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

__all__ = ["staged_output"]

_TMP_MARK = ".fabgen-tmp-"


@contextmanager
def staged_output(target: Path | str) -> Iterator[Path]:
    """Yield a fresh temporary folder beside ``target``; on success move its contents into it.

    The staging folder is ``target.parent / ".{target.name}.fabgen-tmp-XXXX"`` (made with
    :func:`tempfile.mkdtemp`, so it is on the target's filesystem). On normal exit: if ``target``
    does not exist the staging folder is renamed to it in one step; otherwise each staged file
    (recursively, creating subfolders) is moved into ``target`` with :func:`os.replace`, which is
    atomic per file, and the staging folder is removed. Files in ``target`` that the run did not
    write are left alone. On any exception (``KeyboardInterrupt`` too) the staging folder is
    removed, ``target`` is untouched and the exception propagates.

    Args:
        target: output folder; created if missing, parents too.

    Yields:
        The staging folder to write all files into.

    Raises:
        NotADirectoryError: before any work, if ``target`` exists (or is a dangling symlink)
            but is not a folder; or, after the block, if a staged file or folder would land on a
            folder or file of the other kind in ``target`` (then nothing is moved).
    """
    target = Path(target)
    _refuse_non_folder(target)
    target = target.resolve()  # a symlinked target folder: stage beside the real one
    parent = target.parent
    created = _missing_ancestors(parent)
    parent.mkdir(parents=True, exist_ok=True)
    try:
        stage = Path(tempfile.mkdtemp(prefix=f".{target.name or 'output'}{_TMP_MARK}", dir=parent))
    except BaseException:
        _remove_empty(created)
        raise
    try:
        _use_umask_mode(stage)
        yield stage
        _publish(stage, target)
    except BaseException:
        shutil.rmtree(stage, ignore_errors=True)
        _remove_empty(created)
        raise


def _refuse_non_folder(target: Path) -> None:
    if target.is_symlink() and not target.exists():
        raise NotADirectoryError(f"output path {str(target)!r} is a dangling symlink, not a folder")
    if target.exists() and not target.is_dir():
        raise NotADirectoryError(f"output path {str(target)!r} exists and is not a folder")


def _missing_ancestors(folder: Path) -> list[Path]:
    """Folders from ``folder`` upwards that do not exist yet, deepest first."""
    missing = []
    while not folder.exists() and folder != folder.parent:
        missing.append(folder)
        folder = folder.parent
    return missing


def _remove_empty(folders: list[Path]) -> None:
    """Undo our parent creation after a failure; rmdir refuses non-empty folders, so it is safe."""
    for folder in folders:
        try:
            folder.rmdir()
        except OSError:
            return


def _use_umask_mode(stage: Path) -> None:
    # mkdtemp makes the folder 0o700; once renamed to the target it should have the permissions
    # of an ordinary mkdir. Probing with a mkdir reads the umask without os.umask's global race.
    probe = stage / "umask-probe"
    probe.mkdir()
    mode = probe.stat().st_mode & 0o7777
    probe.rmdir()
    stage.chmod(mode)


def _publish(stage: Path, target: Path) -> None:
    if not target.exists():
        try:
            os.rename(stage, target)
            return
        except OSError:
            # Someone may have created a non-empty target meanwhile: then merge into it.
            if not target.is_dir():
                raise
    folders, moves = _plan_moves(stage, target)
    for folder in folders:
        folder.mkdir(exist_ok=True)
    for src, dst in moves:
        os.replace(src, dst)
    shutil.rmtree(stage)


def _plan_moves(stage: Path, target: Path) -> tuple[list[Path], list[tuple[Path, Path]]]:
    """Folders to create (parents first) and each staged file (or symlink) with its destination.

    Everything is checked before anything moves, so a clash leaves ``target`` untouched.
    """
    folders: list[Path] = []
    moves: list[tuple[Path, Path]] = []
    pending = [Path()]
    while pending:
        rel = pending.pop()
        with os.scandir(stage / rel) as entries:
            for entry in sorted(entries, key=lambda e: e.name):
                dst = target / rel / entry.name
                if entry.is_dir(follow_symlinks=False):
                    if dst.exists() and not dst.is_dir():
                        raise NotADirectoryError(
                            f"cannot write folder {str(dst)!r}: a file of that name exists"
                        )
                    folders.append(dst)
                    pending.append(rel / entry.name)
                else:
                    if dst.is_dir() and not dst.is_symlink():
                        raise NotADirectoryError(
                            f"cannot write file {str(dst)!r}: a folder of that name exists"
                        )
                    moves.append((Path(entry.path), dst))
    return folders, moves
