name: large_vitamins
chapters: [5]
mass_kg: 0.3
color: [0.95, 0.95, 0.95]
description: a large vitamin bottle
texture: {pattern: print, seed: 6}
parts:
- shape: cylinder
  size_m: [0.045, 0.14]
  xyz_m: [0, 0, 0.07]
  rpy_rad: [0, 0, 0]
  friction: [0.5, 0.4]
