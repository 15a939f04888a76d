# A calibration target: a 10 x 7 squares chessboard (9 x 6 inner corners, 6 cm squares) facing -x,
# viewed from seeded random poses about 1.6 m away (voxwalk capture --trajectory random).
name: chessboard
description: "Chessboard for stereo calibration tests"
floor: {center_m: [2.0, 0.0], size_m: [8.0, 8.0], texel_m: 0.02}
chessboards:
  - {name: board, center_m: [2.0, 0.0, 1.3], rpy_rad: [0.0, 0.0, 0.0], inner_corners: [9, 6], square_m: 0.06}
trajectory: {kind: random, center_m: [2.0, 0.0, 1.3], radius_m: 1.5, frames: 12}
