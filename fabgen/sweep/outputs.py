"""The files of a finished sweep: ``sweep.csv``, ``sweep_pareto.png``, ``sweep.html`` and
the best designs' ``make`` output in ``best/``.

``sweep.csv`` is the same bytes whatever ran the sweep (no times in it; floats as ``repr``,
which reads back to the same float). Every file is written through a temporary file and
``os.replace``.
"""

from __future__ import annotations

import io
import math
import numbers
import shutil
import textwrap
from pathlib import Path
from typing import Any

from fabgen.atomic import write_atomic as _write
from fabgen.errors import FabgenError
from fabgen.figures import FIGURE_HELP, SUMMARY_FIGURES
from fabgen.sweep.page import sweep_html
from fabgen.sweep.table import BEST_DIR, CSV_NAME, HTML_NAME, PNG_NAME, cell, csv_text

__all__ = [
    "BEST_DIR",
    "CSV_NAME",
    "HTML_NAME",
    "PNG_NAME",
    "PNG_SIZE_PX",
    "best_rows",
    "csv_text",
    "pareto_front",
    "pareto_png",
    "summary_text",
    "sweep_rows",
    "write_outputs",
]

#: Width and height of the Pareto picture, pixels.
PNG_SIZE_PX = (800, 600)
_DPI = 100


def write_outputs(spec: Any, folder: Path, records: list[dict[str, Any]]):
    """Write the sweep's files from one record per design (in design order).

    Returns:
        ``(rows, counts, best, files)`` as :class:`fabgen.sweep.run.SweepResult` holds them.
    """
    rows = sweep_rows(spec, records)
    counts = {s: sum(r["status"] == s for r in rows) for s in ("built", "refused", "failed")}
    folder.mkdir(parents=True, exist_ok=True)
    files = [_write(folder / CSV_NAME, csv_text(spec, rows))]
    png = pareto_png(spec, rows) if spec.plot is not None else None
    if png is not None:
        files.append(_write(folder / PNG_NAME, png))
    best = make_best(spec, folder, best_rows(spec, rows))
    page = sweep_html(spec, rows, counts, best, png)
    files.append(_write(folder / HTML_NAME, page))
    return tuple(rows), counts, best, tuple(files)


def sweep_rows(spec: Any, records: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """One row per design: index, parameter values, status, figures, feasible, rank, hash
    and time (the CSV's columns plus ``time_s``)."""
    rows = []
    for index, (values, record) in enumerate(zip(spec.designs, records, strict=True)):
        built = record["status"] == "built"
        figures = {name: record.get(name) if built else None for name in SUMMARY_FIGURES}
        row = {"design": index, **{p: values[p] for p in spec.parameters}}
        row.update(status=record["status"], key=record.get("key"))
        row.update(message=record.get("message"), **figures)
        row["feasible"] = built and all(c.holds(figures) for c in spec.constraints)
        row.update(rank=None, hash=record["hash"], time_s=record.get("time_s"))
        rows.append(row)
    _rank(spec, rows)
    return rows


def _rank(spec: Any, rows: list[dict[str, Any]]) -> None:
    """Set ``rank`` (1 = best) of the feasible rows by the objective; ties by design index.
    Rows whose objective figure is undetermined (None or NaN) get no rank."""
    goal = spec.objective
    if goal is None:
        return
    sign = -1.0 if goal.maximize else 1.0
    ranked = [r for r in rows if r["feasible"] and _number(r[goal.figure]) is not None]
    ranked.sort(key=lambda r: (sign * _number(r[goal.figure]), r["design"]))
    for place, row in enumerate(ranked, start=1):
        row["rank"] = place


def _number(value: Any) -> float | None:
    """``value`` as a float to compare, None if it is not a finite number."""
    if isinstance(value, numbers.Real):  # bools included: True beats False
        number = float(value)
        return number if math.isfinite(number) else None
    return None


def best_rows(spec: Any, rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """The ``spec.best`` best feasible rows: by rank, or without an objective the first."""
    if spec.objective is not None:
        chosen = sorted((r for r in rows if r["rank"] is not None), key=lambda r: r["rank"])
    else:
        chosen = [r for r in rows if r["feasible"]]
    return chosen[: spec.best]


def pareto_front(points: list[tuple[float, float]], maximize: tuple[bool, bool]) -> list[int]:
    """Indices of the points no other point beats on both axes, in order along x.

    Args:
        points: ``(x, y)`` of each design.
        maximize: for each axis, whether larger is better.
    """
    sx, sy = (-1.0 if m else 1.0 for m in maximize)
    order = sorted(range(len(points)), key=lambda i: (sx * points[i][0], sy * points[i][1], i))
    front, best_y = [], math.inf
    for i in order:  # best x first: a point is on the front if its y beats all before it
        y = sy * points[i][1]
        if y < best_y:
            front.append(i)
            best_y = y
    return front


def pareto_png(spec: Any, rows: list[dict[str, Any]]) -> bytes:
    """The built designs on the two figures of ``spec.plot``, the Pareto front of the
    feasible ones joined in red, the infeasible in grey; PNG of :data:`PNG_SIZE_PX`."""
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    gx, gy = spec.plot
    plotted = [r for r in rows if r["status"] == "built"]
    plotted = [r for r in plotted if None not in (_number(r[gx.figure]), _number(r[gy.figure]))]
    points = [(_number(r[gx.figure]), _number(r[gy.figure])) for r in plotted]
    feasible = [i for i, r in enumerate(plotted) if r["feasible"]]
    front = [feasible[i] for i in pareto_front([points[i] for i in feasible], _ways(spec))]
    fig = Figure(figsize=(PNG_SIZE_PX[0] / _DPI, PNG_SIZE_PX[1] / _DPI), dpi=_DPI)
    ax = fig.add_subplot()
    grey = [p for i, p in enumerate(points) if not plotted[i]["feasible"]]
    if grey:
        ax.scatter(*zip(*grey, strict=True), s=14, color="#bbbbbb", label="infeasible")
    if feasible:
        ax.scatter(*zip(*(points[i] for i in feasible), strict=True), s=14, label="feasible")
    if front:
        line = [points[i] for i in front]
        ax.plot(*zip(*line, strict=True), "o-", color="#d62728", ms=6, label="Pareto front")
    ax.set_xlabel(_axis_label(gx, FIGURE_HELP))
    ax.set_ylabel(_axis_label(gy, FIGURE_HELP))
    ax.set_title(f"{spec.name}: {len(points)} built designs")
    if points:
        ax.legend(loc="best", fontsize="small")
    ax.grid(True, alpha=0.3)
    fig.tight_layout()
    out = io.BytesIO()
    fig.savefig(out, format="png", metadata={"Software": None})  # no version: same bytes
    return out.getvalue()


def _ways(spec: Any) -> tuple[bool, bool]:
    return (spec.plot[0].maximize, spec.plot[1].maximize)


def _axis_label(goal: Any, help_text: dict[str, str]) -> str:
    """``figure: what it is (unit); higher is better``."""
    way = "higher" if goal.maximize else "lower"
    about = f": {help_text[goal.figure]}" if goal.figure in help_text else ""
    return textwrap.fill(f"{goal.figure}{about}; {way} is better", 60)  # fits the plot


def make_best(spec: Any, folder: Path, chosen: list[dict[str, Any]]):
    """``fabgen.make`` of each chosen design into ``best/design_NNNN/``; folders of designs
    no longer among the best are removed afterwards.

    Returns:
        ``(design index, folder or None, why it was not made or None)`` per design.
    """
    import fabgen

    best_dir = folder / BEST_DIR
    digits = max(4, len(str(len(spec.designs) - 1)))
    made = []
    for row in chosen:
        target = best_dir / f"design_{row['design']:0{digits}d}"
        try:
            fabgen.make(spec.configs[row["design"]], target)
            made.append((row["design"], target, None))
        except FabgenError as err:  # built by evaluate, refused by a file format
            made.append((row["design"], None, f"refused by make: {err.key}: {err.message}"))
        except OSError as err:
            made.append((row["design"], None, f"cannot write {target}: {err.strerror or err}"))
    keep = {t.name for _, t, _ in made if t is not None}
    if best_dir.is_dir():
        for old in best_dir.glob("design_*"):
            if old.is_dir() and old.name not in keep:
                shutil.rmtree(old)  # an earlier run's best, no longer among the best
    return tuple(made)


def summary_text(spec: Any, result: Any) -> str:
    """What ``fabgen sweep`` prints at the end: folder, counts, files, the best designs."""
    c = result.counts
    total = len(result.rows)
    lines = [f"fabgen sweep: {spec.name} -> {result.output_dir}"]
    again = f" ({result.already} done by an earlier run)" if result.already else ""
    lines.append(
        f"  {total} designs{again}: {c['built']} built, {c['refused']} refused, "
        f"{c['failed']} failed; {sum(bool(r['feasible']) for r in result.rows)} feasible"
    )
    lines += [f"  wrote {p.name}" for p in result.files]
    goal = spec.objective
    for index, folder, why in result.best:
        values = ", ".join(f"{p} = {spec.designs[index][p]!r}" for p in spec.parameters)
        score = "" if goal is None else f", {goal.figure} {cell(result.rows[index][goal.figure])}"
        where = f" -> {folder}" if folder is not None else f": not made: {why}"
        lines.append(f"  best: design {index} ({values}{score}){where}")
    if not result.best and spec.best:
        lines.append("  no feasible design")
    return "\n".join(lines)
