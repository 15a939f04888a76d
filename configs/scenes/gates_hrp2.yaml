# The paper's own numbers (Sec. V) for planning-only comparisons with the paper: HRP-2's standard
# walking posture is 0.75 m wide x 1.5 m high. Boards 2 m x 2 m at 4, 7 and 10 m; openings
# 1.0 x 1.2 m (nearest, forces ducking) and 0.8 x 1.6 m (forces twisting the waist). The paper
# does not give the third opening; the robot "walks until it can't pass", so gate 3 is made
# impassable here (0.4 x 0.9 m).
name: gates_hrp2
description: "Paper Sec. V world at HRP-2 scale (planning-only comparisons)"
start_xy_m: [0.0, 0.0]
floor: {center_m: [6.0, 0.0], size_m: [24.0, 10.0], texel_m: 0.02}
texture: {seed: 11}
gates:
  - {name: gate1, distance_m: 4.0, opening: {width_m: 1.0, height_m: 1.2}, note: "paper: 1.0 x 1.2 m"}
  - {name: gate2, distance_m: 7.0, opening: {width_m: 0.8, height_m: 1.6}, note: "paper: 0.8 x 1.6 m"}
  - {name: gate3, distance_m: 10.0, opening: {width_m: 0.4, height_m: 0.9}, note: "not in the paper: impassable"}
trajectory: {kind: straight, start_xy_m: [0.0, 0.0], end_xy_m: [1.5, 0.0], frames: 4}
