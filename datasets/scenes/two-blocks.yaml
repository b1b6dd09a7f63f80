# A scene file (`pushlab singulate --scene datasets/scenes/two-blocks.yaml`): library objects and their poses on
# the table, robot frame (x away from the robot, y to its left, metres and radians). Two wooden blocks pressed
# together along their long sides, as in Figure 7b of the thesis.
name: two blocks pressed together
objects:
  - {name: wooden_block, x_m: 0.62, y_m: 0.0, yaw_rad: 0.0}
  - {name: wooden_block_low_texture, x_m: 0.62, y_m: 0.0505, yaw_rad: 0.0}
