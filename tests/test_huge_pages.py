"""numpy's huge pages: off in the processes the command line runs, unless the user says so.

Each case runs in a fresh interpreter, since numpy reads the variable once, at import; the
switch's state is read back from numpy itself (``_set_madvise_hugepage`` returns it).
"""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

from fabgen.huge_pages import HUGE_PAGE_VARIABLE

#: Prints what prefer_small_pages returned, then the state numpy is in.
PROBE = """
import sys
if {numpy_first}:
    import numpy
from fabgen.huge_pages import prefer_small_pages
said = prefer_small_pages()
import numpy
print(said, numpy._core.multiarray._set_madvise_hugepage(True))
"""


def _probe(value: str | None, numpy_first: bool) -> str:
    env = {k: v for k, v in os.environ.items() if k != HUGE_PAGE_VARIABLE}
    if value is not None:
        env[HUGE_PAGE_VARIABLE] = value
    code = PROBE.format(numpy_first=numpy_first)
    run = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    return run.stdout.strip()


@pytest.mark.parametrize("numpy_first", [False, True])
def test_unset_means_off_whether_or_not_numpy_came_first(numpy_first):
    assert _probe(None, numpy_first) == "False False"


@pytest.mark.parametrize("numpy_first", [False, True])
def test_a_users_choice_is_kept(numpy_first):
    assert _probe("1", numpy_first) == "True True"
    assert _probe("0", numpy_first) == "False False"


def _state_after(imports: str) -> str:
    env = {k: v for k, v in os.environ.items() if k != HUGE_PAGE_VARIABLE}
    code = f"import {imports}; print(numpy._core.multiarray._set_madvise_hugepage(1))"
    run = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    return run.stdout.strip()


def test_numpy_left_alone_without_the_call():
    """Only the command line turns them off: importing fabgen changes nothing."""
    assert _state_after("fabgen, fabgen.api, fabgen.pipeline, numpy") == _state_after("numpy")


@pytest.fixture
def numpy_switch_restored():
    import numpy

    switch = numpy._core.multiarray._set_madvise_hugepage
    before = switch(True)
    switch(before)
    yield
    switch(before)


def test_the_command_line_turns_them_off(monkeypatch, capsys, numpy_switch_restored):
    import numpy

    from fabgen import cli

    monkeypatch.delenv(HUGE_PAGE_VARIABLE, raising=False)
    assert cli.main(["schema"]) == 0
    assert os.environ[HUGE_PAGE_VARIABLE] == "0"
    assert numpy._core.multiarray._set_madvise_hugepage(False) is False
    assert capsys.readouterr().out.startswith("{")
