# yaml-language-server: $schema=../fabgen/schema.json
# A strip along a B-spline whose curvature and torsion both vary along the curve.
name: bspline_strip
curve:
  type: bspline
  degree: 5         # a cubic B-spline's torsion jumps at its knots; degree 5 keeps the rulings smooth
  control_points:
    - [80, 0, 0]
    - [60, 60, 10]
    - [-10, 75, 20]
    - [-60, 30, 40]
    - [-45, -35, 55]
    - [10, -50, 75]
    - [40, -10, 90]
  samples: 60
pattern:
  type: strip
  fold_angle: 70
  width: 12
motion:
  steps: 24
