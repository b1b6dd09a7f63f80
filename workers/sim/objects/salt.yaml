name: salt
chapters: [3, 5]
mass_kg: 0.45
color: [0.2, 0.35, 0.8]
description: a cylindrical salt container
texture: {pattern: print, seed: 10}
parts:
- shape: cylinder
  size_m: [0.045, 0.135]
  xyz_m: [0, 0, 0.0675]
  rpy_rad: [0, 0, 0]
  friction: [0.5, 0.4]
