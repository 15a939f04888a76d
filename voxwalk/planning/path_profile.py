"""The paper's Fig. 13 along a navigated path: width and height of the movable space against the
path's arc length, the robot's width and height at each step, and, when the scene is known, the
same profile of the scene's exact geometry.

At every arc-length sample ``s`` the map is cut across the path (perpendicular to the body's
heading at ``s``): the *free height* is the lowest free height of the columns within half the
robot's narrowest width of the path (the paper: the height of the movable space at the minimum
walking width); the *free width* is the extent of the contiguous run of columns around the path
whose free height reaches the robot's height there (the height of the last step before ``s``), NaN
where the run reaches the cut's end on a side (unbounded within ``half_span_m``).
"""

from __future__ import annotations

import io
import math
from collections.abc import Sequence

import numpy as np

from ..formats.plan import Step

PROFILE_HALF_SPAN_M = 1.5  # the cut across the path reaches this far on each side


def resample_path(path: np.ndarray, ds_m: float) -> tuple[np.ndarray, np.ndarray]:
    """((M,) arc length [m], (M, 3) poses) every ``ds_m`` along ``path`` (N, 3) (x, y, yaw); the
    yaw of a sample is that of the nearer of its segment's two poses (a turn in place adds no length)."""
    P = np.asarray(path, dtype=np.float64).reshape(-1, 3)
    if not len(P):
        raise ValueError("path: expected at least one pose, got none")
    seg = np.hypot(np.diff(P[:, 0]), np.diff(P[:, 1]))
    cum = np.concatenate([[0.0], np.cumsum(seg)])
    s = np.arange(0.0, cum[-1] + 1e-9, ds_m) if cum[-1] > 0 else np.zeros(1)
    k = np.clip(np.searchsorted(cum, s, side="right") - 1, 0, max(len(P) - 2, 0))
    if len(P) == 1:
        return s, P.copy()
    t = np.where(seg[k] > 0, (s - cum[k]) / np.maximum(seg[k], 1e-12), 0.0)
    xy = P[k, :2] + t[:, None] * (P[k + 1, :2] - P[k, :2])
    return s, np.column_stack([xy, P[np.minimum(k + (t >= 0.5), len(P) - 1), 2]])


def _lookup(fh: np.ndarray, extent_m, x: np.ndarray, y: np.ndarray, outside: float) -> np.ndarray:
    x0, x1, y0, y1 = extent_m
    nx, ny = fh.shape
    dx = (x1 - x0) / max(nx - 1, 1)
    dy = (y1 - y0) / max(ny - 1, 1)
    i = np.floor((x - x0) / dx + 0.5).astype(np.int64)
    j = np.floor((y - y0) / dy + 0.5).astype(np.int64)
    ok = (i >= 0) & (i < nx) & (j >= 0) & (j < ny)
    out = np.full(x.shape, outside, dtype=np.float64)
    out[ok] = fh[i[ok], j[ok]]
    return out


def cut_profile(free_height_m: np.ndarray, extent_m: tuple[float, float, float, float], poses: np.ndarray,
                robot_height_m: np.ndarray, min_half_width_m: float, res_m: float,
                half_span_m: float = PROFILE_HALF_SPAN_M) -> tuple[np.ndarray, np.ndarray]:
    """((M,) free height, (M,) free width) [m] of the cuts across ``poses`` (M, 3) through the
    free-height map ``free_height_m`` (nx, ny; cell centres from ``extent_m``'s corners on, see the
    module doc); ``robot_height_m`` (M,) the height the width is measured at. Outside the map
    counts as blocked. Free height ``inf`` stays ``inf`` (free to the map's top)."""
    fh = np.asarray(free_height_m, dtype=np.float64)
    P = np.asarray(poses, dtype=np.float64).reshape(-1, 3)
    H = np.asarray(robot_height_m, dtype=np.float64).reshape(-1)
    if fh.ndim != 2:
        raise ValueError(f"free_height_m: expected an (nx, ny) array, got shape {fh.shape}")
    if H.shape != (len(P),):
        raise ValueError(f"robot_height_m: expected shape ({len(P)},), got {H.shape}")
    n = int(math.ceil(half_span_m / res_m))
    v = np.arange(-n, n + 1) * res_m                        # (V,) lateral offsets, left positive
    nxv, nyv = -np.sin(P[:, 2]), np.cos(P[:, 2])
    X = P[:, 0:1] + v[None, :] * nxv[:, None]
    Y = P[:, 1:2] + v[None, :] * nyv[:, None]
    h = _lookup(fh, extent_m, X, Y, 0.0)                   # (M, V)
    core = np.abs(v) <= min_half_width_m + 1e-9
    free_h = h[:, core].min(axis=1)
    ok = h >= H[:, None]
    width = np.full(len(P), np.nan)
    for m in range(len(P)):
        if not ok[m, n]:
            width[m] = 0.0
            continue
        left = np.nonzero(~ok[m, n:])[0]             # first blocked offset on each side of the centre
        right = np.nonzero(~ok[m, :n + 1][::-1])[0]
        if len(left) and len(right):
            width[m] = (left[0] + right[0] - 1) * res_m
    return free_h, width


def step_arc_length(steps: Sequence[Step], s: np.ndarray, poses: np.ndarray) -> np.ndarray:
    """(K,) arc length of each step's feet centre: of the nearest resampled pose, searched forward
    from the previous step's (a path that passes a place twice keeps its order)."""
    out, k0, prev = [], 0, None
    for st in steps:
        f = np.array([st.foot.x_m, st.foot.y_m])
        c = f if prev is None else 0.5 * (f + prev)
        prev = f
        d = np.hypot(poses[k0:, 0] - c[0], poses[k0:, 1] - c[1])
        k = k0 + int(np.argmin(d)) if len(d) else k0
        out.append(s[min(k, len(s) - 1)])
        k0 = k
    return np.asarray(out, dtype=np.float64)


def path_fig13_png(s_m: np.ndarray, free_width_m: np.ndarray, free_height_m: np.ndarray,
                   step_s_m: np.ndarray, steps: Sequence[Step], true_width_m: np.ndarray | None = None,
                   true_height_m: np.ndarray | None = None, stop_s_m: float | None = None,
                   title: str = "") -> bytes:
    """Render Fig. 13 along the path to PNG bytes: the map's movable space (red), the robot per
    step (green), the scene's exact geometry (blue, when given); ``inf``/NaN are left out."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rw = np.array([np.nan if st.robot_width_m is None else st.robot_width_m for st in steps], float)
    rh = np.array([np.nan if st.robot_height_m is None else st.robot_height_m for st in steps], float)
    fig, axes = plt.subplots(2, 1, figsize=(9, 5.2), sharex=True, dpi=100)
    for ax, free, true, robot, label in ((axes[0], free_width_m, true_width_m, rw, "width [m]"),
                                         (axes[1], free_height_m, true_height_m, rh, "height [m]")):
        free = np.asarray(free, dtype=np.float64)
        vals = np.concatenate([a[np.isfinite(a)] for a in (free, robot) if len(a)] + [np.zeros(1)])
        top = max(float(vals.max()), 0.5) * 1.15
        if true is not None:
            ax.plot(s_m, np.where(np.isfinite(true), true, np.nan), color="tab:blue", lw=1.0, alpha=0.8,
                    label="free space (scene, exact)")
        ax.plot(s_m, np.where(np.isfinite(free), free, np.nan), color="tab:red", lw=1.2,
                label="movable space (map, observed free)")
        if np.isposinf(free).any():  # free to the map's top: drawn at the axis' top
            ax.plot(s_m, np.where(np.isposinf(free), top * 0.98, np.nan), color="tab:red", lw=1.2, ls=":",
                    label="free to the map's top")
        ax.plot(step_s_m, robot, "o", color="tab:green", ms=3, label="robot (per step)")
        ax.set_ylim(0, top)
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
        if stop_s_m is not None:
            ax.axvline(stop_s_m, color="k", ls="--", lw=0.8)
    for ax in axes:
        if ax.get_legend_handles_labels()[0]:
            ax.legend(loc="lower left", fontsize=7, ncol=4)
    axes[1].set_xlabel("arc length along the walked path [m]")
    fig.suptitle(title or "movable space and robot size along the path", fontsize=10)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png")
    plt.close(fig)
    return buf.getvalue()


def path_fig13(free_height_m: np.ndarray, extent_m, path: np.ndarray, steps: Sequence[Step],
               standard_height_m: float, narrowest_width_m: float, res_m: float, scene=None,
               title: str = "") -> tuple[bytes, dict]:
    """(PNG bytes, profile dict with ``s_m``, ``free_width_m``, ``free_height_m`` and, with a scene,
    ``true_*``): Fig. 13 along ``path`` (N, 3) on the free-height map (see :func:`cut_profile`); the
    robot's height before the first step is ``standard_height_m``."""
    s, poses = resample_path(path, res_m)
    steps = list(steps)
    ks = step_arc_length(steps, s, poses)
    rh = np.array([standard_height_m if st.robot_height_m is None else st.robot_height_m for st in steps], float)
    k = np.clip(np.searchsorted(ks, s, side="right") - 1, 0, max(len(steps) - 1, 0))
    H = np.where(s < (ks[0] if len(ks) else np.inf), standard_height_m, rh[k] if len(rh) else standard_height_m)
    fh, fw = cut_profile(free_height_m, extent_m, poses, H, narrowest_width_m / 2, res_m)
    prof = {"s_m": s, "free_height_m": fh, "free_width_m": fw}
    if scene is not None:
        from .topview import scene_free_height

        x0, x1, y0, y1 = extent_m
        tfh = scene_free_height(scene, (x0, x1, y0, y1), res_m)
        ext = (x0, x0 + (tfh.shape[0] - 1) * res_m, y0, y0 + (tfh.shape[1] - 1) * res_m)
        prof["true_height_m"], prof["true_width_m"] = cut_profile(tfh, ext, poses, H, narrowest_width_m / 2, res_m)
    png = path_fig13_png(s, fw, fh, ks, steps, prof.get("true_width_m"), prof.get("true_height_m"),
                         float(s[-1]), title)
    return png, prof
