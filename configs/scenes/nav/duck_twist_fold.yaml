# Navigation suite: one opening that needs every posture change at once. A wall across a closed
# 5 m wide room at x = 3.5 with a 0.85 m wide, 1.47 m tall opening on the start line. Height: body
# <= 1.42 m (the lowest safe body is 1.393 m, the standard 1.693 m): duck almost to the lowest
# waist. Width: 0.85 m is less than the standard 1.078 m (and than the twisted 0.81 m with its sway)
# and just more than the folded 0.567 m plus the measured sway and margins (~0.18 m): fold the arms
# (the folded postures of the narrowing path also twist the waist).
name: nav/duck_twist_fold
description: "Wall with a 0.85 x 1.47 m opening: duck, twist and fold together to pass"
start_xy_m: [0.0, 0.0]
start_yaw_rad: 0.0
floor: {center_m: [2.75, 0.0], size_m: [9.5, 6.0], texel_m: 0.02}
texture: {seed: 109}
gates:
  - name: slot_wall
    distance_m: 3.5
    width_m: 5.0
    height_m: 2.0
    thickness_m: 0.1
    opening: {width_m: 0.85, height_m: 1.47, bottom_m: 0.0, lateral_m: 0.0}
    note: "0.85 m: folded 0.567 m + ~0.18 m sway and margins + a voxel per side fits; 1.47 m: lowest body 1.393 m + 0.05 m = 1.443 m fits"
boxes:
  - {name: back_wall, center_m: [-1.05, 0.0, 1.0], size_m: [0.1, 5.2, 2.0]}
  - {name: front_wall, center_m: [6.55, 0.0, 1.0], size_m: [0.1, 5.2, 2.0]}
  - {name: left_wall, center_m: [2.75, 2.55, 1.0], size_m: [7.7, 0.1, 2.0]}
  - {name: right_wall, center_m: [2.75, -2.55, 1.0], size_m: [7.7, 0.1, 2.0]}
navigation:
  goal_xy_m: [5.5, 0.0]
  goal_yaw_rad: 0.0
  expect: goal_reached
  tests: "Combining the three posture changes in one opening: waist lowered near its limit, torso twisted and arms folded, then restored behind the wall."
trajectory: {kind: straight, start_xy_m: [0.0, 0.0], end_xy_m: [1.5, 0.0], frames: 4}
