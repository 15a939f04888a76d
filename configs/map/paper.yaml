# The paper's Fig. 6 grid (Sec. III-C): 2 cm voxels, 2.5-7.5 m ahead of the robot, 2 m wide,
# 2 m high from 0.5 m under the floor: 251 x 101 x 101 = 2,560,451 voxels, 4 bytes each (~10 MB).
bounds_min_m: [2.5, -1.0, -0.5]
bounds_max_m: [7.5, 1.0, 1.5]
resolution_m: 0.02
p_thd: 0.5
band_min_m: 0.0
band_max_m: null
