"""Lower body by inverse kinematics (Pinocchio): waist pose + sole poses -> leg joint angles.

Each leg is a 6-joint chain from the waist (free-flyer base) to its sole frame; it is solved by
damped Gauss-Newton on the SE(3) error ``log6(world_from_sole^-1 * target)`` with the frame
Jacobian in the local frame, warm-started from the previous tick. The whole-body posture is the
lower body merged with the planned upper body (waist twist, arms, neck), as in Fig. 8.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import VoxwalkError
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
    """Solve both legs for given waist and sole targets."""

    def __init__(self, model: RobotModel, max_iter: int = 20, tol_m: float = 1e-6, damping: float = 1e-8):
        import pinocchio as pin

        self.pin = pin
        self.m = model
        cfg = model.cfg
        self.max_iter, self.tol, self.damping = max_iter, tol_m, damping
        self.legs = []
        for names, frame in ((cfg.joints.left_leg, cfg.left_sole_frame), (cfg.joints.right_leg, cfg.right_sole_frame)):
            iq = np.array([model.idx_q(j) for j in names])
            iv = np.array([model.idx_v(j) for j in names])
            jid = [model.model.getJointId(j) for j in names]
            lo = model.model.lowerPositionLimit[iq]
            hi = model.model.upperPositionLimit[iq]
            self.legs.append((iq, iv, model.model.getFrameId(frame), lo, hi, names))
        self._data = model.model.createData()

    def solve(self, q_seed: np.ndarray, world_from_waist: np.ndarray, world_from_left: np.ndarray,
              world_from_right: np.ndarray, joints: dict[int, float] | None = None) -> IKResult:
        """``joints``: q index -> angle for the upper body (merged before solving)."""
        pin, model, data = self.pin, self.m.model, self._data
        q = np.array(q_seed, dtype=np.float64)
        if q.shape != (model.nq,):
            raise ValueError(f"LegIK.solve: expected q of shape ({model.nq},), got {q.shape}")
        q[:3] = world_from_waist[:3, 3]
        q[3:7] = _quat_xyzw(world_from_waist[:3, :3])
        if joints:
            for i, a in joints.items():
                q[i] = a
        worst_m, worst_rad, its = 0.0, 0.0, 0
        for (iq, iv, fid, lo, hi, names), target in zip(self.legs, (world_from_left, world_from_right)):
            T = pin.SE3(target[:3, :3].copy(), target[:3, 3].copy())
            for it in range(self.max_iter):
                pin.forwardKinematics(model, data, q)
                pin.updateFramePlacement(model, data, fid)
                err = pin.log6(data.oMf[fid].actInv(T)).vector
                if np.linalg.norm(err[:3]) < self.tol and np.linalg.norm(err[3:]) < self.tol:
                    break
                J = pin.computeFrameJacobian(model, data, q, fid, pin.ReferenceFrame.LOCAL)[:, iv]
                dq = np.linalg.solve(J.T @ J + self.damping * np.eye(6), J.T @ err)
                q[iq] = np.clip(q[iq] + dq, lo, hi)
                its += 1
            pin.forwardKinematics(model, data, q)
            pin.updateFramePlacement(model, data, fid)
            err = pin.log6(data.oMf[fid].actInv(T)).vector
            worst_m = max(worst_m, float(np.linalg.norm(err[:3])))
            worst_rad = max(worst_rad, float(np.linalg.norm(err[3:])))
        return IKResult(q, worst_m, worst_rad, its)

    def check(self, res: IKResult, where: str, tol_m: float = 1e-3) -> None:
        if res.err_m > tol_m:
            raise VoxwalkError(f"{where}: the feet cannot reach their targets (IK error {res.err_m * 1000:.1f} mm): "
                               "step too long or waist too low/high")
