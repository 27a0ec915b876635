"""Texts printed from templates in one pass (fabgen.export.templated)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from fabgen.export.templated import format_pieces, slots


def test_pieces_print_as_each_would_on_its_own_in_text_order() -> None:
    rng = np.random.default_rng(3)
    kind = rng.integers(0, 3, 50)
    templates = ['{"a":%d,"x":%r},', '{"name":%s},', "]"]
    ints_floats = np.column_stack([np.arange(50), rng.normal(size=50).astype("<f4")])
    names = np.array([json.dumps(f"p{i}") for i in range(50)], dtype=object)[:, None]
    values = [ints_floats[kind == 0], names[kind == 1], None]
    parts = format_pieces(templates, kind, values, chunk=7)
    expected, seen = [], [0, 0, 0]
    for k in kind.tolist():
        row = seen[k]
        seen[k] += 1
        if k == 0:
            a, x = ints_floats[kind == 0][row].tolist()
            expected.append(f'{{"a":{int(a)},"x":{json.dumps(x)}}},')
        elif k == 1:
            expected.append(f'{{"name":{names[kind == 1][row, 0]}}},')
        else:
            expected.append("]")
    assert "".join(parts) == "".join(expected)
    assert len(parts) == -(-50 // 7)  # one string per chunk of pieces


def test_no_pieces_no_text_and_no_literal_percent() -> None:
    assert format_pieces(["%d,"], np.zeros(0, dtype=int), [np.zeros((0, 1))]) == []
    with pytest.raises(ValueError):
        slots("100%% %d")
