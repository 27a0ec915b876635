"""report.json's text: byte for byte what ``json.dumps(report, indent=2)`` writes."""

from __future__ import annotations

import json
import math
import random

import pytest

from fabgen.export.report import report_text, write_report_json

_SCALARS = [1, -2, 0, 3.5, 1e-5, -0.0, 1e300, 2**70, "a,b", 'é"[', True, False, None, 0.1]


def _value(rng: random.Random, depth: int = 0):
    r = rng.random()
    if depth > 3 or r < 0.3:
        return rng.choice(_SCALARS)
    if r < 0.5:  # numbers only
        return [rng.choice([1, 2.5, -3, 1e-7, 10**20]) for _ in range(rng.randint(0, 5))]
    if r < 0.65:  # rows of numbers, some empty
        return [
            [rng.choice([1, 2.5, -3]) for _ in range(rng.randint(0, 3))]
            for _ in range(rng.randint(0, 4))
        ]
    if r < 0.8:
        return [_value(rng, depth + 1) for _ in range(rng.randint(0, 4))]
    keys = ["x", "é", 'a"b', "k"]
    return {rng.choice(keys) + str(i): _value(rng, depth + 1) for i in range(rng.randint(0, 4))}


@pytest.mark.parametrize("seed", range(5))
def test_the_text_is_json_dumps_indented(seed):
    rng = random.Random(seed)
    for _ in range(400):
        report = {"r": _value(rng), "pairs": [[k, k + 1, 2 * k] for k in range(rng.randint(0, 9))]}
        assert report_text(report) == json.dumps(report, indent=2) + "\n"


def test_unusual_keys_and_tuples_as_json_writes_them():
    report = {1: [1, 2], "t": (1, 2), "rows": [[1, [2]], [3, 4]]}
    assert report_text(report) == json.dumps(report, indent=2) + "\n"


@pytest.mark.parametrize("bad", [{"x": math.nan}, {"x": [1.0, math.inf]}, {"x": [[1, math.nan]]}])
def test_nan_and_infinity_are_refused(bad, tmp_path):
    with pytest.raises(ValueError):
        write_report_json(tmp_path / "report.json", bad)


def test_the_file_is_the_text_and_nothing_is_left_of_a_refused_one(tmp_path):
    """Streamed in pieces (lists longer than a piece, rows after other values, keys that
    only ``json`` writes), the file is :func:`report_text`; a NaN leaves no file behind."""
    pairs = [[k % 7, k, 2 * k] for k in range(20000)]
    cases = [
        {"a": 1, "pairs": pairs, "flat": list(range(30000)), "mixed": [*pairs[:9000], "x"]},
        {"pairs": pairs, 1: [1, 2]},  # an int key, found after the pairs were written
    ]
    for report in cases:
        path = tmp_path / "report.json"
        write_report_json(path, report)
        assert path.read_text(encoding="utf-8") == report_text(report)
        assert report_text(report) == json.dumps(report, indent=2) + "\n"
    with pytest.raises(ValueError):
        write_report_json(path, {"pairs": pairs, "x": [1.0, math.nan]})
    assert not path.exists()
