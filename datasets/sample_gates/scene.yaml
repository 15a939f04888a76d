name: gates
description: 'Three gates: duck under gate 1, narrow for gate 2, stop before gate
  3 (paper Sec. V, Talos scale)'
start_xy_m:
- 0.0
- 0.0
start_yaw_rad: 0.0
floor:
  enabled: true
  center_m:
  - 6.0
  - 0.0
  size_m:
  - 24.0
  - 10.0
  texel_m: 0.02
texture:
  seed: 7
  texel_m: 0.01
  contrast: 1.0
  blur_texels: 0.6
gates:
- name: gate1
  distance_m: 4.0
  lateral_m: 0.0
  width_m: 2.0
  height_m: 2.0
  thickness_m: 0.05
  opening:
    width_m: 1.0
    height_m: 1.44
    bottom_m: 0.0
    lateral_m: 0.0
  note: 'opening height 1.44 m = 85% of Talos''s 1.69 m standing height: forces ducking;
    1.0 m wide as in the paper'
- name: gate2
  distance_m: 7.0
  lateral_m: 0.0
  width_m: 2.0
  height_m: 2.0
  thickness_m: 0.05
  opening:
    width_m: 0.62
    height_m: 1.9
    bottom_m: 0.0
    lateral_m: 0.0
  note: '0.62 m wide: narrower than the 0.76 m standard width, wider than the narrowest
    twisted/folded width; tall'
- name: gate3
  distance_m: 10.0
  lateral_m: 0.0
  width_m: 2.0
  height_m: 2.0
  thickness_m: 0.05
  opening:
    width_m: 0.4
    height_m: 1.0
    bottom_m: 0.0
    lateral_m: 0.0
  note: '0.40 m x 1.00 m: narrower than any Talos posture and lower than its lowest
    safe height: impassable'
boxes: []
chessboards: []
robots: []
trajectory:
  kind: straight
  start_xy_m:
  - 0.0
  - 0.0
  end_xy_m:
  - 1.5
  - 0.0
  center_m:
  - 0.0
  - 0.0
  - 0.8
  radius_m: 3.0
  step_deg: 15.0
  frames: 4
  pitch_down_deg: null
source: /work/main/configs/scenes/gates.yaml
