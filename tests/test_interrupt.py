"""Nothing lost: a build killed part-way, or out of disk space, leaves a complete result.

The output folder already holds a complete earlier result of the same design name, and a file
of the user's, ``notes.txt``. ``python -m fabgen.cli make`` with a larger config (a few
seconds, most of it writing and checking a 5 MB FOLD file) is killed with SIGKILL or SIGINT
at a fixed delay, or as it announces a stage on stderr (``kinematics``, then ``fold`` and
``checks``, which run while the staging folder is being filled), and, by a wrapped
``os.replace``, in the middle of moving the staged files into place. Afterwards:

* the folder holds the complete old result or the complete new one: the same set of files,
  each byte-identical to one reference build (report.json compared parsed, without its
  timings), every file parsing (JSON, SVG with xml.etree), never some old and some new;
* ``notes.txt`` is untouched;
* no staging folder is inside the output folder; after SIGKILL one may be left beside it (it
  cannot be cleaned up), after SIGINT none, and SIGINT exits non-zero without a traceback.

A full disk: a 256 kB tmpfs if this process may mount one (root), else skipped; and always a
write that fails with ENOSPC half-way, in-process. The earlier result must survive and the
exit status be non-zero with a message that says so, without a traceback.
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

NAME = "big"
OLD = f"name: {NAME}\ncurve: {{type: helix, radius: 60, pitch: 40, turns: 1, samples: 12}}\n"
OLD += "pattern: {type: strip, fold_angle: 90, width: 10}\nmotion: {steps: 3}\n"
NEW = f"name: {NAME}\ncurve: {{type: helix, radius: 60, pitch: 40, turns: 1, samples: 100}}\n"
NEW += "pattern: {type: strip, fold_angle: 70, width: 10}\nmotion: {steps: 200}\n"
MEDIUM = NEW.replace("samples: 100", "samples: 40")
FORMATS = ["--formats", "fold,svg,json"]
NOTES = "my notes: do not touch\n"
STAGING = ".fabgen-tmp-"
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
    for key, text in (("old", OLD), ("new", NEW), ("medium", MEDIUM)):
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
    out.mkdir()
    config = refs["old"]
    status, err = _quiet_main(["make", str(config), "-o", str(out), *FORMATS, "-q"])
    assert status == 0, err
    (out / "notes.txt").write_text(NOTES, encoding="utf-8")
    return out


def _staging(parent: Path) -> list[Path]:
    return [p for p in parent.iterdir() if STAGING in p.name]


def _assert_old_or_new(out: Path, refs: dict) -> str:
    assert (out / "notes.txt").read_text(encoding="utf-8") == NOTES, "notes.txt changed"
    assert not [p for p in out.rglob("*") if STAGING in p.name], "staging inside the output"
    now = _contents(out)
    if now == refs["old_files"]:
        return "old"
    if now == refs["new_files"]:
        return "new"
    mixed = {
        name: "old"
        if data == refs["old_files"].get(name)
        else "new"
        if data == refs["new_files"].get(name)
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


@pytest.mark.parametrize("sig", [signal.SIGKILL, signal.SIGINT], ids=["SIGKILL", "SIGINT"])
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
        assert stages.wait_for(value), f"stage {value} never announced: {''.join(stages.text)}"
        if value == "fold":
            time.sleep(0.2)  # in the middle of writing it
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
    else:
        assert not _staging(tmp_path), "SIGINT left a staging folder behind"
        if set(stages.seen) - {"<end>"}:  # (a Ctrl-C during the imports shows a traceback)
            assert "Traceback" not in stderr, stderr


# --- the publish step itself ------------------------------------------------------------------

#: Runs the CLI with os.replace wrapped: after the first staged file has been moved into the
#: output folder, the process is killed (or interrupted), as a signal arriving then would.
_INJECT = """
import os, signal, sys
real = os.replace
moved = []
def replace(src, dst, *a, **k):
    real(src, dst, *a, **k)
    if ".fabgen-tmp-" in str(src):
        moved.append(dst)
        if len(moved) == 1:
            if sys.argv[1] == "KILL":
                os.kill(os.getpid(), signal.SIGKILL)
            raise KeyboardInterrupt
os.replace = replace
from fabgen.cli import main
sys.exit(main(sys.argv[2:]))
"""


@pytest.mark.xfail(
    strict=True,
    reason="export/staging.py _publish moves the staged files into an existing output folder "
    "one os.replace at a time: a SIGKILL or Ctrl-C between two of them leaves the new "
    "big.fold beside the old big_cp.svg and report.json (and after Ctrl-C the rest of the "
    "new files are deleted with the staging folder)",
)
@pytest.mark.parametrize("how", ["KILL", "INT"])
def test_a_kill_while_publishing_leaves_the_old_or_the_new_result(tmp_path, refs, how):
    out = _prepare(tmp_path, refs)
    cmd = [sys.executable, "-c", _INJECT, how, "make", str(refs["new"]), "-o", str(out), "-q"]
    proc = subprocess.run(cmd + FORMATS, capture_output=True, text=True, timeout=120)
    assert proc.returncode != 0, "the injected interruption did not happen"
    _assert_old_or_new(out, refs)


# --- a full disk ------------------------------------------------------------------------------


def _assert_disk_full_survived(out: Path, status: int, stderr: str, refs: dict) -> None:
    assert status != 0
    assert "Traceback" not in stderr, stderr
    assert "No space left on device" in stderr, stderr
    assert stderr.startswith("fabgen"), stderr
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


class _FillsUp(io.TextIOBase):
    """A file that takes the first few kB, then runs out of space."""

    def __init__(self, real):
        self.real, self.room = real, 4096

    def write(self, text):
        if len(text) > self.room:
            self.real.write(text[: self.room])
            self.room = 0
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        self.room -= len(text)
        return self.real.write(text)

    def close(self):
        self.real.close()
        super().close()


def test_a_write_failing_with_enospc_keeps_the_old_result(tmp_path, refs, monkeypatch):
    out = _prepare(tmp_path, refs)
    real_open = io.open
    failed = []

    def open_(file, mode="r", *args, **kwargs):
        handle = real_open(file, mode, *args, **kwargs)
        if STAGING in str(file) and "w" in mode and "b" not in mode:
            failed.append(file)
            return _FillsUp(handle)
        return handle

    monkeypatch.setattr(io, "open", open_)
    monkeypatch.setattr("builtins.open", open_)
    status, stderr = _quiet_main(["make", str(refs["medium"]), "-o", str(out), *FORMATS, "-q"])
    monkeypatch.undo()
    assert failed, "no staged file was written through open()"
    _assert_disk_full_survived(out, status, stderr, refs)
