"""Library entry points of the stereo stage: :func:`match` on arrays, :func:`run_stereo` on folders.

``match(left, right, cfg, top_u8=None, focal_px=..., baseline_m=...)`` returns a
:class:`StereoResult`; a :class:`StereoMatcher` keeps its Taichi fields for one image size and
reuses them across frames (the online loop holds one); both live in :mod:`voxwalk.stereo.matcher`.
``run_stereo`` processes a voxwalk dataset (:mod:`voxwalk.stereo.datasets`), a Middlebury 2014 or
ETH3D two-view scene or a folder of them, or a KITTI 2012/2015 folder
(:mod:`voxwalk.stereo.benchmarks`), and writes the files described in docs/stereo.md and
datasets/README.md (folder bookkeeping: :mod:`voxwalk.stereo.outputs`); :func:`evaluate` and
:func:`metrics_table` (:mod:`voxwalk.stereo.evaluate`) score written results.
"""

from __future__ import annotations

from pathlib import Path

from ..errors import VoxwalkError
from ..formats import kitti
from ..formats import middlebury as mb
from ..formats.dataset import is_dataset
from .batch import batch_runner
from .benchmarks import KITTI_NUM_DISPARITIES, run_kitti, run_middlebury
from .config import StereoConfig
from .datasets import rig_geometry, run_dataset
from .evaluate import TABLE_COLUMNS, evaluate, metrics_table
from .matcher import StereoMatcher, StereoResult, match, removed_counts
from .outputs import OUTPUT_FORMAT, OUTPUT_VERSION, colorize, write_cloud

__all__ = ["KITTI_NUM_DISPARITIES", "OUTPUT_FORMAT", "OUTPUT_VERSION", "TABLE_COLUMNS", "StereoMatcher", "StereoResult",
           "colorize", "evaluate", "match", "metrics_table", "removed_counts", "rig_geometry", "run_stereo",
           "write_cloud"]  # re-exported from the modules that hold them: one import for the stage


def run_stereo(input_path: str | Path, out_dir: str | Path, cfg: StereoConfig | None = None, *,
               overwrite: bool = False, gt: bool = False, calibration: str | Path | None = None,
               progress: bool = True, ray: bool = False, address: str | None = None) -> dict:
    """Match a dataset, a Middlebury / ETH3D scene or a folder of them, or a KITTI folder; returns the summary.

    ``ray``: match the frames on a Ray cluster (``address`` HOST:PORT, default a local Ray); the
    files are the same as without it (:mod:`voxwalk.stereo.batch`)."""
    with batch_runner(ray, address):
        return _run_stereo(input_path, out_dir, cfg, overwrite, gt, calibration, progress)


def _run_stereo(input_path, out_dir, cfg, overwrite, gt, calibration, progress) -> dict:
    cfg = cfg or StereoConfig()
    src = Path(input_path)
    out = Path(out_dir)
    if not src.exists():
        raise VoxwalkError(f"{src}: no such dataset or Middlebury scene")
    if is_dataset(src):
        return run_dataset(src, out, cfg, overwrite, gt, calibration, progress)
    if kitti.is_kitti(src):
        return run_kitti(kitti.read_layout(src), out, cfg, overwrite, gt, progress, src)
    if mb.is_scene(src):
        return run_middlebury([src], out, cfg, overwrite, gt, progress, src)
    if src.is_dir():
        scenes = sorted(p for p in src.iterdir() if mb.is_scene(p))
        if scenes:
            return run_middlebury(scenes, out, cfg, overwrite, gt, progress, src)
    raise VoxwalkError(f"{src}: expected a voxwalk dataset (dataset.json), a Middlebury or ETH3D scene "
                       f"(im0.png, im1.png, calib.txt), a folder of them, or a KITTI folder "
                       f"(training/image_2 and image_3)")
