# Ducking: 0.8 m standard, then 1.2 m with the waist 25 cm lower (shorter 0.15 m steps), then back up.
# Height changes ramp by at most max_height_change_m per step (default 0.10 m); within a step the
# pattern generator blends z_c smoothly.
format: voxwalk-walk-spec
robot: talos
description: "duck: waist lowered 0.25 m for 7 steps and back up"
step_length_m: 0.2
single_support_s: 0.8
double_support_s: 0.2
segments:
  - {distance_m: 0.8}
  - {distance_m: 1.2, waist_drop_m: 0.25, step_length_m: 0.15}
  - {distance_m: 0.8}
