# A wavy B-spline as a Miura-like tessellation: refused, as a designer's first try often is.
# README "The designer's loop" runs fabgen check, fix and view on it.
name: wavy_tessellation
curve:
  type: bspline
  control_points: [[0, 0, 0], [60, 40, 10], [120, -20, 30], [180, 30, 20], [240, 0, 50]]
  samples: 48
pattern:
  type: tessellation
  fold_angle: 120            # degrees
  strips_left: [10, 10]      # mm
  strips_right: [10, 10]
