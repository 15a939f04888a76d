# voxwalk run on the gates scene: RunConfig's defaults written out (tests/online checks they agree).
# The map and plan sections are the same as configs/run/map.yaml and configs/run/plan.yaml, which
# the file chain of `make demo` passes to `voxwalk map` and `voxwalk plan`. Lengths in metres.
depth: stereo                 # or gt: the renderer's exact depth
steps_per_cycle: 2            # steps walked between two views
scan_offsets_deg: [10.0, -8.0, 20.0]   # extra neck pitch of the initial scan and of idle views
initial_scan: true
max_idle_views: 4
map:
  bounds_min_m: [0.5, -1.0, 0.04]     # 2 voxels above the floor
  bounds_max_m: [11.0, 1.0, 1.70]     # up to Talos's standard height; above counts as free
  resolution_m: 0.02
  p_thd: 0.8                          # paper Sec. V
  band_min_m: 2.0                     # accumulate 2..5 m in front of the camera
  band_max_m: 5.0
plan:
  width_margin_m: 0.16              # both sides together: covers the walk's lateral sway (-5..+7.5 cm)
  movable:
    p_thd: 0.8
    min_observations: 2
    prior_free_until_m: 3.5           # paper: no obstacle within 3.5 m of the start is given
    free_above_map: true
    unobserved_is_free: true          # the paper's walking planning space: observed voxels only
