"""``voxwalk plan MAP --goal X Y``: the navigation planner on a map file (the library function)."""

from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np

from ..config import write_config
from ..errors import VoxwalkError
from ..formats.atomic import atomic_write_bytes, atomic_write_json
from ..mapping.grid import GridMap
from ..robot.config import load_robot
from ..robot.envelope import robot_envelope
from ..scene import SceneConfig, load_scene
from .navigate import Goal, NavConfig, NavState, navigator


def run_plan_goal(map_path: str | Path, robot: str | Path, out_dir: str | Path, goal: Goal,
                  cfg: NavConfig = NavConfig(), start: tuple[float, float, float] | None = None,
                  scene: str | Path | SceneConfig | None = None) -> dict:
    """Plan from ``start`` (x, y, yaw; default the scene's start, else the origin facing +x) to
    ``goal`` on ``map_path``; writes plan.json (version 2), topview.png, plan.png (Fig. 13 along the path), config.yaml and
    summary.json into ``out_dir``. Nothing not observed in the map counts as free, except a disk of
    ``cfg.start_free_radius_m`` around the start."""
    from .path_profile import path_fig13
    from .topview import topview_png

    map_path, out_dir = Path(map_path), Path(out_dir)
    if out_dir.exists() and not out_dir.is_dir():
        raise VoxwalkError(f"--out {out_dir}: exists and is not a folder")
    gm = GridMap.load(map_path)
    sc = load_scene(scene) if isinstance(scene, (str, Path)) else scene
    if start is None:
        start = (*sc.start_xy_m, sc.start_yaw_rad) if sc is not None else (0.0, 0.0, 0.0)
    if not all(math.isfinite(v) for v in start):
        raise VoxwalkError(f"--start: expected finite numbers, got {start}")
    rcfg = load_robot(robot)
    env = robot_envelope(rcfg)
    nav = navigator(rcfg, env, gm.spec.resolution_m, cfg)
    state = NavState.standing(*start, env.feet_spread_m)
    t0 = time.perf_counter()
    fs = nav.free_space(gm, start[:2])
    if not fs.inside(start[0], start[1]):
        x0, x1, y0, y1 = fs.extent_m()
        raise VoxwalkError(f"start ({start[0]:.2f}, {start[1]:.2f}) m is outside the map {map_path} "
                           f"(x {x0:.2f}..{x1:.2f}, y {y0:.2f}..{y1:.2f} m)")
    plan = nav.plan(gm, state, goal, fs)
    t_plan = time.perf_counter() - t0
    plan.extra["map"] = str(map_path)
    out_dir.mkdir(parents=True, exist_ok=True)
    plan.save(out_dir / "plan.json")
    xs, ys = gm.spec.axis_centers(0), gm.spec.axis_centers(1)
    path = np.asarray(plan.extra.get("path") or [list(start)])
    atomic_write_bytes(out_dir / "topview.png", topview_png(
        fs.unpadded("known"), (float(xs[0]), float(xs[-1]), float(ys[0]), float(ys[-1])), plan.steps, scene=sc,
        path_xy_m=path[:, :2], goal_xy_m=(goal.x_m, goal.y_m), blocked_kind=plan.stop.kind.value,
        title=f"voxwalk plan --goal: {env.robot} on {map_path.name}"))
    fig13, _ = path_fig13(fs.unpadded("known"), (float(xs[0]), float(xs[-1]), float(ys[0]), float(ys[-1])),
                          path, plan.steps, env.standard_height_m, env.narrowest_width_m, fs.res_m, scene=sc,
                          title=f"voxwalk plan --goal: {env.robot} on {map_path.name}: movable space along the path")
    atomic_write_bytes(out_dir / "plan.png", fig13)
    write_config(cfg, out_dir / "config.yaml")
    summary = {"map": str(map_path), "robot": env.robot, "goal": plan.extra["goal"], "start": list(start),
               "steps": len(plan.steps), "stop": plan.stop.to_json(),
               "path_length_m": round(float(np.hypot(np.diff(path[:, 0]), np.diff(path[:, 1])).sum()), 4),
               "search": plan.extra.get("search"), "plan_s": round(t_plan, 3),
               "min_waist_height_m": min((s.waist_height_m for s in plan.steps), default=None),
               "folded_arms_steps": sum(s.arms == "folded" for s in plan.steps),
               "min_body_clearance_m": min((s.body_clearance_m for s in plan.steps
                                            if s.body_clearance_m is not None), default=None),
               "files": ["plan.json", "topview.png", "plan.png", "config.yaml", "summary.json"]}
    atomic_write_json(out_dir / "summary.json", summary)
    return summary
