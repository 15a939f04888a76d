"""Synthetic stereo pairs with known disparity for the stereo tests."""

import numpy as np


def smooth_texture(rng, H, W, blur=1.5):
    import cv2

    t = rng.integers(0, 256, (H, W)).astype(np.float32)
    t = cv2.GaussianBlur(t, (0, 0), blur)
    t = (t - t.min()) / max(t.max() - t.min(), 1e-6) * 255
    return t


def warp_pair(rng, H, W, disp_fn, blur=1.5):
    """(left, right, true disparity): right(x - d(x, y), y) = left(x, y), built by sampling one texture."""
    import cv2

    big = smooth_texture(rng, H, W + 64, blur)
    ys, xs = np.mgrid[0:H, 0:W].astype(np.float32)
    d = disp_fn(xs, ys).astype(np.float32)
    # left(x) = T(x + 32), right(x') = T(x' + d(x'..) + 32): for fronto-parallel pieces use d at x'
    left = cv2.remap(big, xs + 32, ys, cv2.INTER_LINEAR)
    right = cv2.remap(big, xs + 32 + d, ys, cv2.INTER_LINEAR)
    return np.rint(left).astype(np.uint8), np.rint(right).astype(np.uint8), d
