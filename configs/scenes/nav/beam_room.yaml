# Navigation suite: detour versus duck. A closed 6 m wide room (inner faces y = +-3.0, x = -1.0..7.0)
# with a low beam across the direct line: 2.0 m long (y = -1.0..1.0), 0.6 m deep, underside at 1.55 m
# (Talos would have to duck to a body of <= 1.50 m), on two 0.1 m posts at its ends. Walking around
# a post end (feet centre at |y| ~ 1.7 m) adds about 1 m to the 6 m straight line at full speed;
# ducking costs ~7 steps down and ~7 up at the minimum rate, with shorter steps in between. The
# detour is clearly cheaper and must be taken: no ducking.
name: nav/beam_room
description: "6 m wide room with a 2 m long low beam (underside 1.55 m) across the direct line: walk around it, do not duck"
start_xy_m: [0.0, 0.0]
start_yaw_rad: 0.0
floor: {center_m: [3.0, 0.0], size_m: [10.0, 8.0], texel_m: 0.02}
texture: {seed: 105}
boxes:
  - {name: beam, center_m: [3.0, 0.0, 1.65], size_m: [0.6, 2.0, 0.2]}
  - {name: left_post, center_m: [3.0, 0.95, 0.775], size_m: [0.1, 0.1, 1.55]}
  - {name: right_post, center_m: [3.0, -0.95, 0.775], size_m: [0.1, 0.1, 1.55]}
  - {name: back_wall, center_m: [-1.05, 0.0, 1.0], size_m: [0.1, 6.2, 2.0]}
  - {name: front_wall, center_m: [7.05, 0.0, 1.0], size_m: [0.1, 6.2, 2.0]}
  - {name: left_wall, center_m: [3.0, 3.05, 1.0], size_m: [8.2, 0.1, 2.0]}
  - {name: right_wall, center_m: [3.0, -3.05, 1.0], size_m: [8.2, 0.1, 2.0]}
navigation:
  goal_xy_m: [6.0, 0.0]
  goal_yaw_rad: 0.0
  expect: goal_reached
  tests: "The cost prefers the standard posture: a detour around a low beam (about 1 m longer) is taken instead of ducking under it."
trajectory: {kind: straight, start_xy_m: [0.0, 0.0], end_xy_m: [1.5, 0.0], frames: 4}
