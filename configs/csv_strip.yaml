# yaml-language-server: $schema=../fabgen/schema.json
# A strip along points exported from another tool (a conical spiral, x, y, z in mm),
# resampled by arc length.
name: csv_strip
curve:
  type: csv
  path: csv_strip_points.csv
  samples: 40
pattern:
  type: strip
  fold_angle: 120
  width: 8
