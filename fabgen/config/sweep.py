"""Sweep files: many variants of one config, checked with file:line messages before any work.

A sweep file is YAML; every key but ``base`` and ``parameters`` is optional::

    name: fold_and_width        # default: the file's stem, made safe as config names are
    base: helix_strip.yaml      # a config file (relative to the sweep file), or an inline
                                #   mapping of config keys (checked with this file's lines)
    parameters:                 # dotted config keys (one of the base's curve, pattern, motion
                                #   or fabrication keys, `pattern.strips_left[1]` for one item
                                #   of a list), in this order in the CSV; each is
      pattern.fold_angle: {from: 40, to: 120, count: 9}  # a range: count values, linspace
                                #   (rounded to 12 digits; on a whole-number key, whole)
      pattern.width: [10, 14, 18]                        # a list of values (for a list key,
                                #   a list of lists)
      fabrication.thickness: {from: 1.0, to: 3.0}        # an interval: random and LHS only
    sampling: grid              # grid (default): every combination, in file order, the last
                                #   parameter varying fastest; or {method: random, count: 60,
                                #   seed: 1} or {method: latin_hypercube, count: 60, seed: 1}
                                #   (seed default 0): an interval is sampled continuously
                                #   (whole numbers when both ends are and the key is one), a
                                #   list or range gives one of its values
    objective: {maximize: packing_ratio}   # or {minimize: sheets}; ranks the feasible designs
    constraints:                # a design is feasible when it built and every constraint holds
      - {figure: buildable, equals: true}
      - {figure: sheets, at_most: 2}       # exactly one of at_least, at_most, equals
    plot: {x: {maximize: free_range_deg}, y: {maximize: packing_ratio}}  # a Pareto plot
    best: 3                     # make the best k feasible designs in full (0: none); without
                                #   an objective, the first k feasible in design order
    time_limit_s: 300           # per design
    scheduler: null             # or the address of a running Dask scheduler, tcp://host:8786
    workers: null               # local worker processes; default: one per core
    output: null                # the sweep folder; default output/<name> (from the cwd)

Figures (objective, constraints, plot) are the names in ``fabgen.figures.SUMMARY_FIGURES``.
A sweep has at most :data:`MAX_DESIGNS` designs, numbered from 0 in file order. ``load_sweep``
checks everything, including every design's config, and raises one ``ConfigError`` listing
every problem with the sweep file's line (a base file's own problems with its lines); a value
a config refuses is reported at its parameter's line with the first design that has it. The
same file always gives the same designs.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import BaseModel, BeforeValidator, ConfigDict, Field, ValidationError

from fabgen.config.errors import ConfigError, KeyPath, _line_for
from fabgen.config.loader import (
    LoadedConfig,
    _safe_stem,
    _sort,
    load_config,
    only_config_errors,
    read_mapping,
)
from fabgen.config.messages import _describe, _hint, _model_issues
from fabgen.config.models import NAME_PATTERN, _reject_empty
from fabgen.config.sweep_designs import (
    MAX_DESIGNS,
    Check,
    design_configs,
    parameter_axes,
    sampled_designs,
)
from fabgen.config.values import config_from_dict
from fabgen.figures import SUMMARY_FIGURES

__all__ = ["MAX_DESIGNS", "OPERATORS", "Constraint", "Goal", "SweepSpec", "load_sweep"]

#: The comparisons a constraint can make.
OPERATORS = ("at_least", "at_most", "equals")


@dataclass(frozen=True)
class Goal:
    """A figure to make large or small (the objective, or an axis of the plot).

    Attributes:
        figure: a name in ``fabgen.figures.SUMMARY_FIGURES``.
        maximize: True when larger is better.
    """

    figure: str
    maximize: bool


@dataclass(frozen=True)
class Constraint:
    """A condition on one figure that a feasible design meets.

    Attributes:
        figure: a name in ``fabgen.figures.SUMMARY_FIGURES``.
        op: how the figure compares with ``value``.
        value: the bound (a number) or the value to equal (a number or a bool).
    """

    figure: str
    op: Literal["at_least", "at_most", "equals"]
    value: float | bool | int

    def holds(self, figures: Mapping[str, Any]) -> bool:
        """Whether a design's figures meet the condition; False where the figure is None."""
        found = figures.get(self.figure)
        if found is None:
            return False
        if self.op == "at_least":
            return bool(found >= self.value)
        if self.op == "at_most":
            return bool(found <= self.value)
        return bool(found == self.value)


@dataclass(frozen=True, eq=False)  # eq=False: LoadedConfig holds numpy arrays
class SweepSpec:
    """A checked sweep file: its designs and their validated configs.

    Attributes:
        path: the sweep file.
        name: ``name``, or the file's stem made safe for file names.
        output_dir: absolute sweep folder.
        base: the config every design varies.
        parameters: the swept dotted keys, in file order.
        designs: each design's parameter values (key -> value, in ``parameters`` order).
        configs: each design's validated config, in design order.
        objective: what ranks feasible designs; None for none.
        constraints: what a feasible design meets.
        plot: the x and y axes of the Pareto plot; None for no plot.
        best: how many of the best feasible designs to make in full.
        time_limit_s: s, per design.
        scheduler: address of a Dask scheduler; None for a local cluster.
        workers: local worker processes; None for one per core.
    """

    path: Path
    name: str
    output_dir: Path
    base: LoadedConfig
    parameters: tuple[str, ...]
    designs: tuple[dict[str, Any], ...]
    configs: tuple[LoadedConfig, ...]
    objective: Goal | None
    constraints: tuple[Constraint, ...]
    plot: tuple[Goal, Goal] | None
    best: int
    time_limit_s: float
    scheduler: str | None
    workers: int | None


# --- the file's shape: pydantic models, worded by the config loader --------------------------


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False, strict=True, frozen=True)


class _GoalFile(_Strict):
    maximize: str | None = None
    minimize: str | None = None


class _ConstraintFile(_Strict):
    figure: str
    at_least: float | None = None  # strict: true is refused, not taken for 1
    at_most: float | None = None
    equals: Any = None  # a number or a bool: checked by hand (a union words its errors badly)


def _method_alone(value: Any) -> Any:
    # `sampling: grid` is short for `sampling: {method: grid}`.
    return {"method": value} if isinstance(value, str) else value


class _SamplingFile(_Strict):
    method: Literal["grid", "random", "latin_hypercube"] = "grid"
    count: int | None = Field(None, ge=1, le=MAX_DESIGNS)
    seed: int = Field(0, ge=0, le=2**63 - 1)


class _PlotFile(_Strict):
    x: _GoalFile
    y: _GoalFile


class _SweepFile(_Strict):
    name: str | None = Field(None, pattern=NAME_PATTERN, max_length=128)
    base: Any = None  # a path or a mapping; required, checked by hand
    parameters: Any = None  # dotted keys; required, checked by hand against the base
    sampling: Annotated[_SamplingFile, BeforeValidator(_method_alone)] = _SamplingFile()
    objective: _GoalFile | None = None
    constraints: list[_ConstraintFile] = []
    plot: _PlotFile | None = None
    best: int = Field(3, ge=0, le=MAX_DESIGNS)
    time_limit_s: float = Field(300.0, gt=0, le=1e6)
    scheduler: str | None = Field(None, min_length=1)
    workers: int | None = Field(None, ge=1, le=10_000)
    output: Annotated[Path, BeforeValidator(_reject_empty), Field(strict=False)] | None = None


# --- checking -------------------------------------------------------------------------------


def _figure_ok(check: Check, path: KeyPath, name: str) -> bool:
    figures = SUMMARY_FIGURES
    if name in figures:
        return True
    check.add(path, f"unknown figure {name!r}{_hint(name, figures)}; one of: {', '.join(figures)}")
    return False


def _goal(check: Check, path: KeyPath, goal: _GoalFile) -> Goal | None:
    given = [(k, v) for k, v in (("maximize", goal.maximize), ("minimize", goal.minimize)) if v]
    if len(given) != 1:
        found = "both" if given else "neither"
        check.add(
            path,
            f"give one of maximize or minimize, found {found}: e.g. {{maximize: packing_ratio}}",
        )
        return None
    ((way, figure),) = given
    if not _figure_ok(check, path + (way,), figure):
        return None
    return Goal(figure, way == "maximize")


def _constraint(check: Check, path: KeyPath, given: _ConstraintFile) -> Constraint | None:
    ops = [op for op in OPERATORS if getattr(given, op) is not None]
    ok = _figure_ok(check, path + ("figure",), given.figure)
    if len(ops) != 1:
        found = " and ".join(ops) if ops else "none"
        check.add(path, f"needs exactly one of {', '.join(OPERATORS)}; found {found}")
        return None
    value = getattr(given, ops[0])
    if ops[0] == "equals" and not (isinstance(value, int | float) and math.isfinite(value)):
        check.add(path + ("equals",), f"must be a number, true or false; found {_describe(value)}")
        return None
    return Constraint(given.figure, ops[0], value) if ok else None


def _base(check: Check, raw: Any, path: Path, name: str) -> LoadedConfig | None:
    """The base config; its problems join the sweep's (a base file's with its own lines)."""
    if raw is None:
        check.add(
            (),
            "required key 'base' is missing: a config file (relative to this file) "
            "or a mapping of config keys",
            key="base",
        )
        return None
    try:
        if isinstance(raw, str) and raw:
            target = Path(raw) if Path(raw).is_absolute() else path.parent / raw
            return load_config(target)
        if isinstance(raw, dict):
            inner = {p[1:]: n for p, n in check.lines.items() if p[:1] == ("base",)}
            return config_from_dict(
                raw, source=check.file, base_dir=path.parent, name=name, lines=inner
            )
    except ConfigError as exc:
        where = _line_for(("base",), check.lines)
        for issue in exc.issues:
            if issue.file == check.file:  # an inline base: its keys are under base
                key = f"base.{issue.key}" if issue.key else "base"
                issue = issue._replace(key=key, line=issue.line or where)
            check.issues.append(issue)
        return None
    check.add(
        ("base",),
        "expected a config file (relative to this file) or a mapping of "
        f"config keys, found {_describe(raw)}",
    )
    return None


def _model(check: Check, data: dict[str, Any]) -> tuple[_SweepFile, list[int], set[str]]:
    """The file's keys checked against ``_SweepFile``, a key with problems left out (only the
    bad items of ``constraints``); the index in the file of each constraint kept; the keys
    left out."""
    given = data.get("constraints")
    count = len(given) if isinstance(given, list) else 0
    try:
        return _SweepFile.model_validate(data), list(range(count)), set()
    except ValidationError as exc:
        check.issues.extend(_model_issues(exc, check.file, check.lines, root=_SweepFile))
        locs = [tuple(err["loc"]) for err in exc.errors() if err["loc"]]
    # Checked again without the bad keys, so that the rest is still checked further.
    bad = {str(loc[0]) for loc in locs}
    rest = {k: v for k, v in data.items() if k not in bad}
    keep = [
        i
        for i in range(count)
        if not any(loc[:2] in (("constraints",), ("constraints", i)) for loc in locs)
    ]
    if keep:
        rest["constraints"] = [given[i] for i in keep]  # type: ignore[index]
    return _SweepFile.model_validate(rest), keep, bad


def _read(path: Path, file: str) -> tuple[dict[str, Any], Check]:
    empty = "the file is empty; a sweep file needs base and parameters"
    data, tree, _ = read_mapping(path, file, empty, "'base:' and 'parameters:'")
    check = Check(file, tree.lines)
    check.issues.extend(tree.issues)
    return data, check


def _load(path: Path, file: str) -> SweepSpec:
    data, check = _read(path, file)
    model, places, bad = _model(check, data)
    name = model.name or _safe_stem(path.stem)
    base = _base(check, model.base, path, name)
    objective = _goal(check, ("objective",), model.objective) if model.objective else None
    constraints = [
        _constraint(check, ("constraints", i), c)
        for i, c in zip(places, model.constraints, strict=True)
    ]
    plot = None
    if model.plot is not None:
        x, y = (_goal(check, ("plot", a), getattr(model.plot, a)) for a in ("x", "y"))
        plot = (x, y) if x and y else None
    axes = parameter_axes(check, model.parameters, base)
    sampling = model.sampling
    designs = []
    if axes and "sampling" not in bad:  # a bad sampling left out would be taken for a grid
        designs = sampled_designs(check, axes, sampling.method, sampling.count, sampling.seed)
    configs = design_configs(check, base, designs) if designs and base is not None else []
    if check.issues:
        raise ConfigError(_sort(check.issues, file, len(check.issues)))
    assert base is not None and axes is not None
    output = model.output if model.output is not None else Path("output") / name
    return SweepSpec(
        path=path,
        name=name,
        output_dir=Path.cwd() / output,
        base=base,
        parameters=tuple(a.key for a in axes),
        designs=tuple(designs),
        configs=tuple(configs),
        objective=objective,
        constraints=tuple(c for c in constraints if c is not None),
        plot=plot,
        best=model.best,
        time_limit_s=model.time_limit_s,
        scheduler=model.scheduler,
        workers=model.workers,
    )


def load_sweep(path: str | Path) -> SweepSpec:
    """Load and check a sweep file, and validate the config of every design.

    Args:
        path: the YAML sweep file.

    Returns:
        The sweep: its designs in order, each with its validated config.

    Raises:
        ConfigError: listing every problem found; no other exception type escapes.
    """
    return only_config_errors(_load, path)
