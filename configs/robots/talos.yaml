# PAL Robotics Talos, from the example-robot-data pip package (URDF and meshes installed with it).
# All angles in radians, lengths in metres. Joint roles are looked up by name in the URDF.
name: talos
urdf: example-robot-data://robots/talos_data/robots/talos_reduced.urdf
base_link: base_link
left_sole_frame: left_sole_link
right_sole_frame: right_sole_link
foot_length_m: 0.20
foot_width_m: 0.10
joints:
  waist_yaw: torso_1_joint        # torso twist, +-1.31 rad
  waist_pitch: torso_2_joint      # torso pitch, -0.26..0.79 rad
  neck_pitch: head_1_joint
  neck_yaw: head_2_joint
  left_leg: [leg_left_1_joint, leg_left_2_joint, leg_left_3_joint, leg_left_4_joint, leg_left_5_joint, leg_left_6_joint]
  right_leg: [leg_right_1_joint, leg_right_2_joint, leg_right_3_joint, leg_right_4_joint, leg_right_5_joint, leg_right_6_joint]
  left_knee: leg_left_4_joint     # knee pitch (its effort limit bounds the lowest waist)
  right_knee: leg_right_4_joint
  left_arm: [arm_left_1_joint, arm_left_2_joint, arm_left_3_joint, arm_left_4_joint, arm_left_5_joint, arm_left_6_joint, arm_left_7_joint]
  right_arm: [arm_right_1_joint, arm_right_2_joint, arm_right_3_joint, arm_right_4_joint, arm_right_5_joint, arm_right_6_joint, arm_right_7_joint]
# The SRDF's "half_sitting" state: Talos's standard walking posture.
standard_posture:
  arm_left_1_joint: 0.25847
  arm_left_2_joint: 0.173046
  arm_left_3_joint: -0.0002
  arm_left_4_joint: -0.525366
  arm_left_7_joint: 0.1
  arm_right_1_joint: -0.25847
  arm_right_2_joint: -0.173046
  arm_right_3_joint: 0.0002
  arm_right_4_joint: -0.525366
  arm_right_7_joint: 0.1
  leg_left_3_joint: -0.411354
  leg_left_4_joint: 0.859395
  leg_left_5_joint: -0.448041
  leg_left_6_joint: -0.001708
  leg_right_3_joint: -0.411354
  leg_right_4_joint: 0.859395
  leg_right_5_joint: -0.448041
  leg_right_6_joint: -0.001708
  torso_2_joint: 0.006761
# Arms folded in front of the body (shoulders swung forward and in, elbows bent): narrows Talos
# to the width of its hips, 0.567 m (with the half-sitting arms it is 1.077 m wide). Found by a
# seeded search over the arm joints, free of arm/body collisions, that minimised the posed
# collision-geometry width (voxwalk.robot.envelope); the hands reach 0.46 m ahead of the feet.
folded_arms:
  arm_left_1_joint: -1.45
  arm_left_2_joint: 0.37
  arm_left_3_joint: -0.09
  arm_left_4_joint: -0.68
  arm_right_1_joint: 1.45
  arm_right_2_joint: -0.37
  arm_right_3_joint: 0.09
  arm_right_4_joint: -0.68
# Trinocular head rig as on HRP-2 (paper III-A): 616x472 px, 25.4 deg vertical FOV, left and right
# cameras 144 mm apart, the top camera 70 mm above the left one. The rig origin is the left camera,
# fixed to the head at the position of Talos's own RGB-D sensor (0.066, 0, 0.198 in head_2_link),
# shifted half a baseline to the left so that the pair is centred on the head.
rig:
  camera: {width_px: 616, height_px: 472, vfov_deg: 25.4}
  baseline_m: 0.144
  top_offset_m: 0.070
  parent_link: head_2_link
  xyz_m: [0.066, 0.072, 0.1982]
  rpy_rad: [0.0, 0.0, 0.0]
