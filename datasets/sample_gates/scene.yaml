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
    height_m: 1.5
    bottom_m: 0.0
    lateral_m: 0.0
  note: '1.50 m = 89% of Talos''s 1.693 m standard height: forces ducking to a waist
    of about 0.77 m (body 1.44 m + 0.05 m margin); 85% (1.44 m) would be below the
    lowest safe body height 1.393 m + margin, i.e. impassable. 1.0 m wide as in the
    paper, which is narrower than the 1.077 m half-sitting width: the robot also twists
    its waist a little here'
- name: gate2
  distance_m: 7.0
  lateral_m: 0.0
  width_m: 2.0
  height_m: 2.0
  thickness_m: 0.05
  opening:
    width_m: 0.8
    height_m: 1.9
    bottom_m: 0.0
    lateral_m: 0.0
  note: '0.80 m wide (as in the paper): between the narrowest posture 0.567 m and
    the standard 1.077 m, so with the 0.10 m margin the body must narrow to <= 0.70
    m (waist twist 1.1 rad); 1.90 m tall: no ducking'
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
  note: '0.40 m x 1.00 m: narrower than the narrowest posture (0.567 m) and lower
    than the lowest safe body height (1.393 m): impassable, the plan stops before
    it'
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
