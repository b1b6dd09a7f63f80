name: glad_box
chapters: [5]
mass_kg: 0.4
color: [0.2, 0.3, 0.7]
description: a long plastic-wrap box
texture: {pattern: print, seed: 3}
parts:
- shape: box
  size_m: [0.3, 0.06, 0.06]
  xyz_m: [0, 0, 0.03]
  rpy_rad: [0, 0, 0]
  friction: [0.5, 0.4]
