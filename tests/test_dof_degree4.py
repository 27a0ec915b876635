"""The fold-rate DOF count of degree-4 discs agrees with the rigid-panel Jacobian's."""

from __future__ import annotations

import numpy as np
import pytest
from geometry_cases import random_helix, random_spiral_bspline

from fabgen.geometry.mesh import edges_of_faces
from fabgen.geometry.patterns import build_tessellation
from fabgen.geometry.strip import build_strip
from fabgen.kinematics.dof import ZERO_SV, numerical_dof
from fabgen.kinematics.dof_degree4 import degree4_dof
from fabgen.kinematics.motion import fold_motion

FLOOR = ZERO_SV * 10


def _tessellation(seed: int):
    points = random_spiral_bspline(seed, samples=30)
    return build_tessellation(points, np.radians(90.0), 1, [2.0, 3.0], [2.5, 2.0]).cp


def _states(cp, degrees):
    sign = np.sign(cp.fold_angle[cp.driver_edge])
    return fold_motion(cp, sign * np.radians(degrees)).motion.vertices


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_a_folding_tessellation_counts_one_as_the_jacobian_does(seed):
    cp = _tessellation(seed)
    for v in _states(cp, [20.0, 90.0, 150.0]):
        fast = degree4_dof(v, cp.faces, FLOOR)
        assert fast is not None and fast.determined
        assert fast.dof == 1 == numerical_dof(v, cp.faces, cp.edges).dof
        assert fast.largest_dropped < 1e-10 and fast.smallest_kept > 1e-4


@pytest.mark.parametrize("seed", [0, 1])
def test_a_mesh_moved_off_the_mechanism_counts_zero(seed):
    """Every vertex moved by a random 1e-3 mm: rigid panels that no longer fold (the
    Jacobian's count too); the fold-rate mismatch is then genuine, far above round-off."""
    cp = _tessellation(seed)
    v = _states(cp, [70.0])[0]
    v = v + np.random.default_rng(seed).normal(scale=1e-3, size=v.shape)
    fast = degree4_dof(v, cp.faces, FLOOR)
    assert fast is not None and fast.determined
    assert fast.dof == 0 == numerical_dof(v, cp.faces, cp.edges).dof


def test_a_crease_between_border_vertices_is_one_more_dof():
    """A flap hinged on a strip's border edge folds on its own: its crease has no interior
    end, so it is counted apart from the vertices' system (the Jacobian: two)."""
    cp, _ = build_strip(random_helix(3, samples=40)[0], np.radians(80.0), 3.0, 1)
    v, f = cp.vertices_3d, cp.faces
    strip = degree4_dof(v, f, FLOOR)
    assert strip is not None and strip.determined
    assert strip.dof == 1 == numerical_dof(v, f, cp.edges).dof
    a, b = f[-1][2], f[-1][3]
    out = v[b] - v[f[-1][0]]
    flap_v = np.vstack([v, v[a] + out, v[b] + out])
    flap_f = np.vstack([f, [b, a, len(v), len(v) + 1]])
    flap = degree4_dof(flap_v, flap_f, FLOOR)
    assert flap is not None and flap.determined
    assert flap.dof == 2 == numerical_dof(flap_v, flap_f, edges_of_faces(flap_f)[0]).dof


def test_not_a_disc_or_nearly_flat_is_left_to_the_jacobian():
    cp = _tessellation(0)
    flat = np.column_stack([cp.vertices_2d, np.zeros(cp.n_vertices)])
    assert degree4_dof(flat, cp.faces, FLOOR) is None  # flat stars: two rates each
    v = _states(cp, [90.0])[0]
    doubled = np.vstack([cp.faces, cp.faces + cp.n_vertices])  # two discs: not one disc
    assert degree4_dof(np.vstack([v, v + 100.0]), doubled, FLOOR) is None
    # a disc beside an annulus (Euler characteristic 1 + 0): not one disc either
    ring_v = np.array([[np.cos(t), np.sin(t), z] for z in (0.0, 1.0) for t in np.arange(4)])
    ring_f = np.array([[k, (k + 1) % 4, 4 + (k + 1) % 4, 4 + k] for k in range(4)])
    both = np.vstack([cp.faces, ring_f + cp.n_vertices])
    assert degree4_dof(np.vstack([v, ring_v + 100.0]), both, FLOOR) is None
    assert len(edges_of_faces(doubled)[0]) == 2 * len(cp.edges)
    turned = cp.faces.copy()
    turned[0] = turned[0, ::-1]  # one face the other way round: not an oriented surface
    assert degree4_dof(v, turned, FLOOR) is None
