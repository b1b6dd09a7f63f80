name: large_brush
chapters: [4, 5]
mass_kg: 0.2
color: [0.6, 0.3, 0.1]
com_offset_m: [0.06, 0, 0]
description: a large scrub brush with a long handle
notes: 'Bristle head heavier than the handle: turns about the head when the handle is pushed.'
texture: {pattern: print, seed: 20}
parts:
- shape: box
  size_m: [0.14, 0.07, 0.04]
  xyz_m: [0.07, 0, 0.02]
  rpy_rad: [0, 0, 0]
  friction: [0.5, 0.4]
- shape: box
  size_m: [0.16, 0.03, 0.025]
  xyz_m: [-0.08, 0, 0.0125]
  rpy_rad: [0, 0, 0]
  friction: [0.5, 0.4]
