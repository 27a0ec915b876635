#!/usr/bin/env python3
"""Time of the advice a ruling refusal gives, on refused designs of about 1,000 panels.

    python benchmarks/advice.py [--runs 3] [--designs 36]

Each design is refused at the pattern stage; the time is that of the refused build (the
ruling screen over 179 whole degrees and the builds of the candidates included), median of
``--runs``, next to one build of the same design at a fold angle that works, where one does.
Then a set of generated designs (the curves and patterns of ``tests/test_advice.py``): how
many are refused, and how many refusals give a working value (fold angle, width, widths)
or say that no fold angle works.
"""

from __future__ import annotations

import argparse
import re
import statistics
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path[:0] = [str(ROOT), str(ROOT / "tests")]

from fabgen.geometry.curves import bspline_points, helix_points  # noqa: E402
from fabgen.geometry.errors import GeometryError  # noqa: E402
from fabgen.geometry.patterns import build_cellular, build_tessellation  # noqa: E402
from fabgen.geometry.strip import build_strip  # noqa: E402

WAVY = np.array([[0, 0, 0], [60, 40, 10], [120, -20, 30], [180, 30, 20], [240, 0, 50]], float)


def designs() -> dict[str, tuple]:
    """Name -> (builder, its arguments but the fold angle, refused fold angle deg, panels)."""
    wavy = bspline_points(WAVY, 3, 250)
    steep = helix_points(20, 400, 1.0, 250)
    return {
        "strip, wavy B-spline (none works)": (
            build_strip,
            (bspline_points(WAVY, 3, 500),),
            {"width": 20, "side": 1},
            90,
        ),
        "tessellation, wavy B-spline (none works)": (
            build_tessellation,
            (wavy,),
            {"side": 1, "strips_left": [8, 8], "strips_right": [8, 8]},
            90,
        ),
        "strip, steep helix at 5 deg": (
            build_strip,
            (helix_points(20, 400, 1.0, 500),),
            {"width": 4, "side": 1},
            5,
        ),
        "tessellation, steep helix at 5 deg": (
            build_tessellation,
            (steep,),
            {"side": 1, "strips_left": [3, 3], "strips_right": [3, 3]},
            5,
        ),
        "cylinder, steep helix at 5 deg": (
            build_cellular,
            (steep,),
            {"side": 1, "cells": (1, 1), "width_a": 3, "width_b": 3},
            5,
        ),
    }


def call(builder, args, kwargs, deg: float):
    fold = np.radians(deg)
    if builder is build_strip:
        return builder(args[0], fold, kwargs["width"], kwargs["side"])
    return builder(args[0], fold, **kwargs)


def time_refusal(builder, args, kwargs, deg: float, runs: int) -> tuple[float, str]:
    times, message = [], ""
    for _ in range(runs):
        start = time.perf_counter()
        try:
            call(builder, args, kwargs, deg)
        except GeometryError as err:
            message = err.message
        times.append(time.perf_counter() - start)
    return statistics.median(times), message


def panels_of(builder, args, kwargs, deg: float) -> tuple[int | None, float | None]:
    start = time.perf_counter()
    try:
        built = call(builder, args, kwargs, deg)
    except GeometryError:
        return None, None
    cp = built[0] if isinstance(built, tuple) else built.cp
    return cp.n_faces, time.perf_counter() - start


def generated(n: int) -> dict[str, int]:
    import tempfile

    import test_advice as t

    rng = np.random.default_rng(15)
    counts = {"designs": n, "refused": 0, "working value": 0, "none works": 0, "no value": 0}
    with tempfile.TemporaryDirectory() as tmp:
        for k in range(n):
            pattern = t.PATTERNS[k % len(t.PATTERNS)]
            design = t.Design(t.random_curve(rng), pattern, float(rng.integers(10, 170)), {})
            design = t.replace(design, widths=t.random_widths(rng, pattern))
            err = t.refusal(Path(tmp), design)
            if err is None:
                continue
            counts["refused"] += 1
            m = err.message
            if t.claimed_angles(m, rng) or t.claimed_widths(m, design) or ", it builds" in m:
                counts["working value"] += 1
            elif "no fold angle works" in m:
                counts["none works"] += 1
            else:
                counts["no value"] += 1
    return counts


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--designs", type=int, default=36, help="generated designs (0: none)")
    a = ap.parse_args(argv)
    print("| refused design | panels | refusal with advice, s | one build, s | advice |")
    print("| --- | --- | --- | --- | --- |")
    for name, (builder, args, kwargs, deg) in designs().items():
        took, message = time_refusal(builder, args, kwargs, deg, a.runs)
        works = re.search(r"the nearest: ([0-9]+)|fold angles that work: ([0-9]+)", message)
        at = float(works[1] or works[2]) if works else 90.0
        panels, once = panels_of(builder, args, kwargs, at)
        advice = message.split("shallow folds); ")[-1][:70]
        once_s = f"{once:.3f}" if once else "-"
        print(f"| {name} | {panels or '-'} | {took:.3f} | {once_s} | {advice}... |")
    if a.designs:
        print(generated(a.designs))
    return 0


if __name__ == "__main__":
    sys.exit(main())
