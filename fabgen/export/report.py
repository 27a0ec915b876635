"""``report.json``: the figures of a build, for people and for scripts."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

__all__ = ["write_report_json"]


def write_report_json(path: Path, report: dict[str, Any]) -> None:
    """Write the report as indented JSON; NaN or infinity is an error, never written."""
    Path(path).write_text(json.dumps(report, indent=2, allow_nan=False) + "\n", encoding="utf-8")
