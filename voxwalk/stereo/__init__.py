"""Correlation stereo of the paper (III-B): SAD + sub-pixel + seven filters in Taichi, trinocular
matching, OpenCV baselines, calibration/rectification, evaluation. Never imports the simulator."""
