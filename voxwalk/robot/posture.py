"""Posing the robot for a walking posture and measuring its body.

A *posture* is what the step planner chooses per step (paper IV-B): the waist (base/pelvis)
height above the floor, the waist twist (torso yaw), the torso pitch and the arm posture
(``standard`` or ``folded``, the robot config's ``standard_posture`` / ``folded_arms`` tables).
:class:`PostureModel` turns a posture into a joint configuration (legs by the leg IK of
:mod:`voxwalk.robot.kinematics`, soles flat on the floor under the hips as in the standard
posture) and measures, from Pinocchio forward kinematics and the vertices of the URDF's collision
geometry:

* the axis-aligned bounds of the whole body in the world frame (height = top above the floor,
  width = extent along y, the walking axis being +x),
* the camera (rig) height, for view-direction control (eq. 8-10),
* the static knee torque in single support (the upper body held by one knee),
* whether every joint stays inside its limits (less a margin).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ..errors import ConfigError, VoxwalkError
from .config import RobotConfig
from .kinematics import STANCE_IK, Kinematics
from .tables import EnvelopeConfig


@dataclass(frozen=True)
class Posture:
    waist_height_m: float
    torso_yaw_rad: float = 0.0
    torso_pitch_rad: float | None = None   # None = the standard posture's torso pitch
    arms: str = "standard"                  # 'standard' | 'folded'
    step_length_m: float = 0.0              # feet apart along x (left ahead), 0 = side by side
    fold: float | None = None               # arm fold share 0..1 between standard and folded (None: from arms)


@dataclass(frozen=True)
class Bounds:
    """World-frame bounds of a posed robot (feet centre at the origin, floor at z = 0)."""

    x_min_m: float
    x_max_m: float
    y_min_m: float
    y_max_m: float
    z_min_m: float
    z_max_m: float
    camera_height_m: float

    @property
    def height_m(self) -> float:
        return self.z_max_m

    @property
    def width_m(self) -> float:
        """Width the planner needs: twice the body's largest lateral reach from the path (the
        feet centre), since it keeps the path in the middle of the free span. A twisted torso is
        not symmetric (Talos at 1 rad twist: y -0.30..+0.45 m), so this is more than the span."""
        return 2.0 * max(-self.y_min_m, self.y_max_m)

    @property
    def y_span_m(self) -> float:
        """The body's y extent, y_max - y_min."""
        return self.y_max_m - self.y_min_m


def local_points(geom) -> np.ndarray:
    """(N, 3) points spanning a collision geometry in its own frame (mesh vertices, box corners,
    cylinder rims)."""
    name = type(geom).__name__
    if hasattr(geom, "vertices") and callable(geom.vertices):
        v = np.asarray(geom.vertices(), dtype=np.float64)
        if v.ndim == 2 and v.shape[1] == 3 and len(v):
            return v
    corners = np.array([[i, j, k] for i in (-1, 1) for j in (-1, 1) for k in (-1, 1)], dtype=np.float64)
    if name == "Box":
        return corners * np.asarray(geom.halfSide, dtype=np.float64)
    if name in ("Cylinder", "Capsule", "Cone"):
        r, hl = float(geom.radius), float(geom.halfLength)
        a = np.linspace(0, 2 * np.pi, 24, endpoint=False)
        ring = np.stack([r * np.cos(a), r * np.sin(a)], 1)
        ext = hl + (r if name == "Capsule" else 0.0)
        return np.concatenate([np.c_[ring, np.full(len(a), -ext)], np.c_[ring, np.full(len(a), ext)]])
    if name == "Sphere":
        return corners * float(geom.radius)
    raise VoxwalkError(f"collision geometry {name}: no bounds known for this shape")


class PostureModel:
    """Poses a robot (legs by IK, upper body from the config tables) and measures its bounds.
    Owns its robot model, kinematics and their Pinocchio ``Data``."""

    def __init__(self, cfg: RobotConfig, env_cfg: EnvelopeConfig = EnvelopeConfig()):
        import pinocchio as pin

        from .model import load_model

        self.pin = pin
        self.cfg = cfg
        self.env_cfg = env_cfg
        self.robot = load_model(cfg)
        self.kin = Kinematics(self.robot)
        self.model = self.robot.model
        self.data = self.kin.data
        self.geom_model = self.robot.collision_model
        self.geom_data = self.geom_model.createData()
        self._pts = [local_points(g.geometry) for g in self.geom_model.geometryObjects]
        j = cfg.joints
        for name in (j.waist_yaw, j.waist_pitch, *j.left_leg, *j.right_leg):
            if not self.model.existJointName(name):
                raise ConfigError(f"{cfg.source or cfg.name}: joint role {name!r} not in the URDF")
        self.q_std = self.kin.q_std
        self.lo, self.hi = self.kin.lo, self.kin.hi
        self.legs = {s: list(leg.joints) for s, leg in self.kin.legs.items()}
        self.sole = {s: leg.sole_frame for s, leg in self.kin.legs.items()}
        self.knee = {s: leg.knee for s, leg in self.kin.legs.items()}
        self.base_x_m = self.kin.base_x_m
        self.std_waist_height_m = self.kin.standard_waist_height_m
        self.sole_y = dict(self.kin.sole_y_m)
        self.std_torso_pitch_rad = float(self.q_std[self.robot.idx_q(j.waist_pitch)])

    # --- posing ------------------------------------------------------------------------
    def upper_body(self, q: np.ndarray, p: Posture) -> np.ndarray:
        j = self.cfg.joints
        q = q.copy()
        q[self.robot.idx_q(j.waist_yaw)] = p.torso_yaw_rad
        q[self.robot.idx_q(j.waist_pitch)] = (self.std_torso_pitch_rad if p.torso_pitch_rad is None
                                               else p.torso_pitch_rad)
        if p.fold is not None:  # part way, joint by joint, as the walker blends them (walking.compensation)
            if not 0.0 <= p.fold <= 1.0:
                raise VoxwalkError(f"fold: expected a share in [0, 1], got {p.fold!r}")
            q = self.robot.set_joints(q, {j: float(q[self.robot.idx_q(j)]) + (a - float(q[self.robot.idx_q(j)])) * p.fold
                                          for j, a in self.cfg.folded_arms.items()})
        elif p.arms == "folded":
            q = self.robot.set_joints(q, dict(self.cfg.folded_arms))
        elif p.arms != "standard":
            raise VoxwalkError(f"arms: expected 'standard' or 'folded', got {p.arms!r}")
        return q

    def pose(self, p: Posture, iters: int = STANCE_IK.max_iter) -> tuple[np.ndarray, bool]:
        """Configuration for ``p`` (base upright above the feet centre at ``waist_height_m``,
        soles flat at z = 0, left foot ``step_length_m/2`` ahead) and whether the leg IK
        converged (sole pose error < 0.5 mm / 1 mrad)."""
        settings = STANCE_IK if iters == STANCE_IK.max_iter else replace(STANCE_IK, max_iter=iters)
        return self.kin.stance(self.upper_body(self.q_std, p), p.waist_height_m, p.step_length_m, settings)

    # --- measuring ---------------------------------------------------------------------
    def world_points(self, q: np.ndarray) -> np.ndarray:
        """(N, 3) world positions of all collision-geometry points at ``q``."""
        pin = self.pin
        pin.forwardKinematics(self.model, self.data, q)
        pin.updateGeometryPlacements(self.model, self.data, self.geom_model, self.geom_data)
        out = []
        for k, pts in enumerate(self._pts):
            M = self.geom_data.oMg[k]
            out.append(pts @ np.asarray(M.rotation).T + np.asarray(M.translation))
        return np.concatenate(out)

    def bounds(self, q: np.ndarray) -> Bounds:
        pts = self.world_points(q)
        lo, hi = pts.min(0), pts.max(0)
        cam = float(self.robot.world_from_rig(q)[2, 3])
        return Bounds(*(float(v) for v in (lo[0], hi[0], lo[1], hi[1], lo[2], hi[2])), camera_height_m=cam)

    def within_limits(self, q: np.ndarray, margin_rad: float | None = None) -> str | None:
        """None if every role joint is inside its limits less the margin, else the first offender."""
        return self.kin.within_limits(q, self.env_cfg.joint_margin_rad if margin_rad is None else margin_rad)

    def knee_torque_nm(self, q: np.ndarray, support: str = "left") -> float:
        """Static single-support torque at the ``support`` knee (:meth:`Kinematics.knee_torque_nm`)."""
        return self.kin.knee_torque_nm(q, support)

    def knee_limit_nm(self) -> float:
        return self.kin.knee_limit_nm("left")

    def max_step_length_m(self, waist_height_m: float) -> float:
        """Longest step (feet apart along x) that keeps both legs' IK inside the joint limits
        less the margin at this waist height (bisection, 5 mm)."""
        return self.kin.max_step_length_m(waist_height_m, self.env_cfg.joint_margin_rad,
                                          self.env_cfg.max_step_search_m)
