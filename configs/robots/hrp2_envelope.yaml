# HRP-2 as numbers (no URDF here), for planning-only comparisons with the paper (Sec. V):
# "The size of a standard walking posture of HRP-2 is 0.75 m x 1.5 m" (width x height). The other
# numbers are stand-ins (not from the paper): waist height and crouch range, camera below the top,
# step lengths, and the width reached by twisting the waist.
kind: envelope
name: hrp2
note: "standard 0.75 x 1.5 m from the paper; the rest are stand-ins"
standard_waist_height_m: 0.70
standard_height_m: 1.50
lowest_waist_height_m: 0.30
camera_below_top_m: 0.20
max_step_length_m: 0.40
lowest_max_step_length_m: 0.20
x_front_m: 0.20
x_back_m: -0.20
feet_spread_m: 0.19
foot_length_m: 0.22
vfov_deg: 25.4
width_postures:
  - {torso_yaw_rad: 0.0, arms: standard, width_m: 0.75}
  - {torso_yaw_rad: 0.3, arms: standard, width_m: 0.69}
  - {torso_yaw_rad: 0.6, arms: standard, width_m: 0.62}
  - {torso_yaw_rad: 0.9, arms: standard, width_m: 0.55}
