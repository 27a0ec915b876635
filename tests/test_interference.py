"""Interference of thick panels over the motion: conservative, complete, and measured."""

from __future__ import annotations

import json

import manifold3d as m3
import numpy as np
import pytest

from fabgen.config import load_config
from fabgen.fabrication.interference import (
    CONTACT_RULE,
    InterferenceResult,
    box_pairs,
    contact_tolerance,
    face_axis_overlap,
    hinge_fold_angles,
    overlap_bounds,
    panel_pairs,
    separated,
    sweep,
    sweep_motion,
    to_report,
)
from fabgen.fabrication.interference.broad import _grid_box_pairs
from fabgen.fabrication.panels import (
    HEX_TRIANGLES,
    PanelSolids,
    face_transforms,
    panel_solids,
    place_panels,
    trim_cap,
)
from fabgen.geometry.curves import helix_points
from fabgen.geometry.mesh import CreasePattern, edges_of_faces
from fabgen.geometry.strip import build_strip
from fabgen.kinematics.assembly import fold_angles, fold_structure, structure_coefficients
from fabgen.pipeline import build

TOL_VOLUME = 1e-3  # mm^3
SWEEP = np.radians(np.linspace(2, 178, 48))
REPORT_KEYS = {
    "collision_free_range_deg",
    "first_collision",
    "min_clearance_mm",
    "interference_states_deg",
    "colliding_pairs",
    "folded_extent_mm",
    "folded_volume_cm3",
}


def _sign(cp: CreasePattern) -> float:
    return float(np.sign(cp.fold_angle[cp.driver_edge]))


def _panels(cp: CreasePattern, thickness: float) -> PanelSolids:
    coeff = _sign(cp) * structure_coefficients(cp)
    cap = trim_cap(cp, coeff, thickness, 0.0, np.radians(170))
    return panel_solids(cp, fold_angles(coeff, [cap])[0], thickness, 0.0)


def _sweep(cp: CreasePattern, thickness: float, angles: np.ndarray = SWEEP):
    panels = _panels(cp, thickness)
    motion = fold_structure(cp, _sign(cp) * angles).motion
    rot, t = face_transforms(cp.vertices_2d, cp.faces, motion.vertices)
    designed = abs(cp.fold_angle[cp.driver_edge])
    res = sweep(panels, cp, rot, t, angles, tol_volume=TOL_VOLUME, designed_angle=designed)
    return res, panels, motion, rot, t


def _tight_strip(samples: int = 24) -> CreasePattern:
    cp, _ = build_strip(helix_points(15, 20, 1.5, samples), np.radians(90), 20, 1)
    return cp


@pytest.fixture(scope="module", params=["helix_strip", "helix_zigzag"])
def example(request):
    cp = build(load_config(f"configs/{request.param}.yaml")).cp
    res, panels, motion, rot, t = _sweep(cp, 3.0)
    return request.param, cp, res, panels, motion, rot


# --- independent tools: no code shared with the sweep beyond panel_solids ---


def _frames_placement(cp: CreasePattern, panels: PanelSolids, states: np.ndarray) -> np.ndarray:
    """Panels placed by face frames (Gram-Schmidt on each face's first corner), not Kabsch."""

    def frame(p0, p1, p3):
        u = p1 - p0
        u = u / np.linalg.norm(u, axis=-1, keepdims=True)
        w = p3 - p0
        w = w - np.sum(w * u, axis=-1, keepdims=True) * u
        w = w / np.linalg.norm(w, axis=-1, keepdims=True)
        return np.stack([u, w, np.cross(u, w)], axis=-1)  # columns

    flat = np.concatenate([cp.vertices_2d, np.zeros((cp.n_vertices, 1))], axis=1)[cp.faces]
    f_cp = frame(flat[:, 0], flat[:, 1], flat[:, 3])  # (f, 3, 3)
    q = states[:, cp.faces]  # (s, f, 4, 3)
    f_3d = frame(q[:, :, 0], q[:, :, 1], q[:, :, 3])  # (s, f, 3, 3)
    rot = f_3d @ np.swapaxes(f_cp, -1, -2)[None]
    local = panels.vertices - flat[:, :1]
    return np.einsum("sfij,fkj->sfki", rot, local) + q[:, :, :1]


def _edge_sharing(faces: np.ndarray, n: int) -> np.ndarray:
    """``(f, f) bool``: faces with two common vertices."""
    inc = np.zeros((len(faces), n), dtype=int)
    np.put_along_axis(inc, faces, 1, axis=1)
    return (inc @ inc.T) >= 2


def _solid(vertices: np.ndarray) -> m3.Manifold:
    mesh = m3.Mesh64(
        np.ascontiguousarray(vertices, dtype=np.float64), HEX_TRIANGLES.astype(np.uint64)
    )
    return m3.Manifold(mesh)


def _volume(a: np.ndarray, b: np.ndarray) -> float:
    return (_solid(a) ^ _solid(b)).volume()


def _sphere_pairs(placed: np.ndarray) -> np.ndarray:
    """All pairs whose bounding spheres (about the vertex mean) meet, ``(k, 2)``."""
    c = placed.mean(axis=1)
    r = np.linalg.norm(placed - c[:, None], axis=-1).max(axis=1)
    d = np.linalg.norm(c[:, None] - c[None], axis=-1)
    i, j = np.nonzero(np.triu(d <= r[:, None] + r[None] + 1e-9, 1))
    return np.stack([i, j], axis=1)


# --- (a) conservativeness ---


def test_no_overlap_inside_the_reported_range(example):
    """400 states inside the range, placed another way: no non-neighbour pair overlaps."""
    name, cp, res, panels, _, _ = example
    lo, hi = res.collision_free_range_deg
    assert lo <= np.degrees(abs(cp.fold_angle[cp.driver_edge])) <= hi
    angles = np.radians(np.linspace(lo, hi, 400))
    states = fold_structure(cp, _sign(cp) * angles).motion.vertices
    placed = _frames_placement(cp, panels, states)
    hinge = _edge_sharing(cp.faces, cp.n_vertices)
    worst, tested = 0.0, 0
    for s in range(len(angles)):
        for a, b in _sphere_pairs(placed[s]):
            if hinge[a, b]:
                continue
            worst = max(worst, _volume(placed[s, a], placed[s, b]))
            tested += 1
    print(f"{name}: range {lo:.1f}..{hi:.1f} deg, {tested} booleans, worst {worst:.2e} mm^3")
    assert tested > 0
    assert worst <= TOL_VOLUME


def test_hinge_rule_matches_the_solids(example):
    """Inside the range hinge neighbours overlap by nothing; past their trim they do."""
    _, cp, res, panels, _, _ = example
    lo, hi = res.collision_free_range_deg
    angles = np.radians(np.linspace(lo, hi, 40))
    states = fold_structure(cp, _sign(cp) * angles).motion.vertices
    placed = _frames_placement(cp, panels, states)
    pp = panel_pairs(cp)
    worst = max(_volume(placed[s, a], placed[s, b]) for s in range(40) for a, b in pp.hinge)
    assert worst <= TOL_VOLUME
    # the first hinge collision above the range is a real overlap of the two solids
    first = res.first_collision["above"]
    if first is not None and first["kind"] == "hinge":
        a, b = first["faces"]
        states = fold_structure(cp, _sign(cp) * np.radians([first["angle_deg"]])).motion.vertices
        placed = _frames_placement(cp, panels, states)
        assert _volume(placed[0, a], placed[0, b]) > 0.0


def test_range_is_bounded_by_stored_colliding_states(example):
    _, _, res, _, _, _ = example
    lo, hi = res.collision_free_range_deg
    inside = (res.angles_deg >= lo) & (res.angles_deg <= hi)
    assert not res.collides[inside].any()
    above = res.first_collision["above"]
    if above is not None:
        k = int(np.argmin(np.abs(res.angles_deg - above["angle_deg"])))
        assert res.collides[k] and k > 0 and res.angles_deg[k - 1] == pytest.approx(hi)


def test_fold_angles_from_rotations(example):
    _, cp, _, _, motion, rot = example
    assert np.abs(hinge_fold_angles(cp, rot) - motion.fold_angle).max() < 1e-9


def test_report_keys_and_json(example):
    _, _, res, _, _, _ = example
    report = to_report(res)
    assert set(report) == REPORT_KEYS
    json.dumps(report)
    assert len(report["min_clearance_mm"]) == len(SWEEP)
    assert report["folded_volume_cm3"] == pytest.approx(np.prod(report["folded_extent_mm"]) / 1e3)
    # the colliding pairs as plain ints, row for row (state, a, b)
    pairs = report["colliding_pairs"]
    assert pairs == [[int(x) for x in row] for row in res.colliding_pairs]
    assert all(type(x) is int for row in pairs for x in row)


# --- (b) cases that must collide ---


def test_tight_strip_rolls_into_itself():
    res, *_ = _sweep(_tight_strip(), 3.0)
    above = res.first_collision["above"]
    print("tight strip:", res.collision_free_range_deg, res.first_collision)
    assert above is not None and above["angle_deg"] < 178
    # it is the roll that collides (panels of the same side some panels apart), not a hinge
    assert above["kind"] == "overlap" and abs(above["faces"][1] - above["faces"][0]) > 1


def _two_loose_panels(offsets_z: np.ndarray):
    """Two 10 x 10 mm panels 3 mm thick, the second one above the first by each offset."""
    v2 = np.array([[0, 0], [10, 0], [10, 10], [0, 10], [2, 2], [12, 2], [12, 12], [2, 12]], float)
    faces = np.array([[0, 1, 2, 3], [4, 5, 6, 7]])
    edges, _ = edges_of_faces(faces)
    cp = CreasePattern(
        vertices_2d=v2,
        vertices_3d=np.concatenate([v2, np.zeros((8, 1))], axis=1),
        faces=faces,
        edges=edges,
        assignment=np.full(len(edges), "B"),
        fold_angle=np.zeros(len(edges)),
        curve_vertices=[np.array([0, 1])],
        driver_edge=0,
    )
    panels = panel_solids(cp, np.zeros(len(edges)), 3.0, 0.0)
    s = len(offsets_z)
    rot = np.broadcast_to(np.eye(3), (s, 2, 3, 3)).copy()
    t = np.zeros((s, 2, 3))
    t[:, 1, 2] = offsets_z
    return cp, panels, rot, t


def test_panels_forced_through_each_other():
    z = np.array([10.0, 5.0, 3.5, 3.0, 2.0, 0.0, -2.0, -6.5, -12.0])  # panel 1 descends
    cp, panels, rot, t = _two_loose_panels(z)
    angles = np.radians(np.linspace(10, 170, len(z)))
    res = sweep(panels, cp, rot, t, angles, designed_angle=angles[0])
    overlap = np.clip(3.0 - np.abs(z), 0, None) * 8 * 8  # slab depth x 8 x 8 mm overlap
    assert np.array_equal(res.collides, overlap > TOL_VOLUME)
    hit = res.colliding_pairs[:, 0]
    exact = res.overlap_exact
    assert np.allclose(res.overlap_mm3[exact], overlap[hit][exact], atol=1e-9)
    # elsewhere a lower bound proved the collision
    assert np.all(res.overlap_mm3[~exact] > TOL_VOLUME)
    assert np.all(res.overlap_mm3[~exact] <= overlap[hit][~exact] + 1e-9)
    assert exact[hit == np.flatnonzero(res.collides)[0]].all()  # the first collision's state
    gap = np.clip(np.abs(z) - 3.0, 0, None)
    assert np.allclose(res.min_clearance_mm, np.minimum(gap, res.search_length_mm), atol=1e-9)
    assert res.collision_free_range_deg == pytest.approx((10.0, 70.0))  # z = 3 just touches
    assert res.first_collision["above"] == {"angle_deg": 90.0, "faces": [0, 1], "kind": "overlap"}


# --- (c) the broad phase drops nothing ---


def test_box_pairs_equal_brute_force():
    rng = np.random.default_rng(7)
    for _ in range(20):
        lo = rng.uniform(0, 50, (60, 3))
        hi = lo + rng.uniform(0, 12, (60, 3))
        hi[:5] = lo[:5]  # degenerate boxes touch too
        meet = np.all((lo[:, None] <= hi[None]) & (lo[None] <= hi[:, None]), axis=2)
        i, j = np.nonzero(np.triu(meet, 1))
        assert np.array_equal(box_pairs(lo, hi), np.stack([i, j], axis=1))  # k-d tree
        assert np.array_equal(_grid_box_pairs(lo, hi), np.stack([i, j], axis=1))


def test_touching_pairs_equal_brute_force():
    cp = build(load_config("configs/helix_strip.yaml")).cp
    assert len(cp.glue) == 0  # shared vertex ids are shared points
    pp = panel_pairs(cp)
    inc = np.zeros((cp.n_faces, cp.n_vertices), dtype=int)
    np.put_along_axis(inc, cp.faces, 1, axis=1)
    shared = inc @ inc.T
    i, j = np.nonzero(np.triu(shared == 1, 1))  # one vertex in common: not across a hinge
    assert len(i) > 10
    assert np.array_equal(pp.touching, np.stack([i, j], axis=1))
    hi, hj = np.nonzero(np.triu(shared == 2, 1))
    assert {tuple(h) for h in pp.hinge.tolist()} == set(zip(hi.tolist(), hj.tolist(), strict=True))


def test_box_pairs_on_the_grid_with_mixed_sizes():
    rng = np.random.default_rng(11)
    for _ in range(10):
        lo = rng.uniform(-15, 15, (300, 3))
        side = rng.uniform(0.5, 3, (300, 3))
        side[:6] = rng.uniform(40, 120, (6, 3))  # a few boxes spanning many cells
        side[6:20, 1] = 0.0  # flat ones
        lo[20:40] = lo[40:60]  # shared corners (ties on cell borders)
        hi = lo + side
        meet = np.all((lo[:, None] <= hi[None]) & (lo[None] <= hi[:, None]), axis=2)
        i, j = np.nonzero(np.triu(meet, 1))
        assert len(i) > 200
        assert np.array_equal(box_pairs(lo, hi), np.stack([i, j], axis=1))


def _all_pairs_collisions(cp, panels, rot, t, tol: float) -> tuple[set, int]:
    """Every non-hinge pair of every state whose exact volume (manifold3d, all pairs)
    exceeds ``tol``, and how many pairs overlap at all (each of them in a box pair)."""
    placed = place_panels(panels, rot, t)
    hinge = _edge_sharing(cp.faces, cp.n_vertices)
    i, j = np.triu_indices(cp.n_faces, 1)
    keep = ~hinge[i, j]
    found, overlapping = set(), 0
    for s in range(len(placed)):
        lo, hi = placed[s].min(axis=1), placed[s].max(axis=1)
        boxed = {tuple(p) for p in box_pairs(lo, hi)}
        for a, b in zip(i[keep], j[keep], strict=True):
            v = _volume(placed[s, a], placed[s, b])
            if v > 1e-9 * tol:
                overlapping += 1
                assert (a, b) in boxed
            if v > tol:
                found.add((s, int(a), int(b)))
    return found, overlapping


def _swept_pairs(res: InterferenceResult) -> set:
    return {tuple(int(x) for x in row) for row, h in
            zip(res.colliding_pairs, res.hinge_collision, strict=True) if not h}  # fmt: skip


def test_sweep_finds_what_all_pairs_booleans_find():
    cp = _tight_strip(24)
    angles = np.radians(np.linspace(2, 178, 12))
    res, panels, motion, rot, t = _sweep(cp, 3.0, angles)
    found, overlapping = _all_pairs_collisions(cp, panels, rot, t, TOL_VOLUME)
    assert overlapping > 0 and found
    assert _swept_pairs(res) == found


@pytest.mark.parametrize("thickness", [0.6, 1.5])
def test_contact_tolerance_pairs_equal_exact_booleans(thickness):
    """With the default tolerance, which scales with the panels (a cube of a thirtieth of
    the thickness), the sweep finds exactly the pairs whose exact volume exceeds it."""
    cp = _tight_strip(20)
    angles = np.radians(np.linspace(2, 178, 10))
    panels = _panels(cp, thickness)
    motion = fold_structure(cp, _sign(cp) * angles).motion
    rot, t = face_transforms(cp.vertices_2d, cp.faces, motion.vertices)
    designed = abs(cp.fold_angle[cp.driver_edge])
    res = sweep(panels, cp, rot, t, angles, designed_angle=designed)
    tol = contact_tolerance(thickness)
    assert res.tol_volume_mm3 == tol == pytest.approx((thickness / 30) ** 3)
    found, overlapping = _all_pairs_collisions(cp, panels, rot, t, tol)
    assert overlapping > 0 and found
    assert _swept_pairs(res) == found


def test_contact_tolerance_scales_with_the_board():
    assert contact_tolerance(3.0) == pytest.approx(1e-3)
    assert contact_tolerance(0.6) == pytest.approx(1e-3 * 0.2**3)
    assert "thickness / 30" in CONTACT_RULE


def _random_hexahedra(rng: np.random.Generator, k: int) -> np.ndarray:
    """``(k, 8, 3)``: tapered slabs (a random quad, its back set in) randomly rotated."""
    quad = np.array([[0, 0], [8, 0], [8, 6], [0, 6]], float) + rng.uniform(-1, 1, (k, 4, 2))
    inset = 0.2 * (quad - quad.mean(axis=1, keepdims=True))
    front = np.concatenate([quad, np.zeros((k, 4, 1))], axis=2)
    back = np.concatenate([quad - inset, np.full((k, 4, 1), -2.0)], axis=2)
    p = np.concatenate([front, back], axis=1)
    q, _ = np.linalg.qr(rng.normal(size=(k, 3, 3)))
    q *= np.sign(np.linalg.det(q))[:, None, None]  # rotations, not reflections
    return p @ np.swapaxes(q, 1, 2) + rng.uniform(-4, 4, (k, 1, 3))


def test_overlap_bounds_hold_the_exact_volume():
    rng = np.random.default_rng(3)
    pa, pb = _random_hexahedra(rng, 400), _random_hexahedra(rng, 400)
    lower, upper = overlap_bounds(pa, pb)
    exact = np.array([_volume(a, b) for a, b in zip(pa, pb, strict=True)])
    assert np.all(lower >= 0) and np.all(lower <= exact * (1 + 1e-9) + 1e-9)
    assert np.all(upper >= exact * (1 - 1e-9) - 1e-9)
    hit = exact > 1.0
    assert hit.sum() > 50 and np.all(lower[hit] > 0)  # it proves what clearly overlaps
    assert np.median(lower[hit] / exact[hit]) > 0.1
    assert np.median(upper[hit] / exact[hit]) < 10
    # a panel with itself: the two tetrahedra lie in it, its own box holds it
    self_lower, self_upper = overlap_bounds(pa, pa)
    own = np.array([_solid(a).volume() for a in pa])
    assert np.all(self_lower <= own * (1 + 1e-9)) and np.all(self_lower > 0.2 * own)
    assert np.all(self_upper >= own) and np.all(self_upper < 2 * own)
    far = overlap_bounds(pa, pa + [0, 0, 100.0])
    assert np.all(far[0] == 0) and np.all(far[1] == 0)
    # two slabs touching at a corner, overlapping by a sliver: the box proves it small
    corner = pa[:1] + (np.ptp(pa[0], axis=0) - 1e-3)
    lo, up = overlap_bounds(pa[:1], corner)
    assert up[0] < 1e-6 and lo[0] <= _volume(pa[0], corner[0]) <= up[0]


def test_separating_axes_drop_only_pairs_below_the_tolerance():
    rng = np.random.default_rng(5)
    pa, pb = _random_hexahedra(rng, 400), _random_hexahedra(rng, 400)
    exact = np.array([_volume(a, b) for a, b in zip(pa, pb, strict=True)])
    apart = separated(pa, pb, TOL_VOLUME)
    assert apart.sum() > 50 and (~apart).sum() > 50
    assert np.all(exact[apart] <= TOL_VOLUME)
    # a negative overlap is a gap: no closer than it (vertex distances bound it above)
    gap = -face_axis_overlap(pa, pb)
    far = gap > 0
    closest = np.linalg.norm(pa[:, :, None] - pb[:, None], axis=-1).min(axis=(1, 2))
    assert far.sum() > 20 and np.all(exact[far] == 0) and np.all(gap[far] <= closest[far])


def test_pipeline_sweep_merges_its_states_like_one_sweep():
    plan = build(load_config("configs/helix_strip.yaml"))
    cp = plan.cp
    panels = _panels(cp, 3.0)
    angles = np.radians(np.linspace(2, 178, 12))
    merged = sweep_motion(cp, panels, angles, plan.folded.motion)
    assert len(merged.angles_deg) > len(angles)  # the bisection added states
    motion = fold_structure(cp, _sign(cp) * np.radians(merged.angles_deg)).motion
    rot, t = face_transforms(cp.vertices_2d, cp.faces, motion.vertices)
    designed = abs(float(cp.fold_angle[cp.driver_edge]))
    whole = sweep(panels, cp, rot, t, np.radians(merged.angles_deg), designed_angle=designed,
                  fold_angle=motion.fold_angle)  # fmt: skip
    # the same states (to the round trip through degrees): the same figures
    a, b = to_report(merged), to_report(whole)
    assert a["colliding_pairs"] == b["colliding_pairs"]
    assert a["first_collision"] == b["first_collision"]
    assert a["collision_free_range_deg"] == pytest.approx(b["collision_free_range_deg"])
    assert np.allclose(a["min_clearance_mm"], b["min_clearance_mm"], atol=1e-9)
    assert np.array_equal(merged.n_box_pairs, whole.n_box_pairs)


def test_sweep_motion_with_the_callers_coefficients_is_the_same():
    plan = build(load_config("configs/helix_strip.yaml"))
    cp = plan.cp
    panels = _panels(cp, 3.0)
    angles = np.radians(np.linspace(2, 178, 12))
    own = sweep_motion(cp, panels, angles, plan.folded.motion)
    given = sweep_motion(cp, panels, angles, plan.folded.motion,
                         coefficients=_sign(cp) * structure_coefficients(cp))  # fmt: skip
    assert len(own.angles_deg) > len(angles)  # the bisection solved states of its own
    for name in ("angles_deg", "colliding_pairs", "min_clearance_mm", "n_box_pairs"):
        assert np.array_equal(getattr(own, name), getattr(given, name))
    assert to_report(own) == to_report(given)


# --- (d) the seed's claim ---


def test_zigzag_packs_smaller_than_the_plain_strip():
    plan = build(load_config("configs/helix_zigzag.yaml"))
    strip, _ = build_strip(plan.points, np.radians(60), 12, 1)
    zig, *_ = _sweep(plan.cp, 0.2)
    flat, *_ = _sweep(strip, 0.2)
    print(
        f"zig-zag: range {zig.collision_free_range_deg}, extent {zig.folded_extent_mm} mm, "
        f"{zig.folded_volume_cm3:.1f} cm^3; strip: range {flat.collision_free_range_deg}, "
        f"extent {flat.folded_extent_mm} mm, {flat.folded_volume_cm3:.1f} cm^3"
    )
    assert zig.folded_volume_cm3 < flat.folded_volume_cm3


def test_result_is_plain_data(example):
    _, _, res, _, _, _ = example
    assert isinstance(res, InterferenceResult)
    assert res.colliding_pairs.shape[1] == 3
    assert np.all(res.colliding_pairs[:, 1] < res.colliding_pairs[:, 2])
    assert np.all(res.min_clearance_mm[res.collides] >= 0)


def test_nearest_vertex_bounds_hold_the_exact_gap():
    from fabgen.fabrication.interference.bounds import _pair_last
    from fabgen.fabrication.interference.exact import _vertex_axis_gap

    rng = np.random.default_rng(7)
    pa, pb = _random_hexahedra(rng, 300), _random_hexahedra(rng, 300) + [6.0, 0, 0]
    exact = np.array([_solid(a).min_gap(_solid(b), 100.0) for a, b in zip(pa, pb, strict=True)])
    scale = np.maximum(np.abs(pa).max(axis=(1, 2)), np.abs(pb).max(axis=(1, 2)))
    lower, upper = _vertex_axis_gap(_pair_last(pa), _pair_last(pb), scale)
    assert (exact > 0.5).sum() > 50  # pairs apart, and pairs that meet (gap 0)
    assert np.all(lower <= exact) and np.all(upper >= exact)
    apart = exact > 0.5
    # it proves some pairs apart, exactly where the nearest points are vertices
    assert (lower[apart] > 0).sum() > 0.3 * apart.sum()
    assert np.isclose(lower[apart], exact[apart], rtol=1e-6).sum() > 10
    closest = np.linalg.norm(pa[:, :, None] - pb[:, None], axis=-1).min(axis=(1, 2))
    assert np.allclose(upper, closest, rtol=1e-8, atol=1e-6)


def test_clearance_does_not_depend_on_the_reach_hint(example):
    from fabgen.fabrication.interference import prepare, sweep_state

    _, cp, res, panels, motion, rot = example
    prep = prepare(panels, cp)
    _, t = face_transforms(cp.vertices_2d, cp.faces, motion.vertices)
    rho = motion.fold_angle
    for s in (0, len(SWEEP) // 2, len(SWEEP) - 5):
        base = sweep_state(prep, rot[s], t[s], SWEEP[s], rho[s], tol_volume=TOL_VOLUME)
        assert base.clearance_mm == res.min_clearance_mm[s]
        for hint in (0.0, 1e-3, 0.5 * base.clearance_mm, base.clearance_mm, 50.0):
            other = sweep_state(
                prep, rot[s], t[s], SWEEP[s], rho[s], tol_volume=TOL_VOLUME, reach_hint=hint
            )
            assert other.clearance_mm == base.clearance_mm
            assert np.array_equal(other.pairs, base.pairs) and other.n_box_pairs == base.n_box_pairs
        blind = sweep_state(prep, rot[s], t[s], SWEEP[s], rho[s], tol_volume=TOL_VOLUME,
                            clearance=False)  # fmt: skip
        assert np.array_equal(blind.pairs, base.pairs) and blind.n_box_pairs == base.n_box_pairs


def test_facing_gap_is_a_lower_bound_below_the_face_axes(example):
    from fabgen.fabrication.interference import prepare
    from fabgen.fabrication.interference.placed import _place

    _, cp, _, panels, motion, rot = example
    prep = prepare(panels, cp)
    _, t = face_transforms(cp.vertices_2d, cp.faces, motion.vertices)
    s = len(SWEEP) // 2
    st = _place(prep, rot[s], t[s])
    pairs = box_pairs(st.lo - 2.0, st.hi + 2.0)
    i, j = pairs[:, 0], pairs[:, 1]
    facing = st.facing_gap(i, j)
    overlap = st.axis_overlap(i, j)[0]
    assert np.all(facing <= -overlap)  # never above the full test
    # what lets the overlaps' SAT skip them: a pair it proves apart has no overlap
    assert np.all(overlap[st.facing_gap(i, j, 0.0) >= 0] <= 0)
    apart = np.flatnonzero(facing > 0)
    assert len(apart) > 20
    mats = np.concatenate([rot[s], t[s][..., None]], axis=-1)
    solids = [_solid(v).transform(m) for v, m in zip(panels.vertices, mats, strict=True)]
    exact = np.array([solids[a].min_gap(solids[b], 100.0) for a, b in pairs[apart]])
    # both carry the placed coordinates' round-off: a touching pair may measure 1e-14 apart
    slack = 64 * np.finfo(float).eps * np.abs(st.hi).max()
    assert np.all(facing[apart] <= exact + slack)


def test_near_pair_and_decide_only_leave_the_verdicts(example):
    from fabgen.fabrication.interference import prepare, sweep_state

    _, cp, res, panels, motion, rot = example
    prep = prepare(panels, cp)
    _, t = face_transforms(cp.vertices_2d, cp.faces, motion.vertices)
    rho = motion.fold_angle
    free = np.flatnonzero(~res.collides)
    for s in (free[0], free[len(free) // 2], len(SWEEP) - 1):
        base = sweep_state(prep, rot[s], t[s], SWEEP[s], rho[s], tol_volume=TOL_VOLUME)
        assert base.clearance_mm == res.min_clearance_mm[s]
        for near in ((0, len(rot[s]) - 1), base.clearance_pair):
            if near is None or base.clearance_mm == 0:
                continue
            other = sweep_state(prep, rot[s], t[s], SWEEP[s], rho[s], tol_volume=TOL_VOLUME,
                                near_pair=near)  # fmt: skip
            assert other.clearance_mm == base.clearance_mm
            assert np.array_equal(other.pairs, base.pairs)
        decided = sweep_state(prep, rot[s], t[s], SWEEP[s], rho[s], tol_volume=TOL_VOLUME,
                              clearance=False, decide_only=True)  # fmt: skip
        assert decided.collides == base.collides
        if not base.hinge.any():  # not decided by a hinge: swept in full
            assert np.array_equal(decided.pairs, base.pairs)


def test_corner_bound_holds_the_exact_volume():
    from fabgen.fabrication.interference.bounds import (
        _corner_lower,
        _corners,
        _face_normals,
        _heights,
        _own_extent,
        _pair_last,
    )

    rng = np.random.default_rng(11)
    pa, pb = _random_hexahedra(rng, 400), _random_hexahedra(rng, 400)
    a, b = _pair_last(pa), _pair_last(pb)
    na, nb = _pair_last(_face_normals(pa)), _pair_last(_face_normals(pb))
    plane_a, plane_b = _own_extent(a, na)[1], _own_extent(b, nb)[1]
    scale = np.maximum(np.abs(pa).max(axis=(1, 2)), np.abs(pb).max(axis=(1, 2)))
    lower = _corner_lower(
        _heights(a, nb), _heights(b, na), plane_a, plane_b, _corners(a, na, plane_a),
        _corners(b, nb, plane_b), 16 * np.finfo(float).eps * scale,
    )  # fmt: skip
    exact = np.array([_volume(x, y) for x, y in zip(pa, pb, strict=True)])
    assert np.all(lower >= 0) and np.all(lower <= exact * (1 + 1e-9) + 1e-12)
    assert (lower > 0.01).sum() > 50  # it proves many clear overlaps
    # a panel with itself: each corner is its own, to the ball inside the panel
    omega, reach = _corners(a, na, plane_a)
    assert np.all((omega > 0) & (omega < 2 * np.pi)) and np.all(reach > 0)
    own = np.array([_solid(x).volume() for x in pa])
    assert np.all(omega * reach**3 / 3 <= own[None])


def test_support_steps_tighten_the_gap_bounds():
    from fabgen.fabrication.interference.bounds import _pair_last
    from fabgen.fabrication.interference.exact import SUPPORT_STEPS, _vertex_axis_gap

    rng = np.random.default_rng(5)
    pa, pb = _random_hexahedra(rng, 300), _random_hexahedra(rng, 300) + [9.0, 0, 0]
    exact = np.array([_solid(a).min_gap(_solid(b), 100.0) for a, b in zip(pa, pb, strict=True)])
    scale = np.maximum(np.abs(pa).max(axis=(1, 2)), np.abs(pb).max(axis=(1, 2)))
    a, b = _pair_last(pa), _pair_last(pb)
    low0, up0 = _vertex_axis_gap(a, b, scale)
    low, up = _vertex_axis_gap(a, b, scale, SUPPORT_STEPS)
    assert np.all(low <= exact) and np.all(up >= exact)
    assert np.all(low >= low0 - 1e-12) and np.all(up <= up0 + 1e-12)
    apart = exact > 0.5
    assert apart.sum() > 50
    # the steps settle most pairs far better than the nearest vertices alone
    assert np.median((exact - low)[apart]) < 0.1 * np.median((exact - low0)[apart])


def test_lazy_solids_build_what_panel_manifolds_build():
    from fabgen.fabrication.interference.exact import LazySolids, panel_manifolds

    panels = _panels(_tight_strip(8), 2.0)
    lazy = LazySolids(panels.vertices)
    assert len(lazy) == len(panels.vertices) and not lazy._built  # nothing built yet
    whole = panel_manifolds(panels.vertices)
    assert lazy[3].volume() == whole[3].volume() and list(lazy._built) == [3]
    assert lazy[3] is lazy[3]  # built once
    bad = panels.vertices.copy()
    bad[1] = bad[1][0]  # flattened to a point: no solid
    broken = LazySolids(bad)
    broken[0]  # the others are fine
    with pytest.raises(ValueError, match="panel 1"):
        broken[1]


def test_prepared_out_keys_tell_hinge_from_touching(example):
    from fabgen.fabrication.interference import prepare
    from fabgen.fabrication.interference.pairs import _find, _pair_keys

    _, cp, _, panels, _, _ = example
    prep = prepare(panels, cp)
    n = cp.n_faces
    assert np.all(np.diff(prep.out_keys) > 0)
    assert np.array_equal(prep.out_keys[prep.out_hinge], prep.hinge_keys)
    touching = np.sort(_pair_keys(prep.pairs.touching, n))
    assert np.array_equal(prep.out_keys[~prep.out_hinge], touching)
    absent = np.setdiff1d(np.arange(3 * n), prep.out_keys)[:2]  # e.g. (0, 2), none near
    keys = np.concatenate([prep.hinge_keys, touching, absent, [n * n - 1]])
    found, at = _find(prep.out_keys, keys)
    assert found[:-3].all() and not found[-3:].any()
    assert np.array_equal(prep.out_hinge[at[found]], np.isin(keys[found], prep.hinge_keys))


def test_states_solved_for_the_bisection_are_fitted_as_a_batch(example):
    from fabgen.fabrication.interference import prepare
    from fabgen.fabrication.interference.motion import _States

    _, cp, _, panels, _, _ = example
    sts = _States(cp, prepare(panels, cp), {})
    at = np.radians([30.0, 60.0, 90.0])
    sts.place(at)
    batch = face_transforms(cp.vertices_2d, cp.faces, sts.solve(at).vertices)
    for k, a in enumerate(at):
        rot, t, angle, _ = sts._fitted(sts.placed[float(a)])
        assert np.array_equal(rot, batch[0][k]) and np.array_equal(t, batch[1][k])
        assert angle == pytest.approx(a)


def test_with_clearance_does_not_depend_on_the_near_pair(example):
    from dataclasses import replace

    from fabgen.fabrication.interference import prepare, sweep_state, with_clearance

    _, cp, res, panels, motion, rot = example
    prep = prepare(panels, cp)
    _, t = face_transforms(cp.vertices_2d, cp.faces, motion.vertices)
    rho = motion.fold_angle
    for s in np.flatnonzero(~res.collides)[::4]:
        base = sweep_state(prep, rot[s], t[s], SWEEP[s], rho[s], tol_volume=TOL_VOLUME)
        blind = replace(base, clearance_mm=float("nan"), clearance_pair=None)
        for near in (None, (0, len(rot[s]) - 1), base.clearance_pair):
            got = with_clearance(prep, blind, near_pair=near)
            assert got.clearance_mm == base.clearance_mm == res.min_clearance_mm[s]


def test_box_pairs_over_many_chunks_equal_brute_force(monkeypatch):
    # more candidates than broad.MEET_CHUNK: the chunks' pairs are merged in order
    from fabgen.fabrication.interference import broad

    monkeypatch.setattr(broad, "MEET_CHUNK", 64)
    rng = np.random.default_rng(5)
    lo = rng.uniform(0, 30, (700, 3))
    hi = lo + rng.uniform(2, 5, (700, 3))
    meet = np.all((lo[:, None] <= hi[None]) & (lo[None] <= hi[:, None]), axis=2)
    i, j = np.nonzero(np.triu(meet, 1))
    assert len(i) > 10 * broad.MEET_CHUNK
    assert np.array_equal(box_pairs(lo, hi), np.stack([i, j], axis=1))


def test_facing_gap_in_chunks_equals_one_pass(monkeypatch):
    from fabgen.fabrication.interference import placed as placed_mod
    from fabgen.fabrication.interference.placed import _place, prepare

    cp = build(load_config("configs/helix_strip.yaml")).cp
    panels = _panels(cp, 3.0)
    prep = prepare(panels, cp)
    rot, t = face_transforms(cp.vertices_2d, cp.faces, cp.vertices_3d[None])
    st = _place(prep, rot[0], t[0])
    i, j = np.triu_indices(cp.n_faces, 1)
    whole = st._facing_gap(i, j, 1.0)
    assert len(i) > 100
    monkeypatch.setattr(placed_mod, "GATHER_CHUNK", 7)
    assert np.array_equal(st.facing_gap(i, j, 1.0), whole)
    assert (whole < 1.0).any() and (whole >= 1.0).any()  # both faces tried in places
