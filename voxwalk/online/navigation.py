"""``voxwalk run --goal X Y``: the online loop navigating to a goal.

Each view: render the head rig (from the simulated robot's measured pose with ``--closed-loop``,
else from the planned posture at the planned body pose) with the neck aimed by the gaze rule →
stereo (or exact depth) → accumulate into a grid map sized from the start, the goal and a margin →
:class:`~voxwalk.planning.navigate.Navigator` plans from the current state (search, posture,
footsteps; only space observed free is stepped into) → execute the first ``steps_per_cycle``
steps → repeat until a typed stop.

Gaze: when the plan stops because its next steps need space not observed yet, the neck (pitch and
yaw, within their limits) points the cameras at the centroid of those voxels (the underside of an
overhead obstacle, the sides of a passage, the floor ahead); otherwise at the path a distance D
ahead, with the neck pitch of eq. (8)-(10). When the neck cannot reach it the body turns, and when
it stays unobserved from here the robot walks to a viewpoint (:mod:`voxwalk.online.look`). Before the first step the robot looks around with the
``initial_gaze_deg`` directions. When ``max_idle_views`` views in a row allow no step, or the body
stays within ``stall_radius_m`` over ``stall_views`` views (steps back and forth), the run stops
with the plan's reason (``unobservable`` when it was waiting for unobserved space), never by
walking into it. The neck angles used for a view are those of the rendering: the simulated neck
is not moved (its mass is small against the 90 kg robot).
"""

from __future__ import annotations

import dataclasses
import json
import math
import time
from pathlib import Path

import numpy as np

from ..errors import VoxwalkError
from ..formats.dataset import CAMERAS, DatasetWriter
from ..formats.plan import FINAL_STOP_KINDS, Plan, Pose2D, Step, Stop, StopKind
from ..geometry import make_transform, rot_z
from ..planning.navigate import Goal, NavState, navigator
from .frames import apply2d, compose2d, inverse2d, lift2d, step_in
from .gaze import Gaze
from .look import step_back_to_look, turn_to_look
from .nav_config import (NavRunConfig, mean_target, nav_map_config, nav_state_after,  # noqa: F401 (re-exported)
                         nav_stereo_config, planner_config, start_sector, traversed_mask, no_progress_stop, stalled,
                         idle_views)
from .nav_config import moved as moved_since
from .recording import view_time_s

SELF_DEPTH_M = 1e-3  # depth given to pixels that see the robot itself: in front of every voxel
MAX_TURNS_TO_LOOK = 12     # turns in place in a row to look (a full turn at 0.3 rad... twice over)
OBSERVE_TRIES = 2         # views from the same place before walking closer to space that stays unobserved
MAX_STEP_BACKS = 3        # walks to a viewpoint per run (look.step_back_to_look)
VIEW_WALK_STEPS = 12      # ... at most this many steps each (all in observed free space)
RENDER_NEAR_M = 0.2  # near plane of the head cameras: nothing of the head itself (the ray caster also hits
                     # back faces, so a camera pitched inside its own head mesh saw only the head)


class NavigationRun:
    """One ``voxwalk run --goal`` (see the module docstring); :meth:`run` returns the summary."""

    def __init__(self, scene, robot, cfg, out_dir: Path, progress: bool = True):
        from ..mapping.kernels import MapAccumulator
        from ..robot.envelope import PostureModel, robot_envelope
        from ..stereo.pipeline import StereoMatcher

        self.scene, self.robot, self.cfg, self.out_dir, self.progress = scene, robot, cfg, out_dir, progress
        if cfg.goal_xy_m is None:
            raise VoxwalkError("run: goal_xy_m: expected a goal (x, y) for a navigation run")
        self.goal = Goal(float(cfg.goal_xy_m[0]), float(cfg.goal_xy_m[1]), cfg.goal_yaw_rad)
        self.env = robot_envelope(robot, cfg.plan.envelope)
        self.pm = PostureModel(robot, cfg.plan.envelope)
        self.start = (float(scene.start_xy_m[0]), float(scene.start_xy_m[1]), float(scene.start_yaw_rad))
        self.map_cfg = nav_map_config(cfg.map, cfg.nav, self.start[:2], (self.goal.x_m, self.goal.y_m))
        self.map_cfg = dataclasses.replace(self.map_cfg, inf_as_free=self.map_cfg.inf_as_free or
                                           (cfg.depth == "gt" and cfg.gt_inf_as_free))
        self.spec = self.map_cfg.grid_spec()
        rig = robot.rig
        self.K, self.f_px, self.B = rig.camera.K, float(rig.camera.K[0, 0]), rig.baseline_m
        self.acc = MapAccumulator(self.spec, self.map_cfg, image_size=(rig.camera.width_px, rig.camera.height_px))
        self.matcher = StereoMatcher(nav_stereo_config(cfg.stereo, cfg.nav), self.f_px, self.B,
                                     rig.top_offset_m) if cfg.depth == "stereo" else None
        self.nav = navigator(robot, self.env, self.spec.resolution_m, planner_config(cfg.nav, self.matcher is not None),
                             cfg.plan.envelope)
        self.body = self.nav.body
        self.gaze = Gaze(cfg.nav, self.env, self.pm, robot, self.matcher.nearest_depth_m if self.matcher else None)
        self.state = NavState.standing(*self.start, self.env.feet_spread_m, self.env.standard_waist_height_m)
        self.start_prior = start_sector(self.spec, self.start, cfg.nav.start_sector_radius_m,
                                        math.radians(cfg.nav.start_sector_half_angle_deg))
        self.executed: list[Step] = []
        self.poses: list[tuple[float, float, float]] = [self.state.body_pose]
        self.pose_classes: list[int] = [self.body_class()]
        self.cycles: list[dict] = []
        self.timing = {"render_s": 0.0, "stereo_s": 0.0, "map_s": 0.0, "plan_s": 0.0}
        self.last_plan: Plan | None = None
        self.last_fs = None
        self.step_backs, self.view_goal = 0, None  # walks to a viewpoint so far, the one walked to now
        self.turns_in_row = 0
        self.idle = 0
        self.cam_pose = None  # (neck pitch, yaw) -> world_from_cam of the last view's robot posture
        self.self_pixels = 0
        # odometry drift: est_from_true (x, y, yaw); the map and the planner live in the estimate
        self.drift = np.zeros(3)
        self.rng = np.random.default_rng(cfg.nav.drift_seed)
        self.walked: list[Step] = []   # the executed steps in the true world frame (what the walker got)
        self.corrections, self.correction_m, self.largest_correction_m = 0, [0.0, 0.0], 0.0
        self.walker_error: str | None = None
        # --rerun: a RunRecording (set by run_online) and the last view (images, poses, depth, disparity)
        self.recording, self.view_record = None, None

    # --- one view ------------------------------------------------------------------------
    def head_q(self, walker) -> tuple[np.ndarray, np.ndarray]:
        """(q, world_from_base-aligned transform for q): the measured robot, or the planned posture."""
        from ..robot.envelope import Posture

        q_sim = walker.q_meas() if walker is not None else None
        if q_sim is not None:
            return q_sim, np.eye(4)
        last = self.executed[-1] if self.executed else None
        post = Posture(self.state.waist_height_m, last.torso_yaw_rad if last else 0.0, None,
                       last.arms if last else "standard")
        q, _ = self.pm.pose(post)
        x, y, yaw = apply2d(inverse2d(self.drift), self.state.body_pose)  # where the robot really is
        return q, make_transform(rot_z(yaw), (x, y, 0.0))

    def perceive(self, view: int, walker, world, writer) -> tuple[float, str, float]:
        from ..sim.camera import RenderSettings, render_view
        import cv2

        q, T_body = self.head_q(walker)
        g = self.gaze
        heading = apply2d(inverse2d(self.drift), self.state.body_pose)[2] + \
            float(q[g.pm.robot.idx_q(self.robot.joints.waist_yaw)])
        q[g.neck_q], q[g.yaw_q] = 0.0, 0.0
        head0 = T_body @ g.pm.robot.world_from_rig(q)
        left = self.robot.rig.rig_from_cam("left")

        def cam_pose(p: float, y: float) -> np.ndarray:
            qq = q.copy()
            qq[g.neck_q], qq[g.yaw_q] = p, y
            return T_body @ g.pm.robot.world_from_rig(qq) @ left

        self.cam_pose = cam_pose
        pitch, yaw, why = g.angles(view, q, head0, heading, self.state.waist_height_m or
                                   self.env.standard_waist_height_m, self.last_plan, cam_pose)
        q[g.neck_q], q[g.yaw_q] = pitch, yaw
        world_from_rig = T_body @ g.pm.robot.world_from_rig(q)
        t0 = time.perf_counter()
        images, poses, depth_gt = {}, {}, None
        for cam in CAMERAS:
            T = world_from_rig @ self.robot.rig.rig_from_cam(cam)
            rgb, z = render_view(world.client_id, self.robot.rig.camera, T, RenderSettings(near_m=RENDER_NEAR_M))
            images[cam], poses[cam] = cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY), T
            if cam == "left":
                depth_gt = z
        writer.add_frame(images, depth_gt, world_from_rig, poses, stamp_s=float(view))
        t1 = time.perf_counter()
        res = self.matcher.match(images["left"], images["right"], images["top"]) if self.matcher is not None else None
        depth, density, disparity = (depth_gt, 100.0 * float(np.isfinite(depth_gt).mean()), None) if res is None \
            else (res.depth_m(self.f_px, self.B), res.density_pct, res.disparity_px)
        est_from_true = lift2d(self.drift)
        depth = self.self_filter(depth, est_from_true @ poses["left"])
        if self.recording is not None:  # the view as the map sees it (in the estimated frame)
            self.view_record = (images, {c: est_from_true @ T for c, T in poses.items()}, depth, disparity)
        t2 = time.perf_counter()
        self.acc.integrate(depth, self.K, est_from_true @ poses["left"])
        t3 = time.perf_counter()
        self.timing["render_s"] += t1 - t0
        self.timing["stereo_s"] += t2 - t1
        self.timing["map_s"] += t3 - t2
        return density, why, pitch

    def self_filter(self, depth: np.ndarray, world_from_cam: np.ndarray) -> np.ndarray:
        """Depth with the robot's own body removed (robot self-filter): pixels whose 3-D point
        lies inside the current posture's body image (margins and sway included) at the body pose
        get ``SELF_DEPTH_M``, just in front of the camera, so they add no observation (the voxels
        behind them are at most HIDDEN) instead of mapping the robot's arm as an obstacle (no range
        would count as free with exact depth's inf_as_free)."""
        from ..geometry import backproject, transform_points

        body = self.body
        img = body.images[self.body_class()]
        d = np.where(np.isfinite(depth), depth, 0.0).astype(np.float32)
        pts = transform_points(world_from_cam, backproject(self.K, d).reshape(-1, 3))
        x, y, yaw = self.state.body_pose
        c, s = math.cos(yaw), math.sin(yaw)
        dx, dy = pts[:, 0] - x, pts[:, 1] - y
        i = np.round((c * dx + s * dy) / body.res_m).astype(np.int64) + body.half_x
        j = np.round((-s * dx + c * dy) / body.res_m).astype(np.int64) + body.half_y
        ok = (i >= 0) & (i < img.shape[0]) & (j >= 0) & (j < img.shape[1]) & (d.reshape(-1) > 0)
        inside = np.zeros(len(pts), bool)
        inside[ok] = pts[ok, 2] <= img[i[ok], j[ok]]
        self.self_pixels = int(inside.sum())
        if not inside.any():
            return depth
        out = depth.copy().reshape(-1)
        out[inside] = SELF_DEPTH_M
        return out.reshape(depth.shape)

    def body_class(self) -> int:
        """The posture class of the body ladder nearest the current waist height and width level."""
        body = self.body
        h = self.state.waist_height_m or self.env.standard_waist_height_m
        lad_h = body.waist_levels_m[np.argmin(np.abs(body.waist_levels_m - h))]
        return body.class_index(int(np.searchsorted(body.waist_levels_m, lad_h - 1e-9)),
                                min(int(self.state.u_level), len(body.u_levels) - 1))

    def traversed(self) -> np.ndarray:
        """How high the body has filled each column (free a priori up to there)."""
        return traversed_mask(self.spec, self.poses, self.cfg.nav.traversed_radius_m, self.nav.core,
                              self.pose_classes)

    def looked_over(self) -> np.ndarray:
        """Columns free a priori where the cameras have looked over them: the start sector, and
        the cameras' blind disk around the robot now (its floor is below their view from here;
        after a turn it was never in view)."""
        x, y, _ = self.state.body_pose
        r = self.nav.cfg.start_seen_radius_m
        return self.start_prior | start_sector(self.spec, (x, y, 0.0), r, math.pi)

    def correct_state(self, walker) -> None:
        """Plan from the measured state (``measured_state``): shift both feet of the planner's state
        by the support feet's offset from their reference in the simulation."""
        c = self.cfg.nav
        if walker is None or not c.measured_state or c.drift_xy_per_m > 0 or c.drift_yaw_per_m > 0:
            return
        off = walker.feet_offset()
        if off is None:
            return
        dx, dy = off
        mv = lambda p: Pose2D(p.x_m + dx, p.y_m + dy, p.yaw_rad)  # noqa: E731
        self.state = dataclasses.replace(self.state, left=mv(self.state.left), right=mv(self.state.right))
        self.corrections += 1
        self.correction_m = [self.correction_m[0] + dx, self.correction_m[1] + dy]
        self.largest_correction_m = max(self.largest_correction_m, math.hypot(dx, dy))

    def replan(self) -> Plan:
        t0 = time.perf_counter()
        gm = self.acc.to_gridmap()
        fs = self.nav.free_space(gm, self.start[:2], None, self.looked_over(), self.traversed())
        self.last_fs, self.gaze.grid = fs, gm  # the gaze leaves out targets behind too-near surfaces
        fresh = self.last_plan is None or len(self.cycles) % self.cfg.nav.research_every_views == 0
        prev = None if fresh else self.last_plan.extra.get("path")
        plan = self.nav.plan(gm, self.state, self.goal, fs, previous_path=prev)
        self.timing["plan_s"] += time.perf_counter() - t0
        return plan

    # --- the loop ------------------------------------------------------------------------
    def decide(self, plan: Plan, view: int) -> tuple[list[Step], bool]:
        """(steps to execute now, final): the goal's last steps, or the first steps_per_cycle ones
        that stay in observed free space; nothing while scanning."""
        if view < len(self.cfg.nav.initial_gaze_deg):
            return [], False
        kind = plan.stop.kind if plan.stop is not None else StopKind.GOAL_REACHED
        steps = list(plan.steps)
        n = self.cfg.steps_per_cycle
        if kind == StopKind.GOAL_REACHED:
            return (steps, True) if len(steps) <= n + 1 else (steps[:n], False)
        if kind in FINAL_STOP_KINDS:
            return [], True
        real = steps[:-1] if steps and plan.extra.get("closing_step") else steps  # the closing step waits
        take = real[:n]
        targets = plan.extra.get("view_targets_m") or []
        # whether the cameras can see them from here: asked only when the plan waits for them
        seeable = kind == StopKind.UNOBSERVED and bool(targets) and self.cam_pose is not None and \
            self.gaze.best_view(self.cam_pose, np.asarray(targets, float)) is not None
        if kind == StopKind.UNOBSERVED and plan.stop.y_m is not None and seeable and self.idle < OBSERVE_TRIES:
            # stop short of the unobserved space (nor nearer than the views measure) while it can be seen from
            # here; what cannot be seen from here, or was not seen after OBSERVE_TRIES views, may be seen from nearer
            keep, near = 0, max(self.cfg.nav.observe_distance_m, self.gaze.min_range_m)
            for k in range(1, len(take) + 1):
                x, y, _ = nav_state_after(plan, k).body_pose
                if math.hypot(plan.stop.x_m - x, plan.stop.y_m - y) >= near:
                    keep = k
            take = take[:keep]
        # stuck for views in a row before space that stays unobserved (too near to measure): walk to a
        # viewpoint from which it can be seen (over as many views as the walk there takes)
        if kind == StopKind.UNOBSERVED and targets and (self.view_goal is not None or (
                self.idle > OBSERVE_TRIES and self.step_backs < MAX_STEP_BACKS)):
            back = step_back_to_look(self, np.asarray(targets, float), VIEW_WALK_STEPS, self.view_goal)
            self.step_backs += back is not None and self.view_goal is None
            self.view_goal = None if back is None or back.extra["viewpoint_reached"] else \
                tuple(back.extra["step_back_to_look"])
            if back is not None:
                return back, False
        self.view_goal = None
        # what the plan needs observed is out of the neck's reach (beside or behind): turn towards it
        # before stepping on (stepping closer hides it further); stuck in front of it: turn as well
        if kind == StopKind.UNOBSERVED and targets and (not seeable or (not take and self.idle >= OBSERVE_TRIES)) and \
                self.turns_in_row < MAX_TURNS_TO_LOOK:
            turn = turn_to_look(self, np.asarray(targets, float))
            if turn is not None:
                self.turns_in_row += 1
                return turn, False
        if take:
            self.turns_in_row = 0
        return take, False

    def execute(self, plan: Plan, take: list[Step], walker, final: bool) -> None:
        n0 = len(self.walked)
        true_from_est = inverse2d(self.drift)
        for s in take:
            self.executed.append(dataclasses.replace(s, index=len(self.executed)))
            self.walked.append(step_in(true_from_est, dataclasses.replace(s, index=len(self.walked))))
        if take:
            before = self.state.body_pose
            self.state = nav_state_after(plan, len(take))
            self.poses.append(self.state.body_pose)
            self.pose_classes.append(self.body_class())
            d = math.hypot(self.state.body_pose[0] - before[0], self.state.body_pose[1] - before[1])
            cfg = self.cfg.nav
            if d > 0 and (cfg.drift_xy_per_m > 0 or cfg.drift_yaw_per_m > 0):
                e = self.rng.normal(0.0, 1.0, 3) * np.array([cfg.drift_xy_per_m, cfg.drift_xy_per_m,
                                                            cfg.drift_yaw_per_m]) * math.sqrt(d)
                self.drift = compose2d(e, self.drift)
        if walker is not None:  # the final commit comes with the closing step (close_feet)
            try:
                walker.commit(self.walked[n0:], Pose2D(*self.start), round(self.env.standard_waist_height_m, 4), False)
            except VoxwalkError as e:  # the walker refuses the steps: a typed stop, not a crash
                self.walker_error = str(e)

    def run(self, world, walker, writer) -> Stop:
        from .pipeline import progress_bar_m

        d0 = math.hypot(self.goal.x_m - self.start[0], self.goal.y_m - self.start[1])
        bar = progress_bar_m("to goal", d0, self.progress)
        idle, recent, unconfirmed = 0, [], []  # per view: body (x, y), the plan's unconfirmed final stop
        try:
            for view in range(self.cfg.nav.max_views):
                before = (self.state.body_pose, self.state.waist_height_m, self.state.u_level)
                density, why, pitch = self.perceive(view, walker, world, writer)
                self.correct_state(walker)
                tp = time.perf_counter()
                plan = self.replan()
                tp = time.perf_counter() - tp
                if self.recording is not None:
                    self.recording.view(view, view_time_s(walker, self.executed), *self.view_record,
                                        self.acc.to_gridmap(), plan)
                self.last_plan = plan
                take, final = self.decide(plan, view)
                walk_to = take.extra.get("step_back_to_look") if isinstance(take, Plan) else None
                if isinstance(take, Plan):  # a turn in place or a walk to a viewpoint, to look
                    self.execute(take, list(take.steps), walker, False)
                    take = list(take.steps)
                else:
                    self.execute(plan, take, walker, final)
                if self.walker_error is not None:
                    x, y, _ = self.state.body_pose
                    return Stop(round(x, 4), f"the walker refused the steps: {self.walker_error}", StopKind.KINEMATICS,
                                round(y, 4))
                if walker is not None and walker.fell:
                    x, y, _ = self.state.body_pose
                    return Stop(round(x, 4), "the robot fell in the simulation (see walk/result.json)",
                                StopKind.FELL, round(y, 4))
                x, y, yaw_now = self.state.body_pose
                self.cycles.append({"view": view, "x_m": round(x, 4), "y_m": round(y, 4),
                                    "yaw_rad": round(yaw_now, 4), "gaze": why, "walk_to_look": walk_to,
                                    "view_targets": len(plan.extra.get("view_targets_m") or []),
                                    "view_targets_mean_m": mean_target(plan),
                                    "neck_pitch_rad": round(pitch, 4), "steps_executed": len(take),
                                    "plan_s": round(tp, 3), "self_pixels": self.self_pixels,
                                    "search_expansions": (plan.extra.get("search") or {}).get("expansions"),
                                    "placement_attempt": plan.extra.get("placement_attempt"),
                                    "unconfirmed_stop": (plan.extra.get("unconfirmed_stop") or {}).get("kind"),
                                    "steps_planned": len(plan.steps), "stereo_density_pct": round(density, 2),
                                    "stop_kind": plan.stop.kind.value if plan.stop else None,
                                    "plan_stop": plan.stop.reason if plan.stop else None})
                dist = math.hypot(self.goal.x_m - x, self.goal.y_m - y)
                bar.n = round(max(d0 - dist, 0.0), 2)
                bar.set_postfix_str(f"view {view + 1}, {len(self.executed)} steps, {why}")
                if self.cfg.nav.log_views:
                    bar.write(json.dumps(self.cycles[-1]))
                if final:
                    return plan.stop if plan.stop is not None else Stop(round(x, 4), "goal reached",
                                                                        StopKind.GOAL_REACHED, round(y, 4))
                moved = moved_since(before, (self.state.body_pose, self.state.waist_height_m, self.state.u_level))
                idle = idle_views(idle, moved, walk_to is not None, view < len(self.cfg.nav.initial_gaze_deg))
                self.idle = idle
                recent.append((x, y))
                unconfirmed.append(plan.extra.get("unconfirmed_stop"))
                if idle >= self.cfg.max_idle_views:
                    return no_progress_stop(plan, x, y, f"no progress after {idle} views from the same place",
                                            unconfirmed[len(unconfirmed) - idle:])
                if stalled(recent, self.cfg.nav.stall_views, self.cfg.nav.stall_radius_m):
                    return no_progress_stop(plan, x, y, f"no progress: the body stayed within "
                                            f"{self.cfg.nav.stall_radius_m:.2f} m over {self.cfg.nav.stall_views} views",
                                            unconfirmed[len(unconfirmed) - self.cfg.nav.stall_views:])
            x, y, _ = self.state.body_pose
            return Stop(round(x, 4), f"max_views = {self.cfg.nav.max_views} reached", StopKind.MAX_STEPS, round(y, 4))
        finally:
            bar.close()

    def close_feet(self, walker) -> None:
        close, self.state = self.nav.closing_step(self.state, self.executed[-1] if self.executed else None)
        if self.walker_error is not None:
            close = None  # the walker keeps the steps it accepted and ends with them
        if close is not None:
            self.executed.append(dataclasses.replace(close, index=len(self.executed)))
            self.walked.append(step_in(inverse2d(self.drift), dataclasses.replace(close, index=len(self.walked))))
        if walker is not None and not walker.fell:
            walker.commit(self.walked[-1:] if close is not None else [], Pose2D(*self.start),
                          round(self.env.standard_waist_height_m, 4), True)


def run_navigation(scene, robot, cfg, out_dir: str | Path, overwrite: bool = False, progress: bool = True,
                   recording=None) -> dict:
    """``voxwalk run --goal``: navigate ``robot`` to ``cfg.goal_xy_m`` in ``scene``; returns the summary
    (also written to ``OUT/summary.json`` beside plan.json, map.npz, topview.png, plan.png, the
    views in ``OUT/capture/`` and, with a walk, ``OUT/walk/``)."""
    from ..sim.world import build_world
    from .closed_loop import ClosedLoopWalker

    out_dir = Path(out_dir)
    if out_dir.exists() and any(out_dir.iterdir()) and not overwrite:
        raise VoxwalkError(f"{out_dir}: not empty; pass --overwrite to replace its run")
    run = NavigationRun(scene, robot, cfg, out_dir, progress)
    run.recording = recording  # a RunRecording or None (run_online closes it)
    world = build_world(scene)
    walker = ClosedLoopWalker(robot, scene, world, out_dir / "walk", progress) if cfg.closed_loop else None
    t0 = time.perf_counter()
    try:
        with DatasetWriter(out_dir / "capture", robot.rig.to_json(),
                           {"scene": scene.name, "robot": robot.name, "trajectory": "online navigation"},
                           overwrite=True) as writer:
            stop = run.run(world, walker, writer)
            writer.commit()
        elapsed = time.perf_counter() - t0
        if walker is None or not walker.fell:
            run.close_feet(walker)
        walk_result = walker.finish() if walker is not None else None
    finally:
        world.close()
    from .nav_outputs import write_nav_outputs

    return write_nav_outputs(run, stop, walk_result, elapsed, out_dir)
