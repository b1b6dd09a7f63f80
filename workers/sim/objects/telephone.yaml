name: telephone
chapters: [3, 5]
mass_kg: 0.6
color: [0.15, 0.15, 0.15]
com_offset_m: [0.0, 0.03, 0]
description: a desk telephone with its handset
notes: 'Off-centre mass (handset side): rotates when pushed off-centre.'
texture: {pattern: print, seed: 8}
parts:
- shape: box
  size_m: [0.2, 0.18, 0.06]
  xyz_m: [0, 0, 0.03]
  rpy_rad: [0, 0, 0]
  friction: [0.5, 0.4]
- shape: box
  size_m: [0.2, 0.05, 0.04]
  xyz_m: [0, 0.05, 0.08]
  rpy_rad: [0, 0, 0]
  friction: [0.5, 0.4]
