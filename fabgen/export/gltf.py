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
version, no dates), so the same input gives the same bytes. The tests run the Khronos
glTF validator on it."""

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
    "glb_bytes",
    "motion_document",
    "quaternions",
    "write_motion_glb",
]

#: Seconds the whole motion (first state to last) takes to play.
SECONDS = 4.0

#: Crease mark colours (linear RGB): mountain red, valley blue.
MOUNTAIN_RGB = (1.0, 0.0, 0.0)
VALLEY_RGB = (0.0, 0.0, 1.0)

_ARRAY_BUFFER, _ELEMENT_ARRAY_BUFFER = 34962, 34963
_FLOAT, _UNSIGNED_SHORT, _UNSIGNED_INT = 5126, 5123, 5125
#: A quarter turn about x, (x, y, z) -> (x, z, -y): the input's +z up becomes glTF's +y.
_Z_UP_TO_Y_UP = [-float(np.sqrt(0.5)), 0.0, 0.0, float(np.sqrt(0.5))]


def quaternions(rot: np.ndarray) -> np.ndarray:
    """Unit quaternions ``(s, 4)`` ``(x, y, z, w)`` (glTF's order) of rotations ``(s, 3, 3)``,
    signs chosen so that consecutive ones are the short way apart (for interpolation)."""
    from scipy.spatial.transform import Rotation

    q = Rotation.from_matrix(np.asarray(rot, dtype=float)).as_quat()
    for k in range(1, len(q)):
        if np.dot(q[k], q[k - 1]) < 0:
            q[k] = -q[k]
    return q / np.linalg.norm(q, axis=1, keepdims=True)


class _Buffer:
    """The binary chunk and its accessors, appended in call order."""

    def __init__(self) -> None:
        self.data = bytearray()
        self.views: list[dict[str, Any]] = []
        self.accessors: list[dict[str, Any]] = []

    def add(self, array: np.ndarray, kind: str, target: int | None = None, bounds=False) -> int:
        """Append ``array`` (float32 or an index type) as one view and accessor; its index."""
        raw = np.ascontiguousarray(array)
        view: dict[str, Any] = {"buffer": 0, "byteOffset": len(self.data)}
        view["byteLength"] = raw.nbytes
        if target is not None:
            view["target"] = target
        self.data += raw.tobytes()
        self.data += b"\0" * (-len(self.data) % 4)
        self.views.append(view)
        component = {"f": _FLOAT, "H": _UNSIGNED_SHORT, "I": _UNSIGNED_INT}[raw.dtype.char]
        acc: dict[str, Any] = {
            "bufferView": len(self.views) - 1,
            "componentType": component,
            "count": int(raw.shape[0]),
            "type": kind,
        }
        if bounds:  # float32 values as doubles: exact, so the validator finds them equal
            flat = raw.reshape(len(raw), -1)
            acc["min"] = [float(x) for x in flat.min(axis=0)]
            acc["max"] = [float(x) for x in flat.max(axis=0)]
        self.accessors.append(acc)
        return len(self.accessors) - 1


def _srgb_to_linear(c: np.ndarray) -> np.ndarray:
    """sRGB components in ``[0, 1]`` to linear ones (the sRGB transfer function)."""
    c = np.asarray(c, dtype=float)
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)


def _panel_mesh(buf: _Buffer, hexa_m: np.ndarray) -> dict[str, int]:
    """Position and index accessors of one panel (corners equal in float32 merged and the
    triangles that collapse with them dropped, so that no triangle is degenerate)."""
    v32 = np.asarray(hexa_m, dtype="<f4") + np.float32(0.0)
    rows, first, inverse = np.unique(v32, axis=0, return_index=True, return_inverse=True)
    order = np.argsort(first)  # vertices in corner order, not sorted order
    rank = np.empty_like(order)
    rank[order] = np.arange(len(order))
    tri = rank[inverse.reshape(-1)][HEX_TRIANGLES]
    tri = tri[(tri[:, 0] != tri[:, 1]) & (tri[:, 1] != tri[:, 2]) & (tri[:, 2] != tri[:, 0])]
    position = buf.add(rows[order], "VEC3", _ARRAY_BUFFER, bounds=True)
    indices = buf.add(tri.astype("<u2").reshape(-1), "SCALAR", _ELEMENT_ARRAY_BUFFER)
    return {"position": position, "indices": indices}


def motion_document(
    panels: np.ndarray,
    rot: np.ndarray,
    trans: np.ndarray,
    rest: tuple[np.ndarray, np.ndarray],
    names: Sequence[str],
    face_sheet: np.ndarray,
    colors: np.ndarray,
    creases: Sequence[tuple[int, np.ndarray, str]] = (),
) -> tuple[dict[str, Any], bytes]:
    """The glTF JSON and binary chunk of the panels' motion.

    Args:
        panels: ``(f, 8, 3) float, mm``: the panels in the crease pattern (their own frame).
        rot: ``(s, f, 3, 3)``, trans ``(s, f, 3) float, mm``: each panel's motion per state,
            ``x = R x_cp + t``.
        rest: ``R (f, 3, 3)``, ``t (f, 3) mm``: the nodes' still pose (the designed state).
        names: ``f`` node and mesh names.
        face_sheet: ``(f,) int``, each panel's sheet: its material.
        colors: ``(k, 3) float`` sRGB per sheet, ``k > face_sheet.max()``.
        creases: ``(face, ends (2, 2) float mm in the crease pattern, "M" | "V")`` marks.

    Returns:
        The document (``buffers[0].byteLength`` set) and the binary chunk.
    """
    panels = np.asarray(panels, dtype=float)
    buf = _Buffer()
    used = sorted({int(s) for s in face_sheet})  # materials of the sheets there are only
    material_of = {s: k for k, s in enumerate(used)}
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
        if any(a == kind for _, _, a in creases):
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
    by_face: dict[tuple[int, str], list[np.ndarray]] = {}  # once, not per panel
    for face, ends, kind in creases:
        by_face.setdefault((face, kind), []).append(ends)
    meshes, nodes = [], []
    for i, hexa in enumerate(panels):
        acc = _panel_mesh(buf, hexa / 1000.0)
        primitives: list[dict[str, Any]] = [
            {
                "attributes": {"POSITION": acc["position"]},
                "indices": acc["indices"],
                "material": material_of[int(face_sheet[i])],
            }
        ]
        for kind in ("M", "V"):
            ends = by_face.get((i, kind), [])
            if ends:
                seg = np.concatenate([np.asarray(e, dtype=float) for e in ends]) / 1000.0
                pts = np.concatenate([seg, np.zeros((len(seg), 1))], axis=1).astype("<f4")
                pos = buf.add(pts, "VEC3", _ARRAY_BUFFER, bounds=True)
                primitives.append(
                    {"attributes": {"POSITION": pos}, "material": line_material[kind], "mode": 1}
                )
        meshes.append({"name": names[i], "primitives": primitives})
        q = quaternions(np.asarray(rest[0][i])[None])[0]
        nodes.append(
            {
                "name": names[i],
                "mesh": i,
                "rotation": [float(x) for x in q.astype("<f4")],
                "translation": [float(x) for x in (rest[1][i] / 1000.0).astype("<f4")],
            }
        )
    nodes.append(
        {"name": "fabgen", "children": list(range(len(panels))), "rotation": _Z_UP_TO_Y_UP}
    )
    n_states = rot.shape[0]
    times = np.linspace(0.0, SECONDS, n_states).astype("<f4")
    t_acc = buf.add(times, "SCALAR", bounds=True)
    samplers, channels = [], []
    for i in range(len(panels)):
        for path, values in (
            ("rotation", quaternions(rot[:, i]).astype("<f4")),
            ("translation", (np.asarray(trans[:, i]) / 1000.0).astype("<f4")),
        ):
            out = buf.add(values, "VEC4" if path == "rotation" else "VEC3")
            channels.append({"sampler": len(samplers), "target": {"node": i, "path": path}})
            samplers.append({"input": t_acc, "output": out, "interpolation": "LINEAR"})
    doc = {
        "asset": {"version": "2.0", "generator": "fabgen"},
        "scene": 0,
        "scenes": [{"name": "fold", "nodes": [len(panels)]}],
        "nodes": nodes,
        "meshes": meshes,
        "materials": materials,
        "animations": [{"name": "fold", "channels": channels, "samplers": samplers}],
        "accessors": buf.accessors,
        "bufferViews": buf.views,
        "buffers": [{"byteLength": len(buf.data)}],
    }
    return doc, bytes(buf.data)


def glb_bytes(doc: dict[str, Any], binary: bytes) -> bytes:
    """The GLB container: 12-byte header, the JSON chunk (space-padded), the BIN chunk."""
    text = json.dumps(doc, separators=(",", ":"), ensure_ascii=True).encode("ascii")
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
    creases: Sequence[tuple[int, np.ndarray, str]] = (),
) -> Path:
    """Write ``<name>_motion.glb`` (arguments as :func:`motion_document`)."""
    doc, binary = motion_document(panels, rot, trans, rest, names, face_sheet, colors, creases)
    path = Path(path)
    path.write_bytes(glb_bytes(doc, binary))
    return path
