"""Ribbon frames and V rulings against the smooth theory (docs/geometry.md §3 and §4)."""

from __future__ import annotations

import numpy as np
import pytest
from geometry_cases import random_spiral_bspline

from fabgen.geometry.curves import helix_points
from fabgen.geometry.ribbon import (
    _alternation,
    _perpendicular,
    _propagate,
    _ruling_angles,
    edge_tangents,
    ribbon_frames,
    ruling_alternation,
)
from fabgen.geometry.strip import StripLayout, build_strip


def _helix(r: float, c: float, turns: float, n: int) -> np.ndarray:
    """``(r cos t, r sin t, c t)``: the parametrisation of the smooth formulas."""
    return helix_points(r, 2 * np.pi * c, turns, n)


@pytest.mark.parametrize("r, c", [(1.0, 0.3), (2.0, 0.5), (1.0, -0.8)])
def test_helix_ribbon_rulings_do_not_alternate_and_converge(r, c):
    kappa, tau = r / (r**2 + c**2), c / (r**2 + c**2)
    limit = np.degrees(np.arctan2(kappa, abs(tau)))
    errors = []
    for n in (40, 80, 160):
        frames = ribbon_frames(_helix(r, c, 1.0, n))
        angles = np.degrees(_ruling_angles(frames.T, frames.N))
        angles = np.where(angles > 90, 180 - angles, angles)
        assert np.ptp(angles) < 1e-6  # no period-2 alternation
        errors.append(abs(angles.mean() - limit))
    assert errors[2] < 0.01
    assert errors[0] / errors[1] > 3.5 and errors[1] / errors[2] > 3.5  # second order


def test_forward_difference_seed_alternates_and_ours_does_not():
    points = _helix(1.0, 0.3, 1.0, 40)
    T = edge_tangents(points)
    naive = _propagate(T, 0, _perpendicular(T[0], T[1] - T[0])[None])[0]
    angles = np.degrees(_ruling_angles(T, naive))
    assert np.ptp(angles) > 20  # the trap of a literal reading: 90, 59, 90, 59, ...
    assert _alternation(T, ribbon_frames(points).N) < 1e-12


def test_alternation_is_minimised_on_a_twisted_bspline():
    points = random_spiral_bspline(2, samples=80)
    T = edge_tangents(points)
    ours = ribbon_frames(points)
    seed = ours.seed_edge
    central = _propagate(T, seed, _perpendicular(T[seed], T[seed + 1] - T[seed - 1])[None])[0]
    assert _alternation(T, ours.N) <= _alternation(T, central)
    # the frames are orthonormal and each ruling lies in both quads beside it
    assert np.allclose(np.einsum("ij,ij->i", ours.T, ours.N), 0, atol=1e-12)
    assert np.allclose(np.linalg.norm(ours.N, axis=1), 1, atol=1e-12)


def test_cubic_bspline_rulings_alternate_at_knots_and_quintic_ones_converge():
    """A cubic B-spline's torsion jumps at its knots and excites the alternating mode, which
    the recursion carries on undamped; with degree 5 the torsion is smooth and the swing
    vanishes as the sampling grows."""
    swings = {}
    for degree in (3, 5):
        for n in (50, 200):
            frames = ribbon_frames(random_spiral_bspline(9, samples=n, degree=degree))
            swings[degree, n] = ruling_alternation(frames)[0]
    assert swings[3, 50] > 20 and swings[3, 200] > 20
    assert swings[5, 200] < swings[5, 50] / 3
    assert swings[5, 200] < 1.0


def _crease_pattern_ruling_angles(points: np.ndarray, fold: float):
    """Angles in the crease pattern between each ruling and the crease edges either side."""
    cp, _ = build_strip(points, fold, 0.1, 1)
    layout = StripLayout(len(points) - 1)
    v = cp.vertices_2d
    p = v[layout.crease]
    j = np.arange(1, layout.m)
    before, after = p[j] - p[j - 1], p[j + 1] - p[j]
    out = []
    for row in (layout.left, layout.right):
        u = v[row[j]] - p[j]
        for e in (before, after):
            cos = (
                np.einsum("ij,ij->i", u, e) / np.linalg.norm(u, axis=1) / np.linalg.norm(e, axis=1)
            )
            out.append(np.degrees(np.arccos(cos)))
    return out


def test_rulings_reflect_at_the_crease_and_meet_fuchs_tabachnikov():
    # helix r = 1, c = 0.3, alpha = 0.8: cot(beta) = tau / (kappa sin(alpha)) gives 67.305 deg
    r, c, alpha = 1.0, 0.3, 0.8
    kappa, tau = r / (r**2 + c**2), c / (r**2 + c**2)
    theory = np.degrees(np.arctan2(kappa * np.sin(alpha), tau))
    assert theory == pytest.approx(67.305, abs=1e-3)
    expected = {80: (65.80, 68.80), 320: (66.93, 67.68)}  # the helix of docs/geometry.md §4.2
    widths = []
    for n in (80, 320):
        left_prev, left_next, right_prev, right_next = _crease_pattern_ruling_angles(
            _helix(r, c, 1.0, n), 2 * alpha
        )
        # at every vertex the two rulings reflect at the crease
        assert np.abs(left_prev - right_next).max() < 1e-9
        assert np.abs(left_next - right_prev).max() < 1e-9
        lo, hi = left_next.mean(), left_prev.mean()
        assert lo < theory < hi  # the discrete angles bracket the smooth limit
        assert (lo, hi) == pytest.approx(expected[n], abs=0.006)
        assert np.ptp(left_prev) < 1e-5  # constant along the helix
        widths.append(hi - lo)
    assert widths[0] / widths[1] == pytest.approx(4.0, rel=0.05)  # converging like 1/n


def test_crease_curvature_in_the_sheet_is_kappa_cos_alpha():
    r, c, alpha, n = 1.0, 0.3, 0.7, 400
    kappa = r / (r**2 + c**2)
    cp, _ = build_strip(_helix(r, c, 1.0, n), 2 * alpha, 1e-3, 1)
    crease = cp.vertices_2d[StripLayout(n).crease]
    d = np.diff(crease, axis=0)
    turn = np.diff(np.unwrap(np.arctan2(d[:, 1], d[:, 0])))
    h = np.linalg.norm(d, axis=1)
    kappa_2d = np.abs(turn) / (0.5 * (h[1:] + h[:-1]))
    assert kappa_2d.mean() == pytest.approx(kappa * np.cos(alpha), rel=1e-3)


@pytest.mark.parametrize("turn", [1e-3, 1e-6, 1e-9, 1e-11])
def test_the_vertex_mirror_swaps_tangents_at_any_turn(turn):
    """The frame is carried by the mirror that swaps the tangents: to round-off however small
    the turn (built from ``unit(T' - T)`` it would miss by eps / turn)."""
    from fabgen.geometry.ribbon import vertex_mirror

    rng = np.random.default_rng(7)
    t0 = rng.normal(size=3)
    t0 /= np.linalg.norm(t0)
    axis = np.cross(t0, rng.normal(size=3))
    axis /= np.linalg.norm(axis)
    t1 = np.cos(turn) * t0 + np.sin(turn) * np.cross(axis, t0)
    t1 /= np.linalg.norm(t1)
    assert np.linalg.norm(vertex_mirror(t0, t1, t0) - t1) < 1e-15
    v = rng.normal(size=(5, 3))
    back = vertex_mirror(t0, t1, vertex_mirror(t0, t1, v))  # an involution, and orthogonal
    assert np.abs(back - v).max() < 1e-14
    mirrored = vertex_mirror(t0, t1, v)
    assert np.allclose(np.linalg.norm(mirrored, axis=1), np.linalg.norm(v, axis=1), atol=1e-14)


@pytest.mark.parametrize("turn", [1e-6, 1e-9])
def test_a_nearly_straight_twisted_strip_is_developable_and_flat_foldable(turn):
    """Vertices that turn by ``turn`` rad, the turning plane twisting along the curve: every
    crease vertex sums to 2 pi and meets Kawasaki to round-off (docs/geometry.md §4.1)."""
    from fabgen.geometry.checks import angle_defects, kawasaki_errors
    from fabgen.geometry.mesh import topology
    from fabgen.kinematics.degree4 import vertex_stars

    def rotate(v: np.ndarray, axis: np.ndarray, angle: float) -> np.ndarray:
        return v * np.cos(angle) + np.cross(axis, v) * np.sin(angle)  # axis _|_ v

    t, b = np.array([1.0, 0.0, 0.0]), np.array([0.0, 0.0, 1.0])
    points = [np.zeros(3)]
    for _ in range(12):
        points.append(points[-1] + 10.0 * t)
        b = rotate(b, t, 0.4 * turn)  # torsion below curvature: the rulings stand clear
        t = rotate(t, b, turn)
        t /= np.linalg.norm(t)
        b -= (b @ t) * t
        b /= np.linalg.norm(b)
    points = np.array(points)
    cp, _ = build_strip(points, np.pi / 2, 4.0, 1)
    topo = topology(cp.faces, cp.n_vertices)
    assert np.abs(angle_defects(cp.vertices_3d, cp.faces, topo)).max() < 1e-12
    stars = vertex_stars(cp.vertices_2d, topo)
    assert np.abs(kawasaki_errors(stars.sectors)).max() < 1e-12
