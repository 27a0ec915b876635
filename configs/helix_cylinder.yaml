# yaml-language-server: $schema=../fabgen/schema.json
# A transformable cylinder with parallelogram section along a helix (seed 4.3).
name: helix_cylinder
curve:
  type: helix
  radius: 80
  pitch: 150
  turns: 0.6
  samples: 30
pattern:
  type: cylinder
  fold_angle: 100
  width_a: 12     # mm, section side along the left rulings
  width_b: 9      # mm, section side along the right rulings
