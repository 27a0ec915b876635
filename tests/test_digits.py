"""Decimal text of many numbers at once (fabgen.export.digits) against Python's own."""

from __future__ import annotations

import numpy as np

from fabgen.export import digits


def test_fixed6_prints_the_rounded_values_as_percent_f() -> None:
    rng = np.random.default_rng(11)
    edge = [0.0, -0.0, 1e-7, -1e-7, 4e-7, -4e-7, 5e-7, -5e-7, -6e-7, 999.9999995, -1e6, 12345.5]
    v = np.concatenate([rng.uniform(-900, 900, 5000), rng.uniform(-1, 1, 500), edge])
    micro = np.rint(v * 1e6).astype(np.int64)  # np.round(v, 6)'s own steps
    text, length = digits.packed(digits.fixed6(micro))
    expect = ["%.6f" % x for x in (np.round(v, 6) + 0.0).tolist()]  # noqa: UP031
    assert text.decode() == "".join(expect)
    assert length.tolist() == [len(e) for e in expect]


def test_integers_and_rows_print_as_python_does() -> None:
    a = np.array([0, 7, -1, 10, -10, 123456789, -5])
    fields = digits.rows(b"<", digits.integers(a), b"|", digits.integers(a[::-1]), b">\n")
    text, _ = digits.packed(fields)
    assert text.decode() == "".join(f"<{x}|{y}>\n" for x, y in zip(a, a[::-1], strict=True))


def test_fixed6_keys_sort_as_the_texts() -> None:
    rng = np.random.default_rng(12)
    micro = rng.integers(-(10**9), 10**9, 400)
    micro[:50] //= 10**6  # short numbers among long ones
    micro[50:60] = [0, -1, 1, 10**6, -(10**6), 999_999, -999_999, 10**7, 12, -12]
    for m in (micro, micro * 10**5):  # wholes up to 1000, and past the table (strings)
        texts = ["%.6f" % (x / 1e6) for x in m.tolist()]  # noqa: UP031
        keys = digits.fixed6_keys(m)
        order = np.argsort(keys, kind="stable")
        assert [texts[i] for i in order] == sorted(texts)
        assert len(np.unique(keys)) == len(set(texts))
    left = digits.left_aligned(digits.naturals(1234))
    assert sorted(map(str, range(1234))) == [
        bytes(r).rstrip(b"\0").decode() for r in left[np.argsort(left.view("S4").ravel())]
    ]


def test_naturals_are_a_table_of_the_decimal_text_of_whole_numbers() -> None:
    for stop in (0, 1, 10, 11, 1000, 12345):
        table = digits.naturals(stop)
        assert table.shape == (stop, len(str(max(stop - 1, 0))))
        text, length = digits.packed(digits.rows(table, b","))
        assert text.decode() == "".join(f"{i}," for i in range(stop))
    picked, _ = digits.packed(digits.rows(digits.naturals(500)[[7, 499, 0, 70]], b" "))
    assert picked == b"7 499 0 70 "


def test_float_rows_print_each_row_as_repr_joined_by_commas() -> None:
    rng = np.random.default_rng(13)
    odd = [0.0, -0.0, 1e-4, 9.999e-5, -1e-5, 5e-324, 1e16, -9999999999999998.0, 1.5e300]
    x = np.concatenate([rng.normal(size=300) * 10.0 ** rng.integers(-8, 8, 300), odd])
    x = np.concatenate([x, rng.normal(size=3).astype("<f4")]).reshape(-1, 3)
    text, _ = digits.packed(digits.rows(digits.float_rows(x), b"\n"))
    assert text.decode().split("\n")[:-1] == [",".join(map(repr, r)) for r in x.tolist()]
    assert digits.float_rows(np.zeros((0, 3))).shape[0] == 0


def test_fixed6_rows_are_the_fields_side_by_side() -> None:
    """The same array as :func:`digits.rows` of the :func:`digits.fixed6` fields, within and
    past the table of wholes, and with no rows."""
    rng = np.random.default_rng(14)
    micro = rng.integers(-(10**9), 10**9, (300, 3))
    micro[:40] //= 10**6
    micro[40:45] = [[0, -1, 1], [10**6, -(10**6), 999_999], [-5, 0, 0], [0, 0, 0], [7, -7, 7]]
    between = [b'<v x="', b'" y="', b'" z="', b'"/>\n']
    for m in (micro, micro * 10**5, micro[:0]):
        fields = [f for c in range(3) for f in (between[c], digits.fixed6(m[:, c]))]
        np.testing.assert_array_equal(
            digits.fixed6_rows(m, between), digits.rows(*fields, between[3])
        )
