name: food_box
chapters: [3, 4, 5]
mass_kg: 0.35
color: [0.85, 0.55, 0.15]
description: a food box lying on its broad side
texture: {pattern: print, seed: 1}
parts:
- shape: box
  size_m: [0.22, 0.16, 0.06]
  xyz_m: [0, 0, 0.03]
  rpy_rad: [0, 0, 0]
  friction: [0.5, 0.4]
