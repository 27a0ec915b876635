"""The interference sweep in threads: the same figures as in one, and no thread left behind."""

from __future__ import annotations

import threading
import time

import numpy as np
import pytest

from fabgen.fabrication.interference import sweep_motion, to_report
from fabgen.fabrication.panels import panel_solids, trim_cap
from fabgen.fabrication.threads import run_parts, sweep_threads, using_threads
from fabgen.geometry.curves import helix_points
from fabgen.geometry.strip import build_strip
from fabgen.kinematics.assembly import fold_angles, fold_structure, structure_coefficients

SWEPT = ("angles_deg", "colliding_pairs", "min_clearance_mm", "n_box_pairs", "n_booleans")


def _made_up_strip(seed: int):
    """A helix strip of random size that rolls into itself: collisions, clearances, a
    bisected end."""
    rng = np.random.default_rng(seed)
    radius, pitch = rng.uniform(12, 20), rng.uniform(15, 30)
    points = helix_points(radius, pitch, rng.uniform(1.2, 2.0), int(rng.integers(18, 30)))
    cp, _ = build_strip(points, np.radians(rng.uniform(70, 110)), rng.uniform(14, 22), 1)
    sign = float(np.sign(cp.fold_angle[cp.driver_edge]))
    coeff = sign * structure_coefficients(cp)
    thickness = rng.uniform(0.8, 3.0)
    cap = trim_cap(cp, coeff, thickness, 0.0, np.radians(170))
    panels = panel_solids(cp, fold_angles(coeff, [cap])[0], thickness, 0.0)
    angles = np.radians(np.linspace(2, 178, int(rng.integers(9, 20))))
    return cp, panels, angles, fold_structure(cp, sign * angles).motion


@pytest.mark.parametrize("seed", [3, 17, 40])
def test_threads_give_the_figures_of_one(seed):
    cp, panels, angles, motion = _made_up_strip(seed)
    swept = {}
    for n in (1, 2, 3):
        with using_threads(n):
            assert sweep_threads() == n
            swept[n] = sweep_motion(cp, panels, angles, motion)
    one = swept[1]
    assert one.colliding_pairs.size and len(one.angles_deg) > len(angles)  # hits, bisected
    for n in (2, 3):
        for name in SWEPT:
            assert np.array_equal(getattr(swept[n], name), getattr(one, name)), (n, name)
        assert to_report(swept[n]) == to_report(one)


def test_parts_come_back_in_order():
    parts = list(range(5))
    assert run_parts(lambda p, stop: p * p, parts) == [0, 1, 4, 9, 16]
    assert run_parts(lambda p, stop: p, []) == []


def test_parts_run_in_the_callers_thread_when_it_is_to_use_one():
    caller = threading.get_ident()
    for n, elsewhere in ((1, False), (3, True)):
        with using_threads(n):
            where = run_parts(lambda p, stop: threading.get_ident(), [0, 1, 2])
        assert (set(where) != {caller}) is elsewhere, n
        assert where[0] == caller


def _alive() -> set[str]:
    return {t.name for t in threading.enumerate() if t.name.startswith("fabgen-sweep")}


def test_a_failing_part_stops_the_others_and_is_raised():
    stopped = []

    def work(part, stop):
        if part == "bad":
            raise ValueError("bad part")
        for _ in range(500):  # 5 s unless stopped
            if stop.wait(0.01):
                stopped.append(part)
                return part
        return part

    start = time.perf_counter()
    with using_threads(3), pytest.raises(ValueError, match="bad part"):
        run_parts(work, ["main", "bad", "other"])
    assert time.perf_counter() - start < 2.0
    assert sorted(stopped) == ["main", "other"]
    assert not _alive()


def test_an_interrupt_of_the_caller_stops_the_workers():
    stopped = []

    def work(part, stop):
        if part == "main":
            raise KeyboardInterrupt
        stop.wait(5.0)
        stopped.append(stop.is_set())
        return part

    with using_threads(2), pytest.raises(KeyboardInterrupt):
        run_parts(work, ["main", "worker"])
    assert stopped == [True]
    assert not _alive()


def test_the_sweeps_dask_task_uses_one_thread():
    from fabgen.sweep.run import evaluate_design

    record = evaluate_design(None, lambda loaded: {"threads": sweep_threads()}, 60.0)
    assert record["status"] == "built" and record["threads"] == 1


@pytest.mark.parametrize("seed", [5, 23])
def test_face_transforms_in_threads_are_the_same_floats(seed, monkeypatch):
    from fabgen.fabrication import panels

    cp, _, angles, _ = _made_up_strip(seed)
    states = fold_structure(cp, np.linspace(0.1, 2.5, 37)).motion.vertices
    monkeypatch.setattr(panels, "_FIT_FACE_STATES", 2 * len(cp.faces))  # 19 blocks of 2
    fitted = {}
    for n in (1, 2, 3):
        with using_threads(n):
            fitted[n] = panels.face_transforms(cp.vertices_2d, cp.faces, states)
    for n in (2, 3):
        assert np.array_equal(fitted[n][0], fitted[1][0])
        assert np.array_equal(fitted[n][1], fitted[1][1])


def test_make_with_one_or_three_threads_writes_the_same_files(tmp_path, capsys):
    from fabgen.cli import main

    config = "configs/helix_strip.yaml"
    written = {}
    for n in ("1", "3"):
        out = tmp_path / n
        assert main(["make", config, "-o", str(out), "-q", "--threads", n]) == 0
        written[n] = {p.name: p.read_bytes() for p in out.iterdir() if p.name != "report.json"}
    assert written["1"] == written["3"] and len(written["1"]) > 5


@pytest.mark.parametrize("bad", ["0", "-2", "two", "1.5"])
def test_a_bad_thread_count_is_refused_with_what_works(bad, tmp_path, capsys):
    from fabgen.cli import main

    with pytest.raises(SystemExit) as stop:
        main(["make", "configs/helix_strip.yaml", "-o", str(tmp_path), "--threads", bad])
    assert stop.value.code == 2
    err = capsys.readouterr().err
    assert "is not a thread count" in err and "1 or more" in err
    assert not any(tmp_path.iterdir())
