# yaml-language-server: $schema=../fabgen/schema.json
# A Miura-like tessellation bent and twisted along a B-spline (seed 4.2).
name: bspline_tessellation
curve:
  type: bspline
  degree: 5
  control_points:
    - [80, 0, 0]
    - [60, 60, 10]
    - [-10, 75, 20]
    - [-60, 30, 40]
    - [-45, -35, 55]
    - [10, -50, 75]
  samples: 36
pattern:
  type: tessellation
  fold_angle: 90
  strips_left: [6, 6, 6]     # mm, balanced width of each strip left of the crease
  strips_right: [6, 6]
fabrication:
  thickness: 2   # mm: 3 mm board on these 6 mm strips cannot be trimmed for the 90 degree fold
