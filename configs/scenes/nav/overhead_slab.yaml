# Navigation suite: a deep overhead obstacle that cannot be avoided. A 1.6 m wide walkway between two
# 2 m tall walls (inner faces y = +-0.8), closed behind the start and at x = 7.0, crossed by a ceiling slab from
# x = 3.0 to 4.2 (1.2 m deep, several steps) with its underside at 1.55 m. Talos stands 1.693 m
# (+0.05 m margin above the head): it must lower its waist before the slab's front edge (body
# <= 1.50 m, i.e. waist about 0.83 m; the lowest safe body is 1.393 m) and stay low until the head
# is past the slab's back edge -- whose underside is not visible from far away.
name: nav/overhead_slab
description: "1.6 m walkway under a 1.2 m deep ceiling slab with its underside at 1.55 m: duck through, stay low until past it"
start_xy_m: [0.0, 0.0]
start_yaw_rad: 0.0
floor: {center_m: [3.0, 0.0], size_m: [9.0, 4.0], texel_m: 0.02}
texture: {seed: 103}
boxes:
  - {name: back_wall, center_m: [-1.05, 0.0, 1.0], size_m: [0.1, 1.8, 2.0]}
  - {name: end_wall, center_m: [7.05, 0.0, 1.0], size_m: [0.1, 1.8, 2.0]}
  - {name: left_wall, center_m: [3.0, 0.85, 1.0], size_m: [8.0, 0.1, 2.0]}
  - {name: right_wall, center_m: [3.0, -0.85, 1.0], size_m: [8.0, 0.1, 2.0]}
  - {name: slab, center_m: [3.6, 0.0, 1.65], size_m: [1.2, 1.8, 0.2]}
navigation:
  goal_xy_m: [6.0, 0.0]
  goal_yaw_rad: 0.0
  expect: goal_reached
  tests: "Ducking under a deep overhead obstacle that walls make unavoidable: the waist goes down before the slab and rises only once the head is past its back edge."
trajectory: {kind: straight, start_xy_m: [0.0, 0.0], end_xy_m: [1.5, 0.0], frames: 4}
