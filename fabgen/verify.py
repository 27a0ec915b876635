"""Every figure of the report, recomputed from a written FOLD document.

The checks read only what a user's tool would read (the FOLD arrays), so a figure in
``report.json`` can never describe geometry other than the file's.

Tolerances are round-off, scaled to the model: :data:`TOLERANCES` hold for panels at most
:data:`ASPECT_FREE` times thinner than the model near the origin, and grow with
:func:`tolerance_scale` (the distance from the origin over the size, times the square of the
size over the thinnest panel's height over ``ASPECT_FREE``). A wrong figure still fails: a
vertex moved by a millionth of the model's size is caught on any model that is not a sliver
thousands of times thinner than it is long.

The figures and the scaling of their tolerances are docs/geometry.md §10.
"""

from __future__ import annotations

import json
from itertools import chain
from typing import Any

import numpy as np
import orjson
import simdjson
from pydantic_core import from_json

from fabgen.gc_pause import gc_paused
from fabgen.geometry.checks import (
    ASPECT_FREE,
    degree4_residuals,
    kawasaki_errors,
    model_proportions,
    panel_height,
    proportions_scale,
    state_figures,
    tolerance_scale,
)
from fabgen.geometry.mesh import Topology, topology
from fabgen.kinematics.degree4 import vertex_stars
from fabgen.kinematics.dof import ZERO_SV, DofResult, glued_mesh, numerical_dof
from fabgen.kinematics.dof_degree4 import degree4_dof

__all__ = [
    "ASPECT_FREE",
    "GENERIC_FOLD_DEG",
    "TOLERANCES",
    "dof_at_a_clear_state",
    "dof_noise",
    "fold_figures",
    "model_proportions",
    "panel_height",
    "read_fold_arrays",
    "read_fold_text",
    "tolerance_scale",
    "tolerance_warnings",
    "tolerances",
]

#: Largest value of each figure that counts as round-off on a well-shaped model (relative
#: figures are ratios, the ``_mm`` ones are scaled by the model's size, angles are in
#: degrees). A model is well shaped when its panels are at most :data:`ASPECT_FREE` times
#: thinner than the model and it lies within its own size of the origin; beyond that the
#: limits grow with :func:`tolerance_scale`.
TOLERANCES = {
    "max_kawasaki_error_deg": 1e-9,
    "max_angle_defect_deg": 1e-9,
    "max_isometry_error": 1e-9,
    "max_planarity_error_mm": 1e-9,
    "max_closure_error_mm": 1e-9,
    "max_degree4_error": 1e-9,
    "max_crease_angle_error_deg": 1e-9,
    "max_fold_angle_mismatch_deg": 1e-9,
    "max_glue_gap_mm": 1e-9,
}


def dof_noise(vertices_2d: np.ndarray, states: np.ndarray, faces: np.ndarray) -> float:
    """Factor (>= 1) by which round-off of the constraint Jacobian exceeds a well-shaped
    model's: its rows are unit directions, so the coordinates' round-off divided once by the
    panel's height (:func:`tolerance_scale` without the square)."""
    return _noise(*model_proportions(vertices_2d, states, faces))


def _noise(far: float, thin: float) -> float:
    """:func:`dof_noise` of a model with these :func:`model_proportions`."""
    return max(1.0, far) * max(1.0, thin / ASPECT_FREE)


#: Where the designed state's DOF cannot be told from round-off, it is counted again at the
#: written frame folded nearest this (deg): the most generic state of a rigid folding motion,
#: furthest from the flat and the folded-flat ones.
GENERIC_FOLD_DEG = 90.0


def dof_at_a_clear_state(
    states: np.ndarray,
    faces: np.ndarray,
    glue: np.ndarray,
    fold_deg: np.ndarray,
    noise: float,
    topo: Topology | None = None,
) -> tuple[DofResult, float]:
    """The DOF at the designed state, or at a better-conditioned written one.

    The count is infinitesimal, so it holds at a generic state: a nearly flat state of a
    long, thin sheet has genuine singular values all the way down into round-off, so no cut
    is right there. Then the frame folded nearest :data:`GENERIC_FOLD_DEG` is counted.

    A disc of degree-4 vertices is counted first by its fold rates
    (:func:`~fabgen.kinematics.dof_degree4.degree4_dof`, linear in the panels); where that
    count does not apply or has no clear gap, by the rigid-panel Jacobian.

    Args:
        states: ``(k, n, 3)`` float, mm: the designed state, then the motion's frames.
        faces: ``(f, 4)`` int.
        glue: ``(g, 2)`` int vertex pairs glued together.
        fold_deg: ``(k,)`` float, deg: each state's crease fold angle.
        noise: the Jacobian's round-off factor (:func:`dof_noise`).
        topo: the topology of ``faces``, if known.

    Returns:
        The count and the fold angle (deg) of the state it was taken at; the count is
        ``determined`` only where some state's spectrum has a gap.
    """
    mesh = glued_mesh(states[0], faces, glue)
    same = topo is not None and len(mesh[0]) == len(states[0]) and np.array_equal(mesh[1], faces)
    fast = degree4_dof(mesh[0], mesh[1], ZERO_SV * max(noise, 1.0), topo if same else None)
    if fast is not None and fast.determined:
        return fast, float(fold_deg[0])
    first = numerical_dof(*mesh, noise=noise)
    if first.determined or len(states) < 2:
        return first, float(fold_deg[0])
    k = 1 + int(np.argmin(np.abs(fold_deg[1:] - GENERIC_FOLD_DEG)))
    again = numerical_dof(*glued_mesh(states[k], faces, glue), noise=noise)
    return (again, float(fold_deg[k])) if again.determined else (first, float(fold_deg[0]))


def tolerances(scale: float) -> dict[str, float]:
    """Each figure's limit at a :func:`tolerance_scale` (``_mm`` ones before the size)."""
    return {key: tol * scale for key, tol in TOLERANCES.items()}


def read_fold_text(text: str) -> dict[str, Any]:
    """``json.loads`` of a FOLD text, with the cyclic garbage collector paused meanwhile.

    The millions of new lists of a large FOLD file are no cycles, but each collection the
    collector starts while they are made scans all of them: about half the time of the read.
    """
    with gc_paused():
        return _loads(text)


def _loads(text: str) -> Any:
    """``json.loads`` by pydantic's Rust parser (the same values, twice as fast)."""
    try:
        return from_json(text)
    except ValueError:
        return json.loads(text)  # raises json's own error, with its position


#: Arrays of a FOLD document :func:`read_fold_arrays` gives as numpy: key, dtype.
_ARRAYS = {
    "vertices_coords": float,
    "edges_foldAngle": float,
    "edges_vertices": np.int64,
    "faces_vertices": np.int64,
}

_FRAMES = b',\n"file_frames":[\n'  # where fabgen's FOLD text starts its frames, one a line
_END = b"\n]}\n"


def read_fold_arrays(text: str | bytes) -> dict[str, Any]:
    """A FOLD text parsed as :func:`read_fold_text` does, the large arrays as numpy.

    ``vertices_coords``, ``edges_foldAngle``, ``edges_vertices`` and ``faces_vertices`` (of
    the top level and of every frame) are ``float`` or ``int64`` arrays; everything else is
    as ``json`` gives it. A text laid out as fabgen writes it (one frame a line) is parsed a
    frame at a time, so only one frame is ever held as Python lists.

    Args:
        text: the FOLD text, or its UTF-8 bytes (as :func:`~fabgen.export.fold.fold_file_text`
            gives them: parsed as they are, with no copy).
    """
    if isinstance(text, str):
        text = text.encode("utf-8")
    with gc_paused():
        start = text.find(_FRAMES)
        if start < 0 or not text.endswith(_END):
            doc = _loads(text)
            if "file_frames" in doc:
                doc["file_frames"] = [_as_arrays(f) for f in doc["file_frames"]]
            return _as_arrays(doc)
        doc = _object_arrays(text[:start] + b"}")
        frames, at, end = [], start + len(_FRAMES), len(text) - len(_END)
        while at < end:
            stop = _line_end(text, at, end)
            frames.append(_object_arrays(text[at:stop]))
            at = stop + 2
        doc["file_frames"] = frames
        return doc


def _line_end(text: bytes, at: int, end: int) -> int:
    """Where the next ``",\n"`` from ``at`` starts (``end`` if none): found by its newline
    (a one-character search runs ten times faster, and a frame line holds no other)."""
    while True:
        stop = text.find(b"\n", at, end)
        if stop < 0:
            return end
        if text[stop - 1] == _COMMA:
            return stop - 1
        at = stop + 1


_COMMA = ord(",")


def _object_arrays(text: bytes) -> dict[str, Any]:
    """One JSON object with the arrays of :data:`_ARRAYS` as numpy.

    Each such array (one level of numbers, or rows of them) is cut out of the text and
    parsed as one flat list of numbers (no list per row: a third faster), the rest of the
    object with a ``0`` in its place; an array that is not so (or rows of unequal length)
    is parsed with the object as :func:`_as_arrays` does, and so is the whole object where
    such a key was in a nested object.
    """
    arrays, parts, at = {}, [], 0
    # every array value starts '":[' (numbers hold no quote): one pass finds the keys,
    # skipping each array taken
    i = text.find(b'":[')
    while i >= 0:
        key = text[text.rfind(b'"', 0, i) + 1 : i].decode("utf-8", "replace")
        value = _flat_numbers(text, i + 3, _ARRAYS[key]) if key in _ARRAYS else None
        if value is not None:
            if key in arrays:  # twice: one of them in a nested object
                return _as_arrays(_loads(text))
            arrays[key], stop = value
            parts += [text[at : i + 2], b"0"]
            at = stop
        i = text.find(b'":[', max(at, i + 3))
    doc = _loads(b"".join([*parts, text[at:]]))
    if any(doc.get(key, None) != 0 for key in arrays):  # one was in a nested object
        return _as_arrays(_loads(text))
    doc.update(arrays)
    return _as_arrays(doc)


def _flat_numbers(text: bytes, i: int, dtype) -> tuple[np.ndarray, int] | None:
    """The array whose first element starts at ``text[i]``, and where it ends; None where
    it is not numbers or rows of numbers all of one length, written without spaces.

    One level of numbers is parsed as it stands. Of rows, what is left of the array's bytes
    once the characters of numbers are deleted (one C pass) must be exactly the commas and
    brackets of ``rows`` rows of ``width`` numbers. Floats are then read by simdjson
    straight into an array (:func:`_doubles`); else, or where it refuses them, the numbers,
    with the brackets between rows turned to spaces (a table look-up, faster than a
    replace), are parsed as one flat JSON list (no list per row), which checks each of them.
    """
    nested = text.startswith(b"[", i)
    # numbers hold no quote: the array ends at the last bracket before the next key
    quote = text.find(b'"', i)
    stop = text.rfind(b"]]" if nested else b"]", i, len(text) if quote < 0 else quote)
    if stop < 0 or stop == i + nested:
        return None
    if not nested:  # a bracket, brace or other value inside makes its parse or fromiter fail
        view = memoryview(text)[i - 1 : stop + 1]
        # no row inside: simdjson would flatten it
        doubles = _doubles(view) if dtype is float and text.find(b"[", i, stop) < 0 else None
        if doubles is not None:
            return doubles, stop + 1
        try:
            numbers = _numbers(view, dtype)
            return np.fromiter(numbers, dtype, len(numbers)), stop + 1
        except (TypeError, ValueError):
            return None
    body = text[i + 1 : stop]  # any other byte stays in the skeleton, which then differs
    skeleton = body.translate(None, _NUMBER_CHARS)
    row_end = skeleton.find(b"]")
    width = (row_end if row_end >= 0 else len(skeleton)) + 1
    unit = b"," * (width - 1)
    rows = (len(skeleton) + 3) // (width + 2)  # each row's commas, and "],[" between rows
    if skeleton != (unit + b"],[") * (rows - 1) + unit:
        return None
    doubles = _doubles(memoryview(text)[i - 1 : stop + 2]) if dtype is float else None
    if doubles is not None and len(doubles) == rows * width:
        return doubles.reshape(rows, width), stop + 2
    try:  # the plain parse says what is wrong with a number
        numbers = _numbers(b"[" + body.translate(_SPACED) + b"]", dtype)
    except ValueError:
        return None
    if len(numbers) != rows * width:
        return None
    return np.fromiter(numbers, dtype, len(numbers)).reshape(rows, width), stop + 2


def _doubles(text: memoryview) -> np.ndarray | None:
    """The numbers of the JSON array ``text`` (its rows' one after the other) as floats,
    by simdjson: no Python float is made (a fifth of the time of a list and ``fromiter``).

    It reads a number as ``json`` does, to the nearest float (tested on random bits and on
    decimals of up to 40 digits), and refuses what is no JSON array of numbers; None for
    that, NaN, numbers beyond the floats' range and integers beyond 64 bits (the caller's
    other parses read them). Rows are flattened whatever their lengths: the caller has
    checked them.
    """
    try:  # a parser of its own: one may not parse again while its document is held
        parsed = simdjson.Parser().parse(text)
        return np.frombuffer(parsed.as_buffer(of_type="d"), dtype=float)
    except (TypeError, ValueError, RuntimeError):
        return None


def _numbers(text: bytes | memoryview, dtype) -> list:
    """The JSON list ``text`` as ``json.loads`` reads it, for an array of ``dtype``.

    Floats by orjson (a third faster than pydantic's parser, and it reads a slice of the
    text where it lies): it reads every number as ``json`` does but an integer beyond 64 bits,
    which it makes the nearest float, the value ``json``'s int becomes in a float array; it
    refuses NaN and numbers beyond the floats' range (``ValueError``: the caller's plain
    parse then reads them). Whole numbers by pydantic's, which keeps such an integer exact.
    """
    return orjson.loads(text) if dtype is float else from_json(bytes(text))


#: What a JSON number is written with: the rest of an array of them is commas and brackets.
_NUMBER_CHARS = b"0123456789.eE+-"
_SPACED = bytes.maketrans(b"[]", b"  ")


def _as_arrays(obj: dict[str, Any]) -> dict[str, Any]:
    for key, dtype in _ARRAYS.items():
        if key in obj:
            obj[key] = _array(obj[key], dtype)
    return obj


def _array(value: Any, dtype) -> np.ndarray:
    """``np.asarray(value, dtype)``; a list of equal rows flattened by ``fromiter`` (faster)."""
    if isinstance(value, list) and value and isinstance(value[0], list):
        width = len(value[0])
        if set(map(len, value)) == {width}:
            flat = np.fromiter(chain.from_iterable(value), dtype, len(value) * width)
            return flat.reshape(len(value), width)
    return np.asarray(value, dtype=dtype)


def _max(a: np.ndarray) -> float:
    """``max |a|`` (0 if empty) as the larger of ``max`` and ``-min``, exactly: no array of
    ``|a|`` is made (fresh pages cost a fault each here); ``+ 0.0`` makes a -0.0 one 0.0."""
    return float(np.maximum(a.max(), -a.min())) + 0.0 if a.size else 0.0


def fold_figures(doc: dict[str, Any], fold_angle_deg: float) -> dict[str, Any]:
    """Checks of a FOLD document written by fabgen.

    Args:
        doc: the document, as read back with ``json``.
        fold_angle_deg: the configured crease fold angle of the designed state.

    Returns:
        ``panels``, ``vertices``, ``dof``, ``motion_range_deg``, the ``max_*`` figures of
        :data:`TOLERANCES` (except the closure error, which is the kinematics' own), and
        ``tolerances``: each figure's limit for this model, in its own unit (mm scaled).
    """
    v2 = np.asarray(doc["vertices_coords"], dtype=float)
    faces = np.asarray(doc["faces_vertices"], dtype=int)
    topo = topology(faces, len(v2))
    if not np.array_equal(topo.edges, np.asarray(doc["edges_vertices"])):
        raise ValueError("edges_vertices do not match the faces")
    frames = doc["file_frames"]
    states = np.array([f["vertices_coords"] for f in frames], dtype=float)
    written = np.array([f["edges_foldAngle"] for f in frames], dtype=float)
    np.radians(written, out=written)  # in place: fresh pages cost a fault each here
    defect, isometry, planarity, measured = state_figures(states, v2, faces, topo)
    stars = vertex_stars(v2, topo)
    crease_edges = np.concatenate(
        [_path_edges(topo.edges, np.asarray(c)) for c in doc["fabgen:curve_vertices"]]
    )
    crease_edges = crease_edges[topo.interior_edge[crease_edges]]
    crease_deg = np.degrees(np.abs(measured[:, crease_edges]))
    designed_off = np.abs(crease_deg[0] - fold_angle_deg)
    spread = crease_deg[1:].max(axis=1) - crease_deg[1:].min(axis=1)
    glue = np.asarray(doc.get("fabgen:glue", []), dtype=int).reshape(-1, 2)
    motion_deg = [f["fabgen:fold_angle"] for f in frames[1:]]
    sheets = np.asarray(doc.get("fabgen:face_sheet", np.zeros(len(faces))), dtype=int)
    glued = {}
    if len(glue):
        gap = np.linalg.norm(states[:, glue[:, 0]] - states[:, glue[:, 1]], axis=-1)
        glued["max_glue_gap_mm"] = float(gap.max())
    far, thin = model_proportions(v2, states, faces)  # once for both (a pass over states)
    scale = proportions_scale(far, thin)
    dof, dof_deg = dof_at_a_clear_state(
        states, faces, glue, crease_deg.mean(axis=1), _noise(far, thin), topo
    )
    size = float(np.ptp(states[0], axis=0).max())
    limits = {k: float(t * size if k.endswith("_mm") else t) for k, t in tolerances(scale).items()}
    return {
        "tolerances": limits,
        "panels": int(len(faces)),
        "vertices": int(len(v2)),
        "sheets": int(sheets.max()) + 1,
        **glued,
        "dof": dof.dof if dof.determined else None,
        "dof_fold_angle_deg": dof_deg,
        "dof_smallest_singular_value": dof.smallest_kept,
        "fold_angle_deg": float(crease_deg[0].mean()),
        "motion_range_deg": [float(min(motion_deg)), float(max(motion_deg))],
        "max_kawasaki_error_deg": float(np.degrees(_max(kawasaki_errors(stars.sectors)))),
        "max_angle_defect_deg": float(np.degrees(defect)),
        "max_isometry_error": isometry,
        "max_planarity_error_mm": planarity,
        "max_degree4_error": _max(degree4_residuals(measured, stars.edges, stars.sectors)),
        "max_crease_angle_error_deg": float(max(_max(designed_off), _max(spread))),
        # written's last use: the difference in its place
        "max_fold_angle_mismatch_deg": float(
            np.degrees(_max(np.subtract(measured, written, out=written)))
        ),
    }


def _path_edges(edges: np.ndarray, path: np.ndarray) -> np.ndarray:
    """Edge ids along a vertex path.

    Args:
        edges: ``(e, 2) int``, ``edges[:, 0] < edges[:, 1]``, sorted (as :func:`topology`).
        path: ``(k,) int`` vertex ids.

    Returns:
        ``(k - 1,) int``.

    Raises:
        ValueError: two consecutive vertices of the path are not an edge.
    """
    n = int(max(edges.max(initial=0), path.max(initial=0))) + 1
    keys = edges[:, 0].astype(np.int64) * n + edges[:, 1]
    a, b = path[:-1], path[1:]
    wanted = np.minimum(a, b).astype(np.int64) * n + np.maximum(a, b)
    ids = np.minimum(np.searchsorted(keys, wanted), max(len(keys) - 1, 0))
    if len(wanted) and (not len(keys) or np.any(keys[ids] != wanted)):
        raise ValueError("a crease path of fabgen:curve_vertices runs along no edge")
    return ids


def tolerance_warnings(figures: dict[str, Any], size_mm: float) -> list[str]:
    """Warnings for every figure above its tolerance.

    The limits are ``figures["tolerances"]`` (as :func:`fold_figures` gives them, mm limits
    already scaled); without them, :data:`TOLERANCES` with ``_mm`` figures times ``size_mm``.
    """
    given = figures.get("tolerances") or {}
    out = []
    for key, tol in TOLERANCES.items():
        limit = given.get(key, tol * size_mm if key.endswith("_mm") else tol)
        if key in figures and not figures[key] <= limit:
            out.append(f"{key} = {figures[key]:.3g} exceeds its tolerance {limit:.3g}")
    if "dof" in figures and figures["dof"] is None:
        out.append(
            "the numerical DOF cannot be told from round-off: the rigid-panel Jacobian's "
            "singular values have no gap at the designed state nor at the motion frame folded "
            f"nearest {GENERIC_FOLD_DEG:g} deg (a long, thin sheet nearly flat); more "
            "motion.steps put a frame nearer it"
        )
    elif figures.get("dof", 1) != 1:
        out.append(f"the numerical DOF is {figures['dof']}, not 1")
    return out
