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
a failed capture never leaves a half-written dataset under the final name; a lock beside the
folder refuses a second writer (:mod:`voxwalk.formats.outdir`).
"""

from __future__ import annotations

import contextlib
import re
import shutil
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import VoxwalkError
from .atomic import atomic_write_image, atomic_write_json, read_json
from .outdir import check_out, commit_folder, make_partial, output_lock
from .pfm import pfm_info, read_pfm, write_pfm

FORMAT = "voxwalk-dataset"
VERSION = 1
CAMERAS = ("left", "right", "top")


def frame_name(index: int) -> str:
    return f"{index:06d}"


def is_dataset(path: str | Path) -> bool:
    return (Path(path) / "dataset.json").is_file()


MAX_FRAMES = 100_000      # frames in one dataset (six-digit frame names)
MAX_IMAGE_SIDE_PX = 20_000
_CAMERA_NAME = re.compile(r"^[a-z][a-z0-9_]{0,31}$")  # a folder name: no path can leave the dataset


def checked_matrix(value: Any, shape: tuple[int, int], where: str) -> np.ndarray:
    """A finite float matrix of ``shape`` or a one-line VoxwalkError naming ``where``."""
    rows, cols = shape
    ok = (isinstance(value, list) and len(value) == rows
          and all(isinstance(r, list) and len(r) == cols for r in value)
          and all(isinstance(v, (int, float)) and not isinstance(v, bool) for r in value for v in r))
    if ok:
        m = np.asarray(value, dtype=np.float64)
        ok = bool(np.all(np.isfinite(m)))
    if not ok:
        raise VoxwalkError(f"{where}: expected a finite {rows}x{cols} matrix of numbers")
    return m


def _transform(value: Any, where: str) -> np.ndarray:
    T = checked_matrix(value, (4, 4), where)
    if not np.allclose(T[3], (0, 0, 0, 1)) or abs(abs(np.linalg.det(T[:3, :3])) - 1) > 1e-3:
        raise VoxwalkError(f"{where}: expected a rigid 4x4 transform (rotation, translation, last row 0 0 0 1)")
    return T


def png_size(path: Path) -> tuple[int, int]:
    """(width, height) from a PNG's IHDR chunk, without decoding the image."""
    try:
        with open(path, "rb") as f:
            head = f.read(24)
    except FileNotFoundError:
        raise VoxwalkError(f"{path}: missing image") from None
    except OSError as e:
        raise VoxwalkError(f"{path}: cannot read image ({e.strerror})") from None
    if len(head) < 24 or head[:8] != b"\x89PNG\r\n\x1a\n" or head[12:16] != b"IHDR":
        raise VoxwalkError(f"{path}: not a PNG image")
    return int.from_bytes(head[16:20], "big"), int.from_bytes(head[20:24], "big")


class Dataset:
    """Read access to a dataset folder, validated up front (before any stage writes anything):
    dataset.json, every camera of rig.json (finite K with positive focal lengths, image size,
    rigid rig_from_cam; the stereo stage adds a non-zero baseline) and every frame of frames.json (unique integer
    indices, finite rigid poses of every camera). :meth:`check_files` checks the images' and
    depth maps' sizes against the rig without decoding them; every accessor checks what it
    returns."""

    def __init__(self, root: str | Path):
        self.root = Path(root)
        meta_path = self.root / "dataset.json"
        if not meta_path.is_file():
            raise VoxwalkError(f"{self.root}: not a voxwalk dataset (no dataset.json)")
        self.meta = self._json(meta_path)
        if not isinstance(self.meta, dict):
            raise VoxwalkError(f"{meta_path}: expected a JSON object, got {type(self.meta).__name__}")
        if self.meta.get("format") != FORMAT:
            raise VoxwalkError(f"{meta_path}: format: expected {FORMAT!r}, got {self.meta.get('format')!r}")
        if self.meta.get("version") != VERSION or isinstance(self.meta.get("version"), bool):
            raise VoxwalkError(f"{meta_path}: version: expected {VERSION}, got {self.meta.get('version')!r}")
        n = self.meta.get("num_frames")
        if isinstance(n, bool) or not isinstance(n, int) or not 1 <= n <= MAX_FRAMES:
            raise VoxwalkError(f"{meta_path}: num_frames: expected an integer in [1, {MAX_FRAMES}], got {n!r}")
        cams = self.meta.get("cameras", list(CAMERAS))
        if (not isinstance(cams, list) or not cams or len(set(map(str, cams))) != len(cams)
                or not all(isinstance(c, str) and _CAMERA_NAME.match(c) for c in cams)
                or "left" not in cams or "right" not in cams):
            raise VoxwalkError(f"{meta_path}: cameras: expected a list of unique camera names (lower-case folder "
                               f"names) with 'left' and 'right', got {cams!r}")
        self.cameras = tuple(cams)
        self.rig = self._json(self.root / "rig.json")
        self._check_rig()
        self.frames = self._json(self.root / "frames.json")
        self._check_frames(n)

    def _check_rig(self) -> None:
        where = self.root / "rig.json"
        if not isinstance(self.rig, dict) or not isinstance(self.rig.get("cameras"), dict):
            raise VoxwalkError(f"{where}: expected an object with a 'cameras' mapping")
        for cam in self.cameras:
            c = self.rig["cameras"].get(cam)
            w = f"{where}: cameras.{cam}"
            if not isinstance(c, dict):
                raise VoxwalkError(f"{w}: missing (dataset.json lists camera {cam!r})")
            K = checked_matrix(c.get("K"), (3, 3), f"{w}.K")
            if not (K[0, 0] > 0 and K[1, 1] > 0):
                raise VoxwalkError(f"{w}.K: expected positive focal lengths fx, fy [px], got {K[0, 0]:g}, {K[1, 1]:g}")
            if not np.allclose(K[2], (0, 0, 1)) or K[1, 0] != 0:
                raise VoxwalkError(f"{w}.K: expected a camera matrix [[fx,s,cx],[0,fy,cy],[0,0,1]]")
            for key in ("width_px", "height_px"):
                v = c.get(key)
                if isinstance(v, bool) or not isinstance(v, int) or not 1 <= v <= MAX_IMAGE_SIDE_PX:
                    raise VoxwalkError(f"{w}.{key}: expected an integer in [1, {MAX_IMAGE_SIDE_PX}], got {v!r}")
            d = c.get("distortion", [0.0] * 5)
            if (not isinstance(d, list) or len(d) not in (4, 5, 8, 12, 14)
                    or not all(isinstance(x, (int, float)) and not isinstance(x, bool) and np.isfinite(x) for x in d)):
                raise VoxwalkError(f"{w}.distortion: expected 4, 5, 8, 12 or 14 finite numbers (OpenCV), got {d!r}")
            _transform(c.get("rig_from_cam"), f"{w}.rig_from_cam")
        # the baseline is checked by the stereo stage (voxwalk.stereo.pipeline.rig_geometry): a depth-only
        # dataset for mapping may have all cameras at one place

    def _check_frames(self, n: int) -> None:
        where = self.root / "frames.json"
        if not isinstance(self.frames, list) or len(self.frames) != n:
            got = f"{len(self.frames)} entries" if isinstance(self.frames, list) else type(self.frames).__name__
            raise VoxwalkError(f"{where}: expected a list of {n} frames (dataset.json num_frames), got {got}")
        seen: dict[int, int] = {}
        for k, f in enumerate(self.frames):
            w = f"{where}: frames[{k}]"
            if not isinstance(f, dict):
                raise VoxwalkError(f"{w}: expected an object, got {type(f).__name__}")
            idx = f.get("index")
            if isinstance(idx, bool) or not isinstance(idx, int) or not 0 <= idx <= 999_999:
                raise VoxwalkError(f"{w}.index: expected an integer in [0, 999999], got {idx!r}")
            if idx in seen:
                raise VoxwalkError(f"{w}.index: expected unique frame indices, {idx} is also frames[{seen[idx]}]")
            seen[idx] = k
            stamp = f.get("stamp_s", 0.0)
            if isinstance(stamp, bool) or not isinstance(stamp, (int, float)) or not np.isfinite(stamp):
                raise VoxwalkError(f"{w}.stamp_s: expected a finite number [s], got {stamp!r}")
            if "world_from_rig" in f:
                _transform(f["world_from_rig"], f"{w}.world_from_rig")
            poses = f.get("world_from_cam")
            if not isinstance(poses, dict):
                raise VoxwalkError(f"{w}.world_from_cam: expected a mapping camera -> 4x4")
            for cam in self.cameras:
                if cam not in poses:
                    raise VoxwalkError(f"{where}: frame {k} has no world_from_cam.{cam} pose")
                _transform(poses[cam], f"{w}.world_from_cam.{cam}")

    def check_files(self, cameras: tuple[str, ...] | list[str] = ("left", "right"), depth: bool = False,
                    frames: list[int] | None = None) -> None:
        """Every image of ``cameras`` (and the left depth) exists and has the rig's size."""
        for i in range(len(self)) if frames is None else frames:
            for cam in cameras:
                if cam not in self.cameras:
                    raise VoxwalkError(f"{self.root / 'dataset.json'}: cameras: no {cam!r} camera")
                p = self.image_path(i, cam)
                size = png_size(p)
                if size != self.image_size(cam):
                    raise VoxwalkError(f"{p}: expected the {self.image_size(cam)[0]}x{self.image_size(cam)[1]} px "
                                       f"of rig.json's {cam} camera, got {size[0]}x{size[1]}")
            if depth:
                self.check_depth_file(self.depth_path(i))

    def check_depth_file(self, p: Path) -> None:
        """A left-camera depth PFM: present, complete, of the rig's left image size."""
        if not p.is_file():
            raise VoxwalkError(f"{p}: missing depth image")
        w, h, ch, complete = pfm_info(p)
        W, H = self.image_size("left")
        if (w, h) != (W, H):
            raise VoxwalkError(f"{p}: expected a {W}x{H} depth image (the dataset's left camera), got {w}x{h}")
        if ch != 1:
            raise VoxwalkError(f"{p}: expected a one-channel (Pf) depth image, got {ch} channels")
        if not complete:
            raise VoxwalkError(f"{p}: truncated PFM")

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
        w, h = self.image_size(camera)
        if img.shape[:2] != (h, w):
            raise VoxwalkError(f"{path}: expected the {w}x{h} px of rig.json's {camera} camera, "
                               f"got {img.shape[1]}x{img.shape[0]}")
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
        check_out(self.root, overwrite=True)  # writable parent
        self._lock = contextlib.ExitStack()
        self._lock.enter_context(output_lock(self.root))  # a second capture into the same folder is refused
        try:
            self.tmp = make_partial(self.root)
            self.rig_json = rig_json
            self.meta = dict(meta or {})
            self.frames: list[dict] = []
            for cam in CAMERAS:
                (self.tmp / cam).mkdir()
            (self.tmp / "depth").mkdir()
        except BaseException:
            self._cleanup()
            raise

    def _cleanup(self) -> None:
        tmp = getattr(self, "tmp", None)
        if tmp is not None and tmp.exists():
            shutil.rmtree(tmp, ignore_errors=True)
        self._lock.close()

    def __enter__(self) -> "DatasetWriter":
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        self._cleanup()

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
        commit_folder(self.tmp, self.root)
        return self.root
