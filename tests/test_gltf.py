"""``<name>_motion.glb`` through the CLI: the Khronos glTF validator, and the motion read back.

The validator (npm ``gltf-validator``, pinned in tests/js/package.json, run by
tests/js/validate_gltf.mjs) must report no errors and no warnings. pygltflib reads the file
back: one node per panel under a root that turns +z up to glTF's +y up, and at every keyframe
of the animation each node's rotation and translation put its face's crease-pattern vertices
where the FOLD file's frame of that state has them, in metres.
"""

from __future__ import annotations

import json
import subprocess
from pathlib import Path

import numpy as np
import pygltflib
import pytest
from readers import node_with
from scipy.spatial.transform import Rotation

from fabgen.cli import main
from fabgen.palette import PALETTE

ROOT = Path(__file__).resolve().parents[1]
JS_DIR = ROOT / "tests" / "js"

#: m: float32 coordinates of ~0.1 m and float32 unit quaternions are good to ~1e-8 m.
ROUND_OFF_M = 1e-7

CONFIGS = ["helix_strip", "helix_cylinder"]


@pytest.fixture(scope="module", params=CONFIGS)
def built(request, tmp_path_factory) -> tuple[Path, dict]:
    """The GLB and the FOLD document of one config, made by the CLI."""
    out = tmp_path_factory.mktemp(request.param)
    cfg = ROOT / "configs" / f"{request.param}.yaml"
    assert main(["make", str(cfg), "-o", str(out), "-q", "--formats", "fold,glb"]) == 0
    fold = json.loads((out / f"{request.param}.fold").read_text())
    return out / f"{request.param}_motion.glb", fold


@pytest.fixture(scope="session")
def node() -> str:
    """The node executable, with gltf-validator installed in tests/js."""
    return node_with("gltf-validator")


def _accessor(gltf: pygltflib.GLTF2, index: int) -> np.ndarray:
    """An accessor's data as numpy, by its own component type and count (no strides used)."""
    acc = gltf.accessors[index]
    view = gltf.bufferViews[acc.bufferView]
    dtype = {5126: "<f4", 5123: "<u2", 5125: "<u4"}[acc.componentType]
    width = {"SCALAR": 1, "VEC3": 3, "VEC4": 4}[acc.type]
    blob = gltf.binary_blob()
    start = view.byteOffset + (acc.byteOffset or 0)
    data = np.frombuffer(blob, dtype=dtype, count=acc.count * width, offset=start)
    return data.reshape(acc.count, width) if width > 1 else data


def test_validator_reports_no_errors_and_no_warnings(built, node: str) -> None:
    glb, _ = built
    proc = subprocess.run(
        [node, str(JS_DIR / "validate_gltf.mjs"), str(glb)],
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    assert proc.returncode == 0, proc.stderr
    report = json.loads(proc.stdout)
    issues = report["issues"]
    serious = [m for m in issues["messages"] if m["severity"] <= 1]  # 0 error, 1 warning
    assert issues["numErrors"] == 0 and issues["numWarnings"] == 0, serious
    assert not issues["truncated"]
    assert report["info"]["animationCount"] == 1


def test_nodes_are_the_panels_and_the_motion_is_the_fold_frames(built) -> None:
    glb, fold = built
    gltf = pygltflib.GLTF2().load_binary(str(glb))
    faces = fold["faces_vertices"]
    cp = np.array(fold["vertices_coords"], dtype=float)  # (n, 2) mm
    frames = fold["file_frames"]  # [designed, state 1, ...]
    root = gltf.nodes[gltf.scenes[gltf.scene].nodes[0]]
    assert len(gltf.scenes[gltf.scene].nodes) == 1 and root.name == "fabgen"
    assert len(root.children) == len(faces) == len(gltf.nodes) - 1
    up = Rotation.from_quat(root.rotation)
    np.testing.assert_allclose(up.apply([0.0, 0.0, 1.0]), [0.0, 1.0, 0.0], atol=1e-7)
    panels = [gltf.nodes[c] for c in root.children]
    assert [p.name for p in panels] == [f"panel_{i}" for i in range(len(faces))]
    (anim,) = gltf.animations
    by_node = {(c.target.node, c.target.path): anim.samplers[c.sampler] for c in anim.channels}
    worst = 0.0
    for k, child in enumerate(root.children):
        local = np.zeros((len(faces[k]), 3))
        local[:, :2] = cp[faces[k]] / 1000.0  # the face in the node's flat frame, m
        rot_s, tr_s = by_node[(child, "rotation")], by_node[(child, "translation")]
        times = _accessor(gltf, rot_s.input)
        quats = _accessor(gltf, rot_s.output).astype(float)
        trans = _accessor(gltf, tr_s.output).astype(float)
        assert len(times) == len(quats) == len(trans) == len(frames) - 1
        assert np.all(np.diff(times) > 0)
        poses = [(gltf.nodes[child].rotation, gltf.nodes[child].translation, frames[0])]
        poses += list(zip(quats, trans, frames[1:], strict=True))
        for q, t, frame in poses:  # the still pose is the designed state
            world = up.apply(Rotation.from_quat(q).apply(local) + t)
            want = up.apply(np.array(frame["vertices_coords"], float)[faces[k]] / 1000.0)
            worst = max(worst, float(np.abs(world - want).max()))
    assert worst <= ROUND_OFF_M, worst


def test_meshes_are_the_thick_panels_coloured_per_sheet_with_crease_marks(built) -> None:
    glb, fold = built
    gltf = pygltflib.GLTF2().load_binary(str(glb))
    sheet = np.array(fold["fabgen:face_sheet"])
    srgb = PALETTE[sheet % len(PALETTE)]
    linear = np.where(srgb <= 0.04045, srgb / 12.92, ((srgb + 0.055) / 1.055) ** 2.4)
    edges = np.array(fold["edges_vertices"])
    assignment = np.array(fold["edges_assignment"])
    cp = np.array(fold["vertices_coords"], dtype=float) / 1000.0
    marks = {"M": [], "V": []}
    for k, mesh in enumerate(gltf.meshes[: len(sheet)]):
        tri = mesh.primitives[0]
        assert tri.mode in (None, 4)  # triangles
        pos = _accessor(gltf, tri.attributes.POSITION)
        # the front at the hinge surface z = 0, the back a board's thickness behind it
        assert pos[:, 2].max() == 0.0 and 0.0005 < -pos[:, 2].min() < 0.02
        color = gltf.materials[tri.material].pbrMetallicRoughness.baseColorFactor
        np.testing.assert_allclose(color[:3], linear[k], atol=1e-12)
        for line in mesh.primitives[1:]:
            assert line.mode == 1  # LINES
            name = gltf.materials[line.material].name
            kind = {"mountain": "M", "valley": "V"}[name]
            rgb = gltf.materials[line.material].pbrMetallicRoughness.baseColorFactor[:3]
            assert rgb == ([1.0, 0.0, 0.0] if kind == "M" else [0.0, 0.0, 1.0])
            seg = _accessor(gltf, line.attributes.POSITION).reshape(-1, 2, 3)
            marks[kind] += [s for s in seg]
    assert marks["M"] or marks["V"]
    for kind, segs in marks.items():  # every mountain and valley crease once, none other
        want = np.array([[cp[a], cp[b]] for a, b in edges[assignment == kind]]).reshape(-1, 2, 2)
        got = np.array(segs, dtype=float).reshape(-1, 2, 3)
        assert len(got) == len(want), kind
        assert np.all(got[:, :, 2] == 0.0)  # on the hinge surface
        np.testing.assert_allclose(_canonical(got[:, :, :2]), _canonical(want), atol=1e-9)


def _canonical(segments: np.ndarray) -> np.ndarray:
    """Segments ``(m, 2, 2)`` with their ends and then the segments in lexicographic order."""
    s = segments.copy()
    swap = (s[:, 1, 0] < s[:, 0, 0]) | ((s[:, 1, 0] == s[:, 0, 0]) & (s[:, 1, 1] < s[:, 0, 1]))
    s[swap] = s[swap, ::-1]
    rows = s.reshape(len(s), 4)
    return rows[np.lexsort(rows.T[::-1])]


def test_same_config_same_bytes(built, tmp_path: Path) -> None:
    glb, _ = built
    name = glb.name.removesuffix("_motion.glb")
    cfg = ROOT / "configs" / f"{name}.yaml"
    assert main(["make", str(cfg), "-o", str(tmp_path), "-q", "--formats", "glb"]) == 0
    assert (tmp_path / glb.name).read_bytes() == glb.read_bytes()


def test_quaternions_are_scipys_to_the_bit_and_fall_back_to_it() -> None:
    from fabgen.export.gltf import quaternions

    rng = np.random.default_rng(7)
    rot = Rotation.random(6 * 40, random_state=rng).as_matrix().reshape(6, 40, 3, 3)
    rot[:, :3] = np.eye(3)  # every branch of Shepperd's method: trace largest
    rot[:, 3] = np.diag([1.0, -1.0, -1.0])  # R00 largest
    rot[:, 4] = np.diag([-1.0, 1.0, -1.0])  # R11
    rot[:, 5] = np.diag([-1.0, -1.0, 1.0])  # R22
    q = Rotation.from_matrix(rot.reshape(-1, 3, 3)).as_quat().reshape(6, 40, 4)
    turn = np.where(np.einsum("sfi,sfi->sf", q[1:], q[:-1]) < 0, -1.0, 1.0)
    q[1:] *= np.cumprod(turn, axis=0)[..., None]
    q /= np.linalg.norm(q, axis=-1, keepdims=True)
    assert np.array_equal(quaternions(rot), q)
    assert np.array_equal(quaternions(rot, "<f4"), q.astype("<f4"))
    skew = rot.copy()
    skew[0, 7] *= 1.001  # not orthogonal: scipy orthogonalises it, and so here
    assert np.allclose(quaternions(skew)[0, 8:], q[0, 8:], atol=0)
    expect = Rotation.from_matrix(skew[0, 7]).as_quat()
    assert np.allclose(np.abs(quaternions(skew)[0, 7]), np.abs(expect), atol=1e-15)
    with pytest.raises(ValueError):
        quaternions(np.diag([1.0, 1.0, -1.0])[None, None])  # a mirror: scipy refuses it


def _motion_args(f: int = 30, s: int = 5) -> list:
    """A small motion of ``f`` boxes over ``s`` states (random rotations)."""
    rng = np.random.default_rng(3)
    box = np.array(
        [[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [0, 0, -1], [1, 0, -1], [1, 1, -1], [0, 1, -1]]
    )
    panels = box[None] * 10.0 + 20.0 * np.arange(f)[:, None, None]
    rot = Rotation.random(s * f, random_state=rng).as_matrix().reshape(s, f, 3, 3)
    trans = rng.normal(size=(s, f, 3)) * 50.0
    creases = (np.arange(f), rng.normal(size=(f, 2, 2)), np.array(["M", "V"] * (f // 2)))
    names = [f"panel_{i}" for i in range(f)]
    return [panels, rot, trans, (rot[0], trans[0]), names, np.arange(f) % 2, PALETTE, creases]


@pytest.mark.parametrize("threads", [2, 3])
def test_motion_file_in_threads_is_the_bytes_of_one(
    tmp_path: Path, threads: int, monkeypatch
) -> None:
    """The animation records worked out beside the JSON give the bytes one thread writes
    (and those of :func:`motion_chunks` written by :func:`write_glb` on its own)."""
    from fabgen.export import gltf
    from fabgen.export.gltf import motion_chunks, write_glb, write_motion_glb
    from fabgen.fabrication.threads import using_threads

    monkeypatch.setattr(gltf, "_FILL_BESIDE_FROM", 0)  # beside the JSON however few

    args = _motion_args()
    got = {}
    for n in (1, threads):
        with using_threads(n):
            got[n] = write_motion_glb(tmp_path / f"{n}.glb", *args).read_bytes()
    assert got[threads] == got[1]
    assert write_glb(tmp_path / "c.glb", *motion_chunks(*args)).read_bytes() == got[1]


def test_motion_records_failing_in_their_thread_raise(tmp_path: Path, monkeypatch) -> None:
    from fabgen.export import gltf
    from fabgen.export.gltf import write_motion_glb
    from fabgen.fabrication.threads import using_threads

    monkeypatch.setattr(gltf, "_FILL_BESIDE_FROM", 0)

    args = _motion_args()
    args[1] = args[1].copy()
    args[1][2, 4] = np.diag([1.0, 1.0, -1.0])  # a mirror: scipy refuses it
    with using_threads(2), pytest.raises(ValueError):
        write_motion_glb(tmp_path / "m.glb", *args)
