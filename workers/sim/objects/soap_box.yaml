name: soap_box
chapters: [3, 4, 5]
mass_kg: 0.12
color: [0.9, 0.3, 0.5]
description: a soap bar box
notes: 'A small light box: rotates readily when pushed off-centre.'
texture: {pattern: print, seed: 2}
parts:
- shape: box
  size_m: [0.09, 0.06, 0.035]
  xyz_m: [0, 0, 0.0175]
  rpy_rad: [0, 0, 0]
  friction: [0.5, 0.4]
