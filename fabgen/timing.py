"""The stage timer every stage of ``make`` and ``check`` reports through."""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager

__all__ = ["Progress", "timed"]

#: Called with a stage's name as it starts (the CLI prints it).
Progress = Callable[[str], None]


@contextmanager
def timed(timings: dict[str, float], stage: str, progress: Progress | None) -> Iterator[None]:
    """Time the ``with`` block into ``timings[stage]`` (s, to the microsecond).

    Args:
        timings: where the time goes, keyed by stage.
        stage: the stage's name (``"fold"``, ``"step"``, ...).
        progress: told the stage's name before it starts, if given.
    """
    if progress:
        progress(stage)
    start = time.perf_counter()
    yield
    timings[stage] = round(time.perf_counter() - start, 6)
