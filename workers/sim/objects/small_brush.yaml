name: small_brush
chapters: [4]
mass_kg: 0.08
color: [0.2, 0.5, 0.3]
com_offset_m: [0.03, 0, 0]
description: a small nail brush with a short handle
texture: {pattern: print, seed: 21}
parts:
- shape: box
  size_m: [0.08, 0.045, 0.03]
  xyz_m: [0.04, 0, 0.015]
  rpy_rad: [0, 0, 0]
  friction: [0.5, 0.4]
- shape: box
  size_m: [0.07, 0.02, 0.02]
  xyz_m: [-0.035, 0, 0.01]
  rpy_rad: [0, 0, 0]
  friction: [0.5, 0.4]
