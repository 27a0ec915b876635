"""The checks' fast paths give what the plain ones give: the same figures, the same arrays."""

from __future__ import annotations

import json

import numpy as np
import pytest
from geometry_cases import random_helix

from fabgen import verify
from fabgen.geometry import checks
from fabgen.geometry.checks import (
    angle_defects,
    degree4_residuals,
    isometry_errors,
    planarity_errors,
    state_figures,
)
from fabgen.geometry.folds import signed_fold_angles
from fabgen.geometry.mesh import topology
from fabgen.geometry.strip import build_strip
from fabgen.kinematics.degree4 import vertex_stars
from fabgen.kinematics.motion import fold_motion
from fabgen.verify import _doubles, _max, read_fold_arrays


@pytest.fixture(params=[0, 1, 2])
def states(request):
    """A folded strip's states, moved off the mechanism by random noise (figures not 0)."""
    cp, _ = build_strip(random_helix(request.param)[0], np.radians(80.0), 3.0, 1)
    motion = fold_motion(cp, np.radians(np.linspace(5, 175, 11))).motion
    rng = np.random.default_rng(request.param)
    noisy = motion.vertices + rng.normal(scale=1e-6, size=motion.vertices.shape)
    return cp, noisy


def _plain_maxima(vertices, cp, topo) -> tuple[float, float, float]:
    """The three maxima from the separate functions, one figure at a time."""
    return (
        float(np.abs(angle_defects(vertices, cp.faces, topo)).max()),
        float(isometry_errors(vertices, cp.vertices_2d, cp.faces).max()),
        float(planarity_errors(vertices, cp.faces).max()),
    )


def test_state_maxima_are_the_three_figures_bit_for_bit(states):
    cp, vertices = states
    topo = topology(cp.faces, cp.n_vertices)
    got = state_figures(vertices, cp.vertices_2d, cp.faces, topo)[:3]
    assert got == _plain_maxima(vertices, cp, topo)
    for k in (1, 3, 9):  # any number of states, blocks or not
        part = vertices[:k]
        got = state_figures(part, cp.vertices_2d, cp.faces, topo)[:3]
        assert got == _plain_maxima(part, cp, topo)


def _frames_text(top: dict, frames: list[dict]) -> str:
    """A FOLD text in fabgen's layout (one frame a line) of any objects."""
    head = json.dumps(top, separators=(",", ":"))[:-1]
    lines = ",\n".join(json.dumps(f, separators=(",", ":")) for f in frames)
    return f'{head},\n"file_frames":[\n{lines}\n]}}\n'


def _one_frame_text(frame: str) -> str:
    """A FOLD text in fabgen's layout whose one frame is ``frame``, written as it is."""
    return _frames_text({"vertices_coords": [[0.0, 0.0]]}, [{}]).replace("{}", frame)


def _assert_refused_as_json_refuses(text: str) -> None:
    with pytest.raises(ValueError):
        json.loads(text)
    with pytest.raises(ValueError):
        read_fold_arrays(text)


@pytest.mark.parametrize(
    "coords",
    [
        [[1.0, 2.0, 3.0], [4.0, 5.0, 6.5]],
        [[1, 2], [3, 4]],  # integers as written by another tool
        [[1e-300, -0.0], [2.5e10, 1]],
        [],
        [[0.5]],
    ],
)
def test_frame_arrays_are_what_json_reads(coords):
    top = {"vertices_coords": [[0.0, 0.0], [1.0, 0.0]], "faces_vertices": [[0, 1, 1]]}
    frame = {"frame_title": 'a "vertices_coords":[ title', "vertices_coords": coords}
    frame["edges_foldAngle"] = [0.0, 1.5, -2]
    nested = {"edges_foldAngle": [], "x": {"y": [1], "vertices_coords": [[1.0]]}}
    last = {"x": [{"edges_foldAngle": [2.0]}], "vertices_coords": [[1, True]]}
    text = _frames_text(top, [frame, nested, {"x": {"edges_foldAngle": [2.0]}}, last])
    got, want = read_fold_arrays(text), json.loads(text)
    for g, w in zip([got, *got["file_frames"]], [want, *want["file_frames"]], strict=True):
        assert list(g) == list(w)
        for key, value in w.items():
            if key == "file_frames":
                continue
            if key == "x":
                assert g[key] == value  # a nested object's arrays stay as json gives them
            elif isinstance(g[key], np.ndarray):
                assert np.array_equal(g[key], np.asarray(value, dtype=float)), key
                assert g[key].shape == np.asarray(value).shape, key
            else:
                assert g[key] == value, key


def test_ragged_rows_are_refused_as_before():
    """Rows of 3, 1 and 5 numbers (9 = 3 rows of 3): never taken for a (3, 3) array."""
    frame = {"vertices_coords": [[1.0, 2.0, 3.0], [4.0], [5.0, 6.0, 7.0, 8.0, 9.0]]}
    with pytest.raises(ValueError, match="inhomogeneous"):
        read_fold_arrays(_frames_text({"vertices_coords": [[0.0, 0.0]]}, [frame]))


@pytest.mark.parametrize(
    "coords",
    [
        "[[1.0,2.0],[3.0,+4.0]]",
        "[[1.0,2.0],[3.0,.5]]",
        "[[1.0,2.0],[3.,4.0]]",
        "[[1,2],[3,01]]",
        "[[1.0,2.0],[3.0,1e]]",
        "[[1.0,2.0],[3.0,--1]]",
        "[[1.0,2.0],[3.0,,4.0]]",
        "[[1.0,2.0],[3.0,4.0],]",
        "[[1.0,2.0][3.0,4.0]]",
        "[[1.0,2.0],[3.0,4.0-1]]",
        "[[1.0,2.0],[3.0,1.2.3]]",
    ],
)
def test_malformed_numbers_are_refused_as_json_refuses_them(coords):
    """Each text json refuses is refused; the fast path never reads it as numbers."""
    frame = '{"vertices_coords":' + coords + ',"edges_foldAngle":[0.5,-1]}'
    _assert_refused_as_json_refuses(_one_frame_text(frame))


@pytest.mark.parametrize(
    "coords", ["[[1.0, 2.0],[3.0,4.0]]", "[ [1.0,2.0],[3.0,4.0] ]", "[[1E+2,-0.0],[3e-1,4]]"]
)
def test_arrays_json_reads_but_the_fast_path_does_not_are_read_as_json(coords):
    frame = '{"vertices_coords":' + coords + "}"
    text = _one_frame_text(frame)
    got = read_fold_arrays(text)["file_frames"][0]["vertices_coords"]
    want = np.asarray(json.loads(text)["file_frames"][0]["vertices_coords"], dtype=float)
    assert got.dtype == want.dtype and got.shape == want.shape
    assert got.tobytes() == want.tobytes()


@pytest.mark.parametrize("block", [None, 1, 3])
def test_state_figures_fold_angles_are_signed_fold_angles_bit_for_bit(states, block, monkeypatch):
    cp, vertices = states
    if block:  # a block of this many states, as on a large mesh
        monkeypatch.setattr(checks, "_FUSED_CORNERS", block * 4 * len(cp.faces))
    topo = topology(cp.faces, cp.n_vertices)
    for k in (1, 3, 11):  # any number of states, blocks or not
        got = state_figures(vertices[:k], cp.vertices_2d, cp.faces, topo)
        want = signed_fold_angles(vertices[:k], cp.faces, topo)
        assert got[3].shape == want.shape
        assert got[3].tobytes() == want.tobytes()
        assert got[:3] == _plain_maxima(vertices[:k], cp, topo)


def _degree4_plain(fold, star_edges, sectors):
    """The residuals as first written: both choices of c1 gathered and measured in full."""
    out = []
    for shift in (0, 1):
        idx = (np.arange(4) + shift) % 4
        rho = fold[:, star_edges[:, idx]]
        s1, s2 = sectors[:, idx[0]], sectors[:, idx[1]]
        k = np.abs(np.cos((s1 + s2) / 2) / np.cos((s1 - s2) / 2))
        t1, t2 = np.abs(np.tan(rho[..., 0] / 2)), np.abs(np.tan(rho[..., 1] / 2))
        tan_rel = np.abs(t2 - k * t1) / (1 + t1)
        out.append(
            np.maximum.reduce(
                [np.abs(rho[..., 0] - rho[..., 2]), np.abs(rho[..., 1] + rho[..., 3]), tan_rel]
            )
        )
    return np.minimum(out[0], out[1])


@pytest.mark.parametrize("block", [None, 1, 3])
def test_degree4_residuals_are_the_plain_ones_bit_for_bit(states, block, monkeypatch):
    cp, vertices = states
    if block:  # a block of this many states, as on a large mesh
        monkeypatch.setattr(checks, "_FUSED_CORNERS", block * 4 * len(cp.faces))
    topo = topology(cp.faces, cp.n_vertices)
    stars = vertex_stars(cp.vertices_2d, topo)
    fold = signed_fold_angles(vertices, cp.faces, topo)
    for k in (0, 1, 11):
        got = degree4_residuals(fold[:k], stars.edges, stars.sectors)
        want = _degree4_plain(fold[:k], stars.edges, stars.sectors)
        assert got.shape == want.shape and got.tobytes() == want.tobytes()
    assert degree4_residuals(fold, stars.edges, stars.sectors).max() > 0  # noise: not all 0


@pytest.mark.parametrize(
    "angles", ["[0.5,+1]", "[0.5,,1]", "[0.5,1,]", "[0.5,1.2.3]", "[0.5,1]]", "[0.5 1]"]
)
def test_malformed_flat_arrays_are_refused_as_json_refuses_them(angles):
    frame = '{"vertices_coords":[[1.0,2.0]],"edges_foldAngle":' + angles + "}"
    _assert_refused_as_json_refuses(_one_frame_text(frame))


@pytest.mark.parametrize("angles", ["[0.5,[1]]", "[0.5,{}]", "[0.5, 1 ]", "[null]"])
def test_flat_arrays_json_reads_are_refused_or_read_as_the_plain_path_reads_them(angles):
    frame = '{"vertices_coords":[[1.0,2.0]],"edges_foldAngle":' + angles + "}"
    text = _one_frame_text(frame)
    value = json.loads(text)["file_frames"][0]["edges_foldAngle"]
    try:
        want = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as error:
        with pytest.raises(type(error)):
            read_fold_arrays(text)
    else:
        got = read_fold_arrays(text)["file_frames"][0]["edges_foldAngle"]
        assert got.tobytes() == want.tobytes() and got.shape == want.shape


@pytest.mark.parametrize(
    "values",
    [[-0.0], [0.0, -0.0], [-0.0, 0.0], [-3.0, 2.0], [2.0, -3.0], [1.0, np.nan], [], [[-1e-300]]],
)
def test_largest_magnitude_is_that_of_abs_bit_for_bit(values):
    """verify's max |a| without an |a| array: the same float, a zero's sign and NaN alike."""
    a = np.asarray(values, dtype=float)
    want = float(np.max(np.abs(a))) if a.size else 0.0
    assert np.float64(_max(a)).tobytes() == np.float64(want).tobytes()


def test_model_reach_is_the_largest_abs_coordinate(states):
    cp, vertices = states
    for moved in (vertices, vertices - 1e3, -vertices):
        far, _ = checks.model_proportions(cp.vertices_2d, moved, cp.faces)
        size = float(np.ptp(moved[0], axis=0).max())
        reach = max(float(np.abs(moved).max()), float(np.abs(cp.vertices_2d).max()))
        assert far == reach / size


def _random_floats(rng: np.random.Generator, n: int) -> np.ndarray:
    """``n`` floats of random bits (every exponent, subnormals among them), finite."""
    bits = rng.integers(0, 2**64, n, dtype=np.uint64, endpoint=False).view(float)
    return bits[np.isfinite(bits)]


def test_parsed_floats_are_json_loads_bit_for_bit(monkeypatch):
    """Floats of random bits printed by ``repr``, and decimals of up to 40 digits (which
    round), read by simdjson; big integers and exponents in a float array, by the other
    parses: the floats ``json.loads`` gives."""
    rng = np.random.default_rng(11)
    floats = _random_floats(rng, 60_000)[: 19_998 * 3].reshape(-1, 3)
    digits = rng.integers(1, 41, 3000)
    decimals = [
        f"{'-' if k % 2 else ''}{rng.integers(0, 10**9)}."
        f"{''.join(map(str, rng.integers(0, 10, d)))}e{rng.integers(-340, 299)}"  # no overflow
        for k, d in enumerate(digits.tolist())
    ]
    exact = ["-0", "0", "-0.0", "1E5", "2e-400", "9007199254740993", "-9223372036854775808"]
    big = ["123456789012345678901234567890", "-18446744073709551617", "1"]
    rows = json.dumps(floats.tolist(), separators=(",", ":"))
    frames = [
        '{"vertices_coords":' + rows + ',"edges_foldAngle":[' + ",".join(decimals + exact) + "]}",
        '{"edges_foldAngle":[' + ",".join(big) + "]}",
    ]
    text = _one_frame_text("{}").replace("{}", ",\n".join(frames))
    read = []
    monkeypatch.setattr(verify, "_doubles", lambda t: read.append(_doubles(t)) or read[-1])
    got, want = read_fold_arrays(text)["file_frames"], json.loads(text)["file_frames"]
    # the top level's, the rows and the decimals; the big integers refused
    assert [r is not None for r in read] == [True, True, True, False]
    for g, w in zip(got, want, strict=True):
        for key, value in w.items():
            plain = np.asarray(value, dtype=float)
            assert g[key].shape == plain.shape and g[key].tobytes() == plain.tobytes(), key
    assert got[0]["vertices_coords"].tobytes() == floats.tobytes()


@pytest.mark.parametrize("value", ["1e400", "-1e999", "NaN", "Infinity"])
def test_floats_the_fast_parser_refuses_are_read_as_json_reads_them(value):
    """Out of the floats' range (json: infinity) and NaN: read by the plain parse."""
    text = _one_frame_text('{"edges_foldAngle":[0.5,' + value + "]}")
    got = read_fold_arrays(text)["file_frames"][0]["edges_foldAngle"]
    want = np.asarray(json.loads(text)["file_frames"][0]["edges_foldAngle"], dtype=float)
    assert got.tobytes() == want.tobytes()


def test_big_integers_of_an_index_array_stay_exact():
    """Indices beyond 64 bits are refused (an int64 array cannot hold them), never rounded."""
    text = _frames_text({"faces_vertices": [[0, 1, 2], [0, 2, 3]]}, [{}]).replace(
        "[0,2,3]", "[0,2,36893488147419103232]"
    )
    assert json.loads(text)["faces_vertices"][1][2] == 2**65
    with pytest.raises((OverflowError, ValueError)):
        read_fold_arrays(text)
