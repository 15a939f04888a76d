"""The paper's online run (``voxwalk run`` without a goal): perceive, plan along +x, execute.

Each cycle (:meth:`PaperRun._cycle`): render the head rig from the robot's current posture (feet,
waist height, waist twist, arms, neck pitch of the last executed step; the neck yaw cancels the
waist twist so the cameras keep looking along the walking axis) → stereo (or the renderer's exact
depth) → accumulate into one 3D grid map → plan from the current state on the map as it is now →
execute the first ``steps_per_cycle`` steps. :func:`voxwalk.online.pipeline.run_online` runs it.
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from ..config import write_config
from ..formats.atomic import atomic_write_bytes, atomic_write_json
from ..formats.dataset import CAMERAS, DatasetWriter
from ..formats.plan import Plan, Pose2D, Step, Stop
from ..geometry import make_transform
from ..mapping.kernels import MapAccumulator
from ..planning.pipeline import gate_report, movable_profile
from ..planning.planner import PlannerState, plan_steps, state_after
from ..planning.plots import fig13_png
from ..planning.view import neck_pitch_rad
from ..robot.config import RobotConfig
from ..robot.envelope import Posture, PostureModel, robot_envelope
from ..scene import SceneConfig
from ..sim.camera import RenderSettings, render_view
from ..sim.world import build_world
from ..stereo.pipeline import StereoMatcher
from .closed_loop import ClosedLoopWalker
from .pipeline import UNOBSERVED_MARK, RunConfig, progress_bar_m
from .recording import view_time_s

WALK_KEYS = ("fell", "fall_time_s", "fall_cause", "distance_m", "collisions", "min_clearance_m",
             "zmp_inside_share", "real_time_factor")  # the walk's result keys copied into the summary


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


class PaperRun:
    """One run of the loop on a scene (see the module docstring): the robot's models, the map
    accumulator and the matcher, and the state: where the robot is, its upper body, the executed
    steps, one record per view and the stop."""

    def __init__(self, scene: SceneConfig, robot: RobotConfig, cfg: RunConfig, out_dir: Path, progress: bool):
        self.scene, self.robot, self.cfg, self.out_dir, self.progress = scene, robot, cfg, out_dir, progress
        self.env = env = robot_envelope(robot, cfg.plan.envelope)
        self.pm = pm = PostureModel(robot, cfg.plan.envelope)
        self.rig = rig = robot.rig
        self.K = rig.camera.K
        self.f_px, self.B = float(self.K[0, 0]), rig.baseline_m
        self.neck_q = pm.robot.idx_q(robot.joints.neck_pitch)
        self.yaw_q = pm.robot.idx_q(robot.joints.neck_yaw)
        map_cfg = dataclasses.replace(cfg.map, inf_as_free=cfg.map.inf_as_free or
                                      (cfg.depth == "gt" and cfg.gt_inf_as_free))
        self.acc = MapAccumulator(map_cfg.grid_spec(), map_cfg, image_size=(rig.camera.width_px, rig.camera.height_px))
        self.matcher = StereoMatcher(cfg.stereo, self.f_px, self.B, rig.top_offset_m) if cfg.depth == "stereo" else None
        self.h_std = h_std = env.standard_waist_height_m
        q0 = neck_pitch_rad(env.standard_height_m, env.camera_height_at(h_std), env.vfov_rad)[0] \
            if cfg.plan.view_control else 0.0
        self.x0, self.y0 = x0, y0 = scene.start_xy_m
        self.st = PlannerState(x_m=x0, y_m=y0, waist_height_m=h_std, left_x_m=x0, right_x_m=x0)
        self.body = _Body(neck_pitch_rad=q0)
        self.executed: list[Step] = []
        self.cycles: list[dict] = []
        self.stop: Stop | None = None
        self.timing = {"render_s": 0.0, "stereo_s": 0.0, "map_s": 0.0, "plan_s": 0.0}
        self.settings = RenderSettings()
        self.recording = None  # a RunRecording (--rerun FILE.rrd), set by run_online
        self.disparity_px: np.ndarray | None = None  # the last view's stereo disparity

    def run(self) -> dict:
        """The cycles, the closing step and the outputs; returns the summary."""
        scene, robot, rig = self.scene, self.robot, self.rig
        world = build_world(scene)
        walker = ClosedLoopWalker(robot, scene, world, self.out_dir / "walk", self.progress) \
            if self.cfg.closed_loop else None
        t_start = time.perf_counter()
        try:
            with DatasetWriter(self.out_dir / "capture", rig.to_json(),
                               {"scene": scene.name, "robot": robot.name, "trajectory": "online"},
                               overwrite=True) as writer:
                self._cycles(writer, world, walker)
                writer.commit()
            elapsed = time.perf_counter() - t_start
            self._close_feet(walker)
            walk_result = walker.finish() if walker is not None else None
        finally:
            world.close()
        return self._write(elapsed, walk_result)

    def _cycles(self, writer: DatasetWriter, world, walker: ClosedLoopWalker | None) -> None:
        """Views until one ends the run (``self.stop`` says why)."""
        cfg = self.cfg
        # progress in metres along the walk towards its end: the goal line, else the map's far edge
        end_x = cfg.plan.goal_x_m if cfg.plan.goal_x_m is not None else float(self.acc.spec.bounds_max_m[0])
        bar = progress_bar_m("online", end_x - self.x0, self.progress)
        idle = 0
        try:
            for cycle in range(cfg.max_cycles):
                done, idle = self._cycle(cycle, idle, writer, world, walker)
                bar.n = round(min(max(self.st.x_m - self.x0, 0.0), bar.total), 2)
                bar.set_postfix_str(f"view {cycle + 1}, {len(self.executed)} steps, x = {self.st.x_m:.2f} m")
                if done:
                    return
        finally:
            bar.close()
        self.stop = Stop(round(self.st.x_m, 4), f"max_cycles = {cfg.max_cycles} views reached")

    def _cycle(self, cycle: int, idle: int, writer: DatasetWriter, world, walker: ClosedLoopWalker | None
               ) -> tuple[bool, int]:
        """One view: look, range, accumulate, plan, execute; (whether the run ends, idle views in a row)."""
        cfg = self.cfg
        scanning = cfg.initial_scan and cycle < len(cfg.scan_offsets_deg)  # views 0..n-1: offsets, then nominal
        q, world_from_rig = self._head(cycle, idle, scanning, walker)
        t0 = time.perf_counter()
        images, poses, depth_gt = self._render(world, world_from_rig)
        writer.add_frame(images, depth_gt, world_from_rig, poses, stamp_s=float(cycle))
        t1 = time.perf_counter()
        depth, density = self._range(images, depth_gt)
        t2 = time.perf_counter()
        self.acc.integrate(depth, self.K, poses["left"])
        gm = self.acc.to_gridmap()
        t3 = time.perf_counter()
        plan = plan_steps(gm, self.env, cfg.plan, self.st)  # from here on the map as it is now
        t4 = time.perf_counter()
        if self.recording is not None:  # outside the stage timings
            self.recording.view(cycle, view_time_s(walker, self.executed), images, poses, depth, self.disparity_px,
                                gm, plan)
        for k, dt in zip(self.timing, (t1 - t0, t2 - t1, t3 - t2, t4 - t3)):
            self.timing[k] += dt
        take, final = self._steps_to_take(plan, scanning)
        n0 = len(self.executed)
        for s in take:
            self.executed.append(dataclasses.replace(s, index=len(self.executed)))
        if walker is not None:
            walker.commit(self.executed[n0:], Pose2D(self.x0, self.y0, 0.0), round(self.h_std, 4), final)
            if walker.fell:
                self.stop = Stop(round(self.st.x_m, 4), "the robot fell in the simulation (see walk/result.json)")
                return True, idle
        if take:
            self.st = state_after(plan, len(take))
            last = take[-1]
            self.body = _Body(last.torso_yaw_rad, last.arms, last.neck_pitch_rad)
        self.cycles.append({"cycle": cycle, "x_m": round(self.st.x_m, 4),
                            "neck_pitch_rad": round(float(q[self.neck_q]), 4), "steps_executed": len(take),
                            "steps_planned": len(plan.steps), "stereo_density_pct": round(density, 2),
                            "plan_stop": None if plan.stop is None else plan.stop.reason})
        if final:
            self.stop = plan.stop
            return True, idle
        idle = 0 if (take or scanning) else idle + 1
        if idle >= cfg.max_idle_views:
            why = plan.stop.reason if plan.stop is not None else "no step planned"
            self.stop = Stop(round(self.st.x_m, 4), f"no progress after {idle} views from the same place: {why}")
            return True, idle
        return False, idle

    def _head(self, cycle: int, idle: int, scanning: bool, walker: ClosedLoopWalker | None
              ) -> tuple[np.ndarray, np.ndarray]:
        """(joint positions, world_from_rig) of the head for this view: the whole-body posture of
        the last executed step (or the simulated robot's measured one), the neck pitched by the
        scan offset (while scanning, or after views that allowed no step)."""
        cfg, pm, st, body, neck_q, yaw_q = self.cfg, self.pm, self.st, self.body, self.neck_q, self.yaw_q
        n_scan = len(cfg.scan_offsets_deg)
        k_scan = cycle if scanning else idle - 1
        scan = math.radians(cfg.scan_offsets_deg[k_scan % n_scan]) if (scanning or idle > 0) and n_scan else 0.0
        lo, hi = pm.lo[neck_q], pm.hi[neck_q]
        q = walker.q_meas() if walker is not None else None
        if q is not None:  # the simulated robot's measured head (no posture IK); a scan offset moves only the neck
            q[neck_q] = float(np.clip(q[neck_q] + scan, lo, hi))
            return q, pm.robot.world_from_rig(q)
        q, _ = pm.pose(Posture(st.waist_height_m, body.torso_yaw_rad, None, body.arms,
                               step_length_m=st.left_x_m - st.right_x_m))
        q[neck_q] = float(np.clip(body.neck_pitch_rad + scan, lo, hi))
        # gaze stays on the walking axis while the waist twists: neck yaw = - waist yaw
        q[yaw_q] = float(np.clip(-body.torso_yaw_rad, pm.lo[yaw_q], pm.hi[yaw_q]))
        return q, make_transform(np.eye(3), (st.x_m, st.y_m, 0.0)) @ pm.robot.world_from_rig(q)

    def _render(self, world, world_from_rig: np.ndarray) -> tuple[dict, dict, np.ndarray]:
        """(grey images, world_from_cam, the left camera's exact depth) of the rig's cameras."""
        rig = self.rig
        images, poses, depth_gt = {}, {}, None
        for cam in CAMERAS:
            T = world_from_rig @ rig.rig_from_cam(cam)
            rgb, z = render_view(world.client_id, rig.camera, T, self.settings)
            images[cam], poses[cam] = cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY), T
            if cam == "left":
                depth_gt = z
        return images, poses, depth_gt

    def _range(self, images: dict, depth_gt: np.ndarray) -> tuple[np.ndarray, float]:
        """(depth [m] of the left camera, density [%]): stereo, or the renderer's exact depth."""
        if self.matcher is not None:
            res = self.matcher.match(images["left"], images["right"], images["top"])
            self.disparity_px = res.disparity_px
            return res.depth_m(self.f_px, self.B), res.density_pct
        return depth_gt, 100.0 * float(np.isfinite(depth_gt).mean())

    def _steps_to_take(self, plan: Plan, scanning: bool) -> tuple[list[Step], bool]:
        """(the steps to execute now, whether they end the run): a plan that ends (obstacle or
        goal) within this cycle is executed to its end; otherwise its first ``steps_per_cycle``
        steps without the closing one; nothing while scanning."""
        cfg = self.cfg
        steps = list(plan.steps)
        real = steps[:-1] if steps and _ends_together(self.st, steps) else steps
        blocked = plan.stop is not None and UNOBSERVED_MARK not in plan.stop.reason.split(";")[0]
        goal = cfg.plan.goal_x_m is not None and plan.stop is None
        final = (blocked or goal) and len(real) <= cfg.steps_per_cycle
        take = steps if final else real[:cfg.steps_per_cycle]
        if scanning:
            final, take = False, []
        return take, final

    def _close_feet(self, walker: ClosedLoopWalker | None) -> None:
        """Bring the feet together at the end, and let the walk finish."""
        st, executed = self.st, self.executed
        start, waist0 = Pose2D(self.x0, self.y0, 0.0), round(self.h_std, 4)
        if abs(st.left_x_m - st.right_x_m) > 1e-6:
            rear = "left" if st.left_x_m < st.right_x_m else "right"
            last = executed[-1]
            front_x = max(st.left_x_m, st.right_x_m)
            half = self.env.feet_spread_m / 2
            executed.append(dataclasses.replace(
                last, index=len(executed), swing_foot=rear,
                foot=Pose2D(front_x, st.y_m + (half if rear == "left" else -half), 0.0),
                step_length_m=round(front_x - min(st.left_x_m, st.right_x_m), 4)))
            if walker is not None and not walker.fell:
                walker.commit(executed[-1:], start, waist0, True)
        elif walker is not None and not walker.fell:
            walker.commit([], start, waist0, True)

    def _write(self, elapsed: float, walk_result: dict | None) -> dict:
        """plan.json, map.npz, plan.png, config.yaml and summary.json (walking the steps offline
        first with ``walk``); returns the summary."""
        cfg, env, scene, out_dir = self.cfg, self.env, self.scene, self.out_dir
        gm = self.acc.to_gridmap()
        result = Plan(robot=env.robot, start=Pose2D(self.x0, self.y0, 0.0), initial_waist_height_m=round(self.h_std, 4),
                      steps=tuple(self.executed), stop=self.stop,
                      extra={"envelope": env.summary(), "online": {"cycles": len(self.cycles)}, "scene": scene.name})
        out_dir.mkdir(parents=True, exist_ok=True)
        result.save(out_dir / "plan.json")
        gm.save(out_dir / "map.npz")
        profile = movable_profile(gm, env, cfg.plan, result)
        atomic_write_bytes(out_dir / "plan.png", fig13_png(profile, result, scene,
                                                           title=f"voxwalk run: {env.robot} on {scene.name} ({cfg.depth})"))
        write_config(cfg, out_dir / "config.yaml")
        summary = self._summary(result, gm, elapsed)
        if walk_result is not None:
            summary["walk"] = {k: walk_result.get(k) for k in WALK_KEYS}
            summary["walk"]["closed_loop"] = True
        elif cfg.walk:
            from ..walking.config import load_walk_config
            from ..walking.pipeline import walk

            res = walk(result, self.robot, load_walk_config(self.robot.name, None, {}, None), out_dir / "walk",
                       scene=scene, progress=self.progress)
            summary["walk"] = {k: res.get(k) for k in WALK_KEYS}
        atomic_write_json(out_dir / "summary.json", summary)
        return summary

    def _summary(self, result: Plan, gm, elapsed: float) -> dict:
        """The run's summary: outcome, posture extremes, clearances, gates, map and timing."""
        executed, cycles, stop, env, scene = self.executed, self.cycles, self.stop, self.env, self.scene
        return {
            "scene": scene.name, "robot": env.robot, "depth": self.cfg.depth, "views": len(cycles),
            "steps": len(executed), "end_x_m": round(self.st.x_m, 4),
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
            "time_per_view_s": {k: round(v / max(len(cycles), 1), 4) for k, v in self.timing.items()},
            "cycles": cycles,
        }
