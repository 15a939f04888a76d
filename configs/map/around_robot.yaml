# The paper's Fig. 7 mapping space around the standing robot (1 m x 1 m x 1.7 m for HRP-2),
# widened to 1.2 m x 1.2 m x 1.8 m for Talos (0.76 m wide with the arms down, 1.76 m tall).
# Starts 2 cm above the floor so the floor is not mapped as part of the robot.
bounds_min_m: [-0.6, -0.6, 0.02]
bounds_max_m: [0.6, 0.6, 1.82]
resolution_m: 0.02
p_thd: 0.5
band_min_m: 0.0
band_max_m: null
