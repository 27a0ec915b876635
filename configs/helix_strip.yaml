# yaml-language-server: $schema=../fabgen/schema.json
# A single-crease strip that follows one turn of a helix.
name: helix_strip
units: mm
curve:
  type: helix
  radius: 60        # mm
  pitch: 40         # mm of rise per turn
  turns: 1.0
  samples: 48       # segments after arc-length resampling
pattern:
  type: strip
  fold_angle: 90    # degrees, crease fold angle of the designed state
  width: 20         # mm, split evenly between the two sides of the crease
  side: 1
motion:
  steps: 24
output:
  dir: output/helix_strip
