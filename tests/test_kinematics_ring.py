"""The streamed assembly of the motion: faces placed one tree level at a time, their corners
held in a ring until their vertices are averaged, bit for bit the whole-array assembly."""

from __future__ import annotations

import numpy as np
import pytest
from geometry_cases import random_spiral_bspline
from scipy.sparse import csr_matrix

from fabgen.geometry.mesh import topology
from fabgen.geometry.patterns import build_cellular, build_tessellation
from fabgen.kinematics import motion
from fabgen.kinematics.assembly import fold_angles, sheet_pattern, structure_coefficients
from fabgen.kinematics.placement import place_faces

ANGLES = np.radians(np.linspace(3, 177, 7))


def _tessellation():
    points = random_spiral_bspline(4, samples=40)
    return build_tessellation(points, np.radians(90), 1, [3.0, 2.0], [2.5, 3.0]).cp


def _cellular():
    """One sheet of a cellular pattern (each sheet is folded on its own, then glued)."""
    points = random_spiral_bspline(5, samples=24)
    return sheet_pattern(build_cellular(points, np.radians(80), -1, (2, 3), 3.0, 2.5).cp, 1)[0]


def _whole_array_assembly(cp, topo, fold):
    """Every face placed in every state at once, each vertex the sparse mean of its corners
    (as the assembly was written before it was streamed)."""
    root = int(topo.left_face[cp.driver_edge])
    rot, tr = place_faces(cp, topo, fold, root)
    flat = np.column_stack([cp.vertices_2d, np.zeros(cp.n_vertices)])
    corners = (rot @ flat[cp.faces].transpose(0, 2, 1)[:, None]).transpose(1, 0, 3, 2)
    corners = corners + tr.transpose(1, 0, 2)[:, :, None]  # (s, f, k, 3)
    ids, first = np.unique(cp.faces.ravel(), return_index=True)
    first_face, first_slot = np.zeros(cp.n_vertices, int), np.zeros(cp.n_vertices, int)
    first_face[ids], first_slot[ids] = np.divmod(first, cp.faces.shape[1])
    gap = np.linalg.norm(corners - corners[:, first_face, first_slot][:, cp.faces], axis=-1)
    slots = cp.faces.size
    count = np.bincount(cp.faces.ravel(), minlength=cp.n_vertices)
    share = csr_matrix(
        (1.0 / count[cp.faces.ravel()], (cp.faces.ravel(), np.arange(slots))),
        shape=(cp.n_vertices, slots),
    )
    s = len(fold)
    stacked = corners.transpose(1, 2, 0, 3).reshape(slots, 3 * s)
    verts = (share @ stacked).reshape(cp.n_vertices, s, 3).transpose(1, 0, 2)
    return verts, gap.max(axis=(1, 2))


@pytest.mark.parametrize("make", [_tessellation, _cellular], ids=["tessellation", "cellular"])
@pytest.mark.parametrize("ring", [1, 5, 64, 10**6])
def test_streamed_assembly_is_the_whole_array_one_bit_for_bit(make, ring, monkeypatch):
    cp = make()
    topo = topology(cp.faces, cp.n_vertices)
    sign = np.sign(cp.fold_angle[cp.driver_edge])
    fold = fold_angles(sign * structure_coefficients(cp), sign * ANGLES)
    want_verts, want_gap = _whole_array_assembly(cp, topo, fold)
    monkeypatch.setattr(motion, "RING_FACES", ring)  # 1: the smallest ring that can work
    verts, gap = motion.assemble(cp, topo, fold)
    assert verts.tobytes() == want_verts.tobytes()
    assert gap.tobytes() == want_gap.tobytes()
    assert gap.max() < 1e-9  # and the motion closes


def test_the_ring_holds_each_face_until_its_vertices_are_averaged(monkeypatch):
    cp = _tessellation()
    topo = topology(cp.faces, cp.n_vertices)
    root = int(topo.left_face[cp.driver_edge])
    levels = motion.face_tree(topo, cp.n_faces, root)
    slot, _ = motion._vertex_slots(cp.faces, cp.n_vertices)
    monkeypatch.setattr(motion, "RING_FACES", 1)
    plan = motion._schedule(cp.faces, levels, root, slot)
    assert 1 < plan.ring < cp.n_faces  # the ring wraps
    batches = np.concatenate(plan.batches)
    assert np.array_equal(np.sort(batches), np.arange(cp.n_vertices))  # each vertex once
    # replay: which face sits in each ring place after each level, and check every vertex
    # of each flush finds all of its faces there
    k = cp.faces.shape[1]
    held = np.full(plan.ring, -1)
    flushes = iter(plan.batches)
    tree = [np.array([root])] + [c for _, c, _ in levels]
    for lv, faces in enumerate(tree):
        held[plan.place[faces]] = faces
        if plan.flush[lv]:
            ids = next(flushes)
            assert np.array_equal(held[plan.place[slot[:, ids] // k]], slot[:, ids] // k)


def test_plan_motion_transforms_fitted_a_few_states_at_a_time_are_all_at_once(monkeypatch):
    from examples import EXAMPLE_CONFIGS

    from fabgen import design
    from fabgen.config import load_config
    from fabgen.fabrication import panels
    from fabgen.fabrication.panels import face_transforms

    plan = design.build(load_config(EXAMPLE_CONFIGS[0]))
    monkeypatch.setattr(panels, "_FIT_FACE_STATES", 10**9)  # every state in one block
    want = face_transforms(plan.cp.vertices_2d, plan.cp.faces, plan.folded.motion.vertices)
    monkeypatch.setattr(panels, "_FIT_FACE_STATES", 3 * plan.cp.n_faces)  # 3 states a step
    rot, tr = plan.motion_transforms
    assert len(rot) == len(plan.folded.motion.vertices) > 3
    assert rot.tobytes() == want[0].tobytes() and tr.tobytes() == want[1].tobytes()
