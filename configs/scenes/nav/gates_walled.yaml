# Navigation suite: the paper's gates (configs/scenes/gates.yaml, Talos scale) in a corridor. Side
# walls along the boards' edges (inner faces y = +-1.0, 2 m tall like the boards) and a back wall
# make the openings the only way (an end wall at x = 11 closes the corridor); the goal is between
# gate 2 and gate 3.
# gate 1: 1.00 x 1.50 m (duck to a body of <= 1.45 m, twist a little: 1.0 m < 1.078 m);
# gate 2: 0.80 x 1.90 m (fold the arms: 0.567 m + margins <= 0.80 m < 1.078 m);
# gate 3: 0.40 x 1.00 m (impassable), 1.5 m beyond the goal: not on the way.
name: nav/gates_walled
description: "The paper's three gates between side walls; goal between gate 2 and gate 3: duck, then fold, then stop at the goal"
start_xy_m: [0.0, 0.0]
start_yaw_rad: 0.0
floor: {center_m: [5.0, 0.0], size_m: [14.0, 5.0], texel_m: 0.02}
texture: {seed: 108}
gates:
  - {name: gate1, distance_m: 4.0, width_m: 2.0, height_m: 2.0, thickness_m: 0.05,
     opening: {width_m: 1.0, height_m: 1.50, bottom_m: 0.0}, note: "as gates.yaml: duck (and twist a little)"}
  - {name: gate2, distance_m: 7.0, width_m: 2.0, height_m: 2.0, thickness_m: 0.05,
     opening: {width_m: 0.80, height_m: 1.90, bottom_m: 0.0}, note: "as gates.yaml: fold the arms"}
  - {name: gate3, distance_m: 10.0, width_m: 2.0, height_m: 2.0, thickness_m: 0.05,
     opening: {width_m: 0.40, height_m: 1.00, bottom_m: 0.0}, note: "as gates.yaml: impassable; beyond the goal"}
boxes:
  - {name: back_wall, center_m: [-1.05, 0.0, 1.0], size_m: [0.1, 2.2, 2.0]}
  - {name: end_wall, center_m: [11.05, 0.0, 1.0], size_m: [0.1, 2.2, 2.0]}
  - {name: left_wall, center_m: [5.0, 1.05, 1.0], size_m: [12.2, 0.1, 2.0]}
  - {name: right_wall, center_m: [5.0, -1.05, 1.0], size_m: [12.2, 0.1, 2.0]}
navigation:
  goal_xy_m: [8.5, 0.0]
  goal_yaw_rad: 0.0
  expect: goal_reached
  tests: "The paper's posture changes on a goal run that cannot bypass the boards: duck under gate 1, fold the arms through gate 2, stop at the goal before gate 3."
trajectory: {kind: straight, start_xy_m: [0.0, 0.0], end_xy_m: [1.5, 0.0], frames: 4}
