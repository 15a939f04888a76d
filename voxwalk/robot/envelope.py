"""The robot's posture envelope: its height and width for a walking posture, from the model.

A *posture* here is what the step planner chooses per step (paper IV-B): the waist (base/pelvis)
height above the floor, the waist twist (torso yaw), the torso pitch and the arm posture
(``standard`` or ``folded``, the robot config's ``standard_posture`` / ``folded_arms`` tables).
:class:`PostureModel` turns a posture into a joint configuration (legs by numerical inverse
kinematics with the soles flat on the floor under the hips, as in the standard posture) and
measures, from Pinocchio forward kinematics and the vertices of the URDF's collision geometry:

* the axis-aligned bounds of the whole body in the world frame (height = top above the floor,
  width = extent along y, the walking axis being +x),
* the camera (rig) height, for view-direction control (eq. 8-10),
* the static knee torque in single support (the upper body held by one knee),
* whether every joint stays inside its limits (less a margin).

:func:`compute_envelope` tabulates these over a grid of waist heights and width postures and
derives the standard walking posture, the narrowest achievable width, the lowest safe waist
height (joint limits and the knee-torque margin) and the longest step the joint ranges allow at
each waist height. :func:`robot_envelope` caches the result per robot (in memory and as JSON under
``$VOXWALK_CACHE``, default ``<tmp>/voxwalk-cache``). :func:`envelope_from_numbers` builds the same
:class:`Envelope` from a YAML of numbers, for robots without a URDF here (HRP-2, the paper's robot).
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import tempfile
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from ..config import check, field, from_dict, load_yaml, to_dict
from ..errors import ConfigError, VoxwalkError
from .config import RobotConfig, load_robot, robot_config_path

ENVELOPE_VERSION = 7
ARMS = ("standard", "folded")


@dataclass(frozen=True)
class EnvelopeConfig:
    joint_margin_rad: float = field(0.05, "stay this far inside every joint limit [rad]")
    knee_torque_fraction: float = field(0.8, "single-support static knee torque allowed, as a fraction of the "
                                              "knee's effort limit (the rest is left for dynamics)")
    waist_step_m: float = field(0.01, "waist-height grid spacing of the tables [m]")
    waist_search_min_m: float = field(0.45, "lowest waist height tried when searching the safe limit [m]")
    torso_yaw_samples: int = field(15, "number of waist-twist values tabulated from 0 to max_torso_yaw_rad")
    max_torso_yaw_rad: float | None = field(None, "largest waist twist used to narrow the body [rad]; "
                                                  "null = joint limit less joint_margin_rad")
    min_step_length_m: float = field(0.05, "a waist height is unsafe if the joint ranges allow no longer step [m]")
    max_step_search_m: float = field(0.8, "longest step length tried [m]")

    def __post_init__(self):
        check(self.joint_margin_rad >= 0, "joint_margin_rad", "a non-negative angle in radians", self.joint_margin_rad)
        check(0 < self.knee_torque_fraction <= 1, "knee_torque_fraction", "a fraction in (0, 1]",
              self.knee_torque_fraction)
        check(0 < self.waist_step_m <= 0.1, "waist_step_m", "a spacing in (0, 0.1] m", self.waist_step_m)
        check(self.waist_search_min_m > 0, "waist_search_min_m", "a positive height in metres", self.waist_search_min_m)
        check(self.torso_yaw_samples >= 2, "torso_yaw_samples", "at least 2 samples", self.torso_yaw_samples)
        check(self.max_torso_yaw_rad is None or self.max_torso_yaw_rad >= 0, "max_torso_yaw_rad",
              "null or a non-negative angle in radians", self.max_torso_yaw_rad)
        check(self.min_step_length_m > 0, "min_step_length_m", "a positive length in metres", self.min_step_length_m)


@dataclass(frozen=True)
class Posture:
    waist_height_m: float
    torso_yaw_rad: float = 0.0
    torso_pitch_rad: float | None = None   # None = the standard posture's torso pitch
    arms: str = "standard"                  # 'standard' | 'folded'
    step_length_m: float = 0.0              # feet apart along x (left ahead), 0 = side by side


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


# --- the Pinocchio side -------------------------------------------------------------------

def _local_points(geom) -> np.ndarray:
    """(N, 3) points spanning a collision geometry in its own frame (mesh vertices, box corners,
    cylinder rims)."""
    name = type(geom).__name__
    if hasattr(geom, "vertices") and callable(geom.vertices):
        v = np.asarray(geom.vertices(), dtype=np.float64)
        if v.ndim == 2 and v.shape[1] == 3 and len(v):
            return v
    if name == "Box":
        h = np.asarray(geom.halfSide, dtype=np.float64)
        s = np.array([[i, j, k] for i in (-1, 1) for j in (-1, 1) for k in (-1, 1)], dtype=np.float64)
        return s * h
    if name in ("Cylinder", "Capsule", "Cone"):
        r, hl = float(geom.radius), float(geom.halfLength)
        a = np.linspace(0, 2 * np.pi, 24, endpoint=False)
        ring = np.stack([r * np.cos(a), r * np.sin(a)], 1)
        ext = hl + (r if name == "Capsule" else 0.0)
        return np.concatenate([np.c_[ring, np.full(len(a), -ext)], np.c_[ring, np.full(len(a), ext)]])
    if name == "Sphere":
        r = float(geom.radius)
        return np.array([[i * r, j * r, k * r] for i in (-1, 1) for j in (-1, 1) for k in (-1, 1)])
    raise VoxwalkError(f"collision geometry {name}: no bounds known for this shape")


class PostureModel:
    """Poses a robot (legs by IK, upper body from the config tables) and measures its bounds."""

    def __init__(self, cfg: RobotConfig, env_cfg: EnvelopeConfig = EnvelopeConfig()):
        import pinocchio as pin

        from .model import load_model

        self.pin = pin
        self.cfg = cfg
        self.env_cfg = env_cfg
        self.robot = load_model(cfg)
        self.model = self.robot.model
        self.data = self.model.createData()
        self.geom_model = self.robot.collision_model
        self.geom_data = self.geom_model.createData()
        pts = [_local_points(g.geometry) for g in self.geom_model.geometryObjects]
        self._pts = pts
        j = cfg.joints
        for name in (j.waist_yaw, j.waist_pitch, *j.left_leg, *j.right_leg):
            if not self.model.existJointName(name):
                raise ConfigError(f"{cfg.source or cfg.name}: joint role {name!r} not in the URDF")
        self.q_std = self.robot.standard_q()
        self.lo = self.model.lowerPositionLimit.copy()
        self.hi = self.model.upperPositionLimit.copy()
        self.legs = {"left": list(j.left_leg), "right": list(j.right_leg)}
        self.sole = {"left": cfg.left_sole_frame, "right": cfg.right_sole_frame}
        self.leg_q = {s: [self.robot.idx_q(n) for n in self.legs[s]] for s in self.legs}
        self.leg_v = {s: [self.robot.idx_v(n) for n in self.legs[s]] for s in self.legs}
        self.knee = {s: self.legs[s][3] for s in self.legs}
        self.checked_q = sorted({self.robot.idx_q(n) for n in j.all_joints()})
        # standard geometry: base offset from the feet centre, sole positions
        self.base_x_m = float(self.q_std[0])
        self.std_waist_height_m = float(self.q_std[2])
        self.sole_y = {s: float(self.robot.frame_pose(self.q_std, self.sole[s])[1, 3]) for s in self.sole}
        self.std_torso_pitch_rad = float(self.q_std[self.robot.idx_q(j.waist_pitch)])

    # --- posing ------------------------------------------------------------------------
    def upper_body(self, q: np.ndarray, p: Posture) -> np.ndarray:
        j = self.cfg.joints
        q = q.copy()
        q[self.robot.idx_q(j.waist_yaw)] = p.torso_yaw_rad
        q[self.robot.idx_q(j.waist_pitch)] = (self.std_torso_pitch_rad if p.torso_pitch_rad is None
                                               else p.torso_pitch_rad)
        if p.arms == "folded":
            q = self.robot.set_joints(q, dict(self.cfg.folded_arms))
        elif p.arms != "standard":
            raise VoxwalkError(f"arms: expected 'standard' or 'folded', got {p.arms!r}")
        return q

    def pose(self, p: Posture, iters: int = 40) -> tuple[np.ndarray, bool]:
        """Configuration for ``p`` (base upright above the feet centre at ``waist_height_m``,
        soles flat at z = 0, left foot ``step_length_m/2`` ahead) and whether the leg IK
        converged (sole pose error < 0.5 mm / 1 mrad)."""
        pin = self.pin
        q = self.upper_body(self.q_std, p)
        q[0], q[1], q[2] = self.base_x_m, 0.0, p.waist_height_m
        q[3:7] = [0, 0, 0, 1]
        ok = True
        for side, dx in (("left", p.step_length_m / 2), ("right", -p.step_length_m / 2)):
            target = pin.SE3(np.eye(3), np.array([dx, self.sole_y[side], 0.0]))
            fid = self.model.getFrameId(self.sole[side])
            iq, iv = self.leg_q[side], self.leg_v[side]
            err_norm = np.inf
            for _ in range(iters):
                pin.forwardKinematics(self.model, self.data, q)
                pin.updateFramePlacement(self.model, self.data, fid)
                cur = self.data.oMf[fid]
                err = pin.log6(cur.actInv(target)).vector  # in the sole frame
                err_norm = float(np.linalg.norm(err[:3])) + 0.5 * float(np.linalg.norm(err[3:]))
                if np.linalg.norm(err[:3]) < 5e-4 and np.linalg.norm(err[3:]) < 1e-3:
                    break
                J = pin.computeFrameJacobian(self.model, self.data, q, fid, pin.ReferenceFrame.LOCAL)[:, iv]
                dq = np.linalg.solve(J.T @ J + 1e-6 * np.eye(len(iv)), J.T @ err)
                q[iq] += np.clip(dq, -0.3, 0.3)
            pin.forwardKinematics(self.model, self.data, q)
            pin.updateFramePlacement(self.model, self.data, fid)
            e = pin.log6(self.data.oMf[fid].actInv(target)).vector
            ok &= bool(np.linalg.norm(e[:3]) < 5e-4 and np.linalg.norm(e[3:]) < 1e-3)
        return q, ok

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
        m = self.env_cfg.joint_margin_rad if margin_rad is None else margin_rad
        for i in self.checked_q:
            if q[i] < self.lo[i] + m - 1e-9 or q[i] > self.hi[i] - m + 1e-9:
                jid = next(k for k in range(1, self.model.njoints) if self.model.joints[k].idx_q == i)
                return self.model.names[jid]
        return None

    def knee_torque_nm(self, q: np.ndarray, support: str = "left") -> float:
        """Static torque at the support knee with the other foot in the air: the moment of the
        weight of everything above the knee (the whole robot less the shank and foot) about the
        knee axis."""
        pin = self.pin
        jk = self.model.getJointId(self.knee[support])
        sub = {jk}
        for j in range(jk + 1, self.model.njoints):  # Pinocchio orders joints depth-first
            if self.model.parents[j] in sub:
                sub.add(j)
        pin.forwardKinematics(self.model, self.data, q)
        m_up, mc = 0.0, np.zeros(3)
        for j in range(1, self.model.njoints):
            if j in sub:
                continue
            inertia = self.model.inertias[j]
            m_up += inertia.mass
            mc += inertia.mass * np.asarray(self.data.oMi[j].act(inertia.lever))
        c_up = mc / m_up
        pin.computeJointJacobians(self.model, self.data, q)
        J = pin.getJointJacobian(self.model, self.data, jk, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
        axis = np.asarray(J[3:, self.model.joints[jk].idx_v])
        axis = axis / np.linalg.norm(axis)
        p_k = np.asarray(self.data.oMi[jk].translation)
        g = np.array([0.0, 0.0, -9.81])
        return float(abs(axis @ np.cross(c_up - p_k, m_up * g)))

    def knee_limit_nm(self) -> float:
        jk = self.model.getJointId(self.knee["left"])
        return float(self.model.effortLimit[self.model.joints[jk].idx_v])

    def max_step_length_m(self, waist_height_m: float) -> float:
        """Longest step (feet apart along x) that keeps both legs' IK inside the joint limits
        less the margin at this waist height (bisection, 5 mm)."""
        lo, hi = 0.0, self.env_cfg.max_step_search_m
        q, ok = self.pose(Posture(waist_height_m))
        if not ok or self.within_limits(q):
            return 0.0
        while hi - lo > 0.005:
            mid = 0.5 * (lo + hi)
            q, ok = self.pose(Posture(waist_height_m, step_length_m=mid))
            if ok and self.within_limits(q) is None:
                lo = mid
            else:
                hi = mid
        return lo


# --- the envelope --------------------------------------------------------------------------

@dataclass(frozen=True)
class WidthPosture:
    torso_yaw_rad: float
    arms: str


@dataclass
class Envelope:
    """Tabulated posture envelope of one robot (all lengths in metres, angles in radians).

    ``waist_heights_m`` (nh,) ascending from ``lowest_waist_height_m`` to the standard waist
    height; ``width_postures`` (np,) ordered from the standard posture (index 0) to the narrowest;
    ``height_m`` / ``width_m`` (nh, np) the body's top above the floor and twice its largest
    lateral reach from the path (:attr:`Bounds.width_m`);
    ``camera_height_m``, ``max_step_length_m``, ``knee_torque_nm`` (nh,) at the standard upper
    body; ``x_front_m`` / ``x_back_m`` the body's extent ahead of / behind the feet centre.
    """

    robot: str
    source: str
    waist_heights_m: np.ndarray
    width_postures: list[WidthPosture]
    height_m: np.ndarray
    width_m: np.ndarray
    camera_height_m: np.ndarray
    max_step_length_m: np.ndarray
    knee_torque_nm: np.ndarray
    standard_waist_height_m: float
    lowest_waist_height_m: float
    lowest_reason: str
    x_front_m: float
    x_back_m: float
    feet_spread_m: float
    foot_length_m: float
    knee_limit_nm: float | None = None
    vfov_rad: float = math.radians(25.4)
    standard_torso_pitch_rad: float = 0.0

    def __post_init__(self):
        nh, npost = len(self.waist_heights_m), len(self.width_postures)
        for name, shape in (("height_m", (nh, npost)), ("width_m", (nh, npost)), ("camera_height_m", (nh,)),
                            ("max_step_length_m", (nh,)), ("knee_torque_nm", (nh,))):
            a = np.asarray(getattr(self, name), dtype=np.float64)
            if a.shape != shape:
                raise VoxwalkError(f"envelope {self.robot}: {name}: expected shape {shape}, got {a.shape}")
            setattr(self, name, a)
        self.waist_heights_m = np.asarray(self.waist_heights_m, dtype=np.float64)
        if nh < 1 or np.any(np.diff(self.waist_heights_m) <= 0):
            raise VoxwalkError(f"envelope {self.robot}: waist_heights_m: expected ascending heights")

    # summary numbers
    @property
    def standard_height_m(self) -> float:
        return float(self.height_m[-1, 0])

    @property
    def standard_width_m(self) -> float:
        return float(self.width_m[-1, 0])

    @property
    def narrowest_index(self) -> int:
        return int(np.argmin(self.width_m.max(axis=0)))

    @property
    def narrowest_width_m(self) -> float:
        return float(self.width_m.max(axis=0).min())

    @property
    def lowest_height_m(self) -> float:
        return float(self.height_m[0].max())

    # interpolation in waist height
    def _interp(self, table: np.ndarray, h: float) -> np.ndarray | float:
        hs = self.waist_heights_m
        if len(hs) == 1:
            return table[0]
        h = float(np.clip(h, hs[0], hs[-1]))
        i = int(np.clip(np.searchsorted(hs, h) - 1, 0, len(hs) - 2))
        t = (h - hs[i]) / (hs[i + 1] - hs[i])
        return (1 - t) * table[i] + t * table[i + 1]

    def robot_height_m(self, waist_height_m: float, posture: int | None = None) -> float:
        row = self._interp(self.height_m, waist_height_m)
        return float(row.max() if posture is None else row[posture])

    def body_height_table(self, waist_heights_m: np.ndarray) -> np.ndarray:
        """Vectorised :meth:`robot_height_m` (any width posture)."""
        return np.interp(np.asarray(waist_heights_m, dtype=np.float64), self.waist_heights_m,
                         self.height_m.max(axis=1))

    def robot_width_m(self, waist_height_m: float, posture: int) -> float:
        return float(self._interp(self.width_m, waist_height_m)[posture])

    # continuous position u along the narrowing path (0 = standard, n-1 = narrowest): the waist
    # twist is interpolated between samples of the same arm posture; between an arm posture and
    # the next (a fold) the narrower posture applies as soon as u passes the earlier one
    def _continuous(self, i: int) -> bool:
        return self.width_postures[i].arms == self.width_postures[i + 1].arms

    def _split(self, u: float) -> tuple[int, float]:
        n = len(self.width_postures)
        u = float(np.clip(u, 0.0, n - 1))
        i = min(int(math.floor(u)), max(n - 2, 0))
        return i, u - i

    def width_at(self, waist_height_m: float, u: float) -> float:
        """Body width [m] at posture ``u`` along the narrowing path."""
        row = self._interp(self.width_m, waist_height_m)
        if len(row) == 1:
            return float(row[0])
        i, t = self._split(u)
        if t <= 1e-12:
            return float(row[i])
        if self._continuous(i):
            return float((1 - t) * row[i] + t * row[i + 1])
        return float(row[i + 1])

    def posture_at(self, u: float) -> WidthPosture:
        if len(self.width_postures) == 1:
            return self.width_postures[0]
        i, t = self._split(u)
        a, b = self.width_postures[i], self.width_postures[i + 1]
        if t <= 1e-12:
            return a
        if self._continuous(i):
            return WidthPosture((1 - t) * a.torso_yaw_rad + t * b.torso_yaw_rad, a.arms)
        return b

    def u_for_width(self, waist_height_m: float, width_m: float) -> float:
        """Smallest u whose body width is <= ``width_m`` (the narrowest end if none is)."""
        row = self._interp(self.width_m, waist_height_m)
        n = len(row)
        if row[0] <= width_m + 1e-12 or n == 1:
            return 0.0
        for i in range(n - 1):
            if row[i + 1] <= width_m + 1e-12:
                if self._continuous(i) and row[i] > row[i + 1]:
                    return i + float(np.clip((row[i] - width_m) / (row[i] - row[i + 1]), 0.0, 1.0))
                return float(i + 1)
        return float(n - 1)

    def camera_height_at(self, waist_height_m: float) -> float:
        return float(self._interp(self.camera_height_m, waist_height_m))

    def step_length_limit_m(self, waist_height_m: float) -> float:
        return float(self._interp(self.max_step_length_m, waist_height_m))

    def waist_for_height(self, robot_height_m: float) -> float | None:
        """Highest tabulated-interpolated waist height whose body height (any width posture)
        is <= ``robot_height_m``; None if even the lowest safe waist is too tall."""
        hs, H = self.waist_heights_m, self.height_m.max(axis=1)
        if robot_height_m < H[0]:
            return None
        if robot_height_m >= H[-1]:
            return float(hs[-1])
        k = int(np.searchsorted(H, robot_height_m, side="right") - 1)  # H ascending with h
        t = (robot_height_m - H[k]) / max(H[k + 1] - H[k], 1e-12)
        return float(hs[k] + t * (hs[k + 1] - hs[k]))

    def summary(self) -> dict:
        n = self.narrowest_index
        return {
            "robot": self.robot, "source": self.source,
            "standard_waist_height_m": round(self.standard_waist_height_m, 4),
            "standard_height_m": round(self.standard_height_m, 4),
            "standard_width_m": round(self.standard_width_m, 4),
            "narrowest_width_m": round(self.narrowest_width_m, 4),
            "narrowest_posture": asdict(self.width_postures[n]),
            "lowest_waist_height_m": round(self.lowest_waist_height_m, 4),
            "lowest_height_m": round(self.lowest_height_m, 4),
            "lowest_reason": self.lowest_reason,
            "standard_camera_height_m": round(float(self.camera_height_m[-1]), 4),
            "standard_max_step_length_m": round(float(self.max_step_length_m[-1]), 4),
            "lowest_max_step_length_m": round(float(self.max_step_length_m[0]), 4),
            "knee_torque_at_lowest_nm": round(float(self.knee_torque_nm[0]), 1),
            "knee_limit_nm": self.knee_limit_nm,
        }

    def to_json(self) -> dict:
        d = {k: to_dict(v) for k, v in self.__dict__.items()}
        for k, v in d.items():
            if isinstance(v, np.ndarray):
                d[k] = v.tolist()
        d["width_postures"] = [asdict(w) for w in self.width_postures]
        return d

    @classmethod
    def from_json(cls, d: dict) -> "Envelope":
        d = dict(d)
        d["width_postures"] = [WidthPosture(**w) for w in d["width_postures"]]
        for k in ("waist_heights_m", "height_m", "width_m", "camera_height_m", "max_step_length_m", "knee_torque_nm"):
            d[k] = np.asarray(d[k], dtype=np.float64)
        return cls(**d)


def _width_postures(pm: PostureModel) -> list[WidthPosture]:
    ec = pm.env_cfg
    iq = pm.robot.idx_q(pm.cfg.joints.waist_yaw)
    lim = min(abs(pm.lo[iq]), abs(pm.hi[iq])) - ec.joint_margin_rad
    ymax = lim if ec.max_torso_yaw_rad is None else min(ec.max_torso_yaw_rad, lim)
    yaws = np.linspace(0.0, max(ymax, 0.0), ec.torso_yaw_samples)
    arms = ["standard"] + (["folded"] if pm.cfg.folded_arms else [])
    return [WidthPosture(float(y), a) for a in arms for y in yaws]


def narrowing_path(arms: list[str], widths: np.ndarray) -> list[int]:
    """Indices of a monotone narrowing path through the width postures: the standard arms with
    the waist twisted further and further, then (where narrower still) the folded arms from the
    widest to the narrowest twist. Index 0 (the standard posture) comes first; a posture is kept
    only if it is narrower than the one before, so the planner moves along one path in joint space
    instead of zig-zagging between arm postures of similar width."""
    path: list[int] = []
    for fam in ARMS:
        ks = [k for k in range(len(arms)) if arms[k] == fam]
        if fam == "standard" and 0 in ks:
            ks = [0] + sorted((k for k in ks if k != 0), key=lambda k: (-widths[k], k))
        else:
            ks = sorted(ks, key=lambda k: (-widths[k], k))
        for k in ks:
            if not path or widths[k] < widths[path[-1]] - 1e-6:
                path.append(k)
    return path


def compute_envelope(cfg: RobotConfig, env_cfg: EnvelopeConfig = EnvelopeConfig(), progress: bool = False) -> Envelope:
    """Tabulate the envelope of ``cfg`` from its URDF (a few seconds; use :func:`robot_envelope`)."""
    pm = PostureModel(cfg, env_cfg)
    ec = env_cfg
    h_std = pm.std_waist_height_m
    knee_lim = pm.knee_limit_nm()
    # lowest safe waist height: walk down from the standard height until a rule breaks
    lowest, reason = h_std, ""
    h = h_std
    while True:
        h_next = round(h - ec.waist_step_m, 6)
        if h_next < ec.waist_search_min_m:
            reason = f"search floor waist_search_min_m = {ec.waist_search_min_m} m"
            break
        q, ok = pm.pose(Posture(h_next))
        bad = pm.within_limits(q)
        tau = max(pm.knee_torque_nm(q, "left"), pm.knee_torque_nm(q, "right"))
        if not ok:
            reason = f"leg IK fails below {h:.3f} m"
            break
        if bad:
            reason = f"joint {bad} within {ec.joint_margin_rad} rad of its limit below {h:.3f} m"
            break
        if tau > ec.knee_torque_fraction * knee_lim:
            reason = (f"single-support knee torque {tau:.0f} N*m > {ec.knee_torque_fraction:g} x "
                      f"{knee_lim:.0f} N*m below {h:.3f} m")
            break
        if pm.max_step_length_m(h_next) < ec.min_step_length_m:
            reason = f"joint ranges allow no step >= {ec.min_step_length_m} m below {h:.3f} m"
            break
        h = h_next
    lowest = h
    n = max(2, int(round((h_std - lowest) / ec.waist_step_m)) + 1)
    hs = np.linspace(lowest, h_std, n) if h_std > lowest else np.array([h_std])
    posts = _width_postures(pm)
    H = np.zeros((len(hs), len(posts)))
    W = np.zeros_like(H)
    cam = np.zeros(len(hs))
    step = np.zeros(len(hs))
    tau = np.zeros(len(hs))
    x_front, x_back = -np.inf, np.inf
    it = range(len(hs))
    if progress:
        from tqdm import tqdm

        it = tqdm(it, desc=f"envelope {cfg.name}", unit="height")
    for i in it:
        for k, wp in enumerate(posts):
            q, _ = pm.pose(Posture(float(hs[i]), wp.torso_yaw_rad, None, wp.arms))
            b = pm.bounds(q)
            H[i, k], W[i, k] = b.height_m, b.width_m
            if k == 0:
                if i == len(hs) - 1:  # depth of the standard posture (the cross-section is extruded over it)
                    x_front, x_back = b.x_max_m, b.x_min_m
                cam[i] = b.camera_height_m
                tau[i] = max(pm.knee_torque_nm(q, "left"), pm.knee_torque_nm(q, "right"))
        step[i] = pm.max_step_length_m(float(hs[i]))
    order = narrowing_path([p.arms for p in posts], W.max(axis=0))
    posts = [posts[k] for k in order]
    H, W = H[:, order], W[:, order]
    return Envelope(robot=cfg.name, source=str(cfg.source), waist_heights_m=hs, width_postures=posts,
                    height_m=H, width_m=W, camera_height_m=cam, max_step_length_m=step, knee_torque_nm=tau,
                    standard_waist_height_m=float(h_std), lowest_waist_height_m=float(lowest), lowest_reason=reason,
                    x_front_m=float(x_front), x_back_m=float(x_back),
                    feet_spread_m=float(pm.sole_y["left"] - pm.sole_y["right"]), foot_length_m=cfg.foot_length_m,
                    knee_limit_nm=knee_lim, vfov_rad=cfg.rig.camera.vfov_rad,
                    standard_torso_pitch_rad=pm.std_torso_pitch_rad)


def _cache_dir() -> Path:
    d = Path(os.environ.get("VOXWALK_CACHE", Path(tempfile.gettempdir()) / "voxwalk-cache")) / "envelope"
    d.mkdir(parents=True, exist_ok=True)
    return d


def _cache_key(cfg: RobotConfig, env_cfg: EnvelopeConfig) -> str:
    from .model import resolve_urdf

    urdf, _ = resolve_urdf(cfg)
    c = {k: v for k, v in to_dict(cfg).items() if k != "source"}
    blob = json.dumps([ENVELOPE_VERSION, c, to_dict(env_cfg), hashlib.sha1(urdf.read_bytes()).hexdigest()],
                      sort_keys=True, default=str)
    return hashlib.sha1(blob.encode()).hexdigest()[:16]


_MEMO: dict[str, Envelope] = {}


def _envelope_cached(cfg: RobotConfig, env_cfg: EnvelopeConfig) -> Envelope:
    key = _cache_key(cfg, env_cfg)
    if key in _MEMO:
        return _MEMO[key]
    path = _cache_dir() / f"{cfg.name}-{key}.json"
    env = None
    if path.is_file():
        try:
            env = Envelope.from_json(json.loads(path.read_text()))
        except Exception:  # a stale or broken cache file: recompute
            env = None
    if env is None:
        env = compute_envelope(cfg, env_cfg)
        from ..formats.atomic import atomic_write_json

        atomic_write_json(path, env.to_json())
    _MEMO[key] = env
    return env


# --- numbers-only envelopes (robots without a URDF here) ------------------------------------

@dataclass(frozen=True)
class NumericWidthPosture:
    torso_yaw_rad: float = field(0.0, "waist twist [rad]")
    arms: str = field("standard", "'standard' or 'folded'")
    width_m: float = field(0.75, "body width in this posture [m]")

    def __post_init__(self):
        check(self.arms in ARMS, "arms", "'standard' or 'folded'", self.arms)
        check(self.width_m > 0, "width_m", "a positive width in metres", self.width_m)


@dataclass(frozen=True)
class NumericEnvelope:
    """A robot envelope given as numbers (``kind: envelope`` YAML): the body height falls one for
    one with the waist height, the widths come from the listed postures."""

    kind: str = field("envelope", "must be 'envelope'")
    name: str = field("robot", "robot name")
    note: str = field("", "where the numbers come from")
    standard_waist_height_m: float = field(0.70, "waist height in the standard walking posture [m]")
    standard_height_m: float = field(1.5, "body height in the standard walking posture [m]")
    lowest_waist_height_m: float = field(0.45, "lowest safe waist height [m]")
    camera_below_top_m: float = field(0.15, "camera height below the body's top [m]")
    max_step_length_m: float = field(0.5, "longest step at the standard waist height [m]")
    lowest_max_step_length_m: float = field(0.3, "longest step at the lowest waist height [m]")
    x_front_m: float = field(0.2, "body extent ahead of the feet centre [m]")
    x_back_m: float = field(-0.2, "body extent behind the feet centre [m] (negative)")
    feet_spread_m: float = field(0.19, "distance between the feet centres [m]")
    foot_length_m: float = field(0.22, "sole length [m]")
    vfov_deg: float = field(25.4, "camera vertical field of view [deg]")
    width_postures: tuple[NumericWidthPosture, ...] = field((NumericWidthPosture(),), "standard posture first")

    def __post_init__(self):
        check(self.kind == "envelope", "kind", "'envelope'", self.kind)
        check(0 < self.lowest_waist_height_m <= self.standard_waist_height_m, "lowest_waist_height_m",
              "0 < lowest <= standard_waist_height_m", self.lowest_waist_height_m)
        check(self.standard_height_m > self.standard_waist_height_m, "standard_height_m",
              "a height above the waist", self.standard_height_m)
        check(len(self.width_postures) >= 1, "width_postures", "at least the standard posture")
        check(self.x_back_m <= 0 <= self.x_front_m, "x_back_m", "x_back_m <= 0 <= x_front_m", self.x_back_m)

    def envelope(self, source: str = "") -> Envelope:
        h0, h1 = self.lowest_waist_height_m, self.standard_waist_height_m
        hs = np.array([h1]) if h1 == h0 else np.linspace(h0, h1, max(2, int(round((h1 - h0) / 0.01)) + 1))
        heights = self.standard_height_m - (h1 - hs)
        wp = list(self.width_postures)
        wp = [wp[k] for k in narrowing_path([w.arms for w in wp], np.array([w.width_m for w in wp]))]
        t = (hs - h0) / max(h1 - h0, 1e-12)
        steps = self.lowest_max_step_length_m + t * (self.max_step_length_m - self.lowest_max_step_length_m)
        return Envelope(
            robot=self.name, source=source, waist_heights_m=hs,
            width_postures=[WidthPosture(w.torso_yaw_rad, w.arms) for w in wp],
            height_m=np.repeat(heights[:, None], len(wp), 1),
            width_m=np.tile(np.array([w.width_m for w in wp]), (len(hs), 1)),
            camera_height_m=heights - self.camera_below_top_m, max_step_length_m=steps,
            knee_torque_nm=np.full(len(hs), np.nan), standard_waist_height_m=h1, lowest_waist_height_m=h0,
            lowest_reason="given as a number", x_front_m=self.x_front_m, x_back_m=self.x_back_m,
            feet_spread_m=self.feet_spread_m, foot_length_m=self.foot_length_m, knee_limit_nm=None,
            vfov_rad=math.radians(self.vfov_deg))


def envelope_from_numbers(path: str | Path) -> Envelope:
    data = load_yaml(path)
    return from_dict(NumericEnvelope, data, source=str(path)).envelope(source=str(path))


def robot_envelope(robot: str | Path | RobotConfig, env_cfg: EnvelopeConfig = EnvelopeConfig()) -> Envelope:
    """The envelope of a robot: ``talos`` (or a robot YAML, computed from the URDF and cached),
    a ``kind: envelope`` YAML of numbers (e.g. ``hrp2_envelope``), or a :class:`RobotConfig`."""
    if isinstance(robot, RobotConfig):
        return _envelope_cached(robot, env_cfg)
    path = robot_config_path(robot)
    data = load_yaml(path)
    if data.get("kind") == "envelope":
        return envelope_from_numbers(path)
    return _envelope_cached(load_robot(path), env_cfg)
