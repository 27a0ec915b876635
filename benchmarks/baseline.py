"""The bare build123d baseline of issue 19 and the targets measured against it.

The baseline is what a maker would write with build123d alone for the same panels: one prism
per panel (its flat quad extruded by the panel thickness), one compound, ``export_step``. It
is timed in the same run as the stages (at 1,000 panels), so the targets compare numbers from
one machine state:

1. 1,000 panels, every format: the stages' total at most 0.5 times the baseline;
2. 10,000 panels, every format but STEP: at most 0.9 times the 1,000-panel baseline, a peak
   RSS of at most 1 GB, no stage growing faster than n^1.05 from 1,000 to 10,000.
"""

from __future__ import annotations

import math
import time
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["BASELINE_PANELS", "GROWTH_LIMIT", "bare_build123d", "target_lines"]

#: The size whose baseline the targets use.
BASELINE_PANELS = 1000
#: The largest growth exponent a stage may show from 1,000 to 10,000 panels.
GROWTH_LIMIT = 1.05
#: Target 1 and 2 factors of the baseline, and the peak memory limit (bytes).
TARGET_1K, TARGET_10K, PEAK_LIMIT = 0.5, 0.9, 2**30
#: Stages below this many seconds at 10,000 panels are too small for their growth to count.
GROWTH_FLOOR_S = 0.05


def bare_build123d(quads: np.ndarray, thickness: float, out: Path) -> dict[str, Any]:
    """Build a prism per flat quad with build123d and export them as one STEP file.

    Args:
        quads: ``(f, 4, 2) float, mm``: each panel's corners in the crease pattern.
        thickness: mm, the prisms' height.
        out: folder for ``baseline.step``.

    Returns:
        ``build_s``, ``export_s``, ``total_s`` (s) and ``bytes`` of the file.
    """
    from build123d import Compound, Face, Solid, Vector, Wire, export_step

    start = time.perf_counter()
    prisms = []
    for quad in np.asarray(quads, dtype=float):
        wire = Wire.make_polygon([Vector(float(x), float(y), 0.0) for x, y in quad], close=True)
        prisms.append(Solid.extrude(Face(wire), Vector(0, 0, thickness)))
    compound = Compound(children=prisms)
    built = time.perf_counter()
    out.mkdir(parents=True, exist_ok=True)
    path = out / "baseline.step"
    export_step(compound, path)
    done = time.perf_counter()
    return {
        "build_s": built - start,
        "export_s": done - built,
        "total_s": done - start,
        "bytes": path.stat().st_size,
        "panels": len(prisms),
    }


def _growth(a: float, b: float, na: int, nb: int) -> float:
    return math.log(b / a) / math.log(nb / na)


def _verdict(ok: bool) -> str:
    return "**met**" if ok else "**not met**"


def target_lines(results: list[dict[str, Any]], made: list[dict[str, Any]] = ()) -> list[str]:
    """The targets of issue 19, each with its measured figure and whether it is met.

    Args:
        results: one child result per size (the stage tables).
        made: the fresh-process ``fabgen make`` rows (``fresh.time_make_process``); target
            2's memory is judged on the 10,000-panel one, a user's run. The stage harness's
            own max RSS is shown beside it: it holds every run's results and loads build123d
            and OCP for the comparisons, which ``fabgen make`` never imports.
    """
    by_size = {r["design"]["panels"]: r for r in results}
    base_run = by_size.get(BASELINE_PANELS)
    if base_run is None or "baseline" not in base_run:
        return ["- targets: no 1,000-panel baseline in this run"]
    base = base_run["baseline"]["total_s"]
    lines = [
        f"- bare build123d baseline ({base_run['baseline']['panels']} prisms, `Solid.extrude` "
        f"+ `export_step`): {base:.2f} s (build {base_run['baseline']['build_s']:.2f} s, "
        f"export {base_run['baseline']['export_s']:.2f} s)"
    ]
    total_1k = sum(base_run["times"].values())
    r1 = total_1k / base
    make = base_run.get("make_s")
    lines.append(
        f"- target 1, 1,000 panels, every format: stages {total_1k:.2f} s = {r1:.2f} x baseline "
        f"(at most {TARGET_1K}) {_verdict(r1 <= TARGET_1K)}"
        + (f"; `pipeline.make` one run {make:.2f} s = {make / base:.2f} x" if make else "")
    )
    big = by_size.get(10 * BASELINE_PANELS)
    if big is None:
        return lines
    total = sum(t for k, t in big["times"].items() if k != "step")
    r2 = total / base
    harness = big.get("peak_rss")
    run = next((m for m in made if m["panels"] == big["design"]["panels"]), None)
    peak = run["max_rss"] if run else None
    small = base_run["times"]
    exponents = {
        k: _growth(small[k], t, BASELINE_PANELS, 10 * BASELINE_PANELS)
        for k, t in big["times"].items()
        if small.get(k, 0) > 0 and t >= GROWTH_FLOOR_S
    }
    fast = [f"{k} n^{e:.2f}" for k, e in exponents.items() if e > GROWTH_LIMIT]
    lines.append(
        f"- target 2, 10,000 panels, every format but STEP: stages {total:.2f} s = {r2:.2f} x "
        f"the 1,000-panel baseline (at most {TARGET_10K}) {_verdict(r2 <= TARGET_10K)}; peak "
        f"RSS of `fabgen make` in a fresh process "
        + (f"{peak / 2**20:.0f} MB (at most 1024) {_verdict(peak <= PEAK_LIMIT)}" if peak else "-")
        + (
            f" (the stage harness, comparisons included: {harness / 2**20:.0f} MB)"
            if harness
            else ""
        )
        + f"; stages faster than n^{GROWTH_LIMIT} from 1,000 to 10,000: "
        + (", ".join(fast) + " **not met**" if fast else "none **met**")
    )
    return lines
