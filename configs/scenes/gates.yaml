# The paper's Section V world (three boards across the walking axis), scaled to Talos.
# Robot standard walking posture (configs/robots/talos.yaml, SRDF half-sitting): height 1.69 m
# (top of the head), width about 0.76 m with the arms down; the narrowest width (waist twisted,
# arms folded) is about 0.5 m (voxwalk.robot.envelope computes both).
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
    opening: {width_m: 1.0, height_m: 1.44, bottom_m: 0.0}
    note: "opening height 1.44 m = 85% of Talos's 1.69 m standing height: forces ducking; 1.0 m wide as in the paper"
  - name: gate2
    distance_m: 7.0
    width_m: 2.0
    height_m: 2.0
    thickness_m: 0.05
    opening: {width_m: 0.62, height_m: 1.90, bottom_m: 0.0}
    note: "0.62 m wide: narrower than the 0.76 m standard width, wider than the narrowest twisted/folded width; tall"
  - name: gate3
    distance_m: 10.0
    width_m: 2.0
    height_m: 2.0
    thickness_m: 0.05
    opening: {width_m: 0.40, height_m: 1.00, bottom_m: 0.0}
    note: "0.40 m x 1.00 m: narrower than any Talos posture and lower than its lowest safe height: impassable"
trajectory:
  kind: straight
  start_xy_m: [0.0, 0.0]
  end_xy_m: [1.5, 0.0]
  frames: 4
