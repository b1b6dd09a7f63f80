name: camcorder
chapters: [4, 5]
mass_kg: 0.45
color: [0.15, 0.15, 0.15]
com_offset_m: [0.02, 0, 0]
description: a handheld camcorder standing on its base
texture: {pattern: print, seed: 4}
parts:
- shape: box
  size_m: [0.12, 0.06, 0.07]
  xyz_m: [0, 0, 0.035]
  rpy_rad: [0, 0, 0]
  friction: [0.5, 0.4]
- shape: cylinder
  size_m: [0.025, 0.05]
  xyz_m: [0.085, 0, 0.04]
  rpy_rad: [0, 1.5707963267948966, 0]
  friction: [0.5, 0.4]
