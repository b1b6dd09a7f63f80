name: tv_remote
chapters: [3]
mass_kg: 0.15
color: [0.1, 0.1, 0.12]
com_offset_m: [-0.05, 0, 0]
description: a TV remote control lying face up
notes: Heavier battery end (com_offset_m toward -x); rubber buttons on top have high friction.
texture: {pattern: print, seed: 9}
parts:
- shape: box
  size_m: [0.2, 0.05, 0.02]
  xyz_m: [0, 0, 0.01]
  rpy_rad: [0, 0, 0]
  friction: [0.45, 0.35]
- shape: box
  size_m: [0.12, 0.035, 0.004]
  xyz_m: [0.03, 0, 0.022]
  rpy_rad: [0, 0, 0]
  friction: [1.1, 1.0]
  color: [0.3, 0.3, 0.35]
