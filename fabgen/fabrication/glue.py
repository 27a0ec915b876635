"""The room thick panels need where sheets are glued (cylinders, cellular blocks).

Around every line of the folded structure (glue pairs merged) several panels of two sheets
meet, as panels meet around a crease. :func:`side_wedges` measures the wedge behind each panel
side in a state; :func:`glue_sides` samples it over the motion, from the designed state to the
trim fold and down towards flat, for every side whose back faces another sheet's panel across
a glue line; :func:`fabgen.fabrication.panels.panel_solids` sets those sides back for the
smallest wedge (docs/thick_glued_panels.md). Numpy only.

See docs/geometry.md §8.3.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from fabgen.fabrication.panels import face_transforms
from fabgen.geometry.mesh import CreasePattern, Motion, topology
from fabgen.geometry.weld import glued_vertices

__all__ = [
    "GLUE_SAMPLES",
    "UNFOLD_FLOOR_DEG",
    "GlueSides",
    "glue_sides",
    "side_wedges",
]


def side_wedges(
    cp: CreasePattern, rot: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The wedge on the back of every panel side, up to the next panel around its line.

    Sides lie on lines of the folded structure: a crease, a border, or a glue line, where
    the sides of several sheets meet (glue pairs merged). Around that line every panel
    leaves it in one direction; the back of a side (``-z`` of its panel) looks into the
    wedge up to the next panel turning that way.

    Args:
        rot: ``(s, f, 3, 3)`` rotations of :func:`face_transforms`.

    Returns:
        ``wedge`` ``(s, f, 4) float, rad`` in ``[0, 2 pi)``, ``2 pi`` on a line no other
        panel meets; ``neighbour`` ``(s, f, 4) int``: the face across the wedge (-1 there),
        and ``neighbour_side`` ``(s, f, 4) int``: its side on the line;
        ``shared`` ``(s, f, 4) bool``: the neighbour's back looks into the same wedge (both
        panels' thickness is in it). For a crease alone the wedge is ``pi - |rho|`` where it
        is a mountain, ``pi + |rho|`` where a valley, and shared (one sheet, one back).
    """
    faces = cp.faces
    n_f, k = faces.shape
    a, b = faces.ravel(), np.roll(faces, -1, axis=1).ravel()  # side j: corner j -> j + 1
    canon = glued_vertices(cp.n_vertices, cp.glue)
    ca, cb = canon[a], canon[b]
    _, line = np.unique(
        np.minimum(ca, cb) * cp.n_vertices + np.maximum(ca, cb), return_inverse=True
    )
    line = line.ravel()
    along = np.where(ca < cb, 1.0, -1.0)  # the side runs along its line's axis, or against
    d = cp.vertices_2d[b] - cp.vertices_2d[a]
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    zero = np.zeros((len(d), 1))
    u2 = np.concatenate([d, zero], axis=1) * along[:, None]
    w2 = np.concatenate([-d[:, 1:], d[:, :1], zero], axis=1)  # into the face (counter-clockwise)
    r = rot[:, np.repeat(np.arange(n_f), k)]  # (s, 4f, 3, 3)
    axis = np.einsum("skij,kj->ski", r, u2)
    w = np.einsum("skij,kj->ski", r, w2)
    # each line's frame: the axis and the first of its sides, turning about the axis
    first = np.full(line.max() + 1, len(line))
    np.minimum.at(first, line, np.arange(len(line)))
    e1, ax = w[:, first[line]], axis[:, first[line]]
    e2 = np.cross(ax, e1)
    phi = np.arctan2(np.einsum("ski,ski->sk", w, e2), np.einsum("ski,ski->sk", w, e1))
    # turning w about the axis by +90 deg gives along * n: the back (-n) lies at -along
    turn = -along
    order = np.argsort(line, kind="stable")
    counts = np.bincount(line)
    start = np.cumsum(counts) - counts
    members = np.full((len(counts), counts.max()), -1)
    members[line[order], np.arange(len(line)) - start[line[order]]] = order
    others = members[line]  # (4f, m): the sides on each side's line (itself included)
    valid = (others >= 0) & (others != np.arange(len(line))[:, None])
    phi_o = phi[:, np.maximum(others, 0)]  # (s, 4f, m)
    delta = np.mod(turn[None, :, None] * (phi_o - phi[..., None]), 2 * np.pi)
    delta = np.where(valid[None], delta, np.inf)
    best = np.argmin(delta, axis=-1)
    wedge = np.take_along_axis(delta, best[..., None], axis=-1)[..., 0]
    alone = ~np.isfinite(wedge)
    nb = np.take_along_axis(np.broadcast_to(others, delta.shape), best[..., None], axis=-1)[..., 0]
    nb = np.where(alone, -1, nb)
    # the wedge is shared when the neighbour's back looks into it too: its neighbour is us,
    # turning the other way (else it looks into the rest of the turn, 2 pi - wedge)
    back_of_nb = np.take_along_axis(nb, np.maximum(nb, 0), axis=-1)
    facing = turn[np.maximum(nb, 0)] == -turn
    shared = ~alone & (back_of_nb == np.arange(len(line))) & facing
    wedge = np.where(alone, 2 * np.pi, wedge)
    shape = (rot.shape[0], n_f, k)
    nb_face = np.where(alone, -1, nb // k).reshape(shape)
    nb_side = np.where(alone, -1, nb % k).reshape(shape)
    return wedge.reshape(shape), nb_face, nb_side, shared.reshape(shape)


@dataclass(frozen=True)
class GlueSides:
    """Panel sides whose back faces a panel of another sheet across a glue line.

    Attributes:
        face, side: ``(g,) int``: the sides (side ``j`` from corner ``j`` to ``j + 1``).
        neighbour: ``(g,) int``: the other sheet's face across the wedge (designed state).
        shared: ``(g,) bool``: the neighbour's thickness is in the wedge too (designed state).
        angles: ``(m,) float, rad``: driver folds (magnitudes) of the states sampled: the
            designed state first, then towards the trim fold, then towards flat.
        wedge: ``(m, g) float, rad``: the wedge of each side in each state.
        tilt: ``(m, g) float, rad``: in each state the larger fold of the neighbour's two
            creases at the ends of the line: the panels beyond them lean into the wedge by
            up to that much near the ends, so the side is trimmed for ``wedge - tilt``.
    """

    face: np.ndarray
    side: np.ndarray
    neighbour: np.ndarray
    shared: np.ndarray
    angles: np.ndarray
    wedge: np.ndarray
    tilt: np.ndarray

    def room(self, reach: float | None = None, low: float | None = None) -> np.ndarray:
        """``(g,)``: the smallest wedge less tilt of each side over the driver folds from
        ``low`` (the designed state if None) up to ``reach`` (the designed state if None or
        below it); every state sampled if both are None.

        Between samples the states next beyond each end count too: the wedges change
        monotonically between samples, so this holds the smallest at the ends themselves.
        """
        room = self.wedge - self.tilt
        if reach is None and low is None:
            return room.min(axis=0)
        a, designed = self.angles, float(self.angles[0])
        # up from the design to reach (nothing above it if reach is below), down to low
        lo = designed if low is None else min(designed, float(low))
        hi = designed if reach is None else max(designed, float(reach))
        keep = (a >= lo - 1e-12) & (a <= hi + 1e-12)
        keep[0] = True
        for end, beyond in ((lo, a < lo - 1e-12), (hi, a > hi + 1e-12)):
            sampled = np.any(np.abs(a - end) <= 1e-12)
            if beyond.any() and not sampled:  # the nearest state beyond an end between two
                keep[np.flatnonzero(beyond)[np.argmin(np.abs(a[beyond] - end))]] = True
        return room[keep].min(axis=0)


#: Motion states sampled between the designed state and the trim fold for the glue wedges
#: (and as many towards flat).
GLUE_SAMPLES = 48

#: Degrees of driver fold: the flattest state the glue sides are cut for, where the panels
#: allow it (the flattest state the pipeline sweeps, ``pipeline.MOTION_RANGE_DEG[0]``).
UNFOLD_FLOOR_DEG = 2.0


def glue_sides(
    cp: CreasePattern,
    solve: Callable[[np.ndarray], Motion],
    reach: float,
    samples: int = GLUE_SAMPLES,
    low: float | None = None,
) -> GlueSides:
    """The sides that face another sheet's panel across a glue line, and their wedges from
    the designed state to the driver fold ``reach`` (and down to ``low``, if given).

    Args:
        solve: ``driver folds (s,) rad -> Motion`` (``kinematics.assembly.motion_solver``).
        reach: rad, the fold the panels are trimmed for (``fabrication.max_fold_angle``).
        samples: states between the designed state and each end (the wedges are smooth in
            the driver fold, and monotone in the patterns fabgen builds).
        low: rad, the flattest fold to sample, below the designed state.

    Returns:
        :class:`GlueSides`; empty for a pattern without glue.
    """
    empty = np.zeros(0, dtype=int)
    designed = abs(float(cp.fold_angle[cp.driver_edge]))
    down = [] if low is None or low >= designed else np.linspace(designed, low, samples + 1)[1:]
    up = np.linspace(designed, reach, samples + 1)[1:]
    angles = np.concatenate([[designed], up, down])
    if len(cp.glue) == 0:
        none, zero = np.zeros(0, dtype=bool), np.zeros((len(angles), 0))
        return GlueSides(empty, empty, empty, none, angles, zero, zero)
    motion = solve(angles[1:])
    states = np.concatenate([cp.vertices_3d[None], motion.vertices])
    folds = np.abs(np.concatenate([cp.fold_angle[None], motion.fold_angle]))  # (m, e)
    rot, _ = face_transforms(cp.vertices_2d, cp.faces, states)
    wedge, nb, nb_side, shared = side_wedges(cp, rot)
    sheet = cp.face_sheet
    own = np.broadcast_to(sheet[:, None], nb.shape[1:])
    glued = (nb[0] >= 0) & (sheet[np.maximum(nb[0], 0)] != own)
    face, side = np.nonzero(glued)
    g, gj = nb[0][face, side], nb_side[0][face, side]
    # the neighbour's sides before and after its side on the line: the creases at its ends
    face_edges = topology(cp.faces, cp.n_vertices).face_edges
    ends = face_edges[g[:, None], (gj[:, None] + np.array([-1, 1])) % cp.faces.shape[1]]
    tilt = folds[:, ends].max(axis=-1)  # (m, g); 0 on borders (no fold)
    return GlueSides(face, side, g, shared[0][face, side], angles, wedge[:, face, side], tilt)
