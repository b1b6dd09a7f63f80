name: bowl
chapters: [3, 5]
mass_kg: 0.25
color: [0.95, 0.95, 0.9]
description: a ceramic bowl
notes: 'Concave: a base and a ring of eight wall segments; glazed, low friction, so it slides along the gripper.'
parts:
- shape: cylinder
  size_m: [0.05, 0.01]
  xyz_m: [0, 0, 0.005]
  rpy_rad: [0, 0, 0]
  friction: [0.25, 0.2]
- shape: box
  size_m: [0.02, 0.065, 0.055]
  xyz_m: [0.075, 0.0, 0.0375]
  rpy_rad: [0, 0, 0.0]
  friction: [0.25, 0.2]
- shape: box
  size_m: [0.02, 0.065, 0.055]
  xyz_m: [0.053033008588991064, 0.05303300858899106, 0.0375]
  rpy_rad: [0, 0, 0.7853981633974483]
  friction: [0.25, 0.2]
- shape: box
  size_m: [0.02, 0.065, 0.055]
  xyz_m: [4.592425496802574e-18, 0.075, 0.0375]
  rpy_rad: [0, 0, 1.5707963267948966]
  friction: [0.25, 0.2]
- shape: box
  size_m: [0.02, 0.065, 0.055]
  xyz_m: [-0.05303300858899106, 0.053033008588991064, 0.0375]
  rpy_rad: [0, 0, 2.356194490192345]
  friction: [0.25, 0.2]
- shape: box
  size_m: [0.02, 0.065, 0.055]
  xyz_m: [-0.075, 9.184850993605149e-18, 0.0375]
  rpy_rad: [0, 0, 3.141592653589793]
  friction: [0.25, 0.2]
- shape: box
  size_m: [0.02, 0.065, 0.055]
  xyz_m: [-0.05303300858899108, -0.05303300858899106, 0.0375]
  rpy_rad: [0, 0, 3.9269908169872414]
  friction: [0.25, 0.2]
- shape: box
  size_m: [0.02, 0.065, 0.055]
  xyz_m: [-1.3777276490407722e-17, -0.075, 0.0375]
  rpy_rad: [0, 0, 4.71238898038469]
  friction: [0.25, 0.2]
- shape: box
  size_m: [0.02, 0.065, 0.055]
  xyz_m: [0.05303300858899105, -0.05303300858899108, 0.0375]
  rpy_rad: [0, 0, 5.497787143782138]
  friction: [0.25, 0.2]
