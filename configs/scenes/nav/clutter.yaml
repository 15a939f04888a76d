# Navigation suite: floor clutter. A closed 5 m wide room (inner faces y = +-2.5, x = -1.0..8.0) with
# five boxes 0.3-0.5 m on a side and 0.3-0.5 m tall, two of them (c1, c4) on the straight line to
# the goal. The robot does not step onto or over obstacles: it must weave around them. The gaps
# leave room for the standard posture counted as a disc of Talos's full 1.078 m width + 0.16 m
# (tests/core/test_nav_scenes.py checks it), although the arms pass above boxes this low.
name: nav/clutter
description: "Room with five 0.3-0.5 m boxes on the floor: weave between them to the goal 6.8 m ahead"
start_xy_m: [0.0, 0.0]
start_yaw_rad: 0.0
floor: {center_m: [3.5, 0.0], size_m: [11.0, 7.0], texel_m: 0.02}
texture: {seed: 106}
boxes:
  - {name: c1, center_m: [1.8, 0.1, 0.2], size_m: [0.5, 0.5, 0.4]}
  - {name: c2, center_m: [3.3, 1.5, 0.15], size_m: [0.4, 0.4, 0.3]}
  - {name: c3, center_m: [3.6, -1.1, 0.25], size_m: [0.45, 0.45, 0.5], yaw_rad: 0.5}
  - {name: c4, center_m: [5.0, 0.2, 0.175], size_m: [0.3, 0.5, 0.35], yaw_rad: -0.3}
  - {name: c5, center_m: [6.2, -1.3, 0.2], size_m: [0.4, 0.3, 0.4]}
  - {name: back_wall, center_m: [-1.05, 0.0, 1.0], size_m: [0.1, 5.2, 2.0]}
  - {name: front_wall, center_m: [8.05, 0.0, 1.0], size_m: [0.1, 5.2, 2.0]}
  - {name: left_wall, center_m: [3.5, 2.55, 1.0], size_m: [9.2, 0.1, 2.0]}
  - {name: right_wall, center_m: [3.5, -2.55, 1.0], size_m: [9.2, 0.1, 2.0]}
navigation:
  goal_xy_m: [6.8, 0.0]
  goal_yaw_rad: 0.0
  expect: goal_reached
  tests: "Walking around low floor obstacles (turns and side steps between boxes), with the feet and the swept body clear of them."
trajectory: {kind: straight, start_xy_m: [0.0, 0.0], end_xy_m: [1.5, 0.0], frames: 4}
