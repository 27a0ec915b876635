"""Long chains of faces: the motion's round-off stays within the scaled tolerances; what a
crease pattern carries beyond its coordinates' round-off does not (docs/geometry.md §10.4)."""

from __future__ import annotations

import numpy as np
import pytest

from fabgen.geometry.checks import angle_defects, kawasaki_errors, tolerance_scale
from fabgen.geometry.development import develop
from fabgen.geometry.folds import assignment_from_angles, signed_fold_angles
from fabgen.geometry.mesh import CreasePattern, topology
from fabgen.kinematics.degree4 import vertex_stars
from fabgen.kinematics.motion import fold_motion
from fabgen.verify import TOLERANCES

CHAIN = 800  # panels along the sheet: the spanning tree of faces is this deep


def _schenk_guest(theta: float, cells: tuple[int, int], a=2.0, b=1.0, gamma=1.2):
    """Miura-ori vertices in closed form (Schenk & Guest 2013), ``(n, 3)``: no chain of
    placements, so only each coordinate's own round-off."""
    sin2 = np.sin(theta) ** 2 * np.sin(gamma) ** 2
    h, length = a * np.sin(theta) * np.sin(gamma), a * np.sqrt(1 - sin2)
    root = np.sqrt(1 + np.cos(theta) ** 2 * np.tan(gamma) ** 2)
    s, v = b * np.cos(theta) * np.tan(gamma) / root, b / root
    i, j = np.meshgrid(np.arange(cells[0] + 1), np.arange(cells[1] + 1), indexing="ij")
    return np.stack([i * s, (i % 2) * v + j * length, (j % 2) * h], axis=-1).reshape(-1, 3)


def _miura_faces(cells: tuple[int, int]) -> np.ndarray:
    """The quads of :func:`_schenk_guest`'s grid, counter-clockwise in the crease pattern."""
    n, m = cells[0] + 1, cells[1] + 1
    ids = np.arange(n * m).reshape(n, m)
    faces = np.stack([ids[:-1, :-1], ids[1:, :-1], ids[1:, 1:], ids[:-1, 1:]], -1).reshape(-1, 4)
    return faces[:, ::-1]


def _miura(cells: tuple[int, int], drift: float = 0.0) -> CreasePattern:
    """A Miura-ori sheet, its crease pattern moved by ``drift`` (mm) per panel as a random
    walk along the chain, as a face-by-face development accumulates round-off."""
    flat = _schenk_guest(0.0, cells)[:, :2]
    n, m = cells[0] + 1, cells[1] + 1
    walk = np.cumsum(np.random.default_rng(0).normal(scale=drift, size=(n, 2)), axis=0)
    flat = flat + np.repeat(walk, m, axis=0) * np.tile(np.linspace(0, 1, m), n)[:, None]
    faces = _miura_faces(cells)
    topo = topology(faces, len(flat))
    folded = _schenk_guest(0.9, cells)
    fold = signed_fold_angles(folded, faces, topo)
    creases = np.flatnonzero(topo.interior_edge & (np.abs(fold) > 1e-3))
    assignment = assignment_from_angles(fold, topo.interior_edge)
    driver = int(creases[len(creases) // 2])
    return CreasePattern(flat, folded, faces, topo.edges, assignment, fold, [], driver)


def _defect_and_limit(cp: CreasePattern) -> tuple[float, float, float]:
    topo = topology(cp.faces, cp.n_vertices)
    sign = np.sign(cp.fold_angle[cp.driver_edge])
    states = fold_motion(cp, sign * np.radians([30.0, 90.0, 150.0])).motion.vertices
    defect = float(np.degrees(np.abs(angle_defects(states, cp.faces, topo)).max()))
    limit = TOLERANCES["max_angle_defect_deg"] * tolerance_scale(cp.vertices_2d, states, cp.faces)
    kawasaki = float(np.abs(kawasaki_errors(vertex_stars(cp.vertices_2d, topo).sectors)).max())
    return defect, limit, kawasaki


def test_a_long_exact_sheet_folds_far_within_the_tolerance():
    """800 panels deep (the 100,000-panel benchmark's tree is 1,578 deep): the placement's own
    round-off, composed along the whole chain, stays thousands of times below the limit."""
    defect, limit, _ = _defect_and_limit(_miura((CHAIN, 3)))
    assert defect < 1e-3 * limit


@pytest.mark.parametrize("drift", [1e-13, 1e-12])
def test_the_defect_follows_the_crease_patterns_own_inconsistency(drift):
    """The same sheet with its crease pattern walked off by round-off-sized steps along the
    chain: the folded states' angle defects grow with the crease pattern's Kawasaki error,
    not with the chain, which is the same. So a tolerance grown with the chain would pass
    what the crease pattern got wrong; it is for the development to keep its round-off."""
    exact, limit, kawasaki_exact = _defect_and_limit(_miura((CHAIN, 3)))
    walked, _, kawasaki = _defect_and_limit(_miura((CHAIN, 3), drift))
    assert kawasaki > 30 * kawasaki_exact
    assert walked > 10 * exact
    # in proportion to it (within a factor 5: the walk is random)
    assert 0.2 < (walked / exact) / (kawasaki / kawasaki_exact) < 5
    assert exact < 1e-3 * limit


def _sector_kawasaki(vertices: np.ndarray, topo, flat: np.ndarray) -> np.ndarray:
    """Kawasaki errors ``(v,) rad`` of the sectors measured in ``vertices`` (3D or plane),
    the stars ordered as in the crease pattern ``flat``."""
    stars = vertex_stars(flat, topo)
    ends = topo.edges[stars.edges]
    other = np.where(ends[..., 0] == stars.vertex[:, None], ends[..., 1], ends[..., 0])
    pad = np.zeros((len(vertices), 3 - vertices.shape[1]))
    d = np.hstack([vertices, pad])[other] - np.hstack([vertices, pad])[stars.vertex][:, None]
    nxt = np.roll(d, -1, axis=1)
    cos = np.einsum("...i,...i->...", d, nxt)
    sectors = np.arctan2(np.linalg.norm(np.cross(d, nxt), axis=-1), cos)
    return kawasaki_errors(sectors)


def test_the_development_keeps_its_round_off_local():
    """A folded Miura-ori sheet 800 panels deep, each coordinate given its own round-off
    (2e-16 of the reach): developed, its sectors keep the folded state's Kawasaki errors.
    Composed along the tree of faces instead, the loops between distant branches had piled
    their vertices' defects up (11 times as much here, 600 times on the 100,000-panel
    benchmark)."""
    folded = _schenk_guest(0.9, (CHAIN, 3))
    rng = np.random.default_rng(1)
    folded = folded + rng.normal(scale=2e-16 * np.abs(folded).max(), size=folded.shape)
    faces = _miura_faces((CHAIN, 3))
    topo = topology(faces, len(folded))
    for root in (0, len(faces) // 2):
        flat = develop(folded, faces, root, topo)
        designed = np.abs(_sector_kawasaki(folded, topo, flat)).max()
        developed = np.abs(_sector_kawasaki(flat, topo, flat)).max()
        assert developed < 2 * designed
