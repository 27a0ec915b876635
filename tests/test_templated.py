"""Texts printed from templates in one pass (fabgen.export.templated)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from fabgen.export import digits
from fabgen.export.templated import ByteRecord, format_pieces, iter_records, slots, text_of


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


def test_byte_records_print_their_fields_between_the_literals() -> None:
    record = ByteRecord([b"#", b"=P(", b",", b",'", b"');\n"], [3, 2, 2, 5])
    rows = record.rows(3)
    numbers = b"  7 12 42100999  1".replace(b" ", b"\0")  # right-aligned, NUL-padded
    # fields 0 (3 wide) and 1, 2 (2 wide: the last two bytes) from one source, read twice
    source = np.frombuffer(numbers, dtype=np.uint8).reshape(3, 6)
    record.put(rows, [0], source, [0])
    record.put(rows, [1, 2], source, [4, 4])
    names = np.array([b"ab", b"", b"cdefg"], dtype="S5").view(np.uint8).reshape(3, 5)
    record.put(rows, [3], names, [0])
    assert bytes(text_of(rows)) == b"#7=P(12,12,'ab');\n#42=P(00,00,'');\n#999=P(1,1,'cdefg');\n"
    assert bytes(text_of(rows[::-1])) == b"#999=P(1,1,'cdefg');\n#42=P(00,00,'');\n" + (
        b"#7=P(12,12,'ab');\n"
    )  # (a view: copied first)
    with pytest.raises(ValueError, match="literals"):
        ByteRecord([b"a"], [1])


def test_records_print_as_percent_formatting_in_text_order() -> None:
    rng = np.random.default_rng(4)
    kind = rng.integers(0, 3, 40)
    templates = ['{"id":%d,"at":[%s]},', '{"name":%s,"n":%d},', "]"]
    n0, n1 = np.count_nonzero(kind == 0), np.count_nonzero(kind == 1)
    ids, counts = rng.integers(-5, 10**6, n0), rng.integers(0, 99, n1)
    xyz = rng.normal(size=(n0, 3))
    names = [json.dumps(f"p{i}") for i in range(n1)]
    name_rows = np.array(names, dtype="S").view(np.uint8).reshape(n1, -1)
    values = [[ids, digits.float_rows(xyz)], [name_rows, counts], []]
    parts = list(iter_records(templates, kind, values, chunk=9))
    expected, seen = [], [0, 0]
    for k in kind.tolist():
        if k == 2:
            expected.append("]")
            continue
        i = seen[k]
        seen[k] += 1
        if k == 0:
            expected.append(templates[0] % (ids[i], ",".join(map(repr, xyz[i].tolist()))))
        else:
            expected.append(templates[1] % (names[i], counts[i]))
    assert b"".join(parts).decode() == "".join(expected)
    assert len(parts) == -(-40 // 9)
    with pytest.raises(ValueError, match="columns"):
        list(iter_records(["%d,%d"], np.zeros(2, dtype=int), [[np.arange(2)]]))
