"""The figures a design is summarised by: their names, meanings and which way is better.

A leaf module: the sweep file's checks name these figures without building anything.
"""

__all__ = ["FIGURE_DIRECTION", "FIGURE_HELP", "SUMMARY_FIGURES"]

#: What each figure of :meth:`Design.summary` is, with its unit.
FIGURE_HELP: dict[str, str] = {
    "panels": "number of panels",
    "dof": "degrees of freedom of the rigid panels (1 for a mechanism)",
    "checks_passed": "every check of the crease pattern and motion within its tolerance",
    "buildable": "the thick panels as made are free in the designed state and can be trimmed",
    "designed_collides": "the thick panels collide in the designed state",
    "free_from_deg": "least folded end of the collision-free range (driver fold, degrees)",
    "free_to_deg": "most folded end of the collision-free range (driver fold, degrees)",
    "free_range_deg": "width of the collision-free range (degrees)",
    "folded_extent_mm": "largest side of the panels' box, most folded free state (mm)",
    "folded_volume_cm3": "volume of the panels' box, most folded free state (cm^3)",
    "deployed_volume_cm3": "volume of the panels' box in the designed state (cm^3)",
    "packing_ratio": "deployed box volume over folded box volume",
    "sheets": "laser sheets needed",
    "largest_free_thickness_mm": "largest panel thickness free in the designed state (mm), "
    "where the configured one is not",
}

#: The figures of :meth:`Design.summary`, in order.
SUMMARY_FIGURES: tuple[str, ...] = tuple(FIGURE_HELP)

#: Which way a figure is better, where one is: "max", "min", or None.
FIGURE_DIRECTION: dict[str, str | None] = {
    "panels": None,
    "dof": None,
    "checks_passed": "max",
    "buildable": "max",
    "designed_collides": "min",
    "free_from_deg": "min",
    "free_to_deg": "max",
    "free_range_deg": "max",
    "folded_extent_mm": "min",
    "folded_volume_cm3": "min",
    "deployed_volume_cm3": None,
    "packing_ratio": "max",
    "sheets": "min",
    "largest_free_thickness_mm": "max",
}
