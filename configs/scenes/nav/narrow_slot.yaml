# Navigation suite: an opening too small for any posture. A 1.8 m corridor (inner faces y = +-0.9,
# closed behind the start and at x = 6.6) is crossed by a wall at x = 4.0 with a 0.50 m wide, 1.90 m tall slot -- wider
# than it looks from afar but narrower than Talos's narrowest posture (0.567 m, arms folded, before
# margins). The goal is behind the slot. Unlike dead_end, the way is not closed by a solid wall:
# the planner must decide from the robot's posture limits that the opening cannot be passed.
name: nav/narrow_slot
description: "Corridor ending in a 0.50 x 1.90 m slot (narrower than the folded body 0.567 m), goal behind it: stop with no_path"
start_xy_m: [0.0, 0.0]
start_yaw_rad: 0.0
floor: {center_m: [2.75, 0.0], size_m: [9.5, 5.0], texel_m: 0.02}
texture: {seed: 112}
gates:
  - name: slot_wall
    distance_m: 4.0
    width_m: 1.8
    height_m: 2.0
    thickness_m: 0.1
    opening: {width_m: 0.50, height_m: 1.90, bottom_m: 0.0}
    note: "0.50 m < 0.567 m (narrowest posture) < 0.727 m (with margins and sway): impassable"
boxes:
  - {name: back_wall, center_m: [-1.05, 0.0, 1.0], size_m: [0.1, 2.0, 2.0]}
  - {name: end_wall, center_m: [6.65, 0.0, 1.0], size_m: [0.1, 2.0, 2.0]}
  - {name: left_wall, center_m: [2.75, 0.95, 1.0], size_m: [7.7, 0.1, 2.0]}
  - {name: right_wall, center_m: [2.75, -0.95, 1.0], size_m: [7.7, 0.1, 2.0]}
navigation:
  goal_xy_m: [5.5, 0.0]
  goal_yaw_rad: 0.0
  expect: no_path
  tests: "Stopping before an opening narrower than the narrowest posture (no_path from the posture limits, not from a solid wall), with no contact."
trajectory: {kind: straight, start_xy_m: [0.0, 0.0], end_xy_m: [1.5, 0.0], frames: 4}
