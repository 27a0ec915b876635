# yaml-language-server: $schema=../fabgen/schema.json
# A 3 x 2 block of parallelogram cells sharing walls, along a helix (seed 4.3).
name: helix_cellular
curve:
  type: helix
  radius: 90
  pitch: 160
  turns: 0.5
  samples: 24
pattern:
  type: cellular
  fold_angle: 100
  cells: [3, 2]
  width_a: 8
  width_b: 8
