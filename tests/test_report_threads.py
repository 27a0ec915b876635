"""``report.html`` with its states packed beside the carried curve: the bytes of one thread."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from fabgen.cli import main
from fabgen.export import viewer_data
from fabgen.fabrication.threads import using_threads

ROOT = Path(__file__).resolve().parents[1]


def test_threads_write_the_page_of_one(tmp_path, monkeypatch):
    monkeypatch.setattr(viewer_data, "_PACK_AHEAD_VALUES", 0)  # a small pattern in threads
    calls = []
    run_parts = viewer_data.run_parts
    monkeypatch.setattr(
        viewer_data, "run_parts", lambda work, parts: calls.append(1) or run_parts(work, parts)
    )
    cfg = ROOT / "configs" / "helix_strip.yaml"
    pages = {}
    for n in (1, 2, 3):
        out = tmp_path / f"t{n}"
        with using_threads(n):
            assert (
                main(["make", str(cfg), "-o", str(out), "-q", "--formats", "fold,json,html"]) == 0
            )
        pages[n] = (out / "report.html").read_bytes()
    assert len(calls) == 4  # twice in two and in three threads, never in one
    assert b'"curve":{"data":"' in pages[1]  # the carried curve is in the page
    assert pages[2] == pages[1] and pages[3] == pages[1]


def test_a_block_packed_ahead_is_the_block_packed_on_writing():
    values = np.random.default_rng(2).uniform(-300, 300, (7, 30))
    later = "".join(viewer_data.Packed(values, mm=True).pieces())
    ahead = viewer_data.Packed(values, mm=True).pack()
    assert "".join(ahead.pieces()) == later and "".join(ahead.pieces()) == later  # twice


def test_a_block_refused_ahead_is_refused_when_written():
    values = np.array([1.0, np.inf])
    block = viewer_data.Packed(values, mm=True)
    block.try_pack()  # no error here: where the page is written, as without threads
    with pytest.raises(ValueError, match="not JSON compliant"):
        "".join(block.pieces())
