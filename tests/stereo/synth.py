"""Synthetic stereo pairs with known disparity for the stereo tests."""

import numpy as np


def smooth_texture(rng, H, W, blur=1.5):
    import cv2

    t = rng.integers(0, 256, (H, W)).astype(np.float32)
    t = cv2.GaussianBlur(t, (0, 0), blur)
    t = (t - t.min()) / max(t.max() - t.min(), 1e-6) * 255
    return t


def warp_triple(rng, H, W, disp_fn, ratio=0.5, blur=1.5):
    """(left, right, top, true disparity) sampled from one texture, fronto-parallel pieces:

    right(x - d, y) = left(x, y) and top(x, y + d * ratio) = left(x, y) (the top camera is above).
    """
    import cv2

    big = smooth_texture(rng, H + 64, W + 64, blur)
    ys, xs = np.mgrid[0:H, 0:W].astype(np.float32)
    d = disp_fn(xs, ys).astype(np.float32)
    left = cv2.remap(big, xs + 32, ys + 32, cv2.INTER_LINEAR)
    right = cv2.remap(big, xs + 32 + d, ys + 32, cv2.INTER_LINEAR)
    top = cv2.remap(big, xs + 32, ys + 32 - d * ratio, cv2.INTER_LINEAR)
    u8 = lambda a: np.rint(a).astype(np.uint8)  # noqa: E731
    return u8(left), u8(right), u8(top), d


def warp_pair(rng, H, W, disp_fn, blur=1.5):
    """(left, right, true disparity): right(x - d(x, y), y) = left(x, y), built by sampling one texture."""
    left, right, _, d = warp_triple(rng, H, W, disp_fn, 0.5, blur)
    return left, right, d
