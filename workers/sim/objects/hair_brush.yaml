name: hair_brush
chapters: [3]
mass_kg: 0.1
color: [0.2, 0.2, 0.2]
com_offset_m: [0.03, 0, 0]
description: a paddle hair brush lying flat
notes: Head heavier than the handle (com_offset_m).
texture: {pattern: print, seed: 22}
parts:
- shape: box
  size_m: [0.1, 0.07, 0.03]
  xyz_m: [0.05, 0, 0.015]
  rpy_rad: [0, 0, 0]
  friction: [0.5, 0.4]
- shape: box
  size_m: [0.12, 0.025, 0.02]
  xyz_m: [-0.06, 0, 0.01]
  rpy_rad: [0, 0, 0]
  friction: [0.5, 0.4]
