name: teddy_bear
chapters: [3, 5]
mass_kg: 0.3
color: [0.6, 0.4, 0.2]
description: a sitting teddy bear
notes: Plush approximated by spheres with high friction.
texture: {pattern: noise, seed: 15}
parts:
- shape: sphere
  size_m: [0.07]
  xyz_m: [0, 0, 0.07]
  friction: [0.9, 0.8]
- shape: sphere
  size_m: [0.05]
  xyz_m: [0, 0, 0.18]
  friction: [0.9, 0.8]
- shape: sphere
  size_m: [0.03]
  xyz_m: [0.05, 0.06, 0.04]
  friction: [0.9, 0.8]
- shape: sphere
  size_m: [0.03]
  xyz_m: [0.05, -0.06, 0.04]
  friction: [0.9, 0.8]
