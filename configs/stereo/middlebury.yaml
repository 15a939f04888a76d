# voxwalk stereo on real Middlebury-style pairs (e.g. skimage's motorcycle): a smaller window.
# The disparity range comes from each scene's calib.txt (ndisp) unless given here.
window_half_px: 7
