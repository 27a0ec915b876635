"""The data of ``report.html``'s 3D view: built from the FOLD document, packed, read back.

The viewer (``viewer.js``) reads one JSON object, ``#fabgen-data``. Its large arrays (the
vertices of every state, the carried curve, the faces, sheets and creases, the thick panels,
the colliding pairs) go in as packed blocks ``{"data", "packed", "scale", "shape"}``:
``data`` is the base64 of the array's elements, little-endian ``packed`` ("i4": int32,
"f8": float64), and each value is an element divided by ``scale``. Coordinates, rounded to
1e-4 mm as Python's ``round`` does, are int32 counts of 1e-4 mm (scale 10000): ``k / 10000``
is correctly rounded in JavaScript as in numpy, so the viewer gets the same doubles as from
the decimal text, at 5.3 characters a number instead of about 9 and with no float to format
(float64 where a count would not fit an int32: coordinates beyond 214 m).
"""

from __future__ import annotations

import base64
import json
import math
import re
from collections.abc import Callable, Iterator
from itertools import chain
from typing import Any

import numpy as np

from fabgen.export.camera import view_rotation
from fabgen.export.carried_curve import carry_curve
from fabgen.fabrication.threads import run_parts, sweep_threads
from fabgen.palette import (
    BACK_MIX,
    BACK_SHARE,
    BACKGROUND,
    COLLISION_COLOR,
    CURVE_COLOR,
    PALETTE_RGB8,
)

__all__ = ["Packed", "data_json_pieces", "read_page_data", "viewer_arrays", "viewer_data"]

MM_DECIMALS = 4  # coordinates in the page: 1e-4 mm
_TILT_DEG = 35.0  # initial view: a three-quarter view from above
_CHUNK = 3 << 16  # elements packed at a time (a multiple of 3: whole base64 groups)
_INT32_MAX = 2**31 - 1
#: Coordinates of all states from which the states' block is packed in a thread of its own
#: (below, a thread's start costs about what it saves; 1,000 panels have some 160,000).
_PACK_AHEAD_VALUES = 1 << 19


class Packed:
    """An array the page holds as a packed block: ints, or coordinates (mm) to round.

    Args:
        values: the array; its shape is the block's.
        mm: coordinates, rounded to 1e-4 mm; else integers.
    """

    def __init__(self, values: Any, mm: bool) -> None:
        self.values = np.asarray(values, dtype=float if mm else np.int64)
        self.mm = mm
        self._text: list[str] | None = None  # the pieces, once packed ahead

    def pack(self) -> Packed:
        """The block packed now (its pieces kept for :meth:`pieces`); returns itself."""
        self._text = list(self._packed())
        return self

    def try_pack(self) -> None:
        """:meth:`pack`, where it can: a block it refuses (a value JSON or int32 cannot
        hold) is left to refuse when written, as a block not packed ahead does."""
        try:
            self.pack()
        except ValueError:
            pass

    def tolist(self) -> list:
        """The values as the decoded page gives them (coordinates rounded)."""
        if self.mm:
            return _rounded(self.values, MM_DECIMALS).tolist()
        return self.values.tolist()

    def pieces(self) -> Iterator[str]:
        """The block's JSON text (sorted keys, no spaces), its data in pieces."""
        yield from self._packed() if self._text is None else self._text

    def _packed(self) -> Iterator[str]:
        v = self.values.ravel()
        if self.mm:
            big = max(float(v.max()), -float(v.min())) if v.size else 0.0
            if not math.isfinite(big):
                raise ValueError(f"Out of range float values are not JSON compliant: {big!r}")
            packed, scale = ("i4", 10**MM_DECIMALS) if big * 1e4 < _INT32_MAX - 1 else ("f8", 1)
        else:
            if v.size and max(int(v.max()), -int(v.min())) > _INT32_MAX:
                raise ValueError("an integer of the page's data does not fit int32")
            packed, scale = "i4", 1
        yield '{"data":"'
        for at in range(0, len(v), _CHUNK):
            part = v[at : at + _CHUNK]
            if self.mm and packed == "i4":
                part = _counts(part, MM_DECIMALS, "<i4")
            elif self.mm:
                part = _rounded(part, MM_DECIMALS)
            # the array's own buffer, cast once: no copy by tobytes
            part = np.ascontiguousarray(part, dtype="<" + packed)
            yield base64.b64encode(part).decode("ascii")
        shape = json.dumps(list(self.values.shape), separators=(",", ":"))
        yield f'","packed":"{packed}","scale":{scale},"shape":{shape}}}'


def viewer_data(
    doc: dict[str, Any],
    report: dict[str, Any],
    curve: np.ndarray | list[list[float]] | None = None,
    panels: np.ndarray | None = None,
) -> dict[str, Any]:
    """The data the viewer reads, as plain lists: what :func:`read_page_data` gives back.

    See :func:`viewer_arrays`; every packed block is here its (nested) list of values.
    """
    return _unpacked(viewer_arrays(doc, report, curve, panels))


def viewer_arrays(
    doc: dict[str, Any],
    report: dict[str, Any],
    curve: np.ndarray | list[list[float]] | None = None,
    panels: np.ndarray | None = None,
    pack_ahead: bool = False,
) -> dict[str, Any]:
    """The viewer's data: states sorted by fold angle, faces, sheets, curve, view, sweep.

    The designed state (``file_frames[0]``) is merged into the motion states by its fold
    angle. ``states`` ``(s, 3n)`` and ``curve`` ``(s, 3k)`` are flat per state, mm. The
    curve, given in the designed state's coordinates, is carried along by the panel it lies
    on (each point moves rigidly with the nearest panel around its nearest vertex), so it
    coincides with the input curve in the designed state. ``creases`` ``(e, 3)`` are the
    mountain (-1) and valley (+1) edges ``[a, b, sign]``; ``panels`` (the thick panels as
    made, ``(f, 8, 3)`` mm in crease-pattern coordinates) go in flat with the crease pattern
    (``cp``, ``(2n,)``), which the viewer moves them with: each panel by the rigid motion of
    its face. ``palette`` holds the colours the viewer draws with (:mod:`fabgen.palette`,
    8-bit sRGB). The large arrays are :class:`Packed`; with ``pack_ahead`` (for a page to
    be written) the states' block is packed here, beside the carrying of the curve in the
    sweep's threads where there are many states (the same text: each on its own).
    """
    frames = doc["file_frames"]
    faces = np.asarray(doc["faces_vertices"], dtype=np.int64)
    designed_deg = float(frames[0]["fabgen:fold_angle"])
    by_angle: dict[float, int] = {}
    for k, frame in enumerate(frames):  # at the designed angle, the designed state (first)
        by_angle.setdefault(float(frame["fabgen:fold_angle"]), k)
    kept = [by_angle[a] for a in sorted(by_angle)]
    states = np.array([frames[k]["vertices_coords"] for k in kept], dtype=float)
    n_faces = len(faces)
    sheet = np.asarray(doc.get("fabgen:face_sheet", np.zeros(n_faces)), dtype=np.int64)
    block = Packed(states.reshape(len(states), -1), mm=True)

    def carried_curve() -> np.ndarray | None:
        if curve is None or len(curve) < 2:
            return None
        points = np.asarray(curve, dtype=float).reshape(-1, 3)
        return carry_curve(states[kept.index(0)], faces, states, points, doc["vertices_coords"])

    def view() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        return _initial_view(states, faces, kept.index(0), carried)

    if pack_ahead and sweep_threads() > 1 and states.size >= _PACK_AHEAD_VALUES:
        # numpy's rounding and the curve's fits run without the interpreter lock: the
        # states packed while the curve is carried, the curve while the view is framed
        carried, _ = run_parts(_call, [carried_curve, block.try_pack])
        path = None if carried is None else Packed(carried.reshape(len(states), -1), mm=True)
        rotation, centers, half = run_parts(_call, [view] + ([path.try_pack] if path else []))[0]
    else:
        carried = carried_curve()
        path = None if carried is None else Packed(carried.reshape(len(states), -1), mm=True)
        rotation, centers, half = view()
    return {
        "name": str(doc.get("file_title", report.get("name", ""))),
        "angles": [_r(float(frames[k]["fabgen:fold_angle"]), 6) for k in kept],
        "designedIndex": kept.index(0),
        "designedAngle": _r(designed_deg, 6),
        "vertexCount": int(states.shape[1]),
        "faces": Packed(faces, mm=False),
        "sheet": Packed(sheet, mm=False),
        "sheetCount": int(sheet.max()) + 1 if sheet.size else 1,
        "states": block,
        "curve": path,
        "view": {
            "rotation": [[_r(x, 6) for x in row] for row in rotation],
            "centers": _rounded(centers, MM_DECIMALS).tolist(),
            "half": [_r(x, MM_DECIMALS) for x in half],
        },
        "interference": _interference(report.get("interference")),
        "creases": Packed(_creases(doc), mm=False),
        "panels": None if panels is None else _panels(doc, panels),
        "palette": _palette(),
    }


def _call(job: Callable[[], Any], stop: Any) -> Any:
    """``job()``: one part of :func:`~fabgen.fabrication.threads.run_parts` (all short)."""
    return job()


def data_json_pieces(data: Any) -> Iterator[str]:
    """Compact JSON of the viewer's data with sorted keys, safe inside ``<script>``, in pieces.

    Every :class:`Packed` is its block; everything else is as ``json.dumps(...,
    separators=(",", ":"), sort_keys=True, allow_nan=False)`` writes it, with ``<``, ``>``
    and ``&`` escaped (``\\u003c``, ...) so no text closes the script element.
    """
    if isinstance(data, Packed):
        yield from data.pieces()
    elif isinstance(data, dict) and any(_has_packed(v) for v in data.values()):
        yield "{"
        for i, key in enumerate(sorted(data)):
            yield ("," if i else "") + _safe(json.dumps(key)) + ":"
            yield from data_json_pieces(data[key])
        yield "}"
    else:
        text = json.dumps(data, separators=(",", ":"), sort_keys=True, allow_nan=False)
        yield _safe(text)


def read_page_data(page: str) -> dict[str, Any]:
    """The viewer's data of a report page, blocks unpacked: equal to :func:`viewer_data`."""
    m = re.search(r'<script type="application/json" id="fabgen-data">(.*?)</script>', page, re.S)
    if m is None:
        raise ValueError("no #fabgen-data in the page")
    return _unpacked(json.loads(m.group(1)))


def _unpacked(data: Any) -> Any:
    """Packed blocks (objects or JSON) as their lists, everything else as it is."""
    if isinstance(data, Packed):
        return data.tolist()
    if isinstance(data, dict) and set(data) == {"data", "packed", "scale", "shape"}:
        raw = np.frombuffer(base64.b64decode(data["data"]), dtype="<" + data["packed"])
        values = raw.reshape(data["shape"])
        if data["scale"] != 1 or data["packed"] == "f8":
            return (values / data["scale"]).tolist()
        return values.tolist()
    if isinstance(data, dict):
        return {k: _unpacked(v) for k, v in data.items()}
    return data


def _has_packed(value: Any) -> bool:
    return isinstance(value, Packed) or (
        isinstance(value, dict) and any(_has_packed(v) for v in value.values())
    )


def _safe(text: str) -> str:
    return text.replace("<", "\\u003c").replace(">", "\\u003e").replace("&", "\\u0026")


# ---------------------------------------------------------------------------------------------
# parts


def _creases(doc: dict[str, Any]) -> np.ndarray:
    """``[a, b, +1 valley | -1 mountain]`` of every M and V edge, ``(e, 3)``."""
    edges = np.asarray(doc["edges_vertices"], dtype=np.int64).reshape(-1, 2)
    kind = np.asarray(doc["edges_assignment"], dtype=str)
    if len(kind) != len(edges):
        raise ValueError("edges_vertices and edges_assignment differ in length")
    sign = np.where(kind == "V", 1, np.where(kind == "M", -1, 0))
    keep = sign != 0
    return np.column_stack([edges[keep], sign[keep]])


def _panels(doc: dict[str, Any], panels: np.ndarray) -> dict[str, Any]:
    """The thick panels' corners and the crease pattern they are given in (mm, flat)."""
    corners = np.asarray(panels, dtype=float)
    if corners.shape != (len(doc["faces_vertices"]), 8, 3):
        raise ValueError(f"panels must be (faces, 8, 3), not {corners.shape}")
    cp = np.asarray(doc["vertices_coords"], dtype=float)
    return {"corners": Packed(corners.ravel(), mm=True), "cp": Packed(cp.ravel(), mm=True)}


def _interference(sweep: Any) -> dict[str, Any] | None:
    """The report's interference sweep, cleaned for the viewer, or None."""
    if not isinstance(sweep, dict) or not sweep.get("states_deg"):
        return None
    states = [_r(a, 6) for a in sweep["states_deg"]]
    clearance = [
        None if c is None or not math.isfinite(c) else _r(c, 6)
        for c in sweep.get("min_clearance_mm", [])
    ]
    triples = _triples(sweep.get("colliding_pairs", []))
    # the states with a pair, by counting (ascending, as np.unique): a tenth of its time
    with_pairs = np.flatnonzero(np.bincount(triples[:, 0])).tolist()
    colliding = sorted(
        set(with_pairs) | {k for k, c in enumerate(clearance) if c is not None and c <= 0}
    )
    free = sweep.get("collision_free_range_deg")
    return {
        "statesDeg": states,
        "minClearanceMm": clearance,
        "freeRangeDeg": None if not free else [_r(free[0], 6), _r(free[1], 6)],
        "pairs": Packed(triples, mm=False),
        "collidingStates": colliding,
    }


def _triples(pairs: Any) -> np.ndarray:
    """``(p, 3) int64`` of ``[state, face_a, face_b]`` rows, lists read without a copy each."""
    if isinstance(pairs, list) and pairs and set(map(len, pairs)) == {3}:
        flat = np.fromiter(chain.from_iterable(pairs), dtype=np.int64, count=3 * len(pairs))
        return flat.reshape(-1, 3)
    return np.asarray(pairs, dtype=np.int64).reshape(-1, 3)


def _palette() -> dict[str, Any]:
    """The colours the viewer draws with (8-bit sRGB), from :mod:`fabgen.palette`."""
    return {
        "sheets": [list(c) for c in PALETTE_RGB8],
        "backMix": list(BACK_MIX),
        "backShare": BACK_SHARE,
        "curve": list(CURVE_COLOR),
        "collision": list(COLLISION_COLOR),
        "background": list(BACKGROUND),
    }


# ---------------------------------------------------------------------------------------------
# the initial view


def _newell(p: np.ndarray) -> np.ndarray:
    """Unnormalised normals of polygons ``(..., m, 3)`` (Newell's method)."""
    q = np.roll(p, -1, axis=-2)
    return np.cross(p, q).sum(axis=-2)


def _initial_view(
    states: np.ndarray, faces: np.ndarray, ref: int, extra: np.ndarray | None
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Rotation (rows: right, up, towards the viewer), centre of each state, half extents.

    Looks along the smallest principal axis of all states (and ``extra`` points, ``(s, k,
    3)``), turned so the designed state shows its front, the largest axis across, then tilted
    for a view from above. The view follows the middle of each state's bounding box; one
    scale fits them all. Two passes over blocks of states, each block coordinate-major
    ``(b, 3, n)`` (contiguous reductions, 3x3 products by BLAS): a few states' worth of
    memory, never a copy of them all.
    """
    parts = [states] if extra is None else [states, extra]
    quads = np.asarray(faces, dtype=int).reshape(-1, 4)
    normal = _newell(states[ref][quads]).sum(axis=0)  # only its side matters
    shift = states[ref].mean(axis=0)[:, None]  # moments about a point near the middle
    lo, hi = np.full((len(states), 3), np.inf), np.full((len(states), 3), -np.inf)
    count, first, second = 0, np.zeros(3), np.zeros((3, 3))
    for a, t in _blocks(parts):
        lo[a : a + len(t)] = np.minimum(lo[a : a + len(t)], t.min(axis=2))
        hi[a : a + len(t)] = np.maximum(hi[a : a + len(t)], t.max(axis=2))
        t -= shift
        count += t.shape[0] * t.shape[2]
        first += t.sum(axis=(0, 2))
        second += (t @ t.transpose(0, 2, 1)).sum(axis=0)
    scatter = second - np.outer(first, first) / count
    rotation = view_rotation(_moment_points(scatter), normal, _TILT_DEG)
    centers = (lo + hi) / 2
    half = np.full(3, 1e-6)
    for a, t in _blocks(parts):
        cam = rotation @ (t - centers[a : a + len(t), :, None])
        half = np.maximum(half, np.abs(cam).max(axis=(0, 2)))
    return rotation, centers, half


def _moment_points(scatter: np.ndarray) -> np.ndarray:
    """Six points ``(6, 3)`` with the principal axes of points of ``scatter`` ``(3, 3)``.

    Principal axes depend only on the points' second moments about their mean; ``±√λ v``
    for each eigenpair of the scatter matrix have the same (halved) ones, so the camera's
    SVD runs on six points instead of every state's vertices (a million at 10,000 panels).
    """
    w, v = np.linalg.eigh(scatter)
    axes = np.sqrt(np.maximum(w, 0.0))[:, None] * v.T
    return np.concatenate([axes, -axes])


def _blocks(parts: list[np.ndarray]) -> Iterator[tuple[int, np.ndarray]]:
    """``(first state, block)``: states of each ``(s, n, 3)`` part, about 2**16 points
    at a time, as coordinate-major copies ``(b, 3, n)``."""
    for p in parts:
        step = max(1, (1 << 16) // max(1, p.shape[1]))
        for a in range(0, p.shape[0], step):
            yield a, np.ascontiguousarray(p[a : a + step].transpose(0, 2, 1))


# ---------------------------------------------------------------------------------------------
# rounding


def _r(x: float, decimals: int) -> float:
    """Rounded, never ``-0.0``."""
    v = round(float(x), decimals)
    return 0.0 if v == 0 else v


def _near_half(scaled: np.ndarray) -> np.ndarray:
    """Where ``scaled`` (``x * 10**decimals``) is within round-off of a half-way point."""
    with np.errstate(invalid="ignore"):
        off_half = np.abs(np.abs(scaled - np.floor(scaled)) - 0.5)
    return off_half <= 1e-12 * np.maximum(1.0, np.abs(scaled))  # ~4500 ulp


def _rounded(x: np.ndarray, decimals: int) -> np.ndarray:
    """``_r`` of every element of ``x``, vectorised: the same floats as Python's ``round``.

    ``np.round`` scales by ``10**decimals`` before rounding, which can tip a value within
    round-off of a half-way point the other way than Python's exact decimal rounding; those
    few are rounded by Python.
    """
    x = np.asarray(x, dtype=float)
    out = np.round(x, decimals)
    for i in np.flatnonzero(_near_half(x * 10.0**decimals)):  # as np.round scales
        out.flat[i] = round(float(x.flat[i]), decimals)
    return out + 0.0  # -0.0 + 0.0 is 0.0


def _counts(x: np.ndarray, decimals: int, dtype: Any = np.int64) -> np.ndarray:
    """``_rounded(x, decimals) * 10**decimals`` as exact integers (``dtype``, ``int64``
    unless told; one that holds them), ``x`` 1-D.

    Candidates for Python's rounding are those within a bound on the round-off of the
    largest value of ``x`` of a half-way point: a superset of :func:`_rounded`'s, in five
    passes instead of nine.
    """
    scaled = x * 10.0**decimals
    k = np.rint(scaled)  # np.round(x, decimals) is this over 10**decimals
    big = max(float(scaled.max()), -float(scaled.min())) if scaled.size else 0.0
    off = np.subtract(scaled, k, out=scaled)  # in place: fewer passes, the same values
    np.abs(off, out=off)
    for i in np.flatnonzero(off >= 0.5 - 1e-12 * max(1.0, big)):
        k[i] = np.rint(round(float(x[i]), decimals) * 10.0**decimals)
    return k.astype(dtype)
