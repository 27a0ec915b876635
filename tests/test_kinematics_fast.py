"""The vectorised kinematics: fold angles without placing faces, the trim cap from them, the
least-squares coefficients (round-off accepted, contradictions refused), long meshes."""

from __future__ import annotations

import gc
import json
from dataclasses import replace

import numpy as np
import pytest
from geometry_cases import random_spiral_bspline

from fabgen.fabrication.panels import narrow_panels, panel_solids, trim_cap
from fabgen.geometry.checks import (
    angle_defects,
    isometry_errors,
    kawasaki_errors,
    tolerance_scale,
)
from fabgen.geometry.folds import signed_fold_angles
from fabgen.geometry.mesh import topology
from fabgen.geometry.patterns import build_cellular, build_tessellation
from fabgen.kinematics.assembly import fold_angles, fold_structure, structure_coefficients
from fabgen.kinematics.degree4 import KinematicsError, vertex_stars
from fabgen.kinematics.motion import fold_motion
from fabgen.verify import TOLERANCES, read_fold_text

ANGLES = np.radians(np.linspace(3, 177, 9))


def _tessellation(samples: int = 30, widths=(3.0, 3.0)):
    points = random_spiral_bspline(4, samples=samples)
    return build_tessellation(points, np.radians(90), 1, list(widths), list(widths)).cp


def _cellular():
    points = random_spiral_bspline(5, samples=24)
    return build_cellular(points, np.radians(80), -1, (2, 3), 3.0, 2.5).cp


@pytest.mark.parametrize("make", [_tessellation, _cellular], ids=["tessellation", "cellular"])
def test_structure_coefficients_fold_as_the_structure_does(make):
    cp = make()
    sign = np.sign(cp.fold_angle[cp.driver_edge])
    folded = fold_structure(cp, sign * ANGLES).motion.fold_angle
    direct = fold_angles(sign * structure_coefficients(cp), ANGLES)
    assert direct.shape == folded.shape
    assert np.abs(direct - folded).max() < 1e-12
    # and they are the designed state's folds at the designed crease fold
    designed = fold_angles(structure_coefficients(cp), cp.fold_angle[[cp.driver_edge]])[0]
    assert np.abs(designed - cp.fold_angle).max() < 1e-9


def _cap_by_folding(cp, thickness: float, max_fold: float) -> float:
    """The cap as it was found before: bisection on the folded structure's own angles."""
    sign = np.sign(cp.fold_angle[cp.driver_edge])

    def fits(a: float) -> bool:
        fold = fold_structure(cp, sign * np.array([a])).motion.fold_angle[0]
        return not narrow_panels(panel_solids(cp, fold, thickness)).any()

    lo, hi = 0.0, max_fold
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if fits(mid) else (lo, mid)
    return lo


@pytest.mark.parametrize("make", [_tessellation, _cellular], ids=["tessellation", "cellular"])
def test_trim_cap_from_coefficients_is_the_cap_of_the_folded_structure(make):
    cp = make()
    coeff = np.sign(cp.fold_angle[cp.driver_edge]) * structure_coefficients(cp)
    thickness, wanted = 1.5, np.radians(175)
    cap = trim_cap(cp, coeff, thickness, 0.0, wanted)
    assert 0 < cap < wanted  # thick enough to be capped
    assert cap == pytest.approx(_cap_by_folding(cp, thickness, wanted), abs=1e-10)
    ok = panel_solids(cp, fold_angles(coeff, [cap])[0], thickness)
    over = panel_solids(cp, fold_angles(coeff, [cap + 1e-6])[0], thickness)
    assert not narrow_panels(ok).any() and narrow_panels(over).any()


def test_round_off_in_the_crease_pattern_folds_and_a_real_contradiction_is_refused():
    cp = _tessellation(samples=60, widths=(3.0, 3.0, 3.0))
    size = np.ptp(cp.vertices_2d, axis=0).max()
    rng = np.random.default_rng(7)
    noisy = replace(
        cp, vertices_2d=cp.vertices_2d + rng.normal(0, 1e-11 * size, cp.vertices_2d.shape)
    )
    folded = fold_motion(noisy, np.sign(cp.fold_angle[cp.driver_edge]) * ANGLES)
    assert folded.closure_error.max() < 1e-8 * size
    # one interior vertex moved by a percent of a panel: its faces no longer close
    topo = topology(cp.faces, cp.n_vertices)
    inner = np.nonzero(topo.interior_vertex)[0]
    v = inner[len(inner) // 2]
    edge = np.linalg.norm(np.diff(cp.vertices_2d[cp.faces[:, :2]], axis=1), axis=-1).min()
    moved = cp.vertices_2d.copy()
    moved[v] += 0.01 * edge * np.array([0.6, 0.8])
    with pytest.raises(KinematicsError, match="contradict"):
        fold_motion(replace(cp, vertices_2d=moved), ANGLES[:1])


def _sheet_folds_scaled(cp, sheet: int, factor: float):
    """``cp`` with every ``tan(rho / 2)`` of one sheet times ``factor``: each sheet is still
    a mechanism of its own (the degree-4 relations are homogeneous), but no longer the
    others' match."""
    on = np.isin(cp.edges, np.unique(cp.faces[cp.face_sheet == sheet])).all(axis=1)
    rho = cp.fold_angle.copy()
    rho[on] = 2 * np.arctan(factor * np.tan(rho[on] / 2))
    return replace(cp, fold_angle=rho)


@pytest.mark.parametrize("seed", range(3))
def test_glued_sheets_that_fold_unequally_are_refused_and_round_off_is_not(seed):
    rng = np.random.default_rng(seed)
    points = random_spiral_bspline(seed, samples=16)
    fold = np.radians(rng.uniform(50, 130))
    cp = build_cellular(points, fold, 1, (2, 2), 3.0, 3.0).cp
    sheet = int(rng.integers(1, cp.n_sheets))
    angles = np.sign(cp.fold_angle[cp.driver_edge]) * ANGLES
    with pytest.raises(KinematicsError, match=f"sheet {sheet} folds .* equal folds"):
        fold_structure(_sheet_folds_scaled(cp, sheet, 1.0 + 1e-4), angles)
    # far below the vertex relations' tolerance: folds, and stays glued to round-off
    folded = fold_structure(_sheet_folds_scaled(cp, sheet, 1.0 + 1e-8), angles)
    states = folded.motion.vertices
    gap = np.linalg.norm(states[:, cp.glue[:, 0]] - states[:, cp.glue[:, 1]], axis=-1)
    assert gap.max() < 1e-9 * np.ptp(cp.vertices_3d, axis=0).max()


def test_a_long_tessellation_stays_rigid_to_round_off():
    """Three hundred faces deep from the driver: every face rigid, every fold as computed.

    A crease pattern developed from a 3D mesh is itself flat-foldable only to round-off (its
    Kawasaki residual, 2e-13 rad here); no motion of its faces can close better than that.
    What the motion adds along its own tree of faces (5e-11 rad) must stay far within the
    checks' limit (composing along the tree with the first face's vertices and propagated
    coefficients gave 200 to 300 times the old, tree-developed pattern's 4e-12).
    """
    cp = _tessellation(samples=600, widths=(1.0, 1.0, 1.0))
    topo = topology(cp.faces, cp.n_vertices)
    folded = fold_motion(cp, np.sign(cp.fold_angle[cp.driver_edge]) * ANGLES)
    motion = folded.motion
    size = np.ptp(cp.vertices_3d, axis=0).max()
    own = np.abs(kawasaki_errors(vertex_stars(cp.vertices_2d, topo).sectors)).max()
    mismatch = np.abs(signed_fold_angles(motion.vertices, cp.faces, topo) - motion.fold_angle)
    defect = np.abs(angle_defects(motion.vertices, cp.faces, topo))
    assert folded.closure_error.max() < 1e-9 * size
    assert isometry_errors(motion.vertices, cp.vertices_2d, cp.faces).max() < 1e-9
    assert mismatch.max() < 1e-9
    assert own < 1e-12
    limit = TOLERANCES["max_angle_defect_deg"] * tolerance_scale(
        cp.vertices_2d, motion.vertices, cp.faces
    )
    assert max(mismatch.max(), defect.max()) < 1e-2 * np.radians(limit)


@pytest.mark.parametrize("enabled", [True, False])
def test_read_fold_text_parses_as_json_and_restores_the_collector(enabled):
    text = json.dumps({"vertices_coords": [[0.5, 1.0], [2.0, 3.25]], "file_frames": [{}]})
    was = gc.isenabled()
    try:
        (gc.enable if enabled else gc.disable)()
        assert read_fold_text(text) == json.loads(text)
        assert gc.isenabled() == enabled
        with pytest.raises(json.JSONDecodeError):
            read_fold_text(text[:-1])
        assert gc.isenabled() == enabled
    finally:
        (gc.enable if was else gc.disable)()


def test_normal_matrix_is_the_sparse_product_of_the_relations():
    """``_normal_matrix`` builds ``J^T J`` from the pairs: the very arrays of the product."""
    from scipy.sparse import coo_matrix

    from fabgen.kinematics.degree4 import _normal_matrix

    rng = np.random.default_rng(7)
    n, m = 40, 300
    ca, cb = rng.integers(-1, n, m), rng.integers(-1, n, m)
    same = ca == cb
    cb[same] = (cb[same] + 2) % n  # relations join two different unknowns
    rows = np.arange(m)
    kb, ka = cb >= 0, ca >= 0
    jac = coo_matrix(
        (
            np.concatenate([np.ones(kb.sum()), -np.ones(ka.sum())]),
            (np.concatenate([rows[kb], rows[ka]]), np.concatenate([cb[kb], ca[ka]])),
        ),
        shape=(m, n),
    ).tocsc()
    want = (jac.T @ jac).tocsc()
    got = _normal_matrix(ca, cb, n)
    assert got.has_canonical_format and want.has_canonical_format
    for attr in ("indptr", "indices", "data"):
        assert np.array_equal(getattr(got, attr), getattr(want, attr)), attr


def test_creases_of_a_star_the_driver_never_reaches_are_named_lowest_first():
    """Two stars sharing no crease: the second one's creases are not driven; edge 5 first."""
    from fabgen.kinematics.degree4 import Degree4Stars, fold_coefficients

    sectors = np.tile([1.0, 2.0, np.pi - 1.0, np.pi - 2.0], (2, 1))
    stars = Degree4Stars(np.array([0, 1]), np.array([[0, 1, 2, 3], [7, 5, 6, 8]]), sectors)
    designed = np.array([0.5, -0.3, 0.5, 0.3, 0.0, -0.3, 0.5, 0.5, 0.3])
    with pytest.raises(KinematicsError, match="edge 5 is not driven by the motion of edge 0"):
        fold_coefficients(stars, designed, 0, 9)
