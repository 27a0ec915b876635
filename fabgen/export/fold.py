"""FOLD 1.2 files: the crease pattern on top, the designed state and the motion as frames."""

from __future__ import annotations

import io
import json
from pathlib import Path
from typing import Any

import numpy as np

from fabgen import __version__
from fabgen.atomic import write_file
from fabgen.export.numbers_json import dumps_compact as _dumps
from fabgen.export.numbers_json import numbers_bytes
from fabgen.gc_pause import gc_paused
from fabgen.geometry.mesh import CreasePattern, Motion

__all__ = [
    "fold_document",
    "fold_file_text",
    "fold_text",
    "read_fold",
    "write_fold",
]


def _frame(vertices: np.ndarray, fold: np.ndarray, driver_deg: float, title: str, conv) -> dict:
    return {
        "frame_title": title,
        "frame_classes": ["foldedForm"],
        "frame_attributes": ["3D"],
        "frame_parent": 0,
        "frame_inherit": True,
        "vertices_coords": conv(vertices),
        "edges_foldAngle": conv(np.degrees(fold)),
        "fabgen:fold_angle": driver_deg,
    }


def fold_document(cp: CreasePattern, motion: Motion, name: str) -> dict[str, Any]:
    """The FOLD document of a pattern and its motion.

    The top level is the crease pattern (2D, mm, designed fold angles); ``file_frames[0]`` is
    the designed state in the coordinates of the input curve; ``file_frames[1:]`` are the
    motion states in increasing crease fold angle.

    Args:
        cp: the crease pattern with its designed state.
        motion: folded states, ``motion.driver_angle`` increasing.
        name: the design's name, used as title.
    """
    with gc_paused():
        return _document(cp, motion, name, np.ndarray.tolist)


def fold_file_text(cp: CreasePattern, motion: Motion, name: str) -> bytes:
    """``fold_text(fold_document(cp, motion, name))`` as its bytes (ASCII: the file's bytes),
    without the document.

    The arrays go to text one by one, so only one of them is ever held as Python lists; the
    encoder's bytes are joined as they are (no copy to ``str`` and back for the file).
    """
    return _fold_bytes(_document(cp, motion, name, np.asarray))


def _document(cp: CreasePattern, motion: Motion, name: str, conv) -> dict[str, Any]:
    """The document; ``conv`` turns each large array into what it holds (list or array)."""
    driver_deg = float(np.degrees(cp.fold_angle[cp.driver_edge]))
    title = f"{name}: designed state"
    frames = [_frame(cp.vertices_3d, cp.fold_angle, driver_deg, title, conv)]
    for k, angle in enumerate(motion.driver_angle):
        deg = float(np.degrees(angle))
        title = f"{name}: {deg:.1f} deg"
        frames.append(_frame(motion.vertices[k], motion.fold_angle[k], deg, title, conv))
    return {
        "file_spec": 1.2,
        "file_creator": f"fabgen {__version__}",
        "file_title": name,
        "file_classes": ["singleModel"],
        "frame_title": f"{name}: crease pattern",
        "frame_classes": ["creasePattern"],
        "frame_attributes": ["2D"],
        "frame_unit": "mm",
        "vertices_coords": conv(cp.vertices_2d),
        "edges_vertices": conv(cp.edges),
        "edges_assignment": cp.assignment.tolist(),
        # Degrees, valley positive, 0 on boundary edges (FOLD 1.2). Origami Simulator reads this
        # key as its target angles in degrees; no FOLD 1.0 ``edges_foldAngles`` beside it, which
        # its importer would copy over this one (tests/test_origami_simulator.py cites the code).
        "edges_foldAngle": conv(np.degrees(cp.fold_angle)),
        "faces_vertices": conv(cp.faces),
        "fabgen:curve_vertices": [c.tolist() for c in cp.curve_vertices],
        "fabgen:face_sheet": cp.face_sheet.tolist(),
        "fabgen:glue": cp.glue.tolist(),
        "fabgen:driver_edge": int(cp.driver_edge),
        "file_frames": frames,
    }


def fold_text(doc: dict[str, Any]) -> str:
    """A FOLD document as compact, deterministic JSON text (one frame per line).

    The text is that of ``json.dumps(..., separators=(",", ":"), allow_nan=False)`` of the
    body, then of each frame: every float as Python's ``repr`` writes it.
    """
    return _fold_bytes(doc).decode("ascii")


def _fold_bytes(doc: dict[str, Any]) -> bytes:
    """:func:`fold_text` as its bytes (JSON as ``json.dumps`` writes it is ASCII)."""
    # each object's pieces go into one growing buffer as they are made, and are freed: the
    # memory of one frame's pieces serves the next (fresh pages cost a fault each here), and
    # getvalue() hands the buffer over without a copy
    out = io.BytesIO()
    with gc_paused():
        body = {k: v for k, v in doc.items() if k != "file_frames"}
        parts = _object_pieces(body)
        parts[-1] = b',\n"file_frames":[\n'  # the body's closing brace
        out.writelines(parts)
        for k, frame in enumerate(doc.get("file_frames", [])):
            if k:
                out.write(b",\n")
            out.writelines(_object_pieces(frame))
        out.write(b"\n]}\n")
        return out.getvalue()


#: Keys whose values are nested lists of numbers only: written by the fast encoder.
_NUMBER_KEYS = frozenset(
    {
        "vertices_coords",
        "edges_vertices",
        "edges_foldAngle",
        "faces_vertices",
        "fabgen:curve_vertices",
        "fabgen:face_sheet",
        "fabgen:glue",
    }
)


def _object_pieces(obj: dict[str, Any]) -> list[bytes]:
    """``json.dumps`` of a dict (compact, no NaN) as pieces to join, its number arrays by
    :func:`numbers_bytes`; the last piece is the closing brace."""
    pieces = [b"{"]
    for k, v in obj.items():
        key = json.dumps(k).encode("ascii")
        pieces += [b",", key, b":"] if len(pieces) > 1 else [key, b":"]
        pieces.append(numbers_bytes(v) if k in _NUMBER_KEYS else _dumps(v).encode("ascii"))
    pieces.append(b"}")
    return pieces


def write_fold(path: Path, doc: dict[str, Any]) -> None:
    """Write a FOLD document (see :func:`fold_text`)."""
    write_file(path, _fold_bytes(doc))


def read_fold(path: Path) -> dict[str, Any]:
    """Read a FOLD file back with plain json."""
    return json.loads(Path(path).read_text(encoding="utf-8"))
