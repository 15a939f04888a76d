"""The outputs of ``voxwalk run --goal`` (see :func:`write_nav_outputs`)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ..config import write_config
from ..formats.atomic import atomic_write_bytes, atomic_write_json
from ..formats.plan import Plan, Pose2D, Stop, StopKind
from ..planning.search import wrap
from .frames import apply2d, inverse2d


def reached(run) -> tuple[bool, float, float]:
    x, y, yaw = run.state.body_pose
    d = math.hypot(run.goal.x_m - x, run.goal.y_m - y)
    dyaw = 0.0 if run.goal.yaw_rad is None else abs(wrap(run.goal.yaw_rad - yaw))
    tol = run.cfg.nav.planner
    return bool(d <= tol.goal_tol_m + 1e-6 and dyaw <= tol.goal_yaw_tol_rad + 1e-6), d, dyaw


def write_nav_outputs(run, stop: Stop, walk_result, elapsed: float, out_dir: Path) -> dict:
    """plan.json (the walked steps), map.npz, topview.png, config.yaml and summary.json of a
    :class:`~voxwalk.online.navigation.NavigationRun`; returns the summary."""
    from ..planning.path_profile import path_fig13
    from ..planning.topview import topview_png

    cfg = run.cfg
    gm = run.acc.to_gridmap()
    last = run.last_plan
    extra = {"envelope": run.env.summary(), "scene": run.scene.name, "planner": "navigate",
             "goal": {"x_m": run.goal.x_m, "y_m": run.goal.y_m, "yaw_rad": run.goal.yaw_rad},
             "path": [[round(p[0], 4), round(p[1], 4), round(p[2], 4)] for p in run.poses],
             "last_plan_path": (last.extra.get("path") if last is not None else None),
             "online": {"views": len(run.cycles)}, "nav_state": run.state.to_json()}
    result = Plan(robot=run.env.robot, start=Pose2D(*run.start), initial_waist_height_m=round(
        run.env.standard_waist_height_m, 4), steps=tuple(run.walked), stop=stop, extra=extra)
    out_dir.mkdir(parents=True, exist_ok=True)
    result.save(out_dir / "plan.json")
    gm.save(out_dir / "map.npz")
    fs = run.nav.free_space(gm, run.start[:2], None, run.looked_over(), run.traversed())
    xs, ys = run.spec.axis_centers(0), run.spec.axis_centers(1)
    png = topview_png(fs.unpadded("known"), (float(xs[0]), float(xs[-1]), float(ys[0]), float(ys[-1])),
                      run.executed, scene=run.scene, path_xy_m=np.asarray(run.poses)[:, :2],
                      goal_xy_m=(run.goal.x_m, run.goal.y_m), blocked_kind=StopKind(stop.kind).value,
                      title=f"voxwalk run --goal: {run.env.robot} on {run.scene.name} ({cfg.depth})")
    atomic_write_bytes(out_dir / "topview.png", png)
    fig13, _ = path_fig13(fs.unpadded("known"), (float(xs[0]), float(xs[-1]), float(ys[0]), float(ys[-1])),
                          np.asarray(run.poses), run.executed, run.env.standard_height_m, run.env.narrowest_width_m,
                          fs.res_m, scene=run.scene,
                          title=f"voxwalk run --goal: {run.env.robot} on {run.scene.name} ({cfg.depth}): "
                                "movable space and robot size along the walked path")
    atomic_write_bytes(out_dir / "plan.png", fig13)
    write_config(cfg, out_dir / "config.yaml")
    ok, d, dyaw = reached(run)
    drift = None
    if cfg.nav.drift_xy_per_m > 0 or cfg.nav.drift_yaw_per_m > 0:
        from ..evaluation.map_eval import evaluate_map

        true_end = apply2d(inverse2d(run.drift), run.state.body_pose)
        dt = math.hypot(run.goal.x_m - true_end[0], run.goal.y_m - true_end[1])
        ev = evaluate_map(gm, run.scene)
        drift = {"xy_per_m": cfg.nav.drift_xy_per_m, "yaw_per_m": cfg.nav.drift_yaw_per_m, "seed": cfg.nav.drift_seed,
                 "final_error_m": round(math.hypot(run.drift[0], run.drift[1]), 4),
                 "final_error_rad": round(float(run.drift[2]), 4),
                 "true_goal_distance_m": round(dt, 4), "reached_in_truth": bool(dt <= cfg.nav.planner.goal_tol_m),
                 "map_vs_scene": {k: ev.get(k) for k in ("precision", "recall", "iou", "surface_recall")}}
    ex = run.executed
    length = float(np.sum(np.hypot(np.diff(np.asarray(run.poses)[:, 0]), np.diff(np.asarray(run.poses)[:, 1]))))
    summary = {
        "scene": run.scene.name, "robot": run.env.robot, "depth": cfg.depth, "mode": "navigate",
        "goal": extra["goal"], "reached": ok, "goal_distance_m": round(d, 4), "goal_yaw_error_rad": round(dyaw, 4),
        "stop": {"kind": StopKind(stop.kind).value, "x_m": stop.x_m, "y_m": stop.y_m, "reason": stop.reason},
        "views": len(run.cycles), "steps": len(ex), "path_length_m": round(length, 4),
        "min_waist_height_m": min((s.waist_height_m for s in ex), default=None),
        "max_torso_yaw_rad": max((abs(s.torso_yaw_rad) for s in ex), default=None),
        "folded_arms_steps": sum(s.arms == "folded" for s in ex),
        "min_body_clearance_m": min((s.body_clearance_m for s in ex if s.body_clearance_m is not None), default=None),
        "odometry_drift": drift,
        "stereo": None if run.matcher is None else {
            "nearest_depth_m": round(run.matcher.nearest_depth_m, 4), "min_disparity_px": run.matcher.dmin,
            "num_disparities": run.matcher.nd},
        "measured_state": {"corrections": run.corrections, "total_m": [round(v, 4) for v in run.correction_m],
                           "largest_m": round(run.largest_correction_m, 4)},
        "map": {"bounds_min_m": list(run.map_cfg.bounds_min_m), "bounds_max_m": list(run.map_cfg.bounds_max_m),
                "counts": gm.counts()},
        "elapsed_s": round(elapsed, 2),
        "time_per_view_s": {k: round(v / max(len(run.cycles), 1), 4) for k, v in run.timing.items()},
        "cycles": run.cycles,
    }
    if walk_result is not None:
        keys = ("fell", "fall_time_s", "fall_cause", "distance_m", "collisions", "min_clearance_m",
                "zmp_inside_share", "real_time_factor")
        summary["walk"] = {k: walk_result.get(k) for k in keys}
        summary["walk"]["closed_loop"] = True
        sim_s = sum(s.single_support_s + s.double_support_s for s in ex)
        summary["real_time_factor"] = round(sim_s / max(elapsed, 1e-9), 3)
    atomic_write_json(out_dir / "summary.json", summary)
    return summary
