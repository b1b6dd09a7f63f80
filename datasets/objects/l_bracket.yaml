name: l_bracket
description: >-
  an L-shaped wooden bracket lying flat, not in the library: an example of a user's own object
  (PUSHLAB_OBJECT_PATH=datasets/objects); two arms, 18 cm and 12 cm long, 5 cm wide
mass_kg: 0.3
color: [0.55, 0.35, 0.2]
texture: {pattern: print, seed: 7}
# The origin is the centre of the footprint's bounding rectangle (18 x 12 cm): the arms lie around it.
parts:
  - shape: box
    size_m: [0.18, 0.05, 0.04]
    xyz_m: [0, -0.035, 0.02]
    friction: [0.5, 0.4]
  - shape: box
    size_m: [0.05, 0.07, 0.04]
    xyz_m: [-0.065, 0.025, 0.02]
    friction: [0.5, 0.4]
