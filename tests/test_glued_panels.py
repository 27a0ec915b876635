"""Thick panels of glued sheets (cylinders, cellular blocks): room at every glue line.

The construction (docs/thick_glued_panels.md) on blocks nobody picked: helices of random
radius, pitch and length, cylinders and cellular blocks of random cell counts, widths and fold
angles. Panels of glued sheets must never overlap, from the designed state to the fold they
are trimmed for, and must touch where the construction says they do: a side alone in a wedge
narrower than 90 degrees is cut back to the neighbour's front, and lies on it at the wedge's
smallest angle.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from fabgen.config import load_config
from fabgen.fabrication.glue import UNFOLD_FLOOR_DEG, glue_sides, side_wedges
from fabgen.fabrication.interference import panel_manifolds, panel_pairs, sweep
from fabgen.fabrication.made import made_panels
from fabgen.fabrication.panels import (
    face_transforms,
    narrow_panels,
    panel_solids,
    place_panels,
    trim_cap,
)
from fabgen.geometry.curves import helix_chords, helix_points
from fabgen.geometry.errors import GeometryError
from fabgen.geometry.patterns import build_cellular
from fabgen.kinematics.assembly import fold_angles, motion_solver, structure_coefficients
from fabgen.pipeline import build

MARGIN = math.radians(0.5)  # as the pipeline trims
MAX_FOLD = math.radians(170.0)


def _block(seed: int, fold_range: tuple[float, float] = (55.0, 130.0), kind: str | None = None):
    """A cylinder or cellular block (even seeds cylinders, odd ones cellular, unless
    ``kind`` says) on a random helix that builds, and panels that reach past its designed
    state: ``(cp, panels, cap, thickness)``."""
    rng = np.random.default_rng(seed)
    kind = kind or ("cylinder" if seed % 2 == 0 else "cellular")
    for _ in range(50):
        radius = rng.uniform(40, 120)
        pitch = rng.choice([-1, 1]) * rng.uniform(20, 200)
        turns, samples = rng.uniform(0.3, 0.7), int(rng.integers(16, 29))
        cells = (1, 1)
        while kind == "cellular" and cells == (1, 1):
            cells = tuple(int(c) for c in rng.integers(1, 4, 2))
        wa, wb = rng.uniform(0.06, 0.14, 2) * radius
        fold = math.radians(rng.uniform(*fold_range))
        side = int(rng.choice([-1, 1]))
        points = helix_points(radius, pitch, turns, samples)
        tangents = helix_chords(radius, pitch, turns, samples)
        try:
            cp = build_cellular(points, fold, side, cells, wa, wb, tangents).cp
        except GeometryError:
            continue
        designed = abs(float(cp.fold_angle[cp.driver_edge]))
        thickness = 0.12 * min(wa, wb)
        for _ in range(6):  # thinner until the panels reach past the designed state
            panels, cap = made_panels(cp, thickness, 0.0, MAX_FOLD, MARGIN)
            if cap > designed + math.radians(2):
                return cp, panels, cap, thickness
            thickness /= 2
    raise AssertionError(f"seed {seed}: no block built")


def _states(cp, cap: float, n: int = 5, low: float | None = None):
    """Driver folds from ``low`` (the designed state if None) to ``cap``, the designed state
    first, and the vertices there."""
    designed = abs(float(cp.fold_angle[cp.driver_edge]))
    start = designed if low is None or not np.isfinite(low) else low
    angles = np.concatenate([[designed], np.linspace(start, cap, n)])
    states = np.concatenate([cp.vertices_3d[None], motion_solver(cp)(angles[1:]).vertices])
    return angles, states


def _glue(cp):
    """The glue sides as :func:`made_panels` samples them."""
    return glue_sides(cp, motion_solver(cp), MAX_FOLD, low=math.radians(UNFOLD_FLOOR_DEG))


def _glued_pairs(cp) -> np.ndarray:
    """Pairs of faces of different sheets that share a point of the folded structure."""
    touching = panel_pairs(cp).touching
    return touching[cp.face_sheet[touching[:, 0]] != cp.face_sheet[touching[:, 1]]]


SEEDS = range(6)


@pytest.mark.parametrize("seed", SEEDS)
def test_glued_panels_never_overlap_over_the_folds_they_are_cut_for(seed):
    """From the flattest fold the glue sides are cut for (down from the design as far as the
    panels allow) to the trim fold, no two panels of different sheets overlap."""
    cp, panels, cap, thickness = _block(seed)
    assert panels.glue_low <= abs(cp.fold_angle[cp.driver_edge]) + 1e-12
    angles, states = _states(cp, cap, 6, panels.glue_low)
    rot, t = face_transforms(cp.vertices_2d, cp.faces, states)
    placed = place_panels(panels, rot, t)
    pairs = _glued_pairs(cp)
    assert len(pairs), "a glued block has panels of different sheets meeting"
    worst = 0.0
    for s in range(len(angles)):
        solids = panel_manifolds(placed[s])
        vol = [(solids[a] ^ solids[b]).volume() for a, b in pairs]
        worst = max(worst, max(vol))
    assert worst <= 1e-6 * thickness**3, f"glued panels overlap by {worst:.3g} mm^3"


@pytest.mark.parametrize("seed", SEEDS)
def test_no_glue_wedge_holds_two_sheets(seed):
    """The sheets' backs are chosen so that wherever a glue line closes (a wedge under 180
    degrees between panels of two sheets) only one of them puts its thickness in it; a
    cylinder's glue lines do not close on its thickness at all (it is all outside)."""
    cp, _, cap, _ = _block(seed)
    glue = glue_sides(cp, motion_solver(cp), cap)
    closing = glue.wedge < np.pi - 1e-9
    if cp.n_sheets == 2:  # the cylinder
        assert not closing.any()
        return
    assert closing[0].any(), "a block has glue lines that close"
    assert not glue.shared[closing[0]].any()


@pytest.mark.parametrize("seed", SEEDS)
def test_sides_alone_in_a_narrow_wedge_reach_the_neighbours_front(seed):
    """Below 90 degrees a side alone in its wedge is cut back towards the plane of the panel
    across it, short of it by the tilt of the panels beyond that one's end creases: in the
    state it is cut for (where wedge less tilt is smallest), its front edge lies on the glue
    line and its back edge ``t sin(tilt) / sin(wedge - tilt)`` in front of the neighbour's
    front."""
    cp, panels, cap, thickness = _block(seed, (55.0, 85.0), "cellular")
    glue = _glue(cp)
    cut = panels.glue_wedge[glue.face, glue.side]  # the wedge each side is cut for
    claims = np.flatnonzero(~glue.shared & (cut < np.pi / 2 - 1e-6))
    assert len(claims), "a block folded under 90 degrees has narrow glue wedges"
    room = glue.wedge - glue.tilt
    where = np.argmin(np.abs(room[:, claims] - cut[claims]), axis=0)  # the state it is cut for
    assert np.abs(room[where, claims] - cut[claims]).max() < 1e-12
    size = float(np.ptp(cp.vertices_3d, axis=0).max())
    checked = 0
    for s in np.unique(where):
        here = claims[where == s]
        a = glue.angles[s]
        states = cp.vertices_3d[None] if s == 0 else motion_solver(cp)([a]).vertices
        rot, t = face_transforms(cp.vertices_2d, cp.faces, states)
        placed = place_panels(panels, rot, t)[0]
        f, j, g = glue.face[here], glue.side[here], glue.neighbour[here]
        normal, on = rot[0, g, :, 2], placed[g, 0]  # the neighbour's front plane
        alpha, tilt = glue.wedge[s, here], glue.tilt[s, here]
        want = thickness * np.sin(tilt) / np.sin(alpha - tilt)
        for corner in (4 + j, 4 + (j + 1) % 4):  # the back edge
            gap = np.abs(np.einsum("ki,ki->k", placed[f, corner] - on, normal))
            assert np.abs(gap - want).max() <= 1e-9 * size, f"{np.abs(gap - want).max():.3g}"
        for corner in (j, (j + 1) % 4):  # the front edge, on the glue line
            gap = np.einsum("ki,ki->k", placed[f, corner] - on, normal)
            assert np.abs(gap).max() <= 1e-9 * size
        checked += len(here)
    assert checked == len(claims)


@pytest.mark.parametrize("seed", SEEDS[:3])
def test_the_sweep_counts_glue_contact_as_free_and_overlap_as_collision(seed):
    """Made panels: no glued pair collides in the sweep, though narrow wedges make them
    touch. The same panels without the glue room collide across the glue at the design."""
    cp, panels, cap, thickness = _block(seed, (55.0, 85.0), "cellular")
    angles, states = _states(cp, cap, 4)
    rot, t = face_transforms(cp.vertices_2d, cp.faces, states)
    designed = float(angles[0])
    glued = {tuple(p) for p in _glued_pairs(cp).tolist()}
    made = sweep(panels, cp, rot, t, angles, designed_angle=designed)
    assert not glued & {tuple(p) for p in made.colliding_pairs[:, 1:].tolist()}
    coeff = float(np.sign(cp.fold_angle[cp.driver_edge])) * structure_coefficients(cp)
    bare = panel_solids(cp, fold_angles(coeff, [cap])[0], thickness, 0.0)
    at_design = sweep(bare, cp, rot[:1], t[:1], angles[:1], designed_angle=designed)
    hit = {tuple(p) for p in at_design.colliding_pairs[:, 1:].tolist()}
    assert hit & glued, "untrimmed sides on glue lines must be seen to overlap"


def test_wedges_of_a_crease_are_its_fold():
    """Around a crease alone the wedge on the back is pi - |rho| at a mountain and pi + |rho|
    at a valley, shared by its two panels: the crease trim's rule is this rule."""
    cp, _, _, _ = _block(7)
    rot, _ = face_transforms(cp.vertices_2d, cp.faces, cp.vertices_3d[None])
    wedge, nb, _, shared = side_wedges(cp, rot)
    from fabgen.geometry.mesh import topology

    topo = topology(cp.faces, cp.n_vertices)
    e = topo.face_edges
    same = (nb[0] >= 0) & (cp.face_sheet[np.maximum(nb[0], 0)] == cp.face_sheet[:, None])
    crease = topo.interior_edge[e] & same
    rho = cp.fold_angle[e]
    want = np.where(rho < 0, np.pi - np.abs(rho), np.pi + np.abs(rho))
    assert crease.sum() > 10
    assert np.abs(wedge[0][crease] - want[crease]).max() < 1e-9
    assert shared[0][crease].all()


@pytest.mark.parametrize(
    "config", ["configs/helix_cellular.yaml", "configs/helix_cylinder.yaml", "cellular", "cylinder"]
)
def test_glued_examples_and_starters_are_free_at_their_design(config, tmp_path):
    """Issue 14: the gallery's block collided in every state, the cellular starter at its
    design. Through ``make`` (3 mm panels, as shipped): the designed state lies inside the
    collision-free range, and no glued pair ends it above the design."""
    from pathlib import Path

    from fabgen.cli import main
    from fabgen.config import load_config
    from fabgen.pipeline import build

    root = Path(__file__).parents[1]
    path = root / config
    if not config.endswith(".yaml"):  # a starter of `fabgen new`
        path = tmp_path / f"{config}.yaml"
        assert main(["new", config, str(path)]) == 0
    out = tmp_path / "out"
    assert main(["make", str(path), "-o", str(out), "-q", "--formats", "json,stl"]) == 0
    report = json.loads((out / "report.json").read_text(encoding="utf-8"))
    assert report["designed_state_collides"] is False
    lo, hi = report["collision_free_range_deg"]
    assert lo < report["fold_angle_deg"] < hi
    cp = build(load_config(path)).cp
    assert cp.n_sheets >= 2
    glued = {tuple(p) for p in _glued_pairs(cp).tolist()}
    # folding on from the design the glue room holds (below it the glue wedges close: the
    # range ends there, docs/thick_glued_panels.md)
    hit = report["first_collision"]["above"]
    assert hit is None or tuple(sorted(hit["faces"])) not in glued, hit


@pytest.mark.parametrize("seed", SEEDS[:2])
def test_panels_too_thick_for_the_glue_room_are_made_and_seen_to_collide(seed):
    """Where the design's own glue wedges want more room than a panel has, no panel of
    that thickness fits: made_panels still gives valid solids (the verdict's thickness
    search sweeps them), and the sweep finds the designed state colliding."""
    from fabgen.fabrication.panels import degenerate_panels

    cp, _, _, thickness = _block(seed, (55.0, 65.0), "cellular")
    thick = 40 * thickness
    panels, cap = made_panels(cp, thick, 0.0, MAX_FOLD, MARGIN)
    assert np.isnan(panels.glue_low) and np.isnan(panels.glue_wedge).all()  # made without
    assert not degenerate_panels(panels).any()
    panel_manifolds(panels.vertices)  # raises on an invalid solid
    rot, t = face_transforms(cp.vertices_2d, cp.faces, cp.vertices_3d[None])
    designed = abs(float(cp.fold_angle[cp.driver_edge]))
    result = sweep(panels, cp, rot, t, np.array([designed]), designed_angle=designed)
    assert result.collides[0]


def test_face_transforms_is_kabsch_in_closed_form():
    """The closed form equals the SVD least-squares fit (Kabsch), on faces moved rigidly
    and on faces moved with noise (not rigid), and is a proper rotation."""
    rng = np.random.default_rng(7)
    v2 = np.array([[0.0, 0.0], [3.0, 0.2], [3.4, 1.1], [-0.3, 1.0], [5.0, 0.5], [4.0, 1.6]])
    faces = np.array([[0, 1, 2, 3], [1, 4, 5, 2]])
    flat = np.column_stack([v2, np.zeros(len(v2))])
    q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    q *= np.sign(np.linalg.det(q))
    states = np.stack([flat @ q.T + 50.0, flat @ q.T + rng.normal(scale=0.05, size=flat.shape)])
    rot, t = face_transforms(v2, faces, states)
    src = flat[faces]
    for s in range(2):
        for f in range(2):
            a, b = src[f] - src[f].mean(0), states[s, faces[f]] - states[s, faces[f]].mean(0)
            u, _, vt = np.linalg.svd(a.T @ b)
            d = np.sign(np.linalg.det(vt.T @ u.T))
            want = vt.T @ np.diag([1.0, 1.0, d]) @ u.T
            assert np.allclose(rot[s, f], want, atol=1e-12)
            assert np.allclose(t[s, f], states[s, faces[f]].mean(0) - want @ src[f].mean(0))
    assert np.allclose(np.linalg.det(rot), 1.0)
    assert np.allclose(rot[0] @ flat[faces][0].T + t[0, 0][:, None], states[0, faces[0]].T)


@pytest.mark.parametrize("thickness, gap", [(3.0, 0.0), (2.0, 0.4), (5.0, 0.2)])
def test_trim_cap_equals_the_bisection_on_every_panel(thickness, gap):
    """The cap, bisected on the panels that still fail only, is the plain bisection's on
    every panel (setbacks grow with the fold), and its panels fit while just above do not."""
    cp = build(load_config("configs/helix_strip.yaml")).cp
    coeff = np.sign(cp.fold_angle[cp.driver_edge]) * structure_coefficients(cp)

    def fits(angle):
        fold = 2 * np.arctan(coeff * np.tan(angle / 2))
        return not narrow_panels(panel_solids(cp, fold, thickness, gap)).any()

    top = np.radians(178)
    lo, hi = 0.0, top
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if fits(mid) else (lo, mid)
    cap = trim_cap(cp, coeff, thickness, gap, top)
    assert cap == (top if fits(top) else lo)
    assert fits(cap) and (cap == top or not fits(cap + 1e-9))
