# The map/plan settings of configs/run/gates.yaml as stand-alone stage configs (voxwalk map/plan --config).
width_margin_m: 0.16   # both sides together: covers the walk's lateral sway (-5..+7.5 cm)
movable:
  p_thd: 0.8
  min_observations: 2
  prior_free_until_m: 3.5
  free_above_map: true
  unobserved_is_free: true
