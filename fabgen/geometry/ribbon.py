"""Discrete ribbon frames of a polyline (Tachi 2011 §3.1), seeded so that rulings do not alternate.

The recursion of eq. 6 carries any error of the initial frame along the whole strip as rulings
that alternate with period 2 (docs/geometry.md §3.2). We seed at an interior edge with a central
difference, propagate both ways, and then choose the rotation of the seed frame about its
tangent that minimises the alternation of the ruling angles.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = [
    "RibbonFrames",
    "edge_tangents",
    "ribbon_frames",
    "ribbon_rulings",
    "ruling_alternation",
    "vertex_mirror",
]

_STRAIGHT = 1e-12  # |T_{i+1} - T_i| below this: a straight vertex, the frame is carried across
_SCAN = 180  # seed rotations tried at once before refining
_SMOOTH_SWING = np.radians(1.0)  # rms change of the ruling angle per vertex that counts as smooth


@dataclass(frozen=True)
class RibbonFrames:
    """Frame of every polyline edge.

    Attributes:
        T: ``(m, 3) float``: unit edge directions.
        N: ``(m, 3) float``: unit normals of the ribbon quads.
        B: ``(m, 3) float``: ``T x N``.
        seed_edge: the edge the frame was seeded at.
        straight: ``(m - 1,) bool``: interior vertices where the polyline does not turn.
    """

    T: np.ndarray
    N: np.ndarray
    B: np.ndarray
    seed_edge: int
    straight: np.ndarray


def edge_tangents(points: np.ndarray) -> np.ndarray:
    """Unit directions ``(m, 3)`` of the ``m`` edges of a ``(m + 1, 3)`` polyline."""
    d = np.diff(points, axis=0)
    return d / np.linalg.norm(d, axis=1)[:, None]


def _unit(v: np.ndarray) -> np.ndarray:
    # np.linalg.norm's own sum and root (the same bits), without its checks: called per step
    return v / np.sqrt(np.add.reduce(v * v, axis=-1, keepdims=True))


def _dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.sum(a * b, axis=-1, keepdims=True)


def vertex_mirror(t_from: np.ndarray, t_to: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Reflect ``v`` in the plane that swaps the unit tangents ``t_from`` and ``t_to``.

    All arguments broadcast (``(..., 3)``); the tangents must turn (not be parallel). The
    mirror is composed as the reflection in the osculating-normal plane ``span(t_from, a)``
    followed by the rotation about the binormal ``a`` that takes ``t_from`` to ``t_to``: so it
    takes ``t_from`` onto ``t_to`` to round-off however small the turn. Built from
    ``u = unit(t_to - t_from)`` instead, it would miss by ``eps / |t_to - t_from|``, since the
    rounded tangents are unit only to ``eps``.
    """
    cross = np.cross(t_from, t_to)
    sin = np.linalg.norm(cross, axis=-1, keepdims=True)
    cos = _dot(t_from, t_to)
    a = cross / sin
    p = np.cross(a, t_from)  # principal normal of the first edge
    w = v - 2.0 * _dot(p, v) * p
    return w * cos + np.cross(a, w) * sin + a * _dot(a, w) * (1.0 - cos)


def _vertex_maps(T: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Symmetric maps ``(m - 1, 3, 3)`` that carry a quad normal across each vertex (eq. 6),
    forwards and backwards.

    The ruling of eq. 6 makes equal angles with both tangents, so it lies in the mirror plane
    that swaps them (:func:`vertex_mirror`); the mirror maps the current quad onto the next,
    and the next normal is minus the mirrored one: an orthogonal map, exact to round-off at
    any turn. (The closed form of the linear system, ``r = B - (dT . B / dT . T) T`` then
    ``r x T``, divides by ``-|dT|^2 / 2`` computed from unit vectors: nothing but round-off
    at a vertex turning by 1e-9 rad.) At a straight vertex (no osculating plane) the normal
    is carried across, squared to the edge it goes to.
    """
    eye = np.broadcast_to(np.eye(3), (len(T) - 1, 3, 3))
    straight = (np.linalg.norm(T[1:] - T[:-1], axis=1) < _STRAIGHT)[:, None, None]
    with np.errstate(invalid="ignore", divide="ignore"):  # straight vertices: replaced below
        mirror = -vertex_mirror(T[:-1, None, :], T[1:, None, :], eye)
    forward = np.where(straight, eye - T[1:, :, None] * T[1:, None, :], mirror)
    backward = np.where(straight, eye - T[:-1, :, None] * T[:-1, None, :], mirror)
    return forward, backward


def _propagate(T: np.ndarray, seed: int, n_seed: np.ndarray) -> np.ndarray:
    """Normals ``(k, m, 3)`` of all edges for ``k`` candidate seed normals ``(k, 3)``."""
    m = len(T)
    N = np.empty((len(n_seed), m, 3))
    N[:, seed] = n_seed
    if m < 2:
        return N
    forward, backward = _vertex_maps(T)
    # both ways at once, step by step (the same products and roundings as one way at a time)
    both = min(m - 1 - seed, seed)
    maps = np.stack([forward[seed : seed + both], backward[seed - both : seed][::-1]], axis=1)
    cur = np.stack([N[:, seed], N[:, seed]])  # (2, k, 3)
    for j in range(both):
        cur = _unit(cur @ maps[j])
        N[:, seed + j + 1], N[:, seed - j - 1] = cur[0], cur[1]
    for i in range(seed + both, m - 1):
        N[:, i + 1] = _unit(N[:, i] @ forward[i])
    for i in range(seed - both, 0, -1):
        N[:, i - 1] = _unit(N[:, i] @ backward[i - 1])
    return N


def ribbon_rulings(T: np.ndarray, N: np.ndarray) -> np.ndarray:
    """Unit ruling directions at the interior vertices, for stacked frames.

    Args:
        T: ``(m, 3)`` edge directions.
        N: ``(..., m, 3)`` edge normals.

    Returns:
        ``(..., m - 1, 3)``: the ruling at vertex ``i + 1``, towards ``+B``.
    """
    B = np.cross(T, N)
    d_t = T[1:] - T[:-1]
    # r = B - (B . dT / T . dT) T, with T . dT = -|dT|^2 / 2 for unit tangents: computed as
    # a dot product it cancels to nothing on a nearly straight vertex (1e-9 rad: 5e-19)
    half_sq = 0.5 * np.einsum("ij,ij->i", d_t, d_t)
    c = np.einsum("...ij,ij->...i", B[..., :-1, :], d_t)
    straight = np.linalg.norm(d_t, axis=1) < _STRAIGHT
    ratio = np.where(straight, 0.0, c / np.where(straight, 1.0, half_sq))
    return _unit(B[..., :-1, :] + ratio[..., None] * T[:-1])


def _ruling_angles(T: np.ndarray, N: np.ndarray) -> np.ndarray:
    """Angle ``(..., m - 1)`` of each ruling to the mean tangent at its vertex."""
    mean_t = _unit(T[:-1] + T[1:])
    cos = np.einsum("...ij,ij->...i", ribbon_rulings(T, N), mean_t)
    return np.arccos(np.clip(cos, -1.0, 1.0))


def ruling_alternation(frames: RibbonFrames) -> tuple[float, int]:
    """Largest period-2 swing of the ribbon's ruling angles, and the vertex where it is.

    The swing at vertex ``i`` is half the second difference of the ruling angles there: 0 on a
    smooth ribbon, large where the curve's torsion jumps (a cubic B-spline's does at every
    knot), which the recursion cannot damp.

    Returns:
        The swing in degrees and the crease vertex (0 and -1 for fewer than 3 rulings).
    """
    angles = np.degrees(_ruling_angles(frames.T, frames.N))
    if len(angles) < 3:
        return 0.0, -1
    swing = 0.5 * np.abs(np.diff(angles, 2))
    i = int(np.argmax(swing))
    return float(swing[i]), i + 2


def _alternation(T: np.ndarray, N: np.ndarray) -> np.ndarray:
    angles = _ruling_angles(T, N)
    return np.sum(np.diff(angles, axis=-1) ** 2, axis=-1)


def _seed_edge(T: np.ndarray) -> tuple[int, np.ndarray]:
    """The turning interior edge nearest the middle and its central-difference normal."""
    m = len(T)
    if m < 3:
        turn = T[-1] - T[0]
        return 0, turn
    central = T[2:] - T[:-2]
    forward = T[2:] - T[1:-1]
    size = np.linalg.norm(central, axis=1)
    size_f = np.linalg.norm(forward, axis=1)
    usable = (size > 1e-9) | (size_f > 1e-9)
    candidates = np.nonzero(usable)[0]
    if len(candidates) == 0:
        return m // 2, np.zeros(3)
    k = candidates[np.argmin(np.abs(candidates + 1 - (m - 1) / 2))]
    # On a zig-zag the central difference vanishes; the edge's own turn seeds it then.
    direction = central[k] if size[k] > 1e-9 else forward[k]
    return int(k + 1), direction


def _perpendicular(t: np.ndarray, hint: np.ndarray) -> np.ndarray:
    """Unit vector perpendicular to ``t``, along ``hint`` where it has a transverse part."""
    v = hint - (hint @ t) * t
    if np.linalg.norm(v) < 1e-12:
        axis = np.eye(3)[np.argmin(np.abs(t))]
        v = axis - (axis @ t) * t
    return _unit(v)


def ribbon_frames(
    points: np.ndarray, zigzag: bool = False, tangents: np.ndarray | None = None
) -> RibbonFrames:
    """Frames of the discrete ribbon along a polyline with the least ruling alternation.

    Args:
        points: ``(m + 1, 3) float, mm``, no repeated consecutive points.
        zigzag: the polyline zig-zags by design (Tachi 2011 §4.1): its rulings alternate by nature,
            so the ribbon whose rulings stand most nearly square to the edges is taken.
        tangents: ``(m, 3)`` the unit edge directions, where the curve gives them more
            exactly than the rounded points do (:func:`~fabgen.geometry.curves.helix_chords`).

    Returns:
        The frames of the ``m`` edges; ``N`` at the seed edge points towards the centre of
        curvature, so that ``B`` is close to the curve's binormal.
    """
    T = edge_tangents(points) if tangents is None else np.asarray(tangents, dtype=float)
    seed, hint = _seed_edge(T)
    n0 = _perpendicular(T[seed], hint)
    b0 = np.cross(T[seed], n0)
    if len(T) >= 4:
        phi = _squarest_rotation(T, seed, n0, b0) if zigzag else _best_rotation(T, seed, n0, b0)
    else:
        phi = 0.0
    n_seed = np.cos(phi) * n0 + np.sin(phi) * b0
    N = _propagate(T, seed, n_seed[None, :])[0]
    straight = np.linalg.norm(T[1:] - T[:-1], axis=1) < _STRAIGHT
    return RibbonFrames(T=T, N=N, B=np.cross(T, N), seed_edge=seed, straight=straight)


def _refine(cost, lo: float, hi: float) -> tuple[float, float]:
    """Minimum of ``cost`` on ``[lo, hi]`` by repeated 33-point scans (to ~1e-9 rad)."""
    best_phi, best_val = lo, np.inf
    for _ in range(6):
        trial = np.linspace(lo, hi, 33)
        values = cost(trial)
        j = int(np.argmin(values))
        if values[j] < best_val:
            best_phi, best_val = float(trial[j]), float(values[j])
        lo, hi = trial[max(j - 1, 0)], trial[min(j + 1, 32)]
    return best_phi, best_val


def _squarest_rotation(T: np.ndarray, seed: int, n0: np.ndarray, b0: np.ndarray) -> float:
    """Rotation of the seed normal whose rulings keep farthest from every edge direction."""

    def clearance(phi: np.ndarray) -> np.ndarray:
        n_seed = np.cos(phi)[:, None] * n0 + np.sin(phi)[:, None] * b0
        rulings = ribbon_rulings(T, _propagate(T, seed, n_seed))
        return np.linalg.norm(np.cross(rulings, T[:-1]), axis=-1).min(axis=-1)

    step = np.pi / _SCAN
    grid = -np.pi / 2 + step * np.arange(_SCAN)
    i = int(np.argmax(clearance(grid)))
    return _refine(lambda p: -clearance(p), grid[i] - step, grid[i] + step)[0]


def _best_rotation(T: np.ndarray, seed: int, n0: np.ndarray, b0: np.ndarray) -> float:
    """Rotation of the seed normal about ``T[seed]``, in ``[-pi/2, pi/2)``, for the ribbon.

    Several rotations can remove the alternation; one of them may turn the rulings almost
    along the curve (on zig-zags it does), which no panel survives. So: every local minimum
    of the alternation is refined; those that swing less than :data:`_SMOOTH_SWING` per vertex
    (or the least alternating, if none does) are the candidates; of these, the one whose
    rulings stay farthest from the curve's tangents wins.
    """

    def frames_for(phi: np.ndarray) -> np.ndarray:
        n_seed = np.cos(phi)[:, None] * n0 + np.sin(phi)[:, None] * b0
        return _propagate(T, seed, n_seed)

    def cost(phi: np.ndarray) -> np.ndarray:
        # a vertex whose ruling is undefined to round-off must not hide the others' cost
        return np.nan_to_num(_alternation(T, frames_for(phi)), nan=np.inf, posinf=np.inf)

    # The cost is pi-periodic (N -> -N gives the same ribbon), so the grid wraps around.
    step = np.pi / _SCAN
    grid = -np.pi / 2 + step * np.arange(_SCAN)
    values = cost(grid)
    is_min = (values <= np.roll(values, 1)) & (values <= np.roll(values, -1))
    found = [_refine(cost, grid[i] - step, grid[i] + step) for i in np.nonzero(is_min)[0]]
    found.append((0.0, float(cost(np.zeros(1))[0])))  # the paper's own choice
    limit = max(min(v for _, v in found), _SMOOTH_SWING**2 * (len(T) - 2))
    candidates = np.array([phi for phi, v in found if v <= limit])
    if not len(candidates):  # no finite cost at all: the paper's own choice
        return 0.0
    rulings = ribbon_rulings(T, frames_for(candidates))
    clearance = np.linalg.norm(np.cross(rulings, T[:-1]), axis=-1).min(axis=-1)
    return float(candidates[int(np.argmax(np.nan_to_num(clearance, nan=-1.0)))])
