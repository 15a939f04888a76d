"""OctoMap ``.bt`` files <-> voxwalk grid maps (octomap-python).

Writing (``map.bt`` of ``voxwalk map``): every voxel that the map classes OCCUPIED (p >= p_thd, or a
single view's Occupied) becomes an occupied OctoMap leaf and every observed, not occupied voxel
(VACANT) a free leaf, at the map's resolution; everything else (never observed: HIDDEN, UNKNOWN,
OUT_OF_VIEW) is left out, which OctoMap reads as unknown. A ``.bt`` holds the maximum-likelihood
state only (one bit each for known and occupied), so the counters and p_thd are not in it.

OctoMap's cells are fixed to the world: cell n spans [n, n + 1) * resolution on each axis, its centre
at (n + 1/2) * resolution. A voxwalk grid whose voxel centres sit on those centres is written cell
for cell; any other grid (e.g. the default bounds, whose centres are multiples of the resolution)
is written shifted by ``offset_m`` (at most half a voxel per axis, reported by :func:`write_bt`
and in ``summary.json``) onto the nearest OctoMap cells.

Reading (``voxwalk plan MAP.bt``): the grid spans the tree's known cells (``getMetricMin`` ..
``getMetricMax``) at its resolution; occupied cells become OBSERVED with CNT_o = ``observations``,
CNT_v = 0 (p = 1), free cells OBSERVED with CNT_o = 0, CNT_v = ``observations`` (p = 0), unknown
cells OUT_OF_VIEW. Pruned (coarser) leaves fill all the cells they cover. ``voxwalk plan`` grows
the grid with OUT_OF_VIEW cells to hold the robot's start when the tree's known cells begin
ahead of it (:func:`cover_xy`).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import VoxwalkError
from ..formats.atomic import atomic_path
from .config import check_memory
from .grid import GridMap, GridSpec, Label


def _octomap():
    try:
        import octomap
    except ImportError:  # pragma: no cover - a dependency of voxwalk
        raise VoxwalkError("OctoMap files need the octomap-python package (pip install octomap-python)") from None
    return octomap


def bt_offset_m(spec: GridSpec) -> np.ndarray:
    """Shift (3,) [m] that moves the grid's voxel centres onto OctoMap cell centres (|.| <= res / 2)."""
    r = spec.resolution_m
    o = np.asarray(spec.origin_m, np.float64)
    return r * (np.floor(o / r + 1e-6) + 0.5) - o


def write_bt(gm: GridMap, path: str | Path, p_thd: float | None = None) -> dict:
    """Write ``gm`` as an OctoMap binary tree (atomic); returns counts and the offset applied."""
    octomap = _octomap()
    spec = gm.spec
    off = bt_offset_m(spec)
    origin = np.asarray(spec.origin_m, np.float64) + off
    occ = gm.occupied(p_thd)
    free = gm.free(p_thd)
    tree = octomap.OcTree(spec.resolution_m)
    for mask, value in ((free, False), (occ, True)):
        idx = np.argwhere(mask)
        if len(idx):
            tree.updateNodes(origin + spec.resolution_m * idx, value, True)
    tree.updateInnerOccupancy()
    with atomic_path(path) as tmp:
        if not tree.writeBinary(str(tmp).encode()):
            raise VoxwalkError(f"{path}: OctoMap could not write the file")
    return {"occupied": int(occ.sum()), "free": int(free.sum()), "resolution_m": spec.resolution_m,
            "offset_m": [float(v) for v in off], "leaf_nodes": int(tree.getNumLeafNodes())}


def read_bt(path: str | Path, observations: int = 1, max_memory_mb: float = 512.0, p_thd: float = 0.5) -> GridMap:
    """A voxwalk :class:`GridMap` from an OctoMap ``.bt`` (see the module docstring)."""
    octomap = _octomap()
    path = Path(path)
    if not path.is_file():
        raise VoxwalkError(f"{path}: no such OctoMap file")
    if not 1 <= observations <= 16383:
        raise VoxwalkError(f"{path}: observations: expected an integer in 1..16383, got {observations}")
    if path.read_bytes()[:64].find(b"# Octomap OcTree binary file") != 0:
        raise VoxwalkError(f"{path}: not an OctoMap binary tree (.bt): expected the header "
                           "'# Octomap OcTree binary file'")
    tree = octomap.OcTree(0.1)
    if not tree.readBinary(str(path).encode()):
        raise VoxwalkError(f"{path}: OctoMap could not read the binary tree")
    r = float(tree.getResolution())
    if tree.getNumLeafNodes() == 0:
        raise VoxwalkError(f"{path}: the OctoMap tree holds no known cells")
    lo = np.asarray(tree.getMetricMin(), np.float64)
    hi = np.asarray(tree.getMetricMax(), np.float64)
    if not (np.isfinite(r) and r > 0 and np.isfinite(lo).all() and np.isfinite(hi).all()):
        raise VoxwalkError(f"{path}: expected a positive finite resolution and finite bounds, got resolution {r}, "
                           f"bounds {lo.tolist()} .. {hi.tolist()}")
    n0 = np.round(lo / r).astype(np.int64)            # first cell index per axis
    shape = tuple(int(v) for v in np.maximum(np.round(hi / r).astype(np.int64) - n0, 1))
    spec = GridSpec(tuple(float(v) for v in (n0 + 0.5) * r), r, shape)
    try:
        check_memory(spec, max_memory_mb)
    except VoxwalkError as e:
        raise VoxwalkError(f"{path}: {e}") from None
    # one pass over the leaves (3x faster than querying every cell with getLabels); a pruned leaf
    # covers size / resolution cells per axis
    lab = np.full(shape, -1, np.int8)
    corners, sizes, occ = [], [], []
    for it in tree.begin_leafs():
        corners.append(it.getCoordinate() - it.getSize() / 2)
        sizes.append(it.getSize())
        occ.append(tree.isNodeOccupied(it))
    a = np.round(np.asarray(corners) / r).astype(np.int64) - n0
    k = np.round(np.asarray(sizes) / r).astype(np.int64)
    value = np.where(occ, 1, 0).astype(np.int8)
    one = k == 1
    lab[tuple(a[one].T)] = value[one]  # leaves at full depth, all at once
    for (i, j, l), n, v in zip(a[~one], k[~one], value[~one]):
        lab[max(i, 0):i + n, max(j, 0):j + n, max(l, 0):l + n] = v
    gm = GridMap.empty(spec, p_thd)
    gm.labels[lab >= 0] = Label.OBSERVED
    gm.cnt_occupied[lab == 1] = observations
    gm.cnt_vacant[lab == 0] = observations
    return gm


def cover_xy(gm: GridMap, xy_m) -> GridMap:
    """``gm`` grown with OUT_OF_VIEW cells (never observed) until its x/y extent holds the point
    ``xy_m`` (an OctoMap tree only spans its known cells, which may begin ahead of the robot)."""
    spec = gm.spec
    r = spec.resolution_m
    u = (np.asarray(xy_m, np.float64) - np.asarray(spec.origin_m[:2])) / r  # in cells from the first centre
    before = np.maximum(-np.floor(u).astype(int), 0)  # the point ends up inside a cell, not on its edge
    after = np.maximum(np.ceil(u).astype(int) - (np.asarray(spec.shape[:2]) - 1), 0)
    if not before.any() and not after.any():
        return gm
    pad = ((before[0], after[0]), (before[1], after[1]), (0, 0))
    origin = (spec.origin_m[0] - r * before[0], spec.origin_m[1] - r * before[1], spec.origin_m[2])
    shape = (spec.shape[0] + before[0] + after[0], spec.shape[1] + before[1] + after[1], spec.shape[2])
    return GridMap(GridSpec(tuple(float(v) for v in origin), r, tuple(int(v) for v in shape)),
                   np.pad(gm.labels, pad, constant_values=int(Label.OUT_OF_VIEW)), np.pad(gm.cnt_occupied, pad),
                   np.pad(gm.cnt_vacant, pad), gm.p_thd)


def load_map(path: str | Path, observations: int = 1, cover_xy_m=None) -> GridMap:
    """``map.npz`` (voxwalk) or ``.bt`` (OctoMap, read by :func:`read_bt`; grown to hold the point
    ``cover_xy_m``, e.g. the robot's start, when given)."""
    if Path(path).suffix.lower() == ".bt":
        gm = read_bt(path, observations=observations)
        return gm if cover_xy_m is None else cover_xy(gm, cover_xy_m)
    return GridMap.load(path)


__all__ = ["write_bt", "read_bt", "load_map", "cover_xy", "bt_offset_m"]
