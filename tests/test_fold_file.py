"""FOLD files: written, read back with plain json, and checked again from what was read."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from geometry_cases import random_helix, random_spiral_bspline

from fabgen.export.float_text import unlike_repr
from fabgen.export.fold import fold_document, fold_file_text, fold_text, write_fold
from fabgen.export.numbers_json import _all_alike_repr, numbers_bytes, numbers_text
from fabgen.geometry.strip import build_strip
from fabgen.kinematics.motion import fold_motion
from fabgen.verify import TOLERANCES, fold_figures, read_fold_arrays

MOTION_DEG = np.linspace(2, 178, 9)


@pytest.fixture(
    params=[("helix", 75.0, 1), ("bspline", 110.0, -1)], ids=lambda p: f"{p[0]}-{p[1]:g}"
)
def written(request, tmp_path):
    kind, fold_deg, side = request.param
    points = random_helix(7)[0] if kind == "helix" else random_spiral_bspline(9)
    cp, _ = build_strip(points, np.radians(fold_deg), 3.0, side)
    sign = np.sign(cp.fold_angle[cp.driver_edge])
    motion = fold_motion(cp, sign * np.radians(MOTION_DEG)).motion
    motion = type(motion)(np.abs(motion.driver_angle), motion.vertices, motion.fold_angle)
    path = tmp_path / "x.fold"
    write_fold(path, fold_document(cp, motion, "x"))
    return points, fold_deg, cp, json.loads(path.read_text(encoding="utf-8"))


def test_top_level_is_the_crease_pattern(written):
    _, _, cp, doc = written
    assert doc["file_spec"] == 1.2
    assert doc["frame_classes"] == ["creasePattern"]
    assert doc["frame_attributes"] == ["2D"]
    assert doc["frame_unit"] == "mm"
    v = np.array(doc["vertices_coords"])
    assert v.shape == (cp.n_vertices, 2)
    edges = np.array(doc["edges_vertices"])
    assert len(edges) == len(doc["edges_assignment"]) == len(doc["edges_foldAngle"])
    assert set(doc["edges_assignment"]) <= {"B", "M", "V", "F"}
    angle = np.array(doc["edges_foldAngle"])
    assignment = np.array(doc["edges_assignment"])
    assert np.all(angle[assignment == "V"] > 0) and np.all(angle[assignment == "M"] < 0)
    assert np.all(angle[assignment == "B"] == 0)
    # no FOLD 1.0 key: Origami Simulator would take it for this one (test_origami_simulator.py)
    assert "edges_foldAngles" not in doc
    assert set(doc) >= {"vertices_coords", "edges_vertices", "edges_assignment", "faces_vertices"}
    faces = np.array(doc["faces_vertices"])
    x, y = v[faces, 0], v[faces, 1]
    assert np.all(np.sum(x * np.roll(y, -1, 1) - np.roll(x, -1, 1) * y, axis=1) > 0)


def test_designed_frame_lies_on_the_curve_at_the_configured_angle(written):
    points, fold_deg, _, doc = written
    frame = doc["file_frames"][0]
    assert frame["frame_classes"] == ["foldedForm"]
    assert frame["frame_attributes"] == ["3D"]
    assert frame["frame_parent"] == 0 and frame["frame_inherit"] is True
    crease = doc["fabgen:curve_vertices"][0]
    assert np.array_equal(np.array(frame["vertices_coords"])[crease], points)
    assert frame["fabgen:fold_angle"] == pytest.approx(fold_deg, abs=1e-9)


def test_motion_frames_increase_from_flat_to_folded(written):
    _, _, _, doc = written
    angles = [f["fabgen:fold_angle"] for f in doc["file_frames"][1:]]
    assert angles == sorted(angles)
    assert angles[0] <= 5 and angles[-1] >= 175
    for f in doc["file_frames"][1:]:
        assert np.array(f["vertices_coords"]).shape == (len(doc["vertices_coords"]), 3)


def test_figures_recomputed_from_the_file_are_round_off(written):
    _, fold_deg, _, doc = written
    figures = fold_figures(doc, fold_deg)
    assert figures["dof"] == 1
    size = np.ptp(np.array(doc["file_frames"][0]["vertices_coords"]), axis=0).max()
    for key, tol in TOLERANCES.items():
        if key in figures:
            assert figures[key] <= (tol * size if key.endswith("_mm") else tol), key


def test_a_corrupted_file_fails_its_checks(written):
    """The checks read the file: a moved vertex shows, so they are not a formality."""
    _, fold_deg, _, doc = written
    frame = doc["file_frames"][3]
    frame["vertices_coords"][len(doc["vertices_coords"]) // 2][2] += 0.01
    figures = fold_figures(doc, fold_deg)
    assert figures["max_isometry_error"] > 1e-6
    assert figures["max_planarity_error_mm"] > 1e-4


def test_every_number_is_finite(written):
    _, _, _, doc = written

    def walk(x):
        if isinstance(x, float):
            assert math.isfinite(x)
        elif isinstance(x, list):
            for y in x:
                walk(y)
        elif isinstance(x, dict):
            for y in x.values():
                walk(y)

    walk(doc)


def test_crease_paths_map_to_the_edges_they_run_along(written):
    """``_path_edges`` (searchsorted on edge keys) finds each step's edge, either direction."""
    from fabgen.geometry.mesh import topology
    from fabgen.verify import _path_edges

    _, _, cp, doc = written
    faces = np.asarray(doc["faces_vertices"])
    edges = topology(faces, len(doc["vertices_coords"])).edges
    for path in doc["fabgen:curve_vertices"]:
        for p in (np.asarray(path), np.asarray(path)[::-1]):
            ids = _path_edges(edges, p)
            assert np.array_equal(np.sort(edges[ids], axis=1), np.sort(np.c_[p[:-1], p[1:]], 1))


def test_a_crease_path_off_the_edges_is_refused(written):
    _, fold_deg, _, doc = written
    path = doc["fabgen:curve_vertices"][0]
    path[1] = path[0]  # a step from a vertex to itself is no edge
    with pytest.raises(ValueError, match="runs along no edge"):
        fold_figures(doc, fold_deg)


def test_the_document_restores_the_garbage_collector(written):
    import gc

    _, _, cp, _ = written
    motion = fold_motion(cp, np.radians(MOTION_DEG[:2])).motion
    assert gc.isenabled()
    fold_document(cp, motion, "x")
    assert gc.isenabled()


def _old_fold_text(doc: dict) -> str:
    """The FOLD text as it was written with ``json`` alone: the reference of its bytes."""
    body = {k: v for k, v in doc.items() if k != "file_frames"}
    head = json.dumps(body, separators=(",", ":"), allow_nan=False)[:-1]
    frames = ",\n".join(json.dumps(f, separators=(",", ":")) for f in doc["file_frames"])
    return f'{head},\n"file_frames":[\n{frames}\n]}}\n'


def test_fold_text_is_json_dumps_byte_for_byte(written):
    _, _, cp, _ = written
    motion = fold_motion(cp, np.radians(MOTION_DEG[:3])).motion
    motion = type(motion)(np.abs(motion.driver_angle), motion.vertices, motion.fold_angle)
    doc = fold_document(cp, motion, "x é")
    reference = _old_fold_text(doc)
    assert fold_text(doc) == reference
    # the file's bytes: ASCII (json.dumps escapes every other character)
    assert fold_file_text(cp, motion, "x é") == reference.encode("ascii")


@pytest.mark.parametrize("shape", [(-1,), (-1, 3), (-1, 2)])
def test_numbers_are_written_as_repr_writes_them(shape):
    """Every magnitude, the ones pydantic formats unlike ``repr`` (below 1e-4) among them."""
    rng = np.random.default_rng(5)
    a = np.concatenate(
        [
            rng.uniform(-300, 300, 3000),
            np.exp(rng.uniform(-740, 700, 3000)) * rng.choice([-1.0, 1.0], 3000),
            [0.0, -0.0, 1e-4, 1e-5, 9.999e-5, 2.5e-7, 1e-10, 5e-324, 1e16, 1e22, 0.1, 3.0],
        ]
    )[: 6012 // 6 * 6]
    a = a.reshape(shape)
    plain = a[: len(a) // 4]  # of the uniform values only: the path with no row by json
    for value in (
        a,
        a.tolist(),
        a[:0],
        plain,
        np.zeros_like(a),
        np.arange(a.size).reshape(a.shape),
    ):
        expected = json.dumps(np.asarray(value).tolist(), separators=(",", ":"))
        assert numbers_text(value) == expected
        assert numbers_bytes(value) == expected.encode("ascii")


@pytest.mark.parametrize("bad", [np.array([1.0, np.nan]), [[1.0, math.inf]]])
def test_numbers_refuse_nan_and_infinity(bad):
    with pytest.raises(ValueError):
        numbers_text(bad)
    with pytest.raises(ValueError):
        numbers_bytes(bad)


def test_read_fold_arrays_holds_the_values_of_plain_json(written):
    _, _, cp, _ = written
    motion = fold_motion(cp, np.radians(MOTION_DEG[:3])).motion
    text = fold_file_text(cp, motion, "x")
    plain = json.loads(text)
    # the bytes as written, the same as text, and a text not laid out a frame a line
    variants = (text, text.decode("ascii"), text.replace(b"\n", b""))
    for doc in map(read_fold_arrays, variants):
        assert len(doc["file_frames"]) == len(plain["file_frames"])
        pairs = zip([doc, *doc["file_frames"]], [plain, *plain["file_frames"]], strict=True)
        for got, want in pairs:
            assert got.keys() == want.keys()
            for key, value in want.items():
                if key == "file_frames":
                    continue
                if isinstance(got[key], np.ndarray):
                    assert np.array_equal(got[key], np.asarray(value)), key
                else:
                    assert got[key] == value, key
        assert fold_figures(doc, 90.0) == fold_figures(plain, 90.0)


@pytest.mark.parametrize(
    "extra", [[], [0.0, -0.0], [1e-4], [9.999e-5], [-2e-7], [1e16], [-9.9e15], [np.nan], [-np.inf]]
)
def test_the_quick_look_at_a_float_array_agrees_with_unlike_repr(extra):
    values = np.concatenate([np.linspace(-300.0, 300.0, 7), extra])
    assert _all_alike_repr(values) == (not unlike_repr(values).any())


@pytest.mark.parametrize("shape", [(-1,), (-1, 3), (-1, 2, 2)])
def test_float_arrays_of_random_bits_are_written_as_repr_writes_them(shape):
    """orjson's text of an array (its fast path) is ``json.dumps``': random bits in the
    magnitudes it is used for (0, and 1e-4 to below 1e16), and with every magnitude."""
    rng = np.random.default_rng(8)
    n = 120_000
    sign = rng.integers(0, 2, n, dtype=np.uint64) << np.uint64(63)
    exponent = rng.integers(1023 - 14, 1023 + 54, n, dtype=np.uint64) << np.uint64(52)
    alike = (sign | exponent | rng.integers(0, 2**52, n, dtype=np.uint64)).view(float)
    alike = alike[unlike_repr(alike) == 0]
    every = rng.integers(0, 2**64, n, dtype=np.uint64).view(float)
    every = every[np.isfinite(every)]
    for a in (alike, every, np.concatenate([alike, [0.0, -0.0, 1e-4, np.nextafter(1e16, 0)]])):
        a = a[: len(a) // 12 * 12].reshape(shape)
        assert numbers_bytes(a) == json.dumps(a.tolist(), separators=(",", ":")).encode()


@pytest.mark.parametrize(
    "value",
    [
        np.arange(12, dtype=np.int32).reshape(4, 3) - 5,
        np.arange(4, dtype=np.uint64) + np.uint64(2**63),
        np.arange(5, dtype=">i8"),
        np.array([1.5, 0.1, 1e-5], dtype=np.float32),
        np.arange(12.0).reshape(3, 4)[:, ::2] / 7,  # not contiguous
        np.array([[0.1, 0.2]], dtype=">f8"),
        np.zeros((3, 0)),
        np.array([True, False]),
    ],
)
def test_arrays_of_other_types_and_layouts_are_written_as_json_dumps(value):
    assert numbers_bytes(value) == json.dumps(value.tolist(), separators=(",", ":")).encode()
