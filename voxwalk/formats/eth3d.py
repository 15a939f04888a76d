"""ETH3D two-view scenes: the Middlebury 2014 layout plus a non-occlusion mask.

A scene folder holds ``im0.png``, ``im1.png`` (8-bit grey), ``calib.txt`` (Middlebury keys, read
by :mod:`voxwalk.formats.middlebury`) and, for training scenes once the ground-truth archive is
unpacked into it, ``disp0GT.pfm`` (inf = no ground truth) and ``mask0nocc.png`` (255 =
non-occluded). The layout is Middlebury's, so a scene counts as ETH3D when it has
``mask0nocc.png`` or its ``im0.png`` is single-channel (Middlebury's images are colour).

Results in the ETH3D submission layout: ``low_res_two_view/<scene>.pfm`` (the disparity) and
``low_res_two_view/<scene>.txt`` (``runtime <seconds>``).
"""

from __future__ import annotations

import struct
from pathlib import Path

import numpy as np

from ..errors import VoxwalkError
from . import middlebury as mb

MASK = "mask0nocc.png"
SUBMISSION_DIR = "low_res_two_view"


def _png_channels(path: Path) -> int | None:
    """Channels of a PNG from its IHDR colour type (None if not a PNG)."""
    try:
        with open(path, "rb") as f:
            head = f.read(26)
    except OSError:
        return None
    if len(head) < 26 or head[:8] != b"\x89PNG\r\n\x1a\n" or head[12:16] != b"IHDR":
        return None
    return {0: 1, 2: 3, 3: 3, 4: 2, 6: 4}.get(struct.unpack("B", head[25:26])[0])


def is_scene(path: str | Path) -> bool:
    p = Path(path)
    return mb.is_scene(p) and ((p / MASK).is_file() or _png_channels(p / "im0.png") == 1)


def read_nocc_mask(path: str | Path, shape: tuple[int, int] | None = None) -> np.ndarray | None:
    """Boolean non-occluded mask (``mask0nocc.png`` == 255) of a scene, or None if it has none."""
    import cv2

    p = Path(path) / MASK
    if not p.is_file():
        return None
    m = cv2.imread(str(p), cv2.IMREAD_GRAYSCALE)
    if m is None:
        raise VoxwalkError(f"{p}: unreadable mask PNG")
    if shape is not None and m.shape != tuple(shape):
        raise VoxwalkError(f"{p}: expected the size of im0.png {shape[1]}x{shape[0]}, got {m.shape[1]}x{m.shape[0]}")
    return m == 255


def write_submission(out_dir: str | Path, scene: str, disp_px: np.ndarray, runtime_s: float) -> list[Path]:
    from .atomic import atomic_write_text
    from .pfm import write_pfm

    d = Path(out_dir) / SUBMISSION_DIR
    return [write_pfm(d / f"{scene}.pfm", disp_px), atomic_write_text(d / f"{scene}.txt", f"runtime {runtime_s:.4f}\n")]


__all__ = ["is_scene", "read_nocc_mask", "write_submission", "MASK", "SUBMISSION_DIR"]
