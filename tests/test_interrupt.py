"""Nothing lost: a build killed part-way, or out of disk space, leaves a complete result.

The output folder already holds a complete earlier result of the same design name, and a file
of the user's, ``notes.txt``. ``python -m fabgen.cli make`` with a larger config (a few
seconds, most of it writing and checking a 5 MB FOLD file) is killed with SIGKILL or SIGINT
at a fixed delay, or as it announces a stage on stderr (``kinematics``, then ``fold`` and
``checks``, which run while the staging folder is being filled), and, by a hook at each step
of ``export/staging.py``'s publish (both ways: the folder swap and the journal), in the middle
of putting the staged files into place. Afterwards:

* the folder holds the complete old result or the complete new one: the same set of files,
  each byte-identical to one reference build (report.json compared parsed, without its
  timings), every file parsing (JSON, SVG with xml.etree), never some old and some new;
* ``notes.txt`` is untouched;
* no staging folder is inside the output folder; after SIGKILL one may be left beside it,
  which the next run's first step (``staging.recover``) clears; after SIGINT or SIGTERM
  none, and those exit 130 or 143 with one line and no traceback;
* a journaled publish killed part-way is rolled back by the next run's first step
  (``staging.recover``), which leaves no backup folder.

A full disk: a 256 kB tmpfs if this process may mount one (root), else skipped; and always a
write that fails with ENOSPC half-way, in-process. The earlier result must survive and the
exit status be non-zero with a message that says so and names the output folder, without a
traceback.
"""

from __future__ import annotations

import contextlib
import errno
import io
import json
import os
import re
import shutil
import signal
import subprocess
import sys
import threading
import time
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

from fabgen.cli import main
from fabgen.export.staging import recover

NAME = "big"
OLD = f"name: {NAME}\ncurve: {{type: helix, radius: 60, pitch: 40, turns: 1, samples: 12}}\n"
OLD += "pattern: {type: strip, fold_angle: 90, width: 10}\nmotion: {steps: 3}\n"
NEW = f"name: {NAME}\ncurve: {{type: helix, radius: 60, pitch: 40, turns: 1, samples: 100}}\n"
NEW += "pattern: {type: strip, fold_angle: 70, width: 10}\nmotion: {steps: 200}\n"
MEDIUM = NEW.replace("samples: 100", "samples: 40")
#: A quick new result for the many runs of the publish test: the old one at another angle.
QUICK = OLD.replace("fold_angle: 90", "fold_angle: 70")
FORMATS = ["--formats", "fold,svg,json"]
NOTES = "my notes: do not touch\n"
STAGING = ".fabgen-tmp-"
BACKUP = ".fabgen-old-"
#: report.json figures that differ from run to run.
UNSTABLE = ("timings_s",)


def _quiet_main(argv: list[str]) -> tuple[int, str]:
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        status = main(argv)
    return status, err.getvalue()


@pytest.fixture(scope="module")
def refs(tmp_path_factory) -> dict:
    """The configs, and a reference build of each (the complete old and new results)."""
    folder = tmp_path_factory.mktemp("refs")
    out = {}
    for key, text in (("old", OLD), ("new", NEW), ("medium", MEDIUM), ("quick", QUICK)):
        config = folder / f"{key}.yaml"
        config.write_text(text, encoding="utf-8")
        status, err = _quiet_main(["make", str(config), "-o", str(folder / key), *FORMATS, "-q"])
        assert status == 0, err
        out[key] = config
        out[f"{key}_files"] = _contents(folder / key)
    assert set(out["old_files"]) == set(out["new_files"])
    return out


def _contents(folder: Path) -> dict[str, object]:
    """Every result file of a folder, each checked to parse, in a comparable form."""
    files: dict[str, object] = {}
    for path in sorted(folder.iterdir()):
        if path.name == "notes.txt":
            continue
        assert path.is_file(), f"{path.name} is not a file"
        data = path.read_bytes()
        if path.suffix in (".json", ".fold"):
            doc = json.loads(data)  # raises on a truncated file
            if path.name == "report.json":
                files[path.name] = {k: v for k, v in doc.items() if k not in UNSTABLE}
                continue
        elif path.suffix == ".svg":
            ET.fromstring(data)
        files[path.name] = data
    return files


def _prepare(folder: Path, refs: dict) -> Path:
    """An output folder holding the complete old result and the user's notes."""
    out = folder / "out"
    out.mkdir(parents=True)
    config = refs["old"]
    status, err = _quiet_main(["make", str(config), "-o", str(out), *FORMATS, "-q"])
    assert status == 0, err
    (out / "notes.txt").write_text(NOTES, encoding="utf-8")
    return out


def _staging(parent: Path) -> list[Path]:
    return [p for p in parent.iterdir() if STAGING in p.name]


def _assert_old_or_new(out: Path, refs: dict, new: str = "new") -> str:
    assert (out / "notes.txt").read_text(encoding="utf-8") == NOTES, "notes.txt changed"
    assert not [p for p in out.rglob("*") if STAGING in p.name], "staging inside the output"
    now = _contents(out)
    if now == refs["old_files"]:
        return "old"
    if now == refs[f"{new}_files"]:
        return "new"
    mixed = {
        name: "old"
        if data == refs["old_files"].get(name)
        else "new"
        if data == refs[f"{new}_files"].get(name)
        else "neither"
        for name, data in now.items()
    }
    missing = sorted(set(refs["old_files"]) - set(now))
    pytest.fail(f"neither the old nor the new result: {mixed}, missing {missing}")


class _Stages(threading.Thread):
    """Reads a child's stderr, noting when each stage is announced."""

    def __init__(self, stream):
        super().__init__(daemon=True)
        self.stream, self.seen, self.text = stream, {}, []
        self.changed = threading.Condition()

    def run(self):
        for line in self.stream:
            self.text.append(line)
            found = re.search(r"(\w+) \.\.\.\s*$", line)
            with self.changed:
                if found:
                    self.seen.setdefault(found[1], time.monotonic())
                self.changed.notify_all()
        with self.changed:
            self.seen.setdefault("<end>", time.monotonic())
            self.changed.notify_all()

    def wait_for(self, stage: str, timeout: float = 60.0) -> bool:
        with self.changed:
            self.changed.wait_for(lambda: stage in self.seen or "<end>" in self.seen, timeout)
            return stage in self.seen


TRIGGERS = [
    ("after", 0.3),  # importing, reading, building
    ("stage", "kinematics"),
    ("stage", "fold"),  # writing the FOLD file into the staging folder
    ("stage", "checks"),  # the FOLD file staged, checks running (about a second)
]
#: (Not later: the svg and json stages end within milliseconds of the publish step, where a
#: kill meets the bug pinned by test_a_kill_while_publishing_leaves_the_old_or_the_new_result.)
WRITING = {"fold", "checks"}


@pytest.mark.parametrize(
    "sig", [signal.SIGKILL, signal.SIGINT, signal.SIGTERM], ids=["SIGKILL", "SIGINT", "SIGTERM"]
)
@pytest.mark.parametrize("trigger", TRIGGERS, ids=[f"{k}-{v}" for k, v in TRIGGERS])
def test_a_killed_build_leaves_the_old_or_the_new_result(tmp_path, refs, sig, trigger):
    out = _prepare(tmp_path, refs)
    cmd = [sys.executable, "-m", "fabgen.cli", "make", str(refs["new"]), "-o", str(out)]
    proc = subprocess.Popen(
        cmd + FORMATS, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True
    )
    stages = _Stages(proc.stderr)
    stages.start()
    kind, value = trigger
    if kind == "after":
        time.sleep(value)
    else:
        # at once: the stage writes into the staging folder within milliseconds of saying so
        assert stages.wait_for(value), f"stage {value} never announced: {''.join(stages.text)}"
    staged_at_kill = _staging(tmp_path)
    proc.send_signal(sig)
    status = proc.wait(timeout=60)
    stages.join(timeout=10)
    stderr = "".join(stages.text)
    which = _assert_old_or_new(out, refs)
    if kind == "stage" and value in WRITING and status != 0:
        assert staged_at_kill, "the kill was meant to land while the staging folder was filled"
    if status == 0:
        assert which == "new"  # it finished before the signal arrived
        return
    assert which == "old", "interrupted, yet the new result is in place"
    if sig == signal.SIGKILL:
        assert status == -signal.SIGKILL
        # what the kill left beside the folder, the next run's first step clears
        recover(out)
        assert not _staging(tmp_path), "the next run left a killed run's staging behind"
        assert _assert_old_or_new(out, refs) == "old"
    else:
        assert not _staging(tmp_path), f"{sig.name} left a staging folder behind"
        assert status == 128 + sig, stderr
        assert "Traceback" not in stderr, stderr
        assert stderr.splitlines()[-1].startswith("fabgen: "), stderr


# --- the publish step itself ------------------------------------------------------------------

#: Runs the CLI with staging._checkpoint, called between the steps of the publish, replaced:
#: at step number argv[2] the process kills itself (KILL) or is interrupted (INT); -1 prints
#: the steps instead. argv[3] "journal" refuses the folder swap, as other systems would.
_INJECT = """
import errno, os, signal, sys
from fabgen.export import staging
how, at, mode = sys.argv[1], int(sys.argv[2]), sys.argv[3]
steps = []
def checkpoint(step):
    steps.append(step)
    if at == -1:
        print(step, file=sys.stderr)
    elif len(steps) - 1 == at:
        if how == "KILL":
            os.kill(os.getpid(), signal.SIGKILL)
        raise KeyboardInterrupt
def refuse(a, b):
    raise OSError(errno.EINVAL, "no exchange here")
staging._checkpoint = checkpoint
if mode == "journal":
    staging._exchange = refuse
from fabgen.cli import main
sys.exit(main(sys.argv[4:]))
"""


def _inject(how: str, at: int, mode: str, out: Path, config: Path):
    cmd = [sys.executable, "-c", _INJECT, how, str(at), mode, "make", str(config), "-o", str(out)]
    return subprocess.run([*cmd, *FORMATS, "-q"], capture_output=True, text=True, timeout=120)


@pytest.mark.parametrize("mode", ["swap", "journal"])
@pytest.mark.parametrize("how", ["KILL", "INT"])
def test_a_kill_at_each_step_of_the_publish_leaves_the_old_or_the_new_result(
    tmp_path, refs, how, mode
):
    from fabgen.export.staging import recover

    listed = _inject("LIST", -1, mode, _prepare(tmp_path / "list", refs), refs["quick"])
    assert listed.returncode == 0, listed.stderr
    steps = listed.stderr.splitlines()
    # links made, folders exchanged; or (the exchange refused) journal written, 3 files moved
    # aside and in, journal removed
    assert len(steps) == (2 if mode == "swap" else 9), steps
    outcomes = []
    for at, step in enumerate(steps):
        out = _prepare(tmp_path / str(at), refs)
        proc = _inject(how, at, mode, out, refs["quick"])
        assert proc.returncode == (-signal.SIGKILL if how == "KILL" else 130), proc.stderr
        assert "Traceback" not in proc.stderr, proc.stderr
        if how == "INT" or mode == "swap":  # consistent at once
            _assert_old_or_new(out, refs, "quick")
        if how == "INT":
            assert not _staging(tmp_path / str(at)), f"{step}: staging or backup left behind"
        recover(out)  # the first thing the next run does
        outcomes.append((step, _assert_old_or_new(out, refs, "quick")))
        assert not [p for p in out.parent.iterdir() if BACKUP in p.name], f"{step}: backup left"
    # Before the swap or the journal's removal the old result stands, after it the new one.
    commit = "swapped" if mode == "swap" else "committed"
    assert outcomes == [(s, "new" if s == commit else "old") for s in steps], outcomes


def test_a_later_run_after_a_killed_publish_writes_the_new_result(tmp_path, refs):
    out = _prepare(tmp_path, refs)
    killed = _inject("KILL", 3, "journal", out, refs["quick"])  # a file moved aside, not in
    assert killed.returncode == -signal.SIGKILL
    assert [p for p in tmp_path.iterdir() if BACKUP in p.name], "no journal to recover from"
    status, err = _quiet_main(["make", str(refs["quick"]), "-o", str(out), *FORMATS, "-q"])
    assert status == 0, err
    assert _assert_old_or_new(out, refs, "quick") == "new"
    assert not [p for p in tmp_path.iterdir() if BACKUP in p.name or STAGING in p.name]


def test_a_folder_with_a_users_subfolder_and_link_is_swapped_whole(tmp_path, refs):
    out = _prepare(tmp_path, refs)
    (out / "mine").mkdir()
    (out / "mine" / "sketch.txt").write_text("a sketch", encoding="utf-8")
    (out / "link").symlink_to("notes.txt")
    before = (out / "notes.txt").stat().st_ino
    status, err = _quiet_main(["make", str(refs["quick"]), "-o", str(out), *FORMATS, "-q"])
    assert status == 0, err
    assert (out / "mine" / "sketch.txt").read_text(encoding="utf-8") == "a sketch"
    assert os.readlink(out / "link") == "notes.txt"
    assert (out / "notes.txt").stat().st_ino == before, "the user's file was copied, not kept"
    (out / "link").unlink()
    shutil.rmtree(out / "mine")
    assert _assert_old_or_new(out, refs, "quick") == "new"


# --- a full disk ------------------------------------------------------------------------------


def _assert_disk_full_survived(out: Path, status: int, stderr: str, refs: dict) -> None:
    assert status != 0
    assert "Traceback" not in stderr, stderr
    assert "No space left on device" in stderr, stderr
    assert stderr.startswith("fabgen") and str(out) in stderr, stderr
    assert _assert_old_or_new(out, refs) == "old"
    assert not _staging(out.parent), "the failed build left its staging folder"


@pytest.fixture
def tiny_disk(tmp_path):
    mount_point = tmp_path / "disk"
    mount_point.mkdir()
    if shutil.which("mount") is None or os.geteuid() != 0:
        pytest.skip("mounting a tmpfs needs root")
    made = subprocess.run(
        ["mount", "-t", "tmpfs", "-o", "size=256k", "tmpfs", str(mount_point)],
        capture_output=True,
        text=True,
    )
    if made.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here: {made.stderr.strip()}")
    try:
        yield mount_point
    finally:
        subprocess.run(["umount", "-l", str(mount_point)], check=False)


def test_a_full_disk_keeps_the_old_result(tiny_disk, refs):
    out = _prepare(tiny_disk, refs)
    status, stderr = _quiet_main(["make", str(refs["medium"]), "-o", str(out), *FORMATS, "-q"])
    _assert_disk_full_survived(out, status, stderr, refs)


def _filling_up(failed: list[str]) -> type:
    """fabgen's output file class, but a staged file takes the first 4 kB its system
    writes hand it, then the disk is full."""
    from fabgen import atomic

    class Disk(io.FileIO):
        room = 4096

        def write(self, b):
            if STAGING not in str(self.name):
                return super().write(b)
            size = len(memoryview(b).cast("B"))
            if size > self.room:
                failed.append(self.name)
                raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
            self.room -= size
            return super().write(b)

    class FillsUp(atomic._SlicedFile, Disk):  # the slicing's super() is the disk
        pass

    return FillsUp


def test_a_write_failing_with_enospc_keeps_the_old_result(tmp_path, refs, monkeypatch):
    out = _prepare(tmp_path, refs)
    failed: list[str] = []
    monkeypatch.setattr("fabgen.atomic._SlicedFile", _filling_up(failed))
    status, stderr = _quiet_main(["make", str(refs["medium"]), "-o", str(out), *FORMATS, "-q"])
    monkeypatch.undo()
    assert failed, "no staged file was written through fabgen.atomic"
    _assert_disk_full_survived(out, status, stderr, refs)


# --- the publish of nested folders, in-process ---------------------------------------------


def _tree(folder: Path) -> dict[str, bytes | None]:
    return {
        str(p.relative_to(folder)): None if p.is_dir() else p.read_bytes()
        for p in sorted(folder.rglob("*"))
    }


def _nested_publish(target: Path, monkeypatch, mode: str, stop_at: str | None) -> None:
    """Publish a.txt and parts/p1.txt, parts/new/p2.txt into ``target``; interrupted at the
    checkpoint ``stop_at``."""
    from fabgen.export import staging

    def checkpoint(step: str) -> None:
        if step == stop_at:
            raise KeyboardInterrupt

    monkeypatch.setattr(staging, "_checkpoint", checkpoint)
    if mode == "journal":
        monkeypatch.setattr(staging, "_exchange", lambda a, b: _raise(errno.EINVAL))
    with staging.staged_output(target) as stage:
        (stage / "parts" / "new").mkdir(parents=True)
        (stage / "a.txt").write_text("new a")
        (stage / "parts" / "p1.txt").write_text("new p1")
        (stage / "parts" / "new" / "p2.txt").write_text("new p2")


def _raise(code: int):
    raise OSError(code, os.strerror(code))


STEPS = {
    "swap": ["swap", "swapped"],
    "journal": ["swap", "journal", "aside a.txt", "in a.txt", "aside parts/p1.txt"]
    + ["in parts/p1.txt", "in parts/new/p2.txt", "committed"],
}


@pytest.mark.parametrize("mode", ["swap", "journal"])
def test_an_interrupted_publish_of_subfolders_leaves_the_old_or_the_new_tree(
    tmp_path, monkeypatch, mode
):
    for step in [*STEPS[mode], None]:
        target = tmp_path / str(step).replace("/", "_").replace(" ", "_") / "out"
        (target / "parts").mkdir(parents=True)
        (target / "a.txt").write_text("old a")
        (target / "parts" / "p1.txt").write_text("old p1")
        (target / "parts" / "mine.txt").write_text("mine")
        old = _tree(target)
        new = {**old, "a.txt": b"new a", "parts/p1.txt": b"new p1"}
        new.update({"parts/new": None, "parts/new/p2.txt": b"new p2"})
        try:
            _nested_publish(target, monkeypatch, mode, step)
            interrupted = False
        except KeyboardInterrupt:
            interrupted = True
        assert interrupted == (step is not None)
        expected = new if step in (None, "swapped", "committed") else old
        assert _tree(target) == expected, step
        leftovers = [p.name for p in target.parent.iterdir() if p.name != "out"]
        assert leftovers == [], f"{step}: {leftovers}"
