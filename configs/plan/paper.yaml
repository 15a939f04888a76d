# The paper's Sec. V set-up: no obstacle from the robot to 3.5 m ahead is given a priori, the map
# is accumulated 2-4 m ahead with p_thd = 80 %, and only voxels observed several times form the
# walking planning space. Use with the robot starting at x = 0.
lookahead_m: 3.0
movable:
  p_thd: 0.8
  min_observations: 2
  prior_free_until_m: 3.5
