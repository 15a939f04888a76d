"""OpenCV's StereoBM / StereoSGBM behind the same interface (baselines for the benchmarks).

Both search ``min_disparity .. min_disparity + num_disparities16 - 1`` with ``num_disparities``
rounded up to a multiple of 16 (OpenCV's requirement) and a (2w+1)^2 block; their own speckle
filter gets the paper's Spike_area / Spike_thd when the spike filter is on, so the comparison is
made at equal post-filtering.
"""

import numpy as np

from .config import StereoConfig


def round16(n: int) -> int:
    return int((n + 15) // 16 * 16)


def opencv_match(left: np.ndarray, right: np.ndarray, cfg: StereoConfig, dmin: int, nd: int):
    """Disparity float32 [px] (inf = invalid) from cv2.StereoBM or StereoSGBM."""
    import cv2

    bs = 2 * cfg.window_half_px + 1
    nd16 = round16(nd)
    speckle_win = cfg.spike_area_px if cfg.spike else 0
    speckle_rng = int(np.ceil(cfg.spike_thd_px)) if cfg.spike else 0
    if cfg.matcher == "opencv-bm":
        m = cv2.StereoBM_create(numDisparities=nd16, blockSize=min(bs, 255))
        m.setMinDisparity(int(dmin))
        m.setSpeckleWindowSize(speckle_win)
        m.setSpeckleRange(speckle_rng)
    else:
        m = cv2.StereoSGBM_create(minDisparity=int(dmin), numDisparities=nd16, blockSize=bs,
                                  P1=8 * bs * bs, P2=32 * bs * bs, uniquenessRatio=10,
                                  speckleWindowSize=speckle_win, speckleRange=speckle_rng,
                                  mode=cv2.STEREO_SGBM_MODE_SGBM_3WAY)
    raw = m.compute(left, right)
    disp = raw.astype(np.float32) / 16.0
    disp[raw < dmin * 16] = np.inf
    return disp, nd16
