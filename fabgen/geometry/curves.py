"""Space curves sampled into polylines: helix, B-spline, polyline, all by arc length.

Sampling and exact chords: docs/geometry.md §2.
"""

from __future__ import annotations

import numpy as np

from fabgen.geometry.errors import GeometryError

__all__ = [
    "REPEAT_ULPS",
    "bspline_basis",
    "bspline_chords",
    "bspline_evaluate",
    "bspline_parameters",
    "bspline_points",
    "clean_polyline",
    "helix_chords",
    "helix_points",
    "resample_polyline",
]


def helix_points(radius: float, pitch: float, turns: float, samples: int) -> np.ndarray:
    """Points of ``x = r cos t, y = r sin t, z = pitch t / 2 pi`` equally spaced in arc length.

    A helix has constant speed, so equal steps in ``t`` are equal steps in arc length.

    Returns:
        ``(samples + 1, 3) float, mm``.
    """
    t = np.linspace(0.0, 2.0 * np.pi * turns, samples + 1)
    return np.column_stack([radius * np.cos(t), radius * np.sin(t), pitch * t / (2.0 * np.pi)])


def helix_chords(radius: float, pitch: float, turns: float, samples: int) -> np.ndarray:
    """Unit directions of the chords between consecutive :func:`helix_points`, to round-off.

    The difference of two rounded points is off by ``eps`` times their distance from the
    origin, which over a chord hundreds of times shorter than the radius is hundreds of times
    more, and the discrete ribbon amplifies a tangent's error like the inverse square of the
    turn per sample: at 4000 samples a turn, rulings alternating by 5e-3 degrees instead of
    1e-6. The chord of ``t0 .. t1`` is ``2 r sin(dt / 2)`` along ``(-sin tm, cos tm)`` at
    the middle parameter ``tm``, plus ``pitch dt / 2 pi`` up, each part exact to ``eps``.

    Returns:
        ``(samples, 3) float``.
    """
    t = np.linspace(0.0, 2.0 * np.pi * turns, samples + 1)
    dt, mid = np.diff(t), 0.5 * (t[1:] + t[:-1])
    across, rise = 2.0 * radius * np.sin(0.5 * dt), pitch * dt / (2.0 * np.pi)
    chords = np.column_stack([-across * np.sin(mid), across * np.cos(mid), rise])
    return chords / np.linalg.norm(chords, axis=1)[:, None]


def clamped_uniform_knots(n_ctrl: int, degree: int) -> np.ndarray:
    """Clamped knot vector with uniform interior knots on ``[0, 1]``."""
    inner = np.linspace(0.0, 1.0, n_ctrl - degree + 1)
    return np.concatenate([np.zeros(degree), inner, np.ones(degree)])


def bspline_basis(u: np.ndarray, knots: np.ndarray, degree: int) -> np.ndarray:
    """B-spline basis functions (Cox-de Boor), evaluated at many parameters at once.

    Args:
        u: ``(k,) float`` parameters in ``[knots[0], knots[-1]]``.
        knots: ``(m,) float`` non-decreasing knot vector.
        degree: polynomial degree.

    Returns:
        ``(k, m - degree - 1) float``: the basis matrix; rows sum to one.
    """
    u = np.asarray(u, dtype=float)[:, None]
    lo, hi = knots[:-1][None, :], knots[1:][None, :]
    basis = ((lo <= u) & (u < hi)).astype(float)
    # The end parameter belongs to the last non-empty span, not to none.
    last_span = np.nonzero(knots[:-1] < knots[1:])[0][-1]
    basis[u[:, 0] >= knots[-1], :] = 0.0
    basis[u[:, 0] >= knots[-1], last_span] = 1.0
    for d in range(1, degree + 1):
        left_den = knots[d:-1] - knots[: -d - 1]
        right_den = knots[d + 1 :] - knots[1:-d]
        with np.errstate(divide="ignore", invalid="ignore"):
            left = np.where(left_den > 0, (u - knots[: -d - 1]) / left_den, 0.0)
            right = np.where(right_den > 0, (knots[d + 1 :] - u) / right_den, 0.0)
        basis = left * basis[:, :-1] + right * basis[:, 1:]
    return basis


_BLOCK = 4096  # parameters evaluated at once in bspline_points' arc-length table
_GROUP = 4  # blocks whose basis is computed at once


def _sorted_basis(u: np.ndarray, knots: np.ndarray, degree: int) -> np.ndarray:
    """:func:`bspline_basis` of sorted parameters ``(k,)`` in ``[0, 1]`` on a clamped knot
    vector: the same bits in its nonzero entries (its zeros are all ``+0``).

    Cox-de Boor on each knot span's ``degree + 1`` nonzero columns only, one column at a
    time with the span's knots as scalars: the same products and sums (less the products
    with a zero, whose ``+0`` leaves a sum unchanged, every term being ``>= 0``), a tenth of
    the work of every column over a ``(k, columns)`` array.
    """
    basis = np.zeros((len(u), len(knots) - degree - 1))
    last_span = int(np.nonzero(knots[:-1] < knots[1:])[0][-1])
    span = np.minimum(np.searchsorted(knots, u, side="right") - 1, last_span)
    edges = np.flatnonzero(np.diff(span)) + 1
    for a, b in zip(np.r_[0, edges], np.r_[edges, len(u)], strict=True):
        j, uu = int(span[a]), u[a:b]
        # the numerators u - knots[i] and knots[i] - u, each shared by several degrees
        above = {i: uu - knots[i] for i in range(j - degree + 1, j + 1)}
        below = {i: knots[i] - uu for i in range(j + 1, j + degree + 1)}
        win = [np.ones(b - a)]  # degree 0: column j
        for d in range(1, degree + 1):
            new = []
            for k, i in enumerate(range(j - d, j + 1)):  # column i from columns i, i + 1
                terms = []
                if k > 0:
                    den = knots[i + d] - knots[i]
                    terms.append((above[i] / den if den > 0 else 0.0) * win[k - 1])
                if k < d:
                    den = knots[i + d + 1] - knots[i + 1]
                    terms.append((below[i + d + 1] / den if den > 0 else 0.0) * win[k])
                new.append(terms[0] + terms[1] if len(terms) == 2 else terms[0])
            win = new
        for k, column in enumerate(win):
            basis[a:b, j - degree + k] = column
    return basis


def bspline_parameters(control_points: np.ndarray, degree: int, samples: int) -> np.ndarray:
    """Parameters ``(samples + 1,)`` of points equally spaced in arc length on a clamped
    uniform B-spline, from a dense arc-length table (their spacing carries its error)."""
    ctrl = np.asarray(control_points, dtype=float)
    knots = clamped_uniform_knots(len(ctrl), degree)
    dense_u = np.linspace(0.0, 1.0, max(64 * samples, 4096) + 1)
    # the basis (bspline_basis' values) of a group of blocks at once, then each block of
    # parameters times the points as before: the same product, so the same bits, without
    # (64 x samples, control points) temporaries (1 GB each at 160,000 samples)
    dense = np.empty((len(dense_u), 3))
    for g in range(0, len(dense_u), _GROUP * _BLOCK):
        basis = _sorted_basis(dense_u[g : g + _GROUP * _BLOCK], knots, degree)
        for i in range(0, len(basis), _BLOCK):
            dense[g + i : g + i + _BLOCK] = basis[i : i + _BLOCK] @ ctrl
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(dense, axis=0), axis=1))])
    if s[-1] <= 0.0:
        raise GeometryError("curve.control_points", "the B-spline has zero length")
    return np.interp(np.linspace(0.0, s[-1], samples + 1), s, dense_u)


def bspline_evaluate(control_points: np.ndarray, degree: int, u: np.ndarray) -> np.ndarray:
    """Points ``(k, 3)`` of a clamped uniform B-spline at parameters ``(k,)`` in ``[0, 1]``."""
    ctrl = np.asarray(control_points, dtype=float)
    return bspline_basis(u, clamped_uniform_knots(len(ctrl), degree), degree) @ ctrl


def bspline_points(control_points: np.ndarray, degree: int, samples: int) -> np.ndarray:
    """Points on a clamped uniform B-spline, equally spaced in arc length.

    The points are evaluated on the spline itself (not interpolated), so they lie on it
    exactly; only their spacing carries the error of the dense arc-length table.

    Returns:
        ``(samples + 1, 3) float, mm``.
    """
    u = bspline_parameters(control_points, degree, samples)
    return bspline_evaluate(control_points, degree, u)


def bspline_chords(control_points: np.ndarray, degree: int, u: np.ndarray) -> np.ndarray:
    """Unit directions of the chords between the B-spline's points at parameters ``u``, to
    round-off.

    As for :func:`helix_chords`, the difference of two rounded points is off by ``eps`` times
    their distance from the origin, not the chord. Each chord is instead the integral of the
    derivative spline (degree ``d - 1``) over its parameters, by Gauss-Legendre quadrature
    on every knot span it crosses: exact for a polynomial, and with nothing to cancel.

    Args:
        u: ``(k,)`` increasing parameters (:func:`bspline_parameters`).

    Returns:
        ``(k - 1, 3) float``.
    """
    ctrl = np.asarray(control_points, dtype=float)
    knots = clamped_uniform_knots(len(ctrl), degree)
    inner = knots[(knots > u[0]) & (knots < u[-1])]
    cuts = np.union1d(u, inner)  # every piece lies in one knot span
    first = np.searchsorted(cuts, u[:-1])  # the piece each chord starts with
    n = len(ctrl)
    steps = (knots[degree + 1 : n + degree] - knots[1:n])[:, None]
    with np.errstate(divide="ignore", invalid="ignore"):
        slopes = np.where(steps > 0, degree * np.diff(ctrl, axis=0) / steps, 0.0)
    nodes, weights = np.polynomial.legendre.leggauss(max(degree, 1))
    half, mid = 0.5 * np.diff(cuts), 0.5 * (cuts[1:] + cuts[:-1])
    at = (mid[:, None] + half[:, None] * nodes[None, :]).ravel()
    speed = bspline_basis(at, knots[1:-1], degree - 1) @ slopes
    pieces = half[:, None] * np.einsum("j,pjk->pk", weights, speed.reshape(len(mid), -1, 3))
    chords = np.add.reduceat(pieces, first, axis=0)
    return chords / np.linalg.norm(chords, axis=1)[:, None]


def resample_polyline(points: np.ndarray, samples: int) -> np.ndarray:
    """``samples + 1`` points equally spaced in arc length along a polyline (ends kept)."""
    pts = np.asarray(points, dtype=float)
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))])
    if s[-1] <= 0.0:
        raise GeometryError("curve", "the curve has zero length")
    target = np.linspace(0.0, s[-1], samples + 1)
    return np.column_stack([np.interp(target, s, pts[:, k]) for k in range(3)])


#: Points closer than this many units in the last place of their largest coordinate repeat
#: one another: the sampled curve put them at one point and round-off moved them apart (a
#: circle sampled at whole turns).
REPEAT_ULPS = 64


def clean_polyline(points: np.ndarray, key: str = "curve") -> tuple[np.ndarray, list[str]]:
    """Drop repeated consecutive points (within 1e-9 of the curve's size, or within
    :data:`REPEAT_ULPS` of round-off of its coordinates) and refuse polylines no strip can be
    built on.

    Args:
        points: ``(k, 3) float, mm``.
        key: config key named in messages.

    Returns:
        The cleaned ``(k', 3)`` points and the warnings to report.

    Raises:
        GeometryError: fewer than 3 distinct points, or a vertex where the curve turns back.
    """
    pts = np.asarray(points, dtype=float)
    warnings: list[str] = []
    if len(pts) < 2:
        raise GeometryError(key, f"needs at least 3 points, found {len(pts)}")
    size = float(np.ptp(pts, axis=0).max())
    seg = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    roundoff = REPEAT_ULPS * np.finfo(float).eps * float(np.abs(pts).max(initial=0.0))
    repeated = np.nonzero(seg <= max(1e-9 * size, roundoff))[0] + 1
    if len(repeated):
        pts = np.delete(pts, repeated, axis=0)
        shown = ", ".join(str(i) for i in repeated[:10]) + (" ..." if len(repeated) > 10 else "")
        warnings.append(f"{key}: dropped {len(repeated)} repeated point(s) at index {shown}")
    if len(pts) < 3:
        them = "it" if len(pts) == 1 else "them"
        others = f" (the other {len(repeated)} coincide with {them})" if len(repeated) else ""
        advice = (
            "change the samples or the turns (samples at whole turns of a circle coincide)"
            if key == "curve.samples"
            else "give more points"
        )
        raise GeometryError(
            key, f"needs at least 3 distinct points, found {len(pts)}{others}: {advice}"
        )
    t = np.diff(pts, axis=0)
    t /= np.linalg.norm(t, axis=1)[:, None]
    cos_turn = np.einsum("ij,ij->i", t[:-1], t[1:])
    back = np.nonzero(cos_turn < -1.0 + 1e-9)[0]
    if len(back):
        raise GeometryError(
            key,
            f"the curve turns back on itself at vertex {back[0] + 1} (a 180 degree turn); "
            "no strip can follow it there",
            vertex=int(back[0] + 1),
            span=(int(back[0] + 1), int(back[-1] + 1)),
        )
    return pts, warnings
