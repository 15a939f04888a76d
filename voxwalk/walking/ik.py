"""Lower body by inverse kinematics (Pinocchio): waist pose + sole poses -> leg joint angles.

Each leg is a 6-joint chain from the waist (free-flyer base) to its sole frame; it is solved by
the one leg IK of :mod:`voxwalk.robot.kinematics` (damped Gauss-Newton on the SE(3) error
``log6(world_from_sole^-1 * target)``, kept inside the joint limits), warm-started from the
previous tick. The whole-body posture is the
lower body merged with the planned upper body (waist twist, arms, neck), as in Fig. 8.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from ..errors import VoxwalkError
from ..robot.kinematics import TRACKING_IK, Kinematics
from ..robot.model import RobotModel


def pose_xyz_yaw(xyz_m, yaw_rad: float, roll_rad: float = 0.0, pitch_rad: float = 0.0) -> np.ndarray:
    """4x4 world_from_frame with R = Rz(yaw) Ry(pitch) Rx(roll)."""
    cy, sy = math.cos(yaw_rad), math.sin(yaw_rad)
    cp, sp = math.cos(pitch_rad), math.sin(pitch_rad)
    cr, sr = math.cos(roll_rad), math.sin(roll_rad)
    Rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    Ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    Rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    T = np.eye(4)
    T[:3, :3] = Rz @ Ry @ Rx
    T[:3, 3] = xyz_m
    return T


def _quat_xyzw(R: np.ndarray) -> np.ndarray:
    import pinocchio as pin

    q = pin.Quaternion(R)
    return np.array([q.x, q.y, q.z, q.w])


@dataclass
class IKResult:
    q: np.ndarray
    err_m: float      # worst sole position error [m]
    err_rad: float    # worst sole orientation error [rad]
    iterations: int


class LegIK:
    """Solve both legs for given waist and sole targets (the leg IK of
    :mod:`voxwalk.robot.kinematics` with the walker's settings, on its own Pinocchio ``Data``)."""

    def __init__(self, model: RobotModel, max_iter: int = TRACKING_IK.max_iter, tol_m: float = TRACKING_IK.tol_m,
                 damping: float = TRACKING_IK.damping):
        import pinocchio as pin

        self.pin = pin
        self.m = model
        self.kin = Kinematics(model)
        self.settings = replace(TRACKING_IK, max_iter=max_iter, tol_m=tol_m, tol_rad=tol_m, damping=damping)

    def solve(self, q_seed: np.ndarray, world_from_waist: np.ndarray, world_from_left: np.ndarray,
              world_from_right: np.ndarray, joints: dict[int, float] | None = None) -> IKResult:
        """``joints``: q index -> angle for the upper body (merged before solving)."""
        nq = self.m.model.nq
        q = np.array(q_seed, dtype=np.float64)
        if q.shape != (nq,):
            raise ValueError(f"LegIK.solve: expected q of shape ({nq},), got {q.shape}")
        q[:3] = world_from_waist[:3, 3]
        q[3:7] = _quat_xyzw(world_from_waist[:3, :3])
        if joints:
            for i, a in joints.items():
                q[i] = a
        worst_m, worst_rad, its = 0.0, 0.0, 0
        for side, target in (("left", world_from_left), ("right", world_from_right)):
            T = self.pin.SE3(target[:3, :3].copy(), target[:3, 3].copy())
            sol = self.kin.solve_leg(q, self.kin.legs[side], T, self.settings)
            worst_m, worst_rad = max(worst_m, sol.err_m), max(worst_rad, sol.err_rad)
            its += sol.iterations
        return IKResult(q, worst_m, worst_rad, its)

    def check(self, res: IKResult, where: str, tol_m: float = 1e-3) -> None:
        if res.err_m > tol_m:
            raise VoxwalkError(f"{where}: the feet cannot reach their targets (IK error {res.err_m * 1000:.1f} mm): "
                               "step too long or waist too low/high")
