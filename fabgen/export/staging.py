"""Write a run's output files into a folder without ever losing or half-overwriting earlier ones.

Files are written into a staging folder beside the output folder and published at the end in
one of two ways:

* **swap** (Linux): the files of the output folder that the run does not rewrite (the user's,
  and earlier results of other formats) are hard-linked into the staging folder, which then
  changes places with the output folder in one ``renameat2(RENAME_EXCHANGE)``. A kill at any
  moment leaves the complete old folder or the complete new one.
* **journal** (elsewhere, or where links or the exchange are refused): a journal listing the
  planned moves is written first, each old file is moved aside before its new one is moved in,
  and the journal is removed when all are in. An exception rolls the moves back at once; after
  a kill the next run rolls them back (:func:`recover`) before doing anything else.

Files in the output folder that the run did not write are never deleted, moved or changed.

A staging folder that a killed run left behind is cleaned up by the next run into the same
folder (:func:`recover`). To tell a dead run's staging folder from a live one's, and a staging
folder from the old output folder that a swap put at its path, each staging folder has a claim
file beside it (``<staging folder>.lock``), made first and removed last, locked while the run
lives and recording the folder's inode and whether the exchange may have happened. Nothing of
it is ever inside the output folder.
"""

from __future__ import annotations

import ctypes
import errno
import json
import os
import shutil
import sys
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager, suppress
from pathlib import Path

try:
    import fcntl
except ImportError:  # Windows: no advisory locks; recovery then assumes no concurrent run
    fcntl = None  # type: ignore[assignment]

__all__ = ["recover", "staged_output"]

_TMP_MARK = ".fabgen-tmp-"
_OLD_MARK = ".fabgen-old-"
_JOURNAL = "journal.json"
_CLAIM = ".lock"  # the claim file of staging folder X is X.lock
_STAGED = b"S"  # claim state: the folder at the staging path is the staging folder
_SWAPPING = b"X"  # claim state: the exchange may have happened (compare the inode)
_RENAME_EXCHANGE = 2  # linux/fs.h
_AT_FDCWD = -100


def _checkpoint(step: str) -> None:
    """Called between the steps of a publish; the tests replace it to kill the run there."""


@contextmanager
def staged_output(target: Path | str) -> Iterator[Path]:
    """Yield a fresh temporary folder beside ``target``; on success publish its contents there.

    The staging folder is ``target.parent / ".{target.name}.fabgen-tmp-XXXX"`` (a random
    name from :mod:`tempfile`, on the target's filesystem), with its claim file beside it
    while the run lives (module docstring). What earlier, killed runs left (an unfinished
    journaled publish, staging folders) is cleaned up first (:func:`recover`). On normal exit: if
    ``target`` does not exist the staging folder is renamed to it; otherwise its files are
    published as the module docstring says (swap, else journal), so ``target`` ends up with
    the new files and every other file it held. On any exception (``KeyboardInterrupt`` too)
    the staging folder is removed, ``target`` is as it was and the exception propagates.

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
        recover(target)
        stage, inode, claim = _make_stage(parent, _stage_prefix(target))
    except BaseException:
        _remove_empty(created)
        raise
    try:
        try:
            _use_umask_mode(stage)
            yield stage
            _publish(stage, target, claim)
        finally:
            # After an exchange the stage path holds the old output folder (even if an
            # interrupt came right after it): its stray files are kept before it goes.
            _tidy(stage, inode, target)
            _release(stage, claim)
    except BaseException:
        _remove_empty(created)
        raise


def recover(target: Path | str) -> bool:
    """Clean up what killed runs into ``target`` left beside it; the first step of every run.

    * A journaled publish left unfinished is rolled back.
    * A staging folder killed before its exchange (partial new files, links to the target's
      files) is deleted; none of its files is moved into ``target``.
    * An old output folder that an exchange put at a staging path, killed before it was
      deleted, first has every file that ``target`` lacks (one made in the output folder while
      the run published) moved into ``target``; if a move fails it is left for a later run.

    Live runs (their backup folder or claim file locked) are left alone, and so are staging
    folders without a claim file (from a fabgen before claims, or not fabgen's). Without
    advisory locks (Windows) staging folders are always left alone, as a live run's cannot be
    told from a dead one's. Returns whether anything was rolled back or cleaned up.
    """
    target = Path(target).resolve()
    if not target.parent.is_dir():
        return False
    found = _recover_journals(target)
    if fcntl is None:
        return found
    prefix = _stage_prefix(target)
    for claim in sorted(
        p for p in target.parent.iterdir() if p.name.startswith(prefix) and p.name.endswith(_CLAIM)
    ):
        with _locked(claim) as mine:
            if mine:
                _recover_stage(claim, target)
                found = True
    return found


def _recover_journals(target: Path) -> bool:
    prefix = f".{target.name}{_OLD_MARK}"
    found = False
    for backup in sorted(p for p in target.parent.iterdir() if p.name.startswith(prefix)):
        with _locked(backup) as mine:
            if not mine:
                continue  # a live run is publishing
            journal = backup / _JOURNAL
            if journal.exists():
                plan = json.loads(journal.read_text(encoding="utf-8"))
                _roll_back(target, backup, plan)
                shutil.rmtree(plan["stage"], ignore_errors=True)
            # Without a journal it was not written yet (nothing moved) or removed (all moved).
            shutil.rmtree(backup, ignore_errors=True)
            found = True
    return found


def _recover_stage(claim: Path, target: Path) -> None:
    """Clean up the staging path of a dead run, its claim file locked by us."""
    stage = claim.with_name(claim.name[: -len(_CLAIM)])
    try:
        state, number = claim.read_bytes().split()
        inode = int(number)
    except (OSError, ValueError):
        state = None  # killed before the claim was recorded
    if not os.path.lexists(stage):
        pass  # killed after its folder was gone (renamed to the target or deleted)
    elif state is None:
        try:
            stage.rmdir()  # the run had not yielded it yet: it is empty, or not ours to judge
        except OSError:
            return
    elif state == _STAGED or os.lstat(stage).st_ino == inode:
        shutil.rmtree(stage, ignore_errors=True)  # a staging folder: nothing of it may go in
    else:
        _discard_old(stage, target)  # the exchange happened: the old output folder
    if not os.path.lexists(stage):
        claim.unlink(missing_ok=True)


@contextmanager
def _locked(folder: Path) -> Iterator[bool]:
    """Hold an advisory lock on a folder or file; yields False if another process holds it.

    Also False if, once locked, the path no longer names what was locked: its run finished
    and removed it meanwhile.
    """
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:
        yield fcntl is None
        return
    try:
        if fcntl is None:
            yield True
            return
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            yield False
            return
        yield _names(folder, fd)
    finally:
        os.close(fd)


def _names(path: Path, fd: int) -> bool:
    """Whether ``path`` still names the file open as ``fd``."""
    try:
        return os.path.samestat(os.lstat(path), os.fstat(fd))
    except OSError:
        return False


def _stage_prefix(target: Path) -> str:
    return f".{target.name or 'output'}{_TMP_MARK}"


def _make_stage(parent: Path, prefix: str) -> tuple[Path, int, int | None]:
    """Make a staging folder; where there are locks, claim it first. Returns it, its inode and
    the claim's descriptor (None without locks), which holds the lock until :func:`_release`.

    The claim file is made and locked before the folder, so a folder with a claim is never
    unclaimed; it records ``S <inode>`` (durably: recovery trusts it after a power cut).
    """
    if fcntl is None:
        stage = Path(tempfile.mkdtemp(prefix=prefix, dir=parent))
        return stage, stage.lstat().st_ino, None
    while True:
        fd, name = tempfile.mkstemp(prefix=prefix, suffix=_CLAIM, dir=parent)
        claim, stage = Path(name), Path(name[: -len(_CLAIM)])
        made = False
        try:
            fcntl.flock(fd, fcntl.LOCK_EX)  # waits only while a recover() looks at it
            if _names(claim, fd):  # else that recover() took it for a dead run's: try again
                try:
                    stage.mkdir(mode=0o700)
                except FileExistsError:  # an unclaimed folder of that name: not ours
                    claim.unlink()
                else:
                    made = True
                    inode = stage.lstat().st_ino
                    os.write(fd, _STAGED + f" {inode}\n".encode())
                    os.fsync(fd)
                    return stage, inode, fd
        except BaseException:
            if made:
                stage.rmdir()
            if _names(claim, fd):
                claim.unlink()
            os.close(fd)
            raise
        os.close(fd)


def _mark_claim(fd: int | None, state: bytes) -> None:
    """Record durably whether the exchange may have happened (one byte, written in place)."""
    if fd is not None:
        os.pwrite(fd, state, 0)
        os.fsync(fd)


def _tidy(stage: Path, inode: int, target: Path) -> None:
    """Remove the staging path: the staging folder, or the old output folder swapped there."""
    try:
        now = os.lstat(stage).st_ino
    except FileNotFoundError:
        return  # renamed to the target, or already removed
    if now == inode:
        shutil.rmtree(stage, ignore_errors=True)
    else:
        _discard_old(stage, target)


def _release(stage: Path, claim: int | None) -> None:
    """Remove the claim (unless its staging path is still there for recovery) and unlock it."""
    if claim is None:
        return
    try:
        if not os.path.lexists(stage):
            Path(f"{stage}{_CLAIM}").unlink(missing_ok=True)
    finally:
        os.close(claim)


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


def _publish(stage: Path, target: Path, claim: int | None) -> None:
    if not target.exists():
        _checkpoint("rename")
        try:
            os.rename(stage, target)
            _checkpoint("renamed")
            return
        except OSError:
            # Someone may have created a non-empty target meanwhile: then merge into it.
            if not target.is_dir():
                raise
    folders, moves = _plan_moves(stage, target)
    if not _swap(stage, target, claim):
        _publish_journaled(stage, target, folders, moves)


# --- swap: one atomic exchange of whole folders --------------------------------------------------


def _swap(stage: Path, target: Path, claim: int | None = None) -> bool:
    """Publish by exchanging the folders; False (nothing changed) where that cannot be done.

    The old output folder is then at the ``stage`` path, for the caller to discard.
    """
    try:
        # Our own working directory would be left in the old folder as it is deleted.
        inside = Path.cwd().is_relative_to(target)
    except OSError:
        inside = False
    if sys.platform != "linux" or inside:
        return False
    linked: list[Path] = []
    try:
        _link_others(target, stage, linked)
        stage.chmod(target.stat().st_mode & 0o7777)
        _mark_claim(claim, _SWAPPING)
        _checkpoint("swap")
        _exchange(stage, target)
    except OSError:
        # EXDEV (a mount inside), EPERM (no hard links here), EINVAL (no RENAME_EXCHANGE) ...
        for path in reversed(linked):
            if path.is_dir() and not path.is_symlink():
                path.rmdir()
            else:
                path.unlink()
        with suppress(OSError):  # else recovery compares inodes, which also tells
            _mark_claim(claim, _STAGED)  # (but need not be trusted on every filesystem)
        return False
    _checkpoint("swapped")  # stage now holds the old folder
    return True


def _discard_old(old: Path, new: Path) -> None:
    """Delete the swapped-out folder, after moving into ``new`` any file only it holds."""
    try:
        _keep_strays(old, new)
    except OSError:
        return  # rather leave the old folder beside than lose a file in it
    shutil.rmtree(old, ignore_errors=True)


def _link_others(old: Path, new: Path, made: list[Path]) -> None:
    """Hard-link into ``new`` every file of ``old`` that ``new`` lacks (subfolders merged).

    Raises OSError, after appending to ``made`` what it made, when a file cannot be linked
    or is neither a file, a folder nor a symlink.
    """
    with os.scandir(old) as entries:
        for entry in entries:
            dst = new / entry.name
            if entry.is_dir(follow_symlinks=False):
                if not dst.exists():
                    dst.mkdir()
                    made.append(dst)
                    shutil.copymode(entry.path, dst)
                _link_others(Path(entry.path), dst, made)
            elif os.path.lexists(dst):
                continue  # rewritten by this run
            elif entry.is_symlink():
                os.symlink(os.readlink(entry.path), dst)
                made.append(dst)
            elif entry.is_file(follow_symlinks=False):
                os.link(entry.path, dst, follow_symlinks=False)
                made.append(dst)
            else:
                raise OSError(errno.EINVAL, "not a regular file, folder or link", entry.path)


def _exchange(a: Path, b: Path) -> None:
    """Swap two paths atomically (Linux ``renameat2`` with ``RENAME_EXCHANGE``)."""
    libc = ctypes.CDLL(None, use_errno=True)
    renameat2 = getattr(libc, "renameat2", None)
    if renameat2 is None:
        raise OSError(errno.ENOSYS, "renameat2 is not available")
    if renameat2(_AT_FDCWD, os.fsencode(a), _AT_FDCWD, os.fsencode(b), _RENAME_EXCHANGE) != 0:
        code = ctypes.get_errno()
        raise OSError(code, os.strerror(code), str(a), None, str(b))


def _keep_strays(old: Path, new: Path) -> None:
    """Move into ``new`` any file of ``old`` it lacks: one made while the links were made."""
    with os.scandir(old) as entries:
        for entry in entries:
            dst = new / entry.name
            if entry.is_dir(follow_symlinks=False) and dst.is_dir() and not dst.is_symlink():
                _keep_strays(Path(entry.path), dst)
            elif not os.path.lexists(dst):
                os.rename(entry.path, dst)


# --- journal: moves that can be rolled back ------------------------------------------------------


def _publish_journaled(
    stage: Path, target: Path, folders: list[Path], moves: list[tuple[Path, Path]]
) -> None:
    """Move the staged files in one by one, old ones aside first, under a journal."""
    backup = Path(tempfile.mkdtemp(prefix=f".{target.name}{_OLD_MARK}", dir=target.parent))
    rel = [str(dst.relative_to(target)) for _, dst in moves]
    plan = {
        "stage": str(stage),
        "files": rel,
        "had_old": [r for r, (_, dst) in zip(rel, moves, strict=True) if os.path.lexists(dst)],
        "folders": [str(f.relative_to(target)) for f in folders if not f.exists()],
    }
    with _locked(backup):  # so that recover() in a concurrent run leaves it alone
        try:
            _write_journal(backup, plan)
            for folder in folders:
                folder.mkdir(exist_ok=True)
            for name, (src, dst) in zip(rel, moves, strict=True):
                if name in plan["had_old"]:
                    aside = backup / "old" / name
                    aside.parent.mkdir(parents=True, exist_ok=True)
                    os.replace(dst, aside)
                    _checkpoint(f"aside {name}")
                os.replace(src, dst)
                _checkpoint(f"in {name}")
        except BaseException:
            _roll_back(target, backup, plan)
            shutil.rmtree(backup, ignore_errors=True)
            raise
        (backup / _JOURNAL).unlink()  # the commit: from here on the new files stand
    try:
        _checkpoint("committed")
    finally:
        shutil.rmtree(backup, ignore_errors=True)
        shutil.rmtree(stage, ignore_errors=True)


def _write_journal(backup: Path, plan: dict) -> None:
    """Write the journal durably: written in full and flushed before it takes its name."""
    part = backup / f"{_JOURNAL}.part"
    with open(part, "w", encoding="utf-8") as f:
        json.dump(plan, f)
        f.flush()
        os.fsync(f.fileno())
    os.replace(part, backup / _JOURNAL)
    _checkpoint("journal")


def _roll_back(target: Path, backup: Path, plan: dict) -> None:
    """Put the old files back and take out new files that had no old version."""
    had_old = set(plan["had_old"])
    for name in plan["files"]:
        aside, dst = backup / "old" / name, target / name
        if os.path.lexists(aside):
            os.replace(aside, dst)
        elif name not in had_old and os.path.lexists(dst):
            dst.unlink()
        # else: its old file was not moved aside yet, so it is still in place
    for name in reversed(plan["folders"]):
        try:
            (target / name).rmdir()
        except OSError:
            pass  # not empty: someone's files are in it now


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
