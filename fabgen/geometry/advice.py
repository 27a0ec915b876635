"""What would work, for refusals: fold angles screened over every whole degree, then built.

A refusal may only suggest a change that is known to work. Fold angles are screened all at
once (the ruling test of :func:`fabgen.geometry.strip.width_limit`, vectorised over the 179
whole degrees), and the candidates that pass are built by the pattern's own builder, so
widths, slivers, rows that turn back and cell sections are tested as ``make`` tests them.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from fabgen.geometry.errors import GeometryError
from fabgen.geometry.mesh import CreasePattern
from fabgen.geometry.ribbon import RibbonFrames, vertex_mirror

__all__ = [
    "ADVICE_PANEL_BUILDS",
    "DEGREES",
    "Later",
    "FoldScreen",
    "fold_angle_advice",
    "fold_screen",
    "problem_of",
    "round_down",
    "spans",
]

#: The stages after the pattern (kinematics, thick panels, sheets) as the pipeline runs them
#: on a crease pattern: its first refusal, or None. Advice builds run them too, so that a
#: value advised passes the whole pre-flight, not the pattern alone.
Later = Callable[[CreasePattern], GeometryError | None] | None

#: The whole-degree fold angles tried (both ends excluded: flat and folded onto itself).
DEGREES = np.arange(1, 180)
#: Panels built in all, at most, to verify fold angles for one refusal (at least
#: :data:`MIN_BUILDS` builds): every candidate on small designs, a few on large ones.
ADVICE_PANEL_BUILDS = 12_000
MIN_BUILDS = 4
#: Angles screened per batch (bounds the memory of the vectorised screen).
_BATCH = 32
_COPLANAR = 1e-12


@dataclass(frozen=True)
class FoldScreen:
    """The ruling screen of a V at every whole degree.

    Attributes:
        clear: ``(179,) bool``: no ruling runs within ``min_angle`` of a crease edge.
        bad: ``(179, m + 1) bool``: crease vertices with such a ruling, either side.
        width_limit: ``(179,) float, mm``: the widest strip whose panels are convex.
    """

    clear: np.ndarray
    bad: np.ndarray
    width_limit: np.ndarray

    def always_bad(self) -> tuple[int, int] | None:
        """First and last crease vertex whose rulings fail at every angle, if any."""
        at = np.flatnonzero(self.bad.all(axis=0))
        return (int(at[0]), int(at[-1])) if len(at) else None


def _dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.einsum("...i,...i->...", a, b)


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def _half_plane_rulings(T: np.ndarray, d: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``vfold._half_plane_rulings`` over a leading axis of angles: ``d`` ``(a, m, 3)``."""
    n = np.cross(T, d)
    u = np.cross(n[:, :-1], n[:, 1:])
    coplanar = np.linalg.norm(u, axis=-1) < _COPLANAR
    fallback = np.cross(n[:, 1:], T[:-1] + T[1:])
    u = _unit(np.where(coplanar[..., None], fallback, u))
    u = _unit(u - _dot(u, n[:, :-1])[..., None] * n[:, :-1])
    u *= np.sign(_dot(u, d[:, :-1] + d[:, 1:]))[..., None]
    return u, coplanar


def _with_ends(u: np.ndarray) -> np.ndarray:
    return np.concatenate([u[:, :1], u, u[:, -1:]], axis=1)


def _batch(
    points: np.ndarray, frames: RibbonFrames, fold: np.ndarray, side: int, min_sin: float
) -> tuple[np.ndarray, np.ndarray]:
    """Bad vertices ``(a, m + 1)`` and width limits ``(a,)`` at the fold angles ``fold`` (rad),
    as ``width_limit(points, frames, v_rulings(frames, fold, side))`` gives them one by one."""
    theta = (np.pi / 2 - fold / 2)[:, None, None]
    B, N, T = side * frames.B, side * frames.N, frames.T
    d_left = np.cos(theta) * B + np.sin(theta) * N
    d_right = np.cos(theta) * B - np.sin(theta) * N
    left, coplanar = _half_plane_rulings(T, d_left)
    right, _ = _half_plane_rulings(T, d_right)
    turning = ~coplanar & ~frames.straight
    with np.errstate(invalid="ignore", divide="ignore"):
        mirrored = vertex_mirror(T[:-1], T[1:], left)
    right = np.where(turning[..., None], mirrored, right)
    a, b = points[:-1], points[1:]
    edge = b - a
    scale = np.linalg.norm(edge, axis=1)
    bad = np.zeros((len(fold), len(points)), dtype=bool)
    limit = np.full(len(fold), np.inf)
    for u, d in ((_with_ends(left), d_left), (_with_ends(right), d_right)):
        sin_prev = np.linalg.norm(np.cross(u[:, 1:], T), axis=-1)
        sin_next = np.linalg.norm(np.cross(u[:, :-1], T), axis=-1)
        s = np.concatenate(
            [sin_next[:, :1], 0.5 * (sin_prev[:, :-1] + sin_next[:, 1:]), sin_prev[:, -1:]], axis=1
        )
        ends = u * (0.5 / s)[..., None]
        n = _unit(np.cross(edge, d))
        k_b = _dot(np.cross(edge, ends[:, 1:]), n)
        k_a = _dot(np.cross(edge, ends[:, :-1]), n)
        x = _dot(np.cross(ends[:, 1:], ends[:, :-1]), n)
        with np.errstate(divide="ignore", invalid="ignore"):
            t_max = np.where(x < 0, np.minimum(k_b, k_a) / np.where(x < 0, -x, 1.0), np.inf)
        limit = np.minimum(limit, t_max.min(axis=1))
        bad[:, 1:] |= k_b / (scale * np.linalg.norm(ends[:, 1:], axis=-1)) < min_sin
        bad[:, :-1] |= k_a / (scale * np.linalg.norm(ends[:, :-1], axis=-1)) < min_sin
    return bad, limit


def fold_screen(
    points: np.ndarray, frames: RibbonFrames, side: int, min_angle_deg: float
) -> FoldScreen:
    """The ruling screen of the V along ``points`` at every whole degree 1..179.

    Args:
        points: ``(m + 1, 3) float, mm``: the crease polyline of ``frames``.
        min_angle_deg: smallest angle between a ruling and a crease edge beside it.
    """
    min_sin = np.sin(np.radians(min_angle_deg))
    fold = np.radians(DEGREES.astype(float))
    parts = [
        _batch(points, frames, fold[i : i + _BATCH], side, min_sin)
        for i in range(0, len(fold), _BATCH)
    ]
    bad = np.concatenate([p[0] for p in parts])
    limit = np.concatenate([p[1] for p in parts])
    return FoldScreen(clear=~bad.any(axis=1), bad=bad, width_limit=limit)


def spans(degrees: np.ndarray) -> str:
    """Whole degrees as ranges: ``[3, 4, 5, 9] -> "3 to 5 and 9"``."""
    runs = np.split(degrees, np.nonzero(np.diff(degrees) > 1)[0] + 1)
    parts = [f"{r[0]}" if len(r) == 1 else f"{r[0]} to {r[-1]}" for r in runs if len(r)]
    return parts[0] if len(parts) == 1 else ", ".join(parts[:-1]) + " and " + parts[-1]


def problem_of(err: GeometryError) -> str:
    """What a refusal says is wrong, to quote inside another sentence (without its advice:
    builds made to find advice are refused without any)."""
    text = err.message.split("; ")[0]
    return text[0].lower() + text[1:]


def _sample(candidates: np.ndarray, count: int) -> list[int]:
    """``count`` candidates spread evenly, the ends of every range among them."""
    runs = np.split(candidates, np.nonzero(np.diff(candidates) > 1)[0] + 1)
    ends = [int(x) for r in runs for x in (r[0], r[-1])]
    even = candidates[np.unique(np.linspace(0, len(candidates) - 1, count).round().astype(int))]
    return sorted(set(ends) | {int(x) for x in even})


class _Builds:
    """Builds made so far: the angles that work and the refusals of the others."""

    def __init__(self, builds: Callable[[float], GeometryError | None]) -> None:
        self.builds = builds
        self.works: list[int] = []
        self.refused: dict[int, GeometryError] = {}

    def __call__(self, deg: int) -> bool:
        err = self.builds(float(deg))
        if err is None:
            self.works.append(deg)
        else:
            self.refused[deg] = err
        return err is None

    def done(self, deg: int) -> bool:
        return deg in self.refused or deg in self.works


def _nearest_edge(found: _Builds, candidates: np.ndarray, configured: float, budget: int) -> None:
    """Bisect towards the configured angle from the nearest angle that works, over the
    candidates between it and the nearest refused one, while builds are left."""
    near = min(found.works, key=lambda d: (abs(d - configured), -d))
    toward = [d for d in found.refused if (d - near) * (configured - near) > 0]
    if not toward:
        return
    lo, hi = min(toward, key=lambda d: abs(d - near)), near  # refused, works
    while budget > 0:
        between = candidates[(candidates > min(lo, hi)) & (candidates < max(lo, hi))]
        if not len(between):
            return
        mid = int(between[len(between) // 2])
        budget -= 1
        lo, hi = (lo, mid) if found(mid) else (mid, hi)


def fold_angle_advice(
    candidates: np.ndarray,
    configured_deg: float,
    builds: Callable[[float], GeometryError | None],
    n_panels: int,
    what: str,
) -> tuple[str, list[int]]:
    """Which of the candidate fold angles work, each one claimed built.

    Every candidate is built where that is affordable (:data:`ADVICE_PANEL_BUILDS`); else an
    even sample of them and the ends of every range, then a bisection from the nearest angle
    that works towards the configured one.

    Args:
        candidates: whole degrees that pass the screen, ascending.
        configured_deg: the fold angle of the refused design.
        builds: builds the design at a fold angle (degrees); the refusal, or None if it builds.
        n_panels: panels of one build (sets how many builds are affordable).
        what: what the candidates pass, for the message (e.g. "the rulings clear the crease").

    Returns:
        ``"fold angles that work: 30 to 150 degrees (each built)"``, or where not every
        candidate was built, the screened ranges and the angles built, which work and which
        not; and the angles built that work.
    """
    budget = max(MIN_BUILDS, ADVICE_PANEL_BUILDS // max(n_panels, 1))
    found = _Builds(builds)
    if len(candidates) <= budget:
        for deg in candidates:
            found(int(deg))
        return _all_built(found, what), sorted(found.works)
    sample = _sample(candidates, budget // 2)
    for deg in sample:
        found(deg)
    left = budget - len(sample)
    if found.works:
        _nearest_edge(found, candidates, configured_deg, left)
    else:  # nothing sampled works: the rest of the builds on the nearest untried ones
        rest = [int(d) for d in candidates if not found.done(int(d))]
        for deg in sorted(rest, key=lambda d: (abs(d - configured_deg), -d))[:left]:
            found(deg)
    return _some_built(candidates, found, configured_deg, what), sorted(found.works)


def _all_built(found: _Builds, what: str) -> str:
    if found.works:
        return f"fold angles that work: {spans(np.array(sorted(found.works)))} degrees (each built)"
    first = min(found.refused)
    return (
        f"no fold angle works: {what} at {spans(np.array(sorted(found.refused)))} degrees, "
        f"but each of those is refused when built (at {first} degrees "
        f"{problem_of(found.refused[first])})"
    )


#: Built angles listed one by one up to this many; beyond it, how many and their ends.
_LISTED = 6


def _listing(degrees: list[int], verb: str) -> str:
    words = [str(d) for d in sorted(degrees)]
    if len(words) > _LISTED:
        return f"{len(words)} {verb}, from {words[0]} to {words[-1]}"
    return (words[0] if len(words) == 1 else ", ".join(words[:-1]) + " and " + words[-1]) + (
        f" {verb}"
    )


def _some_built(candidates: np.ndarray, found: _Builds, configured: float, what: str) -> str:
    built = len(found.works) + len(found.refused)
    said = f"{what} at {spans(candidates)} degrees; of the {built} of those built, "
    if found.works:
        nearest = min(found.works, key=lambda d: (abs(d - configured), -d))
        said += f"{_listing(found.works, 'work')} (the nearest: {nearest} degrees)"
    else:
        said += "none works"
    if found.refused:
        first = min(found.refused)
        said += (
            f"; {_listing(list(found.refused), 'are refused')} (at {first}: "
            f"{problem_of(found.refused[first])})"
        )
    return said


def round_down(x: float) -> str:
    """A width strictly below ``x``, in three significant figures, for messages."""
    digits = 3 - int(np.floor(np.log10(x))) - 1
    value = np.floor(x * 0.999 * 10**digits) / 10**digits
    return f"{value:.{max(digits, 0)}f}"
