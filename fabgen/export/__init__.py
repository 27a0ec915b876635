"""Writers for fabrication and documentation files (SVG, DXF, STL, ...)."""
