"""``fabgen sweep``: designs run on Dask, records kept for resuming, and the sweep's files.

Real designs of configs/helix_strip.yaml where the figures matter (the same CSV on any
cluster); elsewhere the evaluators of ``sweep_helpers`` (fake figures, or a design that
raises, hangs or kills its worker). Worker processes import ``sweep_helpers`` as this
process does: the local clusters spawn them with this process's ``sys.path`` (which holds
``tests/``), and the ``fabgen sweep`` subprocesses get ``tests/`` in ``PYTHONPATH``.
"""

from __future__ import annotations

import csv
import dataclasses
import io
import json
import os
import signal
import struct
import subprocess
import sys
import time
from pathlib import Path

import pytest
import sweep_helpers
from distributed import LocalCluster

import fabgen.sweep.run
from fabgen.api import SUMMARY_FIGURES
from fabgen.cli import main
from fabgen.config import load_config, with_values
from fabgen.config.sweep import Constraint, Goal, SweepSpec
from fabgen.sweep.outputs import PNG_SIZE_PX, pareto_front
from fabgen.sweep.run import TIME_LIMIT_TEXT, WORKER_DIED_TEXT, SchedulerError, run_sweep
from fabgen.sweep.store import ResultStore
from fabgen.sweep.table import cell

ROOT = Path(__file__).resolve().parents[1]
HELIX = ROOT / "configs" / "helix_strip.yaml"
PARAMETERS = ("pattern.fold_angle", "pattern.width")


def spec_of(folder: Path, designs: list[tuple[float, float]], **fields) -> SweepSpec:
    """A sweep of helix_strip over fold angle and width, as load_sweep would give it."""
    base = load_config(HELIX)
    values = tuple(dict(zip(PARAMETERS, d, strict=True)) for d in designs)
    settings = dict(objective=None, constraints=(), plot=None, best=0, time_limit_s=120.0)
    settings.update(scheduler=None, workers=2)
    settings.update(fields)
    return SweepSpec(
        path=folder / "sweep.yaml",
        name="test_sweep",
        output_dir=folder / "out",
        base=base,
        parameters=PARAMETERS,
        designs=values,
        configs=tuple(with_values(base, v) for v in values),
        **settings,
    )


def existing_cluster() -> LocalCluster:
    """A cluster started here: to run_sweep an existing one, as a remote cluster would be."""
    return LocalCluster(
        n_workers=2,
        threads_per_worker=1,
        processes=True,
        dashboard_address=":0",
        scheduler_kwargs={"dashboard": False},
    )


def read_csv(folder: Path) -> list[dict[str, str]]:
    return list(csv.DictReader(io.StringIO((folder / "sweep.csv").read_text("utf-8"))))


# -- real designs: the same CSV on a cluster of our own and an existing one -----------------

REAL = [(60, 10), (60, 20), (60, 200), (120, 10), (120, 20), (120, 200)]


@pytest.fixture(scope="module")
def real(tmp_path_factory):
    """The real sweep, run on the local cluster run_sweep starts: (spec, result, progress)."""
    folder = tmp_path_factory.mktemp("real")
    spec = spec_of(
        folder,
        REAL,
        objective=Goal("packing_ratio", maximize=True),
        constraints=(Constraint("free_range_deg", "at_least", 160.0),),
        plot=(Goal("free_range_deg", True), Goal("packing_ratio", True)),
        best=1,
    )
    seen = []
    return spec, run_sweep(spec, progress=seen.append), seen


def test_existing_cluster_gives_the_same_csv(real, tmp_path: Path) -> None:
    spec, local, _ = real
    with LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
    ) as c:
        other = run_sweep(
            dataclasses.replace(spec, best=0), tmp_path, scheduler=c.scheduler_address
        )
    assert (tmp_path / "sweep.csv").read_bytes() == (local.output_dir / "sweep.csv").read_bytes()
    assert other.counts == local.counts == {"built": 5, "refused": 1, "failed": 0}


def test_refused_design_has_its_key_and_message(real) -> None:
    spec, result, _ = real
    row = read_csv(result.output_dir)[2]  # fold 60, width 200: its rulings cross
    assert (row["status"], row["key"], row["feasible"]) == ("refused", "pattern.width", "false")
    assert "the largest width that works is" in row["message"]
    assert all(row[f] == "" for f in SUMMARY_FIGURES) and row["rank"] == ""


def test_csv_columns_values_and_rank(real) -> None:
    spec, result, _ = real
    rows = read_csv(result.output_dir)
    assert list(rows[0]) == [
        "design",
        *PARAMETERS,
        "status",
        "key",
        "message",
        *SUMMARY_FIGURES,
        "feasible",
        "rank",
        "hash",
    ]
    assert [int(r["design"]) for r in rows] == list(range(len(REAL)))
    assert [(int(r[PARAMETERS[0]]), int(r[PARAMETERS[1]])) for r in rows] == REAL
    records = {p.stem: json.loads(p.read_text()) for p in (result.output_dir / "results").iterdir()}
    for row in rows:  # floats as repr: each reads back to the very float recorded
        record = records[row["hash"]]
        if row["status"] == "built":
            assert float(row["packing_ratio"]) == record["packing_ratio"]
            assert row["buildable"] == "true"
    feasible = [r for r in rows if r["feasible"] == "true"]
    assert 0 < len(feasible) < 5  # the constraint on free_range_deg leaves some out
    by_ratio = sorted(feasible, key=lambda r: -float(r["packing_ratio"]))
    assert [int(r["rank"]) for r in by_ratio] == list(range(1, len(feasible) + 1))
    assert all(r["rank"] == "" for r in rows if r["feasible"] == "false")


def test_best_design_is_made(real) -> None:
    spec, result, _ = real
    first = next(r for r in read_csv(result.output_dir) if r["rank"] == "1")
    folder = result.output_dir / "best" / f"design_{int(first['design']):04d}"
    assert [(i, f) for i, f, _ in result.best] == [(int(first["design"]), folder)]
    report = json.loads((folder / "report.json").read_text())
    assert report["fold_angle_deg"] == pytest.approx(float(first[PARAMETERS[0]]))


def test_html_has_a_row_per_design_and_the_plot(real) -> None:
    spec, result, _ = real
    page = (result.output_dir / "sweep.html").read_text("utf-8")
    body = page.split("<tbody>")[1].split("</tbody>")[0]
    assert body.count("<tr") == len(REAL)
    assert "<th>time_s</th>" in page and "data:image/png;base64," in page
    assert 'href="best/design_' in page


def test_pareto_png_is_a_png_of_its_size(real) -> None:
    spec, result, _ = real
    data = (result.output_dir / "sweep_pareto.png").read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and data[12:16] == b"IHDR"
    assert struct.unpack(">II", data[16:24]) == PNG_SIZE_PX


def test_progress_counts_to_the_end(real) -> None:
    spec, result, seen = real
    assert [p.done for p in seen] == list(range(len(REAL) + 1))
    assert (seen[-1].total, seen[-1].refused, seen[-1].failed) == (len(REAL), 1, 0)


def test_cells_read_back_to_their_values() -> None:
    values = [0.1 + 0.2, 1e-300, 2.0, 7, True, False, None, "a,b", float("nan")]
    cells = [cell(v) for v in values]
    assert cells == ["0.30000000000000004", "1e-300", "2.0", "7", "true", "false", "", "a,b", "nan"]
    assert float(cells[0]) == values[0] and float(cells[1]) == values[1]


@pytest.mark.parametrize(
    ("maximize", "front"),
    [((True, True), [3, 1]), ((False, False), [0, 2]), ((True, False), [3, 2])],
)
def test_pareto_front_follows_the_axes_directions(maximize, front) -> None:
    points = [(0.0, 0.0), (1.0, 3.0), (0.5, -1.0), (2.0, 1.0), (1.0, 1.0)]
    assert pareto_front(points, maximize) == front


def test_store_keeps_whole_records_and_skips_others(tmp_path: Path) -> None:
    store = ResultStore(tmp_path)
    record = {"design": 0, "hash": "ab" * 32, "values": {"pattern.width": 10.5}}
    record.update(status="refused", key="pattern.width", message="too wide", time_s=0.25)
    written = store.write(record)
    (tmp_path / "results" / f"{'cd' * 32}.json").write_text('{"status": "bui')  # cut short
    (tmp_path / "results" / f"{'ef' * 32}.json").write_text(json.dumps({**record, "x": 1}))
    (tmp_path / "results" / f".{'12' * 32}.json.x.tmp").write_text(written.read_text())
    assert store.load() == {"ab" * 32: record}  # the one whose hash is not its name is out


# -- designs that fail: each its record, the sweep goes on ----------------------------------


def test_failing_designs_are_recorded_and_the_rest_built(tmp_path: Path) -> None:
    designs = [(90, w) for w in (10, 11, 12, 13, 14, 15)]
    spec = spec_of(tmp_path, designs, time_limit_s=1.0)
    result = run_sweep(spec, evaluate=sweep_helpers.misbehaving_evaluate, progress=lambda p: None)
    rows = {int(r[PARAMETERS[1]]): r for r in read_csv(result.output_dir)}
    assert {w: r["status"] for w, r in rows.items()} == {
        10: "built",
        11: "failed",
        12: "failed",
        13: "failed",
        14: "failed",
        15: "built",
    }
    assert rows[11]["message"] == "TypeError: a <bug> & more"
    assert rows[12]["message"] == TIME_LIMIT_TEXT.format(limit=1.0)
    assert rows[13]["message"] == WORKER_DIED_TEXT  # os._exit
    assert rows[14]["message"] == WORKER_DIED_TEXT  # blocked in C: its watchdog killed it
    page = (result.output_dir / "sweep.html").read_text("utf-8")
    assert "TypeError: a &lt;bug&gt; &amp; more" in page and "<bug>" not in page

    # run again: nothing is run (no cluster is even started); with retry_failed the failed
    # designs are, and only they
    log = tmp_path / "calls.log"
    os.environ[sweep_helpers.LOG_ENV] = str(log)
    try:
        again = run_sweep(spec, evaluate=sweep_helpers.logged_evaluate, progress=lambda p: None)
        assert not log.exists() and again.already == len(designs)
        retried = run_sweep(
            spec, evaluate=sweep_helpers.logged_evaluate, progress=lambda p: None, retry_failed=True
        )
    finally:
        del os.environ[sweep_helpers.LOG_ENV]
    assert sorted(log.read_text().split("\n")[:-1]) == ["90 11", "90 12", "90 13", "90 14"]
    assert retried.counts == {"built": 6, "refused": 0, "failed": 0} and retried.already == 2


def test_designs_of_one_config_run_once_and_each_has_its_row(tmp_path: Path, monkeypatch) -> None:
    log = tmp_path / "calls.log"
    monkeypatch.setenv(sweep_helpers.LOG_ENV, str(log))  # the workers inherit it
    spec = spec_of(tmp_path, [(90, 10), (90, 20), (90, 10)], workers=1)
    seen = []
    run_sweep(spec, evaluate=sweep_helpers.logged_evaluate, progress=seen.append)
    rows = read_csv(spec.output_dir)
    assert [r["design"] for r in rows] == ["0", "1", "2"] and rows[0]["hash"] == rows[2]["hash"]
    assert sorted(log.read_text().splitlines()) == ["90 10", "90 20"]
    assert (seen[-1].done, seen[-1].total) == (3, 3)


def test_a_scheduler_lost_midway_ends_the_sweep_records_kept(tmp_path: Path, monkeypatch) -> None:
    monkeypatch.setenv(sweep_helpers.SLEEP_ENV, "0.5")
    spec = spec_of(tmp_path, [(90, w) for w in range(10, 30)])
    cluster = existing_cluster()
    kept = []

    def close_after_two(p) -> None:  # in the client's thread, between two designs
        if p.done - p.already == 2:
            kept.extend((spec.output_dir / "results").iterdir())
            cluster.close()

    with cluster, pytest.raises(SchedulerError, match="lost the Dask scheduler while design"):
        run_sweep(
            spec,
            scheduler=cluster.scheduler_address,
            evaluate=sweep_helpers.logged_evaluate,
            progress=close_after_two,
        )
    assert len(kept) == 2 and set(kept) <= set((spec.output_dir / "results").iterdir())
    assert not (spec.output_dir / "sweep.csv").exists()


# -- the command: resume after SIGKILL, bad input ------------------------------------------

SWEEP_YAML = f"""\
name: resumed
base: {HELIX}
parameters:
  pattern.fold_angle: [60, 90, 120]
  pattern.width: [10, 15, 20, 25]
objective: {{maximize: packing_ratio}}
best: 0
"""

# the command with the evaluator replaced before run_sweep looks it up
_RUN = (
    "import sys, sweep_helpers, fabgen.api; fabgen.api.evaluate = sweep_helpers.logged_evaluate;"
    " from fabgen.cli import main; sys.exit(main(sys.argv[1:]))"
)


def sweep_command(sweep: Path, out: Path, log: Path, sleep: float) -> subprocess.Popen:
    env = dict(os.environ, PYTHONPATH=f"{ROOT}{os.pathsep}{ROOT / 'tests'}")
    env.update({sweep_helpers.LOG_ENV: str(log), sweep_helpers.SLEEP_ENV: str(sleep)})
    return subprocess.Popen(
        [sys.executable, "-c", _RUN, "sweep", str(sweep), "-o", str(out), "--workers", "2"],
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,  # its own process group: the kill takes its workers too
    )


def test_sweep_killed_then_run_again_finishes_only_the_rest(tmp_path: Path) -> None:
    sweep = tmp_path / "sweep.yaml"
    sweep.write_text(SWEEP_YAML)
    out, log = tmp_path / "out", tmp_path / "calls.log"
    proc = sweep_command(sweep, out, log, sleep=0.5)
    deadline = time.monotonic() + 120
    while len(list((out / "results").glob("*.json"))) < 3 and time.monotonic() < deadline:
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.communicate()
    kept = {p: (p.stat().st_ino, p.stat().st_mtime_ns) for p in (out / "results").glob("*.json")}
    assert 3 <= len(kept) < 12 and not (out / "sweep.csv").exists()
    done = {tuple(json.loads(p.read_text())["values"].values()) for p in kept}
    log.unlink()

    proc = sweep_command(sweep, out, log, sleep=0)
    stdout, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 0, stderr
    assert f"{len(kept)} of 12 designs already done" in stderr
    assert f"({len(kept)} done by an earlier run)" in stdout
    assert {p: (p.stat().st_ino, p.stat().st_mtime_ns) for p in kept} == kept
    evaluated = {tuple(int(v) for v in line.split()) for line in log.read_text().splitlines()}
    every = {(a, w) for a in (60, 90, 120) for w in (10, 15, 20, 25)}
    assert evaluated == every - done

    whole = sweep_command(sweep, tmp_path / "whole", tmp_path / "whole.log", sleep=0)
    assert whole.communicate(timeout=120) and whole.returncode == 0
    assert (out / "sweep.csv").read_bytes() == (tmp_path / "whole" / "sweep.csv").read_bytes()


def test_bad_sweep_file_exits_2_before_any_work(tmp_path: Path, capsys) -> None:
    sweep = tmp_path / "sweep.yaml"
    sweep.write_text(SWEEP_YAML.replace("pattern.width", "pattern.widht"))
    assert main(["sweep", str(sweep), "-o", str(tmp_path / "out")]) == 2
    assert "pattern.widht" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


def test_unreachable_scheduler_exits_2(tmp_path: Path, capsys, monkeypatch) -> None:
    monkeypatch.setattr(fabgen.sweep.run, "CONNECT_TIMEOUT_S", 1.0)  # refused: no wait needed
    sweep = tmp_path / "sweep.yaml"
    sweep.write_text(SWEEP_YAML)
    argv = ["sweep", str(sweep), "-o", str(tmp_path / "out"), "--scheduler", "tcp://127.0.0.1:9"]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "cannot reach the Dask scheduler at tcp://127.0.0.1:9" in err
    assert "Traceback" not in err and not (tmp_path / "out" / "results").exists()
