# voxwalk stereo: the paper's defaults (III-B). Use with --config; flags override.
# paper = SAD + sub-pixel + the seven filters in Taichi; opencv-bm / opencv-sgbm = OpenCV's matchers
matcher: paper
# half window size w: SAD over a (2w+1)x(2w+1) window [px] (paper: 15)
window_half_px: 15
# nearest depth searched [m] (paper: 1 m); sets the largest disparity
min_depth_m: 1.0
# farthest depth searched [m] (paper: 10 m); sets the smallest disparity
max_depth_m: 10.0
# smallest disparity searched [px]; overrides max_depth_m
min_disparity_px: null
# number of disparities searched; overrides min_depth_m
num_disparities: null
# pre-filter both images like StereoBM: clip(I - local mean, -cap, cap); 0 = raw intensities as in the paper
prefilter_cap: 31
# window of the pre-filter's local mean [px] (odd)
prefilter_size_px: 15
# quadratic (parabola) fit around the SAD minimum (paper III-B-1)
subpixel: true
# competitive filter: per scan line keep only the best left pixel for each right pixel
competitive: true
# limit filter: drop minima at the ends of the disparity range
limit: true
# minimum-SAD filter: drop matches whose SAD is too large
min_sad: true
# minimum-SAD threshold: mean absolute difference per window pixel [grey levels, after the pre-filter]
min_sad_thd: 9.5
# sharpness filter, eq. (2): drop flat minima
sharpness: true
# Sharp_thd of eq. (2): minimum sharpness 1 - S(d)/mean(S(d-1), S(d+1))
sharp_thd: 0.1
# window side [px] for which sharp_thd holds; scaled by sharp_ref_window_px / (2w+1) (null = as is)
sharp_ref_window_px: 15
# texture mask filter: drop pixels whose window has too little intensity variation
texture: true
# texture threshold: mean |intensity gradient| along the epipolar line(s) in the window [grey levels/px]
texture_thd: 0.3
# spike filter: drop small regions bounded by disparity jumps
spike: true
# Spike_area: regions with fewer pixels are removed (paper: 300)
spike_area_px: 300
# Spike_thd: disparity jump that bounds a region [px] (paper: 5)
spike_thd_px: 5.0
# add the top camera: sum the horizontal and vertical pairs' SAD per depth hypothesis
trinocular: false
# row bands matched in parallel by the Taichi kernel (default: number of CPU threads)
bands: null
# also write a PLY point cloud per frame (Open3D)
write_cloud: false
# depth beyond this is written as inf [m] (default: no limit)
max_range_m: null
