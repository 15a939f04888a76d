# Navigation suite: configs/scenes/bar_corridor.yaml (the README's failure case of the defaults)
# with a goal behind it and walls that make it the only way. A low bar (a 2.4 m board at x = 3 with
# a 1.3 x 1.46 m opening: body <= 1.41 m, near the lowest safe 1.393 m), then a 0.80 m wide,
# 0.80 m long corridor between two 1.8 m tall boxes at x = 5.6..6.4 (wider than the folded body
# 0.567 m + ~0.16 m, narrower than the standard 1.078 m: arms folded), then the goal 1.4 m past
# the boxes, before the end wall at x = 9. Side walls at y = +-1.2 (the bar board's edges) leave
# only 0.2 m beside each box, and a back wall closes the start.
name: nav/bar_corridor
description: "Low bar (1.3 x 1.46 m), then a 0.80 m corridor between two boxes, goal behind them; side walls: no way around"
start_xy_m: [0.0, 0.0]
start_yaw_rad: 0.0
floor: {center_m: [4.0, 0.0], size_m: [12.0, 5.0], texel_m: 0.02}
texture: {seed: 104}
gates:
  - {name: bar, distance_m: 3.0, width_m: 2.4, height_m: 2.2, opening: {width_m: 1.3, height_m: 1.46}}
boxes:
  - {name: left_box, center_m: [6.0, 0.70, 0.9], size_m: [0.8, 0.6, 1.8]}
  - {name: right_box, center_m: [6.0, -0.70, 0.9], size_m: [0.8, 0.6, 1.8]}
  - {name: wall, center_m: [9.0, 0.0, 1.0], size_m: [0.1, 3.0, 2.0]}
  - {name: back_wall, center_m: [-1.05, 0.0, 1.0], size_m: [0.1, 2.6, 2.0]}
  - {name: left_wall, center_m: [4.0, 1.25, 1.0], size_m: [10.2, 0.1, 2.0]}
  - {name: right_wall, center_m: [4.0, -1.25, 1.0], size_m: [10.2, 0.1, 2.0]}
navigation:
  goal_xy_m: [7.8, 0.0]
  goal_yaw_rad: 0.0
  expect: goal_reached
  tests: "Duck under the bar, fold the arms for the 0.80 m gap between the boxes, and unfold only once the body is past them (the boxes' inner sides are seen at grazing angles)."
trajectory: {kind: straight, start_xy_m: [0.0, 0.0], end_xy_m: [1.5, 0.0], frames: 4}
