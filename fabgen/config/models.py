"""Pydantic models of a fabgen config file: the validated, typed form of the YAML.

The models are strict: a YAML string ``"60"`` or a boolean is never taken for a number, and
unknown keys are rejected, because a silently ignored typo in a fabrication config costs
material. ``curve`` and ``pattern`` are unions discriminated on their ``type`` key; to add a
pattern, define its model with a ``type: Literal[...]`` field and add it to ``PatternSpec``.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import (
    BaseModel,
    BeforeValidator,
    ConfigDict,
    Field,
    model_validator,
)
from pydantic_core import PydanticCustomError

__all__ = [
    "MAX_LENGTH_MM",
    "MAX_SAMPLES",
    "MAX_TURNS",
    "MIN_LENGTH_MM",
    "MIN_RELATIVE_SIZE",
    "NAME_PATTERN",
    "SCORED_MAX_THICKNESS",
    "BsplineCurve",
    "Config",
    "CsvCurve",
    "CurveSpec",
    "FileCurve",
    "FILE_UNITS",
    "HelixCurve",
    "MotionConfig",
    "OutputConfig",
    "PatternSpec",
    "Point",
    "PolylineCurve",
    "StripPattern",
    "ZigzagPattern",
    "TessellationPattern",
    "CylinderPattern",
    "CellularPattern",
    "FORMATS",
    "FabricationConfig",
    "LASER_OPERATIONS",
    "LaserConfig",
    "LaserLayer",
    "LaserLayers",
    "laser_layer_names",
]

#: A config name becomes part of file names, so it is limited to a portable file stem.
NAME_PATTERN = r"^[A-Za-z0-9_-][A-Za-z0-9_.-]*$"
MAX_SAMPLES = 20000
#: Every length lies within these bounds (mm) and every coordinate within +-MAX_LENGTH_MM:
#: far outside them the geometry's squares and cross products overflow or underflow (a radius
#: of 1e50 mm, points near 1e300), so such a value is refused where it is written instead of
#: failing deep in the build. The geometry is otherwise scale-free: a 1e-9 mm helix builds.
MIN_LENGTH_MM = 1e-9
MAX_LENGTH_MM = 1e9
#: Every size of a pattern (a width, an amplitude, a strip) is at least this fraction of the
#: curve's extent (checked by the loader, which knows CSV points too): a 1e-20 mm strip on a
#: 60 mm helix has no significant width left next to its coordinates.
MIN_RELATIVE_SIZE = 1e-6
#: A helix of more turns cannot be sampled finely enough within MAX_SAMPLES.
MAX_TURNS = 1000.0


def _reject_bool(value: Any) -> Any:
    # Python's bool is an int, and pydantic's Literal[1, -1] accepts True even in strict mode.
    if isinstance(value, bool):
        raise PydanticCustomError("bool_not_number", "Input should be a number, not a boolean")
    return value


def _reject_empty(value: Any) -> Any:
    # Path("") silently means the current folder; an empty string is almost surely a slip.
    if value == "":
        raise PydanticCustomError(
            "empty_dir", "must name a folder; leave it out for the default output/<name>"
        )
    return value


class _Model(BaseModel):
    """Base of all config models: strict, closed, finite, immutable."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False, strict=True, frozen=True)


#: A length in mm (a radius, a width, a sheet side).
Length = Annotated[float, Field(ge=MIN_LENGTH_MM, le=MAX_LENGTH_MM)]
#: A coordinate or a signed length in mm.
Coordinate = Annotated[float, Field(ge=-MAX_LENGTH_MM, le=MAX_LENGTH_MM)]
#: One point ``[x, y, z]`` in mm.
Point = Annotated[list[Coordinate], Field(min_length=3, max_length=3)]
Samples = Annotated[int, Field(ge=2, le=MAX_SAMPLES)]


class HelixCurve(_Model):
    """A circular helix about the z axis.

    Attributes:
        radius: mm.
        pitch: mm of rise per full turn; 0 gives a circle, negative a left-handed helix.
        turns: number of turns, > 0.
        samples: number of segments after arc-length resampling.
    """

    type: Literal["helix"] = "helix"
    radius: Length
    pitch: Coordinate
    turns: float = Field(1.0, gt=0, le=MAX_TURNS)
    samples: Samples = 48


class PolylineCurve(_Model):
    """A polyline through explicit points.

    Attributes:
        points: at least 3 points ``[x, y, z]`` in mm, each coordinate within +-1e9.
        samples: segments after arc-length resampling; None keeps the points as given.
    """

    type: Literal["polyline"] = "polyline"
    points: list[Point] = Field(min_length=3)
    samples: Samples | None = None


class BsplineCurve(_Model):
    """A clamped B-spline given by its control points.

    Attributes:
        control_points: at least ``degree + 1`` points ``[x, y, z]`` in mm, each coordinate
            within +-1e9.
        degree: polynomial degree, 1..5.
        samples: number of segments after arc-length resampling.
    """

    type: Literal["bspline"] = "bspline"
    control_points: list[Point]
    degree: int = Field(3, ge=1, le=5)
    samples: Samples = 48

    @model_validator(mode="after")
    def _enough_control_points(self) -> BsplineCurve:
        need = self.degree + 1
        if len(self.control_points) < need:
            # The loader reads ctx["field"] to report this on curve.control_points rather than
            # on curve, where a model validator's error would otherwise land.
            raise PydanticCustomError(
                "too_few_control_points",
                "a degree-{degree} B-spline needs at least {need} control points, found {found}",
                {
                    "field": "control_points",
                    "degree": self.degree,
                    "need": need,
                    "found": len(self.control_points),
                },
            )
        return self


class CsvCurve(_Model):
    """A polyline read from a CSV file of ``x,y,z`` rows.

    Attributes:
        path: the CSV file, relative to the config file's folder and inside it.
        samples: segments after arc-length resampling; None keeps the points as given.
    """

    type: Literal["csv"] = "csv"
    path: str = Field(min_length=1)
    samples: Samples | None = None


#: Units ``curve.units`` may name, in mm per unit (``px``: CSS 96 per inch, ``pt``: 72).
FILE_UNITS = {
    "mm": 1.0, "cm": 10.0, "m": 1000.0, "in": 25.4, "ft": 304.8, "pt": 25.4 / 72, "px": 25.4 / 96
}  # fmt: skip


class FileCurve(_Model):
    """A curve read from a CAD file: DXF, SVG, STEP or IGES (by the file's extension).

    Attributes:
        path: the file, relative to the config file's folder and inside it.
        select: which curve, where the file holds several: a layer or name (DXF layer, SVG
            id, STEP name) or an index into the file's list of curves.
        samples: segments after arc-length resampling.
        units: the unit of the file's coordinates where the file does not say it (SVG user
            units; a DXF with ``$INSUNITS`` 0); default mm.
    """

    type: Literal["file"] = "file"
    path: str = Field(min_length=1)
    select: Annotated[str, Field(min_length=1)] | Annotated[int, Field(ge=0)] | None = None
    samples: Samples = 48
    units: Literal["mm", "cm", "m", "in", "ft", "pt", "px"] | None = None


CurveSpec = Annotated[
    HelixCurve | PolylineCurve | BsplineCurve | CsvCurve | FileCurve, Field(discriminator="type")
]


FoldAngle = Annotated[float, Field(gt=0, lt=180)]
Side = Annotated[Literal[1, -1], BeforeValidator(_reject_bool)]
Width = Length
#: At most this many strips per side and cells per direction: enough for architecture, small
#: enough that a typo cannot ask for millions of panels.
MAX_STRIPS = 200


class _FoldedPattern(_Model):
    """Keys every pattern has.

    Attributes:
        fold_angle: degrees, crease fold angle of the designed state, strictly in (0, 180).
        side: +1 or -1, which half of the ribbon carries the V (mirror designs).
    """

    fold_angle: FoldAngle = 90.0
    side: Side = 1


class StripPattern(_FoldedPattern):
    """A single strip of quads folded along the curve.

    Attributes:
        width: strip width in mm, split evenly between the two sides; at least 1e-6 of the
            curve's extent (as every size of a pattern).
    """

    type: Literal["strip"] = "strip"
    width: Width = 20.0


class ZigzagPattern(StripPattern):
    """The strip on a zig-zag of the curve (Tachi 2011 §4.1): it packs flat, not rolling up.

    Attributes:
        amplitude: mm: alternate vertices move this far along the curve's normal.
    """

    type: Literal["zigzag"] = "zigzag"  # type: ignore[assignment]
    amplitude: Width = 3.0


class TessellationPattern(_FoldedPattern):
    """A Miura-like tessellation bent along the curve (Tachi 2011 §4.2).

    Attributes:
        strips_left: mm, one balanced width per strip on the left of the crease.
        strips_right: mm, the same on the right.
        amplitude: mm: a zig-zag crease (0: the curve itself).
    """

    type: Literal["tessellation"] = "tessellation"
    strips_left: Annotated[list[Width], Field(min_length=1, max_length=MAX_STRIPS)] = [10.0, 10.0]
    strips_right: Annotated[list[Width], Field(min_length=1, max_length=MAX_STRIPS)] = [10.0, 10.0]
    amplitude: Annotated[float, Field(ge=0, le=MAX_LENGTH_MM)] = 0.0


class CylinderPattern(_FoldedPattern):
    """A transformable cylinder with parallelogram section (Tachi 2011 §4.3).

    Attributes:
        width_a: mm, the section's side along the left rulings.
        width_b: mm, the section's side along the right rulings.
    """

    type: Literal["cylinder"] = "cylinder"
    width_a: Width = 15.0
    width_b: Width = 15.0


class CellularPattern(CylinderPattern):
    """A block of ``m x k`` cylinder cells sharing walls (Tachi 2011 §4.3).

    Attributes:
        cells: ``[m, k]``: cells along the left and along the right rulings.
    """

    type: Literal["cellular"] = "cellular"  # type: ignore[assignment]
    cells: Annotated[
        list[Annotated[int, Field(ge=1, le=MAX_STRIPS)]], Field(min_length=2, max_length=2)
    ] = [2, 2]


PatternSpec = Annotated[
    StripPattern | ZigzagPattern | TessellationPattern | CylinderPattern | CellularPattern,
    Field(discriminator="type"),
]


class MotionConfig(_Model):
    """Sampling of the one-DOF folding motion.

    Attributes:
        steps: number of motion frames, 2..2000.
    """

    steps: int = Field(24, ge=2, le=2000)


#: Output formats; ``json`` is report.json, ``html`` report.html, ``png``/``gif`` the
#: pictures of the motion, ``3mf`` the print plate and folded state, ``glb`` the motion.
FORMATS = ("fold", "svg", "json", "dxf", "step", "stl", "3mf", "glb", "html", "png", "gif")
Format = Literal["fold", "svg", "json", "dxf", "step", "stl", "3mf", "glb", "html", "png", "gif"]


class OutputConfig(_Model):
    """Where the generated files go, and which.

    Attributes:
        dir: output folder; None means ``output/<name>``.
        formats: the files to write; default all.
    """

    dir: Annotated[Path, BeforeValidator(_reject_empty), Field(strict=False)] | None = None
    formats: Annotated[list[Format], Field(min_length=1)] = list(FORMATS)


#: Degrees of crease fold the panels are trimmed for where ``max_fold_angle`` is not set
#: (and the thickness allows it).
DEFAULT_MAX_FOLD_DEG = 170.0


#: The operations of a laser sheet, one DXF layer each (fabgen.export.laser_style).
LASER_OPERATIONS = ("CUT", "SCORE_VALLEY", "SCORE_MOUNTAIN", "PERFORATE", "ENGRAVE", "MEMBRANE")
#: LightBurn palette entry of each operation under ``preset: lightburn``.
LIGHTBURN_ENTRIES = {
    "CUT": "02",
    "SCORE_VALLEY": "01",
    "SCORE_MOUNTAIN": "07",
    "PERFORATE": "03",
    "ENGRAVE": "06",
    "MEMBRANE": "05",
}
#: Characters no DXF layer name may hold: ezdxf's INVALID_NAME_CHARACTERS
#: (ezdxf/lldxf/const.py) and AutoCAD's ``|`` (xref separator), ``,`` and ``'``.
DXF_NAME_FORBIDDEN = "<>/\\\":;?*=`|,'"
#: A DXF R12 name: at most 31 upper-case letters, digits, ``$``, ``_`` or ``-`` (ezdxf's
#: r12strict.R12NameTranslator, after AutoCAD releases up to 14).
R12_NAME = re.compile(r"[A-Z0-9$_-]{1,31}")
_HEX_COLOR = re.compile(r"#[0-9A-Fa-f]{6}")


class LaserLayer(_Model):
    """One operation's DXF layer name and colour, instead of the preset's.

    Attributes:
        name: the DXF layer name, 1..255 characters, none of ``<>/\\":;?*|=`,'`` (R12: at
            most 31 upper-case letters, digits, ``$``, ``_``, ``-``).
        color: ``"#rrggbb"``: the SVG stroke and the DXF colour (the nearest ACI, and true
            colour in R2010).
    """

    name: str | None = None
    color: str | None = None

    @model_validator(mode="after")
    def _valid(self) -> LaserLayer:
        if self.color is not None and not _HEX_COLOR.fullmatch(self.color):
            raise PydanticCustomError(
                "bad_color",
                '"{color}" is not a colour: write it as "#rrggbb" (hex), e.g. "#ff0000"',
                {"field": "color", "color": self.color},
            )
        name = self.name
        bad = sorted({c for c in name or "" if c in DXF_NAME_FORBIDDEN or not c.isprintable()})
        if name is not None and (not name.strip() or len(name) > 255 or bad):
            raise PydanticCustomError(
                "bad_layer_name",
                "'{name}' is not a DXF layer name: 1 to 255 characters, none of "
                '<>/\\":;?*|=`,\' (found {bad}), e.g. "Cut"',
                {"field": "name", "name": name, "bad": " ".join(bad) or "none"},
            )
        return self


class LaserLayers(_Model):
    """Per-operation overrides of the preset (each optional)."""

    CUT: LaserLayer | None = None
    SCORE_VALLEY: LaserLayer | None = None
    SCORE_MOUNTAIN: LaserLayer | None = None
    PERFORATE: LaserLayer | None = None
    ENGRAVE: LaserLayer | None = None
    MEMBRANE: LaserLayer | None = None


def laser_layer_names(preset: str, layers: LaserLayers | None = None) -> dict[str, str]:
    """The DXF layer name of every operation: the preset's, or the override's."""
    names = {
        op: f"C{LIGHTBURN_ENTRIES[op]}_{op}" if preset == "lightburn" else op
        for op in LASER_OPERATIONS
    }
    for op in LASER_OPERATIONS:
        given = getattr(layers, op, None) if layers is not None else None
        if given is not None and given.name is not None:
            names[op] = given.name
    return names


class LaserConfig(_Model):
    """Colours and layers of the laser files: what the laser program maps to operations.

    Attributes:
        preset: ``default`` (fabgen's layers: CUT red, SCORE_VALLEY blue, SCORE_MOUNTAIN
            magenta, PERFORATE green, ENGRAVE black, MEMBRANE cyan), ``lightburn`` (each
            operation on its own LightBurn palette layer) or ``shop`` (red cut, blue score,
            black engrave, hairline SVG strokes).
        layers: per operation (CUT, SCORE_VALLEY, SCORE_MOUNTAIN, PERFORATE, ENGRAVE,
            MEMBRANE), ``{name, color}`` instead of the preset's.
        dxf_version: ``R2010`` or ``R12`` (for older CAM: POLYLINE, ACI colours only).
    """

    preset: Literal["default", "lightburn", "shop"] = "default"
    layers: LaserLayers = Field(default_factory=LaserLayers)
    dxf_version: Literal["R2010", "R12"] = "R2010"

    @model_validator(mode="after")
    def _names_fit(self) -> LaserConfig:
        names = laser_layer_names(self.preset, self.layers)
        seen: dict[str, str] = {}
        for op, name in names.items():
            where = f"layers.{op}.name"
            if self.dxf_version == "R12" and not R12_NAME.fullmatch(name):
                raise PydanticCustomError(
                    "r12_layer_name",
                    "'{name}' is not a DXF R12 layer name: at most 31 upper-case letters, "
                    "digits, $, _ or -, e.g. {fix}; or use dxf_version: R2010",
                    {"field": where, "name": name, "fix": _r12_name(name)},
                )
            if name.upper() in seen:  # DXF layer names ignore case
                other = seen[name.upper()]
                if getattr(self.layers, op) is None:  # blame the name that was given
                    op, other = other, op
                raise PydanticCustomError(
                    "layer_name_twice",
                    "'{name}' is the layer of {other} already: one layer per operation",
                    {"field": f"layers.{op}.name", "name": name, "other": other},
                )
            seen[name.upper()] = op
        return self


def _r12_name(name: str) -> str:
    """A DXF R12 name close to ``name``."""
    return (re.sub(r"[^A-Z0-9$_-]", "_", name.upper()) or "LAYER")[:31]


class FabricationConfig(_Model):
    """How the structure is made: thick panels, hinges, laser sheets.

    Attributes:
        thickness: mm, panel thickness (for ``scored``, the sheet's).
        hinge: how the panels are joined, named for what the maker does. ``membrane``
            (default): rigid panels cut one by one from board and glued on a continuous
            sheet (fabric, paper, film) that is cut on its own and marked where each panel
            goes; ``scored``: one thin sheet that folds itself (paper, card, polypropylene),
            cut as one outline with scored and perforated creases, ``thickness`` being the
            sheet's, at most 1 mm (no STL or STEP: nothing is printed); ``flexure``: thin
            printed strips join neighbours (one printable body); ``none``: loose panels cut
            from board with a hinge gap.
        hinge_layer: mm, membrane or flexure thickness.
        hinge_gap: mm, gap between neighbouring panels at every crease for ``membrane``,
            ``flexure`` and ``none`` (room for the membrane or flexure to bend; laser-cut
            panels need it wider than the kerf); a scored sheet has none.
        max_fold_angle: degrees, the crease fold the panels must be trimmed for (a warning
            where the thickness cannot reach it); unset, they are trimmed as far as the thickness
            allows, up to 170.
        kerf: mm, laser kerf, compensated on cut contours.
        sheet: mm, ``[width, height]`` of the laser bed; the layout spills onto more sheets.
        labels: engrave panel ids and fold marks for assembly.
        laser: colours, layer names and DXF version of the laser files.
    """

    thickness: Annotated[float, Field(gt=0, le=100)] = 3.0
    hinge: Literal["membrane", "scored", "flexure", "none"] = "membrane"
    hinge_layer: Annotated[float, Field(gt=0, le=10)] = 0.4
    hinge_gap: Annotated[float, Field(gt=0, le=10)] = 0.4
    max_fold_angle: Annotated[float, Field(gt=0, lt=180)] | None = None
    kerf: Annotated[float, Field(ge=0, le=5)] = 0.15
    sheet: Annotated[list[Length], Field(min_length=2, max_length=2)] = [
        600.0,
        400.0,
    ]
    labels: bool = True
    laser: LaserConfig = Field(default_factory=LaserConfig)

    @model_validator(mode="after")
    def _scored_sheet_is_thin(self) -> FabricationConfig:
        if self.hinge == "scored" and self.thickness > SCORED_MAX_THICKNESS:
            # reported on fabrication.thickness (the loader reads ctx["field"])
            raise PydanticCustomError(
                "scored_too_thick",
                "a scored sheet folds at its scores only when thin (paper, card, "
                "polypropylene, up to {most} mm), not {thickness} mm board: lower thickness, "
                "or use hinge: membrane (board panels glued on a membrane)",
                {"field": "thickness", "most": SCORED_MAX_THICKNESS, "thickness": self.thickness},
            )
        return self


#: mm, the thickest sheet ``hinge: scored`` accepts (card and polypropylene fold at a score;
#: board does not).
SCORED_MAX_THICKNESS = 1.0


class Config(_Model):
    """A whole config file.

    Attributes:
        name: safe file stem; None means the config file's stem.
        units: only ``"mm"``.
        curve: the space curve.
        pattern: the fold pattern built along the curve.
        motion: sampling of the folding motion.
        fabrication: thick panels, hinges and laser sheets.
        output: output location and formats.
    """

    name: str | None = Field(None, pattern=NAME_PATTERN, max_length=128)
    units: Literal["mm"] = "mm"
    curve: CurveSpec
    pattern: PatternSpec = Field(default_factory=StripPattern)
    motion: MotionConfig = Field(default_factory=MotionConfig)
    fabrication: FabricationConfig = Field(default_factory=FabricationConfig)
    output: OutputConfig = Field(default_factory=OutputConfig)
