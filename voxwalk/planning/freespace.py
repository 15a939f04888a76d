"""Free-height maps for navigation: per map column (x, y), the height of the free run from the
floor, under three readings of what was not observed.

* ``known``: only observed free space is free (OBSERVED often enough with p < p_thd, or a single
  view's VACANT); anything else blocks. Steps are executed on this one.
* ``optimistic``: all space not observed enough is free (HIDDEN voxels too: behind a wall is where a
  corridor turns), and an occupied voxel counts after ``optimistic_min_observations`` measurements
  (``margins``: after one; the body's margins and sway are checked on it where it steps). The path
  search looks through unexplored space on it (with a cost penalty), and it is the known reading
  inside the regions free a priori (the near field the cameras look over at the start, and the
  volume the robot's body has already swept).

Heights are in metres above the floor (the bottom face of the first blocking voxel); ``inf`` =
free up to the map's top (with ``free_above_map``). The maps are padded by ``pad`` cells of 0
(blocked) so that a body image can be looked up near the map's edge without bounds checks.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from ..errors import VoxwalkError
from ..mapping.grid import GridMap, GridSpec, Label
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
    margins: np.ndarray | None = None  # space not observed occupied even once (None: ``optimistic``)

    @property
    def not_occupied(self) -> np.ndarray:
        """The reading the body's margins and sway are checked on where it steps: space not
        observed occupied in any view (``optimistic`` counts an occupied voxel only after
        ``MovableConfig.optimistic_min_observations`` measurements)."""
        return self.optimistic if self.margins is None else self.margins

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


def _optimistic_heights(gm: GridMap, cfg: MovableConfig, levels_m, min_observations: int | None = None) -> np.ndarray:
    """:func:`_heights` with all space not observed enough free (HIDDEN too), an observed voxel
    counting after ``min_observations`` observations (None: ``cfg``'s own)."""
    k = cfg.min_observations if min_observations is None else min_observations
    return _heights(gm, dataclasses.replace(cfg, unobserved_is_free=True, hidden_blocks=False, min_observations=k),
                    levels_m)


def _pad(a: np.ndarray, pad: int) -> np.ndarray:
    """(layers, nx, ny) heights padded by ``pad`` cells of 0 (blocked) on both map axes."""
    return np.pad(a, ((0, 0), (pad, pad), (pad, pad)), constant_values=0.0)


def seen_columns(gm: GridMap, cfg: MovableConfig, mask: np.ndarray) -> np.ndarray:
    """(nx, ny) bool: the columns of ``mask`` in which some voxel above the ground clearance was
    observed vacant at least once (a ray passed through it: the cameras have looked over it), or
    that lie in a hole of at most ``cfg.looked_over_gap_m`` between such columns (a binary closing:
    the view swept over it, no ray happened to cross it)."""
    out = np.zeros(mask.shape, bool)
    if not mask.any():
        return out
    r = int(cfg.looked_over_gap_m / gm.spec.resolution_m + 1e-6) // 2  # closing radius in cells
    ii, jj = np.nonzero(mask)
    nx, ny = mask.shape
    i0, i1 = max(int(ii.min()) - r, 0), min(int(ii.max()) + 1 + r, nx)
    j0, j1 = max(int(jj.min()) - r, 0), min(int(jj.max()) + 1 + r, ny)
    k_floor = int(np.searchsorted(gm.spec.axis_centers(2), cfg.ground_clearance_m - 1e-9))
    seen = (gm.cnt_vacant[i0:i1, j0:j1, k_floor:] > 0).any(axis=2)
    if r > 0:
        from scipy import ndimage

        box = np.ones((3, 3), bool)
        # dilate with nothing beyond the map, erode with the map's edge not eroding
        seen = ndimage.binary_erosion(ndimage.binary_dilation(seen, box, iterations=r, border_value=0),
                                      box, iterations=r, border_value=1)
    out[i0:i1, j0:j1] = seen & mask[i0:i1, j0:j1]
    return out


OVERHANG_SHADOW_M = 1.0  # around an observed overhang the blind disk frees only up to its underside (its depth is unknown)
NO_CAP_M = 1.0e3         # no overhang near: no cap
OVERHANG_MIN_M = 0.3     # an occupied voxel at least this high with observed free space under it is an overhang
WALL_FACE_CELLS = 1      # ... unless a column within this many cells is occupied below it (a wall's face)


def overhang_bottoms_numpy(labels, cnt_occupied, cnt_vacant, thd: float, k_lo: int) -> np.ndarray:
    """(ni, nj) int: per column the index of its lowest overhang voxel (-1: none): occupied
    (OBSERVED with p >= ``thd``), at index ``k_lo`` or higher, above the end of the column's first
    run of three voxels observed free. NumPy reference of :func:`overhang_bottoms`."""
    lab = labels == int(Label.OBSERVED)
    oa, va = cnt_occupied.astype(np.float32), cnt_vacant.astype(np.float32)
    occ = lab & (oa > 0) & (oa >= thd * (oa + va))
    free = lab & (va > 0) & (oa < thd * (oa + va))
    run = free[:, :, :-2] & free[:, :, 1:-1] & free[:, :, 2:]  # 3 free voxels in a row start here
    nz = labels.shape[2]
    k_min = np.where(run.any(axis=2), np.maximum(np.argmax(run, axis=2) + 3, k_lo), nz)
    over = occ & (np.arange(nz)[None, None, :] >= k_min[:, :, None])
    return np.where(over.any(axis=2), np.argmax(over, axis=2), -1)


@njit(cache=True, nogil=True)
def overhang_bottoms(labels, cnt_occupied, cnt_vacant, thd: float, k_lo: int, observed: int) -> np.ndarray:
    """Compiled :func:`overhang_bottoms_numpy` (one scan up each column, stopping at the first
    overhang voxel; ``observed``: the OBSERVED label's value)."""
    ni, nj, nz = labels.shape
    out = np.full((ni, nj), -1, np.int64)
    thd32 = np.float32(thd)
    for i in range(ni):
        for j in range(nj):
            run, k_min = 0, nz
            for k in range(nz):
                o = np.float32(cnt_occupied[i, j, k])
                n = o + np.float32(cnt_vacant[i, j, k])
                is_obs = labels[i, j, k] == observed
                if k >= k_min and is_obs and o > 0 and o >= thd32 * n:
                    out[i, j] = k
                    break
                if k_min == nz:
                    if is_obs and cnt_vacant[i, j, k] > 0 and o < thd32 * n:
                        run += 1
                        if run == 3:
                            k_min = max(k + 1, k_lo)
                    else:
                        run = 0
    return out


def face_of_a_wall(gm: GridMap, cfg: MovableConfig, window: tuple[int, int, int, int], bottoms: np.ndarray) -> np.ndarray:
    """(bi, bj) bool over ``window``: the overhang candidates of ``bottoms`` (:func:`overhang_bottoms`
    over the window; -1 none) next to a column (one of its 8 neighbours) occupied somewhere between
    the ground clearance and their underside: the face of a wall or a board that stands on the
    floor, measured a voxel in front of itself at some heights (stereo), not an overhang. On
    nav/gates_walled with stereo gate 1's board, measured so from 0.3 m up with the rays to its foot
    passing under, capped the blind disk around the robot 0.9 m away at 0.29 m: the knees' sweep of
    a posture change stayed unobserved there and the run stalled."""
    i0, i1, j0, j1 = window
    s = gm.spec
    k_floor = int(np.searchsorted(s.axis_centers(2), cfg.ground_clearance_m - 1e-9))
    cut = lambda a: a[i0:i1, j0:j1, k_floor:]  # noqa: E731
    o = s.origin_m
    sub = GridMap(GridSpec((o[0] + i0 * s.resolution_m, o[1] + j0 * s.resolution_m, o[2] + k_floor * s.resolution_m),
                           s.resolution_m, (i1 - i0, j1 - j0, s.shape[2] - k_floor)),
                  cut(gm.labels), cut(gm.cnt_occupied), cut(gm.cnt_vacant), gm.p_thd)
    occ = sub.occupied(cfg.p_thd)  # the map's own rule, as surface_columns reads it
    nz = s.shape[2]
    lowest = np.where(occ.any(axis=2), np.argmax(occ, axis=2) + k_floor, nz).astype(np.float32)
    import cv2

    ring = np.ones((2 * WALL_FACE_CELLS + 1,) * 2, np.uint8)
    ring[WALL_FACE_CELLS, WALL_FACE_CELLS] = 0  # the neighbours only: the candidate's own column may hold a box
    nb_lowest = cv2.erode(lowest, ring, borderType=cv2.BORDER_CONSTANT, borderValue=float(nz))
    return (bottoms >= 0) & (nb_lowest < bottoms)


def overhang_cap(gm: GridMap, cfg: MovableConfig, window: tuple[int, int, int, int]) -> tuple[np.ndarray, np.ndarray]:
    """Over ``window`` (i0, i1, j0, j1), (bi, bj) each: float32 [m] the lowest underside of an
    observed overhang within ``OVERHANG_SHADOW_M`` (an occupied voxel at least ``OVERHANG_MIN_M``
    high over a run of three voxels observed free in its column: a beam, a slab, a gate's board over
    its opening; a wall's face has no free run under it), ``NO_CAP_M`` where there is none; and bool
    the columns that hold an overhang themselves."""
    import cv2

    i0, i1, j0, j1 = window
    s = gm.spec
    g = int(math.ceil(OVERHANG_SHADOW_M / s.resolution_m))
    a0, a1, b0, b1 = max(i0 - g, 0), min(i1 + g, s.shape[0]), max(j0 - g, 0), min(j1 + g, s.shape[1])
    zs = s.axis_centers(2)
    k_lo = int(np.searchsorted(zs, OVERHANG_MIN_M))
    thd = gm.p_thd if cfg.p_thd is None else cfg.p_thd
    k = overhang_bottoms(gm.labels[a0:a1, b0:b1], gm.cnt_occupied[a0:a1, b0:b1], gm.cnt_vacant[a0:a1, b0:b1],
                         float(thd), k_lo, int(Label.OBSERVED))
    k = np.where(face_of_a_wall(gm, cfg, (a0, a1, b0, b1), k), -1, k)
    has = k >= 0
    bottom = np.where(has, zs[np.maximum(k, 0)] - s.resolution_m / 2, NO_CAP_M).astype(np.float32)
    if has.any():
        ker = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * g + 1, 2 * g + 1))
        bottom = cv2.erode(bottom, ker, borderType=cv2.BORDER_CONSTANT, borderValue=NO_CAP_M)
    inner = (slice(i0 - a0, i1 - a0), slice(j0 - b0, j1 - b0))
    return bottom[inner], has[inner]


def surface_columns(gm: GridMap, cfg: MovableConfig, mask: np.ndarray) -> np.ndarray:
    """(nx, ny) bool: the columns of ``mask`` with a voxel above the ground clearance occupied
    (:meth:`GridMap.occupied` at the planner's threshold; only those columns are read, gathered as
    (n, 1, nz)). What is under such a surface is hidden by it (the inside of a box seen from above),
    not looked over, unless it is an overhang (observed free space under it, :func:`overhang_cap`)."""
    out = np.zeros(mask.shape, bool)
    ii, jj = np.nonzero(mask)
    if len(ii) == 0:
        return out
    s = gm.spec
    k0 = int(np.searchsorted(s.axis_centers(2), cfg.ground_clearance_m - 1e-9))
    col = lambda a: np.ascontiguousarray(a[ii, jj, k0:])[:, None, :]  # noqa: E731
    o = s.origin_m
    sub = GridMap(GridSpec((o[0], o[1], o[2] + k0 * s.resolution_m), s.resolution_m, (len(ii), 1, s.shape[2] - k0)),
                  col(gm.labels), col(gm.cnt_occupied), col(gm.cnt_vacant), gm.p_thd)
    out[ii, jj] = sub.occupied(cfg.p_thd)[:, 0].any(axis=1)
    return out


def known_run_from(gm: GridMap, cfg: MovableConfig, start_m: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """(nx, ny) float32: in the columns of ``mask``, the height [m] where the free run of the
    reading ``cfg`` that starts at ``start_m`` (nx, ny) ends (the bottom face of its first voxel
    that is not free; the map's top, or inf with ``free_above_map``, where there is none), 0
    elsewhere. Only those columns are read (gathered, as (n, 1, nz) columns for
    :func:`~.movable.planning_masks`)."""
    from ..mapping.grid import GridSpec
    from .movable import planning_masks

    spec = gm.spec
    out = np.zeros(spec.shape[:2], np.float32)
    ii, jj = np.nonzero(mask)
    if len(ii) == 0:
        return out
    res, nz = spec.resolution_m, spec.shape[2]
    z_top0 = spec.origin_m[2] + res / 2  # top face of voxel 0
    # the first voxel not wholly below start_m; a few below it for the unknown-gap rule's context
    # (k <= nz, so k0 < nz: at least one voxel is read)
    k = np.clip(np.floor((start_m[ii, jj] - z_top0) / res + 1e-4).astype(np.int64) + 1, 0, nz)
    k0 = max(int(k.min()) - cfg.unknown_gap_voxels - 1, 0)
    sub_spec = GridSpec((spec.origin_m[0], spec.origin_m[1], spec.origin_m[2] + k0 * res), res, (len(ii), 1, nz - k0))
    col = lambda a: np.ascontiguousarray(a[ii, jj, k0:])[:, None, :]  # noqa: E731
    occ, unobs = planning_masks(GridMap(sub_spec, col(gm.labels), col(gm.cnt_occupied), col(gm.cnt_vacant),
                                        gm.p_thd), cfg)
    notfree = (occ | unobs)[:, 0, :] & (np.arange(nz - k0)[None, :] >= (k - k0)[:, None])
    kb = np.argmax(notfree, axis=1)
    top = np.inf if cfg.free_above_map else spec.origin_m[2] + (nz - 0.5) * res
    out[ii, jj] = np.where(notfree.any(axis=1), spec.origin_m[2] + (k0 + kb - 0.5) * res, top)
    return out


def free_space(gm: GridMap, cfg: MovableConfig, pad: int, levels_m: tuple[float, ...] = (0.0,),
               prior_disks_m=(), prior_mask: np.ndarray | None = None,
               seen_prior_mask: np.ndarray | None = None, seen_prior_disks_m=(),
               prior_heights_m: np.ndarray | None = None) -> FreeSpace:
    """The readings of ``gm`` (see the module docstring) on the layers ``levels_m``.

    Regions free a priori take the optimistic reading on the known map (no obstacle seen there):
    ``prior_disks_m`` (x, y, radius) and ``prior_mask`` (nx, ny) bool everywhere in them (where
    the robot stands, the volume its own body has swept); ``seen_prior_disks_m`` (around the
    start: the paper's a-priori free space ahead) in the columns the cameras have looked over
    (:func:`seen_columns`); ``prior_heights_m`` (nx, ny) up to that height in each column (the
    body of the robot filled it: nothing above it is assumed); ``seen_prior_mask`` (around the
    robot later on) in the columns looked over, up to the underside of an observed overhang
    within ``OVERHANG_SHADOW_M`` (:func:`overhang_cap`: its depth beyond the front edge is unknown)."""
    if pad < 0:
        raise VoxwalkError(f"free_space: pad: expected >= 0, got {pad}")
    known_cfg = dataclasses.replace(cfg, unobserved_is_free=False, hidden_blocks=False)
    known = _heights(gm, known_cfg, levels_m)
    opt = _optimistic_heights(gm, cfg, levels_m)
    # the search and the final decisions (no path, goal in an obstacle): an occupied voxel counts
    # after optimistic_min_observations measurements (one stereo outlier does not end a run)
    k_opt = max(cfg.min_observations, cfg.optimistic_min_observations)
    search = opt if k_opt == cfg.min_observations else _optimistic_heights(gm, cfg, levels_m, k_opt)
    spec = gm.spec
    xs, ys = spec.axis_centers(0), spec.axis_centers(1)
    shape = known.shape[1:]
    masks = {}
    for name, m in (("prior_mask", prior_mask), ("seen_prior_mask", seen_prior_mask)):
        masks[name] = np.zeros(shape, bool) if m is None else np.asarray(m, bool).copy()
        if masks[name].shape != shape:
            raise VoxwalkError(f"free_space: {name}: expected shape {shape}, got {masks[name].shape}")
    if prior_heights_m is not None:
        prior_heights_m = np.asarray(prior_heights_m, np.float32)
        if prior_heights_m.shape != shape:
            raise VoxwalkError(f"free_space: prior_heights_m: expected shape {shape}, got {prior_heights_m.shape}")
    disks = lambda ds: np.logical_or.reduce([(xs[:, None] - cx) ** 2 + (ys[None, :] - cy) ** 2 <= r * r  # noqa: E731
                                             for (cx, cy, r) in ds] or [np.zeros(shape, bool)])
    prior = masks["prior_mask"] | disks(prior_disks_m)
    seen_prior = masks["seen_prior_mask"]
    start_seen = disks(seen_prior_disks_m)
    # around the start (the paper's a-priori free space ahead): whole columns the cameras looked over
    prior |= seen_columns(gm, cfg, start_seen)
    seen_prior &= ~prior
    looked = seen_columns(gm, cfg, seen_prior)
    if looked.any():  # around the robot: looked-over columns, up to the underside of an overhang near
        ii, jj = np.nonzero(looked)
        i0, i1, j0, j1 = int(ii.min()), int(ii.max()) + 1, int(jj.min()), int(jj.max()) + 1
        cap = np.zeros(shape, np.float32)
        window = (i0, i1, j0, j1)
        under, overhang = overhang_cap(gm, cfg, window)
        hidden = surface_columns(gm, cfg, looked)[i0:i1, j0:j1] & ~overhang
        cap[i0:i1, j0:j1] = np.where(looked[i0:i1, j0:j1] & ~hidden, under, 0.0)
        prior_heights_m = cap if prior_heights_m is None else np.maximum(prior_heights_m, cap)
    if prior.any():
        known = np.where(prior[None], np.maximum(known, opt), known)
    if prior_heights_m is not None:  # free up to a height only (the robot's own body filled it) ...
        base = np.asarray(levels_m, np.float32)[:, None, None]
        # ... and on from there as far as the map has observed it free (a column free a priori to
        # the top of the arm that swept it and observed free above is free all the way up)
        cont = known_run_from(gm, known_cfg, prior_heights_m, prior_heights_m > base[0, 0, 0])
        ph = np.maximum(prior_heights_m, cont)[None]
        known = np.where(prior_heights_m[None] > base, np.maximum(known, np.minimum(opt, ph)), known)
    return FreeSpace(_pad(known, pad), _pad(search, pad), float(xs[0]), float(ys[0]), spec.resolution_m, pad,
                     tuple(levels_m), None if search is opt else _pad(opt, pad))


def confirmed_space(gm: GridMap, fs: FreeSpace, cfg: MovableConfig) -> FreeSpace | None:
    """``fs`` with the search's reading recomputed counting a voxel as occupied only once it was
    observed ``cfg.final_min_observations`` times (CNT_o + CNT_v): the reading a final stop (no
    path, goal in an obstacle) must also hold on. ``known`` and the margins' reading
    (``not_occupied``) stay ``fs``'s own, so steps still need observed free space and stay clear of
    every voxel observed occupied. None when that is the search's own reading."""
    k_opt = max(cfg.min_observations, cfg.optimistic_min_observations)
    if cfg.final_min_observations <= k_opt:
        return None
    if gm.spec.shape[:2] != fs.shape:
        raise VoxwalkError(f"confirmed_space: map columns {gm.spec.shape[:2]}: expected the free space's {fs.shape}")
    opt = _optimistic_heights(gm, cfg, fs.levels_m, cfg.final_min_observations)
    return dataclasses.replace(fs, optimistic=_pad(opt, fs.pad), margins=fs.not_occupied)
