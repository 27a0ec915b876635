"""Sorted distinct values of an integer array, by a sort.

numpy 2.4's ``np.unique`` of a plain integer array (no ``return_*``, no ``axis``) hashes it
first: 10 to 80 times slower than sorting here (40,000 ids: 2.6 ms against 0.2 ms;
400,000: 93 ms against 6 ms). The result is the same array.
"""

from __future__ import annotations

import numpy as np

__all__ = ["sorted_unique"]


def sorted_unique(values: np.ndarray) -> np.ndarray:
    """``np.unique(values)`` of integers: ``(k,)`` the distinct values ascending, flattened."""
    x = np.sort(np.asarray(values).ravel())
    keep = np.empty(len(x), dtype=bool)
    keep[:1] = True
    np.not_equal(x[1:], x[:-1], out=keep[1:])
    return x[keep]
