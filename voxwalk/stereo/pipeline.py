"""Library entry points of the stereo stage: :func:`match` on arrays, :func:`run_stereo` on folders.

``match(left, right, cfg, top_u8=None, focal_px=..., baseline_m=...)`` returns a
:class:`StereoResult`; a :class:`StereoMatcher` keeps its Taichi fields for one image size and
reuses them across frames (the online loop holds one); both live in :mod:`voxwalk.stereo.matcher`.
``run_stereo`` processes a voxwalk dataset, a Middlebury 2014 scene or a folder of scenes and
writes the files described in docs/stereo.md.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ..config import to_dict, write_config
from ..errors import VoxwalkError
from ..formats import middlebury as mb
from ..formats.atomic import atomic_path, atomic_write_image, atomic_write_json, atomic_write_text
from ..formats.dataset import Dataset, frame_name, is_dataset
from ..formats.pfm import read_pfm, write_pfm
from .config import StereoConfig
from .matcher import StereoMatcher, StereoResult, match, removed_counts
from .metrics import depth_to_disparity, disparity_metrics

__all__ = ["StereoMatcher", "StereoResult", "colorize", "evaluate", "match", "removed_counts", "rig_geometry",
           "run_stereo", "write_cloud"]  # the matcher's names re-exported: one import for the stage

OUTPUT_FORMAT = "voxwalk-stereo"
OUTPUT_VERSION = 1


# ---------------------------------------------------------------------------------------------
# Folders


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


def colorize(disp: np.ndarray, dmin: float, dmax: float) -> np.ndarray:
    """RGB uint8 colour map of a disparity image (near = red, far = blue, invalid = black)."""
    import cv2

    ok = np.isfinite(disp)
    t = np.zeros(disp.shape, dtype=np.float32)
    t[ok] = (disp[ok] - dmin) / max(dmax - dmin, 1e-6)
    u8 = (np.clip(t, 0, 1) * 255).astype(np.uint8)
    rgb = cv2.applyColorMap(u8, cv2.COLORMAP_JET)[:, :, ::-1].copy()
    rgb[~ok] = 0
    return rgb


def write_cloud(path: Path, depth_m: np.ndarray, K: np.ndarray, image: np.ndarray | None = None) -> Path:
    """PLY point cloud (left camera frame, OpenCV axes, metres) through Open3D."""
    import open3d as o3d

    H, W = depth_m.shape
    v, u = np.nonzero(np.isfinite(depth_m))
    z = depth_m[v, u].astype(np.float64)
    pts = np.stack([(u - K[0, 2]) * z / K[0, 0], (v - K[1, 2]) * z / K[1, 1], z], axis=1)
    pc = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(pts))
    if image is not None:
        g = image[v, u].astype(np.float64) / 255.0
        pc.colors = o3d.utility.Vector3dVector(np.repeat(g[:, None], 3, axis=1))
    with atomic_path(path) as tmp:
        if not o3d.io.write_point_cloud(str(tmp), pc, write_ascii=False):
            raise VoxwalkError(f"{path}: Open3D could not write the point cloud")
    return path


def _check_out(out: Path, cfg: StereoConfig, overwrite: bool) -> None:
    """Refuse to mix results of two configs in one output folder (unless --overwrite)."""
    import yaml

    old = out / "config.yaml"
    if old.is_file() and not overwrite:
        prev = yaml.safe_load(old.read_text()) or {}
        now = to_dict(cfg)
        keep = {k: v for k, v in now.items() if k not in ("bands",)}
        if {k: prev.get(k) for k in keep} != keep:
            raise VoxwalkError(f"{out}: holds results of another stereo config; pass --overwrite or another --out")


def _load_summary(out: Path) -> dict:
    p = out / "summary.json"
    if p.is_file():
        try:
            return {r["name"]: r for r in json.loads(p.read_text()).get("frames", [])}
        except (json.JSONDecodeError, KeyError, TypeError):
            return {}
    return {}


def _aggregate(records: list[dict]) -> dict:
    agg: dict = {"frames": len(records)}
    if not records:
        return agg
    agg["density_pct_mean"] = float(np.mean([r["density_pct"] for r in records]))
    times = [r["time_s"]["match_s"] for r in records if r.get("time_s", {}).get("match_s") is not None]
    if times:
        agg["match_s_mean"] = float(np.mean(times))
    removed = {}
    for r in records:
        for k, v in r.get("removed", {}).items():
            removed[k] = removed.get(k, 0) + v
    agg["removed_total"] = removed
    mets = [r["metrics"] for r in records if "metrics" in r]
    if mets:
        agg["metrics_mean"] = {k: float(np.nanmean([m[k] for m in mets])) for k in mets[0]
                               if isinstance(mets[0][k], float)}
    return agg


def run_stereo(input_path: str | Path, out_dir: str | Path, cfg: StereoConfig | None = None, *,
               overwrite: bool = False, gt: bool = False, calibration: str | Path | None = None,
               progress: bool = True) -> dict:
    """Match a dataset, a Middlebury scene or a folder of scenes; returns the summary dict."""
    cfg = cfg or StereoConfig()
    src = Path(input_path)
    out = Path(out_dir)
    if not src.exists():
        raise VoxwalkError(f"{src}: no such dataset or Middlebury scene")
    if is_dataset(src):
        return _run_dataset(src, out, cfg, overwrite, gt, calibration, progress)
    if mb.is_scene(src):
        return _run_middlebury([src], out, cfg, overwrite, gt, progress)
    if src.is_dir():
        scenes = sorted(p for p in src.iterdir() if mb.is_scene(p))
        if scenes:
            return _run_middlebury(scenes, out, cfg, overwrite, gt, progress)
    raise VoxwalkError(f"{src}: expected a voxwalk dataset (dataset.json), a Middlebury scene "
                       f"(im0.png, im1.png, calib.txt) or a folder of Middlebury scenes")


def _progress(it, total, desc, enabled):
    if not enabled:
        return it
    from tqdm import tqdm

    return tqdm(it, total=total, desc=desc, unit="frame")


def _run_dataset(src, out, cfg, overwrite, gt, calibration, progress) -> dict:
    ds = Dataset(src)
    rig = rig_geometry(ds)
    rectifier = None
    focal, baseline, top_off, K = rig["focal_px"], rig["baseline_m"], rig["top_offset_m"], rig["K"]
    if calibration is not None:
        from .calibrate import Rectifier, read_calibration

        cal = read_calibration(calibration)
        rectifier = Rectifier(cal)
        focal, baseline, K = rectifier.focal_px, rectifier.baseline_m, rectifier.K
    if cfg.trinocular and (top_off is None or rectifier is not None):
        raise VoxwalkError(f"{src}: trinocular matching needs a top camera above the left one in rig.json "
                           f"(and no --calibration)")
    matcher = StereoMatcher(cfg, focal, baseline, top_off)
    _check_out(out, cfg, overwrite)
    out.mkdir(parents=True, exist_ok=True)
    for sub in ("disparity", "depth", "mask", "color") + (("cloud",) if cfg.write_cloud else ()):
        (out / sub).mkdir(exist_ok=True)
    write_config(cfg, out / "config.yaml")
    meta = {"format": OUTPUT_FORMAT, "version": OUTPUT_VERSION, "dataset": str(src), "matcher": cfg.matcher,
            "num_frames": len(ds), "min_disparity_px": matcher.dmin, "num_disparities": matcher.nd,
            "focal_px": focal, "baseline_m": baseline, "top_offset_m": top_off, "trinocular": cfg.trinocular,
            "rectified_with": str(calibration) if calibration else None,
            "disparity": "float32 PFM [px] of the left camera, inf = invalid",
            "depth": "float32 PFM z-depth [m] in the left camera (dataset's left K), inf = invalid",
            "mask": "PNG 255 = valid disparity", "color": "PNG colour-mapped disparity (near red, far blue)"}
    atomic_write_json(out / "stereo.json", meta)
    old = {} if overwrite else _load_summary(out)
    records = []
    for i in _progress(range(len(ds)), len(ds), "stereo", progress):
        name = frame_name(ds.frames[i]["index"])
        files = [out / "disparity" / f"{name}.pfm", out / "depth" / f"{name}.pfm", out / "mask" / f"{name}.png",
                 out / "color" / f"{name}.png"] + ([out / "cloud" / f"{name}.ply"] if cfg.write_cloud else [])
        if not overwrite and all(f.is_file() for f in files) and name in old and (not gt or "metrics" in old[name]):
            records.append(old[name])
            continue
        left, right = ds.image(i, "left"), ds.image(i, "right")
        top = ds.image(i, "top") if cfg.trinocular else None
        if left.shape != right.shape:
            raise VoxwalkError(f"{ds.image_path(i, 'right')}: expected the left image's size "
                               f"{left.shape[1]}x{left.shape[0]}, got {right.shape[1]}x{right.shape[0]}")
        if rectifier is not None:
            left, right = rectifier.rectify(left, right)
        res = matcher.match(left, right, top)
        depth = res.depth_m(focal, baseline)
        if cfg.max_range_m is not None:
            depth[depth > cfg.max_range_m] = np.inf
        write_pfm(files[0], res.disparity_px)
        write_pfm(files[1], depth)
        atomic_write_image(files[2], res.valid.astype(np.uint8) * 255)
        atomic_write_image(files[3], colorize(res.disparity_px, matcher.dmin, matcher.dmin + matcher.nd - 1))
        if cfg.write_cloud:
            write_cloud(files[4], depth, K, left)
        rec = {"name": name, "index": int(ds.frames[i]["index"]), "valid_pixels": int(res.valid.sum()),
               "density_pct": res.density_pct, "removed": res.removed, "time_s": res.timing_s}
        if gt:
            if rectifier is not None:
                raise VoxwalkError("--gt with --calibration: the dataset's depth is in the unrectified camera")
            gt_disp = depth_to_disparity(ds.depth(i), focal, baseline)
            rec["metrics"] = disparity_metrics(res.disparity_px, gt_disp, str(files[0]))
        records.append(rec)
        old[name] = rec
        atomic_write_json(out / "summary.json", {"format": "voxwalk-stereo-summary", "matcher": cfg.matcher,
                                                  "frames": sorted(old.values(), key=lambda r: r["name"])})
    summary = {"format": "voxwalk-stereo-summary", "matcher": cfg.matcher, "input": str(src),
               "min_disparity_px": matcher.dmin, "num_disparities": matcher.nd,
               "aggregate": _aggregate(records), "frames": records}
    atomic_write_json(out / "summary.json", summary)
    return summary


def _run_middlebury(scenes, out, cfg, overwrite, gt, progress) -> dict:
    _check_out(out, cfg, overwrite)
    out.mkdir(parents=True, exist_ok=True)
    write_config(cfg, out / "config.yaml")
    old = {} if overwrite else _load_summary(out)
    records = []
    for scene in _progress(scenes, len(scenes), "stereo", progress):
        name = scene.name
        dst = out / name
        files = [dst / "disp0.pfm", dst / "mask.png", dst / "color.png", dst / "time.txt"]
        if not overwrite and all(f.is_file() for f in files) and name in old and (not gt or "metrics" in old[name]):
            records.append(old[name])
            continue
        im0, im1, calib = mb.read_scene(scene)
        c = cfg
        if cfg.min_disparity_px is None or cfg.num_disparities is None:
            from ..config import replace

            c = replace(cfg, min_disparity_px=0 if cfg.min_disparity_px is None else cfg.min_disparity_px,
                        num_disparities=calib.ndisp if cfg.num_disparities is None else cfg.num_disparities)
        res = StereoMatcher(c).match(im0, im1)
        dst.mkdir(parents=True, exist_ok=True)
        write_pfm(files[0], res.disparity_px)
        atomic_write_image(files[1], res.valid.astype(np.uint8) * 255)
        atomic_write_image(files[2], colorize(res.disparity_px, res.min_disparity_px,
                                              res.min_disparity_px + res.num_disparities - 1))
        atomic_write_text(files[3], f"{res.timing_s['match_s']:.4f}\n")
        rec = {"name": name, "valid_pixels": int(res.valid.sum()), "density_pct": res.density_pct,
               "removed": res.removed, "time_s": res.timing_s, "min_disparity_px": res.min_disparity_px,
               "num_disparities": res.num_disparities}
        if gt:
            g = mb.read_gt(scene)
            if g is None:
                raise VoxwalkError(f"{scene}: --gt given but there is no disp0GT.pfm")
            rec["metrics"] = disparity_metrics(res.disparity_px, g, str(files[0]))
        records.append(rec)
        old[name] = rec
        atomic_write_json(out / "summary.json", {"format": "voxwalk-stereo-summary", "matcher": cfg.matcher,
                                                  "frames": sorted(old.values(), key=lambda r: r["name"])})
    summary = {"format": "voxwalk-stereo-summary", "matcher": cfg.matcher, "input": [str(s) for s in scenes],
               "aggregate": _aggregate(records), "frames": records}
    atomic_write_json(out / "summary.json", summary)
    return summary


# ---------------------------------------------------------------------------------------------
# Evaluation of written results


def evaluate(pred: str | Path, gt: str | Path) -> dict:
    """Metrics of a stereo output folder (or a disparity PFM) against a dataset, scene(s) or PFM."""
    pred, gt = Path(pred), Path(gt)
    if pred.is_file():
        if not gt.is_file():
            raise VoxwalkError(f"{gt}: expected a ground-truth disparity PFM to go with {pred}")
        return {"frames": [{"name": pred.stem, **disparity_metrics(read_pfm(pred), read_pfm(gt), str(pred))}]}
    if not pred.is_dir():
        raise VoxwalkError(f"{pred}: no such stereo output")
    frames = []
    if is_dataset(gt):
        ds = Dataset(gt)
        meta_p = pred / "stereo.json"
        rig = rig_geometry(ds)
        for i in range(len(ds)):
            name = frame_name(ds.frames[i]["index"])
            p = pred / "disparity" / f"{name}.pfm"
            if not p.is_file():
                raise VoxwalkError(f"{p}: missing (expected one disparity per dataset frame; see {meta_p})")
            g = depth_to_disparity(ds.depth(i), rig["focal_px"], rig["baseline_m"])
            frames.append({"name": name, **disparity_metrics(read_pfm(p), g, str(p))})
    else:
        scenes = [gt] if mb.is_scene(gt) else sorted(p for p in gt.iterdir() if mb.is_scene(p)) if gt.is_dir() else []
        if not scenes:
            raise VoxwalkError(f"{gt}: expected a voxwalk dataset, a Middlebury scene or a folder of scenes")
        for s in scenes:
            g = mb.read_gt(s)
            if g is None:
                raise VoxwalkError(f"{s}: no disp0GT.pfm")
            p = pred / "disp0.pfm" if (pred / "disp0.pfm").is_file() and len(scenes) == 1 else pred / s.name / "disp0.pfm"
            if not p.is_file():
                raise VoxwalkError(f"{p}: missing")
            frames.append({"name": s.name, **disparity_metrics(read_pfm(p), g, str(p))})
    return {"frames": frames, "aggregate": _aggregate([{**f, "metrics": f} for f in frames])["metrics_mean"]}
