"""The folding motion as a binary glTF 2.0 file: ``<name>_motion.glb``.

The thick panels as made (what is built, as in the STEP and STL files), not the thin faces
of the crease pattern: each panel is one node whose mesh is the panel in its own flat frame
(crease-pattern coordinates, the front at ``z = 0``), so the motion is exactly a rigid
rotation and translation per node and frame (:func:`fabgen.fabrication.panels.
face_transforms`), one animation ``fold`` with a rotation and a translation channel per
node, keyframes at the motion's states (:data:`SECONDS` for the whole motion, linear
interpolation). Without the animation (a still viewer) the nodes stand in the designed state.

glTF's conventions: metres (every coordinate is mm / 1000) and +y up, so the panels hang
under a root node ``fabgen`` that turns the input's +z to +y (a quarter turn about x).
Colours: one material per sheet (:data:`fabgen.palette.PALETTE`, the colours of every
output, converted from sRGB to glTF's linear ``baseColorFactor``). Mountain and valley
creases are line primitives (red and blue materials, emissive so that they show without
normals) along the crease, each in the mesh of its left face: both faces of a crease move
it alike, since it is their hinge axis.

The JSON and binary chunks are built with numpy and struct in a fixed order (no generator
version, no dates), so the same input gives the same bytes. With a node, a mesh and four
accessors per panel the document is large: its text is printed from numpy columns with
``%`` templates, as ``json.dumps(..., separators=(",", ":"))`` prints it (floats by their
``repr``), and the binary chunk is gathered in one go (:func:`motion_chunks`). The tests
run the Khronos glTF validator on it."""

from __future__ import annotations

import json
import struct
from collections.abc import Sequence
from os import PathLike
from pathlib import Path
from typing import Any

import numpy as np

from fabgen.fabrication.panels import HEX_TRIANGLES

__all__ = [
    "MOUNTAIN_RGB",
    "SECONDS",
    "VALLEY_RGB",
    "Creases",
    "glb_bytes",
    "motion_chunks",
    "quaternions",
    "write_motion_glb",
]

#: Seconds the whole motion (first state to last) takes to play.
SECONDS = 4.0

#: Crease mark colours (linear RGB): mountain red, valley blue.
MOUNTAIN_RGB = (1.0, 0.0, 0.0)
VALLEY_RGB = (0.0, 0.0, 1.0)

#: Crease marks: ``face (c,) int`` (the mesh each is drawn in), ``ends (c, 2, 2) float mm``
#: in the crease pattern, ``kind (c,) str`` ``"M"`` or ``"V"``.
Creases = tuple[np.ndarray, np.ndarray, np.ndarray]

#: A quarter turn about x, (x, y, z) -> (x, z, -y): the input's +z up becomes glTF's +y.
_Z_UP_TO_Y_UP = [-float(np.sqrt(0.5)), 0.0, 0.0, float(np.sqrt(0.5))]
#: The two animated paths of every node, in channel order.
_PATHS = ("rotation", "translation")


def quaternions(rot: np.ndarray) -> np.ndarray:
    """Unit quaternions ``(s, ..., 4)`` ``(x, y, z, w)`` (glTF's order) of rotations
    ``(s, ..., 3, 3)``, signs chosen along the first axis so that consecutive ones are the
    short way apart (for interpolation)."""
    from scipy.spatial.transform import Rotation

    rot = np.asarray(rot, dtype=float)
    q = Rotation.from_matrix(rot.reshape(-1, 3, 3)).as_quat().reshape(rot.shape[:-2] + (4,))
    # flip q[k] when it is the long way from the (flipped) q[k - 1]: a running sign
    turn = np.where(np.einsum("s...i,s...i->s...", q[1:], q[:-1]) < 0, -1.0, 1.0)
    q[1:] *= np.cumprod(turn, axis=0)[..., None]
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


def _srgb_to_linear(c: np.ndarray) -> np.ndarray:
    """sRGB components in ``[0, 1]`` to linear ones (the sRGB transfer function)."""
    c = np.asarray(c, dtype=float)
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)


def _panel_meshes(panels_m: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Every panel's float32 corners with equal ones merged (first corner kept, corner
    order) and its triangles on them without the ones that collapse (none degenerate).

    Args:
        panels_m: ``(f, 8, 3) float, m``.

    Returns:
        ``corner (f, 8, 3) <f4``, ``kept (f, 8) bool`` (the corners the mesh has) and
        ``tri (f, 12, 3) int`` (indices into each panel's kept corners, ``-1`` rows dropped).
    """
    v32 = np.asarray(panels_m, dtype="<f4") + np.float32(0.0)
    same = np.all(v32[:, :, None] == v32[:, None], axis=-1)  # (f, 8, 8)
    first = np.argmax(same, axis=2)  # each corner's first equal one
    kept = first == np.arange(8)
    rank = np.take_along_axis(np.cumsum(kept, axis=1) - 1, first, axis=1)
    tri = rank[:, HEX_TRIANGLES]
    flat = (
        (tri[..., 0] == tri[..., 1]) | (tri[..., 1] == tri[..., 2]) | (tri[..., 2] == tri[..., 0])
    )
    tri[flat] = -1
    return v32, kept, tri


def _gather(payloads: list[np.ndarray], lengths: np.ndarray, order: np.ndarray):
    """The binary chunk: records in ``order``, each padded to 4 bytes.

    Args:
        payloads: byte arrays ``(b_k,) uint8``, each the records of one kind back to back.
        lengths: ``(r,) int``: the byte length of every record, kinds in ``payloads`` order.
        order: ``(r,) int``: the records (indices into ``lengths``) in file order.

    Returns:
        ``(chunk bytes, offset (r,) int, length (r,) int)`` in file order.
    """
    source = memoryview(np.concatenate(payloads).tobytes())
    start = (np.cumsum(lengths) - lengths)[order].tolist()
    length = lengths[order]
    pad = -length % 4
    offset = np.cumsum(length + pad) - (length + pad)
    zeros = [b"", b"\0", b"\0\0", b"\0\0\0"]
    # slices of one buffer joined once: cheaper than a byte-wise fancy-index gather
    parts = [
        piece
        for a, n, p in zip(start, length.tolist(), pad.tolist(), strict=True)
        for piece in (source[a : a + n], zeros[p])
    ]
    return b"".join(parts), offset, length


def _floats(a: np.ndarray) -> list[str]:
    """Rows of float32 values as glTF JSON arrays (``json.dumps`` prints them so)."""
    return ["[" + ",".join(map(repr, row)) + "]" for row in np.asarray(a, float).tolist()]


def _materials(face_sheet: np.ndarray, colors: np.ndarray, kinds: set[str]):
    """The materials: one per sheet in use, then the mountain and valley lines (present)."""
    used = sorted({int(s) for s in face_sheet})  # materials of the sheets there are only
    linear = _srgb_to_linear(np.asarray(colors, dtype=float)[used])
    materials: list[dict[str, Any]] = [
        {
            "name": f"sheet_{used[i]}",
            "pbrMetallicRoughness": {
                "baseColorFactor": [*map(float, c), 1.0],
                "metallicFactor": 0.0,
                "roughnessFactor": 0.8,
            },
        }
        for i, c in enumerate(linear.tolist())
    ]
    line_material = {}
    for kind, rgb in (("M", MOUNTAIN_RGB), ("V", VALLEY_RGB)):
        if kind in kinds:
            line_material[kind] = len(materials)
            materials.append(
                {
                    "name": "mountain" if kind == "M" else "valley",
                    "pbrMetallicRoughness": {
                        "baseColorFactor": [*rgb, 1.0],
                        "metallicFactor": 0.0,
                        "roughnessFactor": 1.0,
                    },
                    "emissiveFactor": list(rgb),
                }
            )
    lookup = np.full(max(used) + 1, -1)
    lookup[used] = np.arange(len(used))
    return materials, lookup[np.asarray(face_sheet, dtype=int)], line_material


def _crease_lines(creases: Creases | None, f: int):
    """The crease marks grouped by (face, kind), mountains first, in their input order.

    Returns:
        ``group_face (g,)``, ``group_kind (g,)`` (0 M, 1 V), ``points (2c, 3) <f4`` in group
        order, ``count (g,)`` points per group.
    """
    if creases is None or len(creases[0]) == 0:
        z = np.zeros(0, dtype=int)
        return z, z, np.zeros((0, 3), "<f4"), z
    face, ends, kind = (np.asarray(c) for c in creases)
    k = (np.asarray(kind) == "V").astype(int)
    order = np.argsort(face.astype(np.int64) * 2 + k, kind="stable")
    seg = np.asarray(ends, dtype=float)[order].reshape(-1, 2) / 1000.0
    points = np.concatenate([seg, np.zeros((len(seg), 1))], axis=1).astype("<f4")
    key, count = np.unique(face[order].astype(np.int64) * 2 + k[order], return_counts=True)
    return key // 2, key % 2, points, 2 * count


def _accessor_texts(kinds, counts, bounds) -> list[str]:
    """Each accessor's JSON after its ``bufferView`` (record order)."""
    head = {  # component type and type of each record kind (as in motion_chunks)
        0: ("5126", "VEC3"),
        1: ("5123", "SCALAR"),
        2: ("5126", "VEC3"),
        3: ("5126", "SCALAR"),
        4: ("5126", "VEC4"),
        5: ("5126", "VEC3"),
    }
    return [
        f'"componentType":{head[k][0]},"count":{c},"type":"{head[k][1]}"'
        + ("}" if b is None else f',"min":{b[0]},"max":{b[1]}}}')
        for k, c, b in zip(kinds, counts, bounds, strict=True)
    ]


def _bounds(points: np.ndarray, count: np.ndarray) -> list[tuple[str, str]]:
    """``(min, max)`` JSON arrays of consecutive groups of ``count`` rows of ``points``."""
    if len(count) == 0:
        return []
    start = np.cumsum(count) - count
    lo = np.minimum.reduceat(points, start, axis=0)
    hi = np.maximum.reduceat(points, start, axis=0)
    return list(zip(_floats(lo), _floats(hi), strict=True))


def motion_chunks(
    panels: np.ndarray,
    rot: np.ndarray,
    trans: np.ndarray,
    rest: tuple[np.ndarray, np.ndarray],
    names: Sequence[str],
    face_sheet: np.ndarray,
    colors: np.ndarray,
    creases: Creases | None = None,
) -> tuple[bytes, bytes]:
    """The glTF JSON text and binary chunk of the panels' motion.

    Records (a buffer view and an accessor each) in file order: per panel its positions and
    indices, its mountain then valley lines (if any); the key times; per panel its
    rotations and translations.

    Args:
        panels: ``(f, 8, 3) float, mm``: the panels in the crease pattern (their own frame).
        rot: ``(s, f, 3, 3)``, trans ``(s, f, 3) float, mm``: each panel's motion per state,
            ``x = R x_cp + t``.
        rest: ``R (f, 3, 3)``, ``t (f, 3) mm``: the nodes' still pose (the designed state).
        names: ``f`` node and mesh names.
        face_sheet: ``(f,) int``, each panel's sheet: its material.
        colors: ``(k, 3) float`` sRGB per sheet, ``k > face_sheet.max()``.
        creases: the crease marks (:data:`Creases`), or None.

    Returns:
        The JSON text (ASCII, unpadded) and the binary chunk (padded to 4 bytes).
    """
    panels = np.asarray(panels, dtype=float)
    f, s = len(panels), rot.shape[0]
    v32, kept, tri = _panel_meshes(panels / 1000.0)
    n_vert, n_tri = kept.sum(axis=1), (tri[..., 0] >= 0).sum(axis=1)
    g_face, g_kind, line_pts, g_count = _crease_lines(creases, f)
    g = len(g_face)
    materials, material, line_material = _materials(
        face_sheet, colors, {"MV"[k] for k in g_kind.tolist()}
    )
    times = np.linspace(0.0, SECONDS, s).astype("<f4")
    quat = quaternions(np.asarray(rot)).astype("<f4").transpose(1, 0, 2)  # (f, s, 4)
    shift = (np.asarray(trans) / 1000.0).astype("<f4").transpose(1, 0, 2)  # (f, s, 3)
    # record ids: positions f, indices f, lines g, times 1, rotations f, translations f
    kinds = np.repeat([0, 1, 2, 3, 4, 5], [f, f, g, 1, f, f])
    lengths = np.concatenate(
        [12 * n_vert, 6 * n_tri, 12 * g_count, [4 * s], np.full(f, 16 * s), np.full(f, 12 * s)]
    )
    payloads = [
        np.ascontiguousarray(a).view(np.uint8).reshape(-1)
        for a in (v32[kept], tri[tri[..., 0] >= 0].astype("<u2"), line_pts, times, quat, shift)
    ]
    owner = np.concatenate([np.arange(f), np.arange(f), g_face])  # mesh records by panel
    slot = np.concatenate([np.zeros(f, int), np.ones(f, int), 2 + g_kind])
    base = 2 * f + g
    anim = base + 1 + np.stack([np.arange(f), f + np.arange(f)], axis=1).reshape(-1)
    order = np.concatenate([np.lexsort((slot, owner)), [base], anim])
    at = np.empty_like(order)  # each record's place in the file: its accessor's index
    at[order] = np.arange(len(order))
    binary, offset, length = _gather(payloads, lengths, order)

    counts = np.concatenate([n_vert, 3 * n_tri, g_count, [s], np.full(2 * f, s)]).tolist()
    bounds: list = _bounds(v32.reshape(-1, 3), np.full(f, 8))
    bounds += [None] * f + _bounds(line_pts, g_count) + _bounds(times[:, None], [s])
    bounds += [None] * (2 * f)
    rest_text = _accessor_texts(kinds.tolist(), counts, bounds)
    accessors = [f'{{"bufferView":{r},{rest_text[o]}' for r, o in enumerate(order.tolist())]
    target = {0: ',"target":34962}', 1: ',"target":34963}', 2: ',"target":34962}'}
    views = [
        f'{{"buffer":0,"byteOffset":{o},"byteLength":{n}{target.get(k, "}")}'
        for o, n, k in zip(offset.tolist(), length.tolist(), kinds[order].tolist(), strict=True)
    ]
    extra = [""] * f  # the line primitives of each panel's mesh
    line_at = at[2 * f : base].tolist()
    for face, kind, acc in zip(g_face.tolist(), g_kind.tolist(), line_at, strict=True):
        mat = line_material["MV"[kind]]
        extra[face] += f',{{"attributes":{{"POSITION":{acc}}},"material":{mat},"mode":1}}'
    name = [json.dumps(str(x)) for x in names]
    meshes = [
        f'{{"name":{n},"primitives":[{{"attributes":{{"POSITION":{p}}},"indices":{i},'
        f'"material":{m}}}{x}]}}'
        for n, p, i, m, x in zip(
            name, at[:f].tolist(), at[f : 2 * f].tolist(), material.tolist(), extra, strict=True
        )
    ]
    q_rest = _floats(quaternions(np.asarray(rest[0])[None])[0].astype("<f4"))
    t_rest = _floats((np.asarray(rest[1]) / 1000.0).astype("<f4"))
    nodes = [
        f'{{"name":{n},"mesh":{i},"rotation":{q},"translation":{t}}}'
        for i, (n, q, t) in enumerate(zip(name, q_rest, t_rest, strict=True))
    ]
    root = {"name": "fabgen", "children": list(range(f)), "rotation": _Z_UP_TO_Y_UP}
    nodes.append(_json(root))
    channels = [
        f'{{"sampler":{k},"target":{{"node":{k // 2},"path":"{_PATHS[k % 2]}"}}}}'
        for k in range(2 * f)
    ]
    samplers = [
        f'{{"input":{base},"output":{base + 1 + k},"interpolation":"LINEAR"}}' for k in range(2 * f)
    ]
    text = "".join(
        [
            '{"asset":{"version":"2.0","generator":"fabgen"},"scene":0,',
            f'"scenes":[{{"name":"fold","nodes":[{f}]}}],',
            f'"nodes":[{",".join(nodes)}],"meshes":[{",".join(meshes)}],',
            f'"materials":{_json(materials)},',
            f'"animations":[{{"name":"fold","channels":[{",".join(channels)}],',
            f'"samplers":[{",".join(samplers)}]}}],',
            f'"accessors":[{",".join(accessors)}],"bufferViews":[{",".join(views)}],',
            f'"buffers":[{{"byteLength":{len(binary)}}}]}}',
        ]
    )
    return text.encode("ascii"), binary


def _json(value: Any) -> str:
    """``value`` as the compact JSON of the whole document."""
    return json.dumps(value, separators=(",", ":"), ensure_ascii=True)


def glb_bytes(text: bytes, binary: bytes) -> bytes:
    """The GLB container: 12-byte header, the JSON chunk (space-padded), the BIN chunk."""
    text += b" " * (-len(text) % 4)
    binary += b"\0" * (-len(binary) % 4)
    total = 12 + 8 + len(text) + 8 + len(binary)
    return b"".join(
        [
            struct.pack("<4sII", b"glTF", 2, total),
            struct.pack("<I4s", len(text), b"JSON"),
            text,
            struct.pack("<I4s", len(binary), b"BIN\0"),
            binary,
        ]
    )


def write_motion_glb(
    path: str | PathLike[str],
    panels: np.ndarray,
    rot: np.ndarray,
    trans: np.ndarray,
    rest: tuple[np.ndarray, np.ndarray],
    names: Sequence[str],
    face_sheet: np.ndarray,
    colors: np.ndarray,
    creases: Creases | None = None,
) -> Path:
    """Write ``<name>_motion.glb`` (arguments as :func:`motion_chunks`)."""
    text, binary = motion_chunks(panels, rot, trans, rest, names, face_sheet, colors, creases)
    path = Path(path)
    path.write_bytes(glb_bytes(text, binary))
    return path
