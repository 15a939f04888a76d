"""Exact z-depth images of boxes and a floor by ray casting in NumPy (tests and benchmarks).

No simulator involved: rays through every pixel centre are intersected with oriented boxes
(slab method in each box's frame) and optionally the floor plane z = 0. Boxes are anything with
``center_m``, ``size_m`` and ``R`` (world_from_box rotation), e.g.
:class:`voxwalk.scene.OrientedBox`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import VoxwalkError


@dataclass(frozen=True)
class SimpleBox:
    center_m: tuple[float, float, float]
    size_m: tuple[float, float, float]
    R: np.ndarray = None  # type: ignore[assignment]

    def __post_init__(self):
        if self.R is None:
            object.__setattr__(self, "R", np.eye(3))


def render_depth(K: np.ndarray, width_px: int, height_px: int, world_from_cam: np.ndarray, boxes=(),
                 floor_z_m: float | None = 0.0, max_range_m: float = np.inf) -> np.ndarray:
    """float32 (H, W) z-depth [m] of the first surface along each pixel ray; inf = nothing hit.

    ``floor_z_m``: height of an infinite floor plane (None = no floor).
    """
    K = np.asarray(K, dtype=np.float64)
    T = np.asarray(world_from_cam, dtype=np.float64)
    if K.shape != (3, 3) or T.shape != (4, 4):
        raise VoxwalkError("render_depth: expected a 3x3 K and a 4x4 world_from_cam")
    u, v = np.meshgrid(np.arange(width_px, dtype=np.float64), np.arange(height_px, dtype=np.float64))
    dirs_cam = np.stack([(u - K[0, 2]) / K[0, 0], (v - K[1, 2]) / K[1, 1], np.ones_like(u)], axis=-1)
    R, o = T[:3, :3], T[:3, 3]
    dirs = dirs_cam @ R.T  # world direction whose camera z component is 1: t is the z-depth
    t_best = np.full(u.shape, np.inf)
    if floor_z_m is not None:
        with np.errstate(divide="ignore", invalid="ignore"):
            t = (floor_z_m - o[2]) / dirs[..., 2]
        t_best = np.where((t > 0) & np.isfinite(t), np.minimum(t_best, t), t_best)
    for b in boxes:
        Rb = np.asarray(b.R, dtype=np.float64)
        half = np.asarray(b.size_m, dtype=np.float64) / 2.0
        o_l = Rb.T @ (o - np.asarray(b.center_m, dtype=np.float64))
        d_l = dirs @ Rb
        with np.errstate(divide="ignore", invalid="ignore"):
            inv = 1.0 / d_l
            t1 = (-half - o_l) * inv
            t2 = (half - o_l) * inv
        tmin = np.nanmax(np.minimum(t1, t2), axis=-1)
        tmax = np.nanmin(np.maximum(t1, t2), axis=-1)
        hit = (tmax >= np.maximum(tmin, 0.0))
        t_enter = np.where(tmin > 0, tmin, tmax)  # camera inside a box sees its far side
        t_best = np.where(hit & (t_enter > 0), np.minimum(t_best, t_enter), t_best)
    t_best[t_best > max_range_m] = np.inf
    return t_best.astype(np.float32)
