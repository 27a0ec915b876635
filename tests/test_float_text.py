"""float_text: the same strings as repr and as f"{x:.4f}" trimmed, on awkward values."""

from __future__ import annotations

import numpy as np
import pytest

from fabgen.export.float_text import fixed_texts, repr_texts


def _trimmed(x: float, d: int) -> str:
    s = f"{x:.{d}f}".rstrip("0").rstrip(".")
    return "0" if s in ("-0", "") else s


def _awkward() -> np.ndarray:
    rng = np.random.default_rng(7)
    special = [0.0, -0.0, 1e-4, -1e-4, 9.99e-5, 5e-5, -5e-5, 1.5e-4, 1e-7, 2e-300, 1e15,
               9.999999999999998e15, 1e16, -1e16, 1e22, np.nan, np.inf, -np.inf, 10.0, 100.0,
               -10.0, 1.05, 1.005, 0.5, 0.03125, 0.00625, 1000.00004999, 123456.78905]  # fmt: skip
    return np.concatenate(
        [
            special,
            rng.uniform(-1500, 1500, 2000),
            rng.uniform(-1, 1, 2000) * 10.0 ** rng.integers(-9, 18, 2000),
            # exact halves of the last decimal and their neighbours
            np.round(rng.uniform(-100, 100, 2000) * 1e4) / 1e4 + 5e-5 * rng.choice([-1, 1], 2000),
            rng.integers(-(2**20), 2**20, 2000) / 2.0 ** rng.integers(0, 30, 2000),
        ]
    )


def test_repr_texts_are_repr():
    v = _awkward()
    assert repr_texts(v) == [repr(x) for x in v.tolist()]
    assert repr_texts(np.zeros((0, 2))) == []
    assert repr_texts(np.array([[1.5, -2.0], [3e-5, 7.0]])) == ["1.5", "-2.0", "3e-05", "7.0"]


@pytest.mark.parametrize("decimals", [1, 2, 4, 6])
def test_fixed_texts_are_fixed_and_trimmed(decimals):
    v = _awkward()
    v = v[np.isfinite(v) | (decimals == 4)]  # inf and nan too, once
    assert fixed_texts(v, decimals) == [_trimmed(x, decimals) for x in v.tolist()]
    assert fixed_texts(np.array([]), decimals) == []


def test_values_outside_unlike_repr_are_written_as_repr_by_the_encoder():
    """The premise of every fast repr-exact writer: where the mask is false, pydantic-core
    writes exactly ``repr``; the mask catches what it writes otherwise (1e-05, NaN)."""
    from pydantic_core import to_json

    from fabgen.export.float_text import unlike_repr

    values = _awkward()
    plain = values[~unlike_repr(values)]
    assert plain.size > 7000  # most of the 8,000 values
    assert to_json(plain.tolist()).decode()[1:-1].split(",") == [repr(x) for x in plain.tolist()]
    assert unlike_repr(np.array([1e-5, -5e-5, np.nan, np.inf, 2e-300])).all()
    assert not unlike_repr(np.array([0.0, -0.0, 1e-4, 123.5, -9.99e15])).any()
