name: wooden_block_low_texture
chapters: [2]
mass_kg: 0.15
color: [0.75, 0.75, 0.72]
description: a wooden block with a uniform, low-texture finish
parts:
- shape: box
  size_m: [0.1, 0.05, 0.05]
  xyz_m: [0, 0, 0.025]
  rpy_rad: [0, 0, 0]
  friction: [0.6, 0.5]
