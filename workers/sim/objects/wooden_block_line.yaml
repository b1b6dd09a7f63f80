name: wooden_block_line
chapters: [2]
mass_kg: 0.15
color: [0.8, 0.65, 0.45]
description: a wooden block with a line drawn across it (thesis Fig. 7)
notes: 'The line is a thin dark strip on top: an edge inside one object that singulation must not take for a boundary.'
texture: {pattern: grain, seed: 18}
parts:
- shape: box
  size_m: [0.1, 0.05, 0.05]
  xyz_m: [0, 0, 0.025]
  rpy_rad: [0, 0, 0]
  friction: [0.6, 0.5]
- shape: box
  size_m: [0.004, 0.05, 0.001]
  xyz_m: [0, 0, 0.0505]
  rpy_rad: [0, 0, 0]
  friction: [0.5, 0.4]
  color: [0.05, 0.05, 0.05]
