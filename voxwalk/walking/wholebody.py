"""Whole-body pattern generator (paper Fig. 8): biped pattern + upper body + c_err + leg IK.

Per 5 ms tick: the preview controller gives the CoM; the CoM compensation turns it into a waist
position; the leg IK turns waist and feet into leg angles; the planned upper body (waist twist,
arms, neck, scripted arm motions) is merged in. No simulator here: ``WholeBodyGenerator`` is
what an online loop feeds steps to and ticks.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..errors import VoxwalkError
from ..formats.plan import Plan, Step
from ..robot.model import RobotModel
from .compensation import CoMCompensator, UpperBodyMap
from .config import WalkConfig, step_limits
from .ik import LegIK, pose_xyz_yaw
from .pattern import GeneratorParams, PatternGenerator, Sample, UpperBody, blend


@dataclass(frozen=True)
class ArmMotion:
    """Joint offsets [rad] added to the upper body, blended in from ``start_s`` (after the
    first weight shift begins) over ``duration_s`` and then held (the Fig. 9/10 experiment)."""

    start_s: float
    duration_s: float
    offsets_rad: dict[str, float] = field(default_factory=dict)

    def share(self, t_s: float) -> float:
        if self.duration_s <= 0:
            return float(t_s >= self.start_s)
        return float(blend(np.array((t_s - self.start_s) / self.duration_s)))

    @staticmethod
    def from_json(d: dict | None, where: str = "arm_motion") -> "ArmMotion | None":
        if d is None:
            return None
        try:
            return ArmMotion(float(d["start_s"]), float(d["duration_s"]),
                             {str(k): float(v) for k, v in dict(d["offsets_rad"]).items()})
        except (KeyError, TypeError, ValueError):
            raise VoxwalkError(f"{where}: expected start_s, duration_s and offsets_rad (joint -> rad)") from None


@dataclass
class Tick:
    sample: Sample
    q: np.ndarray            # whole-body posture (nq,)
    upper: UpperBody         # with the arm motion applied
    c_err_m: np.ndarray      # (3,) CoM deviation of the upper body (waist frame)
    waist_m: np.ndarray      # (3,) commanded waist position
    ik_err_m: float


def initial_stance(model: RobotModel, plan: Plan) -> tuple[np.ndarray, np.ndarray, float]:
    """(left sole (4,), right sole (4,), waist height) at the plan's start pose."""
    q0 = model.standard_q()
    lf = model.frame_pose(q0, model.cfg.left_sole_frame)[:3, 3]
    rf = model.frame_pose(q0, model.cfg.right_sole_frame)[:3, 3]
    c, s = np.cos(plan.start.yaw_rad), np.sin(plan.start.yaw_rad)
    R = np.array([[c, -s], [s, c]])
    o = np.array([plan.start.x_m, plan.start.y_m])
    left = np.r_[o + R @ lf[:2], 0.0, plan.start.yaw_rad]
    right = np.r_[o + R @ rf[:2], 0.0, plan.start.yaw_rad]
    z0 = plan.initial_waist_height_m if plan.initial_waist_height_m > 0 else float(q0[2])
    return left, right, z0


def check_steps(steps: list[Step] | tuple[Step, ...], left0: np.ndarray, right0: np.ndarray, cfg: WalkConfig,
                source: str = "plan") -> None:
    """Refuse kinematically impossible steps with a message naming the step (limits from
    :func:`~voxwalk.walking.config.step_limits`: the config, tightened by the robot envelope)."""
    lim = step_limits(cfg)
    feet = {"left": left0[:2].copy(), "right": right0[:2].copy()}
    for k, st in enumerate(steps):
        where = f"{source}: steps[{k}] (index {st.index})"
        # 1e-6: plan.json's precision (the planner floors the envelope's lowest waist to it)
        if not (lim.min_waist_height_m - 1e-6 <= st.waist_height_m <= lim.max_waist_height_m):
            raise VoxwalkError(f"{where}: waist_height_m {st.waist_height_m:.3f} m is outside the safe range "
                               f"[{lim.min_waist_height_m:.4g}, {lim.max_waist_height_m:.4g}] m ({lim.source})")
        new = np.array([st.foot.x_m, st.foot.y_m])
        other = feet["right" if st.swing_foot == "left" else "left"]
        d = float(np.linalg.norm(new - other))
        d_max = lim.max_step_length_m(st.waist_height_m)
        if d > d_max + 1e-9:
            raise VoxwalkError(f"{where}: the {st.swing_foot} foot lands {d:.3f} m from the support foot, more "
                               f"than max_step_length_m {d_max:.3f} m at waist height {st.waist_height_m:.3f} m "
                               f"({lim.source})")
        if d < 0.10:
            raise VoxwalkError(f"{where}: the {st.swing_foot} foot lands {d:.3f} m from the support foot "
                               "(the feet would collide; need >= 0.10 m)")
        feet[st.swing_foot] = new


class WholeBodyGenerator:
    """Steps in, whole-body postures out, one ``tick()`` per ``cfg.dt_s``."""

    def __init__(self, model: RobotModel, cfg: WalkConfig, left0: np.ndarray, right0: np.ndarray,
                 waist_z0_m: float, arm_motion: ArmMotion | None = None):
        self.m, self.cfg = model, cfg
        self.upper_map = UpperBodyMap(model, cfg.gaze_on_path)
        self.comp = CoMCompensator(model, self.upper_map)
        params = GeneratorParams(dt_s=cfg.dt_s, preview_s=cfg.preview_s, q_e=cfg.q_e, r=cfg.r,
                                 initial_hold_s=cfg.initial_hold_s, initial_ds_s=cfg.initial_ds_s,
                                 final_ds_s=cfg.final_ds_s, final_hold_s=cfg.final_hold_s,
                                 swing_clearance_m=cfg.swing_clearance_m, zmp_offset_x_m=cfg.zmp_offset_x_m, zmp_inward_m=cfg.zmp_inward_m,
                                 com_from_waist_z_m=float(self.comp.com_in_waist_m[2]),
                                 vertical_correction=cfg.vertical_correction)
        self.pattern = PatternGenerator(params, left0, right0, waist_z0_m)
        self.ik = LegIK(model)
        self.arm_motion = arm_motion
        self.q = model.standard_q()
        self.t0_motion_s = cfg.initial_hold_s

    def add_steps(self, steps) -> None:
        self.pattern.add_steps(list(steps))

    @property
    def done(self) -> bool:
        return self.pattern.done

    def tick(self, com_offset_m: np.ndarray | None = None, waist_roll_rad: float = 0.0,
             waist_pitch_rad: float = 0.0, foot_rp_rad: dict | None = None) -> Tick:
        """Next posture; the optional offsets come from a stabiliser (zero = open loop)."""
        s = self.pattern.tick()
        up = s.upper
        if self.arm_motion is not None:
            a = self.arm_motion.share(s.t_s - self.t0_motion_s)
            up = UpperBody(up.torso_yaw_rad, up.torso_pitch_rad, up.fold, up.neck_pitch_rad,
                           {j: a * v for j, v in self.arm_motion.offsets_rad.items()})
        com = s.com_m.copy()
        if com_offset_m is not None:
            com[:2] += com_offset_m[:2]
        waist_xy = self.comp.waist_xy(com[:2], s.waist_yaw_rad, up, self.cfg.compensation)
        waist = np.array([waist_xy[0], waist_xy[1], s.waist_z_m])
        T_w = pose_xyz_yaw(waist, s.waist_yaw_rad, waist_roll_rad, waist_pitch_rad)
        fl = foot_rp_rad.get("left", (0.0, 0.0)) if foot_rp_rad else (0.0, 0.0)
        fr = foot_rp_rad.get("right", (0.0, 0.0)) if foot_rp_rad else (0.0, 0.0)
        T_l = pose_xyz_yaw(s.left_foot[:3], s.left_foot[3], float(fl[0]), float(fl[1]))
        T_r = pose_xyz_yaw(s.right_foot[:3], s.right_foot[3], float(fr[0]), float(fr[1]))
        joints = self.upper_map.q_indices(up)
        res = self.ik.solve(self.q, T_w, T_l, T_r, joints)
        c_err = self.comp.c_err(up)
        if self.cfg.com_ik_iterations > 0:
            # whole-body CoM onto the pattern's CoM (the swinging legs move it too); without the
            # upper-body compensation the arms' c_err is deliberately left in
            target = com[:2].copy()
            if not self.cfg.compensation:
                cy, sy = np.cos(s.waist_yaw_rad), np.sin(s.waist_yaw_rad)
                target += np.array([cy * c_err[0] - sy * c_err[1], sy * c_err[0] + cy * c_err[1]])
            for _ in range(self.cfg.com_ik_iterations):
                d = target - self.m.com(res.q)[:2]
                waist[:2] += d
                T_w[:2, 3] = waist[:2]
                res = self.ik.solve(res.q, T_w, T_l, T_r, joints)
        self.q = res.q
        return Tick(s, res.q.copy(), up, c_err, waist, res.err_m)


def kinematic_check(model: RobotModel, cfg: WalkConfig, steps, left0: np.ndarray, right0: np.ndarray,
                    waist_z0_m: float, arm_motion: ArmMotion | None = None, tol_m: float = 5e-3,
                    source: str = "plan") -> int:
    """Run the whole-body generator open loop over ``steps`` and refuse, naming the step, a
    walk whose feet the legs cannot follow (leg IK error above ``tol_m``, e.g. an ankle at its
    limit on a long step at a low waist). Returns the number of ticks checked."""
    gen = WholeBodyGenerator(model, cfg, left0, right0, waist_z0_m, arm_motion)
    gen.add_steps(list(steps))
    n = 0
    while not gen.done:
        tk = gen.tick()
        n += 1
        if tk.ik_err_m > tol_m:
            k = tk.sample.step_index
            at_limit = gen.ik.kin.legs_at_limit(tk.q)
            st = list(steps)[k] if 0 <= k < len(steps) else None
            where = f"{source}: steps[{k}] (index {st.index})" if st is not None else f"{source}: t = {tk.sample.t_s:.2f} s"
            detail = f" ({', '.join(at_limit)} at its limit)" if at_limit else ""
            height = f" at waist height {st.waist_height_m:.3f} m" if st is not None else ""
            raise VoxwalkError(f"{where}: the legs cannot follow the feet{height}: IK error "
                               f"{tk.ik_err_m * 1000:.0f} mm at t = {tk.sample.t_s:.2f} s{detail}; "
                               "use shorter steps or a higher waist")
    return n
