"""The voxwalk dataset folder (written by ``voxwalk capture``, read by stereo and map).

Layout (documented in ``datasets/README.md``)::

    DATASET/
      dataset.json       {"format": "voxwalk-dataset", "version": 1, "num_frames": N, ...}
      rig.json           intrinsics K (3x3, px), image size, distortion, rig_from_cam (4x4)
      frames.json        per frame: index, stamp_s, world_from_rig, world_from_cam{left,right,top}
      left/000000.png    8-bit grey images of each camera (RGB also accepted by the reader)
      right/000000.png
      top/000000.png
      depth/000000.pfm   float32 z-depth [m] of the left camera, inf = no surface
      scene.yaml         the scene description (exact geometry for evaluation), if simulated
      config.yaml        the resolved capture config

A dataset is written into a temporary sibling folder and renamed into place when complete, so
a failed capture never leaves a half-written dataset under the final name.
"""

from __future__ import annotations

import os
import shutil
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import VoxwalkError
from .atomic import current_umask, atomic_write_image, atomic_write_json, read_json
from .pfm import read_pfm, write_pfm

FORMAT = "voxwalk-dataset"
VERSION = 1
CAMERAS = ("left", "right", "top")


def frame_name(index: int) -> str:
    return f"{index:06d}"


def is_dataset(path: str | Path) -> bool:
    return (Path(path) / "dataset.json").is_file()


class Dataset:
    """Read access to a dataset folder; every accessor checks what it returns."""

    def __init__(self, root: str | Path):
        self.root = Path(root)
        meta_path = self.root / "dataset.json"
        if not meta_path.is_file():
            raise VoxwalkError(f"{self.root}: not a voxwalk dataset (no dataset.json)")
        self.meta = self._json(meta_path)
        if self.meta.get("format") != FORMAT:
            raise VoxwalkError(f"{meta_path}: format: expected {FORMAT!r}, got {self.meta.get('format')!r}")
        if self.meta.get("version") != VERSION:
            raise VoxwalkError(f"{meta_path}: version: expected {VERSION}, got {self.meta.get('version')!r}")
        self.rig = self._json(self.root / "rig.json")
        self.frames = self._json(self.root / "frames.json")
        if not isinstance(self.frames, list) or len(self.frames) != self.meta.get("num_frames"):
            raise VoxwalkError(f"{self.root / 'frames.json'}: expected a list of {self.meta.get('num_frames')} frames")
        self.cameras = tuple(self.meta.get("cameras", CAMERAS))

    @staticmethod
    def _json(path: Path) -> Any:
        return read_json(path, "dataset file")

    def __len__(self) -> int:
        return len(self.frames)

    def _frame(self, i: int) -> dict:
        if not 0 <= i < len(self.frames):
            raise VoxwalkError(f"{self.root}: frame {i} out of range 0..{len(self.frames) - 1}")
        return self.frames[i]

    def K(self, camera: str = "left") -> np.ndarray:
        return np.asarray(self.rig["cameras"][camera]["K"], dtype=np.float64)

    def image_size(self, camera: str = "left") -> tuple[int, int]:
        c = self.rig["cameras"][camera]
        return int(c["width_px"]), int(c["height_px"])

    def rig_from_cam(self, camera: str) -> np.ndarray:
        return np.asarray(self.rig["cameras"][camera]["rig_from_cam"], dtype=np.float64)

    def world_from_cam(self, i: int, camera: str = "left") -> np.ndarray:
        f = self._frame(i)
        pose = f.get("world_from_cam", {}).get(camera)
        if pose is None:
            raise VoxwalkError(f"{self.root / 'frames.json'}: frame {i} has no world_from_cam.{camera} pose")
        T = np.asarray(pose, dtype=np.float64)
        if T.shape != (4, 4) or not np.all(np.isfinite(T)):
            raise VoxwalkError(f"{self.root / 'frames.json'}: frame {i}: world_from_cam.{camera} is not a finite 4x4")
        return T

    def image_path(self, i: int, camera: str) -> Path:
        return self.root / camera / f"{frame_name(self._frame(i)['index'])}.png"

    def image(self, i: int, camera: str = "left", grey: bool = True) -> np.ndarray:
        """uint8 (H, W) grey, or (H, W, 3) RGB with ``grey=False``."""
        import cv2

        path = self.image_path(i, camera)
        img = cv2.imread(str(path), cv2.IMREAD_GRAYSCALE if grey else cv2.IMREAD_COLOR)
        if img is None:
            raise VoxwalkError(f"{path}: missing or unreadable image")
        return img if grey else img[:, :, ::-1].copy()

    def depth_path(self, i: int) -> Path:
        return self.root / "depth" / f"{frame_name(self._frame(i)['index'])}.pfm"

    def depth(self, i: int) -> np.ndarray:
        """float32 (H, W) ground-truth z-depth [m] of the left camera, inf where no surface."""
        d = read_pfm(self.depth_path(i))
        w, h = self.image_size("left")
        if d.shape != (h, w):
            raise VoxwalkError(f"{self.depth_path(i)}: expected a {w}x{h} depth image, got {d.shape[1]}x{d.shape[0]}")
        return d

    def scene(self):
        """The scene description the dataset was rendered from, or None."""
        path = self.root / "scene.yaml"
        if not path.is_file():
            return None
        from ..scene import load_scene

        return load_scene(path)


class DatasetWriter:
    """Write a dataset into a temporary sibling folder; :meth:`commit` renames it into place.

    Use as a context manager: on an exception the temporary folder is removed and nothing
    appears under ``root``.
    """

    def __init__(self, root: str | Path, rig_json: dict, meta: dict | None = None, overwrite: bool = False):
        self.root = Path(root)
        if self.root.exists():
            if not self.root.is_dir():
                raise VoxwalkError(f"{self.root}: exists and is not a folder")
            if any(self.root.iterdir()) and not overwrite:
                what = "another dataset" if is_dataset(self.root) else "files"
                raise VoxwalkError(f"{self.root}: already holds {what}; pass --overwrite to replace it")
        self.root.parent.mkdir(parents=True, exist_ok=True)
        self.tmp = Path(tempfile.mkdtemp(prefix=f".{self.root.name}.partial-", dir=self.root.parent))
        os.chmod(self.tmp, 0o777 & ~current_umask())
        self.rig_json = rig_json
        self.meta = dict(meta or {})
        self.frames: list[dict] = []
        for cam in CAMERAS:
            (self.tmp / cam).mkdir()
        (self.tmp / "depth").mkdir()

    def __enter__(self) -> "DatasetWriter":
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc_type is not None or self.tmp.exists():
            shutil.rmtree(self.tmp, ignore_errors=True)

    def path(self, rel: str) -> Path:
        return self.tmp / rel

    def add_frame(self, images: dict[str, np.ndarray], depth_m: np.ndarray, world_from_rig: np.ndarray,
                  world_from_cam: dict[str, np.ndarray], stamp_s: float = 0.0, extra: dict | None = None) -> int:
        i = len(self.frames)
        name = frame_name(i)
        for cam, img in images.items():
            atomic_write_image(self.tmp / cam / f"{name}.png", img)
        write_pfm(self.tmp / "depth" / f"{name}.pfm", depth_m.astype(np.float32))
        rec = {"index": i, "stamp_s": float(stamp_s), "world_from_rig": np.asarray(world_from_rig).tolist(),
               "world_from_cam": {c: np.asarray(T).tolist() for c, T in world_from_cam.items()}}
        if extra:
            rec.update(extra)
        self.frames.append(rec)
        return i

    def commit(self) -> Path:
        atomic_write_json(self.tmp / "rig.json", self.rig_json)
        atomic_write_json(self.tmp / "frames.json", self.frames)
        meta = {"format": FORMAT, "version": VERSION, "num_frames": len(self.frames), "cameras": list(CAMERAS),
                "depth": "z-depth of the left camera [m], float32 PFM, inf = no surface",
                "world_frame": "x forward, y left, z up [m]", "camera_frame": "OpenCV: x right, y down, z forward"}
        meta.update(self.meta)
        atomic_write_json(self.tmp / "dataset.json", meta)
        if self.root.exists():
            old = Path(tempfile.mkdtemp(prefix=f".{self.root.name}.old-", dir=self.root.parent))
            old.rmdir()
            self.root.rename(old)
            self.tmp.rename(self.root)
            shutil.rmtree(old, ignore_errors=True)
        else:
            self.tmp.rename(self.root)
        return self.root
