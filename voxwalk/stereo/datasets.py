"""``run_stereo`` on a voxwalk dataset (:mod:`voxwalk.formats.dataset`): the rig's geometry,
optional rectification with a calibration, every frame's disparity, depth, mask, colour map and
point cloud (docs/stereo.md, datasets/README.md)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..config import write_config
from ..errors import VoxwalkError
from ..formats.atomic import atomic_write_image, atomic_write_json
from ..formats.dataset import Dataset, frame_name
from ..formats.pfm import write_pfm
from .batch import matched
from .matcher import StereoMatcher
from .metrics import depth_to_disparity, disparity_metrics
from .outputs import (OUTPUT_FORMAT, OUTPUT_VERSION, aggregate, colorize, config_text, files_sha256, load_summary,
                      prepare_out, progress_bar, record_frame, reusable, run_locked, write_cloud)


def rig_geometry(ds: Dataset) -> dict:
    """focal [px], baseline [m] and top offset [m] of a dataset's rig (left camera frame)."""
    from ..geometry import invert

    K = ds.K("left")
    left_from_right = invert(ds.rig_from_cam("left")) @ ds.rig_from_cam("right")
    t = left_from_right[:3, 3]
    baseline = float(t[0])
    if baseline <= 0 or abs(t[1]) > 1e-6 + 1e-3 * baseline or abs(t[2]) > 1e-6 + 1e-3 * baseline:
        raise VoxwalkError(f"{ds.root / 'rig.json'}: expected the right camera along the left camera's +x "
                           f"(rectified rig), got offset {t.tolist()}")
    top = None
    if "top" in ds.cameras and "top" in ds.rig.get("cameras", {}):
        tt = (invert(ds.rig_from_cam("left")) @ ds.rig_from_cam("top"))[:3, 3]
        if tt[1] < 0 and abs(tt[0]) < 1e-3 and abs(tt[2]) < 1e-3:
            top = float(-tt[1])
    return {"focal_px": float(K[0, 0]), "baseline_m": baseline, "top_offset_m": top, "K": K}


def run_dataset(src, out, cfg, overwrite, gt, calibration, progress) -> dict:
    """A dataset's frames -> OUT/{disparity,depth}/N.pfm, {mask,color}/N.png (cloud/N.ply), N = the
    frame's name; the rig and every image checked before anything is written."""
    ds = Dataset(src)
    rig = rig_geometry(ds)
    rectifier = None
    focal, baseline, top_off, K = rig["focal_px"], rig["baseline_m"], rig["top_offset_m"], rig["K"]
    if calibration is not None:
        from .calibrate import Rectifier, read_calibration

        cal = read_calibration(calibration)
        rectifier = Rectifier(cal)
        focal, baseline, K = rectifier.focal_px, rectifier.baseline_m, rectifier.K
        if gt:
            raise VoxwalkError("--gt with --calibration: the dataset's depth is in the unrectified camera")
        if rectifier.size != ds.image_size("left"):
            raise VoxwalkError(f"{calibration}: image_size_px {rectifier.size[0]}x{rectifier.size[1]}: expected the "
                               f"dataset's {ds.image_size('left')[0]}x{ds.image_size('left')[1]} px")
    if cfg.trinocular and (top_off is None or rectifier is not None):
        raise VoxwalkError(f"{src}: trinocular matching needs a top camera above the left one in rig.json "
                           f"(and no --calibration)")
    cams = ("left", "right", "top") if cfg.trinocular else ("left", "right")
    for cam in cams[1:]:
        if ds.image_size(cam) != ds.image_size("left"):
            raise VoxwalkError(f"{ds.root / 'rig.json'}: cameras.{cam}: expected the left camera's size "
                               f"{ds.image_size('left')[0]}x{ds.image_size('left')[1]} px (a rectified rig)")
    matcher = StereoMatcher(cfg, focal, baseline, top_off)
    W, H = ds.image_size("left")
    matcher.check_shape((H, W), f"{ds.root / 'rig.json'}: disparity range")
    ds.check_files(cams, depth=gt)  # every image's size against the rig, before anything is written
    meta_files = [ds.root / f for f in ("dataset.json", "rig.json", "frames.json")]
    fingerprint = files_sha256(meta_files + ([Path(calibration)] if calibration else []), config_text(cfg))
    prepare_out(out, [src, calibration], cfg, overwrite, fingerprint)
    return run_locked(out, lambda state: _dataset_frames(ds, src, out, cfg, overwrite, gt, calibration, progress,
                                                         matcher, rectifier, focal, baseline, top_off, K, cams,
                                                         fingerprint, state))


def _dataset_frames(ds, src, out, cfg, overwrite, gt, calibration, progress, matcher, rectifier, focal, baseline,
                    top_off, K, cams, fingerprint, state):
    """The resumable part: each frame's files written atomically, its inputs' fingerprint recorded
    in summary.json; a frame is reused only when its files are complete and its inputs unchanged."""
    out.mkdir(parents=True, exist_ok=True)
    for sub in ("disparity", "depth", "mask", "color") + (("cloud",) if cfg.write_cloud else ()):
        (out / sub).mkdir(exist_ok=True)
    write_config(cfg, out / "config.yaml")
    meta = {"format": OUTPUT_FORMAT, "version": OUTPUT_VERSION, "dataset": str(src), "matcher": cfg.matcher,
            "num_frames": len(ds), "min_disparity_px": matcher.dmin, "num_disparities": matcher.nd,
            "focal_px": focal, "baseline_m": baseline, "top_offset_m": top_off, "trinocular": cfg.trinocular,
            "rectified_with": str(calibration) if calibration else None,
            "fingerprint": fingerprint,
            "disparity": "float32 PFM [px] of the left camera, inf = invalid",
            "depth": "float32 PFM z-depth [m] in the left camera (dataset's left K), inf = invalid",
            "mask": "PNG 255 = valid disparity", "color": "PNG colour-mapped disparity (near red, far blue)"}
    atomic_write_json(out / "stereo.json", meta)
    old = {} if overwrite else load_summary(out)
    records = []

    def head(i):  # the frame's files, its inputs' fingerprint, the record a re-run keeps (or None)
        name = frame_name(ds.frames[i]["index"])
        files = [out / "disparity" / f"{name}.pfm", out / "depth" / f"{name}.pfm", out / "mask" / f"{name}.png",
                 out / "color" / f"{name}.png"] + ([out / "cloud" / f"{name}.ply"] if cfg.write_cloud else [])
        inputs = [ds.image_path(i, c) for c in cams] + ([ds.depth_path(i)] if gt else [])
        in_sha = files_sha256(inputs)
        prev = old.get(name)
        return name, files, in_sha, prev if reusable(prev, in_sha, files, overwrite, gt) else None

    def load(i):
        left, right = ds.image(i, "left"), ds.image(i, "right")
        top = ds.image(i, "top") if cfg.trinocular else None
        if rectifier is not None:
            left, right = rectifier.rectify(left, right)
        return matcher, (left, right, top), left

    for i, (name, files, in_sha, prev), left, res in progress_bar(matched(range(len(ds)), head, load), len(ds),
                                                                    "stereo", progress):
        if prev is not None:
            records.append(prev)
            continue
        depth = res.depth_m(focal, baseline)
        if cfg.max_range_m is not None:
            depth[depth > cfg.max_range_m] = np.inf
        rec = {"name": name, "index": int(ds.frames[i]["index"]), "valid_pixels": int(res.valid.sum()),
               "density_pct": res.density_pct, "removed": res.removed, "time_s": res.timing_s,
               "input_sha256": in_sha}
        if gt:
            gt_disp = depth_to_disparity(ds.depth(i), focal, baseline)
            rec["metrics"] = disparity_metrics(res.disparity_px, gt_disp, str(files[0]))
        write_pfm(files[0], res.disparity_px)
        write_pfm(files[1], depth)
        atomic_write_image(files[2], res.valid.astype(np.uint8) * 255)
        atomic_write_image(files[3], colorize(res.disparity_px, matcher.dmin, matcher.dmin + matcher.nd - 1))
        if cfg.write_cloud:
            write_cloud(files[4], depth, K, left)
        records.append(rec)
        record_frame(out, cfg, old, rec, state)
    summary = {"format": "voxwalk-stereo-summary", "matcher": cfg.matcher, "input": str(src),
               "min_disparity_px": matcher.dmin, "num_disparities": matcher.nd,
               "aggregate": aggregate(records), "frames": records}
    atomic_write_json(out / "summary.json", summary)
    return summary
