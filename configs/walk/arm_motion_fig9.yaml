# Paper Fig. 9/10: walk 3 m; from 3 s after the start of walking the right arm stretches forward
# and the left arm sideways, over 5 s. Run it twice: as it is (with compensation) and with
# --no-compensation (or walk: {compensation: false}). arm_* offsets are added to the standard posture.
format: voxwalk-walk-spec
robot: talos
description: "Fig. 9/10 arm motion during a 3 m walk"
step_length_m: 0.2
single_support_s: 0.8
double_support_s: 0.2
segments:
  - {distance_m: 3.0}
arm_motion:
  start_s: 3.0
  duration_s: 5.0
  offsets_rad:
    arm_right_2_joint: -1.3   # right arm up (abduction) ...
    arm_right_1_joint: 1.3    # ... and swung forward: stretched forward
    arm_left_2_joint: 1.3     # left arm sideways
