"""Work in threads: the interference sweep's runs of states, the panels' motions by blocks.

Most of a state's sweep is numpy on arrays of thousands of pairs, which runs without the
interpreter lock, so two runs of states on two cores take about two thirds of the time of
one (docs/benchmarks.md, "Threads"); manifold3d keeps the lock, so its booleans never run
at once. A state's figures do not depend on the run it is in. The panels' motions
(:func:`~fabgen.fabrication.panels.face_transforms`) are fitted a block of states per thread
the same way, each block on its own, so the same floats.

A caller that already gives every core work (the sweep's Dask workers, one process per core)
sweeps in one thread: ``with using_threads(1): ...``.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import ThreadPoolExecutor
from contextlib import contextmanager
from contextvars import ContextVar
from threading import Event
from typing import TypeVar

__all__ = ["MAX_SWEEP_THREADS", "run_parts", "sweep_threads", "using_threads"]

#: Threads a sweep uses at most (only two were measured: the machine has two cores).
MAX_SWEEP_THREADS = 4

_LIMIT: ContextVar[int | None] = ContextVar("fabgen_sweep_threads", default=None)

Part = TypeVar("Part")
Done = TypeVar("Done")


def sweep_threads() -> int:
    """Threads for a sweep: as :func:`using_threads` sets, else the cores this process may
    use, at most ``MAX_SWEEP_THREADS``."""
    limit = _LIMIT.get()
    if limit is not None:
        return limit
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    return max(1, min(MAX_SWEEP_THREADS, cores or 1))


@contextmanager
def using_threads(n: int) -> Iterator[None]:
    """Sweeps in the ``with`` block (of this thread or task) use ``n`` threads."""
    token = _LIMIT.set(max(1, int(n)))
    try:
        yield
    finally:
        _LIMIT.reset(token)


def run_parts(work: Callable[[Part, Event], Done], parts: Sequence[Part]) -> list[Done]:
    """``work(part, stop)`` of every part, in order: the first in this thread, the others
    in one thread each; all in this thread, one after the other, where it is to use one
    (:func:`sweep_threads` is 1, e.g. inside ``using_threads(1)``).

    ``work`` should return soon once ``stop`` is set: it is set when any part raises or this
    thread is interrupted (Ctrl-C, a time limit), and the exception is raised once the other
    parts have returned, so no thread outlives the call.
    """
    if len(parts) <= 1 or sweep_threads() < 2:
        return [work(p, Event()) for p in parts]
    stop = Event()
    with ThreadPoolExecutor(len(parts) - 1, thread_name_prefix="fabgen-sweep") as pool:
        futures = [pool.submit(work, p, stop) for p in parts[1:]]
        for f in futures:  # a part that fails stops the others at once
            f.add_done_callback(lambda f: f.cancelled() or f.exception() is None or stop.set())
        try:
            first = work(parts[0], stop)
            return [first, *(f.result() for f in futures)]
        except BaseException:
            stop.set()
            raise
