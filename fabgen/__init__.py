"""fabgen: one-DOF rigid-foldable structures from space curves, and the files to make them."""

from __future__ import annotations

__all__ = ["__version__"]

__version__ = "0.1.0"
