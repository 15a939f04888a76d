"""Movable space from a grid map (paper IV-B): per slice along the walking axis (+x), how high and
how wide the free space is around the robot's path.

A voxel is *free* when it belongs to the walking planning space (observed at least
``min_observations`` times, or labelled VACANT/OCCUPIED by a single view) and is not occupied
(p >= p_thd). Voxels observed less often, UNKNOWN, HIDDEN and OUT_OF_VIEW voxels count as not free
unless ``unobserved_is_free``. Voxel centres below ``ground_clearance_m`` are the floor and are
ignored.

For each slice ``i`` and column ``j`` (y), :func:`movable_space` finds the height of the free run
that starts at the floor (the bottom face of the first blocking voxel above it) and what blocked
it (an occupied voxel, an unobserved voxel, or the top of the map). The planner then asks, per
slice, for the free height at a width (the lowest column within ``width/2`` of the path) and the
free width at a height (twice the distance from the path to the nearest column that is too low:
the robot walks straight along the path, so the usable width is symmetric about it).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np

from ..config import check, field
from ..errors import VoxwalkError
from ..mapping.grid import GridMap, Label

_UNKNOWN = int(Label.UNKNOWN)
_OBSERVED, _OCCUPIED, _VACANT, _HIDDEN = (int(Label.OBSERVED), int(Label.OCCUPIED), int(Label.VACANT),
                                       int(Label.HIDDEN))
BLOCK_OCCUPIED, BLOCK_UNOBSERVED, BLOCK_MAP_TOP, BLOCK_NONE = 0, 1, 2, 3
BLOCK_NAMES = {BLOCK_OCCUPIED: "occupied", BLOCK_UNOBSERVED: "not observed", BLOCK_MAP_TOP: "map top",
               BLOCK_NONE: "free"}


@dataclass(frozen=True)
class MovableConfig:
    min_observations: int = field(1, "an OBSERVED voxel belongs to the walking planning space after this many "
                                     "observations (CNT_o + CNT_v)")
    p_thd: float | None = field(None, "occupancy threshold on p = CNT_o / (CNT_o + CNT_v); null = the map's own")
    unobserved_is_free: bool = field(False, "count UNKNOWN, HIDDEN, OUT_OF_VIEW and rarely observed voxels as free")
    hidden_blocks: bool = field(False, "with unobserved_is_free: HIDDEN voxels (never observed, behind a measured "
                                       "surface: most likely the inside of an obstacle) still block")
    ground_clearance_m: float = field(0.05, "voxel centres below this height are the floor [m]")
    free_above_map: bool = field(False, "treat the space above the map's top as free (else the map top bounds "
                                        "the free height)")
    prior_free_until_m: float | None = field(None, "world x up to which the space is free a priori where the map "
                                                   "does not cover it (paper: 3.5 m ahead of the start) [m]; null = none")
    unknown_gap_voxels: int = field(0, "without unobserved_is_free: up to this many UNKNOWN voxels in a row (in a "
                                       "camera's view, but no range at their pixels: stereo holes) between observed "
                                       "free voxels below and above in the column count as free; 0 = none")
    unobserved_free_above_m: float | None = field(None, "without unobserved_is_free: voxels not observed but not "
                                                        "HIDDEN either (UNKNOWN, OUT_OF_VIEW) whose centre is above "
                                                        "this height count as free [m]; null = none")
    optimistic_min_observations: int = field(1, "navigation's optimistic reading (the path search, and its final "
                                                "stops: no path, goal in an obstacle): an observed voxel counts as "
                                                "occupied after this many observations (CNT_o + CNT_v; one stereo "
                                                "outlier far away does not end a run); where the robot steps, its "
                                                "margins and sway stay clear of voxels observed occupied once")
    final_min_observations: int = field(1, "navigation's final stops (no path, goal in an obstacle) must also hold "
                                           "with a voxel counted as occupied only after this many observations "
                                           "(CNT_o + CNT_v): else the search runs on that reading and the robot "
                                           "looks again (one stereo mismatch far away does not end a run); at most "
                                           "optimistic_min_observations = the search's own reading")
    looked_over_gap_m: float = field(0.05, "navigation's blind disk: a hole up to this wide in the columns the "
                                           "cameras have looked over (a column no ray happened to cross, between "
                                           "columns rays did cross) counts as looked over [m]; 0 = none")
    backend: Literal["taichi", "numpy"] = field("taichi", "column scan: Taichi kernel, or the NumPy reference")

    def __post_init__(self):
        check(self.unobserved_free_above_m is None or math.isfinite(self.unobserved_free_above_m),
              "unobserved_free_above_m", "null or a finite height in metres", self.unobserved_free_above_m)
        check(isinstance(self.unknown_gap_voxels, int) and 0 <= self.unknown_gap_voxels <= 16, "unknown_gap_voxels",
              "an integer in 0..16", self.unknown_gap_voxels)
        check(self.min_observations >= 1, "min_observations", "an integer >= 1", self.min_observations)
        check(isinstance(self.optimistic_min_observations, int) and self.optimistic_min_observations >= 1,
              "optimistic_min_observations", "an integer >= 1", self.optimistic_min_observations)
        check(isinstance(self.final_min_observations, int) and self.final_min_observations >= 1,
              "final_min_observations", "an integer >= 1", self.final_min_observations)
        check(math.isfinite(self.looked_over_gap_m) and self.looked_over_gap_m >= 0, "looked_over_gap_m",
              "a non-negative length in metres", self.looked_over_gap_m)
        check(self.p_thd is None or 0.0 <= self.p_thd <= 1.0, "p_thd", "null or a probability in [0, 1]", self.p_thd)
        check(self.ground_clearance_m >= 0, "ground_clearance_m", "a non-negative height in metres",
              self.ground_clearance_m)


@dataclass
class MovableSpace:
    """Column free heights of a map's slices.

    ``x_m`` (nx,) slice centres; ``y_m`` (ny,) column centres; ``col_height_m`` (nx, ny) free
    height from the floor (``inf`` = unbounded); ``col_block`` (nx, ny) uint8, what ended the free
    run (``BLOCK_*``); ``resolution_m``; ``prior_free`` (nx,) bool, slices free a priori.
    """

    x_m: np.ndarray
    y_m: np.ndarray
    col_height_m: np.ndarray
    col_block: np.ndarray
    resolution_m: float
    prior_free: np.ndarray

    def __post_init__(self):
        nx, ny = len(self.x_m), len(self.y_m)
        for name in ("col_height_m", "col_block"):
            if getattr(self, name).shape != (nx, ny):
                raise VoxwalkError(f"MovableSpace.{name}: expected shape {(nx, ny)}, got {getattr(self, name).shape}")

    # --- queries (vectorised over slices) -----------------------------------------------
    def _path_index(self, y0_m: float) -> int:
        j0 = int(np.floor((y0_m - self.y_m[0]) / self.resolution_m + 0.5))
        if not 0 <= j0 < len(self.y_m):
            raise VoxwalkError(f"path y = {y0_m:.3f} m is outside the map's y range "
                               f"[{self.y_m[0]:.3f}, {self.y_m[-1]:.3f}] m")
        return j0

    def height_at_width(self, width_m: float, y0_m: float, sl: slice = slice(None)) -> tuple[np.ndarray, np.ndarray]:
        """(free height [m], block kind) per slice of the space ``width_m`` wide centred on the path;
        a window reaching past the map's sides gets height 0 (not observed)."""
        half = width_m / 2.0
        inside = np.abs(self.y_m - y0_m) <= half + 1e-9
        H = self.col_height_m[sl]
        B = self.col_block[sl]
        if not inside.any():
            inside[self._path_index(y0_m)] = True
        sub = H[:, inside]
        k = np.argmin(sub, axis=1)
        h = sub[np.arange(len(sub)), k]
        b = B[:, inside][np.arange(len(sub)), k]
        if y0_m - half < self.y_m[0] - self.resolution_m / 2 - 1e-9 or y0_m + half > self.y_m[-1] + self.resolution_m / 2 + 1e-9:
            out = ~self.prior_free[sl]
            h = np.where(out, 0.0, h)
            b = np.where(out, BLOCK_UNOBSERVED, b)
        return h, b

    def width_at_height(self, height_m, y0_m: float, sl: slice = slice(None)) -> tuple[np.ndarray, np.ndarray]:
        """(free width [m], block kind) per slice: twice the distance from the path to the nearest
        column whose free height is below ``height_m`` (a number, or one per slice; the map's side
        edge counts as a wall, except in slices free a priori, where the width is ``inf``)."""
        j0 = self._path_index(y0_m)
        H = self.col_height_m[sl]
        B = self.col_block[sl]
        hq = np.asarray(height_m, dtype=np.float64)
        if hq.ndim == 1:
            if hq.shape != (len(H),):
                raise VoxwalkError(f"width_at_height: expected one height per slice ({len(H)}), got {hq.shape}")
            hq = hq[:, None]
        bad = H < hq - 1e-9  # (a body exactly as high as the free space fits)
        res = self.resolution_m
        n = len(H)
        # left (+y): columns j0 .. ny-1
        badL = bad[:, j0:]
        hasL = badL.any(axis=1)
        kL = np.argmax(badL, axis=1)
        edgeL = np.where(hasL, self.y_m[j0 + kL] - res / 2, self.y_m[-1] + res / 2)
        blkL = np.where(hasL, B[:, j0:][np.arange(n), kL], BLOCK_UNOBSERVED)
        # right (-y): columns j0 .. 0
        badR = bad[:, j0::-1]
        hasR = badR.any(axis=1)
        kR = np.argmax(badR, axis=1)
        edgeR = np.where(hasR, self.y_m[j0 - kR] + res / 2, self.y_m[0] - res / 2)
        blkR = np.where(hasR, B[:, j0::-1][np.arange(n), kR], BLOCK_UNOBSERVED)
        pf = self.prior_free[sl]
        # in slices free a priori the map's side edge is no wall (what the map saw still counts)
        dl = np.where(pf & ~hasL, np.inf, np.maximum(edgeL - y0_m, 0.0))
        dr = np.where(pf & ~hasR, np.inf, np.maximum(y0_m - edgeR, 0.0))
        blkL = np.where(pf & ~hasL, BLOCK_NONE, blkL)
        blkR = np.where(pf & ~hasR, BLOCK_NONE, blkR)
        w = 2.0 * np.minimum(dl, dr)
        blk = np.where(dl <= dr, blkL, blkR).astype(np.uint8)
        return w, blk

    def slice_index(self, x_m: float) -> int:
        return int(np.floor((x_m - self.x_m[0]) / self.resolution_m + 0.5))

    def slices_between(self, x0_m: float, x1_m: float) -> slice:
        """Slices whose voxel extent overlaps [x0, x1] (clipped to the table)."""
        r = self.resolution_m
        i0 = int(np.ceil((x0_m - self.x_m[0]) / r - 0.5 - 1e-9))
        i1 = int(np.floor((x1_m - self.x_m[0]) / r + 0.5 + 1e-9))
        return slice(max(i0, 0), max(min(i1 + 1, len(self.x_m)), 0))


def planning_masks(gridmap: GridMap, cfg: MovableConfig) -> tuple[np.ndarray, np.ndarray]:
    """(blocked_occupied, unobserved) boolean masks over the grid.

    Same rule as :meth:`GridMap.occupied` (p >= p_thd), evaluated only where CNT_o > 0 (a voxel
    never measured occupied cannot reach a positive threshold), which is most of a map."""
    labels = gridmap.labels
    # compare with plain ints: numpy compares an IntEnum through Python objects (~12x slower)
    observed = labels == _OBSERVED
    single_occ = labels == _OCCUPIED
    single = (labels == _VACANT) | single_occ
    o16, v16 = gridmap.cnt_occupied, gridmap.cnt_vacant
    m = cfg.min_observations
    if m == 1:
        enough_n = (o16 | v16) != 0
    else:  # uint16 sum: where it wraps (sum >= 65536) one counter alone is >= 32768 >= m
        enough_n = ((o16 + v16) >= m) | (np.maximum(o16, v16) >= m)
    enough = single | (observed & enough_n)
    thd = gridmap.p_thd if cfg.p_thd is None else cfg.p_thd
    cand = np.flatnonzero((gridmap.cnt_occupied > 0) & observed)
    o = gridmap.cnt_occupied.reshape(-1)[cand].astype(np.float32)
    nn = o + gridmap.cnt_vacant.reshape(-1)[cand].astype(np.float32)
    occ = single_occ.copy()
    occ.reshape(-1)[cand[o >= thd * nn]] = True
    if thd <= 0.0:  # p >= 0 holds for every observed voxel
        occ |= observed
    occ &= enough
    unobs = ~enough
    if cfg.unobserved_is_free:
        unobs = (labels == _HIDDEN) if cfg.hidden_blocks else np.zeros_like(unobs)
    else:
        if cfg.unknown_gap_voxels > 0:
            unobs = close_unknown_gaps(unobs, labels == _UNKNOWN, enough & ~occ, cfg.unknown_gap_voxels)
        k_above = free_above_index(gridmap.spec, cfg)
        if k_above < labels.shape[2]:
            unobs[:, :, k_above:] &= labels[:, :, k_above:] == _HIDDEN
    return occ, unobs


def free_above_index(spec, cfg: MovableConfig) -> int:
    """Index of the first voxel layer whose centre is above ``cfg.unobserved_free_above_m`` (nz = none)."""
    if cfg.unobserved_free_above_m is None:
        return int(spec.shape[2])
    return int(np.searchsorted(spec.axis_centers(2), cfg.unobserved_free_above_m, side="right"))


def close_unknown_gaps(unobs: np.ndarray, unknown: np.ndarray, free: np.ndarray, gap: int) -> np.ndarray:
    """``unobs`` without the runs of at most ``gap`` UNKNOWN voxels along z whose neighbours below
    and above are observed ``free`` (all (nx, ny, nz) bool)."""
    out = unobs.copy()
    nz = unobs.shape[2]
    for n in range(1, gap + 1):
        for a in range(1, nz - n):
            run = unknown[:, :, a:a + n].all(axis=2) & free[:, :, a - 1] & free[:, :, a + n]
            if run.any():
                out[:, :, a:a + n] &= ~run[..., None]
    return out


def movable_space(gridmap: GridMap, cfg: MovableConfig, x_range_m: tuple[float, float] | None = None) -> MovableSpace:
    """Column free heights over the slices of ``x_range_m`` (default: the map's x extent, plus the
    slices before it that are free a priori). Slices outside the map are free a priori up to
    ``prior_free_until_m`` and not observed beyond."""
    spec = gridmap.spec
    res = spec.resolution_m
    xs_map = spec.axis_centers(0)
    ys = spec.axis_centers(1)
    zs = spec.axis_centers(2)
    lo = xs_map[0] if x_range_m is None else x_range_m[0]
    hi = xs_map[-1] if x_range_m is None else x_range_m[1]
    if x_range_m is None and cfg.prior_free_until_m is not None:
        lo = min(lo, cfg.prior_free_until_m)
    # slice grid aligned with the map's voxels, extended outside it as needed
    i_lo = int(np.floor((lo - xs_map[0]) / res + 0.5))
    i_hi = int(np.floor((hi - xs_map[0]) / res + 0.5))
    idx = np.arange(i_lo, i_hi + 1)
    xs = xs_map[0] + res * idx
    nx, ny = len(xs), len(ys)
    height = np.zeros((nx, ny))
    block = np.full((nx, ny), BLOCK_UNOBSERVED, np.uint8)
    k0 = int(np.searchsorted(zs, cfg.ground_clearance_m - 1e-9))
    in_map = (idx >= 0) & (idx < spec.shape[0])
    if in_map.any():
        a, b = int(idx[in_map][0]), int(idx[in_map][-1]) + 1
        kb, kind = column_scan_window(gridmap, cfg, a, b, k0)
        zc = zs[k0:]
        top = np.inf if cfg.free_above_map else zs[-1] + res / 2
        has = kind != BLOCK_MAP_TOP
        h = np.where(has, zc[np.minimum(kb, max(len(zc) - 1, 0))] - res / 2 if len(zc) else top, top)
        blk = np.where(has, kind, BLOCK_NONE if cfg.free_above_map else BLOCK_MAP_TOP).astype(np.uint8)
        height[in_map] = h
        block[in_map] = blk
    prior = np.zeros(nx, bool)
    if cfg.prior_free_until_m is not None:
        prior = xs <= cfg.prior_free_until_m + 1e-9
        prior_fill = prior & ~in_map
        height[prior_fill] = np.inf
        block[prior_fill] = BLOCK_NONE
        # inside the map, the a-priori free slices are free wherever the map has not observed
        pin = prior & in_map
        unob = (block == BLOCK_UNOBSERVED) & pin[:, None]
        height[unob] = np.inf
        block[unob] = BLOCK_NONE
    return MovableSpace(xs, ys, height, block, res, prior)


def column_scan_window(gridmap: GridMap, cfg: MovableConfig, i0: int, i1: int, k0: int
                       ) -> tuple[np.ndarray, np.ndarray]:
    """Per column of slices ``i0:i1``: index (from ``k0``) of the first voxel that is not free and
    what it is (``BLOCK_OCCUPIED``, ``BLOCK_UNOBSERVED``, or ``BLOCK_MAP_TOP`` = none), by the
    configured backend (Taichi column scan, or NumPy masks: the reference)."""
    nz = gridmap.spec.shape[2] - k0
    if nz <= 0:
        shape = (i1 - i0, gridmap.spec.shape[1])
        return np.zeros(shape, np.int64), np.full(shape, BLOCK_MAP_TOP, np.uint8)
    if cfg.backend == "taichi":
        from .kernels import column_scan

        thd = gridmap.p_thd if cfg.p_thd is None else cfg.p_thd
        kb, kind = column_scan(gridmap.labels[i0:i1], gridmap.cnt_occupied[i0:i1], gridmap.cnt_vacant[i0:i1], k0,
                               cfg.min_observations, thd, cfg.unobserved_is_free, cfg.hidden_blocks,
                               cfg.unknown_gap_voxels, free_above_index(gridmap.spec, cfg))
        return kb - k0, kind
    occ, unobs = planning_masks_window(gridmap, cfg, i0, i1, k0)
    notfree = occ | unobs
    kb = np.argmax(notfree, axis=2)
    has = np.take_along_axis(notfree, kb[..., None], axis=2)[..., 0]
    occ_at = np.take_along_axis(occ, kb[..., None], axis=2)[..., 0]
    kind = np.where(has, np.where(occ_at, BLOCK_OCCUPIED, BLOCK_UNOBSERVED), BLOCK_MAP_TOP).astype(np.uint8)
    return kb, kind


def planning_masks_window(gridmap: GridMap, cfg: MovableConfig, i0: int, i1: int, k0: int = 0
                          ) -> tuple[np.ndarray, np.ndarray]:
    """:func:`planning_masks` restricted to slices ``i0:i1`` and heights ``k0:`` (views, no
    full-grid temporaries)."""
    from ..mapping.grid import GridSpec

    s = gridmap.spec
    nz = s.shape[2] - k0
    if nz <= 0:
        z = np.zeros((i1 - i0, s.shape[1], 0), bool)
        return z, z
    # slices along the first axis are contiguous views: no copies; the floor is cut off afterwards
    spec = GridSpec((s.origin_m[0] + i0 * s.resolution_m, s.origin_m[1], s.origin_m[2]), s.resolution_m,
                    (i1 - i0, s.shape[1], s.shape[2]))
    sub = GridMap(spec, gridmap.labels[i0:i1], gridmap.cnt_occupied[i0:i1], gridmap.cnt_vacant[i0:i1], gridmap.p_thd)
    occ, unobs = planning_masks(sub, cfg)
    return occ[:, :, k0:], unobs[:, :, k0:]
