"""A STEP file read back through OCCT's XDE reader (STEPCAFControl_Reader), as CAD programs
built on OCCT (FreeCAD, build123d, CadQuery) read it: the assembly, its parts' names,
colours, placements, and each part's solid checked and measured."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np


@dataclass(frozen=True)
class Part:
    name: str
    valid: bool  # BRepCheck_Analyzer
    shells_closed: list[bool]
    faces: int
    volume: float  # mm^3
    box: np.ndarray  # (2, 3) min, max, mm (the exact bounds of the B-rep)
    colour: tuple[float, float, float] | None  # sRGB
    identity: bool  # placed without a transformation


def _all(shape, kind) -> list:
    from OCP.TopExp import TopExp_Explorer

    out = []
    explorer = TopExp_Explorer(shape, kind)
    while explorer.More():
        out.append(explorer.Current())
        explorer.Next()
    return out


def _part(name: str, solid, colour, location) -> Part:
    from OCP.Bnd import Bnd_Box
    from OCP.BRep import BRep_Tool
    from OCP.BRepBndLib import BRepBndLib
    from OCP.BRepCheck import BRepCheck_Analyzer
    from OCP.BRepGProp import BRepGProp
    from OCP.GProp import GProp_GProps
    from OCP.TopAbs import TopAbs_FACE, TopAbs_SHELL

    props = GProp_GProps()
    BRepGProp.VolumeProperties_s(solid, props)
    box = Bnd_Box()
    BRepBndLib.AddOptimal_s(solid, box, False, False)
    lo, hi = box.CornerMin(), box.CornerMax()
    tr = location.Transformation()
    matrix = [[tr.Value(i, j) for j in range(1, 5)] for i in range(1, 4)]
    return Part(
        name=name,
        valid=BRepCheck_Analyzer(solid).IsValid(),
        shells_closed=[BRep_Tool.IsClosed_s(s) for s in _all(solid, TopAbs_SHELL)],
        faces=len(_all(solid, TopAbs_FACE)),
        volume=props.Mass(),
        box=np.array([[lo.X(), lo.Y(), lo.Z()], [hi.X(), hi.Y(), hi.Z()]]),
        colour=colour,
        identity=bool(np.array_equal(matrix, np.eye(4)[:3])),
    )


def read_step(path: Path) -> tuple[str, list[Part]]:
    """The name of the file's one root assembly and its components, in order.

    Fails (assert) unless the file reads, has one free shape that is an assembly, and each
    component refers to a part holding exactly one solid.
    """
    from OCP.collections import Sequence_TDF_Label
    from OCP.IFSelect import IFSelect_ReturnStatus
    from OCP.Quantity import Quantity_Color, Quantity_TypeOfColor
    from OCP.STEPCAFControl import STEPCAFControl_Reader
    from OCP.TCollection import TCollection_AsciiString, TCollection_ExtendedString
    from OCP.TDataStd import TDataStd_Name
    from OCP.TDF import TDF_Label
    from OCP.TDocStd import TDocStd_Document
    from OCP.TopAbs import TopAbs_SOLID
    from OCP.XCAFApp import XCAFApp_Application
    from OCP.XCAFDoc import XCAFDoc_ColorTool, XCAFDoc_ColorType, XCAFDoc_DocumentTool
    from OCP.XCAFDoc import XCAFDoc_ShapeTool as Shapes

    doc = TDocStd_Document(TCollection_ExtendedString("XmlOcaf"))
    XCAFApp_Application.GetApplication_s().NewDocument(TCollection_ExtendedString("MDTV-XCAF"), doc)
    reader = STEPCAFControl_Reader()
    reader.SetColorMode(True)
    reader.SetNameMode(True)
    assert reader.ReadFile(str(path)) == IFSelect_ReturnStatus.IFSelect_RetDone
    assert reader.Transfer(doc)
    shapes = XCAFDoc_DocumentTool.ShapeTool_s(doc.Main())

    def name(label: TDF_Label) -> str:
        attr = TDataStd_Name()
        assert label.FindAttribute(TDataStd_Name.GetID_s(), attr)
        return TCollection_AsciiString(attr.Get()).ToCString()

    def colour(label: TDF_Label) -> tuple[float, float, float] | None:
        c = Quantity_Color()
        surf = XCAFDoc_ColorType.XCAFDoc_ColorSurf
        if not XCAFDoc_ColorTool.GetColor_s(label, surf, c):
            return None
        return tuple(c.Values(Quantity_TypeOfColor.Quantity_TOC_sRGB))

    free = Sequence_TDF_Label()
    shapes.GetFreeShapes(free)
    assert free.Length() == 1
    root = free.Value(1)
    assert Shapes.IsAssembly_s(root)
    components = Sequence_TDF_Label()
    Shapes.GetComponents_s(root, components)
    parts = []
    for k in range(1, components.Length() + 1):
        component = components.Value(k)
        ref = TDF_Label()
        assert Shapes.GetReferredShape_s(component, ref)
        (solid,) = _all(Shapes.GetShape_s(ref), TopAbs_SOLID)
        parts.append(_part(name(ref), solid, colour(ref), Shapes.GetLocation_s(component)))
    return name(root), parts
