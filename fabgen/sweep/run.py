"""Running a sweep: every design as one Dask task, records kept on disk as they finish.

The client process submits the designs (a bounded number in flight), writes each finished
design's record (:mod:`fabgen.sweep.store`) and, when all are done, the sweep's files
(:mod:`fabgen.sweep.outputs`). Workers only evaluate: they write nothing, so a cluster
needs no shared disk.

On a cluster run_sweep starts itself, ``distributed.scheduler.allowed-failures`` is 0 and
each worker runs one design at a time: a design that kills its worker fails at once, alone.
On an existing cluster (``scheduler``) that cluster's own settings hold: with its default
allowed-failures of 3, a design that kills its worker is tried on three more workers before
it is recorded as failed, and the other designs running on a dying worker are retried.
The time limit's last resort kills the worker process, with whatever else it runs.

The local cluster's workers are spawned processes that import the calling script again: a
script that calls :func:`run_sweep` does so under ``if __name__ == "__main__":``.
"""

from __future__ import annotations

import contextlib
import ctypes
import logging
import math
import os
import signal
import sys
import threading
import time
from collections import Counter
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from fabgen.errors import FabgenError
from fabgen.sweep.store import ResultStore

__all__ = [
    "TIME_LIMIT_TEXT",
    "WORKER_DIED_TEXT",
    "SchedulerError",
    "SweepProgress",
    "SweepResult",
    "evaluate_design",
    "run_sweep",
]

#: The ``message`` of a design stopped by its time limit (``{limit}`` in seconds).
TIME_LIMIT_TEXT = "ran past the time limit of {limit:g} s"
#: The ``message`` of a design whose worker process died while it ran.
WORKER_DIED_TEXT = (
    "its worker died (killed, out of memory, or stuck in native code past the time limit)"
)
#: Seconds the scheduler address is tried before the sweep gives up.
CONNECT_TIMEOUT_S = 10.0


class SchedulerError(FabgenError):
    """The Dask scheduler given by ``--scheduler`` (or ``scheduler:``) cannot be reached."""

    def __init__(self, message: str) -> None:
        super().__init__(message)
        self.key = "scheduler"
        self.message = message
        self.location = None

    def __str__(self) -> str:
        return self.message


@dataclass(frozen=True)
class SweepProgress:
    """Where a running sweep is, for a ``progress`` callable.

    Attributes:
        done: designs finished, those of earlier runs included.
        total: designs of the sweep.
        already: designs whose records an earlier run left (not run again).
        refused: finished designs fabgen refused.
        failed: finished designs that raised, ran too long or killed their worker.
        elapsed_s: seconds since this run started.
        eta_s: estimated seconds to the end; None until a design of this run finished.
    """

    done: int
    total: int
    already: int
    refused: int
    failed: int
    elapsed_s: float
    eta_s: float | None


@dataclass(frozen=True)
class SweepResult:
    """What a finished sweep measured and wrote.

    Attributes:
        output_dir: the sweep folder.
        rows: one dict per design in design order (the columns of ``sweep.csv``, plus
            ``time_s``).
        counts: ``{"built": n, "refused": n, "failed": n}``.
        best: ``(design index, its make folder or None, why not made or None)`` of the best
            feasible designs, best first.
        already: designs an earlier run had finished.
        files: the sweep's files written (csv, html, png).
        wall_s: seconds this run took.
    """

    output_dir: Path
    rows: tuple[dict[str, Any], ...]
    counts: dict[str, int]
    best: tuple[tuple[int, Path | None, str | None], ...]
    already: int
    files: tuple[Path, ...]
    wall_s: float


class _PastTimeLimit(BaseException):
    """Raised in a design's thread by its watchdog; a BaseException so that no
    ``except Exception`` of the evaluation swallows it."""


class _Watchdog:
    """Stops the calling thread's design past ``limit_s``: first by raising
    :class:`_PastTimeLimit` in it, then, if native code does not let go within the grace
    period, by killing its own worker process (the scheduler then reports KilledWorker)."""

    def __init__(self, limit_s: float) -> None:
        self.limit_s = limit_s
        self.grace_s = max(5.0, limit_s / 2)
        self.thread_id = threading.get_ident()
        self.finished = threading.Event()
        self.lock = threading.Lock()
        self.raised = False

    def __enter__(self) -> _Watchdog:
        threading.Thread(target=self._watch, name="fabgen-sweep-watchdog", daemon=True).start()
        return self

    def __exit__(self, *exc: object) -> None:
        with self.lock:
            self.finished.set()
            if self.raised and exc[0] is None:
                # raised just as the design returned: withdraw the pending exception
                _async_raise(self.thread_id, None)

    def _watch(self) -> None:
        if self.finished.wait(self.limit_s):
            return
        with self.lock:
            if self.finished.is_set():
                return
            self.raised = True
            _async_raise(self.thread_id, _PastTimeLimit)
        if not self.finished.wait(self.grace_s):
            os.kill(os.getpid(), signal.SIGKILL)


def _async_raise(thread_id: int, exc: type[BaseException] | None) -> None:
    """Raise ``exc`` in thread ``thread_id`` at its next bytecode (None: cancel that)."""
    target = ctypes.py_object(exc) if exc is not None else None
    ctypes.pythonapi.PyThreadState_SetAsyncExc(ctypes.c_ulong(thread_id), target)


def evaluate_design(
    loaded: Any, evaluate: Callable[[Any], dict[str, Any]], time_limit_s: float
) -> dict[str, Any]:
    """One design, as a Dask task: its status, figures and time, as plain data.

    Returns:
        ``{"status": "built", **figures, "time_s": t}``; ``{"status": "refused", "key",
        "message"}`` for a :class:`FabgenError`; ``{"status": "failed", "message"}`` for
        any other exception or a design past ``time_limit_s`` (``time_s`` in each).
    """
    from fabgen.fabrication.threads import using_threads

    start = time.perf_counter()
    try:  # one thread: the cluster has a worker process per core
        with _Watchdog(time_limit_s), using_threads(1):
            figures = evaluate(loaded)
        record = {"status": "built", **figures}
    except _PastTimeLimit:
        record = {"status": "failed", "message": TIME_LIMIT_TEXT.format(limit=time_limit_s)}
    except FabgenError as err:
        record = {"status": "refused", "key": err.key, "message": err.message}
    except Exception as err:  # any bug of a design is its record, not the sweep's end
        record = {"status": "failed", "message": f"{type(err).__name__}: {err}"}
    record["time_s"] = time.perf_counter() - start
    return record


def run_sweep(
    spec: Any,
    output_dir: Path | str | None = None,
    *,
    scheduler: str | None = None,
    workers: int | None = None,
    progress: Callable[[SweepProgress], None] | None = None,
    evaluate: Callable[[Any], dict[str, Any]] | None = None,
    retry_failed: bool = False,
) -> SweepResult:
    """Evaluate every design of ``spec`` on Dask, keep each record, write the sweep's files.

    Designs recorded by an earlier run in the same folder are not run again (failed ones
    are, with ``retry_failed``).

    Args:
        spec: a ``SweepSpec`` (``fabgen.config.load_sweep``).
        output_dir: the sweep folder; default ``spec.output_dir``.
        scheduler: ``tcp://host:port`` of a running Dask scheduler; default
            ``spec.scheduler``, else a local cluster started (and closed) here.
        workers: processes of the local cluster; default ``spec.workers``, else one per CPU.
        progress: called after each design; default a bar (or a line every 10 %) on stderr.
        evaluate: ``LoadedConfig -> figures``, a module-level function the workers can
            import; default ``fabgen.api.evaluate``.
        retry_failed: run again the designs recorded as failed.

    Raises:
        SchedulerError: ``scheduler`` cannot be reached (before any design runs), or was
            lost during the sweep (the records written so far are kept).
    """
    from fabgen.config import config_hash
    from fabgen.sweep.outputs import write_outputs

    start = time.perf_counter()
    folder = Path(output_dir) if output_dir is not None else Path(spec.output_dir)
    if evaluate is None:
        import fabgen.api

        evaluate = fabgen.api.evaluate  # looked up now: a replaced one is what workers get
    hashes = [config_hash(c) for c in spec.configs]
    store = ResultStore(folder)
    records = store.load()
    todo = _todo(hashes, records, retry_failed)
    already = len(spec.configs) - sum(1 for h in hashes if h in todo)
    report = progress or _StderrProgress(sys.stderr)
    tally = _Tally(len(spec.configs), already, start, report)
    for h in hashes:
        if h not in todo:
            tally.count(records[h])
    tally.show()
    copies = Counter(hashes)  # designs of the same config share one run and one record
    if todo:
        with _client(scheduler or spec.scheduler, workers or spec.workers) as (client, own):
            for record in _run_all(client, own, spec, todo, evaluate):
                store.write(record)
                records[record["hash"]] = record
                tally.count(record, copies[record["hash"]], new=True)
                tally.show()
    rows, counts, best, files = write_outputs(spec, folder, [records[h] for h in hashes])
    return SweepResult(folder, rows, counts, best, already, files, time.perf_counter() - start)


def _todo(hashes: list[str], records: dict[str, dict], retry_failed: bool) -> dict[str, int]:
    """Hash -> first design index of the designs still to run (duplicates run once)."""
    todo: dict[str, int] = {}
    for index, h in enumerate(hashes):
        record = records.get(h)
        if record is None or (retry_failed and record["status"] == "failed"):
            todo.setdefault(h, index)
    return todo


@contextlib.contextmanager
def _client(scheduler: str | None, workers: int | None) -> Iterator[tuple[Any, bool]]:
    """A Dask client on ``scheduler``, or on a local cluster made for this sweep; with
    whether the cluster is our own."""
    import dask
    from distributed import Client, LocalCluster

    if scheduler:
        try:
            client = Client(scheduler, timeout=CONNECT_TIMEOUT_S)
        except (OSError, TimeoutError, ValueError) as err:
            raise SchedulerError(
                f"cannot reach the Dask scheduler at {scheduler} ({type(err).__name__}: "
                f"{err}); start one (dask scheduler) and give its tcp://host:port, or leave "
                "--scheduler out to run on this machine"
            ) from err
        with client:
            yield client, False
        return
    # one design per worker process, failing at once when it kills its worker
    settings = {"distributed.scheduler.allowed-failures": 0}
    with dask.config.set(settings):
        cluster = LocalCluster(
            n_workers=workers or os.cpu_count() or 1,
            threads_per_worker=1,
            processes=True,
            dashboard_address=":0",  # its HTTP server on a free port (never 8787's clash)
            scheduler_kwargs={"dashboard": False},
            silence_logs=logging.CRITICAL,  # a killed worker is a record, not a log
        )
        with cluster, Client(cluster) as client:
            yield client, True


def _run_all(
    client: Any,
    own: bool,
    spec: Any,
    todo: dict[str, int],
    evaluate: Callable,
) -> Iterator[dict[str, Any]]:
    """The record of every design of ``todo``, as each finishes.

    At most ``window`` tasks are in flight, so that 100,000 designs take the memory of a
    few: one per worker thread on our own cluster (a worker that dies then takes no other
    design with it), twice that on an existing cluster (its workers never wait).
    """
    from distributed import as_completed

    threads = max(1, sum(client.nthreads().values()))
    window = threads if own else 2 * threads
    pending = iter(todo.items())
    running = as_completed()
    keys: dict[str, str] = {}

    def submit_next() -> None:
        item = next(pending, None)
        if item is None:
            return
        h, index = item
        future = client.submit(
            evaluate_design,
            spec.configs[index],
            evaluate,
            float(spec.time_limit_s),
            key=f"fabgen-design-{h}",
            pure=False,
        )
        keys[future.key] = h
        running.add(future)

    for _ in range(window):
        submit_next()
    for future in running:
        h = keys.pop(future.key)
        index = todo[h]
        record = _record(future, h, index, spec.designs[index])
        future.release()
        if own and record["message"] == WORKER_DIED_TEXT:
            _await_threads(client, threads)  # else its replacement queues behind another
        submit_next()
        yield record


def _await_threads(client: Any, threads: int, timeout_s: float = 60.0) -> None:
    """Wait (at most ``timeout_s``) until the cluster has ``threads`` worker threads again:
    the nanny of a dead worker starts a new one in a few seconds."""
    deadline = time.monotonic() + timeout_s
    while sum(client.nthreads().values()) < threads and time.monotonic() < deadline:
        time.sleep(0.1)


def _record(future: Any, h: str, index: int, values: dict[str, Any]) -> dict[str, Any]:
    """The stored record of a finished task: its result, or why it has none."""
    from distributed import KilledWorker

    if future.status == "cancelled":  # the scheduler is gone: the sweep's end, not a design's
        raise SchedulerError(
            f"lost the Dask scheduler while design {index} ran; the finished designs are "
            "kept: run the sweep again to go on"
        )
    if future.status == "finished":
        outcome = future.result()
    else:
        err = future.exception()
        if isinstance(err, KilledWorker):
            outcome = {"status": "failed", "message": WORKER_DIED_TEXT, "time_s": None}
        else:  # e.g. the evaluator cannot be unpickled on the worker
            outcome = {"status": "failed", "message": f"{type(err).__name__}: {err}"}
            outcome["time_s"] = None
    fields = {"design": index, "hash": h, "values": dict(values), "key": None, "message": None}
    return {**fields, **outcome}


class _Tally:
    """Counts of a running sweep, passed to the progress callable."""

    def __init__(self, total: int, already: int, start: float, report: Callable) -> None:
        self.total, self.already, self.start, self.report = total, already, start, report
        self.done = self.refused = self.failed = self.new = 0

    def count(self, record: dict[str, Any], designs: int = 1, new: bool = False) -> None:
        self.done += designs
        self.new += designs if new else 0
        self.refused += designs if record["status"] == "refused" else 0
        self.failed += designs if record["status"] == "failed" else 0

    def show(self) -> None:
        elapsed = time.perf_counter() - self.start
        eta = elapsed / self.new * (self.total - self.done) if self.new else None
        self.report(
            SweepProgress(
                self.done, self.total, self.already, self.refused, self.failed, elapsed, eta
            )
        )


class _StderrProgress:
    """One updating bar on a terminal; otherwise a line at each tenth of the sweep."""

    def __init__(self, stream: Any) -> None:
        self.stream = stream
        self.tty = stream.isatty()
        self.tenth = -1

    def __call__(self, p: SweepProgress) -> None:
        if self.tenth < 0 and p.already:
            print(f"  {p.already} of {p.total} designs already done", file=self.stream)
        eta = "" if p.eta_s is None else f", about {_duration(p.eta_s)} left"
        text = f"{p.done}/{p.total} designs, {p.refused} refused, {p.failed} failed{eta}"
        if self.tty:
            bar = "#" * (20 * p.done // max(p.total, 1))
            self.stream.write(f"\r\033[K  [{bar:<20}] {text}")
            if p.done == p.total:
                self.stream.write("\n")
            self.stream.flush()
            self.tenth = 0
            return
        tenth = 10 * p.done // max(p.total, 1)
        if tenth > self.tenth:
            self.tenth = tenth
            print(f"  {text}", file=self.stream, flush=True)


def _duration(seconds: float) -> str:
    """``42 s``, ``3.5 min`` or ``2.1 h``."""
    if seconds < 90:
        return f"{math.ceil(seconds)} s"
    if seconds < 5400:
        return f"{seconds / 60:.1f} min"
    return f"{seconds / 3600:.1f} h"
