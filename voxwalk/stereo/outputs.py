"""The stereo stage's output folders (``voxwalk stereo``): fingerprints of inputs and config, the
check of a non-empty ``--out``, resuming (a frame is reused only when its files are complete and
its inputs unchanged), the lock, the summary; and the colour map and point cloud written beside
each disparity.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ..config import to_dict
from ..errors import VoxwalkError
from ..formats.atomic import atomic_path, atomic_write_json
from .config import StereoConfig

OUTPUT_FORMAT = "voxwalk-stereo"
OUTPUT_VERSION = 1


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


def files_sha256(paths, extra: str = "") -> str:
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


def config_text(cfg: StereoConfig) -> str:
    return json.dumps({k: v for k, v in to_dict(cfg).items() if k != "bands"}, sort_keys=True)


_PNG_END = b"\x00\x00\x00\x00IEND\xaeB`\x82"


def is_complete(path: Path) -> bool:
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


def prepare_out(out: Path, inputs: list, cfg: StereoConfig, overwrite: bool, fingerprint: str) -> None:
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
    check_same_config(out, cfg, overwrite)
    try:
        old = json.loads(meta_p.read_text()).get("fingerprint")
    except (OSError, ValueError, AttributeError):
        old = None
    if old != fingerprint:
        raise VoxwalkError(f"--out {out}: holds results made from other inputs or another stereo config "
                           f"(fingerprint in stereo.json differs); pass --overwrite or another --out")


def check_same_config(out: Path, cfg: StereoConfig, overwrite: bool) -> None:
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


def load_summary(out: Path) -> dict:
    p = out / "summary.json"
    if p.is_file():
        try:
            return {r["name"]: r for r in json.loads(p.read_text()).get("frames", [])}
        except (json.JSONDecodeError, KeyError, TypeError):
            return {}
    return {}


def aggregate(records: list[dict]) -> dict:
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


def progress_bar(it, total, desc, enabled):
    if not enabled:
        return it
    from tqdm import tqdm

    return tqdm(it, total=total, desc=desc, unit="frame")


def run_locked(out: Path, write_frames) -> dict:
    """``write_frames(state)`` under ``out``'s lock; if it fails before a frame is finished
    (``state["done"]``) in a folder it created, nothing is left behind."""
    from ..formats.outdir import output_lock

    with output_lock(out):
        created = not out.exists()
        state = {"done": 0}
        try:
            return write_frames(state)
        except BaseException:
            if created and state["done"] == 0 and out.is_dir():
                import shutil

                shutil.rmtree(out, ignore_errors=True)  # nothing finished: leave nothing behind
            raise


def reusable(prev: dict | None, in_sha: str, files: list[Path], overwrite: bool, gt: bool) -> bool:
    """Whether a frame's record from the summary so far can stand: same inputs, every file
    complete, metrics where --gt asks for them (never with --overwrite)."""
    return (not overwrite and prev is not None and prev.get("input_sha256") == in_sha
            and all(is_complete(f) for f in files) and (not gt or "metrics" in prev))


def record_frame(out: Path, cfg: StereoConfig, old: dict, rec: dict, state: dict) -> None:
    """A finished frame: counted, and the summary so far rewritten with it (what a resumed run reads)."""
    old[rec["name"]] = rec
    state["done"] += 1
    atomic_write_json(out / "summary.json", {"format": "voxwalk-stereo-summary", "matcher": cfg.matcher,
                                              "frames": sorted(old.values(), key=lambda r: r["name"])})
