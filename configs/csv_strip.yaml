# yaml-language-server: $schema=../fabgen/schema.json
# A strip along points exported from another tool (a conical spiral, x, y, z in mm), used
# as given: they are evenly spaced already. (curve.samples would resample them by arc
# length, putting straight vertices between the kinks, and the rulings would alternate.)
name: csv_strip
curve:
  type: csv
  path: csv_strip_points.csv
pattern:
  type: strip
  fold_angle: 120
  width: 8
