# Navigation suite: bad input. The goal lies inside a 1.2 x 1.2 x 1.0 m block standing on open floor
# 4 m ahead, in a closed room (inner faces x = -1.0..7.0, y = -2.5..2.5). The run must refuse it with
# a reason (a typed unreachable_goal stop or a one-line error), without walking into the block. The
# block's interior is never seen, but its top face (1.0 m, below the cameras) and front face are:
# a body standing at the goal would overlap them.
name: nav/goal_in_obstacle
description: "Goal inside a 1.2 m block 4 m ahead: refused as unreachable, no walking into the block"
start_xy_m: [0.0, 0.0]
start_yaw_rad: 0.0
floor: {center_m: [3.0, 0.0], size_m: [10.0, 7.0], texel_m: 0.02}
texture: {seed: 110}
boxes:
  - {name: block, center_m: [4.0, 0.0, 0.5], size_m: [1.2, 1.2, 1.0]}
  - {name: back_wall, center_m: [-1.05, 0.0, 1.0], size_m: [0.1, 5.2, 2.0]}
  - {name: front_wall, center_m: [7.05, 0.0, 1.0], size_m: [0.1, 5.2, 2.0]}
  - {name: left_wall, center_m: [3.0, 2.55, 1.0], size_m: [8.2, 0.1, 2.0]}
  - {name: right_wall, center_m: [3.0, -2.55, 1.0], size_m: [8.2, 0.1, 2.0]}
navigation:
  goal_xy_m: [4.0, 0.1]
  expect: unreachable_goal
  tests: "Refusing a goal inside an obstacle with a reason (unreachable_goal), instead of walking to it or falling."
trajectory: {kind: straight, start_xy_m: [0.0, 0.0], end_xy_m: [1.5, 0.0], frames: 4}
