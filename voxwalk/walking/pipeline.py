"""``walk(plan, robot_cfg, walk_cfg, out_dir, scene=None)``: the whole-body pattern generator
driving the robot in PyBullet, with monitoring, metrics and outputs.

Outputs in ``out_dir``: result.json (figures; also summary.json), log.npz (time series),
config.yaml (resolved walk config), plan.json (the steps walked), walking_com_zmp.png (CoM and ZMP vs
time, Fig. 9 style), snapshots.png (strip every ``snapshot_every_s``), video.mp4 (optional).
"""

from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np
from tqdm import tqdm

from ..config import to_dict, write_config
from ..formats.atomic import atomic_write_json, atomic_write_npz
from ..formats.plan import Plan
from ..geometry import GRAVITY_M_S2
from ..robot.config import RobotConfig
from ..robot.model import load_model
from .config import WalkConfig
from .stabilizer import Stabilizer
from .wholebody import ArmMotion, WholeBodyGenerator, check_steps, initial_stance, kinematic_check


def sole_poses(model, q):
    """(x, y, yaw) of both sole frames at measured q."""
    import pinocchio as pin

    pm, data = model.model, model.data
    pin.forwardKinematics(pm, data, q)
    out = []
    for frame in (model.cfg.left_sole_frame, model.cfg.right_sole_frame):
        fid = pm.getFrameId(frame)
        pin.updateFramePlacement(pm, data, fid)
        M = data.oMf[fid]
        out.append((float(M.translation[0]), float(M.translation[1]), math.atan2(M.rotation[1, 0], M.rotation[0, 0])))
    return out


class WalkSession:
    """The walk as an object: build the simulation, then ``step()`` one control period at a time
    (an online loop can ``add_steps`` between steps, render cameras from ``q_meas``, ...), then
    ``finish()`` for the result dict and the outputs. :func:`walk` is the plain loop.

    ``client_id``: an existing PyBullet client to use (e.g. one where the caller already built the
    scene with :func:`voxwalk.sim.world.build_world`; pass that ``world`` too); default a new one."""

    def __init__(self, plan: Plan, robot_cfg: RobotConfig, walk_cfg: WalkConfig, out_dir: str | Path | None = None,
                 scene=None, gui: bool = False, progress: bool = True, write_outputs: bool = True,
                 client_id: int | None = None, world=None):
        import pybullet as pb

        from ..sim import monitor
        from ..sim.humanoid import Humanoid, connect

        self.pb, self.monitor = pb, monitor
        self.plan, self.robot_cfg, self.cfg = plan, robot_cfg, walk_cfg
        self.out_dir = Path(out_dir) if out_dir is not None else None
        self.write_outputs = write_outputs and out_dir is not None
        cfg = walk_cfg
        self.model = model = load_model(robot_cfg)
        left0, right0, z0 = initial_stance(model, plan)
        check_steps(plan.steps, left0, right0, cfg, source="plan")
        arm_motion = ArmMotion.from_json(plan.extra.get("arm_motion"), "plan: arm_motion")
        t0 = time.perf_counter()
        if cfg.kinematic_check:
            kinematic_check(model, cfg, plan.steps, left0, right0, z0, arm_motion)
        self.kinematic_check_s = time.perf_counter() - t0
        self._feet = {"left": left0[:2].copy(), "right": right0[:2].copy()}
        for st in plan.steps:
            self._feet[st.swing_foot] = np.array([st.foot.x_m, st.foot.y_m])
        self.gen = gen = WholeBodyGenerator(model, cfg, left0, right0, z0, arm_motion)
        gen.add_steps(plan.steps)
        self.own_client = client_id is None
        if client_id is not None:
            pb.setPhysicsEngineParameter(fixedTimeStep=cfg.sim_dt_s, numSolverIterations=cfg.solver_iterations,
                                         numSubSteps=0, physicsClientId=client_id)
            pb.setTimeStep(cfg.sim_dt_s, physicsClientId=client_id)
            pb.setGravity(0, 0, -GRAVITY_M_S2, physicsClientId=client_id)
        self.cid = cid = connect(gui, cfg.sim_dt_s, cfg.solver_iterations) if client_id is None else client_id
        try:
            self._scene_bodies(scene, world)
            self.hum = hum = Humanoid(cid, model, cfg.humanoid_params())
            # start posture: the generator's first tick, then let it settle
            self.tick_ = gen.tick()
            q_start = self.tick_.q
            hum.reset(q_start)
            self.n_sub = int(round(cfg.dt_s / cfg.sim_dt_s))
            for _ in range(int(round(cfg.settle_s / cfg.sim_dt_s))):
                hum.command(q_start)
                pb.stepSimulation(physicsClientId=cid)
        except BaseException:
            if self.own_client:
                pb.disconnect(physicsClientId=cid)
            raise
        self.stab = Stabilizer(cfg.k_com, cfg.k_attitude, cfg.k_foot, cfg.foot_leak_s, cfg.dt_s,
                               robot_cfg.foot_length_m, robot_cfg.foot_width_m, cfg.stabilizer)
        self.contacts = monitor.ContactAccumulator(cid, hum.body, hum.link_names, hum.foot_links, self.floor_ids,
                                                   self.scene_names)
        self.fall = monitor.FallDetector(cfg.fall_height_ratio, cfg.fall_tilt_rad)
        self.renderer = None
        if self.write_outputs and cfg.video_process and not gui and (cfg.video or cfg.snapshot_every_s > 0):
            from .video import ParallelRecorder

            self.renderer = ParallelRecorder(robot_cfg, scene, cfg, self.out_dir)
        elif self.write_outputs:
            from .plots import Recorder

            self.renderer = Recorder(cid, hum.body, cfg, self.out_dir)
        self.log: dict[str, list] = {k: [] for k in (
            "t_s", "com_ref_m", "com_meas_m", "zmp_ref_m", "zmp_model_m", "zmp_meas_m", "zmp_inside",
            "zmp_margin_m", "rpy_rad", "base_m", "waist_cmd_m", "c_err_m", "left_foot_ref", "right_foot_ref",
            "foot_force_n", "step_index", "ik_err_m", "contact_ref", "q_cmd", "q_meas", "zmp_ref_waist_m")}
        self.collisions: dict[tuple[str, str], float] = {}
        self.min_clear = math.inf
        self.q_prev = q_start
        self.q_meas = hum.q()
        self.pbar = tqdm(total=gen.pattern.timeline.n, desc="walk", unit="tick", disable=not progress, leave=False)
        self.t_wall0 = time.perf_counter()
        self.t_render = 0.0
        self.k = 0
        self.done = False
        self._result: dict | None = None

    def _scene_bodies(self, scene, world) -> None:
        """The scene's bodies in the client: floors (``World.floor_ids``; a plane if there is none,
        all with the sole friction), obstacles and their names for the contact monitor."""
        from ..sim.humanoid import add_plane, set_floor_friction

        self.floor_ids: set[int] = set()
        self.obstacle_ids: list[int] = []
        self.scene_names: dict[int, str] = {}
        if scene is not None and world is None:
            from ..sim.world import build_world  # the lead's scene builder

            world = build_world(scene, self.cid)
        if world is not None:
            self.scene_names = {bid: name for name, bid in world.body_ids.items()}
            self.floor_ids = set(world.floor_ids)
            self.obstacle_ids = [bid for bid in world.body_ids.values() if bid not in self.floor_ids]
        if not self.floor_ids:
            self.floor_ids = {add_plane(self.cid, self.cfg.foot_friction)}
        for fid in self.floor_ids:
            set_floor_friction(self.cid, fid, self.cfg.foot_friction)

    @property
    def t_s(self) -> float:
        """Simulated time of the pattern [s]."""
        return self.k * self.cfg.dt_s

    @property
    def fell(self) -> bool:
        return self.fall.fell

    def add_steps(self, steps) -> None:
        """Append steps (validated against the feet so far) to the running pattern."""
        steps = list(steps)
        check_steps(steps, np.r_[self._feet["left"], 0.0, 0.0], np.r_[self._feet["right"], 0.0, 0.0], self.cfg,
                    source="added steps")
        self.gen.add_steps(steps)
        for st in steps:
            self._feet[st.swing_foot] = np.array([st.foot.x_m, st.foot.y_m])
        self.plan = Plan(self.plan.robot, self.plan.start, self.plan.initial_waist_height_m,
                         tuple(self.plan.steps) + tuple(steps), self.plan.stop, self.plan.extra)
        self.pbar.total = self.gen.pattern.timeline.n

    def step(self) -> bool:
        """Simulate one control period; False once the pattern is done or the robot fell."""
        if self.done:
            return False
        pb, monitor, cfg, model, hum, tick = self.pb, self.monitor, self.cfg, self.model, self.hum, self.tick_
        L, W = self.robot_cfg.foot_length_m, self.robot_cfg.foot_width_m
        # --- simulate this tick (targets interpolated at the physics rate)
        self.contacts.reset()
        for i in range(self.n_sub):
            a = (i + 1) / self.n_sub
            hum.command((1 - a) * self.q_prev + a * tick.q)
            pb.stepSimulation(physicsClientId=self.cid)
            self.contacts.add()
        self.q_prev = tick.q
        self.k += 1
        # --- measure
        s = tick.sample
        self.q_meas = q_meas = hum.q()
        com_meas = model.com(q_meas)
        rpy = hum.rpy()
        cs = self.contacts.state()
        soles = sole_poses(model, q_meas)
        rects = [monitor.foot_rectangle(*soles[j], L, W) for j, side in enumerate(("left", "right"))
                 if cs.foot_force_n[side] > cfg.zmp_min_force_n]
        inside, margin = False, float("nan")
        if cs.zmp_m is not None and rects:
            hull = monitor.convex_hull(np.vstack(rects))
            margin = monitor.signed_distance_inside(cs.zmp_m, hull)
            inside = margin >= 0
        t_now = s.t_s
        for pair in cs.scene_contacts:
            self.collisions.setdefault(pair, t_now)
        if self.obstacle_ids and self.k % max(1, int(round(cfg.clearance_every_s / cfg.dt_s))) == 0:
            self.min_clear = min(self.min_clear, monitor.min_clearance(self.cid, hum.body, self.obstacle_ids))
        log = self.log
        log["t_s"].append(t_now)
        log["com_ref_m"].append(s.com_m)
        log["com_meas_m"].append(com_meas)
        log["zmp_ref_m"].append(s.zmp_ref_m)
        log["zmp_model_m"].append(s.zmp_model_m)
        log["zmp_meas_m"].append(cs.zmp_m if cs.zmp_m is not None else [np.nan, np.nan])
        log["zmp_inside"].append(inside)
        log["zmp_margin_m"].append(margin)
        log["rpy_rad"].append(rpy)
        log["base_m"].append(q_meas[:3])
        log["waist_cmd_m"].append(tick.waist_m)
        log["c_err_m"].append(tick.c_err_m)
        log["left_foot_ref"].append(s.left_foot)
        log["right_foot_ref"].append(s.right_foot)
        log["foot_force_n"].append([cs.foot_force_n["left"], cs.foot_force_n["right"]])
        log["step_index"].append(s.step_index)
        log["ik_err_m"].append(tick.ik_err_m)
        log["contact_ref"].append(s.contact)
        cy, sy = math.cos(s.waist_yaw_rad), math.sin(s.waist_yaw_rad)
        d = s.zmp_ref_m - tick.waist_m[:2]
        log["zmp_ref_waist_m"].append([cy * d[0] + sy * d[1], -sy * d[0] + cy * d[1]])  # Fig. 8's ZMP output
        log["q_cmd"].append(tick.q[7:])
        log["q_meas"].append(q_meas[7:])
        if self.renderer is not None:
            t0 = time.perf_counter()
            self.renderer.maybe_capture(t_now, q_meas)
            self.t_render += time.perf_counter() - t0
        self.pbar.update(1)
        if self.fall.update(t_now, float(q_meas[2]), s.waist_z_m, float(rpy[0]), float(rpy[1]),
                            cs.other_floor_links) or self.gen.done:
            self.done = True
            return False
        # --- next posture with stabiliser feedback
        st = self.stab.update(s.com_m, com_meas, float(rpy[0]), float(rpy[1]), s.zmp_ref_m,
                              {"left": soles[0], "right": soles[1]}, cs.foot_cop_m, cs.foot_force_n,
                              cfg.zmp_min_force_n)
        self.tick_ = self.gen.tick(st.com_offset_m, st.waist_roll_rad, st.waist_pitch_rad, st.foot_rp_rad)
        return True

    def finish(self) -> dict:
        """Stop: metrics (result dict), outputs written when ``out_dir`` was given; idempotent."""
        if self._result is not None:
            return self._result
        self.pbar.close()
        wall_s = time.perf_counter() - self.t_wall0
        sim_s = self.k * self.cfg.dt_s
        try:
            if self.renderer is not None:
                self.renderer.maybe_capture(sim_s, self.hum.q(), force=True)
        finally:
            if self.own_client:
                self.pb.disconnect(physicsClientId=self.cid)
        cfg, plan = self.cfg, self.plan
        arr = {key: np.asarray(v) for key, v in self.log.items()}
        x_start = np.array([plan.start.x_m, plan.start.y_m])
        result = _metrics(arr, plan, x_start, self.fall, self.collisions, self.min_clear, self.obstacle_ids, sim_s,
                          wall_s, self.t_render, self.gen.pattern.duration_s, cfg)
        if self.write_outputs:
            out = self.out_dir
            out.mkdir(parents=True, exist_ok=True)
            atomic_write_npz(out / "log.npz", **arr)
            write_config(cfg, out / "config.yaml")
            plan.save(out / "plan.json")
            from .plots import plot_com_zmp

            plot_com_zmp(arr, out / "walking_com_zmp.png", title=str(plan.extra.get("name", "")))
            result["outputs"] = self.renderer.finish() if self.renderer is not None else {}
            if hasattr(self.renderer, "wait_s"):
                result["video_wait_s"] = round(self.renderer.wait_s, 3)  # the video process after the walk
            result["outputs"].update({"log": "log.npz", "plot": "walking_com_zmp.png", "config": "config.yaml"})
            atomic_write_json(out / "result.json", result)
            atomic_write_json(out / "summary.json", result)
        result["kinematic_check_s"] = self.kinematic_check_s
        self.arrays = arr
        self._result = result
        return result


def walk(plan: Plan, robot_cfg: RobotConfig, walk_cfg: WalkConfig, out_dir: str | Path | None = None,
         scene=None, gui: bool = False, progress: bool = True, write_outputs: bool = True) -> dict:
    """Walk ``plan`` in PyBullet; returns the result dict (also written as result.json)."""
    session = WalkSession(plan, robot_cfg, walk_cfg, out_dir, scene, gui, progress, write_outputs)
    try:
        while session.step():
            pass
    finally:
        result = session.finish()
    return result


def record_walk(rerun_path: str | Path, plan: Plan, robot_cfg: RobotConfig, log_npz: str | Path) -> Path:
    """A Rerun recording (``.rrd``, :mod:`voxwalk.rerun_log`) of a walk from its ``log.npz``: the
    plan's footsteps with their posture, the robot's collision bodies and the CoM/ZMP series on the
    ``time_s`` timeline. Written under a temporary name, renamed when complete."""
    from ..rerun_log import RerunLog, log_walk_npz

    log = RerunLog(rerun_path, application_id="voxwalk walk")
    try:
        log.footsteps("world/steps", plan.steps, robot_cfg.foot_length_m, robot_cfg.foot_width_m, static=True)
        log_walk_npz(log, log_npz, robot_cfg)
    except BaseException:
        log.close(ok=False)
        raise
    return log.close()


def _sway(a: dict) -> float:
    """Largest sideways distance [m] of the measured waist from the line through the feet
    (midpoint of the two sole references, across their mean heading): what a planner's width
    margin must cover besides the posture's own width."""
    mid = 0.5 * (a["left_foot_ref"][:, :2] + a["right_foot_ref"][:, :2])
    yaw = 0.5 * (a["left_foot_ref"][:, 3] + a["right_foot_ref"][:, 3])
    d = a["base_m"][:, :2] - mid
    lateral = -np.sin(yaw) * d[:, 0] + np.cos(yaw) * d[:, 1]
    return float(np.max(np.abs(lateral))) if len(lateral) else 0.0


def _rms(x: np.ndarray) -> float:
    x = x[np.all(np.isfinite(x), axis=-1)] if x.ndim > 1 else x[np.isfinite(x)]
    return float(np.sqrt(np.mean(np.sum(x**2, axis=-1) if x.ndim > 1 else x**2))) if len(x) else float("nan")


def _max(x: np.ndarray) -> float:
    n = np.linalg.norm(x, axis=-1) if x.ndim > 1 else np.abs(x)
    n = n[np.isfinite(n)]
    return float(n.max()) if len(n) else float("nan")


def _metrics(a, plan, x_start, fall, collisions, min_clear, obstacle_ids, sim_s, wall_s, t_render, duration_s,
             cfg) -> dict:
    com_err = a["com_meas_m"][:, :2] - a["com_ref_m"][:, :2]
    zmp_err = a["zmp_meas_m"] - a["zmp_ref_m"]
    has_zmp = np.all(np.isfinite(a["zmp_meas_m"]), axis=1)
    start_dir = np.array([math.cos(plan.start.yaw_rad), math.sin(plan.start.yaw_rad)])
    dist = float((a["base_m"][-1, :2] - a["base_m"][0, :2]) @ start_dir)
    planned = 0.0
    if plan.steps:
        last = plan.steps[-1]
        planned = float((np.array([last.foot.x_m, last.foot.y_m]) - x_start) @ start_dir)
    rpy = a["rpy_rad"]
    c_err = a["c_err_m"]
    return {
        "fell": bool(fall.fell),
        "fall_time_s": fall.time_s,
        "fall_cause": fall.cause or None,
        "completed": bool(not fall.fell and sim_s >= duration_s - 1e-6),
        "steps": len(plan.steps),
        "distance_m": dist,
        "planned_distance_m": planned,
        "simulated_s": sim_s,
        "pattern_duration_s": duration_s,
        "collisions": [{"robot_link": l, "body": b, "first_time_s": t} for (l, b), t in sorted(collisions.items())],
        "min_clearance_m": (None if not obstacle_ids else (float(min_clear) if math.isfinite(min_clear) else None)),
        "com_error_rms_m": _rms(com_err),
        "com_error_max_m": _max(com_err),
        "zmp_error_rms_m": _rms(zmp_err[has_zmp]),
        "zmp_error_max_m": _max(zmp_err[has_zmp]),
        "zmp_inside_share": float(np.mean(a["zmp_inside"][has_zmp])) if has_zmp.any() else 0.0,
        "zmp_min_margin_m": float(np.nanmin(a["zmp_margin_m"])) if np.isfinite(a["zmp_margin_m"]).any() else None,
        "max_abs_roll_rad": float(np.max(np.abs(rpy[:, 0]))),
        "max_abs_pitch_rad": float(np.max(np.abs(rpy[:, 1]))),
        "rms_roll_rad": float(np.sqrt(np.mean(rpy[:, 0] ** 2))),
        "rms_pitch_rad": float(np.sqrt(np.mean(rpy[:, 1] ** 2))),
        "c_err_max_m": [float(np.max(np.abs(c_err[:, 0]))), float(np.max(np.abs(c_err[:, 1])))],
        "min_waist_height_m": float(np.min(a["base_m"][:, 2])),
        "waist_sway_max_m": _sway(a),
        "max_ik_error_m": float(np.max(a["ik_err_m"])),
        "wall_s": wall_s,
        "render_s": t_render,
        "real_time_factor": sim_s / max(wall_s - t_render, 1e-9),
        "real_time_factor_with_rendering": sim_s / max(wall_s, 1e-9),
        "compensation": cfg.compensation,
        "stabilizer": cfg.stabilizer,
    }
