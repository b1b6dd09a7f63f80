name: red_bottle
chapters: [3]
mass_kg: 0.3
color: [0.85, 0.1, 0.1]
description: a tall red drink bottle
notes: 'Tall and round with a high centre of mass: topples and then rolls.'
texture: {pattern: print, seed: 14}
parts:
- shape: cylinder
  size_m: [0.035, 0.24]
  xyz_m: [0, 0, 0.12]
  rpy_rad: [0, 0, 0]
  friction: [0.4, 0.3]
