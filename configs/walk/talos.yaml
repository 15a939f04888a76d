# Walk config for Talos (loaded before any --config file; see voxwalk/walking/config.py for every key).
# The simulator uses example-robot-data's box-foot variant of the same URDF (same joints, flat
# 0.21 x 0.13 m soles), whose flat soles with soft contacts give a well-defined centre of pressure.
sim_urdf: example-robot-data://robots/talos_data/robots/talos_reduced_box.urdf
# min_waist_height_m is left null: the lowest safe waist of the robot envelope (the planner's).
max_waist_height_m: 1.04
