"""Library entry points of the stereo stage: :func:`match` on arrays, :func:`run_stereo` on folders.

``match(left, right, cfg, top_u8=None, focal_px=..., baseline_m=...)`` returns a
:class:`StereoResult`; a :class:`StereoMatcher` keeps its Taichi fields for one image size and
reuses them across frames (the online loop holds one). ``run_stereo`` processes a voxwalk
dataset, a Middlebury 2014 scene or a folder of scenes and writes the files described in
docs/stereo.md.
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass, field as dc_field
from pathlib import Path

import numpy as np

from ..config import to_dict, write_config
from ..errors import VoxwalkError
from ..formats import middlebury as mb
from ..formats.atomic import atomic_path, atomic_write_image, atomic_write_json, atomic_write_text
from ..formats.dataset import Dataset, frame_name, is_dataset
from ..formats.pfm import read_pfm, write_pfm
from . import filters as flt
from .config import FILTERS, StereoConfig, disparity_range
from .metrics import depth_to_disparity, disparity_metrics, disparity_to_depth
from .reference import check_pair

OUTPUT_FORMAT = "voxwalk-stereo"
OUTPUT_VERSION = 1


@dataclass
class StereoResult:
    """One matched pair. ``disparity_px``: float32 (H, W) of the left camera, inf = invalid."""

    disparity_px: np.ndarray
    valid: np.ndarray
    code: np.ndarray
    removed: dict[str, int]
    min_disparity_px: int
    num_disparities: int
    timing_s: dict[str, float] = dc_field(default_factory=dict)

    @property
    def density_pct(self) -> float:
        return 100.0 * float(self.valid.mean())

    def depth_m(self, focal_px: float, baseline_m: float) -> np.ndarray:
        """z-depth [m] in the left camera, inf = invalid."""
        return disparity_to_depth(self.disparity_px, focal_px, baseline_m)


def _removed(code: np.ndarray) -> dict[str, int]:
    # one comparison per filter: ~5x faster than np.bincount on int32 (measured, 616x472)
    return {name: int(np.count_nonzero(code == flt.CODE[name])) for name in FILTERS}


class StereoMatcher:
    """Matcher for one config and rig; Taichi fields are allocated per image size and reused.

    ``focal_px``/``baseline_m`` give the disparity range from the depth range (unless the config
    sets it); ``top_offset_m`` (the top camera's height above the left one) enables trinocular.
    """

    def __init__(self, cfg: StereoConfig, focal_px: float | None = None, baseline_m: float | None = None,
                 top_offset_m: float | None = None):
        self.cfg = cfg
        self.focal_px = focal_px
        self.baseline_m = baseline_m
        self.top_offset_m = top_offset_m
        self.dmin, self.nd = disparity_range(cfg, focal_px, baseline_m)
        self._sad = None
        self._post = None
        self._shape = None

    def check_shape(self, shape: tuple[int, int], where: str = "disparity range") -> None:
        """Refuse an image size that the disparity range and the window do not fit (before any work)."""
        H, W = shape[:2]
        if self.dmin + 2 * self.cfg.window_half_px + 1 > W or 2 * self.cfg.window_half_px + 1 > H:
            raise VoxwalkError(f"{where}: d_min {self.dmin} px with window {2 * self.cfg.window_half_px + 1} px "
                               f"does not fit a {W}x{H} image")

    def _ensure(self, shape: tuple[int, int]) -> None:
        self.check_shape(shape)
        H, W = shape
        if self._shape == shape:
            return
        from .sad import SadMatcher

        self._post = flt.PostFilter(H, W)
        if self.cfg.matcher == "paper" and not self.cfg.trinocular:
            self._sad = SadMatcher(H, W, self.cfg.window_half_px, self.dmin, self.nd, bands=self.cfg.bands)
            # pre-filter + texture map fused with building the SAD kernel's inputs (one Taichi pass)
            self._sad.build_prep(self.cfg.prefilter_size_px, self.cfg.prefilter_cap)
        self._tri = None
        if self.cfg.matcher == "paper" and self.cfg.trinocular and self.top_offset_m is not None and self.baseline_m:
            from .trinocular import TrinocularSad

            cap = self.cfg.prefilter_cap
            vmax = 2 * cap if cap > 0 else 255
            if TrinocularSad.fits(self.cfg.window_half_px, self.nd, vmax):  # else: the NumPy costs
                self._tri = TrinocularSad(H, W, self.cfg.window_half_px, self.dmin, self.nd,
                                          self.top_offset_m / self.baseline_m, bands=self.cfg.bands, max_value=vmax)
        self._shape = shape

    def _pool(self):
        if getattr(self, "_executor", None) is None:
            from concurrent.futures import ThreadPoolExecutor

            self._executor = ThreadPoolExecutor(max_workers=2, thread_name_prefix="voxwalk-stereo")
        return self._executor

    def match(self, left: np.ndarray, right: np.ndarray, top: np.ndarray | None = None) -> StereoResult:
        check_pair(left, right)
        cfg = self.cfg
        t0 = time.perf_counter()
        timing: dict[str, float] = {}
        if cfg.matcher != "paper":
            from .opencv_matchers import opencv_match

            disp, _ = opencv_match(left, right, cfg, self.dmin, self.nd)
            code = np.where(np.isfinite(disp), 0, flt.CODE["border"]).astype(np.int32)
            timing["match_s"] = time.perf_counter() - t0
            disp = np.where(code == 0, disp, np.inf).astype(np.float32)
            return StereoResult(disp, code == 0, code, {"invalid": int((code != 0).sum())}, self.dmin, self.nd, timing)
        self._ensure(left.shape)
        if not cfg.trinocular:
            # binocular: texture map and pre-filter window sums (OpenCV box filters) -> [Taichi:
            # pre-filter into the padded SAD inputs; SAD + WTA; sub-pixel + filters writing the
            # final arrays] -> spike filter (OpenCV, in place)
            s = self._sad
            # OpenCV work in two worker threads: the texture map (beside the Taichi kernels) and the
            # right image's pre-filter window sums (beside the left's)
            pool = self._pool()
            tex_job = pool.submit(flt.texture_fast, left, cfg.window_half_px) if cfg.texture else None
            s.run_prepared(left, right, pool)
            texture = tex_job.result() if tex_job is not None else None
            timing["sad_s"] = time.perf_counter() - t0
            t1 = time.perf_counter()
            disp, code = self._post.run(s.k_out, s.s0, s.sm1, s.sp1, s.kmax, texture, self.dmin, self.nd, cfg,
                                        final=True)
            disp, code = flt.finish_final(disp, code, self._post.last_q, cfg)
            timing["filters_s"] = time.perf_counter() - t1
            timing["match_s"] = time.perf_counter() - t0
            return StereoResult(disp, code == 0, code, _removed(code), self.dmin, self.nd, timing)
        texture = None
        if cfg.texture:
            texture = flt.texture_fast(left, cfg.window_half_px, vertical=cfg.trinocular)
        if cfg.prefilter_cap > 0:
            left, right = (flt.prefilter(im, cfg.prefilter_size_px, cfg.prefilter_cap) for im in (left, right))
            if top is not None:
                top = flt.prefilter(top, cfg.prefilter_size_px, cfg.prefilter_cap)
        if top is None:
            raise VoxwalkError("trinocular: no top image given (the input has no top camera)")
        if self.top_offset_m is None or not self.baseline_m:
            raise VoxwalkError("trinocular: the top camera offset and the baseline are needed")
        from .trinocular import SCALE, trinocular_costs

        if self._tri is not None:  # Taichi kernel (exact, same costs as trinocular_costs)
            self._tri.run(left, right, top)
            timing["sad_s"] = time.perf_counter() - t0
            t1 = time.perf_counter()
            tr = self._tri
            disp, code = self._post.run(tr.k_out, tr.s0, tr.sm1, tr.sp1, tr.kmax, texture, self.dmin, self.nd, cfg,
                                        pairs=2 * SCALE, final=True)
            disp, code = flt.finish_final(disp, code, self._post.last_q, cfg)
        else:
            costs = trinocular_costs(left, right, top, cfg.window_half_px, self.dmin, self.nd,
                                     self.top_offset_m / self.baseline_m)
            timing["sad_s"] = time.perf_counter() - t0
            t1 = time.perf_counter()
            disp, code = self._post.run_arrays(costs, texture, self.dmin, self.nd, cfg, pairs=2 * SCALE)
            disp, code = flt.finish(disp, code, cfg, self._post.last_q)
            disp = np.where(code == 0, disp, np.inf).astype(np.float32)
        timing["filters_s"] = time.perf_counter() - t1
        timing["match_s"] = time.perf_counter() - t0
        return StereoResult(disp, code == 0, code, _removed(code), self.dmin, self.nd, timing)


_CACHE: dict = {}


def match(left_u8: np.ndarray, right_u8: np.ndarray, cfg: StereoConfig | None = None, top_u8: np.ndarray | None = None,
          *, focal_px: float | None = None, baseline_m: float | None = None,
          top_offset_m: float | None = None) -> StereoResult:
    """Match one rectified pair (grey uint8 (H, W)); matchers are cached per config, rig and size."""
    cfg = cfg or StereoConfig()
    key = (cfg, focal_px, baseline_m, top_offset_m)
    m = _CACHE.get(key)
    if m is None:
        if len(_CACHE) > 4:
            _CACHE.clear()
        m = _CACHE[key] = StereoMatcher(cfg, focal_px, baseline_m, top_offset_m)
    return m.match(left_u8, right_u8, top_u8)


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
        return _run_middlebury([src], out, cfg, overwrite, gt, progress, src)
    if src.is_dir():
        scenes = sorted(p for p in src.iterdir() if mb.is_scene(p))
        if scenes:
            return _run_middlebury(scenes, out, cfg, overwrite, gt, progress, src)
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
    for i in _progress(range(len(ds)), len(ds), "stereo", progress):
        name = frame_name(ds.frames[i]["index"])
        files = [out / "disparity" / f"{name}.pfm", out / "depth" / f"{name}.pfm", out / "mask" / f"{name}.png",
                 out / "color" / f"{name}.png"] + ([out / "cloud" / f"{name}.ply"] if cfg.write_cloud else [])
        inputs = [ds.image_path(i, c) for c in cams] + ([ds.depth_path(i)] if gt else [])
        in_sha = _sha256(inputs)
        prev = old.get(name)
        if (not overwrite and prev is not None and prev.get("input_sha256") == in_sha
                and all(_complete(f) for f in files) and (not gt or "metrics" in prev)):
            records.append(prev)
            continue
        left, right = ds.image(i, "left"), ds.image(i, "right")
        top = ds.image(i, "top") if cfg.trinocular else None
        if rectifier is not None:
            left, right = rectifier.rectify(left, right)
        res = matcher.match(left, right, top)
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
    for scene in _progress(scenes, len(scenes), "stereo", progress):
        name = scene.name
        dst = out / name
        files = [dst / "disp0.pfm", dst / "mask.png", dst / "color.png", dst / "time.txt"]
        in_sha = _sha256([scene / "im0.png", scene / "im1.png", scene / "calib.txt"])
        prev = old.get(name)
        if (not overwrite and prev is not None and prev.get("input_sha256") == in_sha
                and all(_complete(f) for f in files) and (not gt or "metrics" in prev)):
            records.append(prev)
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
               "num_disparities": res.num_disparities, "input_sha256": in_sha}
        if gt:
            g = mb.read_gt(scene)
            if g is None:
                raise VoxwalkError(f"{scene}: --gt given but there is no disp0GT.pfm")
            rec["metrics"] = disparity_metrics(res.disparity_px, g, str(files[0]))
        records.append(rec)
        old[name] = rec
        state["done"] += 1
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
