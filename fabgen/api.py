"""The Python API: configs from files or data, designs built in memory, files written.

The CLI and the sweep are its clients::

    import fabgen

    config = fabgen.load_config("configs/helix_strip.yaml")
    design = fabgen.build(fabgen.with_values(config, {"pattern.fold_angle": 60}))
    print(design.summary()["packing_ratio"])
    design.write("output/helix_60")
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np

from fabgen.config import LoadedConfig, config_from_dict, load_config
from fabgen.design import FABRICATION_FORMATS, Fabricated, Plan
from fabgen.design import build as build_plan
from fabgen.errors import FabgenError
from fabgen.figures import FIGURE_DIRECTION, FIGURE_HELP, SUMMARY_FIGURES
from fabgen.geometry.mesh import CreasePattern
from fabgen.kinematics.motion import FoldedStates
from fabgen.timing import Progress

__all__ = [
    "FIGURE_DIRECTION",
    "ConfigLike",
    "FIGURE_HELP",
    "SUMMARY_FIGURES",
    "Design",
    "build",
    "evaluate",
    "make",
    "summary_figures",
]

ConfigLike = LoadedConfig | Mapping[str, Any] | str | Path


def _loaded(config: ConfigLike) -> LoadedConfig:
    if isinstance(config, LoadedConfig):
        return config
    if isinstance(config, (str, Path)):
        return load_config(config)
    return config_from_dict(config)


@contextmanager
def located(loaded: LoadedConfig) -> Iterator[None]:
    """Refusals raised inside get their ``location``: the config file and the line of
    their key, where the config came from a file that holds it."""
    try:
        yield
    except FabgenError as err:
        if err.location is None and loaded.lines:
            line = loaded.line_of(err.key) if err.key else None
            err.location = f"{loaded.path}:{line}" if line else str(loaded.path)
        raise


class Design:
    """A design built in memory: its curve, crease pattern and motion; no file written.

    What is computed on demand (checks, thick panels and their sweep) is kept, so
    :meth:`summary` then :meth:`write` does each stage once.
    """

    def __init__(self, plan: Plan) -> None:
        self.plan = plan

    @property
    def config(self) -> LoadedConfig:
        """The validated config it was built from."""
        return self.plan.loaded

    @property
    def crease_pattern(self) -> CreasePattern:
        """The crease pattern: flat vertices ``(n, 2)`` mm, designed state ``(n, 3)`` mm,
        faces, fold angles (rad) and sheets."""
        return self.plan.cp

    @property
    def motion(self) -> FoldedStates:
        """The one-DOF motion: ``motion.vertices`` ``(s, n, 3) float, mm`` per state."""
        return self.plan.folded

    @property
    def warnings(self) -> list[str]:
        return list(self.plan.warnings)

    def checks(self) -> dict[str, Any]:
        """The checks read back from the design's FOLD text: DOF, Kawasaki, isometry,
        planarity, closure and the rest, as in ``report.json``."""
        from fabgen.pipeline import fold_checks

        return dict(fold_checks(self.plan).figures)

    def fabricate(self) -> Fabricated:
        """The thick panels as made, swept for interference over the motion, and the verdict.

        Raises:
            GeometryError: the thick panels or sheets are refused (as ``make`` would).
        """
        from fabgen.pipeline import fabricated

        with located(self.config):
            return fabricated(self.plan)

    def summary(self) -> dict[str, Any]:
        """The figures of :data:`SUMMARY_FIGURES` (JSON-ready scalars; None where a figure
        does not exist, e.g. no collision-free range), fabrication included."""
        from fabgen.pipeline import fold_checks, report

        fab = self.fabricate()
        figures = report(self.plan, {**fold_checks(self.plan).figures, **fab.figures})
        layout = self.plan.fabrication.layout if self.plan.fabrication else None
        return summary_figures(figures, fab, None if layout is None else layout.n_sheets)

    def write(
        self,
        output_dir: str | Path | None = None,
        formats: list[str] | None = None,
        progress: Progress | None = None,
    ):
        """Write the design's files (default ``output.formats``) through the same staging
        as ``make``: all or nothing; returns the :class:`fabgen.pipeline.Result`."""
        from fabgen.pipeline import write

        out = None if output_dir is None else Path(output_dir)
        with located(self.config):
            return write(self.plan, out, progress, formats)


def build(config: ConfigLike, progress: Progress | None = None) -> Design:
    """Build a design in memory: curve, pattern, motion (``motion.steps`` states).

    Args:
        config: a :class:`LoadedConfig`, a config file's path, or the config as a mapping.

    Raises:
        FabgenError: the config or the design is refused (``ConfigError``,
            ``GeometryError``), with its key, message and location.
    """
    loaded = _loaded(config)
    # the pre-flight's refusals for every format make may write, the sheets included
    formats = sorted(set(loaded.config.output.formats) | FABRICATION_FORMATS)
    with located(loaded):
        return Design(build_plan(loaded, progress, formats))


def evaluate(config: ConfigLike) -> dict[str, Any]:
    """:meth:`Design.summary` of a config, built without writing a file.

    Raises:
        FabgenError: the config or the design is refused.
    """
    return build(config).summary()


def make(
    config: ConfigLike,
    output_dir: str | Path | None = None,
    formats: list[str] | None = None,
    progress: Progress | None = None,
):
    """Build a design and write its files, as ``fabgen make`` does.

    Returns:
        The :class:`fabgen.pipeline.Result`: folder, files, report.
    """
    from fabgen.pipeline import make as make_files

    out = None if output_dir is None else Path(output_dir)
    loaded = _loaded(config)
    with located(loaded):
        return make_files(loaded, out, progress, formats)


def summary_figures(
    report: Mapping[str, Any], fab: Fabricated, sheets: int | None
) -> dict[str, Any]:
    """The :data:`SUMMARY_FIGURES` of a design's report figures, sweep and sheet count."""
    f, checks = fab.figures, report
    free = f.get("collision_free_range_deg")
    folded = f.get("folded_extent_mm")
    folded_cm3 = f.get("folded_volume_cm3")
    deployed_cm3 = float(np.prod(fab.deployed_extent_mm) / 1000.0)
    out = {
        "panels": checks.get("panels"),
        "dof": checks.get("dof"),
        "checks_passed": checks.get("checks_passed"),
        "buildable": checks.get("buildable"),
        "designed_collides": f.get("designed_state_collides"),
        "free_from_deg": None if free is None else float(free[0]),
        "free_to_deg": None if free is None else float(free[1]),
        "free_range_deg": None if free is None else float(free[1] - free[0]),
        "folded_extent_mm": None if folded is None else float(max(folded)),
        "folded_volume_cm3": folded_cm3,
        "deployed_volume_cm3": deployed_cm3,
        "packing_ratio": deployed_cm3 / folded_cm3 if folded_cm3 else None,
        "sheets": sheets,
        "largest_free_thickness_mm": f.get("largest_collision_free_thickness_mm"),
    }
    return {k: out[k] for k in SUMMARY_FIGURES}
