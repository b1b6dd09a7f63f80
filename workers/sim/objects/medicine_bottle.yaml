name: medicine_bottle
chapters: [3]
mass_kg: 0.08
color: [0.9, 0.55, 0.1]
description: a small pill bottle
notes: 'Light and round: rolls away if knocked over.'
texture: {pattern: print, seed: 13}
parts:
- shape: cylinder
  size_m: [0.022, 0.08]
  xyz_m: [0, 0, 0.04]
  rpy_rad: [0, 0, 0]
  friction: [0.5, 0.4]
