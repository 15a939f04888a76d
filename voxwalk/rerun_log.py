"""Rerun recordings (``.rrd``) of voxwalk runs, on one ``frame`` timeline (rerun-sdk).

Entity paths (world frame: x forward, y left, z up, metres; ``voxwalk map --rerun FILE.rrd``)::

    world                          view coordinates RIGHT_HAND_Z_UP (static)
    world/camera/<cam>             Transform3D world_from_cam + Pinhole (K, size; OpenCV axes: RDF)
    world/camera/<cam>/image       the camera image (grey uint8)
    world/camera/<cam>/depth       DepthImage [m] (0 = no range)
    world/camera/<cam>/disparity   disparity [px] (float32, 0 = none), when the input has it
    world/map/occupied             Boxes3D: the occupied voxels (p >= p_thd) after each view's update
    world/map/bounds               Boxes3D: the grid's extent (static)

Open with ``rerun FILE.rrd`` (the viewer comes with ``pip install rerun-sdk``). Read back with
``rerun.chunk.RrdReader(FILE).stream().to_chunks()`` (rerun's own reader; see
``tests/mapping/test_rerun.py``).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .errors import VoxwalkError
from .formats.atomic import atomic_path

OCCUPIED_RGB = (220, 30, 30)  # the paper's colour for occupied voxels (voxwalk.mapping.export)


def _rr():
    try:
        import rerun as rr
    except ImportError:  # pragma: no cover - a dependency of voxwalk
        raise VoxwalkError("--rerun needs the rerun-sdk package (pip install rerun-sdk)") from None
    return rr


class RerunLog:
    """A recording written to ``path`` (atomically: under a temporary name until :meth:`close`)."""

    def __init__(self, path: str | Path, application_id: str = "voxwalk"):
        rr = self._rr = _rr()
        self.path = Path(path)
        if self.path.suffix != ".rrd":
            raise VoxwalkError(f"--rerun {self.path}: expected a file name ending in .rrd")
        self._atomic = atomic_path(self.path)
        self._tmp = self._atomic.__enter__()
        self.rec = rr.RecordingStream(application_id)
        self.rec.save(str(self._tmp))
        self.rec.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)

    def set_frame(self, index: int) -> None:
        self.rec.set_time("frame", sequence=int(index))

    def camera(self, name: str, world_from_cam: np.ndarray, K: np.ndarray, size_wh: tuple[int, int],
               image: np.ndarray | None = None, depth_m: np.ndarray | None = None,
               disparity_px: np.ndarray | None = None) -> None:
        rr = self._rr
        T = np.asarray(world_from_cam, np.float64)
        base = f"world/camera/{name}"
        self.rec.log(base, rr.Transform3D(translation=T[:3, 3], mat3x3=T[:3, :3]))
        self.rec.log(base, rr.Pinhole(image_from_camera=np.asarray(K, np.float64), resolution=list(size_wh),
                                      camera_xyz=rr.ViewCoordinates.RDF))
        if image is not None:
            self.rec.log(f"{base}/image", rr.Image(np.asarray(image)))
        if depth_m is not None:
            d = np.where(np.isfinite(depth_m), depth_m, 0.0).astype(np.float32)
            self.rec.log(f"{base}/depth", rr.DepthImage(d, meter=1.0))
        if disparity_px is not None:
            d = np.where(np.isfinite(disparity_px), disparity_px, 0.0).astype(np.float32)
            self.rec.log(f"{base}/disparity", rr.Image(d))

    def voxels(self, entity: str, centres_m: np.ndarray, size_m: float, rgb=OCCUPIED_RGB) -> None:
        rr = self._rr
        c = np.asarray(centres_m, np.float32).reshape(-1, 3)
        self.rec.log(entity, rr.Boxes3D(centers=c, half_sizes=np.full((len(c), 3), size_m / 2, np.float32),
                                        colors=np.tile(np.asarray(rgb, np.uint8), (len(c), 1)),
                                        fill_mode=rr.components.FillMode.Solid))

    def bounds(self, entity: str, lo_m, hi_m) -> None:
        rr = self._rr
        lo, hi = np.asarray(lo_m, np.float32), np.asarray(hi_m, np.float32)
        self.rec.log(entity, rr.Boxes3D(centers=[(lo + hi) / 2], half_sizes=[(hi - lo) / 2]), static=True)

    def close(self, ok: bool = True) -> Path:
        """Flush and move the file under its name (``ok``), or drop it (an error happened)."""
        self.rec.flush()
        self.rec.disconnect()
        if ok:
            self._atomic.__exit__(None, None, None)
        else:
            self._atomic.__exit__(VoxwalkError, VoxwalkError("aborted"), None)
        return self.path


def log_gridmap(log: RerunLog, gm, entity: str = "world/map/occupied") -> int:
    """The occupied voxels of a :class:`voxwalk.mapping.grid.GridMap` as boxes; returns their number."""
    idx = np.argwhere(gm.occupied())
    log.voxels(entity, np.asarray(gm.spec.origin_m) + gm.spec.resolution_m * idx, gm.spec.resolution_m)
    return len(idx)


__all__ = ["RerunLog", "log_gridmap"]
