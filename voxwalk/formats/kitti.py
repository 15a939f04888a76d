"""KITTI stereo 2012 / 2015 folders: rectified pairs, 16-bit disparity ground truth, calibration.

Layout (``ROOT`` = the unpacked benchmark, or its ``training/`` or ``testing/`` folder)::

    ROOT/training/image_2/000000_10.png   left  (KITTI 2015; 2012: colored_0/ or image_0/)
    ROOT/training/image_3/000000_10.png   right (KITTI 2015; 2012: colored_1/ or image_1/)
    ROOT/training/disp_occ_0/000000_10.png  ground truth, all pixels  (2012: disp_occ/)
    ROOT/training/disp_noc_0/000000_10.png  ground truth, non-occluded (2012: disp_noc/)
    ROOT/training/calib_cam_to_cam/000000.txt  P_rect_02, P_rect_03 (2015; or one calib_cam_to_cam.txt)
    ROOT/training/calib/000000.txt             P0 .. P3 (2012)

Stereo frames are the ``*_10.png`` images present in both image folders (every common PNG if
there is no ``_10``); a frame is named after its file (``000000_10``). Ground-truth disparity:
16-bit PNG, disparity [px] = value / 256, 0 = no ground truth. The focal length [px] and the
baseline [m] come from the rectified projection matrices of the two cameras:
``f = P_left[0, 0]``, ``B = (P_left[0, 3] - P_right[0, 3]) / f``.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import VoxwalkError

# (left folder, right folder, calibration keys in calib_cam_to_cam.txt, keys in 2012's calib/*.txt)
PAIRS = (("image_2", "image_3", ("P_rect_02", "P_rect_03"), ("P2", "P3")),
         ("colored_0", "colored_1", ("P_rect_02", "P_rect_03"), ("P2", "P3")),
         ("image_0", "image_1", ("P_rect_00", "P_rect_01"), ("P0", "P1")))
GT_ALL = ("disp_occ_0", "disp_occ")
GT_NOC = ("disp_noc_0", "disp_noc")
DISP_SCALE = 256.0


@dataclass(frozen=True)
class KittiFrame:
    name: str             # e.g. "000000_10"
    left: Path
    right: Path
    gt_all: Path | None   # disp_occ(_0) PNG
    gt_noc: Path | None   # disp_noc(_0) PNG
    calib: Path | None


@dataclass(frozen=True)
class KittiLayout:
    root: Path            # the folder holding image_2/ ... (training/ or testing/)
    left_dir: str
    right_dir: str
    frames: tuple[KittiFrame, ...]


def _base(path: Path) -> Path | None:
    """The folder that holds the image folders: PATH itself, PATH/training or PATH/testing."""
    for cand in (path, path / "training", path / "testing"):
        if any((cand / l).is_dir() and (cand / r).is_dir() for l, r, _, _ in PAIRS):
            return cand
    return None


def is_kitti(path: str | Path) -> bool:
    p = Path(path)
    return p.is_dir() and _base(p) is not None


def _calib_file(base: Path, stem: str) -> Path | None:
    frame_id = stem.split("_")[0]
    for c in (base / "calib_cam_to_cam" / f"{frame_id}.txt", base / "calib" / f"{frame_id}.txt",
              base / "calib_cam_to_cam.txt", base.parent / "calib_cam_to_cam.txt"):
        if c.is_file():
            return c
    return None


def read_layout(path: str | Path) -> KittiLayout:
    path = Path(path)
    base = _base(path)
    if base is None:
        raise VoxwalkError(f"{path}: expected a KITTI stereo folder (training/image_2 and image_3, "
                           "or colored_0 and colored_1)")
    left_dir, right_dir = next((l, r) for l, r, _, _ in PAIRS if (base / l).is_dir() and (base / r).is_dir())
    lefts = {p.name for p in (base / left_dir).glob("*.png")}
    common = sorted(lefts & {p.name for p in (base / right_dir).glob("*.png")})
    pairs = [n for n in common if n.endswith("_10.png")] or common
    if not pairs:
        raise VoxwalkError(f"{base / left_dir}: no PNG images with the same name in {right_dir}/")
    gt_all_dir = next((base / d for d in GT_ALL if (base / d).is_dir()), None)
    gt_noc_dir = next((base / d for d in GT_NOC if (base / d).is_dir()), None)
    frames = []
    for n in pairs:
        stem = n[:-4]
        ga = gt_all_dir / n if gt_all_dir is not None and (gt_all_dir / n).is_file() else None
        gn = gt_noc_dir / n if gt_noc_dir is not None and (gt_noc_dir / n).is_file() else None
        frames.append(KittiFrame(stem, base / left_dir / n, base / right_dir / n, ga, gn, _calib_file(base, stem)))
    return KittiLayout(base, left_dir, right_dir, tuple(frames))


def read_disparity_png(path: str | Path) -> np.ndarray:
    """KITTI 16-bit disparity PNG -> float32 [px], inf where the value is 0 (no ground truth)."""
    import cv2

    path = Path(path)
    raw = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    if raw is None:
        raise VoxwalkError(f"{path}: missing or unreadable disparity PNG")
    if raw.ndim != 2 or raw.dtype != np.uint16:
        raise VoxwalkError(f"{path}: expected a 16-bit single-channel PNG (disparity x 256), got "
                           f"{raw.dtype} with shape {raw.shape}")
    d = raw.astype(np.float32) / DISP_SCALE
    d[raw == 0] = np.inf
    return d


def disparity_png(disp_px: np.ndarray) -> np.ndarray:
    """float disparity [px] (inf = none) -> KITTI uint16 (round(d * 256), 0 = none, clipped)."""
    d = np.asarray(disp_px, np.float64)
    ok = np.isfinite(d) & (d > 0)
    out = np.zeros(d.shape, np.uint16)
    out[ok] = np.clip(np.rint(d[ok] * DISP_SCALE), 1, 65535).astype(np.uint16)
    return out


def read_calib(path: str | Path, left_dir: str) -> tuple[float, float]:
    """(focal [px], baseline [m]) of the folder pair from calib_cam_to_cam.txt or 2012's calib/*.txt."""
    path = Path(path)
    try:
        lines = path.read_text().splitlines()
    except OSError as e:
        raise VoxwalkError(f"{path}: cannot read ({e.strerror})") from None
    kv = {}
    for line in lines:
        if ":" in line:
            k, v = line.split(":", 1)
            kv[k.strip()] = v.split()
    keys_2015, keys_2012 = next((a, b) for l, _, a, b in PAIRS if l == left_dir)
    keys = keys_2015 if all(k in kv for k in keys_2015) else keys_2012
    mats = []
    for k in keys:
        if k not in kv:
            raise VoxwalkError(f"{path}: expected {' and '.join(keys_2015)} (or {' and '.join(keys_2012)}) "
                               f"for {left_dir}/")
        try:
            vals = [float(v) for v in kv[k]]
        except ValueError:
            vals = []
        if len(vals) != 12 or not all(np.isfinite(vals)):
            raise VoxwalkError(f"{path}: {k}: expected 12 finite numbers (a 3x4 projection matrix)")
        mats.append(np.array(vals).reshape(3, 4))
    f = float(mats[0][0, 0])
    if not f > 0:
        raise VoxwalkError(f"{path}: {keys[0]}: expected a positive focal length, got {f}")
    baseline = (mats[0][0, 3] - mats[1][0, 3]) / f
    if not baseline > 0:
        raise VoxwalkError(f"{path}: {keys[1]}: expected the right camera to the right of the left one "
                           f"(baseline {baseline:.4f} m)")
    return f, float(baseline)


__all__ = ["KittiFrame", "KittiLayout", "is_kitti", "read_layout", "read_disparity_png", "disparity_png",
           "read_calib", "DISP_SCALE"]
