# Narrowing: twist the waist 1.1 rad and fold the arms for 1.2 m (as for the paper's second gate),
# then back to the standard posture. The upper-body CoM compensation (c_err) keeps the CoM on the pattern.
format: voxwalk-walk-spec
robot: talos
description: "twist 1.1 rad + folded arms for 6 steps"
step_length_m: 0.2
single_support_s: 0.8
double_support_s: 0.2
segments:
  - {distance_m: 0.8}
  - {distance_m: 1.2, torso_yaw_rad: 1.1, arms: folded}
  - {distance_m: 0.8}
