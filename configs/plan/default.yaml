# Default planner settings (the same as PlanConfig's defaults, written out). Lengths in metres.
height_margin_m: 0.05        # clearance above the head
width_margin_m: 0.10         # clearance beside the body, both sides together
depth_margin_m: 0.03
lookahead_m: 3.0             # walking planning space ahead of the body's front
nominal_step_length_m: 0.20
step_reach_fraction: 0.7     # of the joint ranges' longest step at the waist height
min_step_length_m: 0.03
max_waist_change_m: 0.03     # per step
max_width_change_m: 0.08     # per step
single_support_s: 0.8
double_support_s: 0.2
movable:
  min_observations: 1
  p_thd: null                # null = the map's own threshold
  unobserved_is_free: false  # Unknown / Hidden / rarely observed voxels are not free
  ground_clearance_m: 0.05
  free_above_map: false
  prior_free_until_m: null
envelope:
  joint_margin_rad: 0.05
  knee_torque_fraction: 0.8  # single-support static knee torque <= 80% of the effort limit
