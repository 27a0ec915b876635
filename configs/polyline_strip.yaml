# yaml-language-server: $schema=../fabgen/schema.json
# A strip on an explicit polyline, used as given (no resampling): eight points of a
# conical spiral. Points typed to whole millimetres would give the polyline a torsion that
# jumps from vertex to vertex, and rulings that alternate (fabgen warns): keep them smooth.
name: polyline_strip
curve:
  type: polyline
  points:
    - [90.0, 0.0, 0.0]
    - [84.99, 19.77, 5.03]
    - [75.84, 37.3, 10.06]
    - [63.29, 51.78, 15.09]
    - [48.24, 62.6, 20.11]
    - [31.66, 69.41, 25.14]
    - [14.57, 72.09, 30.17]
    - [-2.07, 70.77, 35.2]
pattern:
  type: strip
  fold_angle: 100
  width: 10
  side: -1
