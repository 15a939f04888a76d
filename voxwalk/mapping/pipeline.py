"""``voxwalk map``: accumulate a dataset's depth images into a 3D grid map and write it out.

Outputs in ``OUT/``: ``map.npz`` (:mod:`voxwalk.mapping.grid`), ``map.ply`` (Open3D voxel grid) and
``map_points.ply`` (voxel centres) (:mod:`voxwalk.mapping.export`), ``map.bt`` (OctoMap,
:mod:`voxwalk.mapping.octomap_io`), ``render_*.png`` (:mod:`voxwalk.mapping.render`, optional),
``config.yaml`` (the resolved :class:`MapConfig`) and ``summary.json``. Nothing is written until
every frame has been integrated, and then into a temporary sibling folder renamed onto ``OUT`` at
the end, so a bad frame or an interruption leaves no partial map behind.
"""

from __future__ import annotations

import resource
import time
from pathlib import Path
from typing import Literal

import numpy as np

from ..config import replace, to_dict, write_config
from ..errors import VoxwalkError
from ..formats.atomic import atomic_write_json
from ..formats.dataset import Dataset, frame_name
from ..formats.pfm import read_pfm
from .config import MapConfig, check_memory, state_bytes
from .export import class_counts, write_map_points_ply, write_map_voxel_ply
from .grid import GridMap, GridSpec
from .kernels import MapAccumulator

DepthSource = Literal["gt", "stereo"]


def frame_indices(n: int, cfg: MapConfig) -> list[int]:
    idx = list(range(0, n, cfg.frame_step))
    return idx[: cfg.max_frames] if cfg.max_frames else idx


class DepthReader:
    """Depth images of the left camera: the dataset's exact depth or a stereo output folder."""

    def __init__(self, ds: Dataset, source: DepthSource, stereo_dir: str | Path | None = None):
        self.ds, self.source = ds, source
        self.size = ds.image_size("left")
        if source == "stereo":
            if stereo_dir is None:
                raise VoxwalkError("--depth stereo: expected --stereo DIR (the output of `voxwalk stereo`)")
            self.dir = Path(stereo_dir) / "depth"
            if not self.dir.is_dir():
                raise VoxwalkError(f"{stereo_dir}: no depth/ folder; expected the output of `voxwalk stereo`")
        elif source != "gt":
            raise VoxwalkError(f"--depth: expected gt or stereo, got {source!r}")

    def path(self, i: int) -> Path:
        if self.source == "gt":
            return self.ds.depth_path(i)
        return self.dir / f"{frame_name(self.ds.frames[i]['index'])}.pfm"

    def check(self, frames: list[int]) -> None:
        """Every selected frame's depth file present, complete and of the left camera's size, before
        the first update (headers only)."""
        for i in frames:
            self.ds.check_depth_file(self.path(i))

    def __call__(self, i: int) -> np.ndarray:
        path = self.path(i)
        if not path.is_file():
            raise VoxwalkError(f"{path}: missing depth image for frame {i}")
        d = read_pfm(path)
        w, h = self.size
        if d.shape != (h, w):
            raise VoxwalkError(f"{path}: expected a {w}x{h} depth image (the dataset's left camera), "
                               f"got {d.shape[1]}x{d.shape[0]}")
        return d


# Grid derived from the camera poses when the config gives no bounds (MapConfig bounds null): the
# robot stands where its cameras are and walks along +x (the planner's direction), so the grid spans
DERIVED_BEHIND_M = 0.5      # x: from this far behind the rearmost camera (the feet are behind the head)
DERIVED_AHEAD_M = 10.0      # ... to this far ahead of the foremost one (band_max_m when set; the stereo
#                             stage's default max_depth_m otherwise)
DERIVED_HALF_WIDTH_M = 1.0  # y: the cameras' lateral extent +- this (the paper's 2 m wide walking map)
DERIVED_ABOVE_M = 0.4       # z: from the second cell above the floor (z = 0; the floor is not mapped as an
#                             obstacle) to this far above the highest camera


def dataset_grid_spec(ds: Dataset, cfg: MapConfig, frames: list[int]) -> GridSpec:
    """The grid of :data:`DERIVED_BEHIND_M` ... above, from the poses of the frames that are mapped.

    Bounds are rounded outwards onto OctoMap's cell centres ((n + 1/2) * resolution), so map.bt is
    written cell for cell (no offset)."""
    cams = [c for c in ("left", "right") if c in ds.cameras]
    pos = np.array([ds.world_from_cam(i, c)[:3, 3] for i in frames for c in cams])
    ahead = cfg.band_max_m if cfg.band_max_m is not None else DERIVED_AHEAD_M
    r = cfg.resolution_m
    lo = np.array([pos[:, 0].min() - DERIVED_BEHIND_M, pos[:, 1].min() - DERIVED_HALF_WIDTH_M, 2 * r])
    hi = np.array([pos[:, 0].max() + ahead, pos[:, 1].max() + DERIVED_HALF_WIDTH_M,
                   max(pos[:, 2].max() + DERIVED_ABOVE_M, 2 * r + r)])
    lo = (np.floor(lo / r - 0.5 + 1e-9) + 0.5) * r  # the cell centre at or below
    hi = (np.ceil(hi / r - 0.5 - 1e-9) + 0.5) * r   # ... and at or above
    try:
        spec = GridSpec.from_bounds(lo, hi, r)
        check_memory(spec, cfg.max_memory_mb)
    except VoxwalkError as e:
        raise VoxwalkError(f"{ds.root}: the grid derived from the camera poses ({lo.round(3).tolist()} .. "
                           f"{hi.round(3).tolist()} m): {e}; give bounds_min_m / bounds_max_m") from None
    return spec


def accumulate_dataset(dataset: str | Path, cfg: MapConfig, depth: DepthSource = "gt",
                       stereo_dir: str | Path | None = None, progress: bool = True,
                       accumulator: MapAccumulator | None = None, rerun=None) -> tuple[GridMap, dict]:
    """Integrate the selected frames; returns the map and timing figures (writes nothing but the
    optional ``rerun`` recording (:class:`voxwalk.rerun_log.RerunLog`): per view the left camera's
    pose, image, depth (and stereo disparity) and the occupied voxels after its update)."""
    from tqdm import tqdm

    ds = Dataset(dataset)
    idx = frame_indices(len(ds), cfg)
    if not idx:
        raise VoxwalkError(f"{dataset}: no frames to map")
    # validates bounds and the memory cap before any allocation
    spec = cfg.grid_spec() if cfg.bounds_min_m is not None else dataset_grid_spec(ds, cfg, idx)
    reader = DepthReader(ds, depth, stereo_dir)
    K = ds.K("left")
    poses = [ds.world_from_cam(i, "left") for i in idx]  # every pose checked before the first update
    reader.check(idx)
    acc = accumulator or MapAccumulator(spec, cfg, image_size=ds.image_size("left"))
    times = []
    t_all = time.perf_counter()
    for i, T in tqdm(list(zip(idx, poses)), desc="map", unit="frame", disable=not progress):
        d = reader(i)
        t0 = time.perf_counter()
        acc.integrate(d, K, T, name=str(reader.path(i)))
        acc.sync()
        times.append(time.perf_counter() - t0)
        if rerun is not None:  # outside the update timing
            _log_view(rerun, ds, reader, i, d, K, T, acc)
    gm = acc.to_gridmap()
    timing = {"frames": len(idx), "total_s": time.perf_counter() - t_all,
              "first_update_ms": 1e3 * times[0],
              "update_ms_median_after_first": 1e3 * float(np.median(times[1:])) if len(times) > 1 else None}
    return gm, timing


def _log_view(log, ds: Dataset, reader: DepthReader, i: int, depth, K, T, acc) -> None:
    from ..rerun_log import log_gridmap

    log.set_frame(int(ds.frames[i]["index"]))
    disp = None
    if reader.source == "stereo":
        dp = reader.dir.parent / "disparity" / reader.path(i).name
        disp = read_pfm(dp) if dp.is_file() else None
    log.camera("left", T, K, ds.image_size("left"), image=ds.image(i, "left"), depth_m=depth, disparity_px=disp)
    log_gridmap(log, acc.to_gridmap())


def map_summary(gm: GridMap, cfg: MapConfig, bounds_from: str = "config") -> dict:
    spec = gm.spec
    return {
        "grid": {"shape": list(spec.shape), "num_voxels": spec.num_voxels, "resolution_m": spec.resolution_m,
                 "origin_m": list(spec.origin_m), "bounds_max_m": spec.bounds_max_m.tolist(),
                 "bounds_from": bounds_from},
        "memory": {"bytes_per_voxel": MapAccumulator.bytes_per_voxel, "state_mib": state_bytes(spec) / 2**20},
        "p_thd": gm.p_thd,
        "labels": gm.counts(),
        "classes": class_counts(gm),
        "band_m": [cfg.band_min_m, cfg.band_max_m],
    }


def build_map(dataset: str | Path, out: str | Path, cfg: MapConfig, depth: DepthSource = "gt",
              stereo_dir: str | Path | None = None, progress: bool = True, overwrite: bool = False,
              rerun_path: str | Path | None = None) -> dict:
    """Map a dataset and write ``OUT/{map.npz, map.ply, map_points.ply, map.bt, config.yaml, summary.json,
    render_*.png}`` (and the ``rerun_path`` recording, outside ``OUT``).

    Atomic as a set: ``out`` is checked first (not an input, not inside one, empty unless
    ``overwrite``), everything is written into a temporary sibling folder that is renamed onto
    ``out`` at the end (:func:`voxwalk.formats.outdir.staged_output`); the recording is written
    under a temporary name and dropped on any error."""
    from ..formats.outdir import check_out, staged_output
    from .octomap_io import write_bt

    out = Path(out)
    inputs = [dataset, stereo_dir]
    check_out(out, inputs, overwrite)
    log = None
    if rerun_path is not None:
        from ..rerun_log import RerunLog, check_rerun_path

        check_rerun_path(rerun_path, out, inputs)
        log = RerunLog(rerun_path, application_id="voxwalk map")
    try:
        gm, timing = accumulate_dataset(dataset, cfg, depth, stereo_dir, progress, rerun=log)
    except BaseException:
        if log is not None:
            log.close(ok=False)  # no partial recording under the final name
        raise
    if log is not None:
        log.bounds("world/map/bounds", np.asarray(gm.spec.origin_m) - gm.spec.resolution_m / 2,
                   gm.spec.bounds_max_m + gm.spec.resolution_m / 2)
        log.close()
    bounds_from = "config" if cfg.bounds_min_m is not None else "camera poses"
    if cfg.bounds_min_m is None:  # config.yaml records the derived grid, so it reproduces this map
        cfg = replace(cfg, bounds_min_m=tuple(float(v) for v in gm.spec.origin_m),
                      bounds_max_m=tuple(float(v) for v in gm.spec.bounds_max_m))
    with staged_output(out, overwrite=overwrite, inputs=inputs) as tmp:
        gm.save(tmp / "map.npz")
        n_ply = write_map_voxel_ply(gm, tmp / "map.ply", cfg.ply_labels)
        n_pts = write_map_points_ply(gm, tmp / "map_points.ply", cfg.ply_labels)
        bt = write_bt(gm, tmp / "map.bt")
        write_config(cfg, tmp / "config.yaml")
        summary = {"dataset": str(dataset), "depth": depth, "stereo": str(stereo_dir) if stereo_dir else None,
                   **map_summary(gm, cfg, bounds_from), "ply_voxels": n_ply, "ply_points": n_pts, "octomap": bt,
                   "timing": timing, "rerun": str(rerun_path) if rerun_path is not None else None,
                   "max_rss_mib": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}
        if cfg.render:
            from .render import render_map_subprocess

            r = render_map_subprocess(tmp / "map.npz", tmp, timeout_s=cfg.render_timeout_s)
            if isinstance(r.get("files"), list):  # name the files where they will be, not the temporary folder
                r["files"] = [str(out / Path(f).name) for f in r["files"]]
            summary["render"] = r
        atomic_write_json(tmp / "summary.json", summary)
    return summary


def rerender(map_path: str | Path, out: str | Path | None = None, timeout_s: float = 300.0,
             p_thd: float | None = None) -> dict:
    """``voxwalk map --render map.npz``: render an existing map again."""
    from .render import render_map_subprocess

    map_path = Path(map_path)
    GridMap.load(map_path)  # one-line error for a bad file before starting the renderer
    res = render_map_subprocess(map_path, Path(out) if out else map_path.parent, timeout_s=timeout_s, p_thd=p_thd)
    if not res.get("ok"):
        raise VoxwalkError(f"{map_path}: rendering failed: {res.get('error')}")
    return res


__all__ = ["build_map", "accumulate_dataset", "rerender", "map_summary", "frame_indices", "DepthReader", "to_dict"]
