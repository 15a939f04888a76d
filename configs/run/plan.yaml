# The map/plan settings of configs/run/gates.yaml as stand-alone stage configs (voxwalk map/plan --config).
movable:
  p_thd: 0.8
  min_observations: 2
  prior_free_until_m: 3.5
  free_above_map: true
  unobserved_is_free: true
