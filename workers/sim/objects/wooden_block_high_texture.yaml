name: wooden_block_high_texture
chapters: [2]
mass_kg: 0.15
color: [0.55, 0.35, 0.2]
description: a wooden block with a high-texture finish
notes: Texture is drawn as stripes of alternating colour (parts flush with the faces).
texture: {pattern: noise, seed: 19}
parts:
- shape: box
  size_m: [0.1, 0.05, 0.05]
  xyz_m: [0, 0, 0.025]
  rpy_rad: [0, 0, 0]
  friction: [0.6, 0.5]
- shape: box
  size_m: [0.008, 0.0502, 0.0502]
  xyz_m: [-0.04, 0, 0.025]
  rpy_rad: [0, 0, 0]
  friction: [0.5, 0.4]
  color: [0.9, 0.8, 0.55]
- shape: box
  size_m: [0.008, 0.0502, 0.0502]
  xyz_m: [-0.02, 0, 0.025]
  rpy_rad: [0, 0, 0]
  friction: [0.5, 0.4]
  color: [0.9, 0.8, 0.55]
- shape: box
  size_m: [0.008, 0.0502, 0.0502]
  xyz_m: [0.0, 0, 0.025]
  rpy_rad: [0, 0, 0]
  friction: [0.5, 0.4]
  color: [0.9, 0.8, 0.55]
- shape: box
  size_m: [0.008, 0.0502, 0.0502]
  xyz_m: [0.019999999999999997, 0, 0.025]
  rpy_rad: [0, 0, 0]
  friction: [0.5, 0.4]
  color: [0.9, 0.8, 0.55]
- shape: box
  size_m: [0.008, 0.0502, 0.0502]
  xyz_m: [0.04, 0, 0.025]
  rpy_rad: [0, 0, 0]
  friction: [0.5, 0.4]
  color: [0.9, 0.8, 0.55]
