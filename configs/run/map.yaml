# The map/plan settings of configs/run/gates.yaml as stand-alone stage configs (voxwalk map/plan --config).
bounds_min_m:
- 0.5
- -1.0
- 0.04
bounds_max_m:
- 11.0
- 1.0
- 1.7
resolution_m: 0.02
p_thd: 0.8
band_min_m: 2.0
band_max_m: 5.0
