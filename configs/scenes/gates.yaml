# The paper's Section V world (three boards across the walking axis), scaled to Talos.
# Robot standard walking posture (configs/robots/talos.yaml, SRDF half-sitting), measured by
# voxwalk.robot.envelope from the URDF's collision geometry: height 1.693 m (top of the head),
# width 1.078 m (the half-sitting grippers stand out), narrowest width 0.567 m (arms folded),
# lowest safe waist 0.719 m -> lowest body height 1.393 m. Planner margins: 0.05 m above the head,
# 0.10 m beside the body (both sides together).
# Boards: 2 m x 2 m, 5 cm thick; board mid-planes at x = 4, 7, 10 m (robot 4 m before the first,
# 3 m between boards), all lengths in metres.
name: gates
description: "Three gates: duck under gate 1, narrow for gate 2, stop before gate 3 (paper Sec. V, Talos scale)"
start_xy_m: [0.0, 0.0]
start_yaw_rad: 0.0
floor: {center_m: [6.0, 0.0], size_m: [24.0, 10.0], texel_m: 0.02}
texture: {seed: 7, texel_m: 0.01, contrast: 1.0, blur_texels: 0.6}
gates:
  - name: gate1
    distance_m: 4.0
    width_m: 2.0
    height_m: 2.0
    thickness_m: 0.05
    opening: {width_m: 1.0, height_m: 1.50, bottom_m: 0.0}
    note: "1.50 m = 89% of Talos's 1.693 m standard height: forces ducking to a waist of about 0.77 m (body 1.44 m + 0.05 m margin); 85% (1.44 m) would be below the lowest safe body height 1.393 m + margin, i.e. impassable. 1.0 m wide as in the paper, which is narrower than the 1.078 m half-sitting width: the robot also twists its waist a little here"
  - name: gate2
    distance_m: 7.0
    width_m: 2.0
    height_m: 2.0
    thickness_m: 0.05
    opening: {width_m: 0.80, height_m: 1.90, bottom_m: 0.0}
    note: "0.80 m wide (as in the paper): between the narrowest posture 0.567 m and the standard 1.078 m, so with the 0.10 m margin the body must narrow to <= 0.70 m (arms folded); 1.90 m tall: no ducking"
  - name: gate3
    distance_m: 10.0
    width_m: 2.0
    height_m: 2.0
    thickness_m: 0.05
    opening: {width_m: 0.40, height_m: 1.00, bottom_m: 0.0}
    note: "0.40 m x 1.00 m: narrower than the narrowest posture (0.567 m) and lower than the lowest safe body height (1.393 m): impassable, the plan stops before it"
trajectory:
  kind: straight
  start_xy_m: [0.0, 0.0]
  end_xy_m: [1.5, 0.0]
  frames: 4
