# yaml-language-server: $schema=../fabgen/schema.json
# The zig-zag strip of seed 4.1 on the same kind of helix: it packs flat instead of rolling up.
name: helix_zigzag
curve:
  type: helix
  radius: 60
  pitch: 100
  turns: 1.0
  samples: 40
pattern:
  type: zigzag
  fold_angle: 60
  width: 12
  amplitude: 3     # mm, alternate vertices move this far along the curve's normal
