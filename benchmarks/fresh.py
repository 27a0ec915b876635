"""Whole fabgen commands in a fresh interpreter: wall time, CPU time and peak memory.

The stage table of ``benchmarks/run.py`` times each stage inside one process that has
imported everything first (build123d and OCP included, for STEP and the baseline), so its
max RSS is the harness's, not a user's. Here ``fabgen check`` and ``fabgen make`` run as a
user runs them: a new Python process per run, imports included, and the process reports its
own peak RSS as it exits: ``VmHWM`` of ``/proc/self/status``, the high-water mark of its own
memory map. Not ``ru_maxrss``: Linux keeps that across ``execve``, so a child forked from
this (large) process would report the parent's size, and ``RUSAGE_CHILDREN`` is the
largest child so far, not this run's.
"""

from __future__ import annotations

import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

__all__ = ["check_lines", "make_lines", "time_check", "time_make_process"]

ROOT = Path(__file__).resolve().parent.parent
#: Runs the CLI, then prints this process's peak RSS (kB) on stderr's last line.
_CODE = (
    "import re, sys\n"
    "from fabgen.cli import main\n"
    "status = main(sys.argv[1:])\n"
    "with open('/proc/self/status') as f:\n"
    "    peak = re.search(r'VmHWM:\\s*(\\d+) kB', f.read())\n"
    "if peak:\n"
    "    print('FABGEN-MAXRSS', peak.group(1), file=sys.stderr)\n"
    "sys.exit(status)\n"
)


def _run_cli(args: list[str]) -> dict[str, Any]:
    """One fresh process of ``fabgen ARGS``: wall s, CPU s, max RSS bytes, exit status."""
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    used = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    proc = subprocess.run(
        [sys.executable, "-c", _CODE, *args], capture_output=True, text=True, env=env
    )
    wall = time.perf_counter() - start
    now = resource.getrusage(resource.RUSAGE_CHILDREN)
    lines = [x for x in proc.stderr.splitlines() if x.startswith("FABGEN-MAXRSS ")]
    return {
        "wall_s": wall,
        "cpu_s": now.ru_utime + now.ru_stime - used.ru_utime - used.ru_stime,
        "max_rss": int(lines[-1].split()[1]) * 1024 if lines else None,
        "status": proc.returncode,
    }


def _medians(panels: int, runs: list[dict[str, Any]]) -> dict[str, Any]:
    rss = [r["max_rss"] for r in runs if r["max_rss"] is not None]
    return {
        "panels": panels,
        "wall_s": statistics.median(r["wall_s"] for r in runs),
        "all_s": [r["wall_s"] for r in runs],
        "cpu_s": statistics.median(r["cpu_s"] for r in runs),
        "max_rss": max(rss) if rss else None,
        "status": next((r["status"] for r in runs if r["status"]), 0),
    }


def time_check(configs: dict[int, str], runs: int = 3) -> list[dict[str, Any]]:
    """``fabgen check`` of each config (imports, config, pattern, designed state, thick
    panels, laser layout and cut contours, every format), ``runs`` times one at a time.

    Args:
        configs: panels -> the YAML text of the benchmark design of that size.
        runs: runs per size; the medians are kept (the CPU time, user + system, tells a
            shared machine's load apart).
    """
    out = []
    with tempfile.TemporaryDirectory(prefix="fabgen-check-") as tmp:
        for panels, text in configs.items():
            config = Path(tmp) / f"bench_{panels}.yaml"
            config.write_text(text, encoding="utf-8")
            args = ["check", str(config), "-o", str(Path(tmp) / "o")]
            out.append(_medians(panels, [_run_cli(args) for _ in range(runs)]))
    return out


def time_make_process(configs: dict[int, tuple[str, list[str]]]) -> list[dict[str, Any]]:
    """One ``fabgen make --quiet --formats ...`` per config, each in a fresh process.

    Args:
        configs: panels -> (the YAML text, the formats to write).
    """
    out = []
    with tempfile.TemporaryDirectory(prefix="fabgen-make-") as tmp:
        for panels, (text, formats) in configs.items():
            config = Path(tmp) / f"bench_{panels}.yaml"
            config.write_text(text, encoding="utf-8")
            args = ["make", str(config), "-o", str(Path(tmp) / f"o{panels}"), "--quiet"]
            row = _medians(panels, [_run_cli([*args, "--formats", ",".join(formats)])])
            row["formats"] = formats
            out.append(row)
    return out


def check_lines(rows: list[dict[str, Any]]) -> list[str]:
    """One line per size: the ``fabgen check`` wall time."""
    lines = []
    for r in rows:
        each = ", ".join(f"{x:.2f}" for x in r["all_s"])
        lines.append(
            f"- `fabgen check` ({r['panels']} panels, whole command in a fresh process, median "
            f"of {len(r['all_s'])}): {r['wall_s']:.2f} s wall, {r['cpu_s']:.2f} s CPU (runs "
            f"{each}; exit status {r['status']}; load {os.getloadavg()[0]:.1f})"
        )
    return lines


def make_lines(rows: list[dict[str, Any]]) -> list[str]:
    """One line per size: the whole ``fabgen make`` command, time and max RSS."""
    lines = []
    for r in rows:
        rss = f"{r['max_rss'] / 2**20:.0f} MB" if r["max_rss"] else "-"
        lines.append(
            f"- `fabgen make` ({r['panels']} panels, {len(r['formats'])} formats: "
            f"{', '.join(r['formats'])}; whole command in a fresh process, imports included): "
            f"{r['wall_s']:.2f} s wall, {r['cpu_s']:.2f} s CPU, max RSS {rss} (exit status "
            f"{r['status']}; load {os.getloadavg()[0]:.1f})"
        )
    return lines
