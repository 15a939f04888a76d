"""Middlebury-style disparity metrics.

Over the pixels with ground truth (finite GT): ``invalid_pct`` = % of them without a predicted
disparity; over the pixels with both (``valid``): ``bad_T_pct`` = % with |error| > T px for
T = 0.5, 1, 2, 4, ``avgerr_px`` (mean |error|) and ``rms_px``; ``density_pct`` = % of all pixels
with a predicted disparity.

Each benchmark's own figures (:func:`kitti_metrics`, :func:`eth3d_metrics`) sit beside them with
prefixed keys, so a frame's ``metrics`` dict is flat.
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


# ---------------------------------------------------------------------------------------------
# KITTI 2012 / 2015

KITTI_ABS_PX, KITTI_REL = 3.0, 0.05


def interpolate_background(disp: np.ndarray) -> np.ndarray:
    """The KITTI devkit's filling of missing disparities before D1: along each row a gap between
    two valid pixels takes the smaller (farther) of them, the row's ends take its first / last
    valid value; then, per column, rows above the first and below the last valid row copy it.
    Pixels still without a value stay inf (and count as outliers)."""
    d = np.asarray(disp, np.float64).copy()
    H, W = d.shape
    valid = np.isfinite(d)
    cols = np.arange(W)
    prev = np.maximum.accumulate(np.where(valid, cols, -1), axis=1)
    nxt = np.minimum.accumulate(np.where(valid, cols, W)[:, ::-1], axis=1)[:, ::-1]
    rows = np.arange(H)[:, None]
    dp = np.where(prev >= 0, d[rows, np.clip(prev, 0, W - 1)], np.inf)
    dn = np.where(nxt < W, d[rows, np.clip(nxt, 0, W - 1)], np.inf)
    fill = np.where((prev >= 0) & (nxt < W), np.minimum(dp, dn), np.where(prev >= 0, dp, dn))
    d = np.where(valid, d, fill)
    full = np.isfinite(d).all(axis=1)
    if full.any() and not full.all():
        idx = np.flatnonzero(full)
        d[: idx[0]] = d[idx[0]]
        d[idx[-1] + 1:] = d[idx[-1]]
    return d


def _d1(pred: np.ndarray, gt: np.ndarray, mask: np.ndarray) -> tuple[int, int]:
    """(outliers, pixels) over ``mask``: |err| > 3 px and > 5 % of the true disparity; no value = outlier."""
    g = gt[mask]
    e = np.abs(pred[mask] - g)
    bad = ~np.isfinite(e) | ((e > KITTI_ABS_PX) & (e > KITTI_REL * np.abs(g)))
    return int(bad.sum()), int(mask.sum())


def kitti_metrics(pred: np.ndarray, gt_all: np.ndarray, gt_noc: np.ndarray | None = None,
                  name: str = "prediction") -> dict:
    """KITTI D1 [%] over all ground-truth pixels (``disp_occ``) and the non-occluded ones (``disp_noc``).

    ``kitti_d1_*_pct``: after the devkit's background interpolation (what the benchmark ranks);
    ``kitti_d1_*_est_pct``: over the pixels with a predicted disparity only; ``kitti_density_pct``:
    % of the ground-truth pixels with a prediction. The ``*_outliers`` / ``*_px`` counts let a
    batch pool the pixels of all frames as the benchmark does.
    """
    pred = np.asarray(pred, np.float64)
    gt_all = np.asarray(gt_all, np.float64)
    if pred.shape != gt_all.shape:
        raise VoxwalkError(f"{name}: expected the ground truth's size {gt_all.shape[1]}x{gt_all.shape[0]}, "
                           f"got {pred.shape[1]}x{pred.shape[0]}")
    ipol = interpolate_background(pred)
    has_pred = np.isfinite(pred)
    out: dict = {}
    sets = [("all", gt_all)] + ([("noc", np.asarray(gt_noc, np.float64))] if gt_noc is not None else [])
    for tag, g in sets:
        if g.shape != pred.shape:
            raise VoxwalkError(f"{name}: the {tag} ground truth is {g.shape[1]}x{g.shape[0]}, expected "
                               f"{pred.shape[1]}x{pred.shape[0]}")
        m = np.isfinite(g) & (g > 0)
        n_bad, n = _d1(ipol, g, m)
        n_bad_est, n_est = _d1(pred, g, m & has_pred)
        out[f"kitti_d1_{tag}_pct"] = 100.0 * n_bad / n if n else float("nan")
        out[f"kitti_d1_{tag}_est_pct"] = 100.0 * n_bad_est / n_est if n_est else float("nan")
        out[f"kitti_d1_{tag}_outliers"], out[f"kitti_{tag}_px"] = n_bad, n
        if tag == "all":
            out["kitti_density_pct"] = 100.0 * n_est / n if n else float("nan")
    return out


def pooled_kitti(metrics: list[dict]) -> dict:
    """D1 over the pixels of all frames together (the benchmark's figure for a set of frames)."""
    out = {}
    for tag in ("all", "noc"):
        ms = [m for m in metrics if f"kitti_{tag}_px" in m]
        n = sum(m[f"kitti_{tag}_px"] for m in ms)
        if ms and n:
            out[f"kitti_d1_{tag}_pct"] = 100.0 * sum(m[f"kitti_d1_{tag}_outliers"] for m in ms) / n
    return out


# ---------------------------------------------------------------------------------------------
# ETH3D two-view

ETH3D_THRESHOLDS_PX = (1.0, 2.0)


def eth3d_metrics(pred: np.ndarray, gt: np.ndarray, nocc: np.ndarray | None = None, name: str = "prediction") -> dict:
    """ETH3D's two-view figures as its evaluation program defines them: over the ground-truth pixels
    (``all``; ``noc``: those with mask0nocc.png == 255) that have a finite prediction, ``bad_T`` =
    % with |error| > T px (T = 1, 2), and ``coverage`` = % of the ground-truth pixels predicted
    (a prediction beyond +-image width counts as none)."""
    pred = np.asarray(pred, np.float64)
    gt = np.asarray(gt, np.float64)
    if pred.shape != gt.shape:
        raise VoxwalkError(f"{name}: expected the ground truth's size {gt.shape[1]}x{gt.shape[0]}, "
                           f"got {pred.shape[1]}x{pred.shape[0]}")
    W = pred.shape[1]
    has_gt = np.isfinite(gt)
    est = np.isfinite(pred) & (np.abs(pred) <= W)
    out: dict = {}
    for tag, m in [("all", has_gt)] + ([("noc", has_gt & nocc)] if nocc is not None else []):
        n_gt = int(m.sum())
        e = np.abs(pred[m & est] - gt[m & est])
        out[f"eth3d_coverage_{tag}_pct"] = 100.0 * e.size / n_gt if n_gt else float("nan")
        for t in ETH3D_THRESHOLDS_PX:
            out[f"eth3d_bad_{t:.1f}_{tag}_pct"] = 100.0 * float((e > t).sum()) / e.size if e.size else 100.0
    return out
