name: wooden_block
chapters: [2]
mass_kg: 0.15
color: [0.8, 0.65, 0.45]
description: a plain wooden block (singulation scenes)
texture: {pattern: grain, seed: 17}
parts:
- shape: box
  size_m: [0.1, 0.05, 0.05]
  xyz_m: [0, 0, 0.025]
  rpy_rad: [0, 0, 0]
  friction: [0.6, 0.5]
