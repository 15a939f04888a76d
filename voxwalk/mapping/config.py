"""``MapConfig``: the grid, the accumulation rules and the outputs of ``voxwalk map``."""

from __future__ import annotations

from dataclasses import dataclass

from ..config import check, field
from ..errors import VoxwalkError
from .grid import GridSpec, Label

STATE_BYTES_PER_VOXEL = 4  # one uint32: 4-bit label, 14-bit CNT_o, 14-bit CNT_v (paper: 4 bytes)


MAX_VACANCY_FILL_PX = 16


def is_pixel_radius(v) -> bool:
    """An integer (not a bool) in 0..MAX_VACANCY_FILL_PX: a vacancy fill radius."""
    return isinstance(v, int) and not isinstance(v, bool) and 0 <= v <= MAX_VACANCY_FILL_PX


@dataclass(frozen=True)
class MapConfig:
    bounds_min_m: tuple[float, float, float] | None = field(
        None, "world position of the first voxel centre [m]; null (with bounds_max_m) = derived from the "
        "dataset's camera poses, covering where the robot stands and walks (configs/map/paper.yaml: the paper's "
        "Fig. 6 grid, 2.5 m ahead, 1 m right, 0.5 m under the floor)")
    bounds_max_m: tuple[float, float, float] | None = field(
        None, "world position of the last voxel centre [m]; both bounds are voxel centres; null = derived")
    resolution_m: float = field(0.02, "voxel edge [m]; also the Occupied tolerance |Z - z| < resolution")
    p_thd: float = field(0.5, "occupancy threshold on p = CNT_o / (CNT_o + CNT_v), eq. (5), in [0, 1]")
    band_min_m: float = field(0.0, "accumulate only voxels at least this far in front of the camera "
                                   "(camera z [m]; paper IV: 2 m)")
    band_max_m: float | None = field(None, "accumulate only voxels at most this far in front of the "
                                           "camera (camera z [m]; paper IV: 4 m); null = no limit")
    inf_as_free: bool = field(False, "treat depth = inf as a ray that hit nothing (voxels Vacant) instead "
                                     "of 'no range' (Unknown, the paper's rule); for exact depth only")
    vacancy_fill_px: int = field(0, "a voxel whose pixel has no range is Vacant when it lies a voxel in front of the "
                                    "nearest range within this many pixels (rays through the voxel itself out to "
                                    "f * resolution / (2 r) m; reference.vacancy_depth); 0 = the paper's rule "
                                    "(Unknown). Navigation runs use nav.vacancy_fill_px")
    max_memory_mb: float = field(512.0, "refuse grids whose state would need more than this [MiB] "
                                        "(4 bytes per voxel), before allocating")
    frame_step: int = field(1, "use every n-th frame of the dataset")
    max_frames: int | None = field(None, "use at most this many frames (after frame_step); null = all")
    ply_labels: tuple[str, ...] = field(("OCCUPIED",), "what map.ply holds: OCCUPIED (p >= p_thd, red), "
                                        "HIDDEN (blue), OUT_OF_VIEW (green), VACANT (grey), UNKNOWN (yellow)")
    render: bool = field(True, "write PNG renders through Open3D's offscreen renderer (in a subprocess)")
    render_timeout_s: float = field(300.0, "give up on the renderer after this long [s]")

    def __post_init__(self):
        check(self.resolution_m > 0, "resolution_m", "a positive voxel size in metres", self.resolution_m)
        check(0.0 <= self.p_thd <= 1.0, "p_thd", "a probability in [0, 1]", self.p_thd)
        check(self.band_min_m >= 0, "band_min_m", "a non-negative distance in metres", self.band_min_m)
        check(self.band_max_m is None or self.band_max_m > self.band_min_m, "band_max_m",
              f"null or a distance greater than band_min_m = {self.band_min_m} m", self.band_max_m)
        check(self.max_memory_mb > 0, "max_memory_mb", "a positive size in MiB", self.max_memory_mb)
        check(is_pixel_radius(self.vacancy_fill_px), "vacancy_fill_px", "an integer in 0..16 (pixels)",
              self.vacancy_fill_px)
        check(self.frame_step >= 1, "frame_step", "an integer >= 1", self.frame_step)
        check(self.max_frames is None or self.max_frames >= 1, "max_frames", "null or >= 1", self.max_frames)
        check(self.render_timeout_s > 0, "render_timeout_s", "a positive time in seconds", self.render_timeout_s)
        for name in self.ply_labels:
            check(name in PLY_CLASSES, "ply_labels", f"names among {', '.join(PLY_CLASSES)}", name)
        check((self.bounds_min_m is None) == (self.bounds_max_m is None), "bounds_max_m",
              "given together with bounds_min_m (or both null: derived from the camera poses)", self.bounds_max_m)
        for a in range(3 if self.bounds_min_m is not None else 0):
            check(self.bounds_max_m[a] > self.bounds_min_m[a], "bounds_max_m",
                  f"bounds_min_m < bounds_max_m on {'xyz'[a]} ({self.bounds_min_m[a]} vs {self.bounds_max_m[a]})",
                  self.bounds_max_m)

    @property
    def band_m(self) -> tuple[float, float]:
        return (self.band_min_m, float("inf") if self.band_max_m is None else self.band_max_m)

    def grid_spec(self) -> GridSpec:
        if self.bounds_min_m is None:
            raise VoxwalkError("bounds_min_m / bounds_max_m: null derives the grid from a dataset's camera poses "
                               "(voxwalk.mapping.pipeline.dataset_grid_spec); give both for a grid without a dataset")
        spec = GridSpec.from_bounds(self.bounds_min_m, self.bounds_max_m, self.resolution_m)
        check_memory(spec, self.max_memory_mb)
        return spec


PLY_CLASSES = ("OCCUPIED", "HIDDEN", "OUT_OF_VIEW", "VACANT", "UNKNOWN")


def state_bytes(spec: GridSpec) -> int:
    return spec.num_voxels * STATE_BYTES_PER_VOXEL


def check_memory(spec: GridSpec, max_memory_mb: float) -> None:
    """Refuse (before any allocation) a grid whose state would pass ``max_memory_mb``."""
    need = state_bytes(spec)
    if need > max_memory_mb * 2**20:
        nx, ny, nz = spec.shape
        raise VoxwalkError(
            f"grid {nx}x{ny}x{nz} = {spec.num_voxels:,} voxels x {STATE_BYTES_PER_VOXEL} B = "
            f"{need / 2**20:.1f} MiB is over max_memory_mb = {max_memory_mb:g} MiB; "
            f"use a coarser resolution_m, smaller bounds or raise max_memory_mb")


__all__ = ["MapConfig", "Label", "check_memory", "state_bytes", "STATE_BYTES_PER_VOXEL", "PLY_CLASSES"]
