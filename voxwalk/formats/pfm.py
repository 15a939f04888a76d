"""PFM (Portable Float Map), the Middlebury convention.

Header ``Pf`` (grey) or ``PF`` (RGB), ``width height``, then a scale whose sign gives the byte
order (negative = little endian), then float32 rows from the *bottom* of the image to the top.
``inf`` marks "no value" (Middlebury's convention for unknown disparity).
"""

from __future__ import annotations

import re
import sys
from pathlib import Path

import numpy as np

from ..errors import VoxwalkError
from .atomic import atomic_path


def write_pfm(path: str | Path, image: np.ndarray) -> Path:
    """Write a float32 (H, W) or (H, W, 3) image atomically; rows stored bottom-up."""
    img = np.asarray(image, dtype=np.float32)
    if img.ndim == 2:
        kind = b"Pf"
    elif img.ndim == 3 and img.shape[2] == 3:
        kind = b"PF"
    else:
        raise VoxwalkError(f"{path}: PFM needs an (H, W) or (H, W, 3) array, got shape {img.shape}")
    h, w = img.shape[:2]
    little = img.dtype.byteorder == "<" or (img.dtype.byteorder == "=" and sys.byteorder == "little")
    scale = -1.0 if little else 1.0
    with atomic_path(path) as tmp:
        with open(tmp, "wb") as f:
            f.write(kind + b"\n")
            f.write(f"{w} {h}\n".encode())
            f.write(f"{scale}\n".encode())
            f.write(np.ascontiguousarray(np.flipud(img)).tobytes())
    return Path(path)


MAX_SIDE_PX = 65536


def _header(data: bytes, path: Path) -> tuple[bytes, int, int, float, int]:
    m = re.match(rb"(P[Ff])\s+(\d{1,9})\s+(\d{1,9})\s+([-+0-9.eE]{1,32})\s", data)
    if m is None:
        raise VoxwalkError(f"{path}: not a PFM file (expected a 'Pf'/'PF' header, width, height, scale)")
    kind, w, h = m.group(1), int(m.group(2)), int(m.group(3))
    try:
        scale = float(m.group(4))
    except ValueError:
        scale = float("nan")
    if not (scale == scale and scale != 0 and abs(scale) != float("inf")):
        raise VoxwalkError(f"{path}: not a PFM file (scale: expected a finite non-zero number, got {m.group(4)!r})")
    if not (1 <= w <= MAX_SIDE_PX and 1 <= h <= MAX_SIDE_PX):
        raise VoxwalkError(f"{path}: PFM size {w}x{h}: expected 1..{MAX_SIDE_PX} px a side")
    return kind, w, h, scale, m.end()


def pfm_info(path: str | Path) -> tuple[int, int, int, bool]:
    """(width, height, channels, complete) from the header and the file size, without reading
    the pixels; VoxwalkError when the file is missing or not a PFM."""
    path = Path(path)
    try:
        with open(path, "rb") as f:
            head = f.read(128)
            size = f.seek(0, 2)
    except OSError as e:
        raise VoxwalkError(f"{path}: cannot read PFM file ({e.strerror})") from None
    kind, w, h, _, start = _header(head, path)
    channels = 3 if kind == b"PF" else 1
    return w, h, channels, size - start >= 4 * w * h * channels


def read_pfm(path: str | Path) -> np.ndarray:
    """Read a PFM file into a float32 array with row 0 at the top of the image."""
    path = Path(path)
    try:
        data = path.read_bytes()
    except OSError as e:
        raise VoxwalkError(f"{path}: cannot read PFM file ({e.strerror})") from None
    kind, w, h, scale, start = _header(data, path)
    channels = 3 if kind == b"PF" else 1
    dtype = np.dtype("<f4") if scale < 0 else np.dtype(">f4")
    n = w * h * channels
    body = data[start:]
    if len(body) < 4 * n:
        raise VoxwalkError(f"{path}: truncated PFM ({len(body)} bytes of pixel data, expected {4 * n})")
    arr = np.frombuffer(body[: 4 * n], dtype=dtype).astype(np.float32)
    arr = arr.reshape((h, w, channels) if channels == 3 else (h, w))
    return np.ascontiguousarray(np.flipud(arr))
