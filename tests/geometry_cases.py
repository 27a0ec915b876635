"""Curves made up for the geometry tests: helices, twisted B-splines, explicit polylines."""

from __future__ import annotations

import numpy as np

from fabgen.geometry.curves import bspline_points, helix_points


def random_helix(seed: int, samples: int = 40) -> tuple[np.ndarray, dict]:
    rng = np.random.default_rng(seed)
    radius = rng.uniform(30, 90)
    pitch = rng.uniform(-120, 120)
    turns = rng.uniform(0.4, 1.2)
    params = {"radius": radius, "pitch": pitch, "turns": turns}
    return helix_points(radius, pitch, turns, samples), params


def random_spiral_control_points(seed: int) -> np.ndarray:
    """Control points ``(8, 3)`` on a randomly perturbed rising spiral (no inflection: the
    method needs curvature along the whole curve)."""
    rng = np.random.default_rng(seed)
    k = 8
    angle = np.cumsum(rng.uniform(0.6, 0.9, k))
    radius = rng.uniform(50, 80) * (1 + 0.25 * np.sin(np.linspace(0, 3, k) + rng.uniform(0, 6)))
    height = np.cumsum(rng.uniform(5, 20, k))
    return np.column_stack([radius * np.cos(angle), radius * np.sin(angle), height])


def random_spiral_bspline(seed: int, samples: int = 50, degree: int = 5) -> np.ndarray:
    """A B-spline whose curvature and torsion vary; quintic by default, since a cubic one's
    torsion jumps at its knots, which makes the rulings alternate."""
    return bspline_points(random_spiral_control_points(seed), degree, samples)


def explicit_polyline() -> np.ndarray:
    """A coarse hand-made polyline (a conical spiral evaluated at uneven parameters)."""
    t = np.array([0.0, 0.11, 0.2, 0.33, 0.41, 0.52, 0.6, 0.71, 0.83, 0.9, 1.0])
    r = 90 - 30 * t
    return np.column_stack([r * np.cos(2.5 * t), r * np.sin(2.5 * t), 60 * t + 15 * t**2])


CASES = {
    "helix": lambda: random_helix(3)[0],
    "helix_left_handed": lambda: random_helix(11)[0],
    "bspline": lambda: random_spiral_bspline(5),
    "bspline_b": lambda: random_spiral_bspline(8),
    "polyline": explicit_polyline,
}
