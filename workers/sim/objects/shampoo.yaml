name: shampoo
chapters: [3, 5]
mass_kg: 0.4
color: [0.2, 0.6, 0.8]
com_offset_m: [0, 0, -0.03]
description: an upright shampoo bottle
notes: 'A tall bottle: topples when pushed high or hard; liquid keeps its centre of mass low.'
texture: {pattern: print, seed: 11}
parts:
- shape: box
  size_m: [0.07, 0.045, 0.2]
  xyz_m: [0, 0, 0.1]
  rpy_rad: [0, 0, 0]
  friction: [0.5, 0.4]
