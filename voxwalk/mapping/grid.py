"""The grid map container, its label enum and the ``map.npz`` format (the map stage's contract).

``map.npz`` keys (all arrays; documented in datasets/README.md):

* ``format`` = "voxwalk-map", ``version`` = 1
* ``labels``  uint8 (nx, ny, nz), values of :class:`Label`
* ``cnt_occupied``, ``cnt_vacant``  uint16 (nx, ny, nz): CNT_o and CNT_v of eq. (5)
* ``origin_m`` float64 (3,): world position of the centre of voxel (0, 0, 0)
* ``resolution_m`` float64 scalar: voxel edge
* ``shape`` int64 (3,)
* ``p_thd`` float64 scalar in [0, 1]: occupancy threshold on p = CNT_o / (CNT_o + CNT_v)
* ``legend`` str array: ``"<value>=<NAME>"`` for every label
* ``frame`` str: "world" (x forward, y left, z up)

Voxel (i, j, k) has its centre at ``origin_m + resolution_m * (i, j, k)``; a grid from
``bounds_min`` to ``bounds_max`` holds both bounds as voxel centres, as in the paper
((2.0/0.02 + 1) x (2.0/0.02 + 1) x (5.0/0.02 + 1) = 2,560,451 voxels).
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import VoxwalkError

MAP_FORMAT = "voxwalk-map"
MAP_VERSION = 1


class Label(enum.IntEnum):
    """Voxel labels. Single-view generation (III-C) uses OCCUPIED / VACANT; an accumulated map
    (III-D) stores OBSERVED plus the two counters instead."""

    OUT_OF_VIEW = 0  # never inside a camera's view
    UNKNOWN = 1      # seen, but no range at its pixel (and never observed)
    HIDDEN = 2       # behind a measured surface (and neither observed nor unknown)
    VACANT = 3       # single view: in front of the measured surface
    OCCUPIED = 4     # single view: within one resolution of the measured surface
    OBSERVED = 5     # accumulated: measured at least once; p = CNT_o / (CNT_o + CNT_v)

    @classmethod
    def legend(cls) -> list[str]:
        return [f"{int(m)}={m.name}" for m in cls]


@dataclass(frozen=True)
class GridSpec:
    origin_m: tuple[float, float, float]
    resolution_m: float
    shape: tuple[int, int, int]

    def __post_init__(self):
        if not self.resolution_m > 0:
            raise VoxwalkError(f"grid resolution_m: expected a positive value, got {self.resolution_m}")
        if len(self.shape) != 3 or min(self.shape) < 1:
            raise VoxwalkError(f"grid shape: expected three positive sizes, got {self.shape}")

    @classmethod
    def from_bounds(cls, bounds_min_m, bounds_max_m, resolution_m: float) -> "GridSpec":
        lo = np.asarray(bounds_min_m, dtype=np.float64)
        hi = np.asarray(bounds_max_m, dtype=np.float64)
        if lo.shape != (3,) or hi.shape != (3,):
            raise VoxwalkError("grid bounds: expected 3 values each for bounds_min_m and bounds_max_m")
        if np.any(hi <= lo):
            axis = "xyz"[int(np.argmax(hi <= lo))]
            raise VoxwalkError(f"grid bounds: expected bounds_min_m < bounds_max_m on {axis}, got {lo} and {hi}")
        if not (resolution_m > 0 and math.isfinite(resolution_m)):
            raise VoxwalkError(f"grid resolution_m: expected a positive finite value, got {resolution_m}")
        if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi - lo))):
            raise VoxwalkError(f"grid bounds: expected finite bounds_min_m and bounds_max_m, got {lo} and {hi}")
        with np.errstate(over="ignore"):  # an overflow is refused just below
            cells = (hi - lo) / resolution_m
        if not np.all(np.isfinite(cells)):
            raise VoxwalkError(f"grid bounds: extent {hi - lo} m over resolution {resolution_m:g} m is not a finite "
                               f"number of voxels")
        # Python integers: a huge extent gives a huge count (refused by the memory check), not an overflow
        shape = tuple(math.floor(float(c) + 1e-6) + 1 for c in cells)
        return cls(tuple(float(v) for v in lo), float(resolution_m), shape)

    @property
    def num_voxels(self) -> int:
        return int(np.prod(self.shape))

    @property
    def bounds_max_m(self) -> np.ndarray:
        return np.asarray(self.origin_m) + self.resolution_m * (np.asarray(self.shape) - 1)

    def centers(self) -> np.ndarray:
        """(nx, ny, nz, 3) voxel centres [m] (memory-hungry for big grids)."""
        axes = [self.origin_m[a] + self.resolution_m * np.arange(self.shape[a]) for a in range(3)]
        return np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1)

    def axis_centers(self, axis: int) -> np.ndarray:
        return self.origin_m[axis] + self.resolution_m * np.arange(self.shape[axis])

    def index_of(self, points_m: np.ndarray) -> np.ndarray:
        """(N, 3) world points -> (N, 3) int voxel indices (nearest centre; may be out of range)."""
        p = np.asarray(points_m, dtype=np.float64)
        return np.floor((p - np.asarray(self.origin_m)) / self.resolution_m + 0.5).astype(np.int64)

    def in_bounds(self, idx: np.ndarray) -> np.ndarray:
        idx = np.asarray(idx)
        return np.all((idx >= 0) & (idx < np.asarray(self.shape)), axis=-1)

    def window(self, window: tuple[int, int, int, int]) -> "GridSpec":
        """The spec of the columns ``[i0, i1) x [j0, j1)`` (all k): same voxels, origin at (i0, j0, 0)."""
        i0, i1, j0, j1 = (int(v) for v in window)
        if not (0 <= i0 < i1 <= self.shape[0] and 0 <= j0 < j1 <= self.shape[1]):
            raise VoxwalkError(f"grid window: expected 0 <= i0 < i1 <= {self.shape[0]} and 0 <= j0 < j1 <= "
                               f"{self.shape[1]}, got {tuple(window)}")
        o = self.origin_m
        return GridSpec((o[0] + self.resolution_m * i0, o[1] + self.resolution_m * j0, o[2]), self.resolution_m,
                        (i1 - i0, j1 - j0, self.shape[2]))

    def window_of(self, xy_min_m, xy_max_m) -> tuple[int, int, int, int] | None:
        """The column window ``(i0, i1, j0, j1)`` of the voxels whose centres lie in the world
        rectangle [xy_min_m, xy_max_m] (x, y [m]), clipped to the grid; None if none does."""
        lo = np.ceil((np.asarray(xy_min_m, np.float64) - self.origin_m[:2]) / self.resolution_m - 1e-9)
        hi = np.floor((np.asarray(xy_max_m, np.float64) - self.origin_m[:2]) / self.resolution_m + 1e-9)
        lo = np.maximum(lo, 0).astype(int)
        hi = np.minimum(hi, np.asarray(self.shape[:2]) - 1).astype(int)
        if np.any(lo > hi):
            return None
        return int(lo[0]), int(hi[0]) + 1, int(lo[1]), int(hi[1]) + 1


@dataclass
class GridMap:
    """Labels and counters on a :class:`GridSpec` (NumPy arrays, the exchange form)."""

    spec: GridSpec
    labels: np.ndarray        # uint8 (nx, ny, nz)
    cnt_occupied: np.ndarray  # uint16
    cnt_vacant: np.ndarray    # uint16
    p_thd: float = 0.5

    def __post_init__(self):
        for name in ("labels", "cnt_occupied", "cnt_vacant"):
            a = getattr(self, name)
            if a.shape != tuple(self.spec.shape):
                raise VoxwalkError(f"GridMap.{name}: expected shape {self.spec.shape}, got {a.shape}")
        if not 0.0 <= self.p_thd <= 1.0:
            raise VoxwalkError(f"p_thd: expected a probability in [0, 1], got {self.p_thd}")

    @classmethod
    def empty(cls, spec: GridSpec, p_thd: float = 0.5) -> "GridMap":
        return cls(spec, np.zeros(spec.shape, np.uint8), np.zeros(spec.shape, np.uint16),
                   np.zeros(spec.shape, np.uint16), p_thd)

    def probability(self) -> np.ndarray:
        """Eq. (5) as a fraction in [0, 1]; NaN where never observed."""
        o = self.cnt_occupied.astype(np.float32)
        n = o + self.cnt_vacant.astype(np.float32)
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.where(n > 0, o / n, np.nan)

    def occupied(self, p_thd: float | None = None) -> np.ndarray:
        """Boolean mask: single-view OCCUPIED, or OBSERVED with p >= p_thd."""
        thd = self.p_thd if p_thd is None else p_thd
        o = self.cnt_occupied.astype(np.float32)
        n = o + self.cnt_vacant.astype(np.float32)
        acc = (self.labels == Label.OBSERVED) & (n > 0) & (o >= thd * n)
        return acc | (self.labels == Label.OCCUPIED)

    def free(self, p_thd: float | None = None) -> np.ndarray:
        """Observed (or single-view VACANT) and not occupied."""
        obs = (self.labels == Label.OBSERVED) | (self.labels == Label.VACANT)
        return obs & ~self.occupied(p_thd)

    def counts(self) -> dict[str, int]:
        out = {m.name: int(np.count_nonzero(self.labels == m)) for m in Label}
        out["OCCUPIED_P_THD"] = int(np.count_nonzero(self.occupied()))
        return out

    def save(self, path: str | Path) -> Path:
        from ..formats.atomic import atomic_write_npz

        return atomic_write_npz(
            path, format=np.array(MAP_FORMAT), version=np.array(MAP_VERSION), labels=self.labels,
            cnt_occupied=self.cnt_occupied, cnt_vacant=self.cnt_vacant,
            origin_m=np.asarray(self.spec.origin_m, np.float64), resolution_m=np.float64(self.spec.resolution_m),
            shape=np.asarray(self.spec.shape, np.int64), p_thd=np.float64(self.p_thd),
            legend=np.array(Label.legend()), frame=np.array("world"))

    @classmethod
    def load(cls, path: str | Path) -> "GridMap":
        path = Path(path)
        try:
            z = np.load(path, allow_pickle=False)
        except FileNotFoundError:
            raise VoxwalkError(f"{path}: no such map file") from None
        except Exception as e:
            raise VoxwalkError(f"{path}: not a voxwalk map.npz ({type(e).__name__})") from None
        if not isinstance(z, np.lib.npyio.NpzFile):
            raise VoxwalkError(f"{path}: not a voxwalk map.npz (a single .npy array, not an .npz archive)")
        with z:
            return cls._from_npz(z, path)

    MAX_VOXELS = 2**31  # a map.npz claiming more is refused before anything is allocated

    @classmethod
    def _from_npz(cls, z, path: Path) -> "GridMap":
        """Keys, dtypes, shapes, finite numbers and the label range checked before use."""
        keys = set(z.files)
        need = ("format", "version", "labels", "cnt_occupied", "cnt_vacant", "origin_m", "resolution_m", "shape",
                "p_thd")
        if "format" not in keys or z["format"].dtype.kind not in "US" or str(z["format"]) != MAP_FORMAT:
            raise VoxwalkError(f"{path}: format: expected {MAP_FORMAT!r}")
        missing = [k for k in need if k not in keys]
        if missing:
            raise VoxwalkError(f"{path}: missing key {missing[0]!r} (expected {', '.join(need)})")

        def arr(key, kinds, shape=None):
            try:
                a = z[key]
            except Exception as e:  # a corrupt member of the zip
                raise VoxwalkError(f"{path}: {key}: unreadable ({type(e).__name__})") from None
            if a.dtype.kind not in kinds or (shape is not None and a.shape != shape):
                raise VoxwalkError(f"{path}: {key}: expected {'an integer' if kinds == 'iu' else 'a number'} "
                                   f"array of shape {shape}, got {a.dtype} {a.shape}")
            if a.dtype.kind == "f" and not np.all(np.isfinite(a)):
                raise VoxwalkError(f"{path}: {key}: expected finite numbers")
            return a

        version = arr("version", "iu", ())
        if int(version) != MAP_VERSION:
            raise VoxwalkError(f"{path}: version: expected {MAP_VERSION}, got {int(version)}")
        shape = tuple(int(v) for v in arr("shape", "iu", (3,)))
        if min(shape) < 1 or int(np.prod(np.asarray(shape, dtype=np.float64))) > cls.MAX_VOXELS:
            raise VoxwalkError(f"{path}: shape: expected three positive sizes of at most {cls.MAX_VOXELS} voxels "
                               f"in all, got {shape}")
        origin = tuple(float(v) for v in arr("origin_m", "iuf", (3,)))
        res = float(arr("resolution_m", "iuf", ()))
        if not res > 0:
            raise VoxwalkError(f"{path}: resolution_m: expected a positive voxel edge [m], got {res}")
        p_thd = float(arr("p_thd", "iuf", ()))
        if not 0.0 <= p_thd <= 1.0:
            raise VoxwalkError(f"{path}: p_thd: expected a probability in [0, 1], got {p_thd}")
        labels = arr("labels", "u", shape)
        if labels.dtype != np.uint8:
            raise VoxwalkError(f"{path}: labels: expected uint8, got {labels.dtype}")
        top = int(labels.max()) if labels.size else 0
        if top > max(Label):
            raise VoxwalkError(f"{path}: labels: expected values 0..{int(max(Label))} ({', '.join(Label.legend())}), "
                               f"got {top}")
        cnt = []
        for key in ("cnt_occupied", "cnt_vacant"):
            c = arr(key, "u", shape)
            if c.dtype.itemsize > 2:
                raise VoxwalkError(f"{path}: {key}: expected uint16 counters, got {c.dtype}")
            cnt.append(c.astype(np.uint16))
        return cls(GridSpec(origin, res, shape), labels, cnt[0], cnt[1], p_thd)
