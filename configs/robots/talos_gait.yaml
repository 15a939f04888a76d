# Talos gait limits and sway, measured in PyBullet by
#   .venv/bin/python benchmarks/gait.py --write --json-out /tmp/gait_final3.json
# (written by --write; do not edit by hand). Step limits = 0.8 x the largest size walked
# reliably (it and every smaller size passed), capped by the walker's max_step_length_m
# (0.4 m foot-to-foot); the top-level limits hold for every posture (min).
# turn: foot yaw change per step [rad] (turn in place, left foot first). Sway [m]: max deviation
# in the heading frame of the pelvis from the mid-feet point, and of the upper body beyond its
# static extent, plus 0.01 m; min_feet_spread_m is the walker's 0.10 m collision check.
# max_forward_step_by_waist: [waist m, 0.8 x the longest forward step its kinematic check
# accepts] (open-loop pattern + leg IK, no physics; the dynamic limits above also apply).
# Loaded by voxwalk.robot.gait.load_gait('talos').
robot: talos
max_forward_step_m: 0.02
max_backward_step_m: 0.0
max_side_step_m: 0.0
max_turn_step_rad: 0.0
nominal_feet_spread_m: 0.17
min_feet_spread_m: 0.1
safety_factor: 0.8
sway_margin_m: 0.01
limits_by_posture:
  standard:
    waist_height_m: 1.019
    torso_yaw_rad: 0.0
    arms: standard
    max_forward_step_m: 0.28
    max_backward_step_m: 0.32
    max_side_step_m: 0.23
    max_turn_step_rad: 0.6
  ducked:
    waist_height_m: 0.7
    torso_yaw_rad: 0.0
    arms: standard
    max_forward_step_m: 0.02
    max_backward_step_m: 0.02
    max_side_step_m: 0.12
    max_turn_step_rad: 0.12
  twisted_folded:
    waist_height_m: 1.019
    torso_yaw_rad: 1.1
    arms: folded
    max_forward_step_m: 0.2
    max_backward_step_m: 0.0
    max_side_step_m: 0.0
    max_turn_step_rad: 0.0
max_forward_step_by_waist:
- - 0.7
  - 0.02
- - 0.75
  - 0.08
- - 0.8
  - 0.14
- - 0.85
  - 0.28
- - 0.9
  - 0.36
- - 0.95
  - 0.36
- - 1.019
  - 0.32
sway:
  forward:
    standard:
      pelvis_left_m: 0.063
      pelvis_right_m: 0.093
      pelvis_forward_m: 0.087
      pelvis_back_m: 0.077
      body_left_m: 0.064
      body_right_m: 0.092
      body_forward_m: 0.077
      body_back_m: 0.085
    ducked:
      pelvis_left_m: 0.076
      pelvis_right_m: 0.096
      pelvis_forward_m: 0.018
      pelvis_back_m: 0.018
      body_left_m: 0.077
      body_right_m: 0.095
      body_forward_m: 0.01
      body_back_m: 0.026
    twisted_folded:
      pelvis_left_m: 0.029
      pelvis_right_m: 0.12
      pelvis_forward_m: 0.047
      pelvis_back_m: 0.088
      body_left_m: 0.029
      body_right_m: 0.121
      body_forward_m: 0.038
      body_back_m: 0.096
  backward:
    standard:
      pelvis_left_m: 0.063
      pelvis_right_m: 0.093
      pelvis_forward_m: 0.101
      pelvis_back_m: 0.092
      body_left_m: 0.064
      body_right_m: 0.092
      body_forward_m: 0.092
      body_back_m: 0.1
    ducked:
      pelvis_left_m: 0.076
      pelvis_right_m: 0.096
      pelvis_forward_m: 0.018
      pelvis_back_m: 0.018
      body_left_m: 0.077
      body_right_m: 0.095
      body_forward_m: 0.01
      body_back_m: 0.026
    twisted_folded:
      pelvis_left_m: 0.028
      pelvis_right_m: 0.122
      pelvis_forward_m: 0.01
      pelvis_back_m: 0.046
      body_left_m: 0.028
      body_right_m: 0.123
      body_forward_m: 0.01
      body_back_m: 0.054
  side:
    standard:
      pelvis_left_m: 0.12
      pelvis_right_m: 0.124
      pelvis_forward_m: 0.015
      pelvis_back_m: 0.01
      body_left_m: 0.121
      body_right_m: 0.124
      body_forward_m: 0.01
      body_back_m: 0.016
    ducked:
      pelvis_left_m: 0.108
      pelvis_right_m: 0.111
      pelvis_forward_m: 0.014
      pelvis_back_m: 0.013
      body_left_m: 0.109
      body_right_m: 0.111
      body_forward_m: 0.01
      body_back_m: 0.021
    twisted_folded:
      pelvis_left_m: 0.05
      pelvis_right_m: 0.111
      pelvis_forward_m: 0.01
      pelvis_back_m: 0.032
      body_left_m: 0.049
      body_right_m: 0.109
      body_forward_m: 0.01
      body_back_m: 0.04
  turn:
    standard:
      pelvis_left_m: 0.083
      pelvis_right_m: 0.093
      pelvis_forward_m: 0.018
      pelvis_back_m: 0.01
      body_left_m: 0.083
      body_right_m: 0.092
      body_forward_m: 0.01
      body_back_m: 0.017
    ducked:
      pelvis_left_m: 0.088
      pelvis_right_m: 0.096
      pelvis_forward_m: 0.014
      pelvis_back_m: 0.013
      body_left_m: 0.089
      body_right_m: 0.095
      body_forward_m: 0.01
      body_back_m: 0.021
    twisted_folded:
      pelvis_left_m: 0.046
      pelvis_right_m: 0.101
      pelvis_forward_m: 0.01
      pelvis_back_m: 0.032
      body_left_m: 0.046
      body_right_m: 0.099
      body_forward_m: 0.01
      body_back_m: 0.04
