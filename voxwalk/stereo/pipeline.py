"""Library entry points of the stereo stage: :func:`match` on arrays, :func:`run_stereo` on folders.

``match(left, right, cfg, top_u8=None, focal_px=..., baseline_m=...)`` returns a
:class:`StereoResult`; a :class:`StereoMatcher` keeps its Taichi fields for one image size and
reuses them across frames (the online loop holds one); both live in :mod:`voxwalk.stereo.matcher`.
``run_stereo`` processes a voxwalk dataset, a Middlebury 2014 or ETH3D two-view scene or a folder
of them, or a KITTI 2012/2015 folder, and writes the files described in docs/stereo.md and
datasets/README.md.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ..config import to_dict, write_config
from ..errors import VoxwalkError
from ..formats import eth3d
from ..formats import kitti
from ..formats import middlebury as mb
from ..formats.atomic import atomic_path, atomic_write_image, atomic_write_json, atomic_write_text
from ..formats.dataset import Dataset, frame_name, is_dataset
from ..formats.pfm import read_pfm, write_pfm
from .config import StereoConfig
from .batch import batch_runner, matched
from .matcher import StereoMatcher, StereoResult, match, removed_counts
from .metrics import depth_to_disparity, disparity_metrics, eth3d_metrics, kitti_metrics, pooled_kitti

__all__ = ["StereoMatcher", "StereoResult", "colorize", "evaluate", "match", "metrics_table", "removed_counts",
           "rig_geometry", "run_stereo", "write_cloud"]  # the matcher's names re-exported: one import for the stage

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


def _sha256(paths, extra: str = "") -> str:
    """Fingerprint of files' bytes (and a text); names in order so that swapped files differ."""
    import hashlib

    h = hashlib.sha256(extra.encode())
    for p in paths:
        p = Path(p)
        h.update(p.name.encode() + b"\0")
        try:
            h.update(p.read_bytes())
        except OSError as e:
            raise VoxwalkError(f"{p}: cannot read ({e.strerror})") from None
    return h.hexdigest()


def _config_text(cfg: StereoConfig) -> str:
    return json.dumps({k: v for k, v in to_dict(cfg).items() if k != "bands"}, sort_keys=True)


_PNG_END = b"\x00\x00\x00\x00IEND\xaeB`\x82"


def _complete(path: Path) -> bool:
    """A finished output file: PFM with all its pixels, PNG with its IEND chunk, other files non-empty."""
    try:
        if path.suffix == ".pfm":
            from ..formats.pfm import pfm_info

            return pfm_info(path)[3]
        with open(path, "rb") as f:
            size = f.seek(0, 2)
            if path.suffix == ".png":
                f.seek(max(size - 12, 0))
                return f.read(12) == _PNG_END
            return size > 0
    except (OSError, VoxwalkError):
        return False


def _prepare_out(out: Path, inputs: list, cfg: StereoConfig, overwrite: bool, fingerprint: str) -> None:
    """--out not an input (nor inside one); a non-empty folder must be a stereo output of the same
    inputs and config (checked by fingerprint) unless --overwrite."""
    from ..formats.outdir import check_out

    check_out(out, inputs, overwrite, resumable=True)
    if overwrite or not out.is_dir() or not any(out.iterdir()):
        return
    meta_p = out / "stereo.json"
    if not meta_p.is_file():
        raise VoxwalkError(f"--out {out}: not empty; pass --overwrite or another --out (it holds no stereo.json: "
                           f"not a voxwalk stereo output)")
    _check_out(out, cfg, overwrite)
    try:
        old = json.loads(meta_p.read_text()).get("fingerprint")
    except (OSError, ValueError, AttributeError):
        old = None
    if old != fingerprint:
        raise VoxwalkError(f"--out {out}: holds results made from other inputs or another stereo config "
                           f"(fingerprint in stereo.json differs); pass --overwrite or another --out")


def _check_out(out: Path, cfg: StereoConfig, overwrite: bool) -> None:
    """Refuse to mix results of two configs in one output folder (unless --overwrite)."""
    import yaml

    old = out / "config.yaml"
    if old.is_file() and not overwrite:
        try:
            prev = yaml.safe_load(old.read_text()) or {}
        except (OSError, UnicodeDecodeError, yaml.YAMLError):
            prev = {}
        if not isinstance(prev, dict):
            prev = {}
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
        keys = list(dict.fromkeys(k for m in mets for k, v in m.items() if isinstance(v, float)))
        with np.errstate(all="ignore"):  # mean over the frames that have the key (e.g. ETH3D's in a mixed folder)
            agg["metrics_mean"] = {k: float(np.nanmean([m[k] for m in mets if k in m])) if any(
                np.isfinite(m[k]) for m in mets if k in m) else float("nan") for k in keys}
    return agg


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
        return _run_dataset(src, out, cfg, overwrite, gt, calibration, progress)
    if kitti.is_kitti(src):
        return _run_kitti(kitti.read_layout(src), out, cfg, overwrite, gt, progress, src)
    if mb.is_scene(src):
        return _run_middlebury([src], out, cfg, overwrite, gt, progress, src)
    if src.is_dir():
        scenes = sorted(p for p in src.iterdir() if mb.is_scene(p))
        if scenes:
            return _run_middlebury(scenes, out, cfg, overwrite, gt, progress, src)
    raise VoxwalkError(f"{src}: expected a voxwalk dataset (dataset.json), a Middlebury or ETH3D scene "
                       f"(im0.png, im1.png, calib.txt), a folder of them, or a KITTI folder "
                       f"(training/image_2 and image_3)")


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
    fingerprint = _sha256(meta_files + ([Path(calibration)] if calibration else []), _config_text(cfg))
    _prepare_out(out, [src, calibration], cfg, overwrite, fingerprint)
    from ..formats.outdir import output_lock

    with output_lock(out):
        created = not out.exists()
        state = {"done": 0}
        try:
            summary = _dataset_frames(ds, src, out, cfg, overwrite, gt, calibration, progress, matcher, rectifier,
                                      focal, baseline, top_off, K, cams, fingerprint, state)
        except BaseException:
            if created and state["done"] == 0 and out.is_dir():
                import shutil

                shutil.rmtree(out, ignore_errors=True)  # nothing finished: leave nothing behind
            raise
    return summary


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
    old = {} if overwrite else _load_summary(out)
    records = []

    def head(i):  # the frame's files, its inputs' fingerprint, the record a re-run keeps (or None)
        name = frame_name(ds.frames[i]["index"])
        files = [out / "disparity" / f"{name}.pfm", out / "depth" / f"{name}.pfm", out / "mask" / f"{name}.png",
                 out / "color" / f"{name}.png"] + ([out / "cloud" / f"{name}.ply"] if cfg.write_cloud else [])
        inputs = [ds.image_path(i, c) for c in cams] + ([ds.depth_path(i)] if gt else [])
        in_sha = _sha256(inputs)
        prev = old.get(name)
        keep = (not overwrite and prev is not None and prev.get("input_sha256") == in_sha
                and all(_complete(f) for f in files) and (not gt or "metrics" in prev))
        return name, files, in_sha, prev if keep else None

    def load(i):
        left, right = ds.image(i, "left"), ds.image(i, "right")
        top = ds.image(i, "top") if cfg.trinocular else None
        if rectifier is not None:
            left, right = rectifier.rectify(left, right)
        return matcher, (left, right, top), left

    for i, (name, files, in_sha, prev), left, res in _progress(matched(range(len(ds)), head, load), len(ds),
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
        old[name] = rec
        state["done"] += 1
        atomic_write_json(out / "summary.json", {"format": "voxwalk-stereo-summary", "matcher": cfg.matcher,
                                                  "frames": sorted(old.values(), key=lambda r: r["name"])})
    summary = {"format": "voxwalk-stereo-summary", "matcher": cfg.matcher, "input": str(src),
               "min_disparity_px": matcher.dmin, "num_disparities": matcher.nd,
               "aggregate": _aggregate(records), "frames": records}
    atomic_write_json(out / "summary.json", summary)
    return summary


def _run_middlebury(scenes, out, cfg, overwrite, gt, progress, src=None) -> dict:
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
    fingerprint = _sha256([], _config_text(cfg))
    _prepare_out(out, [src, *scenes], cfg, overwrite, fingerprint)
    from ..formats.outdir import output_lock

    with output_lock(out):
        created = not out.exists()
        state = {"done": 0}
        try:
            return _middlebury_frames(scenes, out, cfg, overwrite, gt, progress, fingerprint, state)
        except BaseException:
            if created and state["done"] == 0 and out.is_dir():
                import shutil

                shutil.rmtree(out, ignore_errors=True)
            raise


def _middlebury_frames(scenes, out, cfg, overwrite, gt, progress, fingerprint, state) -> dict:
    out.mkdir(parents=True, exist_ok=True)
    write_config(cfg, out / "config.yaml")
    atomic_write_json(out / "stereo.json", {"format": OUTPUT_FORMAT, "version": OUTPUT_VERSION, "input": "middlebury",
                                            "scenes": [str(s) for s in scenes], "matcher": cfg.matcher,
                                            "fingerprint": fingerprint})
    old = {} if overwrite else _load_summary(out)
    records = []

    def head(scene):  # the scene's files, its inputs' fingerprint, the record a re-run keeps (or None)
        name = scene.name
        dst = out / name
        is_eth3d = eth3d.is_scene(scene)
        files = [dst / "disp0.pfm", dst / "mask.png", dst / "color.png", dst / "time.txt"]
        if is_eth3d:
            files += [out / eth3d.SUBMISSION_DIR / f"{name}.pfm", out / eth3d.SUBMISSION_DIR / f"{name}.txt"]
        in_sha = _sha256([scene / "im0.png", scene / "im1.png", scene / "calib.txt"])
        prev = old.get(name)
        keep = (not overwrite and prev is not None and prev.get("input_sha256") == in_sha
                and all(_complete(f) for f in files) and (not gt or "metrics" in prev))
        return name, is_eth3d, files, in_sha, prev if keep else None

    def load(scene):
        im0, im1, calib = mb.read_scene(scene)
        c = cfg
        if cfg.min_disparity_px is None or cfg.num_disparities is None:
            from ..config import replace

            c = replace(cfg, min_disparity_px=0 if cfg.min_disparity_px is None else cfg.min_disparity_px,
                        num_disparities=calib.ndisp if cfg.num_disparities is None else cfg.num_disparities)
        return StereoMatcher(c), (im0, im1), None

    for scene, (name, is_eth3d, files, in_sha, prev), _, res in _progress(matched(scenes, head, load), len(scenes),
                                                                          "stereo", progress):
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
        old[name] = rec
        state["done"] += 1
        atomic_write_json(out / "summary.json", {"format": "voxwalk-stereo-summary", "matcher": cfg.matcher,
                                                  "frames": sorted(old.values(), key=lambda r: r["name"])})
    summary = {"format": "voxwalk-stereo-summary", "matcher": cfg.matcher, "input": [str(s) for s in scenes],
               "aggregate": _aggregate(records), "frames": records}
    atomic_write_json(out / "summary.json", summary)
    return summary


KITTI_NUM_DISPARITIES = 256  # KITTI's ground truth reaches ~230 px; the config's range overrides it


def _run_kitti(layout: kitti.KittiLayout, out: Path, cfg: StereoConfig, overwrite, gt, progress, src=None) -> dict:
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
    fingerprint = _sha256([], _config_text(cfg))
    _prepare_out(out, [src, layout.root], cfg, overwrite, fingerprint)
    from ..formats.outdir import output_lock

    with output_lock(out):
        created = not out.exists()
        state = {"done": 0}
        try:
            return _kitti_frames(layout, out, cfg, overwrite, gt, progress, matcher, calibs, fingerprint, state)
        except BaseException:
            if created and state["done"] == 0 and out.is_dir():
                import shutil

                shutil.rmtree(out, ignore_errors=True)  # nothing finished: leave nothing behind
            raise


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
    old = {} if overwrite else _load_summary(out)
    records = []

    def head(fr):  # the frame's files, its inputs' fingerprint, the record a re-run keeps (or None)
        name = fr.name
        fb = calibs[name]
        files = [out / "disparity" / f"{name}.pfm", out / "disp_0" / f"{name}.png", out / "mask" / f"{name}.png",
                 out / "color" / f"{name}.png"] + ([out / "depth" / f"{name}.pfm"] if fb else [])
        in_sha = _sha256([fr.left, fr.right] + ([fr.calib] if fr.calib is not None else [])
                         + ([p for p in (fr.gt_all, fr.gt_noc) if p is not None] if gt else []))
        prev = old.get(name)
        keep = (not overwrite and prev is not None and prev.get("input_sha256") == in_sha
                and all(_complete(f) for f in files) and (not gt or "metrics" in prev))
        return name, fb, files, in_sha, prev if keep else None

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

    for fr, (name, fb, files, in_sha, prev), gts, res in _progress(matched(layout.frames, head, load),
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
        old[name] = rec
        state["done"] += 1
        atomic_write_json(out / "summary.json", {"format": "voxwalk-stereo-summary", "matcher": cfg.matcher,
                                                  "frames": sorted(old.values(), key=lambda r: r["name"])})
    agg = _aggregate(records)
    pooled = pooled_kitti([r["metrics"] for r in records if "metrics" in r])
    if pooled:
        agg["kitti_pooled"] = pooled
    summary = {"format": "voxwalk-stereo-summary", "matcher": cfg.matcher, "input": str(layout.root),
               "min_disparity_px": matcher.dmin, "num_disparities": matcher.nd, "aggregate": agg, "frames": records}
    atomic_write_json(out / "summary.json", summary)
    return summary


TABLE_COLUMNS = (("density_pct", "density%"), ("bad_2_pct", "bad-2.0%"), ("avgerr_px", "avgerr px"),
                 ("kitti_d1_all_pct", "D1-all%"), ("kitti_d1_noc_pct", "D1-noc%"), ("kitti_d1_all_est_pct", "D1-all est%"),
                 ("eth3d_bad_1.0_all_pct", "E bad-1.0%"), ("eth3d_bad_2.0_all_pct", "E bad-2.0%"),
                 ("eth3d_bad_1.0_noc_pct", "E noc bad-1.0%"), ("eth3d_coverage_all_pct", "E coverage%"))


def metrics_table(summary: dict) -> str:
    """Per-scene table of the Middlebury metrics and each benchmark's own (frames with metrics only)."""
    rows = [r for r in summary.get("frames", []) if "metrics" in r]
    if not rows:
        return ""
    cols = [(k, h) for k, h in TABLE_COLUMNS if any(k in r["metrics"] for r in rows)]
    width = max(12, max(len(str(r["name"])) for r in rows) + 2)
    lines = ["scene".ljust(width) + "".join(h.rjust(max(len(h) + 2, 10)) for _, h in cols)]

    def fmt(v, h):
        return ("-" if v is None else f"{v:.2f}").rjust(max(len(h) + 2, 10))

    for r in rows:
        lines.append(str(r["name"]).ljust(width) + "".join(fmt(r["metrics"].get(k), h) for k, h in cols))
    if len(rows) > 1:
        mean = summary.get("aggregate", {}).get("metrics_mean", {})
        lines.append("mean".ljust(width) + "".join(fmt(mean.get(k), h) for k, h in cols))
        pooled = summary.get("aggregate", {}).get("kitti_pooled")
        if pooled:
            lines.append("pooled".ljust(width) + "".join(fmt(pooled.get(k), h) for k, h in cols))
    return "\n".join(lines)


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
    elif kitti.is_kitti(gt):
        for fr in kitti.read_layout(gt).frames:
            if fr.gt_all is None:
                continue
            p = pred / "disparity" / f"{fr.name}.pfm"
            if not p.is_file():
                raise VoxwalkError(f"{p}: missing (expected one disparity per KITTI frame with ground truth)")
            d, g = read_pfm(p), kitti.read_disparity_png(fr.gt_all)
            g_noc = kitti.read_disparity_png(fr.gt_noc) if fr.gt_noc is not None else None
            frames.append({"name": fr.name, **disparity_metrics(d, g, str(p)), **kitti_metrics(d, g, g_noc, str(p))})
        if not frames:
            raise VoxwalkError(f"{gt}: no KITTI frame has ground truth (disp_occ_0/ or disp_occ/)")
    else:
        scenes = [gt] if mb.is_scene(gt) else sorted(p for p in gt.iterdir() if mb.is_scene(p)) if gt.is_dir() else []
        if not scenes:
            raise VoxwalkError(f"{gt}: expected a voxwalk dataset, a Middlebury or ETH3D scene, a folder of scenes "
                               f"or a KITTI folder")
        for s in scenes:
            g = mb.read_gt(s)
            if g is None:
                raise VoxwalkError(f"{s}: no disp0GT.pfm")
            p = pred / "disp0.pfm" if (pred / "disp0.pfm").is_file() and len(scenes) == 1 else pred / s.name / "disp0.pfm"
            if not p.is_file():
                raise VoxwalkError(f"{p}: missing")
            d = read_pfm(p)
            frames.append({"name": s.name, **disparity_metrics(d, g, str(p)),
                           **(eth3d_metrics(d, g, eth3d.read_nocc_mask(s, g.shape), str(p)) if eth3d.is_scene(s) else {})})
    return {"frames": frames, "aggregate": _aggregate([{**f, "metrics": f} for f in frames])["metrics_mean"]}
