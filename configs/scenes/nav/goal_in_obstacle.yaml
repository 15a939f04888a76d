# Navigation suite: bad input. The goal lies inside a 1.2 x 1.2 x 1.0 m block standing on open floor
# 4 m ahead. The run must refuse it with a reason (a typed unreachable_goal stop or a one-line
# error), without walking into the block.
name: nav/goal_in_obstacle
description: "Goal inside a 1.2 m block 4 m ahead: refused as unreachable, no walking into the block"
start_xy_m: [0.0, 0.0]
start_yaw_rad: 0.0
floor: {center_m: [2.5, 0.0], size_m: [9.0, 6.0], texel_m: 0.02}
texture: {seed: 110}
boxes:
  - {name: block, center_m: [4.0, 0.0, 0.5], size_m: [1.2, 1.2, 1.0]}
navigation:
  goal_xy_m: [4.0, 0.1]
  expect: unreachable_goal
  tests: "Refusing a goal inside an obstacle with a reason (unreachable_goal), instead of walking to it or falling."
trajectory: {kind: straight, start_xy_m: [0.0, 0.0], end_xy_m: [1.5, 0.0], frames: 4}
