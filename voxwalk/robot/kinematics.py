"""Leg kinematics of a robot model: the one leg IK, the joint limits, the reach and the knee torque.

Used by the posture envelope (:mod:`voxwalk.robot.posture`, static stances tabulated for the
planner) and by the walker (:class:`voxwalk.walking.ik.LegIK`, every control tick), so that both
read the same legs, limits and knees. Each leg is the 6-joint chain of its role in the robot config
(hip to ankle) ending at its sole frame; the knee is the config's ``left_knee`` / ``right_knee``
role. A leg is solved by damped Gauss-Newton on the SE(3) error ``log6(world_from_sole^-1 *
target)`` (in the sole frame) with the frame Jacobian in the local frame; :class:`IKSettings`
holds the only numbers that differ between the two users.

A :class:`Kinematics` owns its Pinocchio ``Data``: two users never share one.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..geometry import GRAVITY_M_S2
from .model import RobotModel

SIDES = ("left", "right")


@dataclass(frozen=True)
class IKSettings:
    """Stopping rule and step of the leg IK."""

    tol_m: float            # converged when the sole position error is below this [m] ...
    tol_rad: float          # ... and its orientation error below this [rad]
    max_iter: int           # Gauss-Newton iterations per leg
    damping: float          # Levenberg damping of J^T J
    max_dq_rad: float | None = None   # clip every joint's step to +-this [rad] (None = no clip)
    clamp_to_limits: bool = False      # keep the leg joints inside their URDF limits


# static stances of the envelope: 0.5 mm / 1 mrad, free to leave the limits (then judged by them)
STANCE_IK = IKSettings(tol_m=5e-4, tol_rad=1e-3, max_iter=40, damping=1e-6, max_dq_rad=0.3)
# the walker, warm-started every tick: 1 um, inside the limits
TRACKING_IK = IKSettings(tol_m=1e-6, tol_rad=1e-6, max_iter=20, damping=1e-8, clamp_to_limits=True)


@dataclass(frozen=True)
class Leg:
    side: str
    joints: tuple[str, ...]   # hip to ankle
    knee: str
    sole_frame: str
    frame_id: int
    iq: np.ndarray            # (6,) indices of the joints in q
    iv: np.ndarray            # (6,) indices of the joints in v
    lo: np.ndarray            # (6,) URDF lower limits [rad]
    hi: np.ndarray            # (6,) URDF upper limits [rad]


@dataclass(frozen=True)
class LegSolution:
    err_m: float      # remaining sole position error [m]
    err_rad: float    # remaining sole orientation error [rad]
    iterations: int   # Gauss-Newton steps taken
    converged: bool   # err_m < tol_m and err_rad < tol_rad


class Kinematics:
    """Legs, limits, reach and knee torque of one robot model."""

    def __init__(self, robot: RobotModel):
        import pinocchio as pin

        self.pin = pin
        self.robot = robot
        self.model = robot.model
        self.data = self.model.createData()
        j = robot.cfg.joints
        self.legs = {s: self._leg(s, getattr(j, f"{s}_leg"), getattr(j, f"{s}_knee"),
                                  getattr(robot.cfg, f"{s}_sole_frame")) for s in SIDES}
        self.lo = self.model.lowerPositionLimit.copy()
        self.hi = self.model.upperPositionLimit.copy()
        self.checked_q = sorted({robot.idx_q(n) for n in j.all_joints()})
        # the standard stance: base offset from the feet centre, soles' lateral positions
        self.q_std = robot.standard_q()
        self.base_x_m = float(self.q_std[0])
        self.standard_waist_height_m = float(self.q_std[2])
        self.sole_y_m = {s: float(robot.frame_pose(self.q_std, self.legs[s].sole_frame)[1, 3]) for s in SIDES}

    def _leg(self, side: str, joints, knee: str, frame: str) -> Leg:
        m = self.robot
        iq = np.array([m.idx_q(n) for n in joints])
        return Leg(side, tuple(joints), knee, frame, self.model.getFrameId(frame), iq,
                   np.array([m.idx_v(n) for n in joints]), self.model.lowerPositionLimit[iq].copy(),
                   self.model.upperPositionLimit[iq].copy())

    # --- inverse kinematics --------------------------------------------------------------
    def sole_error(self, q: np.ndarray, leg: Leg, target) -> np.ndarray:
        """(6,) ``log6(world_from_sole^-1 * target)`` at ``q`` (translation first, sole frame)."""
        pin = self.pin
        pin.forwardKinematics(self.model, self.data, q)
        pin.updateFramePlacement(self.model, self.data, leg.frame_id)
        return pin.log6(self.data.oMf[leg.frame_id].actInv(target)).vector

    def solve_leg(self, q: np.ndarray, leg: Leg, target, s: IKSettings) -> LegSolution:
        """Move ``leg``'s joints in ``q`` (in place) so that its sole reaches ``target``
        (a ``pin.SE3`` world_from_sole); the other joints and the base stay."""
        pin, eye = self.pin, np.eye(len(leg.iv))
        its = 0
        for _ in range(s.max_iter):
            err = self.sole_error(q, leg, target)
            if np.linalg.norm(err[:3]) < s.tol_m and np.linalg.norm(err[3:]) < s.tol_rad:
                break
            J = pin.computeFrameJacobian(self.model, self.data, q, leg.frame_id, pin.ReferenceFrame.LOCAL)[:, leg.iv]
            dq = np.linalg.solve(J.T @ J + s.damping * eye, J.T @ err)
            if s.max_dq_rad is not None:
                dq = np.clip(dq, -s.max_dq_rad, s.max_dq_rad)
            q[leg.iq] = q[leg.iq] + dq
            if s.clamp_to_limits:
                q[leg.iq] = np.clip(q[leg.iq], leg.lo, leg.hi)
            its += 1
        err = self.sole_error(q, leg, target)
        e_m, e_rad = float(np.linalg.norm(err[:3])), float(np.linalg.norm(err[3:]))
        return LegSolution(e_m, e_rad, its, e_m < s.tol_m and e_rad < s.tol_rad)

    def stance(self, q_upper: np.ndarray, waist_height_m: float, step_length_m: float = 0.0,
               settings: IKSettings = STANCE_IK) -> tuple[np.ndarray, bool]:
        """Configuration with the upper body of ``q_upper``, the base upright above the feet
        centre (the standard offset) at ``waist_height_m``, the soles flat on z = 0 at their
        standard lateral positions, the left one ``step_length_m / 2`` ahead; and whether both
        legs converged."""
        q = np.array(q_upper, dtype=np.float64)
        q[0], q[1], q[2] = self.base_x_m, 0.0, waist_height_m
        q[3:7] = [0, 0, 0, 1]
        ok = True
        for side, dx in (("left", step_length_m / 2), ("right", -step_length_m / 2)):
            target = self.pin.SE3(np.eye(3), np.array([dx, self.sole_y_m[side], 0.0]))
            ok &= self.solve_leg(q, self.legs[side], target, settings).converged
        return q, ok

    # --- limits and reach ----------------------------------------------------------------
    def joint_at_q(self, i: int) -> str:
        """Name of the joint whose coordinate is ``q[i]``."""
        jid = next(k for k in range(1, self.model.njoints) if self.model.joints[k].idx_q == i)
        return self.model.names[jid]

    def within_limits(self, q: np.ndarray, margin_rad: float) -> str | None:
        """None if every role joint is inside its limits less the margin, else the first offender."""
        for i in self.checked_q:
            if q[i] < self.lo[i] + margin_rad - 1e-9 or q[i] > self.hi[i] - margin_rad + 1e-9:
                return self.joint_at_q(i)
        return None

    def legs_at_limit(self, q: np.ndarray, tol_rad: float = 1e-4) -> list[str]:
        """The leg joints (left leg, then right, hip to ankle) within ``tol_rad`` of a URDF limit."""
        return [name for leg in self.legs.values() for name, i, lo, hi in zip(leg.joints, leg.iq, leg.lo, leg.hi)
                if min(q[i] - lo, hi - q[i]) < tol_rad]

    def max_step_length_m(self, waist_height_m: float, margin_rad: float, search_max_m: float,
                          resolution_m: float = 0.005) -> float:
        """Reach: the longest step (feet apart along x, standard upper body) whose stance keeps
        both legs' IK inside the joint limits less ``margin_rad`` (bisection to ``resolution_m``)."""
        lo, hi = 0.0, search_max_m
        q, ok = self.stance(self.q_std, waist_height_m)
        if not ok or self.within_limits(q, margin_rad):
            return 0.0
        while hi - lo > resolution_m:
            mid = 0.5 * (lo + hi)
            q, ok = self.stance(self.q_std, waist_height_m, mid)
            if ok and self.within_limits(q, margin_rad) is None:
                lo = mid
            else:
                hi = mid
        return lo

    # --- knee torque ---------------------------------------------------------------------
    def knee_torque_nm(self, q: np.ndarray, support: str = "left") -> float:
        """Static torque at the support knee with the other foot in the air: the moment of the
        weight of everything above the knee (the whole robot less the shank and foot) about the
        knee axis."""
        pin, model, data = self.pin, self.model, self.data
        jk = model.getJointId(self.legs[support].knee)
        sub = {jk}
        for j in range(jk + 1, model.njoints):  # Pinocchio orders joints depth-first
            if model.parents[j] in sub:
                sub.add(j)
        pin.forwardKinematics(model, data, q)
        m_up, mc = 0.0, np.zeros(3)
        for j in range(1, model.njoints):
            if j in sub:
                continue
            inertia = model.inertias[j]
            m_up += inertia.mass
            mc += inertia.mass * np.asarray(data.oMi[j].act(inertia.lever))
        c_up = mc / m_up
        pin.computeJointJacobians(model, data, q)
        J = pin.getJointJacobian(model, data, jk, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
        axis = np.asarray(J[3:, model.joints[jk].idx_v])
        axis = axis / np.linalg.norm(axis)
        p_k = np.asarray(data.oMi[jk].translation)
        g = np.array([0.0, 0.0, -GRAVITY_M_S2])
        return float(abs(axis @ np.cross(c_up - p_k, m_up * g)))

    def knee_limit_nm(self, side: str = "left") -> float:
        """Effort limit of the ``side`` knee [N*m]."""
        jk = self.model.getJointId(self.legs[side].knee)
        return float(self.model.effortLimit[self.model.joints[jk].idx_v])
