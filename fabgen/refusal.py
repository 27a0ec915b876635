"""A design refusal as the designer sees it: where in the file, where in space, a picture.

Every command that builds a config (``make``, ``check``, ``fix``, ``view``) turns a
:class:`~fabgen.geometry.errors.GeometryError` into a :class:`Refusal` here, so that they
all say the same thing the same way.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from fabgen.config import LoadedConfig
from fabgen.geometry.errors import GeometryError

__all__ = ["Refusal", "refusal_of"]


@dataclass(frozen=True)
class Refusal:
    """What a refused build tells the designer.

    Attributes:
        key: the config key to change (dotted path).
        message: what is wrong and what would work.
        text: ``file:line: key: message``, as the CLI prints it.
        details: further lines (where in space, which control points govern it).
        svg: the ``<name>_problem.svg`` picture, or None where the refusal has no place.
    """

    key: str
    message: str
    text: str
    details: list[str] = field(default_factory=list)
    svg: str | None = None


#: Refused keys that ``fabgen fix`` changes (fold angle, widths); a ruling refusal is on the
#: fold angle, and for B-splines and polylines fix moves the curve's points.
FIXABLE_KEYS = frozenset(
    {"pattern.fold_angle", "pattern.width", "pattern.strips_left", "pattern.strips_right",
     "pattern.width_a", "pattern.width_b"}
)  # fmt: skip


def _fix_hint(loaded: LoadedConfig, key: str) -> str:
    """The sentence that points to ``fabgen fix`` where it would help."""
    if key not in FIXABLE_KEYS:
        return ""
    return f". fabgen fix {loaded.path} writes the nearest design that builds"


def refusal_of(loaded: LoadedConfig, err: GeometryError) -> Refusal:
    """The :class:`Refusal` of a design the geometry (or the kinematics) refused."""
    key = getattr(err, "key", "")
    message = getattr(err, "message", str(err)) + _fix_hint(loaded, key)
    line = loaded.line_of(key) if key else None
    where = f"{loaded.path}:{line}" if line else f"{loaded.path}"
    if not key:
        return Refusal(key, message, f"{where}: {message}")
    default = "" if loaded.has_key(key) else " (not in the file, so its default was used)"
    return Refusal(key, message, f"{where}: {key}{default}: {message}")
