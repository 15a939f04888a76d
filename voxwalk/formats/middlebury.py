"""Middlebury 2014 stereo scenes: ``im0.png``, ``im1.png``, ``calib.txt`` (+ ``disp0GT.pfm``).

``calib.txt`` holds ``cam0=[f 0 cx; 0 f cy; 0 0 1]``, ``cam1=[...]``, ``doffs`` [px],
``baseline`` [mm], ``width``, ``height``, ``ndisp`` (and optional vmin/vmax/isint/dyavg/dymax).
Results follow the Middlebury convention: ``disp0.pfm`` float32, ``inf`` = no disparity, and
``time.txt`` (seconds). Depth from disparity: Z [mm] = baseline * f / (d + doffs).
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import VoxwalkError
from .pfm import read_pfm

REQUIRED = ("cam0", "cam1", "doffs", "baseline", "width", "height", "ndisp")


@dataclass(frozen=True)
class MiddleburyCalib:
    K0: np.ndarray
    K1: np.ndarray
    doffs_px: float
    baseline_mm: float
    width_px: int
    height_px: int
    ndisp: int
    vmin: float | None = None
    vmax: float | None = None


def is_scene(path: str | Path) -> bool:
    p = Path(path)
    return p.is_dir() and (p / "calib.txt").is_file() and (p / "im0.png").is_file()


def calib_matrix(text: str, path: Path, key: str) -> np.ndarray:
    nums = re.findall(r"[-+0-9.eE]+", text)
    try:
        vals = [float(v) for v in nums]
    except ValueError:
        vals = []
    if len(vals) != 9:
        raise VoxwalkError(f"{path}: {key}: expected a 3x3 matrix '[f 0 cx; 0 f cy; 0 0 1]', got {text!r}")
    return np.array(vals).reshape(3, 3)


def read_calib(path: str | Path) -> MiddleburyCalib:
    path = Path(path)
    try:
        lines = path.read_text().splitlines()
    except OSError as e:
        raise VoxwalkError(f"{path}: cannot read calib.txt ({e.strerror})") from None
    kv = {}
    for line in lines:
        if "=" in line:
            k, v = line.split("=", 1)
            kv[k.strip()] = v.strip()
    missing = [k for k in REQUIRED if k not in kv]
    if missing:
        raise VoxwalkError(f"{path}: missing field '{missing[0]}' (expected {', '.join(REQUIRED)})")

    def num(key, cast=float):
        try:
            return cast(float(kv[key]))
        except ValueError:
            raise VoxwalkError(f"{path}: {key}: expected a number, got {kv[key]!r}") from None

    return MiddleburyCalib(
        K0=calib_matrix(kv["cam0"], path, "cam0"), K1=calib_matrix(kv["cam1"], path, "cam1"), doffs_px=num("doffs"),
        baseline_mm=num("baseline"), width_px=num("width", int), height_px=num("height", int),
        ndisp=num("ndisp", int), vmin=num("vmin") if "vmin" in kv else None,
        vmax=num("vmax") if "vmax" in kv else None)


def read_image(path: Path) -> np.ndarray:
    import cv2

    img = cv2.imread(str(path), cv2.IMREAD_GRAYSCALE)
    if img is None:
        raise VoxwalkError(f"{path}: missing or unreadable image")
    return img


def read_scene(path: str | Path) -> tuple[np.ndarray, np.ndarray, MiddleburyCalib]:
    """(im0 grey uint8, im1 grey uint8, calib), checking sizes against calib.txt."""
    path = Path(path)
    calib = read_calib(path / "calib.txt")
    im0 = read_image(path / "im0.png")
    im1 = read_image(path / "im1.png")
    if im1.shape != im0.shape:
        raise VoxwalkError(f"{path / 'im1.png'}: expected the size of im0.png {im0.shape[1]}x{im0.shape[0]}, "
                           f"got {im1.shape[1]}x{im1.shape[0]}")
    if (calib.width_px, calib.height_px) != (im0.shape[1], im0.shape[0]):
        raise VoxwalkError(f"{path / 'calib.txt'}: width/height {calib.width_px}x{calib.height_px} do not match "
                           f"im0.png {im0.shape[1]}x{im0.shape[0]}")
    return im0, im1, calib


def read_gt(path: str | Path) -> np.ndarray | None:
    p = Path(path) / "disp0GT.pfm"
    return read_pfm(p) if p.is_file() else None


def write_calib(path: str | Path, calib: MiddleburyCalib) -> Path:
    from .atomic import atomic_write_text

    def m(K):
        return "[" + "; ".join(" ".join(f"{v:g}" for v in row) for row in K) + "]"

    text = (f"cam0={m(calib.K0)}\ncam1={m(calib.K1)}\ndoffs={calib.doffs_px:g}\nbaseline={calib.baseline_mm:g}\n"
            f"width={calib.width_px}\nheight={calib.height_px}\nndisp={calib.ndisp}\n")
    if calib.vmin is not None:
        text += f"vmin={calib.vmin:g}\n"
    if calib.vmax is not None:
        text += f"vmax={calib.vmax:g}\n"
    return atomic_write_text(path, text)
