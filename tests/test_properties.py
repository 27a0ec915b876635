"""Any curve, any pattern: an exact one-DOF structure, or a refusal that names its cause.

Hypothesis makes up curves (B-splines of degree 5 and 3, helices, and polylines built from
turning and torsion angles with near-straight runs, exactly straight vertices, inflections,
sharp kinks and very short and very long segments), 3 to 2,000 samples, and builds every
pattern type on them through the geometry API. Each case must end in one of:

* a structure whose checks hold at round-off, measured on the FOLD document as written
  (JSON round trip, so a NaN cannot hide): angle sums, Kawasaki, isometry, planarity,
  closure, glue, the degree-4 relation, the crease fold angle, and a numerical DOF of 1
  (at the designed state, or where that is nearly singular, at the frame folded nearest 90
  degrees: every motion drawn has 3 to 6 frames, so one lies near it);
* a :class:`GeometryError` whose key is a config key of that curve or pattern type and whose
  vertex (if any) is on the curve and named in the message;
* a :class:`KinematicsError` that the model's round-off explains (far from the origin, or
  thin panels: ``pipeline.kinematics_refusal``, which turns it into a refusal naming the
  key to change); one on a model near the origin with well-shaped panels is a bug.

Anything else (another exception, a NaN, a figure above round-off, a DOF other than 1) fails.
What the long runs found is kept at the end of this file as regular tests.

Round-off, and its scale: a figure measured from coordinates carries the round-off of the
coordinates (relative ``~1e-16`` of the model size) divided by the thinnest panel's height, and
the motion takes its sector angles from the developed pattern, which multiplies that once more
by the model size over the panel height. A model far from the origin carries round-off
relative to its distance, not its size: ``reach / size`` more. So with
``r = extent / smallest panel height`` (panel area over its longest side or diagonal, and the
extent the larger of the model's and the crease pattern's) a relative figure, or an angle in
radians, is round-off up to ``1e-9 * max(1, reach / size) * max(1, r / 30)**2``, and a ``_mm``
figure up to that times the model size. That factor is the product's own
(``verify.tolerance_scale``); measured over thousands of cases the figures stay 10 to 1000
times below the bound, and every figure above the product's tolerances must be among its
warnings.

Runtime: the ``ci`` profile (tests/conftest.py) runs a fixed 155 examples and 3 large ones (up
to 2,000 samples) in about 40 s on 2 cores; ``HYPOTHESIS_PROFILE=long`` runs 100 times as many
with random seeds.
"""

from __future__ import annotations

import contextlib
import functools
import io
import json
import math
import os
import re
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pytest
from hypothesis import event as _event
from hypothesis import example, given, settings
from hypothesis import note as _note
from hypothesis import strategies as st
from hypothesis.errors import InvalidArgument

from fabgen import verify
from fabgen.cli import main
from fabgen.config import load_config, models
from fabgen.export.fold import fold_document
from fabgen.geometry.curves import (
    bspline_chords,
    bspline_evaluate,
    bspline_parameters,
    bspline_points,
    clean_polyline,
    helix_chords,
    helix_points,
    resample_polyline,
)
from fabgen.geometry.errors import GeometryError
from fabgen.geometry.mesh import Motion, topology
from fabgen.geometry.patterns import Built, build_cellular, build_tessellation, build_zigzag
from fabgen.geometry.strip import build_strip
from fabgen.kinematics.assembly import fold_structure
from fabgen.kinematics.degree4 import KinematicsError
from fabgen.pipeline import build as build_plan
from fabgen.pipeline import kinematics_refusal
from fabgen.verify import TOLERANCES, fold_figures, tolerance_scale, tolerance_warnings

SCALE = 100 if os.environ.get("HYPOTHESIS_PROFILE") == "long" else 1
KINDS = ("strip", "zigzag", "tessellation", "cylinder", "cellular")
MOTION_DEG = (2.0, 178.0)
ROUNDOFF = 1e-9


def note(text: str) -> None:
    with contextlib.suppress(InvalidArgument):  # outside a property (the pinned cases)
        _note(text)


def event(text: str) -> None:
    with contextlib.suppress(InvalidArgument):
        _event(text)


# --- curves ---------------------------------------------------------------------------------


def _rotation(axis: np.ndarray, angle: float) -> np.ndarray:
    axis = axis / np.linalg.norm(axis)
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + math.sin(angle) * k + (1 - math.cos(angle)) * (k @ k)


def frenet_polyline(lengths: np.ndarray, turn: np.ndarray, twist: np.ndarray) -> np.ndarray:
    """A polyline from its segment lengths ``(m,)`` and, at each interior vertex, the turning
    angle ``(m - 1,)`` (discrete curvature) and the twist of the osculating plane about the
    incoming segment ``(m - 1,)`` (discrete torsion; a twist of pi is an inflection)."""
    t, n = np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0])
    points = [np.zeros(3), lengths[0] * t]
    for i in range(len(lengths) - 1):
        n = _rotation(t, twist[i]) @ n
        b = np.cross(t, n)
        t = _rotation(b, turn[i]) @ t
        n = np.cross(b, t)
        points.append(points[-1] + lengths[i + 1] * t)
    return np.array(points)


def _polyline_points(p: dict) -> np.ndarray:
    """The polyline of :func:`polylines`' parameters: everything per vertex comes from the seed,
    so that a failing example prints in a few lines."""
    m = p["segments"]
    rng = np.random.default_rng(p["seed"])
    lengths = p["length"] * rng.uniform(0.5, 1.5, m)
    if p["spread"]:  # very short and very long segments side by side
        lengths *= 10.0 ** rng.uniform(-p["spread"], p["spread"] / 2, m)
    turn = p["turn"] * rng.uniform(0.6, 1.4, m - 1)
    twist = p["twist"] * rng.uniform(0.6, 1.4, m - 1)
    if m > 3:
        i = int(rng.integers(0, m - 2))
        j = int(rng.integers(i + 1, m))
        if "straight_run" in p["features"]:
            turn[i:j] = 0.0
        if "kink" in p["features"]:
            turn[i] = p["kink"]
        if "inflection" in p["features"]:
            twist[i] += math.pi
        if "jump" in p["features"]:
            twist[i:] += p["jump"]
    return frenet_polyline(lengths, turn, twist) * p["scale"] + np.asarray(p["offset"])


def _joined_points(p: dict) -> np.ndarray:
    """Curved parts joined by exactly straight runs, as polylines exported from other tools
    have them: a curved polyline, then ``count`` collinear samples put into segment ``at``
    (interpolated between its ends, so straight to round-off, not bit for bit)."""
    m = p["segments"]
    rng = np.random.default_rng(p["seed"])
    lengths = p["length"] * rng.uniform(0.7, 1.3, m)
    turn = p["turn"] * rng.uniform(0.6, 1.4, m - 1)
    twist = p["twist"] * rng.uniform(-1.0, 1.0, m - 1)
    curved = frenet_polyline(lengths, turn, twist) * p["scale"] + np.asarray(p["offset"])
    parts, start = [], 0
    for at, count in sorted(p["runs"]):
        t = np.linspace(0.0, 1.0, count + 2)[:-1, None]
        parts += [curved[start:at], curved[at] + t * (curved[at + 1] - curved[at])]
        start = at + 1
    return np.concatenate([*parts, curved[start:]])


@st.composite
def joined_polylines(draw) -> Curve:
    """:func:`_joined_points`' parameters: 1 to 3 runs of 1 to 10 collinear samples, mostly
    between curved parts, sometimes at an end of the curve."""
    m = draw(st.integers(4, 24))
    at = st.integers(1, m - 2) if draw(st.integers(0, 4)) else st.sampled_from([0, m - 1])
    some = st.lists(st.tuples(at, st.integers(1, 10)), min_size=1, max_size=3)
    runs = sorted(dict(draw(some)).items())  # one run per segment
    # not a 0.1 mm curve 470 mm from the origin: its round-off scales with the distance, which
    # this file's bound (size over panel height) leaves out; the general property has those
    scale = draw(st.sampled_from([1.0, 1.0, 0.01, 100.0]))
    return Curve(
        "joined",
        {
            "segments": m,
            "seed": draw(st.integers(0, 2**32 - 1)),
            "length": draw(st.floats(2, 20)),
            "turn": draw(st.floats(0.05, 0.6)),
            "twist": draw(st.floats(0.0, 0.3)),
            "runs": runs,
            "scale": scale,
            "offset": draw(st.sampled_from([[0.0, 0.0, 0.0], [250.0, -400.0, 90.0]]))
            if scale >= 1
            else [0.0, 0.0, 0.0],
        },
    )


def _smooth_polyline_points(p: dict) -> np.ndarray:
    """A long, slowly varying polyline (curvature and torsion drift along it)."""
    k = np.arange(p["segments"], dtype=float)
    lengths = p["length"] * (1 + 0.8 * np.sin(k / 7.0))
    turn = p["turn"] * (1 + 0.8 * np.cos(k[:-1] / 31.0))
    twist = p["twist"] * np.sin(k[:-1] / 53.0)
    return frenet_polyline(lengths, turn, twist)


@dataclass(frozen=True)
class Curve:
    """A made-up curve: what produced it (printed when a case fails) and its sampled points."""

    label: str  # helix | bspline | polyline | smooth_polyline | joined
    params: dict = field(default_factory=dict)

    def points(self) -> np.ndarray:
        """The polyline the pipeline would build on (sampled, cleaned; may refuse)."""
        p = self.params
        if self.label == "helix":
            pts = helix_points(p["radius"], p["pitch"], p["turns"], p["samples"])
            return clean_polyline(pts, "curve.samples")[0]
        if self.label == "bspline":
            pts = _bspline_sample(_key(p["control_points"]), p["degree"], p["samples"])[0]
            return clean_polyline(pts, "curve.samples")[0]
        if self.label == "joined":
            return clean_polyline(_joined_points(p), "curve.points")[0]
        maker = _polyline_points if self.label == "polyline" else _smooth_polyline_points
        given = clean_polyline(maker(p), "curve.points")[0]
        if p.get("samples") is None:
            return given
        return clean_polyline(resample_polyline(given, p["samples"]), "curve.points")[0]

    def tangents(self, points: np.ndarray) -> np.ndarray | None:
        """The exact unit chords the pipeline would pass with ``points`` (``curve_tangents``)."""
        p = self.params
        if self.label not in ("helix", "bspline") or len(points) != p["samples"] + 1:
            return None
        if self.label == "helix":
            return helix_chords(p["radius"], p["pitch"], p["turns"], p["samples"])
        return _bspline_sample(_key(p["control_points"]), p["degree"], p["samples"])[1]


def _key(control_points) -> tuple:
    return tuple(tuple(float(x) for x in c) for c in control_points)


@functools.lru_cache(maxsize=64)
def _bspline_sample(ctrl: tuple, degree: int, samples: int) -> tuple[np.ndarray, np.ndarray]:
    """Points and exact chords of a B-spline, as ``pipeline.sampled_curve`` makes them (the
    arc-length table once for both)."""
    u = bspline_parameters(np.asarray(ctrl), degree, samples)
    return bspline_evaluate(np.asarray(ctrl), degree, u), bspline_chords(
        np.asarray(ctrl), degree, u
    )


def _samples(draw, large_ok: bool) -> int:
    """Mostly small, sometimes medium, rarely large: the CI budget stays small."""
    size_class = draw(st.integers(0, 39))
    if size_class < 33 or not large_ok:
        return draw(st.integers(3, 40))
    if size_class < 39:
        return draw(st.integers(41, 200))
    return draw(st.integers(201, 2000))


@st.composite
def helices(draw, large_ok: bool = True) -> Curve:
    return Curve(
        "helix",
        {
            "radius": draw(st.floats(5, 200)),
            "pitch": draw(st.floats(-300, 300)),
            "turns": draw(st.floats(0.05, 3)),
            "samples": _samples(draw, large_ok),
        },
    )


@st.composite
def bsplines(draw, large_ok: bool = True) -> Curve:
    degree = draw(st.sampled_from([5, 3]))
    k = draw(st.integers(degree + 1, 12))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    if draw(st.integers(0, 3)) == 0:
        # a random walk: inflections and torsion of every sign, mostly refused
        ctrl = np.cumsum(rng.normal(0, draw(st.floats(5, 60)), (k, 3)), axis=0)
    else:
        # a perturbed rising spiral: curvature and torsion vary, seldom vanish
        angle = np.cumsum(rng.uniform(0.2, draw(st.floats(0.3, 1.4)), k))
        radius = draw(st.floats(20, 120)) * (1 + draw(st.floats(0, 0.5)) * rng.uniform(-1, 1, k))
        rise = np.cumsum(rng.uniform(draw(st.floats(-20, 5)), draw(st.floats(5, 40)), k))
        ctrl = np.column_stack([radius * np.cos(angle), radius * np.sin(angle), rise])
    return Curve(
        "bspline",
        {
            "degree": degree,
            "control_points": np.round(ctrl, 3).tolist(),
            "samples": _samples(draw, large_ok),
        },
    )


@st.composite
def polylines(draw, large_ok: bool = True) -> Curve:
    turn = draw(st.one_of(st.sampled_from([0.0, 1e-9, 1e-6, 0.05, 0.2, 0.5]), st.floats(0, 0.8)))
    return Curve(
        "polyline",
        {
            "segments": _samples(draw, large_ok),
            "seed": draw(st.integers(0, 2**32 - 1)),
            "length": draw(st.floats(1, 30)),
            "spread": draw(st.one_of(st.just(0.0), st.floats(1, 4))),
            "turn": turn,
            "twist": draw(st.floats(-0.6, 0.6)),
            "features": sorted(
                draw(st.sets(st.sampled_from(["straight_run", "kink", "inflection", "jump"])))
            ),
            "kink": draw(st.floats(1.0, 3.0)),
            "jump": draw(st.floats(-1.5, 1.5)),
            "scale": draw(st.sampled_from([1.0, 1.0, 1.0, 0.01, 100.0])),
            "offset": draw(st.sampled_from([[0.0, 0.0, 0.0], [250.0, -400.0, 90.0]])),
            "samples": _samples(draw, large_ok) if draw(st.booleans()) else None,
        },
    )


def curves(large_ok: bool = True):
    return st.one_of(
        polylines(large_ok=large_ok), bsplines(large_ok=large_ok), helices(large_ok=large_ok)
    )


# --- patterns -------------------------------------------------------------------------------


@dataclass(frozen=True)
class Design:
    curve: Curve
    kind: str
    fold_angle: float  # degrees
    side: int
    rel: dict  # sizes as fractions of the curve's size
    cells: tuple[int, int] = (1, 1)
    steps: int = 3


fractions = st.floats(-3.0, -0.3).map(lambda e: 10.0**e)  # 0.1 % to 50 % of the curve's size


@st.composite
def designs(draw, kinds=KINDS, large_ok: bool = True, curve=None) -> Design:
    kind = draw(st.sampled_from(kinds))
    fold = draw(st.one_of(st.floats(1.0, 179.0), st.sampled_from([1.0, 5.0, 90.0, 175.0, 179.0])))
    rel: dict = {}
    cells = (1, 1)
    if kind in ("strip", "zigzag"):
        rel["width"] = draw(fractions)
    if kind == "zigzag":
        rel["amplitude"] = draw(fractions) / 4
    if kind == "tessellation":
        rel["strips_left"] = draw(st.lists(fractions, min_size=1, max_size=4))
        rel["strips_right"] = draw(st.lists(fractions, min_size=1, max_size=3))
        rel["amplitude"] = draw(st.one_of(st.just(0.0), fractions.map(lambda f: f / 4)))
    if kind in ("cylinder", "cellular"):
        rel["width_a"], rel["width_b"] = draw(fractions), draw(fractions)
    if kind == "cellular":
        cells = (draw(st.integers(1, 3)), draw(st.integers(1, 3)))
    # cellular blocks and long motions cost the most: keep large curves to the cheap kinds
    heavy = kind in ("tessellation", "cylinder", "cellular")
    curve = draw(curve if curve is not None else curves(large_ok=large_ok and not heavy))
    return Design(
        curve, kind, fold, draw(st.sampled_from([1, -1])), rel, cells, draw(st.integers(3, 6))
    )


def build(design: Design, points: np.ndarray) -> Built:
    size = float(np.ptp(points, axis=0).max())
    r = {
        k: ([size * x for x in v] if isinstance(v, list) else size * v)
        for k, v in design.rel.items()
    }
    fold = math.radians(design.fold_angle)
    tangents = design.curve.tangents(points)
    if design.kind == "strip":
        cp, frames = build_strip(points, fold, r["width"], design.side, tangents=tangents)
        return Built(cp, frames)
    if design.kind == "zigzag":
        amplitude = r["amplitude"]
        return build_zigzag(points, fold, r["width"], design.side, amplitude, points, tangents)
    if design.kind == "tessellation":
        left, right, amplitude = r["strips_left"], r["strips_right"], r["amplitude"]
        return build_tessellation(points, fold, design.side, left, right, amplitude, tangents)
    cells = (1, 1) if design.kind == "cylinder" else design.cells
    a, b = r["width_a"], r["width_b"]
    return build_cellular(points, fold, design.side, cells, a, b, tangents)


# --- what every case must satisfy -------------------------------------------------------------

PATTERN_MODELS = {
    "strip": models.StripPattern,
    "zigzag": models.ZigzagPattern,
    "tessellation": models.TessellationPattern,
    "cylinder": models.CylinderPattern,
    "cellular": models.CellularPattern,
}
CURVE_MODELS = {
    "helix": models.HelixCurve,
    "polyline": models.PolylineCurve,
    "bspline": models.BsplineCurve,
    "smooth_polyline": models.PolylineCurve,
    "joined": models.PolylineCurve,
}


def assert_named_refusal(err: GeometryError, design: Design, n_points: int | None) -> None:
    """The refusal names a key the user can change for this design, and the vertex if any."""
    key = err.key
    section, _, name = key.partition(".")
    assert section in ("curve", "pattern"), f"refusal names no config key: {key!r}"
    model = CURVE_MODELS[design.curve.label] if section == "curve" else PATTERN_MODELS[design.kind]
    if name:
        assert name in model.model_fields, f"{key!r} is not a key of a {design.kind} design"
    assert err.message.strip(), "empty refusal message"
    assert not re.search(r"\b(nan|inf)\b", err.message, re.I), f"non-finite in: {err.message}"
    assert str(err).startswith(key)
    if err.vertex is not None:
        assert err.vertex >= 0
        if n_points is not None:
            assert err.vertex < n_points, f"vertex {err.vertex} off the curve"
        assert re.search(rf"\b{err.vertex}\b", err.message), f"vertex not named: {err.message}"


def roundoff_scale(cp) -> tuple[float, float]:
    """Model size (mm) and the factor by which its round-off is amplified (see the top)."""
    size = float(np.ptp(cp.vertices_3d, axis=0).max())
    return size, tolerance_scale(cp.vertices_2d, cp.vertices_3d[None], cp.faces)


def fold_and_measure(design: Design, built: Built) -> dict:
    """Fold the motion, write the FOLD document as JSON, and measure it as read back."""
    cp = built.cp
    sign = np.sign(cp.fold_angle[cp.driver_edge])
    angles = sign * np.radians(np.linspace(*MOTION_DEG, design.steps))
    folded = fold_structure(cp, angles)
    m = folded.motion
    for name, a in (
        ("crease pattern", cp.vertices_2d),
        ("designed state", cp.vertices_3d),
        ("fold angles", cp.fold_angle),
        ("motion", m.vertices),
        ("motion fold angles", m.fold_angle),
        ("closure", folded.closure_error),
    ):
        assert np.isfinite(a).all(), f"non-finite values in the {name}"
    motion = Motion(np.abs(m.driver_angle), m.vertices, m.fold_angle)
    text = json.dumps(fold_document(cp, motion, "case"), allow_nan=False)
    figures = fold_figures(json.loads(text), design.fold_angle)
    figures["max_closure_error_mm"] = float(folded.closure_error.max())
    figures.update(built.figures)
    return figures


def assert_exact(design: Design, points: np.ndarray, built: Built) -> None:
    cp = built.cp
    figures = fold_and_measure(design, built)  # first: the kinematics may still refuse
    topo = topology(cp.faces, cp.n_vertices)  # consistent orientation, manifold
    assert set(np.unique(cp.assignment)) <= {"M", "V", "B", "F"}
    assert set(cp.assignment[~topo.interior_edge]) <= {"B"}
    v = cp.vertices_2d[cp.faces]
    x, y = v[..., 0], v[..., 1]
    signed = np.sum(x * np.roll(y, -1, 1) - np.roll(x, -1, 1) * y, axis=1)
    assert (signed > 0).all(), "a face is not counter-clockwise in the crease pattern"
    if design.kind == "strip":
        assert np.array_equal(cp.vertices_3d[cp.curve_vertices[0]], points)
    size, amp = roundoff_scale(cp)
    note(f"size {size:.4g} mm, round-off amplification {amp:.3g}, figures {figures}")
    failures = []
    if figures["dof"] != 1:
        failures.append(f"numerical DOF {figures['dof']}")
    for key in TOLERANCES:
        if key not in figures:
            continue
        value = figures[key]
        assert math.isfinite(value), f"{key} is {value}"
        limit = ROUNDOFF * amp * (size if key.endswith("_mm") else 1.0)
        if key.endswith("_deg"):
            value = math.radians(value)
        if not value <= limit:
            failures.append(f"{key} = {figures[key]:.3g} beyond round-off ({limit:.3g})")
    # never silent: every figure above the product's own tolerance is named in its warnings
    warned = "\n".join(tolerance_warnings(figures, size))
    for key, limit in figures["tolerances"].items():
        if key in figures and figures[key] > limit:
            assert key in warned
            event(f"product tolerance exceeded at round-off: {key}")
    assert not failures, "; ".join(failures)


def check_design(design: Design) -> None:
    note(repr(design))
    points = None
    with np.errstate(all="ignore"):  # the product silences what it handles; NaNs are caught below
        try:
            points = design.curve.points()
            built = build(design, points)
        except GeometryError as err:
            event(f"refused: {err.key}")
            assert_named_refusal(err, design, None if points is None else len(points))
            return
        try:
            assert_exact(design, points, built)
        except KinematicsError as err:
            # the geometry builds exact mechanisms: only round-off explains a refusal here
            refusal = kinematics_refusal(built.cp, err)
            event(f"refused by the kinematics: {refusal.key}")
            assert "fabgen bug" not in refusal.message, refusal.message
            if err.vertex is not None:
                assert 0 <= err.vertex < built.cp.n_vertices
            return
    event(f"built: {design.kind}")


# --- the properties ---------------------------------------------------------------------------

LARGE_BSPLINE = Curve(
    "bspline",
    {
        "degree": 5,
        "control_points": [
            [80, 0, 0],
            [60, 60, 10],
            [-10, 75, 20],
            [-60, 30, 40],
            [-45, -35, 55],
            [10, -50, 75],
            [40, -10, 90],
        ],
        "samples": 2000,
    },
)
LARGE_POLYLINE = Curve(
    "smooth_polyline", {"segments": 2000, "length": 0.5, "turn": 0.01, "twist": 0.004}
)
LARGE_HELIX = Curve("helix", {"radius": 60, "pitch": 40, "turns": 1, "samples": 400})


@settings(max_examples=90 * SCALE)
@given(designs())
@example(Design(LARGE_BSPLINE, "strip", 70.0, 1, {"width": 0.05}))
@example(Design(LARGE_POLYLINE, "zigzag", 90.0, -1, {"width": 0.008, "amplitude": 0.002}))
@example(Design(LARGE_HELIX, "cellular", 100.0, 1, {"width_a": 0.03, "width_b": 0.02}, (2, 2)))
def test_every_design_is_exact_or_refused_by_name(design):
    check_design(design)


def _strict(design: Design, points: np.ndarray) -> None:
    """The design must build, and exactly."""
    with np.errstate(all="ignore"):
        try:
            built = build(design, points)
        except GeometryError as err:
            pytest.fail(f"refused although a refusal said it would work: {err}")
        assert_exact(design, points, built)


@settings(max_examples=40 * SCALE)
@given(designs(kinds=("strip",), large_ok=False))
def test_what_a_strip_refusal_says_works_does_work(design):
    follow_strip_refusal(design)


def follow_strip_refusal(design: Design) -> None:
    """Refused for its width: the largest width the message gives builds, or where it says
    no width works, the widest convex one is a sliver. Refused for its fold angle: the first
    (or the nearest) fold angle the message says works builds."""
    note(repr(design))
    with np.errstate(all="ignore"):
        try:
            points = design.curve.points()
        except GeometryError as err:  # the curve itself (repeated points): no strip advice
            assert_named_refusal(err, design, None)
            event("curve refused")
            return
        try:
            build(design, points)
            return
        except GeometryError as err:
            refusal = err
    size = float(np.ptp(points, axis=0).max())
    if refusal.key == "pattern.width" and refusal.message.startswith("the thinnest panel"):
        event("width refusal: a sliver at the width asked for")  # it gives no figure to try
    elif refusal.key == "pattern.width" and "no width works" in refusal.message:
        # the widest convex strip is a sliver, and narrower ones are thinner still
        found = re.search(
            r"at ([0-9.e+-]+) mm, the widest whose panels are convex", refusal.message
        )
        assert found, refusal.message
        event("width refusal: no width works")
        widest = {"width": float(found[1]) / size}
        with np.errstate(all="ignore"), pytest.raises(GeometryError, match="thinner|origin"):
            build(Design(design.curve, "strip", design.fold_angle, design.side, widest), points)
    elif refusal.key == "pattern.width":
        found = re.search(r"largest width that works is ([0-9.e+-]+) mm", refusal.message)
        assert found, refusal.message
        largest = float(found[1])
        assert 0 < largest < design.rel["width"] * size, refusal.message
        event("width refusal followed")
        smaller = {"width": largest / size}
        _strict(Design(design.curve, "strip", design.fold_angle, design.side, smaller), points)
    elif refusal.key == "pattern.fold_angle":
        found = re.search(
            r"fold angles that work: ([0-9]+)|the nearest: ([0-9]+) degrees", refusal.message
        )
        if found is None:
            assert "no fold angle works" in refusal.message, refusal.message
            return
        angle = float(found[1] or found[2])
        event("fold angle refusal followed")
        _strict(Design(design.curve, "strip", angle, design.side, design.rel), points)
    else:  # the curve: too far out for its size, or a segment too short for its panel
        assert_named_refusal(refusal, design, len(points))
        event(f"refusal of {refusal.key}")


# --- through make(): report.json tells the truth ---------------------------------------------


def _yaml_number(x: float) -> str:
    return repr(float(x))


def _config_text(design: Design, points: np.ndarray) -> str:
    size = float(np.ptp(points, axis=0).max())
    lines = ["name: case", "curve:", "  type: polyline", "  points:"]
    lines += [f"    - [{', '.join(_yaml_number(c) for c in p)}]" for p in points]
    lines += ["pattern:", f"  type: {design.kind}", f"  fold_angle: {design.fold_angle!r}"]
    lines.append(f"  side: {design.side}")
    for key, value in design.rel.items():
        if isinstance(value, list):
            lines.append(f"  {key}: [{', '.join(_yaml_number(size * v) for v in value)}]")
        else:
            lines.append(f"  {key}: {_yaml_number(size * value)}")
    if design.kind == "cellular":
        lines.append(f"  cells: [{design.cells[0]}, {design.cells[1]}]")
    lines += ["motion:", f"  steps: {design.steps}"]
    return "\n".join(lines) + "\n"


@settings(max_examples=25 * SCALE)
@given(designs(large_ok=False))
def test_make_reports_every_failed_check(tmp_path_factory, design):
    """Through the command line: exit 0 with a report.json that names every figure above its
    tolerance, or exit 2 with ``file:line: key: message``; never anything else."""
    with np.errstate(all="ignore"):
        try:
            points = design.curve.points()
        except GeometryError:
            return
    folder = tmp_path_factory.mktemp("make")
    config = folder / "case.yaml"
    config.write_text(_config_text(design, points), encoding="utf-8")
    out = folder / "out"
    err = io.StringIO()
    with (
        contextlib.redirect_stderr(err),
        contextlib.redirect_stdout(io.StringIO()),
        np.errstate(all="ignore"),
    ):
        status = main(["make", str(config), "-o", str(out), "--formats", "fold,svg,json", "-q"])
    stderr = err.getvalue()
    note(stderr)
    assert "Traceback" not in stderr
    assert status in (0, 2), stderr  # main() reports a crash as exit 1, "internal error"
    if status == 2:
        assert not out.exists() or not any(out.iterdir()), "a refusal wrote files"
        try:
            with np.errstate(all="ignore"):
                build_plan(load_config(config))
        except GeometryError:
            key = r"(curve|pattern)[.\w]*( \(not in the file[^)]*\))?"
            assert re.match(rf"{re.escape(str(config))}:\d+: {key}: ", stderr), stderr
        else:
            pytest.fail(f"exit 2 but the design builds: {stderr}")
        return
    report = json.loads((out / "report.json").read_text(encoding="utf-8"))
    fold = json.loads((out / "case.fold").read_text(encoding="utf-8"))
    ET.parse(out / "case_cp.svg")
    for key, value in report.items():
        if isinstance(value, float):
            assert math.isfinite(value), f"report.json {key} = {value}"
    assert isinstance(report["checks_passed"], bool)
    warnings = "\n".join(report["warnings"])
    size = float(np.ptp(np.asarray(fold["file_frames"][0]["vertices_coords"]), axis=0).max())
    limits = report["tolerances"]
    for key, tol in TOLERANCES.items():  # scaled to the model, never below round-off
        assert limits[key] >= tol * (size if key.endswith("_mm") else 1.0) * (1 - 1e-12)
    failed = [key for key in TOLERANCES if key in report and not report[key] <= limits[key]]
    for key in failed:
        assert key in warnings, f"{key} failed but the warnings do not say so: {warnings}"
    if report["dof"] != 1:
        failed.append("DOF")
        assert "DOF" in warnings, warnings
    assert report["checks_passed"] is not bool(failed), (failed, warnings)
    event("make: checks passed" if report["checks_passed"] else "make: checks failed, and said so")


# --- the thin limit: thick panels collide only where the surface does -----------------------


def _smallest_height(cp) -> float:
    """The smallest panel height, mm: area over the longest side or diagonal."""
    v = cp.vertices_2d[cp.faces]
    x, y = v[..., 0], v[..., 1]
    area = 0.5 * np.abs(np.sum(x * np.roll(y, -1, 1) - np.roll(x, -1, 1) * y, axis=1))
    chords = [np.linalg.norm(v[:, i] - v[:, j], axis=1) for i, j in ((0, 1), (1, 2), (2, 3),
              (3, 0), (0, 2), (1, 3))]  # fmt: skip
    return float((area / np.max(chords, axis=0)).min())


def _point_triangle(p: np.ndarray, tri: np.ndarray) -> np.ndarray:
    """Distances ``(k,)`` of points ``(k, 3)`` to triangles ``(k, 3, 3)``."""
    a, b, c = tri[:, 0], tri[:, 1], tri[:, 2]
    n = np.cross(b - a, c - a)
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    h = np.einsum("ki,ki->k", p - a, n)
    q = p - h[:, None] * n  # the foot in the plane: inside, the distance is |h|
    inside = np.ones(len(p), dtype=bool)
    for u, w in ((a, b), (b, c), (c, a)):
        inside &= np.einsum("ki,ki->k", np.cross(w - u, q - u), n) >= 0
    edges = [_segment_segment(p, p, u, w) for u, w in ((a, b), (b, c), (c, a))]
    return np.where(inside, np.abs(h), np.min(edges, axis=0))


def _segment_segment(p0, p1, q0, q1) -> np.ndarray:
    """Distances ``(k,)`` between segments ``p0 p1`` and ``q0 q1`` (``(k, 3)`` each)."""
    d1, d2, r = p1 - p0, q1 - q0, p0 - q0
    a, e = np.einsum("ki,ki->k", d1, d1), np.einsum("ki,ki->k", d2, d2)
    b, c, f = (np.einsum("ki,ki->k", d1, d2), np.einsum("ki,ki->k", d1, r),
               np.einsum("ki,ki->k", d2, r))  # fmt: skip
    denom = a * e - b * b
    with np.errstate(all="ignore"):
        s = np.where(denom > 1e-30 * np.maximum(a * e, 1e-300), (b * f - c * e) / denom, 0.0)
        s = np.clip(np.where(a > 0, s, 0.0), 0, 1)
        t = np.where(e > 0, (b * s + f) / e, 0.0)
        t_c = np.clip(t, 0, 1)
        s = np.where(t != t_c, np.clip(np.where(a > 0, (b * t_c - c) / a, 0.0), 0, 1), s)
    return np.linalg.norm(p0 + s[:, None] * d1 - q0 - t_c[:, None] * d2, axis=1)


def _crosses(p0, p1, tri) -> np.ndarray:
    """``(k,) bool``: segment ``p0 p1`` passes through triangle ``tri`` (Moller-Trumbore)."""
    a, b, c = tri[:, 0], tri[:, 1], tri[:, 2]
    d, e1, e2 = p1 - p0, b - a, c - a
    pv = np.cross(d, e2)
    det = np.einsum("ki,ki->k", e1, pv)
    with np.errstate(all="ignore"):
        inv = 1 / det
        tv = p0 - a
        u = np.einsum("ki,ki->k", tv, pv) * inv
        qv = np.cross(tv, e1)
        v = np.einsum("ki,ki->k", d, qv) * inv
        s = np.einsum("ki,ki->k", e2, qv) * inv
        return (np.abs(det) > 0) & (u >= 0) & (v >= 0) & (u + v <= 1) & (s >= 0) & (s <= 1)


def test_quad_distances_bound_the_sampled_ones():
    """The distance helper against dense samples of random quads (planar, convex)."""
    rng = np.random.default_rng(3)
    k = 40
    corners = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], float) + rng.uniform(
        -0.2, 0.2, (k, 2, 4, 2)
    )
    quads = np.concatenate([corners, np.zeros((k, 2, 4, 1))], axis=-1)
    for i in range(2):  # a random rigid motion each, so some cross and some do not
        q, _ = np.linalg.qr(rng.normal(size=(k, 3, 3)))
        quads[:, i] = quads[:, i] @ q + rng.uniform(-1, 1, (k, 1, 3))
    got = quad_distances(quads[:, 0], quads[:, 1])
    u = np.linspace(0, 1, 41)
    uu, vv = [x.ravel() for x in np.meshgrid(u, u)]
    w = np.stack([(1 - uu) * (1 - vv), uu * (1 - vv), uu * vv, (1 - uu) * vv], axis=1)
    for n in range(k):
        pa, pb = w @ quads[n, 0], w @ quads[n, 1]
        sampled = np.linalg.norm(pa[:, None] - pb[None], axis=-1).min()
        assert got[n] <= sampled + 1e-12
        assert got[n] >= sampled - 0.1  # the samples are 1/40 of a side apart
    assert (got == 0).any() and (got > 0).any()


def quad_distances(quads_a: np.ndarray, quads_b: np.ndarray) -> np.ndarray:
    """Distances ``(k,)`` between planar convex quads ``(k, 4, 3)`` (0 where they cross):
    the nearest points of two disjoint convex polygons are a corner and a face, or two
    sides."""
    tris = ((0, 1, 2), (0, 2, 3))
    best = np.full(len(quads_a), np.inf)
    for p, q in ((quads_a, quads_b), (quads_b, quads_a)):
        for tri in tris:
            t = q[:, tri]
            for i in range(4):
                best = np.minimum(best, _point_triangle(p[:, i], t))
                crossing = _crosses(p[:, i], p[:, (i + 1) % 4], t)
                best = np.where(crossing, 0.0, best)
    for i in range(4):
        for j in range(4):
            seg = _segment_segment(
                quads_a[:, i], quads_a[:, (i + 1) % 4], quads_b[:, j], quads_b[:, (j + 1) % 4]
            )
            best = np.minimum(best, seg)
    return best


#: Panels this many times thinner than the smallest panel: the thin limit, and ten times it.
THIN = (1e-3, 1e-2)


@st.composite
def plain_designs(draw, kind: str) -> Design:
    """Designs of one kind on helices of moderate shape, which mostly build (the thin limit
    needs built designs; :func:`designs` tries the refusals)."""
    curve = Curve(
        "helix",
        {
            "radius": draw(st.floats(30, 120)),
            "pitch": draw(st.floats(-150, 150)),
            "turns": draw(st.floats(0.2, 0.8)),
            "samples": draw(st.integers(12, 30)),
        },
    )
    width = st.floats(0.02, 0.1)
    rel: dict = {}
    if kind in ("strip", "zigzag"):
        rel["width"] = draw(width)
    if kind == "zigzag":
        rel["amplitude"] = rel["width"] * draw(st.floats(0.1, 0.5))
    if kind == "tessellation":
        rel["strips_left"] = draw(st.lists(width, min_size=1, max_size=3))
        rel["strips_right"] = draw(st.lists(width, min_size=1, max_size=3))
        rel["amplitude"] = 0.0
    if kind in ("cylinder", "cellular"):
        rel["width_a"], rel["width_b"] = draw(width), draw(width)
    cells = (draw(st.integers(1, 3)), draw(st.integers(1, 3))) if kind == "cellular" else (1, 1)
    fold = draw(st.floats(20, 160))
    return Design(curve, kind, fold, draw(st.sampled_from([1, -1])), rel, cells, 3)


@pytest.mark.parametrize("kind", KINDS)
@settings(max_examples=5 * SCALE)
@given(data=st.data())
def test_thin_panels_collide_only_where_the_surface_meets_itself(kind, data):
    """Issue 14, item 7. With panels 1e-3 of the smallest panel's height, the designed state
    (and every state up to the trim fold) is collision-free wherever the zero-thickness
    surface keeps clear of itself: every pair that collides has faces within twice the
    thickness (a panel lies within its thickness of its face), and no crease is folded past
    its trim; panels of two sheets meeting along a glue line do not collide at all from the
    flattest fold their glue sides are cut for to the trim fold. Ten times thicker, the
    collision-free states are a subset (the thinner panels lie inside the thicker ones and
    are trimmed for at least the same folds): the range grows as the thickness shrinks."""
    check_thin_limit(
        data.draw(st.one_of(plain_designs(kind), designs(kinds=(kind,), large_ok=False)))
    )


def check_thin_limit(design: Design) -> None:
    """The thin-limit claims on one design (see the property above)."""
    from fabgen.fabrication.interference import panel_pairs, sweep
    from fabgen.fabrication.made import made_panels
    from fabgen.fabrication.panels import face_transforms
    from fabgen.geometry.weld import glued_vertices

    note(repr(design))
    with np.errstate(all="ignore"):
        try:
            points = design.curve.points()
            cp = build(design, points).cp
            sign = np.sign(cp.fold_angle[cp.driver_edge])
            angles = np.radians(np.linspace(*MOTION_DEG, 4))
            folded = fold_structure(cp, sign * angles)
            motion = folded.motion
        except (GeometryError, KinematicsError) as err:
            event(f"refused: {type(err).__name__}")
            return
    designed = abs(float(cp.fold_angle[cp.driver_edge]))
    at = np.concatenate([[designed], angles])
    states = np.concatenate([cp.vertices_3d[None], motion.vertices])
    rho = np.concatenate([cp.fold_angle[None], motion.fold_angle])
    rot, tr = face_transforms(cp.vertices_2d, cp.faces, states)
    h = _smallest_height(cp)
    size = float(np.ptp(cp.vertices_3d, axis=0).max())
    free = []
    for k, factor in enumerate(THIN):
        thickness = factor * h
        reach = max(math.radians(170), designed)  # trimmed for the design at least
        with np.errstate(all="ignore"):
            panels, cap = made_panels(cp, thickness, 0.0, reach, math.radians(0.5))
        # volumes far below a panel's, yet above what the motion's round-off can make: glued
        # or closing vertices off by delta (glue gap, closure error) move a panel that much
        # into its neighbour, over at most its face area (on slivers a 1e-11 mm glue gap
        # made 1e-16 mm^3 over a face 1e-5 mm thick)
        delta = max(float(np.max(folded.glue_gap)), float(np.max(folded.closure_error)))
        v2 = cp.vertices_2d[cp.faces]
        area = (
            0.5
            * np.abs(
                np.sum(
                    v2[..., 0] * np.roll(v2[..., 1], -1, 1)
                    - np.roll(v2[..., 0], -1, 1) * v2[..., 1],
                    1,
                )
            ).max()
        )
        tol = 1e-3 * thickness**3 + 10 * delta * area
        result = sweep(panels, cp, rot, tr, at, designed_angle=designed, fold_angle=rho,
                       tol_volume=tol)  # fmt: skip
        free.append(~result.collides)
        if k > 0:
            continue
        assert cap >= designed - 1e-9, "thin panels are trimmed for the designed fold"
        # in every state up to the trim fold: no crease past its trim, and panels collide
        # only where their faces come within twice the thickness
        state = result.colliding_pairs[:, 0]
        hinge = result.hinge_collision & (at[state] <= cap + 1e-9)
        assert not hinge.any(), f"a crease folded past its trim at {np.degrees(at[state[hinge]])}"
        # panels of two sheets meeting along a glue line never collide over the folds their
        # glue sides are cut for (down to the flattest the panels allow). Those meeting only
        # at a point are held to the rule for all pairs below: the tilt allowance is first
        # order (docs/thick_glued_panels.md; a helix sampled at 3 points over 2 turns had
        # such a pair overlap by 0.003 t^3 at 2 degrees)
        touching = panel_pairs(cp).touching
        canon = glued_vertices(cp.n_vertices, cp.glue)[cp.faces]
        common = (canon[touching[:, 0], :, None] == canon[touching[:, 1], None, :]).sum((1, 2))
        across = cp.face_sheet[touching[:, 0]] != cp.face_sheet[touching[:, 1]]
        glued = touching[across & (common >= 2)]
        keys = set((glued[:, 0] * cp.n_faces + glued[:, 1]).tolist())
        low = panels.glue_low if np.isfinite(panels.glue_low) else designed
        inside = (at[state] >= low - 1e-9) & (at[state] <= cap + 1e-9)
        pair_keys = result.colliding_pairs[:, 1] * cp.n_faces + result.colliding_pairs[:, 2]
        hit = [k in keys for k in pair_keys[inside].tolist()]
        assert not any(hit), "glued panels collide over the folds they are cut for"
        if len(glued):
            event(f"glue sides cut down to {math.degrees(low):.0f} deg")
        over = ~result.hinge_collision
        if over.any():
            faces = result.colliding_pairs[over, 1:]
            quads = states[state[over][:, None, None], cp.faces[faces]]  # (k, 2, 4, 3)
            dist = quad_distances(quads[:, 0], quads[:, 1])
            assert dist.max() <= 2 * thickness * (1 + 1e-6) + 1e-9 * size, (
                f"panels {faces[np.argmax(dist)].tolist()} collide "
                f"{dist.max():.3g} mm apart on the surface (thickness {thickness:.3g} mm)"
            )
        if result.collides[0]:
            event("designed state: collisions only where the surface nearly meets itself")
        else:
            event("designed state collision-free")
    assert np.all(free[0] | ~free[1]), "a state free with thicker panels collides with thinner"


# --- pinned failures found by the properties (product bugs) ----------------------------------

#: Five points; the strip refuses it at every fold angle (its rulings cross the crease).
CROSSING = np.array([[58, -5, 4], [19, -45, 20], [-2, -71, 62], [43, -91, 29], [74, -82, 4]], float)
#: A turn, then an exactly straight run of three segments.
STRAIGHT_RUN = np.array(
    [[0, 0, 0], [30, 0, 5], [55, 15, 10], [70, 40, 15], [70, 60, 20], [70, 80, 25], [70, 100, 30]],
    float,
)


def _designed(kind: str, points: np.ndarray, fold: float, **sizes) -> Design:
    """A design on given points, sizes in mm (cellular blocks are 2 x 2)."""
    size = float(np.ptp(points, axis=0).max())
    rel = {
        k: ([x / size for x in v] if isinstance(v, list) else v / size) for k, v in sizes.items()
    }
    curve = Curve("polyline", {})  # only its label is used: the points are given
    return Design(curve, kind, fold, 1, rel, (2, 2))


def _check_points(design: Design, points: np.ndarray) -> None:
    """check_design, but on given points, and strict: a KinematicsError fails."""
    with np.errstate(all="ignore"):
        try:
            built = build(design, points)
        except GeometryError as err:
            assert_named_refusal(err, design, len(points))
            return
        assert_exact(design, points, built)


#: The same kind of curve as a B-spline with 3 samples: its tessellation was once built with the
#: designed crease at 180 degrees minus the fold angle asked for.
CROSSING_B = bspline_points(
    np.array(
        [
            [10.205, -12.778, 2.09],
            [7.366, -15.042, 1.013],
            [-2.734, -16.201, -3.314],
            [13.881, -15.072, -5.077],
            [12.474, -18.413, -10.352],
            [10.52, -16.003, -11.545],
        ]
    ),
    5,
    3,
)


@pytest.mark.parametrize(
    "kind, points, fold, sizes",
    [
        ("tessellation", CROSSING, 90.0, {"strips_left": [2.0], "strips_right": [2.0]}),
        ("cylinder", CROSSING, 12.0, {"width_a": 2.0, "width_b": 2.0}),
        ("tessellation", CROSSING_B, 30.0, {"strips_left": [1.5], "strips_right": [1.5]}),
    ],
    ids=["tessellation-KinematicsError", "cylinder-KinematicsError", "tessellation-folded-150"],
)
def test_rulings_that_cross_the_crease_are_refused_by_name(kind, points, fold, sizes):
    """Found here: lattice.lattice() tested the rulings' angle to the crease unsigned, so
    rulings crossing it passed (a non-developable pattern, then a KinematicsError naming no
    key; or a crease folded the wrong way). Fixed in 563deb1."""
    _check_points(_designed(kind, points, fold, amplitude=0.0, **sizes), points)


STRAIGHT_SIZES = [
    ("tessellation", {"strips_left": [2.0, 2.0], "strips_right": [2.0], "amplitude": 0.0}),
    ("cellular", {"width_a": 2.0, "width_b": 2.0}),
]


def _mirrored_at_the_end(points: np.ndarray) -> np.ndarray:
    """The polyline and its mirror image in the plane square to its last segment through its
    last point: an arch whose straight end run becomes a straight run inside."""
    d = (points[-1] - points[-2]) / np.linalg.norm(points[-1] - points[-2])
    back = points[-2::-1]
    return np.concatenate([points, back - 2 * ((back - points[-1]) @ d)[:, None] * d])


#: STRAIGHT_RUN and its mirror image: samples 3 to 9 on one line (straight at 4 to 8).
INNER_RUN = _mirrored_at_the_end(STRAIGHT_RUN)
#: Three straight arms of 10 mm segments, bent at samples 4 and 8 only, out of plane.
TWO_BENDS = np.cumsum(
    np.vstack([np.zeros(3), np.repeat([[10, 0, 0], [8, 6, 0], [0, 9.578, 2.873]], 4, axis=0)]),
    axis=0,
)


def _run_rulings_stay_flat(built: Built, points: np.ndarray) -> None:
    """On a straight run the rulings stay flat in every state of the motion (``k = 0``)."""
    cp = built.cp
    t = np.diff(points, axis=0)
    t /= np.linalg.norm(t, axis=1)[:, None]
    straight = np.nonzero(np.linalg.norm(np.diff(t, axis=0), axis=1) < 1e-13)[0] + 1
    assert len(straight)
    pos = np.full(cp.n_vertices, -1)  # sample index along its row, -1 off the listed rows
    for row in cp.curve_vertices:
        pos[row] = np.arange(len(row))
    pa, pb = pos[cp.edges].T
    across = (pa == pb) | (pa < 0) | (pb < 0)  # rows run along the curve, rulings across
    ruling = across & (np.isin(pa, straight) | np.isin(pb, straight))
    assert ruling.sum() >= len(straight)
    assert set(cp.assignment[ruling]) == {"F"}
    folded = fold_structure(cp, np.radians(np.linspace(10.0, 170.0, 5)))
    assert np.abs(folded.motion.fold_angle[:, ruling]).max() < 1e-9


@pytest.mark.parametrize(
    "points", [STRAIGHT_RUN, INNER_RUN, TWO_BENDS], ids=["at the end", "inside", "two bends"]
)
@pytest.mark.parametrize("kind, sizes", STRAIGHT_SIZES)
def test_a_straight_run_builds_exactly(kind, sizes, points):
    """Found here: an exactly straight run ended in 'vertex 18 asks a fold of edge 32 that its
    neighbours contradict' (the degree-4 relations there are ``0 = k * 0`` with ``k`` pure
    round-off, through which the coefficients were carried), then was refused by ``curve``.
    Now ``k`` at round-off is 0 and the motion comes through the rows: one DOF, exact."""
    design = _designed(kind, points, 90.0, **sizes)
    built = build(design, points)  # no refusal
    assert_exact(design, points, built)
    _run_rulings_stay_flat(built, points)


def test_a_resampled_straight_run_builds_exactly():
    """The run resampled (collinear to round-off, not bit for bit) builds too, and so does a
    strip on the same curve."""
    points = resample_polyline(STRAIGHT_RUN, 30)
    sizes = {"strips_left": [0.2], "strips_right": [0.2], "amplitude": 0.0}
    design = _designed("tessellation", points, 90.0, **sizes)
    built = build(design, points)
    assert_exact(design, points, built)
    _run_rulings_stay_flat(built, points)
    _check_points(_designed("strip", points, 90.0, width=4.0), points)


@pytest.mark.parametrize("kind, sizes", STRAIGHT_SIZES)
def test_a_nearly_straight_run_is_refused_by_name(kind, sizes):
    """A run turning by 1e-9 rad at each sample is neither straight (its rulings and degree-4
    ratios are set by round-off) nor bent enough to carry the motion: refused by ``curve``."""
    points = INNER_RUN.copy()
    points[4:6, 0] += [1e-8, -1e-8]
    design = _designed(kind, points, 90.0, **sizes)
    with pytest.raises(GeometryError) as refusal:
        build(design, points)
    assert_named_refusal(refusal.value, design, len(points))
    assert refusal.value.key == "curve"
    assert "nearly straight at samples 4 to 6" in refusal.value.message
    assert refusal.value.vertex == 4


@settings(max_examples=30 * SCALE)
@given(designs(kinds=("tessellation", "cylinder", "cellular"), curve=joined_polylines()))
def test_straight_runs_build_exactly_or_are_refused_by_name(design):
    """Curved parts joined by collinear runs of 1 to 10 samples: the trimmed strips build a
    verified one-DOF structure, or are refused by name (a KinematicsError fails)."""
    points = design.curve.points()
    with np.errstate(all="ignore"):
        try:
            built = build(design, points)
        except GeometryError as err:
            event(f"refused: {err.key}")
            assert_named_refusal(err, design, len(points))
            # the runs are exactly straight, the rest bends: neither is refused as straight
            assert not re.search(r"curve (is|runs( nearly)?) straight", err.message), err.message
            return
        assert_exact(design, points, built)
    event(f"built: {design.kind}")


@pytest.mark.parametrize(
    "kind, sizes",
    [
        ("tessellation", {"strips_left": [1.0, 1.0], "strips_right": [1.0], "amplitude": 0.0}),
        ("cellular", {"width_a": 1.0, "width_b": 1.0}),
    ],
)
def test_a_straight_curve_is_one_dof_or_refused(kind, sizes):
    """Found here: on a straight polyline the tessellation was built with DOF 2 and the
    cellular block with DOF 3 (each strip folds on its own), with only a warning."""
    line = np.column_stack([np.arange(10.0) * 5, np.zeros(10), np.zeros(10)])
    design = _designed(kind, line, 90.0, **sizes)
    with pytest.raises(GeometryError, match=r"^curve: the curve is straight \(samples 0 to 9"):
        build(design, line)


def _make_report(tmp_path: Path, text: str) -> dict:
    config = tmp_path / "case.yaml"
    config.write_text(text, encoding="utf-8")
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        status = main(["make", str(config), "-o", str(tmp_path / "out"), "--formats", "json", "-q"])
    assert status == 0, err.getvalue()
    return json.loads((tmp_path / "out" / "report.json").read_text(encoding="utf-8"))


def _thin_strip_document() -> tuple[dict, float]:
    """The FOLD document of a 1 mm strip on configs/helix_strip.yaml's helix, and its size."""
    cp, _ = build_strip(helix_points(60, 40, 1, 48), math.pi / 2, 1.0, 1)
    folded = fold_structure(cp, np.radians(np.linspace(2.0, 178.0, 4)))
    m = folded.motion
    doc = fold_document(cp, Motion(np.abs(m.driver_angle), m.vertices, m.fold_angle), "thin")
    return json.loads(json.dumps(doc)), float(np.ptp(cp.vertices_3d, axis=0).max())


@pytest.mark.parametrize(
    "where, figure",
    [
        ("folded", "max_angle_defect_deg"),
        ("folded", "max_isometry_error"),
        ("folded", "max_planarity_error_mm"),
        ("crease pattern", "max_kawasaki_error_deg"),
    ],
)
def test_a_wrong_figure_fails_the_scaled_tolerances(where, figure):
    """The tolerances grow with the panels' aspect, but a vertex moved by a millionth of the
    model's size (here 300 times the thinnest panel's height) still fails its check."""
    doc, size = _thin_strip_document()
    figures = fold_figures(doc, 90.0)
    assert tolerance_warnings(figures, size) == []
    scale = figures["tolerances"]["max_isometry_error"] / TOLERANCES["max_isometry_error"]
    assert scale > 1  # this strip is thinner than ASPECT_FREE allows for
    vertex = int(doc["fabgen:curve_vertices"][0][20])  # on the crease, mid-curve
    if where == "folded":
        coords = doc["file_frames"][1]["vertices_coords"]
        coords[vertex][2] += 1e-6 * size
    else:
        doc["vertices_coords"][vertex][1] += 1e-6 * size
    warned = "\n".join(tolerance_warnings(fold_figures(doc, 90.0), size))
    assert figure in warned, warned


def test_a_thin_strip_passes_its_checks(tmp_path):
    """Found here: with fixed 1e-9 tolerances a 1 mm strip on configs/helix_strip.yaml's helix
    reported max_angle_defect_deg 1.05e-09 and checks_passed false, at round-off amplified by
    size over width; the tolerances now scale with the panels' aspect."""
    text = (
        "curve: {type: helix, radius: 60, pitch: 40, turns: 1.0, samples: 48}\n"
        "pattern: {type: strip, fold_angle: 90, width: 1}\n"
    )
    report = _make_report(tmp_path, text)
    assert report["checks_passed"], report["warnings"]


@pytest.mark.parametrize("case", ["moved 100 m", "scaled 1:1000"])
def test_the_checks_do_not_depend_on_where_or_how_big(tmp_path, case):
    """Found here: configs/bspline_strip.yaml moved 100 m along x reported max_angle_defect_deg
    3e-09 and checks_passed false; a 0.2 mm cellular block failed too (its sheets are laid
    out at least 5 mm apart). The tolerances now scale with the distance from the origin and
    with the crease pattern's size over the thinnest panel."""
    ctrl = [[80, 0, 0], [60, 60, 10], [-10, 75, 20], [-60, 30, 40], [-45, -35, 55], [10, -50, 75]]
    if case == "moved 100 m":
        ctrl = [[x + 1e5, y, z] for x, y, z in ctrl + [[40, -10, 90]]]
        pattern = "{type: strip, fold_angle: 70, width: 12}"
    else:
        ctrl = [[x / 1000, y / 1000, z / 1000] for x, y, z in ctrl]
        pattern = "{type: cellular, fold_angle: 100, cells: [2, 2], width_a: 0.004, width_b: 0.004}"
    text = (
        f"curve: {{type: bspline, degree: 5, samples: 30, control_points: {ctrl}}}\n"
        f"pattern: {pattern}\n"
    )
    report = _make_report(tmp_path, text)
    assert report["checks_passed"], report["warnings"]


def test_the_dof_of_a_fine_thin_strip_is_one():
    """Found here: kinematics/dof.py counted eigenvalues of J^T J below 1e-12 of the largest
    as zero, but this strip's smallest genuine one is 2.6e-13 (its zeros are at 1e-17): DOF 3.
    The spectrum is now cut at its widest gap between round-off and 1e-12."""
    from fabgen.kinematics.dof import numerical_dof

    cp, _ = build_strip(helix_points(60, 40, 1, 1000), math.pi / 2, 0.1, 1)
    assert numerical_dof(cp.vertices_3d, cp.faces, cp.edges).dof == 1


def test_a_fine_thin_strip_with_a_free_flap_counts_two():
    """The scaled count still sees a genuine second DOF: a flap hinged on a border edge of a
    strip whose smallest genuine singular value (8e-7) is below the old threshold (1e-6)."""
    from fabgen.geometry.mesh import edges_of_faces
    from fabgen.kinematics.dof import numerical_dof

    cp, _ = build_strip(helix_points(60, 40, 1, 300), math.pi / 2, 0.05, 1)
    v, f = cp.vertices_3d, cp.faces
    strip = numerical_dof(v, f, cp.edges)
    assert strip.dof == 1 and strip.smallest_kept < 1e-6
    a, b = f[-1][2], f[-1][3]  # the last panel's border edge on the left
    out = v[b] - v[f[-1][0]]  # the flap lies in the panel's plane: a free flat hinge
    flap_v = np.vstack([v, v[a] + out, v[b] + out])
    flap_f = np.vstack([f, [b, a, len(v), len(v) + 1]])
    assert numerical_dof(flap_v, flap_f, edges_of_faces(flap_f)[0]).dof == 2


NEARLY_STRAIGHT = [[0, 0, 0], [10, 0, 0], [20, 1e-8, 0], [30, 3e-8, 0], [40, 6e-8, 0]]
STRIP_4MM = "pattern: {type: strip, width: 4}\n"


def test_a_nearly_straight_polyline_is_built_or_refused(tmp_path):
    """Found here: vertices turning by ~1e-9 rad made every seed rotation's cost NaN
    (``T . dT`` cancels to nothing), and ``ribbon._best_rotation`` crashed on an empty argmax."""
    text = f"curve: {{type: polyline, points: {NEARLY_STRAIGHT}}}\n{STRIP_4MM}"
    _make_report(tmp_path, text)


def test_a_nearly_straight_planar_polyline_is_exact(tmp_path):
    """Found here: at vertices turning by ~1e-9 rad the rulings, intersections of nearly
    coplanar planes, were accurate to eps / angle only (Kawasaki 2.4e-7 degrees); the right
    ruling is now the mirror image of the left (``vfold.v_rulings``)."""
    text = f"curve: {{type: polyline, points: {NEARLY_STRAIGHT[:4]}}}\n{STRIP_4MM}"
    report = _make_report(tmp_path, text)
    assert report["checks_passed"], report["warnings"]


FINE_BSPLINE = (
    "curve: {{type: bspline, degree: 5, samples: {samples}, control_points: [[80, 0, 0], "
    "[60, 60, 10], [-10, 75, 20], [-60, 30, 40], [-45, -35, 55], [10, -50, 75], [40, -10, 90]]}}\n"
    "pattern: {{type: strip, fold_angle: 70, width: 40}}\nmotion: {{steps: 2}}\n"
)
FINE_HELIX = (
    "curve: {{type: helix, radius: 20, pitch: 200, samples: {samples}}}\n"
    "pattern: {{type: strip, fold_angle: 90, width: 31}}\nmotion: {{steps: 2}}\n"
)


@pytest.mark.parametrize(
    "text, samples",
    [(FINE_HELIX, 400), (FINE_HELIX, 4000), (FINE_BSPLINE, 200), (FINE_BSPLINE, 8000)],
    ids=["helix-400", "helix-4000", "bspline-200", "bspline-8000"],
)
def test_finer_sampling_does_not_narrow_the_strip(tmp_path, text, samples):
    """Was a strict xfail: the differences of the rounded points of a finely sampled curve
    are off by eps times their distance from the origin, hundreds of times more than eps
    times the chord, and the exact discrete ribbon amplifies that like 1/turn^2: on the helix,
    rulings alternating by 4.8e-3 degrees at 4000 samples, so 31 mm no longer fitted
    (helix_strip.yaml's helix at 20000 samples refused 10 mm); on bspline_strip.yaml's spline
    the largest width fell from 42 mm to 18 mm at 8000 samples and 0.24 mm at 20000. The
    pipeline now takes the chords from curves.helix_chords and curves.bspline_chords."""
    report = _make_report(tmp_path, text.format(samples=samples))
    assert report["checks_passed"], report["warnings"]


def test_helix_chords_are_exact_to_round_off_of_the_parameter():
    """Against the chords of the same parameters' points in long double, on helices the test
    makes up: off by no more than the rounding of the parameter (eps t), where the rounded
    points' own chords are off by eps |p| over the chord, hundreds of times more."""
    if np.finfo(np.longdouble).eps >= np.finfo(float).eps:
        pytest.skip("no extended long double on this machine (CI has one)")
    rng = np.random.default_rng(3)
    for _ in range(20):
        r, pitch = rng.uniform(0.1, 500), rng.uniform(-500, 500)
        turns, samples = rng.uniform(0.1, 5), int(rng.integers(3, 5000))
        t = np.linspace(0.0, 2.0 * np.pi * turns, samples + 1).astype(np.longdouble)
        exact = np.diff(
            np.column_stack([r * np.cos(t), r * np.sin(t), pitch * t / (2 * np.pi)]), axis=0
        )
        exact /= np.linalg.norm(exact, axis=1)[:, None]
        chords = helix_chords(r, pitch, turns, samples)
        assert chords.shape == (samples, 3)
        error = float(np.abs(chords - exact).max())
        assert error < 8 * np.finfo(float).eps * (1.0 + float(t[-1])), error
        rounded = np.diff(helix_points(r, pitch, turns, samples), axis=0)
        rounded /= np.linalg.norm(rounded, axis=1)[:, None]
        if samples > 1000 * turns:  # fine sampling: the points' chords are far worse
            assert float(np.abs(rounded - exact).max()) > 10 * error


@pytest.mark.parametrize("degree", [2, 3, 5])
def test_bspline_chords_do_not_move_with_the_spline(degree):
    """A chord does not change when the spline is moved: bspline_chords of control points
    10^4 mm away agree with those at the origin to the rounding of the moved control points
    (eps |offset| over a control edge), where the moved points' own chords are off by eps
    |offset| over the far shorter chord; and they are the points' chords to that rounding."""
    rng = np.random.default_rng(degree)
    eps = np.finfo(float).eps
    for _ in range(5):
        ctrl = np.cumsum(rng.normal(0, 20, (int(rng.integers(degree + 1, 12)), 3)), axis=0)
        samples, offset = int(rng.integers(500, 6000)), rng.normal(0, 1e4, 3)
        u = bspline_parameters(ctrl, degree, samples)  # the same parameters for both
        chords = bspline_chords(ctrl, degree, u)
        moved = bspline_chords(ctrl + offset, degree, u)
        edge = np.linalg.norm(np.diff(ctrl, axis=0), axis=1).min()
        reach = float(np.abs(ctrl + offset).max())
        assert float(np.abs(moved - chords).max()) < 1e3 * eps * reach / edge
        points = bspline_evaluate(ctrl, degree, u)
        own = np.diff(points, axis=0)
        length = np.linalg.norm(own, axis=1)
        bound = 8 * eps * float(np.abs(points).max()) / length.min()
        assert float(np.abs(own / length[:, None] - chords).max()) < bound
        far = np.diff(bspline_evaluate(ctrl + offset, degree, u), axis=0)
        far /= np.linalg.norm(far, axis=1)[:, None]
        assert float(np.abs(far - chords).max()) > 10 * float(np.abs(moved - chords).max())


def test_a_tiny_zigzag_far_from_the_origin_is_exact_to_its_roundoff():
    """Found by the long run: a 0.06 mm zig-zag 470 mm from the origin (isometry 1.3e-7, the
    round-off of coordinates 7,500 times its size away), beyond the bound before that bound
    counted the distance; the product's scaled tolerances passed it."""
    curve = Curve(
        label="polyline",
        params={
            "segments": 38,
            "seed": 1,
            "length": 1.0,
            "spread": 0.0,
            "turn": 0.375,
            "twist": 0.0,
            "features": [],
            "kink": 1.0,
            "jump": 0.0,
            "scale": 0.01,
            "offset": [250.0, -400.0, 90.0],
            "samples": 4,
        },
    )
    rel = {"width": 0.01, "amplitude": 0.0003455930568394749}
    check_design(Design(curve, "zigzag", 114.0, 1, rel, (1, 1), 2))


def test_a_sliver_strip_folded_nearly_flat_has_one_dof():
    """Found by the long run: a 0.01 mm strip on a planar 7-sample circle of 2.5 turns, folded
    175 degrees, has panels 28,000 times thinner than the model and genuine singular values
    from 9e-7 up. Scaled by the tolerances' factor (the square of the thinness, 9e5) the DOF
    floor swallowed the 9e-7 one: DOF 2. The Jacobian differentiates once, so its round-off
    grows with the thinness itself (verify.dof_noise), not its square."""
    curve = Curve(label="helix", params={"radius": 5.0, "pitch": 0.0, "turns": 2.5, "samples": 7})
    design = Design(curve, "strip", 175.0, 1, {"width": 0.001}, (1, 1), 2)
    points = curve.points()
    with np.errstate(all="ignore"):
        assert_exact(design, points, build(design, points))


def test_a_cylinder_whose_strips_drift_to_slivers_is_refused():
    """Found by the long run: a cylinder on a 12-sample helix whose trimmed strips drift from
    6e-5 mm to 1840 mm wide: round-off amplified 1.6e12 times (tolerances of 1500 degrees),
    DOF 6. Patterns whose thinnest panel is over 1e5 times thinner than they are large are
    now refused, naming the width."""
    curve = Curve(label="helix", params={"radius": 5.0, "pitch": 9.0, "turns": 2.0, "samples": 12})
    design = Design(curve, "cylinder", 38.0, 1, {"width_a": 0.001, "width_b": 10**-0.5}, (1, 1), 2)
    points = curve.points()
    with pytest.raises(GeometryError, match="times thinner") as err:
        build(design, points)
    assert_named_refusal(err.value, design, len(points))
    assert err.value.key == "pattern.width_a"


def _tiny_far_strip(segments, seed, turn, offset, fold) -> Design:
    params = {"segments": segments, "seed": seed, "length": 1.0, "spread": 0.0, "turn": turn}
    params |= {"twist": 0.0, "features": [], "kink": 1.0, "jump": 0.0, "scale": 0.01}
    params |= {"offset": offset, "samples": 12 if turn == 0.0 else None}
    curve = Curve(label="polyline", params=params)
    return Design(curve, "strip", fold, 1, {"width": 0.001}, (1, 1), 2)


@pytest.mark.parametrize(
    "segments, seed, turn, fold",
    [(3, 0, 0.0, 1.0), (10, 2, 0.75, 179.0)],
    ids=["straight-1deg", "zigzag-179deg"],
)
def test_a_tiny_thin_strip_far_out_is_refused_by_name_and_exact_nearer(segments, seed, turn, fold):
    """Found by the long runs: 0.02 mm strips, thousands of times thinner than long, 500 mm
    from the origin: round-off 7e7 to 8e8 times a well-shaped strip's (tolerances of up to
    0.8 degrees), and genuine singular values (3e-7, 9.5e-7) within 15 times a mechanism's
    round-off there, so DOF 2. Such patterns are refused, naming the curve; at the origin the
    same strip is exact to its round-off with DOF 1."""
    far = _tiny_far_strip(segments, seed, turn, [250.0, -400.0, 90.0], fold)
    points = far.curve.points()
    with pytest.raises(GeometryError, match="from the origin") as err:
        build(far, points)
    assert_named_refusal(err.value, far, len(points))
    assert err.value.key == "curve"
    near = _tiny_far_strip(segments, seed, turn, [0.0, 0.0, 0.0], fold)
    points = near.curve.points()
    with np.errstate(all="ignore"):
        assert_exact(near, points, build(near, points))


def _sixth_run_polyline(**changed) -> Curve:
    params = {"segments": 3, "seed": 0, "length": 1.0, "spread": 0.0, "turn": 0.05}
    params |= {"twist": 0.5, "features": [], "kink": 1.0, "jump": 0.0, "scale": 1.0}
    params |= {"offset": [0.0, 0.0, 0.0], "samples": None}
    return Curve(label="polyline", params=params | changed)


@pytest.mark.parametrize(
    "curve, fold, width, says",
    [
        (
            _sixth_run_polyline(segments=15, seed=170225, spread=2.3125, twist=-0.4375),
            168.0,
            0.1,
            "the largest width that works is 0.00183 mm",
        ),
        (
            _sixth_run_polyline(segments=9, spread=3.0, twist=0.375),
            127.0,
            0.1,
            "no width works at this fold angle: at 0.000368 mm",
        ),
        (
            _sixth_run_polyline(segments=5, length=3.0, spread=4.0, turn=0.5, twist=0.125),
            14.0,
            0.1,
            "the largest width that works is 0.0160 mm",
        ),
        (
            _sixth_run_polyline(turn=0.2, scale=0.01, offset=[250.0, -400.0, 90.0]),
            1.0,
            0.001,
            "at 64 to 179 degrees, but each of those is refused when built (at 64 degrees the "
            "pattern is",
        ),
    ],
    ids=["far-for-its-size", "over-1e5-thinner", "nearly-degenerate-panel", "tiny-far-out"],
)
def test_what_a_strip_refusal_advises_was_tried(curve, fold, width, says):
    """Found by the sixth long run: strip refusals advised what then failed. The widest
    convex width (2e-3 and 4e-4 mm on 29 and 38 mm polylines) was a sliver; just below it a
    panel degenerates toward a triangle (DOF 2 at a round-off 1.2e6 times a regular
    panel's); the first fold angle whose rulings clear the crease made a 0.02 mm strip 470
    mm out too thin for its distance. The advice now keeps 0.9 of the widest convex width
    and is built before it is given; where it fails, the message says so and why."""
    design = Design(curve, "strip", fold, 1, {"width": width})
    with pytest.raises(GeometryError) as err:
        build(design, curve.points())
    assert says in err.value.message, err.value.message
    follow_strip_refusal(design)


def test_a_strip_refusal_of_the_curve_itself_names_the_curve():
    """Found by the seventh long run: a circle sampled 4 times over 2 turns turns back on
    itself at vertex 1, so the curve is refused before any strip; the property test took
    every refusal for a strip's and crashed on it."""
    curve = Curve(label="helix", params={"radius": 5.0, "pitch": 0.0, "turns": 2.0, "samples": 4})
    design = Design(curve, "strip", 1.0, 1, {"width": 0.1})
    with pytest.raises(GeometryError, match="turns back on itself") as err:
        curve.points()
    assert err.value.key == "curve.samples"
    follow_strip_refusal(design)


@pytest.mark.parametrize("radius", [0.3, 5.0, 70.0, 900.0])
@pytest.mark.parametrize("samples, turns", [(3, 3.0), (4, 4.0), (5, 10.0), (6, 12.0)])
def test_a_circle_sampled_at_whole_turns_is_refused_for_its_samples(
    tmp_path, radius, samples, turns
):
    """Found by a long run of the make() property: a circle (pitch 0) of radius 5 sampled 3
    times over 3 turns puts every sample on one point, apart by round-off only (1e-15 mm). The
    curve passed as a 4e-15 mm polyline, and the width refusal blamed the panels. The samples
    are now taken as repeated, and the refusal names ``curve.samples`` on its line."""
    text = (
        "name: ring\ncurve:\n  type: helix\n"
        f"  radius: {radius!r}\n  pitch: 0\n  turns: {turns!r}\n  samples: {samples}\n"
        f"pattern:\n  type: strip\n  fold_angle: 1\n  width: {radius / 10!r}\n"
    )
    config = tmp_path / "ring.yaml"
    config.write_text(text, encoding="utf-8")
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        status = main(["make", str(config), "-o", str(tmp_path / "out"), "-q"])
    assert status == 2
    assert err.getvalue().startswith(f"{config}:7: curve.samples: needs at least 3 distinct")
    assert f"the other {samples} coincide with it" in err.getvalue()
    assert not (tmp_path / "out").exists()


def _thin_zigzag_nearly_flat(steps: int) -> tuple[Design, np.ndarray]:
    curve = Curve(
        label="helix", params={"radius": 91.0, "pitch": 151.0, "turns": 1.5, "samples": 201}
    )
    rel = {"width": 0.001, "amplitude": 0.007033729210641569}
    return Design(curve, "zigzag", 1.0, 1, rel, (1, 1), steps), curve.points()


def test_a_thin_zigzag_designed_nearly_flat_counts_its_dof_mid_fold(monkeypatch):
    """Found by the fifth long run: a 0.2 mm zig-zag strip on a 226 mm helix (402 panels),
    designed at a 1 degree fold, has no gap in its Jacobian's spectrum (genuine singular
    values from 3e-13 up in even steps: a long, thin sheet nearly flat), so no cut is right
    there: the dense SVD said DOF 5, and the sparse count, whose Lanczos vectors of J^T J
    cannot resolve singular values below 1e-8, said -4 (after 90 s). The Jacobian's count is
    now taken at the frame folded nearest 90 degrees, whose spectrum has a gap (0 to 7.5e-9);
    and the sparse count agrees with the dense one there. The fold-rate count
    (kinematics/dof_degree4.py), one unknown per vertex, has a clear gap at the designed
    state itself, and says the same."""
    design, points = _thin_zigzag_nearly_flat(3)
    built = build(design, points)
    with np.errstate(all="ignore"):
        assert_exact(design, points, built)
    figures = fold_and_measure(design, built)
    assert figures["dof"] == 1
    assert figures["dof_fold_angle_deg"] == pytest.approx(1.0, abs=1e-6)
    assert figures["dof_smallest_singular_value"] > 1e-4
    monkeypatch.setattr(verify, "degree4_dof", lambda *args: None)  # the Jacobian alone
    figures = fold_and_measure(design, built)
    assert figures["dof"] == 1
    assert figures["dof_fold_angle_deg"] == pytest.approx(90.0, abs=1e-6)
    assert 1e-9 < figures["dof_smallest_singular_value"] < 1e-8


def test_a_dof_that_no_written_state_determines_is_reported_as_such(monkeypatch):
    """The same zig-zag with only its nearly flat (2 degrees) and nearly folded (178 degrees)
    frames, counted by the Jacobian alone (as where the fold-rate count does not apply, on
    glued sheets): no state's spectrum has a gap, so the report says the DOF is undetermined
    (null) and warns, naming the key that adds frames, instead of printing a guess."""
    monkeypatch.setattr(verify, "degree4_dof", lambda *args: None)
    design, points = _thin_zigzag_nearly_flat(2)
    figures = fold_and_measure(design, build(design, points))
    assert figures["dof"] is None
    assert figures["dof_fold_angle_deg"] == pytest.approx(1.0, abs=1e-6)
    size = float(np.ptp(points, axis=0).max())
    warned = [w for w in tolerance_warnings(figures, size) if "DOF" in w]
    assert len(warned) == 1 and "cannot be told from round-off" in warned[0]
    assert "motion.steps" in warned[0]


def test_a_cellular_block_folded_one_degree_on_a_nearly_straight_curve_has_one_dof():
    """Found by the long run: a 1 x 2 cellular block at a 1 degree fold on a polyline that
    turns by 1e-5 rad, every figure at round-off, counted DOF 2. Its second smallest singular
    value is genuine, 1.2e-8 (the turn times the fold: nearly a second mechanism, as on a
    straight curve), but kinematics/dof.py counted every eigenvalue of J^T J below 1e-14 as
    zero. The singular values themselves are now cut, above a floor of 1e-13 times the
    Jacobian's round-off factor (verify.dof_noise)."""
    curve = Curve(
        label="polyline",
        params={
            "segments": 3,
            "seed": 0,
            "length": 1.0,
            "spread": 0.0,
            "turn": 1e-05,
            "twist": 0.0,
            "features": [],
            "kink": 1.0,
            "jump": 0.0,
            "scale": 1.0,
            "offset": [0.0, 0.0, 0.0],
            "samples": None,
        },
    )
    rel = {"width_a": 0.1, "width_b": 0.1}
    design = Design(curve, "cellular", 1.0, 1, rel, (1, 2), 2)
    points = curve.points()
    with np.errstate(all="ignore"):
        assert_exact(design, points, build(design, points))


def test_glued_slivers_in_the_thin_limit_meet_within_their_round_off():
    """Found by a run of the thin-limit property with random seeds: a cylinder of 0.01 mm
    walls on a 22-segment polyline, designed at 1 degree, 1e-5 mm panels. Panels of its two
    sheets overlapped by 1e-16 mm^3 (1e-11 mm deep) at 60 and 119 degrees, above the 1e-3 t^3
    tolerance: its glue gap is 1e-11 mm (the slivers amplify round-off), and glued panels that
    touch are moved into each other by that much. The tolerance now counts the motion's
    round-off (glue gap and closure error over a panel's face)."""
    curve = Curve(
        "polyline",
        {
            "segments": 22, "seed": 0, "length": 1.0, "spread": 0.0, "turn": 0.2,
            "twist": 0.0, "features": [], "kink": 1.0, "jump": 0.0, "scale": 1.0,
            "offset": [0.0, 0.0, 0.0], "samples": None,
        },
    )  # fmt: skip
    check_thin_limit(Design(curve, "cylinder", 1.0, 1, {"width_a": 0.001, "width_b": 0.001}))


def test_a_coarse_glued_block_in_the_thin_limit():
    """Found by the same run: a 1 x 2 block on a helix of 3 samples over 2 turns (ruling
    creases folded by tens of degrees), at a 169 degree fold. Two panels of different sheets
    sharing only a vertex overlap by 0.003 t^3 at 2 degrees: the tilt allowance is first
    order (docs/thick_glued_panels.md). Panels meeting along a glue line do not collide."""
    curve = Curve("helix", {"radius": 5.0, "pitch": 9.0, "turns": 2.0, "samples": 3})
    rel = {"width_a": 0.1, "width_b": 0.1}
    check_thin_limit(Design(curve, "cellular", 169.0, 1, rel, (1, 2)))
