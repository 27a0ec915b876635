"""Invariants of a crease pattern and its folded states, measured from the coordinates.

Every figure here is recomputed from vertex positions (the data that is written to files),
never taken from the construction that produced them.

What each figure measures and how its tolerance scales: docs/geometry.md §10.
"""

from __future__ import annotations

import numpy as np

from fabgen.geometry.mesh import Topology, cross3

__all__ = [
    "ASPECT_FREE",
    "angle_defects",
    "by_state_blocks",
    "degree4_residuals",
    "isometry_errors",
    "kawasaki_errors",
    "model_proportions",
    "panel_height",
    "panel_heights",
    "planarity_errors",
    "proportions_scale",
    "state_figures",
    "tolerance_scale",
]

_PAIRS = np.array([[0, 1], [1, 2], [2, 3], [3, 0], [0, 2], [1, 3]])


def angle_defects(vertices: np.ndarray, faces: np.ndarray, topo: Topology) -> np.ndarray:
    """``2 pi`` minus the sum of face angles at every interior vertex (0 if developable).

    Args:
        vertices: ``(..., n, 3) float``: one or several states.
        faces: ``(f, 4) int``.

    Returns:
        ``(..., v) float, rad`` for the vertices where ``topo.interior_vertex``.
    """
    states = vertices.reshape(-1, *vertices.shape[-2:])
    corner = np.concatenate(
        [
            _corner_angles(states[i : i + _STATE_BLOCK], faces)
            for i in range(0, len(states), _STATE_BLOCK)
        ]
    )
    n = vertices.shape[-2]
    # one bincount over all states, corners in the order (state, corner k, face): each
    # vertex's sum is taken in the same order as a loop over k of np.add.at would
    slot = faces.T.ravel() + n * np.arange(len(corner))[:, None]
    total = np.bincount(
        slot.ravel(), weights=corner.transpose(0, 2, 1).ravel(), minlength=n * len(corner)
    ).reshape(len(corner), n)
    defect = 2 * np.pi - total[:, topo.interior_vertex]
    return defect.reshape(*vertices.shape[:-2], -1)


_STATE_BLOCK = 4  # states whose corners are measured at once: temporaries stay in cache


def _corner_angles(states: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Angle at every corner of every face, ``(s, f, 4) rad``, of states ``(s, n, 3)``."""
    v = states[:, faces]
    # the neighbouring corners gathered by rolled ids: the values of np.roll(v), no copy of v
    prev = states[:, np.roll(faces, 1, axis=1)] - v
    nxt = states[:, np.roll(faces, -1, axis=1)] - v
    cos = np.einsum("...i,...i->...", prev, nxt)
    sin = np.linalg.norm(cross3(prev, nxt), axis=-1)
    return np.arctan2(sin, cos)


def kawasaki_errors(sectors: np.ndarray) -> np.ndarray:
    """Alternating sum of the sector angles of each even-degree vertex (Kawasaki: 0).

    Args:
        sectors: ``(v, 2k) float, rad``: sectors in cyclic order.
    """
    signs = np.where(np.arange(sectors.shape[1]) % 2 == 0, 1.0, -1.0)
    return sectors @ signs


def isometry_errors(vertices: np.ndarray, vertices_2d: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Relative change of every side and diagonal of every face against the crease pattern.

    Returns:
        ``(..., f) float``: per face the largest ``|d_3d - d_cp| / d_cp``.
    """
    flat = np.column_stack([vertices_2d, np.zeros(len(vertices_2d))])
    i, j = faces[:, _PAIRS[:, 0]], faces[:, _PAIRS[:, 1]]
    d2 = np.linalg.norm(flat[i] - flat[j], axis=-1)

    def errors(v: np.ndarray) -> np.ndarray:
        d3 = np.linalg.norm(v[..., i, :] - v[..., j, :], axis=-1)
        return np.max(np.abs(d3 - d2) / d2, axis=-1)

    return by_state_blocks(errors, vertices)


def by_state_blocks(fn, vertices: np.ndarray) -> np.ndarray:
    """``fn(vertices)`` for ``(..., n, 3)`` states, taken a few states at a time.

    Each state's figures are its own, so the values are the same; the temporaries of a few
    states stay in cache where those of all of them (hundreds of MB) would not.
    """
    states = vertices.reshape(-1, *vertices.shape[-2:])
    if len(states) <= _STATE_BLOCK:
        return fn(vertices)
    out = np.concatenate(
        [fn(states[k : k + _STATE_BLOCK]) for k in range(0, len(states), _STATE_BLOCK)]
    )
    return out.reshape(*vertices.shape[:-2], *out.shape[1:])


def planarity_errors(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Distance between the two diagonals of every quad (0 if planar).

    Returns:
        ``(..., f) float, mm``.
    """
    return by_state_blocks(lambda s: _planarity(s, faces), vertices)


def _planarity(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    v = vertices[..., faces, :]
    d1 = v[..., 2, :] - v[..., 0, :]
    d2 = v[..., 3, :] - v[..., 1, :]
    n = cross3(d1, d2)
    gap = np.einsum("...i,...i->...", v[..., 1, :] - v[..., 0, :], n)
    return np.abs(gap) / np.linalg.norm(n, axis=-1)


def state_figures(
    vertices: np.ndarray, vertices_2d: np.ndarray, faces: np.ndarray, topo: Topology
) -> tuple[float, float, float, np.ndarray]:
    """Largest ``|angle_defects|``, ``isometry_errors``, ``planarity_errors`` of states, and
    their ``signed_fold_angles``.

    The same values, bit for bit, as the maxima of the three functions and
    :func:`~fabgen.geometry.folds.signed_fold_angles`, from one pass over the states a few at
    a time that gathers every face's corners once (a vertex's coordinates in those states
    are one row): the sides ``v[j + 1] - v[j]`` serve the corner angles (negated, exactly,
    for ``v[j - 1] - v[j]``), four of the six distances of the isometry, a side of the
    planarity and, as the side of an edge's left face (which runs along it), the edge's
    direction; the diagonals the other two distances and the normal of the planarity and of
    the fold angles.

    Args:
        vertices: ``(s, n, 3) float, mm``.
        vertices_2d: ``(n, 2) float, mm``: the crease pattern.
        faces: ``(f, 4) int``.

    Returns:
        The angle defect (rad), the relative isometry error, the planarity error (mm) and
        the fold angles ``(s, e) float, rad``.
    """
    states = vertices.reshape(-1, *vertices.shape[-2:])
    n, f = states.shape[1], len(faces)
    flat = np.column_stack([vertices_2d, np.zeros(len(vertices_2d))])
    i, j = faces[:, _PAIRS[:, 0]], faces[:, _PAIRS[:, 1]]
    # (6, f, 1): in the order of `lengths` below
    d_cp = np.linalg.norm(flat[i] - flat[j], axis=-1).T[..., None]
    interior = topo.interior_vertex
    inner = np.flatnonzero(topo.interior_edge)
    left, right = topo.left_face[inner], topo.right_face[inner]
    # the side of the left face that runs along the edge, as an index of (4 * f) sides
    along = left + f * np.argmax(topo.face_edges[left] == inner[:, None], axis=1)
    angles = np.zeros((len(states), len(topo.edges)))
    defect = isometry = planarity = 0.0
    # states at once: up to 8 (a gathered row one 64-byte line), fewer on large meshes so
    # that a block's (4, f, b) temporaries stay about 300 kB each (a dozen live: ~L2 size)
    step = int(np.clip(_FUSED_CORNERS // max(faces.size, 1), 1, 8))
    slot = faces.T.ravel() + n * np.arange(step)[:, None]  # (state, corner k, face)
    for k in range(0, len(states), step):
        # (3, n, b): a vertex's coordinate in these states side by side, gathered as one row
        block = np.ascontiguousarray(states[k : k + step].transpose(2, 1, 0))
        b = block.shape[2]
        # (3, 4, f, b), corner before face: every slice of corners below is one run of
        # f * b numbers (corners last, one state a block, made runs of 3 or 4 numbers)
        corners = np.take(block, faces.T, axis=1)
        # 3 x (4, f, b): v[j + 1] - v[j] (the values of np.roll's, without its copies)
        sides = np.empty_like(corners)
        np.subtract(corners[:, 1:], corners[:, :3], out=sides[:, :3])
        np.subtract(corners[:, :1], corners[:, 3:], out=sides[:, 3:])
        side = list(sides)
        before = list(np.concatenate([sides[:, 3:], sides[:, :3]], axis=1))  # v[j] - v[j-1]
        cos = -_dot(before, side)
        sin = _norm(_cross(before, side))
        corner = np.arctan2(sin, cos)
        total = np.bincount(
            slot[:b].ravel(), weights=corner.transpose(2, 0, 1).ravel(), minlength=n * b
        ).reshape(b, n)
        defect = max(defect, _abs_max(2 * np.pi - total[:, interior]))
        d1 = list(corners[:, 2] - corners[:, 0])  # 3 x (f, b)
        d2 = list(corners[:, 3] - corners[:, 1])
        side_length = _norm(side)
        lengths = np.concatenate([side_length, _norm(d1)[None], _norm(d2)[None]])
        isometry = max(isometry, _max(np.abs(lengths - d_cp) / d_cp))  # |.| >= 0 already
        normal = _cross(d1, d2)
        normal_length = _norm(normal)
        gap = _dot([c[0] for c in side], normal)
        planarity = max(planarity, _max(np.abs(gap) / normal_length))
        angles[k : k + b, inner] = _fold_angles(
            [c / normal_length for c in normal], side, side_length, left, right, along
        ).T
    return defect, isometry, planarity, angles.reshape(*vertices.shape[:-2], -1)


def _fold_angles(unit, side, side_length, left, right, along) -> np.ndarray:
    """``(m, b) rad``: the signed fold angles of the interior edges (as ``signed_fold_angles``
    computes them) from the faces' unit normals ``3 x (f, b)``, their sides ``3 x (4, f, b)``
    and the sides' lengths ``(4, f, b)``."""
    b = side_length.shape[-1]
    # np.take: two to four times faster than indexing for rows of a few numbers
    n1 = [np.take(c, left, axis=0) for c in unit]
    n2 = [np.take(c, right, axis=0) for c in unit]
    length = np.take(side_length.reshape(-1, b), along, axis=0)
    e = [np.take(c.reshape(-1, b), along, axis=0) / length for c in side]
    return np.arctan2(-_dot(_cross(n1, n2), e), _dot(n1, n2))


#: Corners x states of one block of state_figures (and star slots x states of one of
#: degree4_residuals): at 160,000 the 10,000-panel checks ran 1.6 times slower (cache misses)
_FUSED_CORNERS = 40_000


def _dot(a: list[np.ndarray], b: list[np.ndarray]) -> np.ndarray:
    """``np.einsum("...i,...i->...")`` of split coordinates, in the order of its two-lane
    sum of 3-vectors (x and z, then y), so the figures keep the bits they had."""
    return (a[0] * b[0] + a[2] * b[2]) + a[1] * b[1]


def _norm(a: list[np.ndarray]) -> np.ndarray:
    """``np.linalg.norm(axis=-1)`` of split coordinates (its sequential sum)."""
    return np.sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2])


def _cross(a: list[np.ndarray], b: list[np.ndarray]) -> list[np.ndarray]:
    """:func:`cross3` of split coordinates (the same products and differences)."""
    return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]


def _abs_max(a: np.ndarray) -> float:
    return float(np.max(np.abs(a))) if a.size else 0.0


def _max(a: np.ndarray) -> float:
    """:func:`_abs_max` of values that are ``>= 0`` (or NaN): the same float, one pass."""
    return float(np.max(a)) if a.size else 0.0


def degree4_residuals(fold: np.ndarray, star_edges: np.ndarray, sectors: np.ndarray) -> np.ndarray:
    """How far measured fold angles are from the flat-foldable degree-4 relation.

    For each vertex and state, whichever opposite pair folds alike is taken as ``c1, c3``;
    the residual is the largest of ``|rho_1 - rho_3|``, ``|rho_2 + rho_4|`` and
    ``| |tan(rho_2/2)| - k |tan(rho_1/2)| | / (1 + |tan(rho_1/2)|)``.

    Args:
        fold: ``(s, e) float, rad``: measured signed fold angles.
        star_edges: ``(v, 4) int``: each vertex's edges in cyclic order.
        sectors: ``(v, 4) float, rad``: sectors between consecutive edges.

    Returns:
        ``(s, v) float``.
    """
    # k of each choice of c1 (a vertex's edge 0 or 1): the sectors' alone
    k = [_tan_ratio(sectors[:, shift], sectors[:, shift + 1]) for shift in (0, 1)]
    out = np.empty((len(fold), len(star_edges)))
    # states at once: as many as keep a block's (b, v) gathers about 300 kB (in cache)
    step = max(1, _FUSED_CORNERS // max(star_edges.size, 1))
    for at in range(0, len(fold), step):
        block = fold[at : at + step]
        rho = [np.take(block, star_edges[:, c], axis=1) for c in range(4)]
        # |tan(rho / 2)| once an edge (the same values as of the gathered angles)
        half = np.abs(np.tan(block / 2))
        t = [np.take(half, star_edges[:, c], axis=1) for c in range(3)]
        both = []
        for shift in (0, 1):
            r = rho[shift:] + rho[:shift]  # the edges from c1 on
            tan_rel = np.abs(t[shift + 1] - k[shift] * t[shift]) / (1 + t[shift])
            both.append(np.maximum(np.maximum(np.abs(r[0] - r[2]), np.abs(r[1] + r[3])), tan_rel))
        out[at : at + step] = np.minimum(both[0], both[1])
    return out


def _tan_ratio(s1: np.ndarray, s2: np.ndarray) -> np.ndarray:
    """``k`` of the degree-4 relation of sectors ``s1, s2`` (rad) from c1."""
    return np.abs(np.cos((s1 + s2) / 2) / np.cos((s1 - s2) / 2))


def panel_heights(vertices_2d: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """``(f,) float, mm``: each panel's height, its area over its longest side or diagonal."""
    v = vertices_2d[faces]
    x, y = v[..., 0], v[..., 1]
    area = 0.5 * np.abs(np.sum(x * np.roll(y, -1, 1) - np.roll(x, -1, 1) * y, axis=1))
    sides = np.linalg.norm(v - np.roll(v, -1, 1), axis=2).max(axis=1)
    diagonals = np.maximum(
        np.linalg.norm(v[:, 0] - v[:, 2], axis=1), np.linalg.norm(v[:, 1] - v[:, 3], axis=1)
    )
    return area / np.maximum(sides, diagonals)


def panel_height(vertices_2d: np.ndarray, faces: np.ndarray) -> float:
    """Smallest panel height (mm): see :func:`panel_heights`."""
    return float(panel_heights(vertices_2d, faces).min())


#: Ratio of the model's (or the crease pattern's) size to its thinnest panel up to which
#: ``verify.TOLERANCES`` apply as they stand.
ASPECT_FREE = 30.0


def model_proportions(
    vertices_2d: np.ndarray, states: np.ndarray, faces: np.ndarray
) -> tuple[float, float]:
    """What multiplies a model's round-off: its distance from the origin and its thinness.

    Args:
        vertices_2d: ``(n, 2)`` the crease pattern, mm.
        states: ``(s, n, 3)`` the 3D states, mm.
        faces: ``(f, 4)``.

    Returns:
        ``reach / size`` (the largest coordinate over the model's size) and
        ``extent / height`` (the larger of the model's and the crease pattern's size over the
        thinnest panel's height; sheets laid out side by side make the pattern larger than
        the model); ``(1, 1)`` for a degenerate model.
    """
    size = float(np.ptp(states[0], axis=0).max())
    extent = max(size, float(np.ptp(vertices_2d, axis=0).max()))
    # the largest |x| as the larger of max and -min: no (s, n, 3) array of |x| made
    far = float(np.maximum(states.max(), -states.min())) + 0.0  # + 0.0: no -0.0
    reach = max(far, float(np.abs(vertices_2d).max()))
    height = panel_height(vertices_2d, faces)
    if not (size > 0 and height > 0):
        return 1.0, 1.0
    return reach / size, extent / height


def tolerance_scale(vertices_2d: np.ndarray, states: np.ndarray, faces: np.ndarray) -> float:
    """Factor (>= 1) by which round-off of this model exceeds that of a well-shaped one.

    A coordinate carries round-off ``eps |x|``: far from the origin that is more than ``eps``
    times the model's size, by ``reach / size``. An angle or a relative figure measured on a
    panel divides that by the panel's height, and the motion takes its sector angles from the
    crease pattern, which does so once more: hence the square of ``extent / height``
    (:func:`model_proportions`).
    """
    return proportions_scale(*model_proportions(vertices_2d, states, faces))


def proportions_scale(far: float, thin: float) -> float:
    """:func:`tolerance_scale` of a model with these :func:`model_proportions`."""
    return max(1.0, far) * max(1.0, thin / ASPECT_FREE) ** 2
