"""``run_stereo`` on the benchmarks' folders: Middlebury 2014 and ETH3D two-view scenes (or a
folder of them) and KITTI 2012/2015, written in each benchmark's own layout beside voxwalk's
(docs/stereo.md)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..config import write_config
from ..errors import VoxwalkError
from ..formats import eth3d
from ..formats import kitti
from ..formats import middlebury as mb
from ..formats.atomic import atomic_write_image, atomic_write_json, atomic_write_text
from ..formats.pfm import write_pfm
from .batch import matched
from .config import StereoConfig
from .matcher import StereoMatcher
from .metrics import disparity_metrics, eth3d_metrics, kitti_metrics, pooled_kitti
from .outputs import (OUTPUT_FORMAT, OUTPUT_VERSION, aggregate, colorize, config_text, files_sha256, load_summary,
                      prepare_out, progress_bar, record_frame, reusable, run_locked)


def run_middlebury(scenes, out, cfg, overwrite, gt, progress, src=None) -> dict:
    """Middlebury / ETH3D scenes -> OUT/SCENE/{disp0.pfm, mask.png, color.png, time.txt} (and
    ETH3D's submission files)."""
    for sc in scenes:  # every calib.txt (and the ground truth asked for) checked before anything is written
        mb.read_calib(sc / "calib.txt")
        if gt and not (sc / "disp0GT.pfm").is_file():
            raise VoxwalkError(f"{sc}: --gt given but there is no disp0GT.pfm")
        if gt and (sc / eth3d.MASK).is_file():  # ETH3D's non-occlusion mask: the left image's size
            from ..formats.dataset import png_size

            size, msize = png_size(sc / "im0.png"), png_size(sc / eth3d.MASK)
            if msize != size:
                raise VoxwalkError(f"{sc / eth3d.MASK}: expected the size of im0.png {size[0]}x{size[1]}, "
                                   f"got {msize[0]}x{msize[1]}")
    fingerprint = files_sha256([], config_text(cfg))
    prepare_out(out, [src, *scenes], cfg, overwrite, fingerprint)
    return run_locked(out, lambda state: _middlebury_frames(scenes, out, cfg, overwrite, gt, progress, fingerprint,
                                                            state))


def _middlebury_frames(scenes, out, cfg, overwrite, gt, progress, fingerprint, state) -> dict:
    out.mkdir(parents=True, exist_ok=True)
    write_config(cfg, out / "config.yaml")
    atomic_write_json(out / "stereo.json", {"format": OUTPUT_FORMAT, "version": OUTPUT_VERSION, "input": "middlebury",
                                            "scenes": [str(s) for s in scenes], "matcher": cfg.matcher,
                                            "fingerprint": fingerprint})
    old = {} if overwrite else load_summary(out)
    records = []

    def head(scene):  # the scene's files, its inputs' fingerprint, the record a re-run keeps (or None)
        name = scene.name
        dst = out / name
        is_eth3d = eth3d.is_scene(scene)
        files = [dst / "disp0.pfm", dst / "mask.png", dst / "color.png", dst / "time.txt"]
        if is_eth3d:
            files += [out / eth3d.SUBMISSION_DIR / f"{name}.pfm", out / eth3d.SUBMISSION_DIR / f"{name}.txt"]
        in_sha = files_sha256([scene / "im0.png", scene / "im1.png", scene / "calib.txt"])
        prev = old.get(name)
        return name, is_eth3d, files, in_sha, prev if reusable(prev, in_sha, files, overwrite, gt) else None

    def load(scene):
        im0, im1, calib = mb.read_scene(scene)
        c = cfg
        if cfg.min_disparity_px is None or cfg.num_disparities is None:
            from ..config import replace

            c = replace(cfg, min_disparity_px=0 if cfg.min_disparity_px is None else cfg.min_disparity_px,
                        num_disparities=calib.ndisp if cfg.num_disparities is None else cfg.num_disparities)
        return StereoMatcher(c), (im0, im1), None

    for scene, (name, is_eth3d, files, in_sha, prev), _, res in progress_bar(matched(scenes, head, load),
                                                                             len(scenes), "stereo", progress):
        if prev is not None:
            records.append(prev)
            continue
        dst = out / name
        dst.mkdir(parents=True, exist_ok=True)
        write_pfm(files[0], res.disparity_px)
        atomic_write_image(files[1], res.valid.astype(np.uint8) * 255)
        atomic_write_image(files[2], colorize(res.disparity_px, res.min_disparity_px,
                                              res.min_disparity_px + res.num_disparities - 1))
        atomic_write_text(files[3], f"{res.timing_s['match_s']:.4f}\n")
        if is_eth3d:
            eth3d.write_submission(out, name, res.disparity_px, res.timing_s["match_s"])
        rec = {"name": name, "benchmark": "eth3d" if is_eth3d else "middlebury",
               "valid_pixels": int(res.valid.sum()), "density_pct": res.density_pct,
               "removed": res.removed, "time_s": res.timing_s, "min_disparity_px": res.min_disparity_px,
               "num_disparities": res.num_disparities, "input_sha256": in_sha}
        if gt:
            g = mb.read_gt(scene)
            if g is None:
                raise VoxwalkError(f"{scene}: --gt given but there is no disp0GT.pfm")
            rec["metrics"] = disparity_metrics(res.disparity_px, g, str(files[0]))
            if is_eth3d:
                rec["metrics"].update(eth3d_metrics(res.disparity_px, g, eth3d.read_nocc_mask(scene, g.shape),
                                                    str(files[0])))
        records.append(rec)
        record_frame(out, cfg, old, rec, state)
    summary = {"format": "voxwalk-stereo-summary", "matcher": cfg.matcher, "input": [str(s) for s in scenes],
               "aggregate": aggregate(records), "frames": records}
    atomic_write_json(out / "summary.json", summary)
    return summary


KITTI_NUM_DISPARITIES = 256  # KITTI's ground truth reaches ~230 px; the config's range overrides it


def run_kitti(layout: kitti.KittiLayout, out: Path, cfg: StereoConfig, overwrite, gt, progress, src=None) -> dict:
    """KITTI frames -> OUT/{disparity/N.pfm, disp_0/N.png (the benchmark's 16-bit submission format),
    depth/N.pfm (when calibrated), mask/N.png, color/N.png}, N = the input frame's name."""
    from ..config import replace
    from ..formats.dataset import png_size

    if cfg.trinocular:
        raise VoxwalkError(f"{layout.root}: KITTI has no top camera; drop --trinocular")
    c = cfg
    if cfg.min_disparity_px is None or cfg.num_disparities is None:
        c = replace(cfg, min_disparity_px=0 if cfg.min_disparity_px is None else cfg.min_disparity_px,
                    num_disparities=KITTI_NUM_DISPARITIES if cfg.num_disparities is None else cfg.num_disparities)
    matcher = StereoMatcher(c)
    # every frame's image sizes (PNG headers), calibration and ground truth checked before anything is written
    calibs = {}
    for fr in layout.frames:
        w, h = png_size(fr.left)
        if png_size(fr.right) != (w, h):
            wr, hr = png_size(fr.right)
            raise VoxwalkError(f"{fr.right}: expected the left image's size {w}x{h}, got {wr}x{hr}")
        matcher.check_shape((h, w), f"{fr.left}: disparity range")
        calibs[fr.name] = kitti.read_calib(fr.calib, layout.left_dir) if fr.calib is not None else None
        if gt:
            if fr.gt_all is None:
                raise VoxwalkError(f"{layout.root}: --gt given but there is no disp_occ_0/{fr.name}.png "
                                   f"(or disp_occ/{fr.name}.png)")
            for g in (fr.gt_all, fr.gt_noc):
                if g is not None and png_size(g) != (w, h):
                    raise VoxwalkError(f"{g}: expected the left image's size {w}x{h}, got "
                                       f"{png_size(g)[0]}x{png_size(g)[1]}")
    fingerprint = files_sha256([], config_text(cfg))
    prepare_out(out, [src, layout.root], cfg, overwrite, fingerprint)
    return run_locked(out, lambda state: _kitti_frames(layout, out, cfg, overwrite, gt, progress, matcher, calibs,
                                                       fingerprint, state))


def _kitti_frames(layout, out, cfg, overwrite, gt, progress, matcher, calibs, fingerprint, state) -> dict:
    out.mkdir(parents=True, exist_ok=True)
    write_config(cfg, out / "config.yaml")
    meta = {"format": OUTPUT_FORMAT, "version": OUTPUT_VERSION, "kitti": str(layout.root), "matcher": cfg.matcher,
            "left": layout.left_dir, "right": layout.right_dir, "num_frames": len(layout.frames),
            "min_disparity_px": matcher.dmin, "num_disparities": matcher.nd, "fingerprint": fingerprint,
            "disparity": "float32 PFM [px] of the left camera, inf = invalid",
            "disp_0": "KITTI 16-bit PNG, disparity = value / 256, 0 = invalid",
            "depth": "float32 PFM z-depth [m] (frames with a calibration file only), inf = invalid",
            "mask": "PNG 255 = valid disparity", "color": "PNG colour-mapped disparity (near red, far blue)"}
    atomic_write_json(out / "stereo.json", meta)
    old = {} if overwrite else load_summary(out)
    records = []

    def head(fr):  # the frame's files, its inputs' fingerprint, the record a re-run keeps (or None)
        name = fr.name
        fb = calibs[name]
        files = [out / "disparity" / f"{name}.pfm", out / "disp_0" / f"{name}.png", out / "mask" / f"{name}.png",
                 out / "color" / f"{name}.png"] + ([out / "depth" / f"{name}.pfm"] if fb else [])
        in_sha = files_sha256([fr.left, fr.right] + ([fr.calib] if fr.calib is not None else [])
                              + ([p for p in (fr.gt_all, fr.gt_noc) if p is not None] if gt else []))
        prev = old.get(name)
        return name, fb, files, in_sha, prev if reusable(prev, in_sha, files, overwrite, gt) else None

    def load(fr):
        left, right = mb.read_image(fr.left), mb.read_image(fr.right)
        if left.shape != right.shape:
            raise VoxwalkError(f"{fr.right}: expected the left image's size {left.shape[1]}x{left.shape[0]}, "
                               f"got {right.shape[1]}x{right.shape[0]}")
        gt_all = gt_noc = None
        if gt:  # read (and check) the ground truth before writing anything of this frame
            gt_all = kitti.read_disparity_png(fr.gt_all)
            gt_noc = kitti.read_disparity_png(fr.gt_noc) if fr.gt_noc is not None else None
        return matcher, (left, right), (gt_all, gt_noc)

    for fr, (name, fb, files, in_sha, prev), gts, res in progress_bar(matched(layout.frames, head, load),
                                                                      len(layout.frames), "stereo", progress):
        if prev is not None:
            records.append(prev)
            continue
        gt_all, gt_noc = gts
        rec = {"name": name, "benchmark": "kitti", "valid_pixels": int(res.valid.sum()),
               "density_pct": res.density_pct, "removed": res.removed, "time_s": res.timing_s,
               "focal_px": fb[0] if fb else None, "baseline_m": fb[1] if fb else None, "input_sha256": in_sha}
        if gt:
            rec["metrics"] = {**disparity_metrics(res.disparity_px, gt_all, str(files[0])),
                              **kitti_metrics(res.disparity_px, gt_all, gt_noc, str(files[0]))}
        write_pfm(files[0], res.disparity_px)
        atomic_write_image(files[1], kitti.disparity_png(res.disparity_px))
        atomic_write_image(files[2], res.valid.astype(np.uint8) * 255)
        atomic_write_image(files[3], colorize(res.disparity_px, matcher.dmin, matcher.dmin + matcher.nd - 1))
        if fb:
            depth = res.depth_m(*fb)
            if cfg.max_range_m is not None:
                depth[depth > cfg.max_range_m] = np.inf
            write_pfm(files[4], depth)
        records.append(rec)
        record_frame(out, cfg, old, rec, state)
    agg = aggregate(records)
    pooled = pooled_kitti([r["metrics"] for r in records if "metrics" in r])
    if pooled:
        agg["kitti_pooled"] = pooled
    summary = {"format": "voxwalk-stereo-summary", "matcher": cfg.matcher, "input": str(layout.root),
               "min_disparity_px": matcher.dmin, "num_disparities": matcher.nd, "aggregate": agg, "frames": records}
    atomic_write_json(out / "summary.json", summary)
    return summary
