name: water_bottle
chapters: [5]
mass_kg: 0.5
color: [0.6, 0.8, 0.95]
com_offset_m: [0, 0, -0.02]
description: a half-litre water bottle
notes: 'Tall and round: topples when pushed high, then rolls.'
texture: {pattern: print, seed: 12}
parts:
- shape: cylinder
  size_m: [0.033, 0.21]
  xyz_m: [0, 0, 0.105]
  rpy_rad: [0, 0, 0]
  friction: [0.4, 0.3]
