"""Stereo calibration from chessboard pairs and rectification through lookup tables (OpenCV).

``calibrate_pairs`` finds the inner corners in every left/right pair (``findChessboardCorners`` +
``cornerSubPix``), calibrates each camera, then the pair (``stereoCalibrate``, intrinsics fixed),
and computes the rectification (``stereoRectify``). The result is written as JSON:

    {"format": "voxwalk-calibration", "version": 1,
     "image_size_px": [W, H], "pattern_inner_corners": [cols, rows], "square_m": s,
     "views_found": n, "views_total": m,
     "left":  {"K": 3x3 [px], "distortion": [k1, k2, p1, p2, k3], "rms_px": r},
     "right": {...},
     "R": 3x3 (right_from_left rotation), "T_m": [x, y, z] (right_from_left translation [m]),
     "baseline_m": |T|, "rms_px": stereo RMS reprojection error [px],
     "rectification": {"R1", "R2": 3x3, "P1", "P2": 3x4 [px], "Q": 4x4}}

:class:`Rectifier` turns it into the paper's "conversion table": one precomputed map per camera
(``initUndistortRectifyMap``, fixed-point) applied with ``remap``; after it the pair is an ideal
rectified pinhole pair with focal ``P1[0, 0]`` and baseline ``-P2[0, 3] / P2[0, 0]``.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np

from ..errors import VoxwalkError
from ..formats.atomic import atomic_write_json, read_json

FORMAT = "voxwalk-calibration"
MIN_VIEWS = 5


IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff")


def _images(folder: Path, word: str | None = None) -> list[Path]:
    return sorted(p for p in folder.iterdir() if p.is_file() and p.suffix.lower() in IMAGE_SUFFIXES
                  and (word is None or word in p.name.lower()))


def frame_number(name: str) -> int | None:
    """The last run of digits in a file name's stem (``left01.jpg`` -> 1), or None."""
    digits = re.findall(r"\d+", Path(name).stem)
    return int(digits[-1]) if digits else None


def _by_number(folder: Path, lefts: list[Path], rights: list[Path]) -> tuple[list[tuple[Path, Path]], list[str]]:
    sides = []
    for side, files in (("left", lefts), ("right", rights)):
        m: dict[int, Path] = {}
        for f in files:
            n = frame_number(f.name)
            if n is None:
                continue
            if n in m:
                raise VoxwalkError(f"{folder}: two {side} images with frame number {n} ({m[n].name}, {f.name}); "
                                   "expected one per frame")
            m[n] = f
        sides.append(m)
    common = sorted(set(sides[0]) & set(sides[1]))
    unpaired = sorted(f.name for k in (0, 1) for n, f in sides[k].items() if n not in sides[1 - k])
    return [(sides[0][n], sides[1][n]) for n in common], unpaired


def find_pairs(path: str | Path) -> dict:
    """Left/right image pairs of a calibration input, and how they were paired.

    ``left/`` and ``right/`` folders (a voxwalk dataset or any such folder): pairs by identical
    file names, else by the frame number in the names (``left/left01.jpg`` + ``right/right01.jpg``).
    One folder of ``left*`` and ``right*`` files (OpenCV's samples ``left01.jpg`` ...
    ``right14.jpg``): pairs by the frame number. Returns ``{"pairs": [(left, right)], "pairing":
    "identical names" | "frame number", "unpaired": [names]}``.
    """
    path = Path(path)
    ldir, rdir = path / "left", path / "right"
    if ldir.is_dir() and rdir.is_dir():
        lefts, rights = _images(ldir), _images(rdir)
        rnames = {p.name for p in rights}
        same = [(p, rdir / p.name) for p in lefts if p.name in rnames]
        if same:
            paired = {p.name for p, _ in same}
            unpaired = sorted({p.name for p in lefts + rights} - paired)
            return {"pairs": same, "pairing": "identical names", "unpaired": unpaired}
        pairs, unpaired = _by_number(path, lefts, rights)
        where = f"{ldir} and {rdir}"
    elif path.is_dir():
        lefts, rights = _images(path, "left"), _images(path, "right")
        if not lefts and not rights:
            raise VoxwalkError(f"{path}: expected left/ and right/ image folders (a voxwalk dataset or chessboard "
                               "pairs) or left*/right* images numbered per frame (left01.jpg, right01.jpg, ...)")
        pairs, unpaired = _by_number(path, lefts, rights)
        where = str(path)
    else:
        raise VoxwalkError(f"{path}: expected a folder of chessboard pairs")
    if not pairs:
        raise VoxwalkError(f"{where}: no left/right image pairs with the same file names or the same frame number "
                           f"in their names (left01.jpg + right01.jpg)")
    return {"pairs": pairs, "pairing": "frame number", "unpaired": unpaired}


def _read_grey(p: Path) -> np.ndarray:
    import cv2

    img = cv2.imread(str(p), cv2.IMREAD_GRAYSCALE)
    if img is None:
        raise VoxwalkError(f"{p}: missing or unreadable image")
    return img


def find_corners(img: np.ndarray, pattern: tuple[int, int]) -> np.ndarray | None:
    """(N, 1, 2) float32 sub-pixel inner corners, or None when the board is not found."""
    import cv2

    flags = cv2.CALIB_CB_ADAPTIVE_THRESH | cv2.CALIB_CB_NORMALIZE_IMAGE
    ok, corners = cv2.findChessboardCorners(img, pattern, flags=flags)
    if not ok:
        return None
    crit = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 50, 1e-4)
    return cv2.cornerSubPix(img, corners, (5, 5), (-1, -1), crit)


def calibrate_pairs(input_path: str | Path, pattern: tuple[int, int] = (9, 6), square_m: float = 0.06,
                    out_path: str | Path | None = None, min_views: int = MIN_VIEWS,
                    fix_distortion: bool = False, progress: bool = False) -> dict:
    """Calibrate a stereo pair from chessboard views; writes ``out_path`` (JSON) when given."""
    import cv2

    src = Path(input_path)
    if not src.exists():
        raise VoxwalkError(f"{src}: no such folder")
    if not (isinstance(square_m, (int, float)) and math.isfinite(square_m) and square_m > 0):
        raise VoxwalkError(f"--square: expected a finite square size > 0 [m], got {square_m}")
    cols, rows = pattern
    if cols < 2 or rows < 2:
        raise VoxwalkError(f"--pattern: expected at least 2x2 inner corners, got {cols}x{rows}")
    if isinstance(min_views, bool) or not isinstance(min_views, int) or min_views < 3:
        raise VoxwalkError(f"--min-views: expected an integer >= 3 (OpenCV needs several views), got {min_views!r}")
    if out_path is not None:
        import os

        out_path = Path(out_path)
        if out_path.is_dir():
            raise VoxwalkError(f"--out {out_path}: is a folder; expected a calibration file name (JSON)")
        if Path(os.path.realpath(src)) in Path(os.path.realpath(out_path)).parents:
            raise VoxwalkError(f"--out {out_path}: inside the input {src}; write the calibration elsewhere")
        parent = out_path.parent
        if not parent.is_dir() or not os.access(parent, os.W_OK | os.X_OK):
            raise VoxwalkError(f"--out {out_path}: cannot write in {parent} (no such folder or permission denied)")
    obj = np.zeros((cols * rows, 3), np.float32)
    obj[:, :2] = np.mgrid[0:cols, 0:rows].T.reshape(-1, 2) * square_m
    found = find_pairs(src)
    pairs = found["pairs"]
    size = None
    objs, lpts, rpts, used = [], [], [], []
    pair_report = []
    it = pairs
    if progress:
        from tqdm import tqdm

        it = tqdm(pairs, desc="corners", unit="pair")
    for lp, rp in it:
        left, right = _read_grey(lp), _read_grey(rp)
        if left.shape != right.shape:
            raise VoxwalkError(f"{rp}: expected the size of {lp.name} {left.shape[1]}x{left.shape[0]}, "
                               f"got {right.shape[1]}x{right.shape[0]}")
        if size is None:
            size = left.shape
        elif left.shape != size:
            raise VoxwalkError(f"{lp}: expected {size[1]}x{size[0]} like the first pair, got {left.shape[1]}x{left.shape[0]}")
        cl, cr = find_corners(left, pattern), find_corners(right, pattern)
        status = ("used" if cl is not None and cr is not None else "no board in either image"
                  if cl is None and cr is None else "no board in the left image" if cl is None
                  else "no board in the right image")
        pair_report.append({"left": str(lp.relative_to(src)), "right": str(rp.relative_to(src)), "status": status})
        if cl is not None and cr is not None:
            objs.append(obj)
            lpts.append(cl)
            rpts.append(cr)
            used.append(lp.name)
    if len(used) < min_views:
        raise VoxwalkError(f"{src}: the {cols}x{rows} chessboard was found in both images of only {len(used)} of "
                           f"{len(pairs)} pairs; at least {min_views} are needed (paired by {found['pairing']})")
    H, W = size
    try:
        cal = _calibrate(cv2, objs, lpts, rpts, used, pairs, W, H, src, cols, rows, square_m, fix_distortion,
                        found, pair_report)
    except cv2.error as e:
        msg = " ".join(str(getattr(e, "err", None) or e).split())
        raise VoxwalkError(f"{src}: OpenCV calibration failed on {len(used)} views: {msg}") from None
    if out_path is not None:
        atomic_write_json(out_path, cal)
    return cal


def _calibrate(cv2, objs, lpts, rpts, used, pairs, W, H, src, cols, rows, square_m, fix_distortion, found,
               pair_report) -> dict:
    flags = cv2.CALIB_FIX_K3
    if fix_distortion:
        flags |= cv2.CALIB_FIX_K1 | cv2.CALIB_FIX_K2 | cv2.CALIB_ZERO_TANGENT_DIST
    rms_l, K1, d1, _, _ = cv2.calibrateCamera(objs, lpts, (W, H), None, None, flags=flags)
    rms_r, K2, d2, _, _ = cv2.calibrateCamera(objs, rpts, (W, H), None, None, flags=flags)
    crit = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 100, 1e-6)
    rms, K1, d1, K2, d2, R, T, _, _ = cv2.stereoCalibrate(objs, lpts, rpts, K1, d1, K2, d2, (W, H),
                                                          criteria=crit, flags=cv2.CALIB_FIX_INTRINSIC)
    R1, R2, P1, P2, Q, _, _ = cv2.stereoRectify(K1, d1, K2, d2, (W, H), R, T, flags=cv2.CALIB_ZERO_DISPARITY, alpha=0)
    cal = {
        "format": FORMAT, "version": 1, "input": str(src), "image_size_px": [W, H],
        "pattern_inner_corners": [cols, rows], "square_m": float(square_m),
        "views_found": len(used), "views_total": len(pairs), "views_used": used,
        "pairing": found["pairing"], "pairs": pair_report, "unpaired": found["unpaired"],
        "left": {"K": K1.tolist(), "distortion": d1.ravel().tolist(), "rms_px": float(rms_l)},
        "right": {"K": K2.tolist(), "distortion": d2.ravel().tolist(), "rms_px": float(rms_r)},
        "R": R.tolist(), "T_m": T.ravel().tolist(), "baseline_m": float(np.linalg.norm(T)), "rms_px": float(rms),
        "rectification": {"R1": R1.tolist(), "R2": R2.tolist(), "P1": P1.tolist(), "P2": P2.tolist(), "Q": Q.tolist()},
        "conventions": "OpenCV: x right, y down, z forward; R, T map left-camera points into the right camera",
    }
    if not np.isfinite(rms) or not all(np.all(np.isfinite(a)) for a in (K1, d1, K2, d2, R, T, P1, P2)):
        raise VoxwalkError(f"{src}: calibration did not converge (non-finite result from {len(used)} views)")
    return cal


def read_calibration(path: str | Path) -> dict:
    """A calibration file from ``voxwalk calibrate``, every matrix checked (finite, shapes, positive
    focal lengths, a non-zero rectified baseline) before it is used."""
    from ..formats.dataset import checked_matrix

    path = Path(path)
    cal = read_json(path, "calibration file")
    if not isinstance(cal, dict) or cal.get("format") != FORMAT:
        raise VoxwalkError(f"{path}: format: expected {FORMAT!r} (written by `voxwalk calibrate`)")
    for key in ("image_size_px", "left", "right", "R", "T_m", "rectification"):
        if key not in cal:
            raise VoxwalkError(f"{path}: missing field '{key}'")
    size = cal["image_size_px"]
    if (not isinstance(size, list) or len(size) != 2
            or not all(isinstance(v, int) and not isinstance(v, bool) and 1 <= v <= 20000 for v in size)):
        raise VoxwalkError(f"{path}: image_size_px: expected [width, height] in pixels, got {size!r}")
    for cam in ("left", "right"):
        c = cal[cam]
        if not isinstance(c, dict):
            raise VoxwalkError(f"{path}: {cam}: expected an object with K and distortion")
        K = checked_matrix(c.get("K"), (3, 3), f"{path}: {cam}.K")
        if not (K[0, 0] > 0 and K[1, 1] > 0):
            raise VoxwalkError(f"{path}: {cam}.K: expected positive focal lengths")
        d = c.get("distortion")
        if not isinstance(d, list) or len(d) not in (4, 5, 8, 12, 14):
            raise VoxwalkError(f"{path}: {cam}.distortion: expected 4, 5, 8, 12 or 14 numbers (OpenCV)")
        checked_matrix([d], (1, len(d)), f"{path}: {cam}.distortion")
    checked_matrix(cal["R"], (3, 3), f"{path}: R")
    rect = cal["rectification"]
    if not isinstance(rect, dict):
        raise VoxwalkError(f"{path}: rectification: expected an object with R1, R2, P1, P2")
    for key, shape in (("R1", (3, 3)), ("R2", (3, 3)), ("P1", (3, 4)), ("P2", (3, 4))):
        m = checked_matrix(rect.get(key), shape, f"{path}: rectification.{key}")
        if key[0] == "P" and not m[0, 0] > 0:
            raise VoxwalkError(f"{path}: rectification.{key}: expected a positive focal length")
        if key == "P2" and not abs(m[0, 3]) > 0:
            raise VoxwalkError(f"{path}: rectification.P2: expected a non-zero baseline term P2[0, 3]")
    return cal


class Rectifier:
    """Undistort + rectify both images through precomputed lookup tables (one per camera)."""

    def __init__(self, cal: dict):
        import cv2

        W, H = cal["image_size_px"]
        self.size = (int(W), int(H))
        rect = cal["rectification"]
        self.P1 = np.asarray(rect["P1"], dtype=np.float64)
        self.P2 = np.asarray(rect["P2"], dtype=np.float64)
        self.maps = []
        for cam, Rk, Pk in (("left", "R1", self.P1), ("right", "R2", self.P2)):
            K = np.asarray(cal[cam]["K"], dtype=np.float64)
            d = np.asarray(cal[cam]["distortion"], dtype=np.float64)
            self.maps.append(cv2.initUndistortRectifyMap(K, d, np.asarray(rect[Rk]), Pk, self.size, cv2.CV_16SC2))

    @property
    def focal_px(self) -> float:
        return float(self.P1[0, 0])

    @property
    def baseline_m(self) -> float:
        return float(-self.P2[0, 3] / self.P2[0, 0])

    @property
    def K(self) -> np.ndarray:
        return self.P1[:3, :3].copy()

    def rectify(self, left: np.ndarray, right: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        import cv2

        for name, img in (("left", left), ("right", right)):
            if img.shape[::-1][-2:] != self.size and (img.shape[1], img.shape[0]) != self.size:
                raise VoxwalkError(f"{name} image: expected {self.size[0]}x{self.size[1]} (the calibration's size), "
                                   f"got {img.shape[1]}x{img.shape[0]}")
        out = []
        for img, (m1, m2) in zip((left, right), self.maps):
            out.append(cv2.remap(img, m1, m2, cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT))
        return out[0], out[1]
