"""``voxwalk capture``: render the head rig along a path into a dataset folder.

Paths (``trajectory``):

* ``straight``: the robot stands at positions from ``start_xy_m`` to ``end_xy_m`` facing +x in its
  standard posture, the neck pitched by the view-direction control of eq. (8)-(10) (or
  ``neck_pitch_deg``); the rig pose comes from the robot's kinematics (Pinocchio).
* ``circle``: the robot stands on a circle of ``radius_m`` around ``center_m`` every ``step_deg``,
  facing the centre, the neck pitched to look at it (the paper's Fig. 7).
* ``random``: seeded free views looking at ``center_m`` from about ``radius_m`` (calibration).
* ``scene``: the scene's own default (its ``trajectory`` block).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np
import yaml

from .. import __version__
from ..config import check, field, to_dict, write_config
from ..errors import VoxwalkError
from ..formats.atomic import atomic_write_json
from ..formats.dataset import CAMERAS, DatasetWriter
from ..geometry import invert, look_at, make_transform, rot_x, rot_z, view_pitch_rad
from ..robot.config import RobotConfig
from ..scene import SceneConfig, Trajectory, circle_views
from .limits import MAX_CAPTURE_FRAMES

NOISE_SEED_STRIDE = 1000  # separates per-frame noise streams


@dataclass(frozen=True)
class CaptureConfig:
    trajectory: Literal["scene", "straight", "circle", "random"] = field("scene", "camera path kind")
    frames: int | None = field(None, f"number of frames, 1 to {MAX_CAPTURE_FRAMES} (null = the scene's)")
    start_xy_m: tuple[float, float] | None = field(None, "straight: first position [m] (null = scene's)")
    end_xy_m: tuple[float, float] | None = field(None, "straight: last position [m] (null = scene's)")
    neck_pitch_deg: float | None = field(None, "neck pitch [deg], positive looks down (null = eq. 8-10)")
    view_height_m: float | None = field(None, "H of eq. (8): height the view must cover [m] (null = robot's head top)")
    noise_std: float = field(0.0, "Gaussian image noise [grey levels, 0-255]")
    seed: int = field(0, "seed of image noise and random views")
    near_m: float = field(0.05, "renderer near plane [m]")
    far_m: float = field(40.0, "renderer far plane [m]")
    renderer: Literal["raycast", "tiny"] = field("raycast", "raycast (Open3D/Embree ray casting: fast, exact depth) "
                                                 "or tiny (PyBullet's TinyRenderer, the reference)")
    random_yaw_jitter_deg: float = field(30.0, "random: azimuth spread around -x of the target [deg]")
    random_elevation_jitter_deg: float = field(20.0, "random: elevation spread [deg]")
    random_roll_jitter_deg: float = field(15.0, "random: camera roll spread [deg]")
    random_distance_jitter: float = field(0.25, "random: relative spread of the distance")

    def __post_init__(self):
        check(self.frames is None or self.frames >= 1, "frames", "at least 1 frame", self.frames)
        check(self.frames is None or self.frames <= MAX_CAPTURE_FRAMES, "frames", f"at most {MAX_CAPTURE_FRAMES} frames",
              self.frames)
        check(0 <= self.noise_std <= 255, "noise_std", "a noise level in [0, 255] grey levels", self.noise_std)
        check(0 <= self.seed < 2**32, "seed", "a seed in [0, 2^32)", self.seed)
        check(0 < self.near_m < self.far_m, "near_m", "0 < near_m < far_m", (self.near_m, self.far_m))
        check(self.far_m <= 1e4, "far_m", "a far plane of at most 10 km", self.far_m)
        check(self.neck_pitch_deg is None or abs(self.neck_pitch_deg) <= 90, "neck_pitch_deg",
              "a pitch in [-90, 90] degrees", self.neck_pitch_deg)
        check(self.view_height_m is None or 0 < self.view_height_m <= 100, "view_height_m",
              "a height in (0, 100] m", self.view_height_m)
        for k in ("random_yaw_jitter_deg", "random_elevation_jitter_deg", "random_roll_jitter_deg"):
            check(0 <= getattr(self, k) <= 180, k, "an angle in [0, 180] degrees", getattr(self, k))
        check(0 <= self.random_distance_jitter < 1, "random_distance_jitter", "a fraction in [0, 1)",
              self.random_distance_jitter)


def _trajectory(scene: SceneConfig, cfg: CaptureConfig) -> Trajectory:
    t = scene.trajectory
    kind = t.kind if cfg.trajectory == "scene" else cfg.trajectory
    return Trajectory(kind=kind, start_xy_m=cfg.start_xy_m or t.start_xy_m, end_xy_m=cfg.end_xy_m or t.end_xy_m,
                      center_m=t.center_m, radius_m=t.radius_m, step_deg=t.step_deg,
                      frames=cfg.frames or t.frames, pitch_down_deg=t.pitch_down_deg)


def rig_poses(scene: SceneConfig, robot: RobotConfig, cfg: CaptureConfig) -> list[np.ndarray]:
    """``world_from_rig`` of every frame."""
    from ..robot.envelope import PostureModel
    from ..robot.model import load_model

    traj = _trajectory(scene, cfg)
    model = load_model(robot)
    neck = robot.joints.neck_pitch
    if traj.kind == "straight":
        if cfg.neck_pitch_deg is not None or traj.pitch_down_deg is not None:
            pitch = math.radians(cfg.neck_pitch_deg if cfg.neck_pitch_deg is not None else traj.pitch_down_deg)
        else:
            q0 = model.standard_q()
            cam_h = model.world_from_rig(q0)[2, 3]
            H = cfg.view_height_m or PostureModel(robot).bounds(q0).height_m  # top of the head
            pitch, _ = view_pitch_rad(H, cam_h, robot.rig.camera.vfov_rad)
        q = model.standard_q({neck: pitch})
        base_from_rig = model.world_from_rig(q)
        (x0, y0), (x1, y1) = traj.start_xy_m, traj.end_xy_m
        n = traj.frames
        out = []
        for k in range(n):
            s = 0.0 if n == 1 else k / (n - 1)
            x, y = x0 + s * (x1 - x0), y0 + s * (y1 - y0)
            out.append(make_transform(rot_z(scene.start_yaw_rad), (x, y, 0.0)) @ base_from_rig)
        return out
    if traj.kind == "circle":
        q0 = model.standard_q()
        cam = model.world_from_rig(q0)
        out = []
        for pos, heading in circle_views(traj.center_m, traj.radius_m, traj.step_deg):
            dist = traj.radius_m - cam[0, 3]
            pitch = math.atan2(cam[2, 3] - traj.center_m[2], dist) if cfg.neck_pitch_deg is None \
                else math.radians(cfg.neck_pitch_deg)
            q = model.standard_q({neck: pitch})
            out.append(make_transform(rot_z(heading), (pos[0], pos[1], 0.0)) @ model.world_from_rig(q))
        return out
    if traj.kind == "random":
        rng = np.random.default_rng(cfg.seed)
        c = np.asarray(traj.center_m, dtype=np.float64)
        rig_from_left = invert(robot.rig.rig_from_cam("left"))
        out = []
        for _ in range(traj.frames):
            az = math.pi + math.radians(rng.uniform(-1, 1) * cfg.random_yaw_jitter_deg)
            el = math.radians(rng.uniform(-1, 1) * cfg.random_elevation_jitter_deg)
            d = traj.radius_m * (1 + rng.uniform(-1, 1) * cfg.random_distance_jitter)
            eye = c + d * np.array([math.cos(el) * math.cos(az), math.cos(el) * math.sin(az), math.sin(el)])
            target = c + rng.normal(0, 0.05, 3)
            w_from_cam = look_at(eye, target)
            roll = math.radians(rng.uniform(-1, 1) * cfg.random_roll_jitter_deg)
            w_from_cam = w_from_cam @ make_transform(rot_z(roll), (0, 0, 0))  # roll about the optical axis
            out.append(w_from_cam @ rig_from_left)
        return out
    raise VoxwalkError(f"trajectory: unknown kind {traj.kind!r}")


PREVIEW_MAX_DEPTH_M = 12.0  # colour scale of the depth panel


def preview_image(images: dict[str, np.ndarray], depth_m: np.ndarray) -> np.ndarray:
    """uint8 RGB contact sheet of one frame at half size: left | right / top | depth (turbo,
    red = near, white = no surface)."""
    import cv2

    def rgb(g):
        return np.repeat(g[:, :, None], 3, axis=2) if g.ndim == 2 else g

    d = np.where(np.isfinite(depth_m), np.clip(depth_m / PREVIEW_MAX_DEPTH_M, 0, 1), 1.0)
    dep = cv2.applyColorMap((255 * (1 - d)).astype(np.uint8), cv2.COLORMAP_TURBO)[:, :, ::-1]
    dep[~np.isfinite(depth_m)] = 255
    top = np.hstack([rgb(images["left"]), rgb(images["right"])])
    bottom = np.hstack([rgb(images["top"]), dep])
    sheet = np.vstack([top, bottom])
    return cv2.resize(sheet, (sheet.shape[1] // 2, sheet.shape[0] // 2), interpolation=cv2.INTER_AREA)


def capture_dataset(scene: SceneConfig, robot: RobotConfig, cfg: CaptureConfig, out_dir: str | Path,
                    overwrite: bool = False, progress: bool = True) -> Path:
    """Render every frame's left, right and top images (8-bit grey, like the paper's cameras)
    and the left camera's exact depth."""
    import cv2
    from tqdm import tqdm

    from .. import sim  # noqa: F401  (PyBullet only from here on)
    from ..sim.camera import RenderSettings, render_view
    from ..sim.world import build_world

    out_dir = Path(out_dir)
    poses = rig_poses(scene, robot, cfg)
    rig = robot.rig
    settings = RenderSettings(near_m=cfg.near_m, far_m=cfg.far_m, renderer=cfg.renderer)
    meta = {"scene": scene.name, "robot": robot.name, "trajectory": _trajectory(scene, cfg).kind,
            "created_by": f"voxwalk {__version__}"}
    t0 = time.perf_counter()
    with DatasetWriter(out_dir, rig.to_json(), meta, overwrite=overwrite) as writer:
        world = build_world(scene)
        t_built = time.perf_counter()
        try:
            for i, w_from_rig in enumerate(tqdm(poses, desc="capture", unit="frame", disable=not progress)):
                images, w_from_cam, depth = {}, {}, None
                for cam in CAMERAS:
                    T = w_from_rig @ rig.rig_from_cam(cam)
                    rgb, z = render_view(world.client_id, rig.camera, T, settings)
                    grey = cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY)
                    if cfg.noise_std > 0:
                        rng = np.random.default_rng(cfg.seed * NOISE_SEED_STRIDE + i * len(CAMERAS) + CAMERAS.index(cam))
                        grey = np.clip(grey + rng.normal(0.0, cfg.noise_std, grey.shape), 0, 255).astype(np.uint8)
                    images[cam], w_from_cam[cam] = grey, T
                    if cam == "left":
                        depth = z
                writer.add_frame(images, depth, w_from_rig, w_from_cam, stamp_s=float(i))
                if i == 0:
                    from ..formats.atomic import atomic_write_image

                    atomic_write_image(writer.path("preview.png"), preview_image(images, depth))
        finally:
            world.close()
        elapsed = time.perf_counter() - t0
        loop_s = time.perf_counter() - t_built
        from ..formats.atomic import atomic_write_text

        atomic_write_text(writer.path("scene.yaml"), yaml.safe_dump(to_dict(scene), sort_keys=False))
        write_config(cfg, writer.path("config.yaml"))
        atomic_write_json(writer.path("summary.json"), {
            "num_frames": len(poses), "elapsed_s": elapsed, "frames_per_s": len(poses) / max(elapsed, 1e-9),
            "world_build_s": t_built - t0, "frames_per_s_after_build": len(poses) / max(loop_s, 1e-9),
            "image_size_px": [rig.camera.width_px, rig.camera.height_px], "cameras": list(CAMERAS),
            "renderer": cfg.renderer,
            "baseline_m": rig.baseline_m, "top_offset_m": rig.top_offset_m})
        writer.commit()
    return out_dir
