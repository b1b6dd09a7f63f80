name: mug
chapters: [3, 5]
mass_kg: 0.35
color: [0.9, 0.9, 0.85]
description: a coffee mug with a handle
parts:
- shape: cylinder
  size_m: [0.04, 0.1]
  xyz_m: [0, 0, 0.05]
  rpy_rad: [0, 0, 0]
  friction: [0.5, 0.4]
- shape: box
  size_m: [0.025, 0.012, 0.06]
  xyz_m: [0.0525, 0, 0.05]
  rpy_rad: [0, 0, 0]
  friction: [0.5, 0.4]
