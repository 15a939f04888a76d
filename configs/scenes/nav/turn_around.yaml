# Navigation suite: a goal behind the start. A closed 7 m x 5 m room (inner faces x = -4.0..3.0,
# y = -2.5..2.5) with one 2 m tall pillar 1.3 m behind the start; the goal is 2.5 m behind and 1 m
# to the left of the start, facing -x, past the pillar. The space there is not seen at the start: with
# unknown space not free, the robot must turn (in place) to look before it walks, then arrive with
# the goal heading.
name: nav/turn_around
description: "Room; goal 2.5 m behind the start facing -x, past a pillar: turn in place, look, walk, reach the heading"
start_xy_m: [0.0, 0.0]
start_yaw_rad: 0.0
floor: {center_m: [0.0, 0.0], size_m: [9.0, 7.0], texel_m: 0.02}
texture: {seed: 111}
boxes:
  - {name: pillar, center_m: [-1.3, 0.0, 1.0], size_m: [0.4, 0.4, 2.0]}
  - {name: back_wall, center_m: [-4.05, 0.0, 1.0], size_m: [0.1, 5.2, 2.0]}
  - {name: front_wall, center_m: [3.05, 0.0, 1.0], size_m: [0.1, 5.2, 2.0]}
  - {name: left_wall, center_m: [-0.5, 2.55, 1.0], size_m: [7.2, 0.1, 2.0]}
  - {name: right_wall, center_m: [-0.5, -2.55, 1.0], size_m: [7.2, 0.1, 2.0]}
navigation:
  goal_xy_m: [-2.5, 1.0]
  goal_yaw_rad: 3.1416
  expect: goal_reached
  tests: "Turning in place towards a goal behind the robot (in space not observed at the start) and reaching it with the goal heading."
trajectory: {kind: straight, start_xy_m: [0.0, 0.0], end_xy_m: [1.5, 0.0], frames: 4}
