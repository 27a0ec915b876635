# yaml-language-server: $schema=../fabgen/schema.json
# A strip on an explicit polyline, used as given (no resampling).
name: polyline_strip
curve:
  type: polyline
  points:
    - [0, 0, 0]
    - [30, 5, 2]
    - [58, 16, 8]
    - [82, 33, 17]
    - [100, 55, 28]
    - [111, 80, 41]
    - [114, 106, 55]
pattern:
  type: strip
  fold_angle: 100
  width: 10
  side: -1
