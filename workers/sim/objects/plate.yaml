name: plate
chapters: [3, 5]
mass_kg: 0.4
color: [0.95, 0.95, 0.92]
description: a dinner plate, flat and wide
parts:
- shape: cylinder
  size_m: [0.12, 0.015]
  xyz_m: [0, 0, 0.0075]
  rpy_rad: [0, 0, 0]
  friction: [0.3, 0.25]
