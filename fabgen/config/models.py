"""Pydantic models of a fabgen config file: the validated, typed form of the YAML.

The models are strict: a YAML string ``"60"`` or a boolean is never taken for a number, and
unknown keys are rejected, because a silently ignored typo in a fabrication config costs
material. ``curve`` and ``pattern`` are unions discriminated on their ``type`` key; to add a
pattern, define its model with a ``type: Literal[...]`` field and add it to ``PatternSpec``.
"""

from __future__ import annotations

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
    "MAX_SAMPLES",
    "NAME_PATTERN",
    "BsplineCurve",
    "Config",
    "CsvCurve",
    "CurveSpec",
    "HelixCurve",
    "MotionConfig",
    "OutputConfig",
    "PatternSpec",
    "Point",
    "PolylineCurve",
    "StripPattern",
]

#: A config name becomes part of file names, so it is limited to a portable file stem.
NAME_PATTERN = r"^[A-Za-z0-9_-][A-Za-z0-9_.-]*$"
MAX_SAMPLES = 20000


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


#: One point ``[x, y, z]`` in mm.
Point = Annotated[list[float], Field(min_length=3, max_length=3)]
Samples = Annotated[int, Field(ge=2, le=MAX_SAMPLES)]


class HelixCurve(_Model):
    """A circular helix about the z axis.

    Attributes:
        radius: mm, > 0.
        pitch: mm of rise per full turn; 0 gives a circle, negative a left-handed helix.
        turns: number of turns, > 0.
        samples: number of segments after arc-length resampling.
    """

    type: Literal["helix"] = "helix"
    radius: float = Field(gt=0)
    pitch: float
    turns: float = Field(1.0, gt=0)
    samples: Samples = 48


class PolylineCurve(_Model):
    """A polyline through explicit points.

    Attributes:
        points: at least 3 points ``[x, y, z]`` in mm.
        samples: segments after arc-length resampling; None keeps the points as given.
    """

    type: Literal["polyline"] = "polyline"
    points: list[Point] = Field(min_length=3)
    samples: Samples | None = None


class BsplineCurve(_Model):
    """A clamped B-spline given by its control points.

    Attributes:
        control_points: at least ``degree + 1`` points ``[x, y, z]`` in mm.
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


CurveSpec = Annotated[
    HelixCurve | PolylineCurve | BsplineCurve | CsvCurve, Field(discriminator="type")
]


class StripPattern(_Model):
    """A single strip of quads folded along the curve.

    Attributes:
        fold_angle: degrees, strictly between 0 and 180.
        width: strip width in mm, > 0.
        side: +1 or -1, the side of the curve the strip lies on.
    """

    type: Literal["strip"] = "strip"
    fold_angle: float = Field(90.0, gt=0, lt=180)
    width: float = Field(20.0, gt=0)
    side: Annotated[Literal[1, -1], BeforeValidator(_reject_bool)] = 1


# A one-member union is still declared with a discriminator so that a `pattern` mapping without
# `type` is an error today, and adding a member later is a one-line change.
PatternSpec = Annotated[StripPattern, Field(discriminator="type")]


class MotionConfig(_Model):
    """Sampling of the one-DOF folding motion.

    Attributes:
        steps: number of motion frames, 2..2000.
    """

    steps: int = Field(24, ge=2, le=2000)


class OutputConfig(_Model):
    """Where the generated files go.

    Attributes:
        dir: output folder; None means ``output/<name>``.
    """

    dir: Annotated[Path, BeforeValidator(_reject_empty), Field(strict=False)] | None = None


class Config(_Model):
    """A whole config file.

    Attributes:
        name: safe file stem; None means the config file's stem.
        units: only ``"mm"``.
        curve: the space curve.
        pattern: the fold pattern built along the curve.
        motion: sampling of the folding motion.
        output: output location.
    """

    name: str | None = Field(None, pattern=NAME_PATTERN, max_length=128)
    units: Literal["mm"] = "mm"
    curve: CurveSpec
    pattern: PatternSpec = Field(default_factory=StripPattern)
    motion: MotionConfig = Field(default_factory=MotionConfig)
    output: OutputConfig = Field(default_factory=OutputConfig)
