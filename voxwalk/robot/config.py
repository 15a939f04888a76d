"""Robot configs: ``configs/robots/<name>.yaml`` -> a frozen :class:`RobotConfig`.

The robot is data, not code: the URDF (resolved from an installed package, no network), the
joint roles the later stages need by name, the standard and folded postures, and the head camera
rig. See ``configs/robots/talos.yaml`` for a documented example.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..config import check, field, from_dict, load_yaml
from ..errors import ConfigError
from ..geometry import BODY_FROM_CAM_ROT, intrinsics, make_transform, rpy_matrix

CONFIG_DIR = Path(__file__).resolve().parents[2] / "configs"


@dataclass(frozen=True)
class CameraSpec:
    width_px: int = field(616, "image width [px]")
    height_px: int = field(472, "image height [px]")
    vfov_deg: float = field(25.4, "vertical field of view [deg]")

    def __post_init__(self):
        check(self.width_px > 0, "width_px", "a positive integer", self.width_px)
        check(self.height_px > 0, "height_px", "a positive integer", self.height_px)
        check(0.0 < self.vfov_deg < 180.0, "vfov_deg", "a field of view in (0, 180) degrees", self.vfov_deg)

    @property
    def vfov_rad(self) -> float:
        return math.radians(self.vfov_deg)

    @property
    def K(self) -> np.ndarray:
        return intrinsics(self.width_px, self.height_px, self.vfov_rad)


@dataclass(frozen=True)
class RigConfig:
    """A trinocular head rig (paper III-A): left (reference), right ``baseline_m`` to its right,
    top ``top_offset_m`` above the left camera. The rig frame has body axes (x forward, y left,
    z up) with its origin at the left camera's centre; it is mounted on ``parent_link`` at
    ``xyz_m`` / ``rpy_rad``."""

    camera: CameraSpec = field(CameraSpec(), "intrinsics shared by the three cameras")
    baseline_m: float = field(0.144, "horizontal baseline left -> right [m]")
    top_offset_m: float = field(0.070, "vertical offset left -> top camera [m] (0 = binocular)")
    parent_link: str = field("head_2_link", "robot link the rig is fixed to")
    xyz_m: tuple[float, float, float] = field((0.066, 0.072, 0.1982), "rig origin in the parent link [m]")
    rpy_rad: tuple[float, float, float] = field((0.0, 0.0, 0.0), "rig orientation in the parent link [rad]")

    def __post_init__(self):
        check(self.baseline_m > 0.0, "baseline_m", "a positive baseline in metres", self.baseline_m)
        check(self.top_offset_m >= 0.0, "top_offset_m", "a non-negative offset in metres", self.top_offset_m)

    def rig_from_cam(self, camera: str) -> np.ndarray:
        """4x4 pose of camera ``left``/``right``/``top`` (OpenCV axes) in the rig frame."""
        offsets = {"left": (0.0, 0.0, 0.0), "right": (0.0, -self.baseline_m, 0.0),
                   "top": (0.0, 0.0, self.top_offset_m)}
        if camera not in offsets:
            raise ConfigError(f"camera: expected one of left, right, top, got {camera!r}")
        return make_transform(BODY_FROM_CAM_ROT, offsets[camera])

    def parent_from_rig(self) -> np.ndarray:
        return make_transform(rpy_matrix(*self.rpy_rad), self.xyz_m)

    def to_json(self) -> dict:
        """The rig calibration as written into datasets (see datasets/README.md)."""
        K = self.camera.K
        cams = {}
        for name in ("left", "right", "top"):
            cams[name] = {
                "K": K.tolist(),
                "width_px": self.camera.width_px,
                "height_px": self.camera.height_px,
                "distortion": [0.0] * 5,
                "rig_from_cam": self.rig_from_cam(name).tolist(),
            }
        return {"reference": "left", "baseline_m": self.baseline_m, "top_offset_m": self.top_offset_m,
                "vfov_deg": self.camera.vfov_deg, "cameras": cams}


@dataclass(frozen=True)
class JointRoles:
    waist_yaw: str = field("torso_1_joint", "torso yaw (waist twist)")
    waist_pitch: str = field("torso_2_joint", "torso pitch")
    neck_pitch: str = field("head_1_joint", "neck pitch (view direction)")
    neck_yaw: str = field("head_2_joint", "neck yaw")
    left_leg: tuple[str, ...] = field(tuple(f"leg_left_{i}_joint" for i in range(1, 7)), "hip to ankle")
    right_leg: tuple[str, ...] = field(tuple(f"leg_right_{i}_joint" for i in range(1, 7)), "hip to ankle")
    left_knee: str = field("leg_left_4_joint", "left knee (one of left_leg): its torque bounds the lowest waist")
    right_knee: str = field("leg_right_4_joint", "right knee (one of right_leg)")
    left_arm: tuple[str, ...] = field(tuple(f"arm_left_{i}_joint" for i in range(1, 8)), "shoulder to wrist")
    right_arm: tuple[str, ...] = field(tuple(f"arm_right_{i}_joint" for i in range(1, 8)), "shoulder to wrist")

    def __post_init__(self):
        for leg in ("left_leg", "right_leg"):
            check(len(getattr(self, leg)) == 6, leg, "6 joint names (hip yaw/roll/pitch, knee, ankle pitch/roll)")
        for side in ("left", "right"):
            check(getattr(self, f"{side}_knee") in getattr(self, f"{side}_leg"), f"{side}_knee",
                  f"one of {side}_leg", getattr(self, f"{side}_knee"))

    def all_joints(self) -> list[str]:
        return [self.waist_yaw, self.waist_pitch, self.neck_pitch, self.neck_yaw, *self.left_leg,
                *self.right_leg, *self.left_arm, *self.right_arm]


@dataclass(frozen=True)
class RobotConfig:
    name: str = field("talos", "robot name")
    urdf: str = field("example-robot-data://robots/talos_data/robots/talos_reduced.urdf",
                      "URDF: 'PACKAGE://path' inside an installed package's share folder, or a file path")
    base_link: str = field("base_link", "floating base link (the waist)")
    left_sole_frame: str = field("left_sole_link", "frame on the left sole, z up")
    right_sole_frame: str = field("right_sole_link", "frame on the right sole, z up")
    foot_length_m: float = field(0.20, "sole length [m] (support polygon)")
    foot_width_m: float = field(0.10, "sole width [m] (support polygon)")
    joints: JointRoles = field(JointRoles(), "joint roles by name")
    standard_posture: dict[str, float] = field(dict, "joint angles [rad] of the standard walking posture")
    folded_arms: dict[str, float] = field(dict, "arm joint angles [rad] with the arms folded")
    rig: RigConfig = field(RigConfig(), "head camera rig")
    source: str = field("", "file this config came from (filled in by the loader)")

    def __post_init__(self):
        check(bool(self.name), "name", "a non-empty robot name")
        check(self.foot_length_m > 0 and self.foot_width_m > 0, "foot_length_m", "positive foot dimensions")


def robot_config_path(name_or_path: str | Path) -> Path:
    """``talos`` -> ``configs/robots/talos.yaml``; a path is used as it is."""
    p = Path(name_or_path)
    if p.suffix in (".yaml", ".yml") or p.exists():
        if not p.is_file():
            raise ConfigError(f"{p}: no such robot config file")
        return p
    cand = CONFIG_DIR / "robots" / f"{name_or_path}.yaml"
    if not cand.is_file():
        known = sorted(q.stem for q in (CONFIG_DIR / "robots").glob("*.yaml"))
        raise ConfigError(f"unknown robot {str(name_or_path)!r}; available: {', '.join(known)} (or a YAML path)")
    return cand


def load_robot(name_or_path: str | Path = "talos") -> RobotConfig:
    path = robot_config_path(name_or_path)
    data = load_yaml(path)
    data.setdefault("source", str(path))
    cfg = from_dict(RobotConfig, data, source=str(path))
    return cfg
