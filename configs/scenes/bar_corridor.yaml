# A known failure case of `voxwalk run`'s default walking planning space (README, "Honest limits"):
# a low bar (1.3 x 1.46 m opening) at 3 m, then a 0.80 m wide, 0.80 m long corridor between two
# 1.8 m tall boxes at x = 5.6..6.4 m, and a wall at 9 m. The stereo map sees the boxes' front faces
# but hardly their inner sides (grazing angles), so with unobserved space free the plan unfolds the
# arms while the body is still between the boxes.
#   voxwalk run --scene bar_corridor --out OUT --closed-loop      # falls at 45 s after hitting the boxes
name: bar_corridor
description: "Low bar, then a 0.80 m corridor between two boxes, then a wall (a failure case of the defaults)"
floor: {center_m: [5.0, 0.0], size_m: [16.0, 8.0], texel_m: 0.02}
texture: {seed: 21}
gates:
  - {name: bar, distance_m: 3.0, width_m: 2.4, height_m: 2.2, opening: {width_m: 1.3, height_m: 1.46}}
boxes:
  - {name: left_box, center_m: [6.0, 0.70, 0.9], size_m: [0.8, 0.6, 1.8]}
  - {name: right_box, center_m: [6.0, -0.70, 0.9], size_m: [0.8, 0.6, 1.8]}
  - {name: wall, center_m: [9.0, 0.0, 1.0], size_m: [0.1, 3.0, 2.0]}
