"""STEP files of the panels: the designed folded state and the flat state, as assemblies.

Each file of :func:`step_assembly_files` is an AP214 assembly with one named
(``panel_<FOLD face id>``), coloured solid per panel, written as text directly by
:func:`fabgen.export.step_text.write_hexahedra_step` (every panel is a hexahedron with planar
faces: no CAD kernel needed, about ten times faster than going through an OCCT document).
:func:`write_step` writes any build123d compound through OCCT's XDE writer instead (the CAD
kernel is imported inside it). The bytes of both are deterministic: the header's time stamp
is fixed, and :func:`write_step` numbers the assembly usages per file (OCCT counts them
process-wide) and puts OCCT's colour styles in a fixed order.
"""

from __future__ import annotations

import itertools
import re
from collections.abc import Sequence
from io import BytesIO
from os import PathLike
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from fabgen.export.step_text import STEP_TIMESTAMP, write_hexahedra_step
from fabgen.palette import FLEXURE_COLOR

if TYPE_CHECKING:  # pragma: no cover
    import build123d
    from OCP.TDF import TDF_Label
    from OCP.TDocStd import TDocStd_Document

    from fabgen.fabrication.solids import FlexureStrips

__all__ = ["STEP_TIMESTAMP", "step_assembly_files", "write_step"]

_NAUO = re.compile(rb"NEXT_ASSEMBLY_USAGE_OCCURRENCE\(\s*'[^']*'(.*?);", re.DOTALL)
_MDGPR = b"MECHANICAL_DESIGN_GEOMETRIC_PRESENTATION_REPRESENTATION("
_ENTITY_START = re.compile(rb"(?m)^(?=#\d+ = )")
_WRAP = re.compile(rb"[ \t]*\r?\n[ \t]*")
_REF = re.compile(rb"#(\d+)")


def write_step(
    path: str | PathLike[str],
    compound: build123d.Compound,
    *,
    timestamp: str = STEP_TIMESTAMP,
    write_pcurves: bool = False,
) -> Path:
    """Write a compound as a STEP assembly, one named, coloured part per child.

    Args:
        path: the ``.step`` file to write.
        compound: e.g. from :func:`~fabgen.fabrication.solids.panel_compound`; every child
            becomes a part (its ``label`` the STEP product name, its ``color`` the part's
            surface colour), placed as a component of an assembly named ``compound.label``.
            A compound without children is written as a single part.
        timestamp: the header's FILE_NAME time stamp (fixed by default: deterministic bytes).
        write_pcurves: also write the faces' parametric curves (not needed for planar faces).

    Returns:
        The path written.

    Raises:
        RuntimeError: the STEP translator failed.
    """
    from OCP.APIHeaderSection import APIHeaderSection_MakeHeader
    from OCP.IFSelect import IFSelect_ReturnStatus
    from OCP.Interface import Interface_Static
    from OCP.Message import Message, Message_Gravity
    from OCP.STEPCAFControl import STEPCAFControl_Controller, STEPCAFControl_Writer
    from OCP.STEPControl import STEPControl_Controller, STEPControl_StepModelType
    from OCP.TCollection import TCollection_HAsciiString
    from OCP.XSControl import XSControl_WorkSession

    path = Path(path)
    doc = _document(compound)

    STEPCAFControl_Controller.Init_s()
    STEPControl_Controller.Init_s()
    settings = {"write.surfacecurve.mode": int(write_pcurves), "write.precision.mode": 0}
    saved = {k: Interface_Static.IVal_s(k) for k in settings}
    saved_unit = Interface_Static.CVal_s("write.step.unit")
    printers = Message.DefaultMessenger_s().Printers()
    levels = [p.GetTraceLevel() for p in printers]
    try:
        for p in printers:  # the translator's statistics would go to the console
            p.SetTraceLevel(Message_Gravity.Message_Fail)
        for key, value in settings.items():
            Interface_Static.SetIVal_s(key, value)
        Interface_Static.SetCVal_s("write.step.unit", "MM")
        writer = STEPCAFControl_Writer(XSControl_WorkSession(), False)
        writer.SetColorMode(True)
        writer.SetNameMode(True)
        writer.SetLayerMode(False)
        model = writer.Writer().Model()
        header = APIHeaderSection_MakeHeader(model)
        if not header.IsDone():
            header = APIHeaderSection_MakeHeader(0)
            header.Apply(model)
        header.SetName(TCollection_HAsciiString(compound.label or path.stem))
        header.SetTimeStamp(TCollection_HAsciiString(timestamp))
        header.SetOriginatingSystem(TCollection_HAsciiString("fabgen"))
        if not writer.Transfer(doc, STEPControl_StepModelType.STEPControl_AsIs):
            raise RuntimeError(f"{path}: STEP transfer failed")
        buffer = BytesIO()
        status = writer.WriteStream(buffer)
    finally:
        for key, value in saved.items():
            Interface_Static.SetIVal_s(key, value)
        Interface_Static.SetCVal_s("write.step.unit", saved_unit)
        for p, level in zip(printers, levels, strict=True):
            p.SetTraceLevel(level)
    if status != IFSelect_ReturnStatus.IFSelect_RetDone:
        raise RuntimeError(f"{path}: writing the STEP file failed ({status})")
    path.write_bytes(_canonical(buffer.getvalue()))
    return path


def _canonical(data: bytes) -> bytes:
    """The same STEP file with the two things OCCT leaves to chance put in a fixed order.

    OCCT numbers assembly usages (NAUO ids) from a process-wide counter, and it adds the
    colour styles (one MECHANICAL_DESIGN_GEOMETRIC_PRESENTATION_REPRESENTATION per part and
    the entities it refers to, at the end of the file) in the order of a hash map keyed by
    memory addresses. Here the usages are numbered from 1 in file order (each on one line, as
    the number's length moved OCCT's line breaks), and the style block
    is re-emitted depth first from its representations sorted by their (deterministic)
    context, each entity on one line, with its entity numbers renumbered in that order.
    """
    count = itertools.count(1)
    data = _NAUO.sub(
        lambda m: (
            b"NEXT_ASSEMBLY_USAGE_OCCURRENCE('%d'" % next(count) + _WRAP.sub(b"", m.group(1)) + b";"
        ),
        data,
    )
    start = data.find(_MDGPR)
    end = data.rfind(b"ENDSEC;")
    if start < 0:
        return data
    start = data.rfind(b"\n#", 0, start) + 1
    entities: dict[int, bytes] = {}
    order: list[int] = []
    for text in _ENTITY_START.split(data[start:end]):
        text = _WRAP.sub(b" ", text.strip())
        if not text:
            continue
        ident = int(text[1 : text.index(b" ")])
        entities[ident] = text
        order.append(ident)

    def refs(ident: int) -> list[int]:
        body = entities[ident]
        return [r for r in map(int, _REF.findall(body[body.index(b"=") :])) if r in entities]

    position = {ident: k for k, ident in enumerate(order)}
    roots = [i for i in order if entities[i].split(b"=", 1)[1].lstrip().startswith(_MDGPR)]
    roots.sort(key=lambda i: (_refs_outside(entities[i], entities), position[i]))
    new_order: list[int] = []
    seen: set[int] = set()
    for root in roots + order:  # depth first, preorder, like OCCT's AddWithRefs
        stack = [root]
        while stack:
            ident = stack.pop()
            if ident in seen:
                continue
            seen.add(ident)
            new_order.append(ident)
            stack.extend(reversed(refs(ident)))
    renumber = dict(zip(new_order, sorted(order), strict=True))
    out = [
        _REF.sub(lambda m: b"#%d" % renumber.get(int(m.group(1)), int(m.group(1))), entities[i])
        for i in new_order
    ]
    out.sort(key=lambda t: int(t[1 : t.index(b" ")]))
    return data[:start] + b"\n".join(out) + b"\n" + data[end:]


def _refs_outside(text: bytes, inside: dict[int, bytes]) -> tuple[int, ...]:
    """Entity numbers referred to by ``text`` that are not in ``inside`` (in order)."""
    body = text[text.index(b"=") :]
    return tuple(r for r in map(int, _REF.findall(body)) if r not in inside)


def _document(compound: build123d.Compound) -> TDocStd_Document:
    """An XCAF document: an assembly of the compound's children, with names and colours."""
    from OCP.TCollection import TCollection_ExtendedString
    from OCP.TDataStd import TDataStd_Name
    from OCP.TDocStd import TDocStd_Document
    from OCP.TopLoc import TopLoc_Location
    from OCP.XCAFApp import XCAFApp_Application
    from OCP.XCAFDoc import XCAFDoc_ColorType, XCAFDoc_DocumentTool, XCAFDoc_ShapeTool

    doc = TDocStd_Document(TCollection_ExtendedString("XmlOcaf"))
    app = XCAFApp_Application.GetApplication_s()
    app.NewDocument(TCollection_ExtendedString("MDTV-XCAF"), doc)
    XCAFDoc_DocumentTool.SetLengthUnit_s(doc, 0.001)  # mm
    shapes = XCAFDoc_DocumentTool.ShapeTool_s(doc.Main())
    colors = XCAFDoc_DocumentTool.ColorTool_s(doc.Main())
    XCAFDoc_ShapeTool.SetAutoNaming_s(False)
    surf = XCAFDoc_ColorType.XCAFDoc_ColorSurf

    def label_part(label: TDF_Label, shape: build123d.Shape) -> None:
        if shape.label:
            TDataStd_Name.Set_s(label, TCollection_ExtendedString(shape.label))
        if shape.color is not None:
            colors.SetColor(label, shape.color.wrapped, surf)

    children = list(compound.children)
    if not children:
        root = shapes.AddShape(compound.wrapped, False)
        label_part(root, compound)
    else:
        root = shapes.NewShape()  # an empty assembly
        TDataStd_Name.Set_s(root, TCollection_ExtendedString(compound.label or "assembly"))
        identity = TopLoc_Location()
        for child in children:
            part = shapes.AddShape(child.wrapped, False)
            label_part(part, child)
            instance = shapes.AddComponent(root, part, identity)
            if child.label:
                TDataStd_Name.Set_s(instance, TCollection_ExtendedString(child.label))
        shapes.UpdateAssemblies()
    return doc


def step_assembly_files(
    directory: str | PathLike[str],
    name: str,
    designed: np.ndarray,
    flat: np.ndarray,
    names: Sequence[str],
    colors: np.ndarray | None = None,
    strips: FlexureStrips | None = None,
) -> list[Path]:
    """Write ``<name>.step`` (designed folded state) and ``<name>_flat.step`` (flat state).

    Args:
        directory: an existing folder.
        name: the file stem, also the assemblies' names.
        designed: ``(f, 8, 3) float, mm``: panels in the designed state
            (``place_panels(...)[0]``).
        flat: ``(f, 8, 3) float, mm``: panels in the crease pattern (``PanelSolids.vertices``).
        names: ``f`` part names, e.g. ``panel_names(range(f))``.
        colors: ``(f, 3)`` RGB in ``[0, 1]`` (e.g.
            ``fabgen.palette.sheet_colors(cp.face_sheet)``), or None.
        strips: for ``hinge: flexure``, the strips, added to the flat file as parts
            ``flexure_<edge id>`` coloured ``FLEXURE_COLOR`` (they overlap the panels' front
            layer: one printed body).

    Returns:
        The two paths, designed first.

    Raises:
        ValueError: the shapes do not fit, or a face is not planar.
    """
    directory = Path(directory)
    out = [directory / f"{name}.step", directory / f"{name}_flat.step"]
    write_hexahedra_step(out[0], name, designed, names, colors)
    flat_names = list(names)
    flat_colors = None if colors is None else np.asarray(colors, dtype=float)[:, :3]
    if strips is not None and len(strips.vertices):
        flat = np.concatenate([flat, strips.vertices])
        flat_names += strips.names
        if flat_colors is not None:
            strip_colors = np.broadcast_to(FLEXURE_COLOR, (len(strips.vertices), 3))
            flat_colors = np.concatenate([flat_colors, strip_colors])
    write_hexahedra_step(out[1], f"{name}_flat", flat, flat_names, flat_colors)
    return out
