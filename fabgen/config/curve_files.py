"""Reading one curve from a CAD file: DXF, SVG, STEP or IGES (``curve: {type: file}``).

Every reader returns the file's curves as polylines in mm, fine enough that no point of the
true curve is farther than :data:`TOLERANCE_MM` from them (straight pieces exactly: their
vertices); the design resamples the chosen one by arc length (``curve.samples``). The CAD
kernel (build123d, OCP) is imported only to read a STEP or IGES file, so that loading any
other config does not load it.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from fabgen.config.bounded import Wording, check_bounded
from fabgen.config.errors import ConfigError, ConfigIssue, short_repr
from fabgen.config.models import FILE_UNITS

__all__ = [
    "CURVE_FILE_TYPES",
    "MAX_CURVE_FILE_BYTES",
    "MAX_CURVE_POINTS",
    "TOLERANCE_MM",
    "CurveInFile",
    "curves_in_file",
    "read_curve_file",
]

#: Largest distance (mm) of the true curve from the polyline read (a spline's chords).
TOLERANCE_MM = 1e-3
MAX_CURVE_FILE_BYTES = 100 * 1024 * 1024
MAX_CURVE_POINTS = 200_000
#: Extensions read, by lower-case suffix.
CURVE_FILE_TYPES = {
    ".dxf": "dxf", ".svg": "svg", ".step": "step", ".stp": "step", ".iges": "iges", ".igs": "iges"
}  # fmt: skip
#: DXF entity types read as curves (closed ones are refused when chosen).
_DXF_TYPES = "LWPOLYLINE POLYLINE SPLINE LINE ARC ELLIPSE CIRCLE"
#: Deepest halving of an SVG segment when flattening it (2**20 chords per segment).
_MAX_DEPTH = 20


@dataclass(frozen=True)
class CurveInFile:
    """One curve a file holds.

    Attributes:
        kind: what it is in the file (``SPLINE``, ``LWPOLYLINE``, ``path``, ``edge``, ``wire``).
        layer: its DXF layer, else None.
        name: its SVG id or STEP name, else None.
        points: ``(k, 3) float, mm``: the curve as a polyline.
        closed: whether it ends where it starts.
    """

    kind: str
    layer: str | None
    name: str | None
    points: np.ndarray
    closed: bool

    @property
    def length(self) -> float:
        """Arc length (mm) of :attr:`points`."""
        return float(np.linalg.norm(np.diff(self.points, axis=0), axis=1).sum())

    def describe(self, index: int) -> str:
        """One line of the file's listing: index, kind, layer or name, length."""
        where = [f"layer {self.layer!r}"] if self.layer is not None else []
        where += [f"name {self.name!r}"] if self.name else []
        closed = ", closed" if self.closed else ""
        return f"{index}: {self.kind} {' '.join(where)} ({self.length:.4g} mm{closed})".replace(
            "  ", " "
        )


class _UnitsError(ValueError):
    """``curve.units`` contradicts the unit the file says."""


def _fail(file: str, key: str, message: str) -> ConfigError:
    return ConfigError([ConfigIssue(file, None, key, message)])


def _is_closed(points: np.ndarray) -> bool:
    size = float(np.ptp(points, axis=0).max()) if len(points) else 0.0
    return len(points) > 2 and float(np.linalg.norm(points[-1] - points[0])) <= 1e-9 * size


def _dxf_curves(path: Path, units: str | None) -> list[CurveInFile]:
    """The curves of a DXF file's model space, in file order, in mm."""
    import ezdxf

    doc = ezdxf.readfile(path)
    scale = _dxf_scale(int(doc.header.get("$INSUNITS", 0)), units)
    distance = TOLERANCE_MM / scale  # in drawing units
    curves = []
    for entity in doc.modelspace().query(_DXF_TYPES):
        kind = entity.dxftype()
        if kind == "POLYLINE" and (entity.is_poly_face_mesh or entity.is_polygon_mesh):
            continue  # a surface, not a curve
        pts = _dxf_points(entity, distance)
        # LWPOLYLINE and SPLINE say ``closed``, POLYLINE ``is_closed``.
        flag = getattr(entity, "closed", False) or getattr(entity, "is_closed", False)
        closed = kind == "CIRCLE" or bool(flag)
        arr = np.asarray([v.xyz for v in pts], dtype=float).reshape(-1, 3) * scale
        closed = closed or _is_closed(arr)
        curves.append(CurveInFile(kind, str(entity.dxf.layer), None, arr, closed))
    return curves


def _dxf_scale(code: int, units: str | None) -> float:
    """mm per drawing unit of a DXF whose ``$INSUNITS`` is ``code``.

    The codes are the DXF reference's, as ezdxf names and converts them (``ezdxf/units.py``
    lines 26-27: ``MM = 4``, ``CM = 5``; ``conversion_factor``, lines 180-198);
    tests/test_curve_files.py writes ``$INSUNITS`` 5 with ezdxf and reads ten times larger.
    """
    from ezdxf import units as dxf_units

    if code == 0:  # unitless: the config says, else mm
        return FILE_UNITS[units or "mm"]
    try:
        scale = float(dxf_units.conversion_factor(code, dxf_units.MM))
    except (TypeError, ValueError, KeyError) as exc:
        raise _UnitsError(
            f"the DXF file's $INSUNITS {code} is no length fabgen converts to mm; set it to a "
            "length unit (4 is mm), or to 0 with curve.units"
        ) from exc
    said = FILE_UNITS.get(units or "", scale)
    if not math.isclose(said, scale, rel_tol=1e-12):
        raise _UnitsError(
            f"the DXF file says its unit is {dxf_units.unit_name(code)} ($INSUNITS {code}), "
            f"not {units}; drop curve.units"
        )
    return scale


def _dxf_points(entity: object, distance: float) -> list:
    """WCS points (``Vec3``) along one DXF curve, every chord within ``distance`` of it."""
    kind = entity.dxftype()
    if kind == "SPLINE":
        # The B-spline itself (NURBS where weighted), flattened by ezdxf's own tool.
        return list(entity.construction_tool().flattening(distance, segments=4))
    if kind == "LINE":
        return [entity.dxf.start, entity.dxf.end]
    if kind in ("ARC", "CIRCLE", "ELLIPSE"):
        # Points on the arc itself, in WCS: ezdxf.path.make_path would give cubic Beziers,
        # which miss a 90 degree arc of radius 10 by 2.7e-3 (tests/test_curve_files.py).
        return list(entity.flattening(distance))
    # A polyline as its lines and arcs (bulges), in WCS: an LWPOLYLINE at its elevation.
    pts: list = []
    for piece in entity.virtual_entities():
        more = _dxf_points(piece, distance)
        if pts and more and pts[-1].isclose(more[-1]):
            more = more[::-1]  # an ARC runs counter-clockwise: a clockwise bulge, backwards
        pts.extend(more[1:] if pts and more and pts[-1].isclose(more[0]) else more)
    return pts


def _flatten_segment(seg: object, scale: float, out: list[complex]) -> None:
    """Append points of one svgpathtools segment (its start excluded) within the tolerance:
    lines by their end, curves by halving until each chord's midpoint is on the curve."""
    from svgpathtools import Line

    if isinstance(seg, Line):
        out.append(seg.end)
        return
    stack = [(0.0, 1.0, 0)]
    while stack:
        t0, t1, depth = stack.pop()
        mid = 0.5 * (t0 + t1)
        a, b, m = seg.point(t0), seg.point(t1), seg.point(mid)
        # The curve's distance from the chord at a quarter and three quarters too: an S-shaped
        # piece can cross its chord at the middle.
        q = [seg.point(t0 + f * (t1 - t0)) for f in (0.25, 0.75)]
        sag = max(abs(p - (a + (b - a) * f)) for p, f in ((m, 0.5), (q[0], 0.25), (q[1], 0.75)))
        if depth < 2 or (sag * scale > TOLERANCE_MM and depth < _MAX_DEPTH):
            stack.append((mid, t1, depth + 1))
            stack.append((t0, mid, depth + 1))
        else:
            out.append(b)


def _svg_curves(path: Path, units: str | None) -> list[CurveInFile]:
    """The paths of an SVG file in document order, in user units as ``units`` (mm) scaled:
    svgpathtools applies every ``transform`` attribute of the path and its groups, and no
    ``viewBox`` (svgpathtools 1.8 ``document.py``: ``Document.paths``, lines 291-300, calls
    ``flattened_paths``, lines 85-163, which composes only ``transform`` attributes), so
    coordinates stay in user units; tests/test_curve_files.py reads a translated group."""
    from svgpathtools import Document

    scale = FILE_UNITS[units or "mm"]
    doc = Document(str(path))
    order = {id(e): i for i, e in enumerate(doc.tree.getroot().iter())}
    curves = []
    for svg_path in sorted(doc.paths(), key=lambda p: order.get(id(p.element), 0)):
        element = svg_path.element
        tag = str(element.tag).rsplit("}", 1)[-1]
        for sub in svg_path.continuous_subpaths() if len(svg_path) else []:
            pts: list[complex] = [sub[0].start]
            for seg in sub:
                _flatten_segment(seg, scale, pts)
            xy = np.array([[p.real, p.imag, 0.0] for p in pts], dtype=float) * scale
            curves.append(CurveInFile(tag, None, element.get("id"), xy, _is_closed(xy)))
    return curves


def _cad_curves(path: Path, kind: str) -> list[CurveInFile]:
    """The edges and wires of a STEP or IGES file, in mm (OCP converts on reading)."""
    from build123d import Compound, Wire, import_step

    if kind == "step":
        shape = import_step(path)
    else:
        from OCP.IFSelect import IFSelect_RetDone
        from OCP.IGESControl import IGESControl_Reader

        reader = IGESControl_Reader()
        if reader.ReadFile(str(path)) != IFSelect_RetDone:
            raise ValueError("not an IGES file OCP can read")
        reader.TransferRoots()
        shape = Compound(reader.OneShape())
    curves: list[CurveInFile] = []
    for name, leaf in _leaves(shape, split=kind == "iges"):
        edges = leaf.edges()
        if not edges:
            continue
        # Each connected chain of edges is one curve (a wire), each lone edge too.
        for wire in Wire.combine(edges):
            what = "edge" if len(wire.edges()) == 1 else "wire"
            pts = _wire_points(wire)
            closed = bool(wire.is_closed) or _is_closed(pts)
            curves.append(CurveInFile(what, None, name or None, pts, closed))
    return curves


def _leaves(shape: object, split: bool) -> list[tuple[str, object]]:
    """The parts of an imported shape with their names: the leaves of a STEP assembly (each
    a curve's edges), or for an IGES file's one compound (``split``) its loose edges together
    and then each of its wires (OCP returns a lone wire's edges loose: connected ones
    are chained into one curve by the caller)."""
    children = list(getattr(shape, "children", ()) or ())
    if children:
        return [leaf for child in children for leaf in _leaves(child, split)]
    label = str(getattr(shape, "label", "") or "")
    if split and type(shape).__name__ == "Compound":
        from build123d import Compound

        subs = list(shape)
        wires = [(label, sub) for sub in subs if type(sub).__name__ == "Wire"]
        loose = [sub for sub in subs if type(sub).__name__ != "Wire"]
        return ([(label, Compound(loose))] if loose else []) + wires
    return [(label, shape)]


def _wire_points(wire: object) -> np.ndarray:
    """``(k, 3)`` points along a wire, each chord within :data:`TOLERANCE_MM` of it."""
    from OCP.BRepAdaptor import BRepAdaptor_CompCurve
    from OCP.GCPnts import GCPnts_QuasiUniformDeflection

    curve = BRepAdaptor_CompCurve(wire.wrapped)
    sampler = GCPnts_QuasiUniformDeflection(curve, TOLERANCE_MM)
    if not sampler.IsDone():
        raise ValueError("OCP could not sample a wire")
    pts = [sampler.Value(i) for i in range(1, sampler.NbPoints() + 1)]
    return np.array([[p.X(), p.Y(), p.Z()] for p in pts], dtype=float).reshape(-1, 3)


def curves_in_file(path: Path, units: str | None = None) -> list[CurveInFile]:
    """Every curve a CAD file holds, in file order, in mm.

    Raises:
        ValueError: the file cannot be read as its extension says (message for the user).
        KeyError: its extension is none of :data:`CURVE_FILE_TYPES`.
    """
    kind = CURVE_FILE_TYPES[path.suffix.lower()]
    readers: dict[str, Callable[[], list[CurveInFile]]] = {
        "dxf": lambda: _dxf_curves(path, units),
        "svg": lambda: _svg_curves(path, units),
        "step": lambda: _cad_curves(path, "step"),
        "iges": lambda: _cad_curves(path, "iges"),
    }
    return readers[kind]()


def _listing(curves: list[CurveInFile]) -> str:
    return "; ".join(c.describe(i) for i, c in enumerate(curves))


def _select(curves: list[CurveInFile], select: str | int | None, label: str, file: str) -> int:
    """Index of the curve ``select`` names (see :class:`~fabgen.config.models.FileCurve`)."""
    held = f"{label} holds {len(curves)} curves: {_listing(curves)}"
    if select is None:
        if len(curves) == 1:
            return 0
        raise _fail(file, "curve.path", f"{held}; say which with curve.select (index or name)")
    if isinstance(select, int):
        if select < len(curves):
            return select
        raise _fail(file, "curve.select", f"index {select} is past the end: {held}")
    found = [i for i, c in enumerate(curves) if select in (c.layer, c.name)]
    if len(found) == 1:
        return found[0]
    if not found:
        raise _fail(file, "curve.select", f"no curve on layer or named {select!r}: {held}")
    raise _fail(
        file,
        "curve.select",
        f"{len(found)} curves are on layer or named {select!r}: {held}; give an index",
    )


def read_curve_file(
    path: Path, *, select: str | int | None, units: str | None, label: str, file: str
) -> np.ndarray:
    """The chosen curve of a CAD file as a polyline in mm.

    Args:
        path: the file (DXF, SVG, STEP or IGES, by its extension).
        select: :attr:`~fabgen.config.models.FileCurve.select`.
        units: :attr:`~fabgen.config.models.FileCurve.units`.
        label: the file as the config names it, for messages.
        file: the config file, where every issue is reported (line None: the loader puts
            the line of the key).

    Returns:
        ``(k, 3) float, mm``, ``k >= 2`` distinct points, open.

    Raises:
        ConfigError: unreadable file, no curve, no such curve, a closed or degenerate one.
    """
    if path.suffix.lower() not in CURVE_FILE_TYPES:
        raise _fail(
            file,
            "curve.path",
            f"{label}: cannot tell the format from its extension; one of "
            f"{', '.join(sorted(CURVE_FILE_TYPES))} is read",
        )
    kind = CURVE_FILE_TYPES[path.suffix.lower()]
    if units is not None and kind in ("step", "iges"):
        raise _fail(file, "curve.units", f"a {kind.upper()} file says its own unit; drop it")
    # Only checked here: the libraries read the file by its name (OCP takes nothing else).
    words = Wording(label, f"at most {MAX_CURVE_FILE_BYTES // 2**20} MB")
    check_bounded(path, MAX_CURVE_FILE_BYTES, words, file=file, key="curve.path")
    try:
        curves = curves_in_file(path, units)
    except _UnitsError as exc:  # on curve.units where the config says one
        raise _fail(file, "curve.path" if units is None else "curve.units", str(exc)) from exc
    except Exception as exc:  # noqa: BLE001 - each library raises its own errors on bad files
        raise _fail(
            file, "curve.path", f"cannot read {label} as {kind.upper()}: {short_repr(str(exc))}"
        ) from exc
    if not curves:
        raise _fail(file, "curve.path", f"{label} holds no curve fabgen reads ({_what(kind)})")
    index = _select(curves, select, label, file)
    return _checked(curves[index], index, label, file)


def _what(kind: str) -> str:
    return {
        "dxf": f"model-space {', '.join(_DXF_TYPES.split())}",
        "svg": "path, line, polyline, polygon, rect, circle or ellipse elements",
    }.get(kind, "edges or wires")


def _checked(curve: CurveInFile, index: int, label: str, file: str) -> np.ndarray:
    pts = curve.points
    where = f"curve {curve.describe(index)} of {label}"
    if curve.closed:
        raise _fail(
            file,
            "curve.path",
            f"{where} is closed; fabgen builds on open curves: cut it open in the drawing",
        )
    if len(pts) > MAX_CURVE_POINTS:
        raise _fail(file, "curve.path", f"{where} has more than {MAX_CURVE_POINTS} points")
    if len(pts) < 2 or not np.isfinite(pts).all() or curve.length <= 0.0:
        raise _fail(file, "curve.path", f"{where} has fewer than 2 distinct points")
    return pts
