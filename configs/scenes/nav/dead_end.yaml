# Navigation suite: a dead end. A U of walls (a 1.8 m wide, 6 m long corridor, inner faces
# y = -0.9..0.9, closed at x = 5.0) with a back wall 1 m behind the start, so the robot is boxed in;
# the goal is on open floor 1.5 m behind the end wall. No posture passes a solid wall: the run must
# stop and say there is no path (after looking, not by walking into the wall), never fall.
name: nav/dead_end
description: "Closed 1.8 m corridor (U of walls plus a back wall), goal 1.5 m behind its end wall: stop with no_path"
start_xy_m: [0.0, 0.0]
start_yaw_rad: 0.0
floor: {center_m: [2.75, 0.0], size_m: [10.5, 5.0], texel_m: 0.02}
texture: {seed: 107}
boxes:
  - {name: end_wall, center_m: [5.05, 0.0, 1.0], size_m: [0.1, 2.0, 2.0]}
  - {name: left_wall, center_m: [2.0, 0.95, 1.0], size_m: [6.2, 0.1, 2.0]}
  - {name: right_wall, center_m: [2.0, -0.95, 1.0], size_m: [6.2, 0.1, 2.0]}
  - {name: back_wall, center_m: [-1.05, 0.0, 1.0], size_m: [0.1, 2.0, 2.0]}
navigation:
  goal_xy_m: [6.5, 0.0]
  goal_yaw_rad: 0.0
  expect: no_path
  tests: "Stopping with no_path when every way to a goal on free floor is closed by walls (no fall, no contact)."
trajectory: {kind: straight, start_xy_m: [0.0, 0.0], end_xy_m: [1.5, 0.0], frames: 4}
