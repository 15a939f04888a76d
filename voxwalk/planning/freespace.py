"""Free-height maps for navigation: per map column (x, y), the height of the free run from the
floor, under three readings of what was not observed.

* ``known``: only observed free space is free (OBSERVED often enough with p < p_thd, or a single
  view's VACANT); anything else blocks. Steps are executed on this one.
* ``optimistic``: all space not observed enough is free (HIDDEN voxels too: behind a wall is where a
  corridor turns). The path search looks through unexplored space on it (with a cost penalty),
  and it is the known reading inside the regions free a priori (the near field the cameras
  look over at the start, and the volume the robot's body has already swept).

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
from .movable import BLOCK_MAP_TOP, MovableConfig, column_scan_window


@dataclass
class FreeSpace:
    """``known``/``optimistic`` (layers, nx + 2 pad, ny + 2 pad) float32: per layer of
    ``levels_m``, the height [m] where the free run starting at that layer's height ends (the
    layer's own height or less when the voxel there is not free); ``x0_m``/``y0_m`` the centre of
    map column (0, 0); ``res_m`` the column size; ``pad`` the blocked border."""

    known: np.ndarray
    optimistic: np.ndarray
    x0_m: float
    y0_m: float
    res_m: float
    pad: int
    levels_m: tuple[float, ...]

    @property
    def shape(self) -> tuple[int, int]:
        return self.known.shape[1] - 2 * self.pad, self.known.shape[2] - 2 * self.pad

    def index(self, x_m: float, y_m: float) -> tuple[int, int]:
        """Padded (i, j) of the column containing (x, y)."""
        return (int(math.floor((x_m - self.x0_m) / self.res_m + 0.5)) + self.pad,
                int(math.floor((y_m - self.y0_m) / self.res_m + 0.5)) + self.pad)

    def in_padded(self, i: int, j: int) -> bool:
        return 0 <= i < self.known.shape[1] and 0 <= j < self.known.shape[2]

    def inside(self, x_m: float, y_m: float) -> bool:
        i, j = self.index(x_m, y_m)
        nx, ny = self.shape
        return self.pad <= i < nx + self.pad and self.pad <= j < ny + self.pad

    def extent_m(self) -> tuple[float, float, float, float]:
        nx, ny = self.shape
        return (self.x0_m, self.x0_m + (nx - 1) * self.res_m, self.y0_m, self.y0_m + (ny - 1) * self.res_m)

    def unpadded(self, which: str = "known", layer: int = 0) -> np.ndarray:
        """(nx, ny) free height from the floor (layer 0) or from another layer."""
        a = getattr(self, which)[layer]
        p = self.pad
        return a[p:a.shape[0] - p, p:a.shape[1] - p]


def _heights(gm: GridMap, cfg: MovableConfig, levels_m) -> np.ndarray:
    """(layers, nx, ny) float32: per layer the end of the free run starting at its height."""
    spec = gm.spec
    zs = spec.axis_centers(2)
    res = spec.resolution_m
    k_floor = int(np.searchsorted(zs, cfg.ground_clearance_m - 1e-9))
    top = np.inf if cfg.free_above_map else float(zs[-1] + res / 2)
    out = np.zeros((len(levels_m), spec.shape[0], spec.shape[1]), np.float32)
    for n, z in enumerate(levels_m):
        k0 = max(k_floor, int(np.searchsorted(zs, z - 1e-9)))
        if k0 >= len(zs):
            out[n] = top
            continue
        kb, kind = column_scan_window(gm, cfg, 0, spec.shape[0], k0)
        zc = zs[k0:]
        h = zc[np.minimum(kb, len(zc) - 1)] - res / 2
        out[n] = np.where(kind == BLOCK_MAP_TOP, top, h)
    return out


def seen_columns(gm: GridMap, cfg: MovableConfig, mask: np.ndarray) -> np.ndarray:
    """(nx, ny) bool: the columns of ``mask`` in which some voxel above the ground clearance was
    observed vacant at least once (a ray passed through it: the cameras have looked over it)."""
    out = np.zeros(mask.shape, bool)
    if not mask.any():
        return out
    ii, jj = np.nonzero(mask)
    i0, i1, j0, j1 = ii.min(), ii.max() + 1, jj.min(), jj.max() + 1
    k_floor = int(np.searchsorted(gm.spec.axis_centers(2), cfg.ground_clearance_m - 1e-9))
    seen = (gm.cnt_vacant[i0:i1, j0:j1, k_floor:] > 0).any(axis=2)
    out[i0:i1, j0:j1] = seen & mask[i0:i1, j0:j1]
    return out


def free_space(gm: GridMap, cfg: MovableConfig, pad: int, levels_m: tuple[float, ...] = (0.0,),
               prior_disks_m=(), prior_mask: np.ndarray | None = None,
               seen_prior_mask: np.ndarray | None = None, seen_prior_disks_m=()) -> FreeSpace:
    """The readings of ``gm`` (see the module docstring) on the layers ``levels_m``.

    Regions free a priori take the optimistic reading on the known map (no obstacle seen there):
    ``prior_disks_m`` (x, y, radius) and ``prior_mask`` (nx, ny) bool everywhere in them (where
    the robot stands, the volume its own body has swept); ``seen_prior_disks_m`` and
    ``seen_prior_mask`` only in the columns the cameras have looked over (:func:`seen_columns`:
    the floor below their view is assumed free, a column never seen at all is not)."""
    if pad < 0:
        raise VoxwalkError(f"free_space: pad: expected >= 0, got {pad}")
    known = _heights(gm, dataclasses.replace(cfg, unobserved_is_free=False, hidden_blocks=False), levels_m)
    opt = _heights(gm, dataclasses.replace(cfg, unobserved_is_free=True, hidden_blocks=False), levels_m)
    spec = gm.spec
    xs, ys = spec.axis_centers(0), spec.axis_centers(1)
    shape = known.shape[1:]
    masks = {}
    for name, m in (("prior_mask", prior_mask), ("seen_prior_mask", seen_prior_mask)):
        masks[name] = np.zeros(shape, bool) if m is None else np.asarray(m, bool).copy()
        if masks[name].shape != shape:
            raise VoxwalkError(f"free_space: {name}: expected shape {shape}, got {masks[name].shape}")
    prior, seen_prior = masks["prior_mask"], masks["seen_prior_mask"]
    for disks, m in ((prior_disks_m, prior), (seen_prior_disks_m, seen_prior)):
        for (cx, cy, r) in disks:
            m |= (xs[:, None] - cx) ** 2 + (ys[None, :] - cy) ** 2 <= r * r
    prior |= seen_columns(gm, cfg, seen_prior & ~prior)
    if prior.any():
        known = np.where(prior[None], np.maximum(known, opt), known)
    padf = lambda a: np.pad(a, ((0, 0), (pad, pad), (pad, pad)), constant_values=0.0)  # noqa: E731
    return FreeSpace(padf(known), padf(opt), float(xs[0]), float(ys[0]), spec.resolution_m, pad, tuple(levels_m))
