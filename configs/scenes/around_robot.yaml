# The paper's Fig. 7 world: another robot (Talos, standard posture) standing at the origin, viewed
# from a circle of radius 3 m every 15 degrees (24 views), the walking robot facing the centre.
name: around_robot
description: "Fig. 7: map accumulation around a standing robot, views every 15 deg on a 3 m circle"
floor: {center_m: [0.0, 0.0], size_m: [12.0, 12.0], texel_m: 0.02}
texture: {seed: 3}
robots:
  - {robot: talos, xy_m: [0.0, 0.0], yaw_rad: 0.0, posture: standard}
trajectory:
  kind: circle
  center_m: [0.0, 0.0, 0.85]
  radius_m: 3.0
  step_deg: 15.0
