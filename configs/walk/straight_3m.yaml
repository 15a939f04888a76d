# Walk 3 m straight ahead at the standard waist height (0.2 m steps, 0.8 s single / 0.2 s double support).
format: voxwalk-walk-spec
robot: talos
description: "3 m straight, standard posture"
step_length_m: 0.2
single_support_s: 0.8
double_support_s: 0.2
segments:
  - {distance_m: 3.0}
