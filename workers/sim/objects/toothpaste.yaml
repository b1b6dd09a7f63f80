name: toothpaste
chapters: [3, 4]
mass_kg: 0.15
color: [0.9, 0.9, 0.95]
description: a toothpaste carton lying flat
texture: {pattern: print, seed: 7}
parts:
- shape: box
  size_m: [0.19, 0.045, 0.04]
  xyz_m: [0, 0, 0.02]
  rpy_rad: [0, 0, 0]
  friction: [0.5, 0.4]
