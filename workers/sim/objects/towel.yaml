name: towel
chapters: [3]
mass_kg: 0.2
color: [0.3, 0.5, 0.85]
description: a folded hand towel
notes: Soft cloth approximated as one low rigid slab with cloth-like friction.
texture: {pattern: noise, seed: 16}
parts:
- shape: box
  size_m: [0.3, 0.2, 0.02]
  xyz_m: [0, 0, 0.01]
  rpy_rad: [0, 0, 0]
  friction: [0.9, 0.8]
