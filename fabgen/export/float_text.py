"""Many floats as text, fast: Python's ``repr`` of each, and ``f"{x:.{d}f}"`` trimmed.

Formatting is most of the time of a large text file (a DXF sheet holds some 10^5
coordinates). :func:`repr_texts` gives the shortest round-trip digits of ``repr`` from
pydantic-core's Rust encoder (ten times faster; the few values it writes in another
form are written by ``repr``); :func:`fixed_texts` rounds in numpy and writes the rounded
values the same way.
"""

from __future__ import annotations

import numpy as np
from pydantic_core import to_json

__all__ = ["fixed_texts", "repr_texts", "unlike_repr"]


def unlike_repr(values: np.ndarray) -> np.ndarray:
    """Where pydantic-core's encoder may not write ``repr``'s text: ``bool``, ``values``' shape.

    Its digits are ``repr``'s shortest round trip, but it writes ``1e-05`` as ``0.00001``
    (Python turns to exponents below 1e-4), NaN as ``NaN``; from ``1e16`` on (Python's
    exponent form) it is not relied on either. Every fast writer of ``repr``-exact text
    prints these few values by ``repr``.
    """
    mag = np.abs(values)
    with np.errstate(invalid="ignore"):
        return ~np.isfinite(values) | ((mag != 0) & (mag < 1e-4)) | (mag >= 1e16)


def repr_texts(values: np.ndarray) -> list[str]:
    """``[repr(float(x)) for x in values]``, the same strings.

    Args:
        values: ``(k,) float``.
    """
    values = np.asarray(values, dtype=float).ravel()
    if values.size == 0:
        return []
    listed = values.tolist()
    odd = unlike_repr(values)
    if odd.all():
        return [repr(x) for x in listed]
    clean = np.where(odd, 0.0, values).tolist() if odd.any() else listed
    out = to_json(clean).decode("ascii")[1:-1].split(",")
    for i in np.flatnonzero(odd).tolist():
        out[i] = repr(listed[i])
    return out


def _fixed(x: float, decimals: int) -> str:
    s = f"{x:.{decimals}f}".rstrip("0").rstrip(".")
    return "0" if s in ("-0", "") else s


def fixed_texts(values: np.ndarray, decimals: int) -> list[str]:
    """``f"{x:.{decimals}f}"`` of every value with trailing zeros (and a bare point) cut,
    ``"-0"`` written ``"0"``: the same strings.

    Each value is rounded to an integer count of ``10**-decimals`` in numpy (as ``f"..."``
    rounds: the exact binary value to the nearest; a product too close to a half, where the
    float product's round-off could decide, is left to ``f"..."``); the quotient's shortest
    round-trip text (:func:`repr_texts`) is then that decimal, trimmed.

    Args:
        values: ``(k,) float``.
        decimals: 1 to 15.
    """
    values = np.asarray(values, dtype=float).ravel()
    if values.size == 0:
        return []
    scale = 10.0**decimals
    with np.errstate(invalid="ignore", over="ignore"):
        y = values * scale
        below = np.floor(y)
        frac = y - below
        slow = ~(np.abs(y) < 1e15) | (np.abs(frac - 0.5) <= 2 * np.spacing(np.abs(y)))
        # the nearest count, made a float again (+0.0: no negative zero)
        r = np.where(slow, 0.0, (below + (frac > 0.5)) / scale) + 0.0
    tiny = (r != 0) & (np.abs(r) < 1e-4)  # in exponent form (more than 4 decimals)
    if tiny.any():
        slow |= tiny
        r[tiny] = 0.0
    text = to_json(r.tolist()).decode("ascii")[1:-1] + ","
    out = text.replace(".0,", ",")[:-1].split(",")  # whole numbers: repr's ".0" cut
    if slow.any():
        listed = values.tolist()
        for i in np.flatnonzero(slow).tolist():
            out[i] = _fixed(listed[i], decimals)
    return out
