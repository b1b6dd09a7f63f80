name: batteries
chapters: [5]
mass_kg: 0.15
color: [0.9, 0.75, 0.1]
description: a blister pack of batteries lying flat
texture: {pattern: print, seed: 5}
parts:
- shape: box
  size_m: [0.12, 0.09, 0.02]
  xyz_m: [0, 0, 0.01]
  rpy_rad: [0, 0, 0]
  friction: [0.35, 0.3]
