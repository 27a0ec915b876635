"""Config files: pydantic models of the schema and YAML loading with line numbers.

This package is the only place that reads YAML; everything else takes a ``LoadedConfig``.
"""

from __future__ import annotations

from fabgen.config.csv_points import MAX_CSV_BYTES, MAX_CSV_ROWS, read_points_csv
from fabgen.config.errors import MAX_ISSUES, ConfigError, ConfigIssue
from fabgen.config.loader import MAX_CONFIG_BYTES, LoadedConfig, load_config
from fabgen.config.models import (
    MAX_LENGTH_MM,
    MAX_SAMPLES,
    MIN_LENGTH_MM,
    BsplineCurve,
    CellularPattern,
    Config,
    CsvCurve,
    CurveSpec,
    CylinderPattern,
    FabricationConfig,
    HelixCurve,
    MotionConfig,
    OutputConfig,
    PatternSpec,
    PolylineCurve,
    StripPattern,
    TessellationPattern,
    ZigzagPattern,
)
from fabgen.config.sweep import SweepSpec, load_sweep
from fabgen.config.values import config_from_dict, config_hash, key_path, with_values

__all__ = [
    "MAX_CONFIG_BYTES",
    "MAX_CSV_BYTES",
    "MAX_CSV_ROWS",
    "MAX_ISSUES",
    "MAX_LENGTH_MM",
    "MAX_SAMPLES",
    "MIN_LENGTH_MM",
    "BsplineCurve",
    "Config",
    "ConfigError",
    "ConfigIssue",
    "CsvCurve",
    "CurveSpec",
    "HelixCurve",
    "LoadedConfig",
    "MotionConfig",
    "OutputConfig",
    "PatternSpec",
    "PolylineCurve",
    "StripPattern",
    "SweepSpec",
    "ZigzagPattern",
    "TessellationPattern",
    "CylinderPattern",
    "CellularPattern",
    "FabricationConfig",
    "config_from_dict",
    "config_hash",
    "key_path",
    "load_config",
    "load_sweep",
    "read_points_csv",
    "with_values",
]
