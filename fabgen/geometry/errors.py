"""The one exception geometry raises for a design it refuses to build."""

from __future__ import annotations

__all__ = ["GeometryError"]


class GeometryError(ValueError):
    """A design that cannot be built as configured.

    Args:
        key: the config key the user should change (dotted path, e.g. ``pattern.width``).
        message: what is wrong and what would work, for a designer.
        vertex: the crease-vertex index (along the curve) where it happens, if any.
    """

    def __init__(self, key: str, message: str, vertex: int | None = None) -> None:
        super().__init__(f"{key}: {message}")
        self.key = key
        self.message = message
        self.vertex = vertex
