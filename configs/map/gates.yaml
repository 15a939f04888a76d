# The paper's Sec. V map for walking through the gates: 7 m deep from 3.5 m ahead of the start,
# 2 m wide, 2 cm voxels, accumulated only 2-4 m in front of the camera, p_thd 80 %.
# Height: from 4 cm (two voxels above the floor, so the floor itself is not mapped as an obstacle)
# to 2.0 m (the boards' top; the paper used 1.5 m for HRP-2, Talos stands 1.69 m).
bounds_min_m: [3.5, -1.0, 0.04]
bounds_max_m: [10.5, 1.0, 2.0]
resolution_m: 0.02
p_thd: 0.8
band_min_m: 2.0
band_max_m: 4.0
