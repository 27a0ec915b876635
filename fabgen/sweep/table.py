"""The sweep's table: the columns of ``sweep.csv`` and how each cell is written.

Shared by the CSV and by ``sweep.html``, which shows the same cells.
"""

from __future__ import annotations

import csv
import io
import json
import numbers
from typing import Any

from fabgen.figures import SUMMARY_FIGURES

__all__ = ["BEST_DIR", "CSV_NAME", "HTML_NAME", "PNG_NAME", "cell", "csv_columns", "csv_text"]

CSV_NAME, HTML_NAME, PNG_NAME, BEST_DIR = "sweep.csv", "sweep.html", "sweep_pareto.png", "best"


def csv_columns(spec: Any) -> list[str]:
    """The header of ``sweep.csv``."""
    return [
        "design",
        *spec.parameters,
        "status",
        "key",
        "message",
        *SUMMARY_FIGURES,
        "feasible",
        "rank",
        "hash",
    ]


def cell(value: Any) -> str:
    """A value as the CSV writes it: None empty, bools true/false, floats as repr."""
    if value is None:
        return ""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, numbers.Integral):
        return str(int(value))
    if isinstance(value, numbers.Real):
        return repr(float(value))
    if isinstance(value, str):
        return value
    return json.dumps(value, sort_keys=True)


def csv_text(spec: Any, rows: list[dict[str, Any]]) -> str:
    """``sweep.csv``: a header and one row per design, in design order."""
    columns = csv_columns(spec)
    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow(columns)
    for row in rows:
        writer.writerow([cell(row[c]) for c in columns])
    return out.getvalue()
