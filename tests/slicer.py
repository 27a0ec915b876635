"""PrusaSlicer as the tests run it: read an STL as a printer would and slice it.

Skipped where ``prusa-slicer`` is not installed, and a failure instead when the ``CI``
environment variable is set (CI must never skip a reader).
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest


def prusa_slice(stl: Path, extents: np.ndarray, parts: int, tmp: Path) -> None:
    """``stl`` reads as manifold with ``parts`` parts, and slices into G-code with layers.

    Args:
        extents: ``(3,) mm``: the mesh's size, for a bed that holds it.
    """
    exe = shutil.which("prusa-slicer") or shutil.which("prusa-slicer-console")
    if exe is None:
        if os.environ.get("CI"):
            pytest.fail("PrusaSlicer is not installed in CI (apt-get install prusa-slicer)")
        pytest.skip("prusa-slicer not installed")
    env = dict(os.environ, QT_QPA_PLATFORM="offscreen")  # no display needed
    info = subprocess.run(
        [exe, "--info", str(stl)], env=env, capture_output=True, text=True, timeout=300
    )
    assert info.returncode == 0, info.stdout + info.stderr
    assert re.search(r"^manifold = yes", info.stdout, flags=re.M), info.stdout
    found = re.search(r"^number_of_parts =\s*(\d+)$", info.stdout, flags=re.M)
    assert found and int(found.group(1)) == parts, info.stdout
    bed_x, bed_y = (float(np.ceil(s / 10.0) * 10.0 + 20.0) for s in extents[:2])
    gcode = tmp / f"{stl.stem}.gcode"
    result = subprocess.run(
        [
            exe,
            "--export-gcode",
            "--loglevel", "1",
            "--bed-shape", f"0x0,{bed_x:g}x0,{bed_x:g}x{bed_y:g},0x{bed_y:g}",
            "--center", f"{bed_x / 2:g},{bed_y / 2:g}",
            "--output", str(gcode),
            str(stl),
        ],
        env=env, capture_output=True, text=True, timeout=600,
    )  # fmt: skip
    assert result.returncode == 0, result.stdout + result.stderr
    text = gcode.read_text()
    layers = text.count(";LAYER_CHANGE")
    assert layers >= 2, f"{layers} layer changes"
    assert re.search(r"^G1 .*E[\d.]+", text, flags=re.M)
