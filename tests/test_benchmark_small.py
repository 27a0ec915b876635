"""``benchmarks/run.py --quick`` keeps working: ~100 panels, one run, ratios on 2 states.

No timing is asserted (the machine may be busy); only that every stage runs, the table is
printed and each side-by-side ratio is reported.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).parents[1]


def test_quick_benchmark_runs(tmp_path):
    out = tmp_path / "benchmarks.md"
    proc = subprocess.run(
        [sys.executable, str(ROOT / "benchmarks" / "run.py"), "--quick", "--out", str(out)],
        capture_output=True,
        text=True,
        timeout=900,
        cwd=tmp_path,
    )
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    text = proc.stdout
    assert "| stage | 100 panels (s) |" in text
    for stage in ("config", "geometry", "kinematics", "checks", "interference", "step", "stl"):
        assert f"| {stage} | " in text
    for ratio in ("interference", "STL", "STEP", "kinematics"):
        assert f"- ratio {ratio} (100 panels" in text, ratio
    assert "agree to 1e-8 mm" in text
    written = out.read_text(encoding="utf-8")
    assert "| stage | 100 panels (s) |" in written
    assert "machine:" in written
