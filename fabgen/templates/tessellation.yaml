# yaml-language-server: $schema={schema}
# A fabgen config: `fabgen make {path}` builds it, `fabgen check {path}` only validates it.
# Every key except curve has a default; `fabgen schema` prints the full reference.
name: {name}
curve:
  type: helix          # helix | polyline | bspline | csv
  radius: 60           # mm
  pitch: 100           # mm of rise per turn (0: a circle)
  turns: 1.0
  samples: 40          # segments, equally spaced along the curve
  # polyline: points: [[0, 0, 0], [30, 5, 2], [58, 16, 8], ...]   (used as given)
  # bspline:  control_points: [[x, y, z], ...], degree: 5          (5 keeps rulings smooth)
  # csv:      path: points.csv                                     (x,y,z per row, mm)
pattern:
  type: tessellation   # a Miura-like tessellation bent along the curve
  fold_angle: 90       # degrees, between 0 and 180
  strips_left: [8, 8]  # mm, one width per strip left of the crease (balanced along the curve)
  strips_right: [8, 8] # mm, the same on the right
  amplitude: 0         # mm, > 0 for a zig-zag crease
  side: 1
motion:
  steps: 24            # folded states written, from flat to fully folded
fabrication:
  thickness: 2.0       # mm, panel thickness (3 mm cannot be trimmed for this fold here)
  hinge: membrane      # membrane (board panels on fabric) | scored (sheet <= 1 mm) | flexure | none
  hinge_layer: 0.4     # mm, membrane or flexure thickness
  hinge_gap: 0.4       # mm, gap between panels at every crease (not for scored)
  # max_fold_angle: 150  # degrees the panels must fold to; unset: as far as the thickness allows
  kerf: 0.15           # mm, laser kerf compensated on cut contours
  sheet: [600, 400]    # mm, laser bed; the layout spills onto more sheets
  labels: true         # engrave panel ids and fold marks
output:
  formats: [fold, svg, json, png, gif, dxf, step, stl, html]
