# Navigation suite: an opening offset sideways from the start line. A 6 m wide wall at x = 3.0 (the
# whole room's width; side walls at y = +-3.0, a back wall and a front wall at x = 7.0 close the room) with a 1.5 m wide,
# 2.0 m tall opening centred at y = +1.25 (y = 0.5..2.0). Walking straight ahead, Talos's 1.078 m
# wide body (y = -0.54..0.54) hits the wall; it must side-step or walk diagonally 1.25 m to the
# left, pass upright (1.5 m > 1.078 m + ~0.16 m margins and sway), and come back to the goal on the
# start line behind the wall.
name: nav/offset_opening
description: "Wall across the room with a 1.5 x 2.0 m opening 1.25 m to the left of the start line; goal straight ahead behind the wall"
start_xy_m: [0.0, 0.0]
start_yaw_rad: 0.0
floor: {center_m: [3.0, 0.0], size_m: [9.0, 7.0], texel_m: 0.02}
texture: {seed: 102}
gates:
  - name: offset_wall
    distance_m: 3.0
    lateral_m: 0.0
    width_m: 6.0
    height_m: 2.0
    thickness_m: 0.1
    opening: {width_m: 1.5, height_m: 2.0, bottom_m: 0.0, lateral_m: 1.25}
    note: "opening y = 0.5..2.0: the start line y = 0 is 0.5 m right of its edge; 1.5 m leaves the standard body 0.42 m"
boxes:
  - {name: back_wall, center_m: [-1.05, 0.0, 1.0], size_m: [0.1, 6.2, 2.0]}
  - {name: front_wall, center_m: [7.05, 0.0, 1.0], size_m: [0.1, 6.2, 2.0]}
  - {name: left_wall, center_m: [3.0, 3.05, 1.0], size_m: [8.2, 0.1, 2.0]}
  - {name: right_wall, center_m: [3.0, -3.05, 1.0], size_m: [8.2, 0.1, 2.0]}
navigation:
  goal_xy_m: [6.0, 0.0]
  goal_yaw_rad: 0.0
  expect: goal_reached
  tests: "Side steps or a diagonal path: the only opening is offset 1.25 m sideways from the start line, so walking straight ahead stops at the wall."
trajectory: {kind: straight, start_xy_m: [0.0, 0.0], end_xy_m: [1.5, 0.0], frames: 4}
