# Navigation suite: an L-shaped corridor. A 1.8 m wide corridor along +x (inner faces y = -0.9..0.9),
# closed behind the start (x = -1.0) and at x = 5.0, turning left into a second 1.8 m corridor along
# +y (x = 3.2..5.0), closed at y = 5.5. The goal is around the corner, out of sight from the start.
# Talos (standard posture) is 1.078 m wide; with the planner's margins and sway (~0.16 m) it needs
# 1.24 m, so it walks upright all the way: the only behaviour asked for is turning.
# Walls: 0.1 m thick, 2.0 m tall boxes (Talos is 1.693 m tall).
name: nav/l_corridor
description: "L-shaped 1.8 m corridor: walk 4 m along +x, turn left, walk 3.5 m along +y to a goal around the corner"
start_xy_m: [0.0, 0.0]
start_yaw_rad: 0.0
floor: {center_m: [2.25, 2.0], size_m: [8.5, 8.0], texel_m: 0.02}
texture: {seed: 101}
boxes:
  - {name: back_wall, center_m: [-1.05, 0.0, 1.0], size_m: [0.1, 2.0, 2.0]}
  - {name: outer_wall_x, center_m: [2.0, -0.95, 1.0], size_m: [6.2, 0.1, 2.0]}
  - {name: outer_wall_y, center_m: [5.05, 2.25, 1.0], size_m: [0.1, 6.5, 2.0]}
  - {name: inner_wall_x, center_m: [1.05, 0.95, 1.0], size_m: [4.3, 0.1, 2.0]}
  - {name: inner_wall_y, center_m: [3.15, 3.2, 1.0], size_m: [0.1, 4.6, 2.0]}
  - {name: end_wall, center_m: [4.1, 5.55, 1.0], size_m: [2.0, 0.1, 2.0]}
navigation:
  goal_xy_m: [4.1, 3.5]
  goal_yaw_rad: 1.5708
  expect: goal_reached
  tests: "Turning: a footstep path with turns through a 90-degree corner to a goal that is out of sight at the start, upright posture all the way."
trajectory: {kind: straight, start_xy_m: [0.0, 0.0], end_xy_m: [1.5, 0.0], frames: 4}
