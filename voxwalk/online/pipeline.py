"""``voxwalk run``: the online loop of the paper, stages in memory.

Each cycle: render the head rig from the robot's current posture (feet, waist height, waist
twist, arms, neck pitch of the last executed step; the neck yaw cancels the waist twist so the
cameras keep looking along the walking axis) → stereo (or the renderer's exact depth) →
accumulate into one 3D grid map (band and p_thd from the config) → plan from the current state
on the map as it is now → execute the first ``steps_per_cycle`` steps → repeat, until the plan
stops for a reason other than "not observed yet", or the goal is reached.

Everything the loop saw is written as a normal dataset (``OUT/capture/``), so every stage can be
re-run offline on it (``voxwalk stereo``/``map``/``plan``); the executed steps are a normal
``plan.json`` that ``voxwalk walk`` simulates (``--walk`` does it at the end).
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np

from ..config import check, field, write_config
from ..errors import VoxwalkError
from ..formats.atomic import atomic_write_bytes, atomic_write_json
from ..formats.dataset import CAMERAS, DatasetWriter
from ..formats.plan import Plan, Pose2D, Step, Stop
from ..geometry import make_transform
from ..mapping.config import MapConfig
from ..planning.movable import MovableConfig
from ..planning.planner import PlanConfig, PlannerState
from ..robot.config import RobotConfig
from ..scene import SceneConfig
from ..stereo.config import StereoConfig
from .navigation import NavRunConfig

UNOBSERVED_MARK = "not observed enough"  # the planner's wording for "the map ends here"
WALK_WIDTH_MARGIN_M = 0.16  # clearance beside the body incl. the walking sway, both sides together [m]


def _default_map() -> MapConfig:
    # The paper's Sec. V walking map at Talos scale: 2 m wide, 2 cm voxels, from above the floor to
    # the boards' top, accumulated 2-4 m in front of the camera with p_thd = 80 %.
    # The top is the robot's standard height and the space above it counts as free (the paper's map is
    # as tall as HRP-2); the band reaches 5 m because Talos's camera, 9 cm below its head top, sees the
    # floor only from D = 3.6 m on (eq. 8-10).
    return MapConfig(bounds_min_m=(0.5, -1.0, 0.04), bounds_max_m=(11.0, 1.0, 1.70), resolution_m=0.02,
                     p_thd=0.8, band_min_m=2.0, band_max_m=5.0, render=False)


def _default_plan() -> PlanConfig:
    # The paper's walking planning space: voxels observed at least twice; occupied = p >= 80 %.
    # Voxels observed fewer times do not block (the shadow behind an overhead bar is never seen by
    # a forward-looking camera). ``hidden_blocks`` (off here) would keep voxels behind a measured
    # surface blocking - the inside of a long box whose side faces the cameras see only at grazing
    # angles - but it also blocks the never-seen shadow above an overhead bar. Nothing ahead of the
    # start is assumed free beyond 3.5 m.
    # The width margin (both sides together) covers the walk's lateral sway: Talos's pelvis swings
    # -5..+7.5 cm about the path in PyBullet (voxwalk walk log), so 0.16 m leaves 0.5 cm a side at the widest swing.
    return PlanConfig(width_margin_m=WALK_WIDTH_MARGIN_M, movable=MovableConfig(p_thd=0.8, min_observations=2, prior_free_until_m=3.5,
                                            free_above_map=True, unobserved_is_free=True))


@dataclass(frozen=True)
class RunConfig:
    depth: Literal["stereo", "gt"] = field("stereo", "range data: stereo matching, or the renderer's exact depth")
    stereo: StereoConfig = field(StereoConfig(), "stereo matcher (paper matcher by default)")
    map: MapConfig = field(_default_map(), "the accumulated walking map (bounds, band, p_thd)")
    plan: PlanConfig = field(_default_plan(), "step planner")
    steps_per_cycle: int = field(2, "steps executed between two views")
    max_cycles: int = field(200, "give up after this many views")
    scan_offsets_deg: tuple[float, ...] = field(
        (10.0, -8.0, 20.0), "when a view allows no step because space ahead is not observed yet, the next "
        "views pitch the neck by these offsets [deg] (positive = further down) in turn before giving up")
    initial_scan: bool = field(True, "before the first step, also look with every scan offset (the near field "
                                     "below the nominal view is otherwise never inside the accumulation band)")
    max_idle_views: int = field(4, "stop after this many views in a row that allow no step")
    gt_inf_as_free: bool = field(True, "with depth = gt, a pixel with no surface (inf) is a ray that hit "
                                       "nothing: its voxels are Vacant (stereo's inf stays 'no range')")
    walk: bool = field(False, "simulate the executed steps in PyBullet at the end (voxwalk walk)")
    closed_loop: bool = field(False, "walk in PyBullet while perceiving: every view is rendered from the simulated "
                                     "robot's measured head pose, and the planned steps are fed to the running "
                                     "pattern generator (implies walking; `walk` is then ignored)")
    goal_xy_m: tuple[float, float] | None = field(None, "navigate to this feet-centre position [m] (whole-body "
                                                        "navigation planner); null = the paper's run: walk ahead along "
                                                        "+x until a stop")
    goal_yaw_rad: float | None = field(None, "with goal_xy_m: the heading to arrive with [rad]; null = any")
    nav: NavRunConfig = field(NavRunConfig(), "navigation to a goal: map around start and goal, planner, gaze")

    def __post_init__(self):
        check(self.steps_per_cycle >= 1, "steps_per_cycle", "at least 1 step", self.steps_per_cycle)
        check(self.max_cycles >= 1, "max_cycles", "at least 1 cycle", self.max_cycles)
        if self.goal_xy_m is not None:
            check(len(self.goal_xy_m) == 2 and all(math.isfinite(v) for v in self.goal_xy_m), "goal_xy_m",
                  "two finite numbers (x, y) in metres", self.goal_xy_m)
        check(self.goal_yaw_rad is None or math.isfinite(self.goal_yaw_rad), "goal_yaw_rad",
              "null or a finite angle in radians", self.goal_yaw_rad)
        check(self.goal_yaw_rad is None or self.goal_xy_m is not None, "goal_yaw_rad", "a goal_xy_m with it",
              self.goal_yaw_rad)


@dataclass(frozen=True)
class _Body:
    """The upper-body posture of the last executed step (what the cameras hang from)."""

    torso_yaw_rad: float = 0.0
    arms: str = "standard"
    neck_pitch_rad: float = 0.0


def _ends_together(st: PlannerState, steps: list[Step]) -> bool:
    """Whether the plan's last step is the closing one that brings the feet together."""
    feet = {"left": st.left_x_m, "right": st.right_x_m}
    for s in steps[:-1]:
        feet[s.swing_foot] = s.foot.x_m
    last = steps[-1]
    other = "right" if last.swing_foot == "left" else "left"
    return abs(feet[other] - feet[last.swing_foot]) > 1e-6 and abs(last.foot.x_m - feet[other]) < 1e-6


class _ClosedLoopWalker:
    """The PyBullet walk running under the online loop: steps are appended to one
    :class:`~voxwalk.walking.pipeline.WalkSession` as they are committed, and the simulation runs
    until the pattern generator is one preview horizon short of the committed steps' end, so the
    preview never sees a stop that the next plan will extend."""

    def __init__(self, robot: RobotConfig, scene: SceneConfig, world, out_dir: Path, progress: bool):
        from ..walking.config import load_walk_config

        self.robot, self.scene, self.world, self.out_dir, self.progress = robot, scene, world, out_dir, progress
        self.cfg = dataclasses.replace(load_walk_config(robot.name, None, {}, None), gaze_on_path=True)
        self.lag_ticks = int(round(self.cfg.preview_s / self.cfg.dt_s))
        self.session = None

    def q_meas(self) -> np.ndarray | None:
        return None if self.session is None else np.array(self.session.q_meas)

    def commit(self, steps: list[Step], start: Pose2D, waist0_m: float, final: bool) -> None:
        from ..walking.pipeline import WalkSession

        if steps:
            if self.session is None:
                first = Plan(robot=self.robot.name, start=start, initial_waist_height_m=waist0_m, steps=tuple(steps))
                self.session = WalkSession(first, self.robot, self.cfg, self.out_dir, self.scene,
                                           progress=self.progress, client_id=self.world.client_id, world=self.world)
            else:
                self.session.add_steps(steps)
        if self.session is None:
            return
        end = self.session.gen.pattern.timeline.steps_end
        lag = 0 if final else self.lag_ticks
        while (final or self.session.k < end - lag) and self.session.step():
            pass

    @property
    def fell(self) -> bool:
        return self.session is not None and self.session.fell

    def finish(self) -> dict | None:
        return None if self.session is None else self.session.finish()


def run_online(scene: SceneConfig, robot: RobotConfig, cfg: RunConfig, out_dir: str | Path,
               overwrite: bool = False, progress: bool = True) -> dict:
    """Run the online perception-planning loop on ``scene``; returns the summary."""
    import cv2
    from tqdm import tqdm

    from ..mapping.kernels import MapAccumulator
    from ..planning.pipeline import gate_report, movable_profile
    from ..planning.planner import plan_steps, state_after
    from ..planning.plots import fig13_png
    from ..robot.envelope import Posture, PostureModel, robot_envelope
    from ..sim.camera import RenderSettings, render_view
    from ..sim.world import build_world
    from ..stereo.pipeline import StereoMatcher

    if cfg.goal_xy_m is not None:
        from .navigation import run_navigation

        return run_navigation(scene, robot, cfg, out_dir, overwrite=overwrite, progress=progress)
    out_dir = Path(out_dir)
    if out_dir.exists() and any(out_dir.iterdir()) and not overwrite:
        raise VoxwalkError(f"{out_dir}: not empty; pass --overwrite to replace its run")
    if abs(scene.start_yaw_rad) > 1e-9:
        raise VoxwalkError(f"scene {scene.name}: start_yaw_rad = {scene.start_yaw_rad}: the planner walks along +x")
    env = robot_envelope(robot, cfg.plan.envelope)
    pm = PostureModel(robot, cfg.plan.envelope)
    rig = robot.rig
    K = rig.camera.K
    f_px, B = float(K[0, 0]), rig.baseline_m
    neck_q = pm.robot.idx_q(robot.joints.neck_pitch)
    yaw_q = pm.robot.idx_q(robot.joints.neck_yaw)
    map_cfg = dataclasses.replace(cfg.map, inf_as_free=cfg.map.inf_as_free or
                                  (cfg.depth == "gt" and cfg.gt_inf_as_free))
    spec = map_cfg.grid_spec()
    acc = MapAccumulator(spec, map_cfg, image_size=(rig.camera.width_px, rig.camera.height_px))
    matcher = StereoMatcher(cfg.stereo, f_px, B, rig.top_offset_m) if cfg.depth == "stereo" else None
    h_std = env.standard_waist_height_m
    from ..planning.view import neck_pitch_rad

    q0 = neck_pitch_rad(env.standard_height_m, env.camera_height_at(h_std), env.vfov_rad)[0] \
        if cfg.plan.view_control else 0.0
    x0, y0 = scene.start_xy_m
    st = PlannerState(x_m=x0, y_m=y0, waist_height_m=h_std, left_x_m=x0, right_x_m=x0)
    body = _Body(neck_pitch_rad=q0)
    executed: list[Step] = []
    cycles: list[dict] = []
    stop: Stop | None = None
    timing = {"render_s": 0.0, "stereo_s": 0.0, "map_s": 0.0, "plan_s": 0.0}
    settings = RenderSettings()
    world = build_world(scene)
    walker = _ClosedLoopWalker(robot, scene, world, out_dir / "walk", progress) if cfg.closed_loop else None
    t_start = time.perf_counter()
    idle = 0
    try:
        with DatasetWriter(out_dir / "capture", rig.to_json(),
                           {"scene": scene.name, "robot": robot.name, "trajectory": "online"},
                           overwrite=True) as writer:
            bar = tqdm(range(cfg.max_cycles), desc="online", unit="view", disable=not progress)
            for cycle in bar:
                # 1. where the head is: the whole-body posture of the last executed step
                q, _ = pm.pose(Posture(st.waist_height_m, body.torso_yaw_rad, None, body.arms,
                                       step_length_m=st.left_x_m - st.right_x_m))
                n_scan = len(cfg.scan_offsets_deg)
                scanning = cfg.initial_scan and cycle < n_scan  # views 0..n-1: offsets, then the nominal view
                k_scan = cycle if scanning else idle - 1
                scan = math.radians(cfg.scan_offsets_deg[k_scan % n_scan]) if (scanning or idle > 0) and n_scan else 0.0
                lo, hi = pm.lo[neck_q], pm.hi[neck_q]
                q[neck_q] = float(np.clip(body.neck_pitch_rad + scan, lo, hi))
                # gaze stays on the walking axis while the waist twists: neck yaw = - waist yaw
                q[yaw_q] = float(np.clip(-body.torso_yaw_rad, pm.lo[yaw_q], pm.hi[yaw_q]))
                world_from_rig = make_transform(np.eye(3), (st.x_m, st.y_m, 0.0)) @ pm.robot.world_from_rig(q)
                q_sim = walker.q_meas() if walker is not None else None
                if q_sim is not None:  # the simulated robot's measured head; a scan offset moves only the neck
                    q_sim[neck_q] = float(np.clip(q_sim[neck_q] + scan, lo, hi))
                    q = q_sim
                    world_from_rig = pm.robot.world_from_rig(q)
                t0 = time.perf_counter()
                images, poses, depth_gt = {}, {}, None
                for cam in CAMERAS:
                    T = world_from_rig @ rig.rig_from_cam(cam)
                    rgb, z = render_view(world.client_id, rig.camera, T, settings)
                    images[cam], poses[cam] = cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY), T
                    if cam == "left":
                        depth_gt = z
                writer.add_frame(images, depth_gt, world_from_rig, poses, stamp_s=float(cycle))
                t1 = time.perf_counter()
                # 2. range data
                if matcher is not None:
                    res = matcher.match(images["left"], images["right"], images["top"])
                    depth = res.depth_m(f_px, B)
                    density = res.density_pct
                else:
                    depth, density = depth_gt, 100.0 * float(np.isfinite(depth_gt).mean())
                t2 = time.perf_counter()
                # 3. accumulate
                acc.integrate(depth, K, poses["left"])
                gm = acc.to_gridmap()
                t3 = time.perf_counter()
                # 4. plan from here on the map as it is now
                plan = plan_steps(gm, env, cfg.plan, st)
                t4 = time.perf_counter()
                timing["render_s"] += t1 - t0
                timing["stereo_s"] += t2 - t1
                timing["map_s"] += t3 - t2
                timing["plan_s"] += t4 - t3
                steps = list(plan.steps)
                real = steps[:-1] if steps and _ends_together(st, steps) else steps
                blocked = plan.stop is not None and UNOBSERVED_MARK not in plan.stop.reason.split(";")[0]
                goal = cfg.plan.goal_x_m is not None and plan.stop is None
                # a plan that ends (obstacle or goal) within this cycle is executed to its end
                final = (blocked or goal) and len(real) <= cfg.steps_per_cycle
                take = steps if final else real[:cfg.steps_per_cycle]
                if scanning:
                    final, take = False, []
                n0 = len(executed)
                for s in take:
                    executed.append(dataclasses.replace(s, index=len(executed)))
                if walker is not None:
                    walker.commit(executed[n0:], Pose2D(x0, y0, 0.0), round(h_std, 4), final)
                    if walker.fell:
                        stop = Stop(round(st.x_m, 4), "the robot fell in the simulation (see walk/result.json)")
                        break
                if take:
                    st = state_after(plan, len(take))
                    last = take[-1]
                    body = _Body(last.torso_yaw_rad, last.arms, last.neck_pitch_rad)
                cycles.append({"cycle": cycle, "x_m": round(st.x_m, 4), "neck_pitch_rad": round(float(q[neck_q]), 4),
                               "steps_executed": len(take),
                               "steps_planned": len(steps), "stereo_density_pct": round(density, 2),
                               "plan_stop": None if plan.stop is None else plan.stop.reason})
                bar.set_postfix(x=f"{st.x_m:.2f}m", steps=len(executed))
                if final:
                    stop = plan.stop
                    break
                idle = 0 if (take or scanning) else idle + 1
                if idle >= cfg.max_idle_views:
                    why = plan.stop.reason if plan.stop is not None else "no step planned"
                    stop = Stop(round(st.x_m, 4), f"no progress after {idle} views from the same place: {why}")
                    break
            else:
                stop = Stop(round(st.x_m, 4), f"max_cycles = {cfg.max_cycles} views reached")
            writer.commit()
        elapsed = time.perf_counter() - t_start
        if abs(st.left_x_m - st.right_x_m) > 1e-6:  # bring the feet together
            rear = "left" if st.left_x_m < st.right_x_m else "right"
            last = executed[-1]
            front_x = max(st.left_x_m, st.right_x_m)
            half = env.feet_spread_m / 2
            executed.append(dataclasses.replace(
                last, index=len(executed), swing_foot=rear,
                foot=Pose2D(front_x, st.y_m + (half if rear == "left" else -half), 0.0),
                step_length_m=round(front_x - min(st.left_x_m, st.right_x_m), 4)))
            if walker is not None and not walker.fell:
                walker.commit(executed[-1:], Pose2D(x0, y0, 0.0), round(h_std, 4), True)
        elif walker is not None and not walker.fell:
            walker.commit([], Pose2D(x0, y0, 0.0), round(h_std, 4), True)
        walk_result = walker.finish() if walker is not None else None
    finally:
        world.close()
    gm = acc.to_gridmap()
    result = Plan(robot=env.robot, start=Pose2D(x0, y0, 0.0), initial_waist_height_m=round(h_std, 4),
                  steps=tuple(executed), stop=stop,
                  extra={"envelope": env.summary(), "online": {"cycles": len(cycles)}, "scene": scene.name})
    out_dir.mkdir(parents=True, exist_ok=True)
    result.save(out_dir / "plan.json")
    gm.save(out_dir / "map.npz")
    profile = movable_profile(gm, env, cfg.plan, result)
    atomic_write_bytes(out_dir / "plan.png", fig13_png(profile, result, scene,
                                                       title=f"voxwalk run: {env.robot} on {scene.name} ({cfg.depth})"))
    write_config(cfg, out_dir / "config.yaml")
    summary = {
        "scene": scene.name, "robot": env.robot, "depth": cfg.depth, "views": len(cycles),
        "steps": len(executed), "end_x_m": round(st.x_m, 4),
        "stop": None if stop is None else {"x_m": stop.x_m, "reason": stop.reason},
        "min_waist_height_m": min((s.waist_height_m for s in executed), default=None),
        "max_torso_yaw_rad": max((abs(s.torso_yaw_rad) for s in executed), default=None),
        "folded_arms_steps": sum(s.arms == "folded" for s in executed),
        "min_height_clearance_m": min((s.free_height_m - s.robot_height_m for s in executed
                                       if s.free_height_m is not None), default=None),
        "min_width_clearance_m": min((s.free_width_m - s.robot_width_m for s in executed
                                      if s.free_width_m is not None), default=None),
        "gates": gate_report(result, env, scene) if scene.gates else [],
        "map_counts": gm.counts(), "elapsed_s": round(elapsed, 2),
        "time_per_view_s": {k: round(v / max(len(cycles), 1), 4) for k, v in timing.items()},
        "cycles": cycles,
    }
    walk_keys = ("fell", "fall_time_s", "fall_cause", "distance_m", "collisions", "min_clearance_m",
                 "zmp_inside_share", "real_time_factor")
    if walk_result is not None:
        summary["walk"] = {k: walk_result.get(k) for k in walk_keys}
        summary["walk"]["closed_loop"] = True
    elif cfg.walk:
        from ..walking.config import load_walk_config
        from ..walking.pipeline import walk

        res = walk(result, robot, load_walk_config(robot.name, None, {}, None), out_dir / "walk", scene=scene,
                   progress=progress)
        summary["walk"] = {k: res.get(k) for k in walk_keys}
    atomic_write_json(out_dir / "summary.json", summary)
    return summary
