"""Upper-body posture -> joint angles, and the centre-of-mass compensation of paper IV-A.

The pattern generator treats the robot as one mass point whose position relative to the waist
is taken from the initial posture q_i (CoM c_i). When the upper body moves (waist twist, arms
folded or stretched), the real CoM moves by ``c_err = c(q_i with the upper body q_u) - c_i``;
translating the waist horizontally by ``-c_err`` (z ignored) puts the CoM back where the
pattern expects it. ``c_err`` is computed with Pinocchio in the waist frame, so it rotates
with the waist yaw.
"""

from __future__ import annotations

import math

import numpy as np

from ..robot.model import RobotModel
from .pattern import UpperBody


class UpperBodyMap:
    """:class:`UpperBody` -> {q index: angle} for the robot config's joint roles and tables."""

    def __init__(self, model: RobotModel, gaze_on_path: bool = False):
        cfg = model.cfg
        self.m = model
        self.gaze_on_path = gaze_on_path
        legs = set(cfg.joints.left_leg) | set(cfg.joints.right_leg)
        self.standard = {j: a for j, a in cfg.standard_posture.items() if j not in legs}
        self.folded = dict(cfg.folded_arms)
        arm_joints = set(cfg.joints.left_arm) | set(cfg.joints.right_arm)
        self.upper_joints = sorted(arm_joints | {cfg.joints.waist_yaw, cfg.joints.waist_pitch,
                                                 cfg.joints.neck_pitch, cfg.joints.neck_yaw})
        self.idx = {j: model.idx_q(j) for j in self.upper_joints}
        self.lo = {j: float(model.model.lowerPositionLimit[i]) for j, i in self.idx.items()}
        self.hi = {j: float(model.model.upperPositionLimit[i]) for j, i in self.idx.items()}
        self.roles = cfg.joints

    def angles(self, up: UpperBody) -> dict[str, float]:
        """Joint name -> angle [rad] of the upper body."""
        out = {j: self.standard.get(j, 0.0) for j in self.upper_joints}
        for j, a in self.folded.items():
            if j in out:
                out[j] = out[j] + (a - out[j]) * up.fold
        out[self.roles.waist_yaw] = out[self.roles.waist_yaw] + up.torso_yaw_rad
        out[self.roles.waist_pitch] = out[self.roles.waist_pitch] + up.torso_pitch_rad
        out[self.roles.neck_pitch] = out[self.roles.neck_pitch] + up.neck_pitch_rad
        if self.gaze_on_path:
            out[self.roles.neck_yaw] = out[self.roles.neck_yaw] - up.torso_yaw_rad
        for j, a in up.extra.items():
            out[j] = out.get(j, 0.0) + a
        return {j: min(max(a, self.lo[j]), self.hi[j]) for j, a in out.items()}

    def q_indices(self, up: UpperBody) -> dict[int, float]:
        return {self.idx[j]: a for j, a in self.angles(up).items()}


class CoMCompensator:
    """c_err of an upper-body posture relative to the initial posture (waist frame, metres)."""

    def __init__(self, model: RobotModel, upper_map: UpperBodyMap, q_initial: np.ndarray | None = None):
        self.m = model
        self.map = upper_map
        q = model.standard_q() if q_initial is None else np.array(q_initial, float)
        q[:3] = 0.0
        q[3:7] = [0, 0, 0, 1]
        self.q_i = q
        self.c_i = model.com(q)        # CoM of the initial posture in the waist frame
        self._cache: dict[tuple, np.ndarray] = {}

    @property
    def com_in_waist_m(self) -> np.ndarray:
        """(3,) CoM of the initial posture in the waist frame."""
        return self.c_i.copy()

    def c_err(self, up: UpperBody) -> np.ndarray:
        """(3,) CoM deviation caused by the upper body (waist frame; z kept for reporting)."""
        ang = self.map.angles(up)
        key = tuple(round(a, 4) for a in ang.values())
        if key not in self._cache:
            q = self.q_i.copy()
            for j, a in ang.items():
                q[self.map.idx[j]] = a
            self._cache[key] = self.m.com(q) - self.c_i
            if len(self._cache) > 20000:
                self._cache.clear()
        return self._cache[key].copy()

    def waist_xy(self, com_xy_m: np.ndarray, waist_yaw_rad: float, up: UpperBody, compensate: bool) -> np.ndarray:
        """Waist position (2,) that puts the robot's CoM at ``com_xy_m``: subtract the rotated
        CoM offset of the initial posture and, with ``compensate``, also c_err (z ignored)."""
        off = self.c_i[:2].copy()
        if compensate:
            off = off + self.c_err(up)[:2]
        c, s = math.cos(waist_yaw_rad), math.sin(waist_yaw_rad)
        return np.asarray(com_xy_m)[:2] - np.array([c * off[0] - s * off[1], s * off[0] + c * off[1]])
