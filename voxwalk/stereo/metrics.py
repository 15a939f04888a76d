"""Middlebury-style disparity metrics.

Over the pixels with ground truth (finite GT): ``invalid_pct`` = % of them without a predicted
disparity; over the pixels with both (``valid``): ``bad_T_pct`` = % with |error| > T px for
T = 0.5, 1, 2, 4, ``avgerr_px`` (mean |error|) and ``rms_px``; ``density_pct`` = % of all pixels
with a predicted disparity.
"""

import numpy as np

from ..errors import VoxwalkError

THRESHOLDS_PX = (0.5, 1.0, 2.0, 4.0)


def disparity_metrics(pred: np.ndarray, gt: np.ndarray, name: str = "prediction") -> dict:
    pred = np.asarray(pred, dtype=np.float64)
    gt = np.asarray(gt, dtype=np.float64)
    if pred.shape != gt.shape:
        raise VoxwalkError(f"{name}: expected the ground truth's size {gt.shape[1]}x{gt.shape[0]}, "
                           f"got {pred.shape[1]}x{pred.shape[0]}")
    has_gt = np.isfinite(gt) & (gt > 0)
    has_pred = np.isfinite(pred)
    both = has_gt & has_pred
    n_gt = int(has_gt.sum())
    n = int(both.sum())
    err = np.abs(pred[both] - gt[both])
    out = {
        "pixels": int(pred.size),
        "gt_pixels": n_gt,
        "valid_pixels": n,
        "density_pct": 100.0 * has_pred.sum() / max(pred.size, 1),
        "invalid_pct": 100.0 * (n_gt - n) / n_gt if n_gt else float("nan"),
        "avgerr_px": float(err.mean()) if n else float("nan"),
        "rms_px": float(np.sqrt((err ** 2).mean())) if n else float("nan"),
    }
    for t in THRESHOLDS_PX:
        out[f"bad_{t:g}_pct"] = 100.0 * float((err > t).sum()) / n if n else float("nan")
    return out


def depth_to_disparity(depth_m: np.ndarray, focal_px: float, baseline_m: float) -> np.ndarray:
    """d = f B / Z; inf where the depth is not finite or not positive."""
    z = np.asarray(depth_m, dtype=np.float64)
    with np.errstate(divide="ignore", invalid="ignore"):
        d = focal_px * baseline_m / z
    d[~(np.isfinite(z) & (z > 0))] = np.inf
    return d.astype(np.float32)


def disparity_to_depth(disp_px: np.ndarray, focal_px: float, baseline_m: float) -> np.ndarray:
    """Z = f B / d; inf where the disparity is invalid or not positive."""
    d = np.asarray(disp_px, dtype=np.float64)
    ok = np.isfinite(d) & (d > 0)
    z = np.full(d.shape, np.inf)
    z[ok] = focal_px * baseline_m / d[ok]
    return z.astype(np.float32)
