"""Moving the body to look, for :class:`~voxwalk.online.navigation.NavigationRun`: when what the
plan needs observed cannot be seen by turning the neck from where the robot stands.

* :func:`turn_to_look`: a turn in place towards it (beside or behind the robot, out of the neck's
  reach);
* :func:`step_back_to_look`: a walk to a viewpoint from which it can be seen (too near for the
  stereo matcher to measure: with stereo nothing nearer than f·B over the largest disparity is
  observed, so space the robot has walked up to stays unobserved from there). Viewpoints are poses
  facing the targets' centre on circles of ``VIEW_RADII_M`` beyond the nearest measured depth,
  whose body fits the observed free space and whose cameras (the robot's own kinematics, moved
  there) see some targets; the nearest to the robot that a plan on the known map reaches is taken.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from ..formats.plan import Plan, Pose2D, Step, StopKind
from ..geometry import make_transform, rot_z
from ..planning.footsteps import foot_at
from ..planning.navigate import Goal
from ..planning.search import PoseChecker, wrap

TURN_TO_LOOK_MIN_RAD = 0.5     # turn the body to look when what must be seen is this far off the heading
VIEW_RADII_M = (0.5, 0.9)      # viewpoints this far beyond the nearest measured depth from the targets
VIEW_ANGLES = 24               # ... every 15 degrees around them
VIEW_PLAN_TRIES = 3            # viewpoints (nearest first) that a plan is tried to


def moved_cameras(cam_pose, pose_from, pose_to):
    """``cam_pose`` ((neck pitch, yaw) -> world_from_cam of the robot at body pose ``pose_from``)
    for the same posture standing at ``pose_to`` (x, y, yaw)."""
    x0, y0, a0 = pose_from
    x1, y1, a1 = pose_to
    M = make_transform(rot_z(a1), (x1, y1, 0.0)) @ np.linalg.inv(make_transform(rot_z(a0), (x0, y0, 0.0)))
    return lambda p, q: M @ cam_pose(p, q)


def _checker(run) -> PoseChecker:
    nav = run.nav
    return PoseChecker(run.last_fs, nav.body, nav.class_cost, nav.time_per_m, 0.0, nav.core)


def turn_to_look(run, targets: np.ndarray) -> Plan | None:
    """A turn in place towards ``targets`` (one step pair, at most the walker's turn per step), if
    the body turned to face them would see some (not what its own arms hide) and the turned body
    fits the known map: a Plan of the two steps (for :func:`nav_state_after`), else None."""
    x, y, yaw = run.state.body_pose
    c = targets[:, :3].mean(axis=0)
    az = wrap(math.atan2(c[1] - y, c[0] - x) - yaw)
    if abs(az) < TURN_TO_LOOK_MIN_RAD or run.last_fs is None:
        return None
    if run.cam_pose is not None:  # turning must help: the body turned to face them sees some
        if run.gaze.best_view(moved_cameras(run.cam_pose, (x, y, yaw), (x, y, wrap(yaw + az))), targets) is None:
            return None
    lim = run.cfg.nav.planner.max_turn_step_rad
    new = (x, y, wrap(yaw + float(np.clip(az, -lim, lim))))
    nav = run.nav
    cls, unk = _checker(run).best(*new)
    if cls < 0 or unk:
        return None
    last = run.executed[-1] if run.executed else None
    h = run.state.waist_height_m or run.env.standard_waist_height_m
    first = "left" if az > 0 else "right"
    steps = []
    for k, side in enumerate((first, "right" if first == "left" else "left")):
        f = foot_at(new, side, run.env.feet_spread_m)
        base = last if last is not None else Step(0, side, f, nav.cfg.single_support_s, nav.cfg.double_support_s, h)
        steps.append(dataclasses.replace(base, index=k, swing_foot=side, foot=Pose2D(round(f.x_m, 6), round(f.y_m, 6),
                                                                                     round(f.yaw_rad, 6)),
                                         step_length_m=0.0, posture_class=cls))
    st = dataclasses.replace(run.state, next_swing=first)
    return Plan(run.env.robot, Pose2D(x, y, yaw), h, tuple(steps), None,
                {"start_state": st.to_json(), "u_levels": [run.state.u_level] * 2, "turn_to_look": True})


def viewpoints(run, targets: np.ndarray) -> list[tuple[float, float, float]]:
    """Candidate viewpoints for ``targets`` (see the module doc), nearest to the robot first."""
    if run.last_fs is None or run.cam_pose is None:
        return []
    here = run.state.body_pose
    c = targets[:, :3].mean(axis=0)
    ck, out = _checker(run), []
    for r in VIEW_RADII_M:
        for k in range(VIEW_ANGLES):
            a = 2 * math.pi * k / VIEW_ANGLES
            vx, vy = c[0] + (run.gaze.min_range_m + r) * math.cos(a), c[1] + (run.gaze.min_range_m + r) * math.sin(a)
            pose = (vx, vy, wrap(a + math.pi))  # facing the targets' centre
            if not run.last_fs.inside(vx, vy):
                continue
            cls, unk = ck.best(*pose)
            if cls < 0 or unk:
                continue
            if run.gaze.best_view(moved_cameras(run.cam_pose, here, pose), targets) is None:
                continue
            out.append(pose)
    return sorted(out, key=lambda p: math.hypot(p[0] - here[0], p[1] - here[1]))


def step_back_to_look(run, targets: np.ndarray, steps: int, goal: tuple[float, float, float] | None = None
                      ) -> Plan | None:
    """The first ``steps`` steps of a plan on the known map to the nearest reachable viewpoint of
    ``targets`` (:func:`viewpoints`), or to ``goal``, the viewpoint of an earlier call, while the walk
    there goes on (``extra['step_back_to_look']``: the viewpoint; ``extra['viewpoint_reached']``:
    whether these steps end there); None when there is none or the robot is there already."""
    for vp in [goal] if goal is not None else viewpoints(run, targets)[:VIEW_PLAN_TRIES]:
        plan = run.nav.plan(run.gaze.grid, run.state, Goal(vp[0], vp[1], vp[2]), run.last_fs)
        real = list(plan.steps)
        if plan.extra.get("closing_step") and plan.stop is not None and plan.stop.kind != StopKind.GOAL_REACHED:
            real = real[:-1]  # the closing step of a plan that stops short waits
        if real:
            there = plan.stop is not None and plan.stop.kind == StopKind.GOAL_REACHED and len(real) <= steps
            return dataclasses.replace(plan, steps=tuple(real[:steps]), extra={
                **plan.extra, "step_back_to_look": [round(v, 3) for v in vp], "viewpoint_reached": there})
    return None
