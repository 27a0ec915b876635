"""DXF files for the laser: one file per laser sheet, one layer per operation.

The drawing of each sheet (:class:`~fabgen.export.sheet_drawing.SheetDrawing`, from
:func:`~fabgen.export.sheet_drawing.sheet_drawings`) is written here as DXF;
:func:`write_laser_files` writes every sheet of a design, each with its SVG preview
(:mod:`fabgen.export.sheet_svg`).

Files follow docs/geometry.md §1.4: R2010 (or R12: :mod:`fabgen.export.laser_style` has the
layers and colours), millimetres (``$INSUNITS`` 4, ``$MEASUREMENT`` 1), closed LWPOLYLINE
(R12: POLYLINE) for every contour, LINE for every score or dash, explicit colours on every
entity, no SPLINE, no segment twice. Output depends only on the inputs.
"""

from __future__ import annotations

import io
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Literal

import numpy as np
from shapely.geometry import Polygon

from fabgen.atomic import write_file
from fabgen.export.float_text import repr_texts
from fabgen.export.laser_style import DEFAULT_STYLE, LaserStyle
from fabgen.export.sheet_drawing import SheetDrawing, Stroke, sheet_drawings
from fabgen.export.sheet_svg import sheet_svg
from fabgen.fabrication.layout import SheetLayout
from fabgen.fabrication.panels import PanelSolids
from fabgen.gc_pause import gc_paused
from fabgen.geometry.mesh import CreasePattern

__all__ = [
    "dxf_document",
    "dxf_text",
    "write_dxf",
    "write_laser_files",
]


@contextmanager
def _fixed_metadata() -> Iterator[None]:
    """Fixed dates and GUIDs in the header, so that equal inputs give equal files."""
    import ezdxf  # here, not at the top: the layout checks (fabgen check) need no ezdxf

    before = ezdxf.options.write_fixed_meta_data_for_testing
    ezdxf.options.write_fixed_meta_data_for_testing = True
    try:
        yield
    finally:
        ezdxf.options.write_fixed_meta_data_for_testing = before


def _new_document(drawing: SheetDrawing):
    """An ezdxf document of one sheet (its DXF version, mm) with its layers, no entities."""
    import ezdxf
    from ezdxf.units import MM

    style, r12 = drawing.style, drawing.style.dxf_version == "R12"
    with _fixed_metadata():  # ezdxf stamps its creation time into the file
        doc = ezdxf.document.Drawing.new("R12") if r12 else ezdxf.new("R2010", units=MM)
    if not r12:  # R12 has no $INSUNITS nor $MEASUREMENT (coordinates are mm all the same)
        doc.header["$INSUNITS"] = MM
        doc.header["$MEASUREMENT"] = 1  # metric
    for layer in drawing.layers:
        s = style[layer]
        doc.layers.add(s.name, color=s.aci, true_color=None if r12 else s.dxf_true_color)
    return doc


def _finish_document(doc, drawing: SheetDrawing) -> None:
    """The view onto the whole sheet and, but for R12, the CLASS entries in a fixed order."""
    w, h = drawing.size
    doc.set_modelspace_vport(height=1.05 * h, center=(w / 2, h / 2))
    if doc.dxfversion != "AC1009":  # R12 has no CLASSES section
        _register_classes(doc)


def dxf_document(drawing: SheetDrawing):
    """The ezdxf document of one sheet (mm), not yet saved.

    R2010: LWPOLYLINE and LINE, ACI and true colour; R12: POLYLINE and LINE, ACI only.
    For R2010 :func:`write_dxf` writes the same bytes without an ezdxf entity per stroke.
    """
    doc, r12 = _new_document(drawing), drawing.style.dxf_version == "R12"
    msp = doc.modelspace()
    for s in drawing.strokes:
        layer = drawing.style[s.layer]
        attrs = {"layer": layer.name, "color": layer.aci}
        if not r12 and layer.true_color:
            attrs["true_color"] = layer.dxf_true_color
        pts = [(float(x), float(y)) for x, y in s.points]
        if not s.closed and len(pts) == 2:
            msp.add_line(pts[0], pts[1], dxfattribs=attrs)
        elif r12:
            msp.add_polyline2d(pts, close=s.closed, dxfattribs=attrs)
        else:
            msp.add_lwpolyline(pts, close=s.closed, dxfattribs=attrs)
    _finish_document(doc, drawing)
    return doc


#: The ENTITIES section of a document without entities, as ezdxf writes it.
_EMPTY_ENTITIES = "  0\nSECTION\n  2\nENTITIES\n  0\nENDSEC\n"


def dxf_text(drawing: SheetDrawing) -> str:
    """The DXF file of one sheet, as :func:`dxf_document` would be saved by ezdxf.

    ezdxf writes the header, tables, blocks and objects; the entities of an R2010 file (a
    LINE or an LWPOLYLINE per stroke, in the tags and handles ezdxf gives them) are
    formatted here, a few microseconds each instead of ezdxf's entity objects and attribute
    export. An R12 file (rare, for old CAM) is ezdxf's own.
    """
    if drawing.style.dxf_version == "R12":
        stream = io.StringIO()
        with _fixed_metadata():
            dxf_document(drawing).write(stream)
        return stream.getvalue()
    doc = _new_document(drawing)
    handles = doc.entitydb.handles
    first = int(str(handles), 16)
    handles.reset(f"{first + len(drawing.strokes):X}")  # the entities' handles, in order
    _finish_document(doc, drawing)
    stream = io.StringIO()
    with _fixed_metadata():
        doc.write(stream)
    text = stream.getvalue()
    if text.count(_EMPTY_ENTITIES) != 1:  # pragma: no cover - a different ezdxf layout
        raise RuntimeError("unexpected ENTITIES section from ezdxf")
    owner = doc.modelspace().block_record_handle
    body = _entity_tags(drawing.strokes, drawing.style, first, owner)
    head, tail = text.split(_EMPTY_ENTITIES)
    return "".join([head, _EMPTY_ENTITIES[: -len("  0\nENDSEC\n")], body, "  0\nENDSEC\n", tail])


def _entity_template(colour: str, owner: str, k: int, closed: bool) -> str:
    """The tags of one entity with ``%X`` for its handle and ``%%s`` for each coordinate
    (``%s`` once the handles are in): a LINE (two points, open) or an LWPOLYLINE of ``k``
    points."""
    colour, owner = colour.replace("%", "%%%%"), owner.replace("%", "%%%%")  # literal text
    common = f"  5\n%X\n330\n{owner}\n100\nAcDbEntity\n{colour}"
    if not closed and k == 2:
        return (
            f"  0\nLINE\n{common}100\nAcDbLine\n"
            " 10\n%%s\n 20\n%%s\n 30\n0.0\n 11\n%%s\n 21\n%%s\n 31\n0.0\n"
        )
    xy = " 10\n%%s\n 20\n%%s\n" * k
    return f"  0\nLWPOLYLINE\n{common}100\nAcDbPolyline\n 90\n{k}\n 70\n{int(closed)}\n{xy}"


def _entity_tags(strokes: list[Stroke], style: LaserStyle, first: int, owner: str) -> str:
    """DXF tags of the strokes: handles from ``first`` on, owned by the model space.

    Two ``%`` formats of the whole section: each stroke's template (by layer, point count
    and kind) gets its handle, then every coordinate (``repr``, as ezdxf writes them:
    :func:`~fabgen.export.float_text.repr_texts`) in order.
    """
    if not strokes:
        return ""
    colour = {}  # operation -> its layer and colour tags
    for op, s in style.layers.items():
        rgb = s.dxf_true_color
        colour[op] = f"  8\n{s.name}\n 62\n{s.aci}\n" + (f"420\n{rgb}\n" if rgb is not None else "")
    keys = [(s.layer, len(s.points), s.closed) for s in strokes]
    templates = {key: _entity_template(colour[key[0]], owner, *key[1:]) for key in set(keys)}
    text = "".join([templates[key] for key in keys]) % tuple(range(first, first + len(strokes)))
    return text % tuple(repr_texts(np.concatenate([s.points for s in strokes])))


def _register_classes(doc) -> None:
    """The CLASS entries of the document, in a fixed order.

    On saving, ezdxf adds its fixed list of classes and then one per entity type in use,
    iterating a ``set`` of type names: their order (``ACDBPLACEHOLDER``, ``LAYOUT``) followed
    the string hash, i.e. ``PYTHONHASHSEED``, so two runs could write different bytes.
    Registered here first, the fixed list and then the types sorted, ezdxf adds nothing.
    """
    from ezdxf.sections.classes import REQ_R2004, REQUIRED_CLASSES

    for name in REQUIRED_CLASSES.get(doc.dxfversion, REQ_R2004):
        doc.classes.add_class(name)
    for name in sorted(doc.entitydb.dxf_types_in_use()):
        doc.classes.add_class(name)


def write_dxf(path: Path, drawing: SheetDrawing) -> Path:
    """Write one sheet as DXF; returns the path."""
    path = Path(path)
    write_file(path, dxf_text(drawing))
    return path


def write_laser_files(
    directory: Path,
    cp: CreasePattern,
    layout: SheetLayout,
    name: str,
    hinge: Literal["membrane", "scored", "flexure", "none"] = "membrane",
    labels: bool = True,
    panels: PanelSolids | None = None,
    cut_panels: bool | None = None,
    mountain: Literal["perforate", "score"] = "perforate",
    svg: bool = True,
    contours: list[list[Polygon]] | None = None,
    style: LaserStyle = DEFAULT_STYLE,
) -> list[Path]:
    """Write ``<name>_sheet_NN.dxf`` and ``<name>_membrane_NN.dxf`` (and their ``.svg``).

    Arguments as for :func:`~fabgen.export.sheet_drawing.sheet_drawings`; ``svg`` adds a
    1:1 preview of each sheet; ``style``: the layers, colours and DXF version
    (``fabrication.laser``).

    Returns:
        The files written, in order.
    """
    directory = Path(directory)
    # some 10^5 strokes, arrays and strings, none in a cycle: a collection meanwhile would
    # scan the whole heap (build123d and OCP's objects too), a fifth of a second each
    with gc_paused():
        sheets, membranes = sheet_drawings(
            cp, layout, name, hinge, labels, panels, cut_panels, mountain, contours
        )
        written = []
        for d in [d.with_style(style) for d in [*sheets, *membranes]]:
            written.append(write_dxf(directory / f"{d.stem}.dxf", d))
            if svg:
                path = directory / f"{d.stem}.svg"
                write_file(path, sheet_svg(d))
                written.append(path)
    return written
