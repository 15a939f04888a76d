"""Free-height maps for navigation: per map column (x, y), the height of the free run from the
floor, under three readings of what was not observed.

* ``known``: only observed free space is free (OBSERVED often enough with p < p_thd, or a single
  view's VACANT); anything else blocks. Steps are executed on this one.
* ``optimistic``: never-observed space is free, except HIDDEN voxels (behind a measured surface:
  most likely the inside of an obstacle). The path search looks through unexplored space on it.
* ``prior``: all unobserved space is free; used only inside the regions known free a priori (where
  the robot stands at the start, and the volume its body has already swept).

Heights are in metres above the floor (the bottom face of the first blocking voxel); ``inf`` =
free up to the map's top (with ``free_above_map``). The maps are padded by ``pad`` cells of 0
(blocked) so that a body image can be looked up near the map's edge without bounds checks.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from ..errors import VoxwalkError
from ..mapping.grid import GridMap
from .movable import BLOCK_OCCUPIED, MovableConfig, movable_space


@dataclass
class FreeSpace:
    """``known``/``optimistic`` (nx + 2 pad, ny + 2 pad) float32 free heights; ``occupied_known``
    the same shape, True where ``known`` ends at an occupied voxel; ``x0_m``/``y0_m`` the centre
    of map column (0, 0); ``res_m`` the column size."""

    known: np.ndarray
    optimistic: np.ndarray
    occupied_known: np.ndarray
    x0_m: float
    y0_m: float
    res_m: float
    pad: int

    @property
    def shape(self) -> tuple[int, int]:
        return self.known.shape[0] - 2 * self.pad, self.known.shape[1] - 2 * self.pad

    def index(self, x_m: float, y_m: float) -> tuple[int, int]:
        """Padded (i, j) of the column containing (x, y)."""
        return (int(math.floor((x_m - self.x0_m) / self.res_m + 0.5)) + self.pad,
                int(math.floor((y_m - self.y0_m) / self.res_m + 0.5)) + self.pad)

    def inside(self, x_m: float, y_m: float) -> bool:
        i, j = self.index(x_m, y_m)
        nx, ny = self.shape
        return self.pad <= i < nx + self.pad and self.pad <= j < ny + self.pad

    def extent_m(self) -> tuple[float, float, float, float]:
        nx, ny = self.shape
        return (self.x0_m, self.x0_m + (nx - 1) * self.res_m, self.y0_m, self.y0_m + (ny - 1) * self.res_m)

    def unpadded(self, which: str = "known") -> np.ndarray:
        a = getattr(self, which)
        p = self.pad
        return a[p:a.shape[0] - p, p:a.shape[1] - p]


def _heights(gm: GridMap, cfg: MovableConfig) -> tuple[np.ndarray, np.ndarray]:
    ms = movable_space(gm, dataclasses.replace(cfg, prior_free_until_m=None))
    return ms.col_height_m.astype(np.float32), ms.col_block


def free_space(gm: GridMap, cfg: MovableConfig, pad: int, prior_disks_m: list[tuple[float, float, float]] = (),
               prior_mask: np.ndarray | None = None) -> FreeSpace:
    """The three readings of ``gm`` (see the module docstring). ``prior_disks_m``: (x, y, radius)
    regions free a priori wherever the map has not seen an obstacle; ``prior_mask`` (nx, ny) bool,
    more such columns (e.g. the swept volume of executed steps)."""
    if pad < 0:
        raise VoxwalkError(f"free_space: pad: expected >= 0, got {pad}")
    known, blk = _heights(gm, dataclasses.replace(cfg, unobserved_is_free=False, hidden_blocks=False))
    opt, _ = _heights(gm, dataclasses.replace(cfg, unobserved_is_free=True, hidden_blocks=True))
    spec = gm.spec
    xs, ys = spec.axis_centers(0), spec.axis_centers(1)
    prior = np.zeros(known.shape, bool) if prior_mask is None else np.asarray(prior_mask, bool).copy()
    if prior.shape != known.shape:
        raise VoxwalkError(f"free_space: prior_mask: expected shape {known.shape}, got {prior.shape}")
    for (cx, cy, r) in prior_disks_m:
        prior |= (xs[:, None] - cx) ** 2 + (ys[None, :] - cy) ** 2 <= r * r
    if prior.any():
        allfree, _ = _heights(gm, dataclasses.replace(cfg, unobserved_is_free=True, hidden_blocks=False))
        known = np.where(prior, np.maximum(known, allfree), known)
        opt = np.where(prior, np.maximum(opt, allfree), opt)
    occ = (blk == BLOCK_OCCUPIED)
    x0, y0 = float(xs[0]), float(ys[0])
    padf = lambda a, v: np.pad(a, pad, constant_values=v)  # noqa: E731
    return FreeSpace(padf(known, 0.0), padf(opt, 0.0), padf(occ, False), x0, y0, spec.resolution_m, pad)
