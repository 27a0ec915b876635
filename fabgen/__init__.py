"""fabgen: one-DOF rigid-foldable structures from space curves, and the files to make them.

The public Python API (the CLI and ``fabgen sweep`` are its clients)::

    import fabgen

    config = fabgen.load_config("configs/helix_strip.yaml")
    design = fabgen.build(fabgen.with_values(config, {"pattern.fold_angle": 60}))
    design.summary()["packing_ratio"]   # figures, the interference sweep included
    design.write("output/helix_60")     # every file, all or nothing

Names are imported on first use, so ``import fabgen`` stays light (no CAD kernel loaded).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from fabgen.lazy import lazy_names

__version__ = "0.1.0"

__all__ = [
    "SUMMARY_FIGURES",
    "ConfigError",
    "Design",
    "FabgenError",
    "GeometryError",
    "KinematicsError",
    "LoadedConfig",
    "__version__",
    "build",
    "config_from_dict",
    "config_hash",
    "evaluate",
    "load_config",
    "load_sweep",
    "make",
    "run_sweep",
    "with_values",
]

#: where each public name lives
_HOMES = {
    "SUMMARY_FIGURES": "fabgen.figures",
    "Design": "fabgen.api",
    "build": "fabgen.api",
    "evaluate": "fabgen.api",
    "make": "fabgen.api",
    "ConfigError": "fabgen.config",
    "LoadedConfig": "fabgen.config",
    "config_from_dict": "fabgen.config",
    "config_hash": "fabgen.config",
    "load_config": "fabgen.config",
    "load_sweep": "fabgen.config",
    "with_values": "fabgen.config",
    "FabgenError": "fabgen.errors",
    "GeometryError": "fabgen.geometry.errors",
    "KinematicsError": "fabgen.kinematics.degree4",
    "run_sweep": "fabgen.sweep",
}


__getattr__ = lazy_names(__name__, _HOMES)


def __dir__() -> list[str]:
    return sorted(__all__)


if TYPE_CHECKING:
    from fabgen.api import Design, build, evaluate, make
    from fabgen.config import (
        ConfigError,
        LoadedConfig,
        config_from_dict,
        config_hash,
        load_config,
        load_sweep,
        with_values,
    )
    from fabgen.errors import FabgenError
    from fabgen.figures import SUMMARY_FIGURES
    from fabgen.geometry.errors import GeometryError
    from fabgen.kinematics.degree4 import KinematicsError
    from fabgen.sweep import run_sweep
