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
``%d``/``%s`` templates as byte rows (:func:`fabgen.export.templated.iter_records`), as
``json.dumps(..., separators=(",", ":"))`` prints it (floats by their ``repr``, from
:func:`fabgen.export.digits.float_rows`), and the binary chunk is gathered in one go
(:func:`motion_chunks`). The tests
run the Khronos glTF validator on it."""

from __future__ import annotations

import json
import re
import struct
from collections.abc import Callable, Iterable, Iterator, Sequence
from os import PathLike
from pathlib import Path
from threading import Event
from typing import Any

import numpy as np

from fabgen.atomic import open_output
from fabgen.export.digits import float_rows
from fabgen.export.templated import iter_records
from fabgen.fabrication.panels import HEX_TRIANGLES
from fabgen.fabrication.threads import run_parts

__all__ = [
    "MOUNTAIN_RGB",
    "SECONDS",
    "VALLEY_RGB",
    "Creases",
    "write_glb",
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


def quaternions(rot: np.ndarray, dtype: Any = float, out: np.ndarray | None = None) -> np.ndarray:
    """Unit quaternions ``(s, ..., 4)`` ``(x, y, z, w)`` (glTF's order) of rotations
    ``(s, ..., 3, 3)``, signs chosen along the first axis so that consecutive ones are the
    short way apart (for interpolation); computed in float64, returned as ``dtype`` (or
    written into ``out``, any array of that shape and layout).

    The same values as scipy's ``Rotation.from_matrix(...).as_quat()`` signed and normalised
    so, to the bit; worked out a block of the second axis at a time (all states of a few
    panels), so that the temporaries stay small."""
    rot = np.asarray(rot, dtype=float)
    s = rot.shape[0]
    flat = rot.reshape(s, -1, 3, 3)
    if out is None:
        out = np.empty(rot.shape[:-2] + (4,), dtype=dtype)
    target = out.reshape(s, -1, 4)
    if not np.shares_memory(target, out):  # (a layout that reshaping would copy)
        raise ValueError("out must be reshapeable to (s, n, 4) without a copy")
    step = max(1, _BLOCK // max(s, 1))
    for a in range(0, flat.shape[1], step):
        r = flat[:, a : a + step]
        # the block's matrices as 9 rows of entries, in one copy
        rows = np.ascontiguousarray(r.reshape(r.shape[:2] + (9,)).transpose(2, 0, 1))
        q = _matrix_quaternions(rows.reshape(9, -1)).reshape(r.shape[:2] + (4,))
        # flip q[k] when it is the long way from the (flipped) q[k - 1]: a running sign
        turn = np.where(np.einsum("sfi,sfi->sf", q[1:], q[:-1]) < 0, -1.0, 1.0)
        q[1:] *= np.cumprod(turn, axis=0)[..., None]
        # the norm as np.linalg.norm sums it (x x + y y + z z + w w, in order), term by term
        norm = q[..., 0] * q[..., 0]
        for k in (1, 2, 3):
            norm += q[..., k] * q[..., k]
        target[:, a : a + step] = q / np.sqrt(norm)[..., None]
    return out


#: Rotations converted at a time (bounds the temporaries: some 300 bytes each).
_BLOCK = 1 << 13

#: Per branch of Shepperd's method (which of ``R00, R11, R22, trace`` is largest): the
#: quaternion ``(x, y, z, w)`` as rows of ``[e0, e1, e2, e3, s01, s02, s12, d0, d1, d2]``
#: (``e_i = 1 - trace + 2 R_ii``, ``e3 = 1 + trace``, ``s_ij = R_ij + R_ji``, ``d0 = R21 -
#: R12``, ``d1 = R02 - R20``, ``d2 = R10 - R01``), as scipy's ``Rotation.from_matrix``.
_SHEPPERD = np.array([[0, 4, 5, 7], [4, 1, 6, 8], [5, 6, 2, 9], [7, 8, 9, 3]])

#: The entries of ``R R^T`` checked against the identity: rows ``i, j`` and ``I_ij``.
_GRAM = ((0, 0, 1.0), (1, 1, 1.0), (2, 2, 1.0), (0, 1, 0.0), (0, 2, 0.0), (1, 2, 0.0))


def _matrix_quaternions(r: np.ndarray) -> np.ndarray:
    """``(n, 4)`` unit quaternions of rotations given as their entries ``(9, n)`` (row by
    row, contiguous): scipy's ``Rotation.from_matrix(rot).as_quat()`` to the bit
    (Shepperd's method, the same sums in the same order), vectorised; scipy itself for
    anything but clean rotations (matrices that it would orthogonalise or refuse)."""
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = r
    det = r00 * (r11 * r22 - r12 * r21) - r01 * (r10 * r22 - r12 * r20)
    det += r02 * (r10 * r21 - r11 * r20)
    # scipy's test: R R^T within 1e-12 (and 1e-5 relative) of I, else it orthogonalises
    # (here half of that, so that no borderline case is decided differently)
    clean = bool(np.all(det > 0.5))
    for i, j, eye in _GRAM:
        a, b = r[3 * i : 3 * i + 3], r[3 * j : 3 * j + 3]
        dot = a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
        clean = clean and not np.any(np.abs(dot - eye) > 0.5e-12 + 0.5e-5 * eye)
    if not clean:
        from scipy.spatial.transform import Rotation

        return Rotation.from_matrix(r.T.reshape(-1, 3, 3)).as_quat()
    trace = r00 + r11 + r22
    values = np.empty((10, r.shape[1]))
    for k, diagonal in enumerate((r00, r11, r22)):
        values[k] = 1 - trace + 2 * diagonal
    values[3] = 1 + trace
    np.add(r10, r01, out=values[4])
    np.add(r20, r02, out=values[5])
    np.add(r21, r12, out=values[6])
    np.subtract(r21, r12, out=values[7])
    np.subtract(r02, r20, out=values[8])
    np.subtract(r10, r01, out=values[9])
    # the first largest of R00, R11, R22, trace (np.argmax along a short first axis is slow)
    branch = np.zeros(r.shape[1], dtype=np.intp)
    top = r00
    for k, candidate in enumerate((r11, r22, trace), start=1):
        above = candidate > top
        branch[above] = k
        top = np.where(above, candidate, top)
    n = r.shape[1]  # values[_SHEPPERD[branch].T, i] for every i, as one gather
    q = values.ravel()[_SHEPPERD[branch].T * n + np.arange(n)]  # (4, n)
    norm = np.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    return (q / norm).T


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
    x, y, z = (np.ascontiguousarray(v32[..., c]) for c in range(3))  # (coordinate by
    # coordinate: no reduction over a short axis)
    same = (x[:, :, None] == x[:, None]) & (y[:, :, None] == y[:, None])
    same &= z[:, :, None] == z[:, None]  # (f, 8, 8)
    first = np.argmax(same, axis=2)  # each corner's first equal one
    kept = first == np.arange(8)
    rank = np.take_along_axis(np.cumsum(kept, axis=1) - 1, first, axis=1)
    tri = rank[:, HEX_TRIANGLES]
    flat = (
        (tri[..., 0] == tri[..., 1]) | (tri[..., 1] == tri[..., 2]) | (tri[..., 2] == tri[..., 0])
    )
    tri[flat] = -1
    return v32, kept, tri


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


#: The JSON of each kind of record (accessor, buffer view), a trailing comma each.
_ACCESSOR_BOUNDED = (
    '{"bufferView":%d,"componentType":5126,"count":%d,"type":"VEC3","min":[%s],"max":[%s]},'
)
_ACCESSOR_INDICES = '{"bufferView":%d,"componentType":5123,"count":%d,"type":"SCALAR"},'
_ACCESSOR_TIMES = (
    '{"bufferView":%d,"componentType":5126,"count":%d,"type":"SCALAR","min":[%r],"max":[%r]},'
)
_ACCESSOR_MOTION = (
    '{"bufferView":%d,"componentType":5126,"count":%d,"type":"VEC4"},'
    '{"bufferView":%d,"componentType":5126,"count":%d,"type":"VEC3"},'
)
_VIEW_VERTICES = '{"buffer":0,"byteOffset":%d,"byteLength":%d,"target":34962},'
_VIEW_INDICES = '{"buffer":0,"byteOffset":%d,"byteLength":%d,"target":34963},'
_VIEW = '{"buffer":0,"byteOffset":%d,"byteLength":%d},'
_NODE = '{"name":%s,"mesh":%d,"rotation":[%s],"translation":[%s]},'
_MESH = '{"name":%s,"primitives":[{"attributes":{"POSITION":%d},"indices":%d,"material":%d}'
_MESH_LINES = ',{"attributes":{"POSITION":%d},"material":%d,"mode":1}'
_CHANNELS = (
    '{"sampler":%d,"target":{"node":%d,"path":"rotation"}},'
    '{"sampler":%d,"target":{"node":%d,"path":"translation"}},'
)
_SAMPLER = '{"input":%d,"output":%d,"interpolation":"LINEAR"},'


def _quoted(names: Sequence[str]) -> np.ndarray:
    """``(f, w) uint8``: the names as JSON strings (as ``json.dumps`` quotes them), text
    rows for :func:`~fabgen.export.templated.iter_records`."""
    plain = re.compile(r"[A-Za-z0-9_.\- ]*")
    if plain.fullmatch("".join(map(str, names))):
        text = [f'"{x}"' for x in names]
    else:
        text = [json.dumps(str(x)) for x in names]
    out = np.array(text, dtype="S").reshape(len(text))
    return out.view(np.uint8).reshape(len(text), out.dtype.itemsize)


def _each(template: str, *columns: np.ndarray) -> list[bytes | bytearray]:
    """``template`` printed for every row of the columns, one after the other (in parts):
    ``(n,) int`` columns for ``%d``, ``(n, w) uint8`` text for ``%s``."""
    n = len(columns[0])
    return list(iter_records([template], np.zeros(n, dtype=np.int64), [list(columns)]))


def _mesh_records(v32, kept, tri, g_face, g_count, line_pts):
    """The mesh records of the binary chunk, in file order: per panel its positions and
    indices, then its line groups; each padded to 4 bytes.

    Returns:
        ``at (3,)`` tuple: the record (accessor) index of each panel's positions ``(f,)``,
        indices ``(f,)`` and each line group's ``(g,)``; ``offset``, ``length`` ``(r,)``
        bytes in file order; the records as one ``<u2`` array.
    """
    f, g = len(kept), len(g_face)
    n_vert, n_tri = kept.sum(axis=1), (tri[..., 0] >= 0).sum(axis=1)
    groups = np.bincount(g_face, minlength=f)
    first = np.cumsum(2 + groups) - (2 + groups)  # each panel's first record
    line_at = first[g_face] + 2 + np.arange(g) - (np.cumsum(groups) - groups)[g_face]
    length = np.empty(2 * f + g, dtype=np.int64)
    length[first], length[first + 1], length[line_at] = 12 * n_vert, 6 * n_tri, 12 * g_count
    padded = length + (-length % 4)
    offset = np.cumsum(padded) - padded
    chunk = np.zeros(int(padded.sum()) // 2, dtype="<u2")
    for at, count, rows in (
        (first, n_vert, v32[kept].view("<u2").reshape(-1, 6)),
        (first + 1, n_tri, tri[tri[..., 0] >= 0].astype("<u2")),
        (line_at, g_count, line_pts.view("<u2").reshape(-1, 6)),
    ):
        owner = np.repeat(np.arange(len(count)), count)
        local = np.arange(len(owner)) - (np.cumsum(count) - count)[owner]
        width = rows.shape[1]
        chunk[(offset[at][owner] // 2 + width * local)[:, None] + np.arange(width)] = rows
    return (first, first + 1, line_at), offset, length, chunk


def motion_chunks(
    panels: np.ndarray,
    rot: np.ndarray,
    trans: np.ndarray,
    rest: tuple[np.ndarray, np.ndarray],
    names: Sequence[str],
    face_sheet: np.ndarray,
    colors: np.ndarray,
    creases: Creases | None = None,
) -> tuple[Iterator[str], list[np.ndarray]]:
    """The glTF JSON text and binary chunk of the panels' motion.

    Records (a buffer view and an accessor each) in file order: per panel its positions and
    indices, its mountain then valley lines (if any); the key times; per panel its
    rotations and translations. The animation records are one ``(f, 7 s) <f4`` array
    (each panel's rotations, then its translations), filled in place.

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
        The JSON text as parts to write one after the other (ASCII, unpadded; each printed
        when it is asked for) and the binary chunk as arrays likewise (4-byte multiples).
    """
    text, binary, fill = _motion_document(
        panels, rot, trans, rest, names, face_sheet, colors, creases
    )
    fill(Event())
    return text, binary


def _motion_document(
    panels: np.ndarray,
    rot: np.ndarray,
    trans: np.ndarray,
    rest: tuple[np.ndarray, np.ndarray],
    names: Sequence[str],
    face_sheet: np.ndarray,
    colors: np.ndarray,
    creases: Creases | None = None,
) -> tuple[Iterator[str], list[np.ndarray], Callable[[Event], None]]:
    """:func:`motion_chunks` with the animation records (``binary[-1]``) not yet filled:
    ``fill(stop)`` works them out (the JSON does not need them)."""
    panels = np.asarray(panels, dtype=float)
    f, s = len(panels), rot.shape[0]
    v32, kept, tri = _panel_meshes(panels / 1000.0)
    n_vert, n_tri = kept.sum(axis=1), (tri[..., 0] >= 0).sum(axis=1)
    g_face, g_kind, line_pts, g_count = _crease_lines(creases, f)
    g = len(g_face)
    materials, material, line_material = _materials(
        face_sheet, colors, {"MV"[k] for k in g_kind.tolist()}
    )
    (pos_at, idx_at, line_at), offset, length, mesh = _mesh_records(
        v32, kept, tri, g_face, g_count, line_pts
    )
    times = np.linspace(0.0, SECONDS, s).astype("<f4")
    motion = np.empty((f, 7 * s), dtype="<f4")  # per panel: s rotations, s translations

    def fill(stop: Event) -> None:
        quaternions(np.asarray(rot), out=motion[:, : 4 * s].reshape(f, s, 4).transpose(1, 0, 2))
        if stop.is_set():
            return
        np.divide(
            np.asarray(trans, dtype=float),
            1000.0,
            out=motion[:, 4 * s :].reshape(f, s, 3).transpose(1, 0, 2),
            casting="same_kind",
        )

    base = 2 * f + g  # the times' record; then per panel its rotations and translations
    binary = [mesh, times, motion]

    # the JSON: each mesh record's kind (0 positions or lines, bounded; 1 indices), id,
    # count and bounds (file order); printed a section at a time as it is written
    kind = np.zeros(base, dtype=np.int64)
    kind[idx_at] = 1
    head = np.zeros((base, 2), dtype=np.int64)  # accessor (= buffer view) id, count
    head[:, 0] = np.arange(base)
    head[pos_at, 1], head[idx_at, 1], head[line_at, 1] = n_vert, 3 * n_tri, g_count
    bounds = np.zeros((base, 6))
    bounds[pos_at] = np.concatenate([v32.min(axis=1), v32.max(axis=1)], axis=1)
    if g:
        start = np.cumsum(g_count) - g_count
        lo, hi = np.minimum.reduceat(line_pts, start), np.maximum.reduceat(line_pts, start)
        bounds[line_at] = np.concatenate([lo, hi], axis=1)
    name = _quoted(names)
    line_mat = np.array([line_material.get(k, -1) for k in "MV"], dtype=np.int64)[g_kind]
    ids = 2 * np.arange(f)  # each panel's first channel (and sampler)

    def sections() -> Iterator[str]:
        yield '{"asset":{"version":"2.0","generator":"fabgen"},"scene":0,'
        yield f'"scenes":[{{"name":"fold","nodes":[{f}]}}],"nodes":['
        yield from _nodes_json(name, rest)
        root = {"name": "fabgen", "children": list(range(f)), "rotation": _Z_UP_TO_Y_UP}
        yield _json(root) + '],"meshes":['
        yield from _listed(_meshes_json(name, g_face, pos_at, idx_at, material, line_at, line_mat))
        yield f'],"materials":{_json(materials)},"animations":[{{"name":"fold","channels":['
        yield from _listed(_each(_CHANNELS, ids, ids // 2, ids + 1, ids // 2))
        yield '],"samplers":['
        yield from _listed(_each(_SAMPLER, np.full(2 * f, base), base + 1 + np.arange(2 * f)))
        yield ']}],"accessors":['
        yield from _listed(_accessors_json(kind, head, bounds, s, times, f))
        yield '],"bufferViews":['
        yield from _listed(_views_json(kind, offset, length, s, int(mesh.nbytes), f))
        yield f'],"buffers":[{{"byteLength":{sum(int(b.nbytes) for b in binary)}}}]}}'

    return sections(), binary, fill


def _listed(parts: list) -> list:
    """Parts of JSON items each with a trailing comma, the last comma dropped."""
    return parts[:-1] + [parts[-1][:-1]] if parts else parts


def _accessors_json(
    kind: np.ndarray, head: np.ndarray, bounds: np.ndarray, s: int, times: np.ndarray, f: int
) -> list:
    """The accessors, each with a trailing comma: the mesh records (``kind``, ``head``
    ``(r, 2)`` id and count, ``bounds`` ``(r, 6)``), the key times, per panel (``f``) its motion."""
    base = len(kind)
    box = bounds[kind == 0]
    lo_hi = float_rows(box.reshape(-1, 3))  # each record's min and max, one after the other
    bounded = [head[kind == 0, 0], head[kind == 0, 1], lo_hi[0::2], lo_hi[1::2]]
    text = list(
        iter_records(
            [_ACCESSOR_BOUNDED, _ACCESSOR_INDICES],
            kind,
            [bounded, [head[kind == 1, 0], head[kind == 1, 1]]],
        )
    )
    text.append(_ACCESSOR_TIMES % (base, s, float(times[0]), float(times[-1])))
    anim = base + 1 + 2 * np.arange(f)
    return text + _each(_ACCESSOR_MOTION, anim, np.full(f, s), anim + 1, np.full(f, s))


def _views_json(
    kind: np.ndarray, offset: np.ndarray, length: np.ndarray, s: int, end: int, f: int
) -> list:
    """The buffer views, each with a trailing comma: the mesh records (``offset``,
    ``length`` bytes, up to ``end``), the key times, per panel its motion."""
    mesh, index = kind == 0, kind == 1
    text = list(
        iter_records(
            [_VIEW_VERTICES, _VIEW_INDICES],
            kind,
            [[offset[mesh], length[mesh]], [offset[index], length[index]]],
        )
    )
    text.append(_VIEW % (end, 4 * s))
    at = end + 4 * s + 28 * s * np.arange(f)  # each panel's rotations, then translations
    return text + _each(_VIEW + _VIEW, at, np.full(f, 16 * s), at + 16 * s, np.full(f, 12 * s))


def _meshes_json(name, g_face, pos_at, idx_at, material, line_at, line_mat) -> list:
    """The meshes, each with a trailing comma: per panel its triangles, then its line
    groups (``g_face`` sorted) with their accessors and materials."""
    f, g = len(name), len(g_face)
    groups = np.bincount(g_face, minlength=f)
    piece = np.ones(2 * f + g, dtype=np.int64)  # per panel: its mesh, its lines, the end
    first = np.cumsum(2 + groups) - (2 + groups)
    piece[first], piece[first + 1 + groups] = 0, 2
    return list(
        iter_records(
            [_MESH, _MESH_LINES, "]},"],
            piece,
            [[name, pos_at, idx_at, material], [line_at, line_mat], []],
        )
    )


def _nodes_json(name: np.ndarray, rest: tuple[np.ndarray, np.ndarray]) -> list:
    """The panels' nodes in their still pose ``rest`` (mm), each with a trailing comma."""
    q = quaternions(np.asarray(rest[0])[None], "<f4")[0].astype(float)
    t = (np.asarray(rest[1]) / 1000.0).astype("<f4").astype(float)
    return _each(_NODE, name, np.arange(len(name)), float_rows(q), float_rows(t))


def _json(value: Any) -> str:
    """``value`` as the compact JSON of the whole document."""
    return json.dumps(value, separators=(",", ":"), ensure_ascii=True)


def write_glb(
    path: str | PathLike[str],
    text: Iterable[str],
    binary: Sequence[np.ndarray],
    fill: Callable[[Event], None] | None = None,
) -> Path:
    """Write a GLB container: 12-byte header, the JSON chunk (``text``'s ASCII parts, each
    written as it comes, space-padded), the BIN chunk (``binary``'s contiguous arrays,
    zero-padded). The lengths in the headers are written last.

    ``fill(stop)`` (optional) fills ``binary``'s arrays first: in a second thread while the
    JSON is written, when :func:`~fabgen.fabrication.threads.sweep_threads` allows."""
    path = Path(path)
    with open_output(path) as f:
        f.write(bytes(20))  # the header and the JSON chunk's header, once known

        def json_chunk(stop: Event) -> int:
            size = 0
            for part in text:
                if stop.is_set():  # (the fill failed: the file is not finished)
                    break
                data = part.encode("ascii") if isinstance(part, str) else part
                f.write(data)
                size += len(data)
            return size

        if fill is None:
            size = json_chunk(Event())
        else:  # the records' numpy work runs without the GIL, the JSON's text mostly not
            size = run_parts(lambda k, stop: (json_chunk, fill)[k](stop), [0, 1])[0]
        f.write(b" " * (-size % 4))
        size += -size % 4
        n_bin = sum(int(b.nbytes) for b in binary)
        f.write(struct.pack("<I4s", n_bin + (-n_bin % 4), b"BIN\0"))
        for b in binary:
            f.write(memoryview(np.ascontiguousarray(b)).cast("B"))
        f.write(b"\0" * (-n_bin % 4))
        total = 12 + 8 + size + 8 + n_bin + (-n_bin % 4)
        f.seek(0)
        f.write(struct.pack("<4sII", b"glTF", 2, total) + struct.pack("<I4s", size, b"JSON"))
    return path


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
    """Write ``<name>_motion.glb`` (arguments as :func:`motion_chunks`): with many
    rotations the animation records are worked out while the JSON is written
    (:func:`write_glb`'s ``fill``)."""
    text, binary, fill = _motion_document(
        panels, rot, trans, rest, names, face_sheet, colors, creases
    )
    if int(np.prod(np.shape(rot)[:2])) < _FILL_BESIDE_FROM:
        fill(Event())
        return write_glb(path, text, binary)
    return write_glb(path, text, binary, fill)


#: Rotations from which the records are filled beside the JSON: 10,000 panels' 48 states
#: take 0.246 -> 0.223 s; 1,000 panels' (48,000) gain nothing (a thread's start, the GIL).
_FILL_BESIDE_FROM = 200_000
